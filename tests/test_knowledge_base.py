"""Deduplication decisions, the integrity checks on bad data, and the atomic rebuild."""
from __future__ import annotations

import duckdb
import numpy as np
import pytest

from assets.ingest import usda
from assets.knowledge_base import checks
from assets.knowledge_base.build import KnowledgeBaseInvalid, build_knowledge_base
from assets.knowledge_base.dedup import deduplicate, nutrient_similarity


@pytest.fixture()
def dedup(mini_data, encoder):
    sources = usda.parse_all(mini_data)
    return deduplicate(sources, lambda names: encoder.encode(names)), mini_data


def test_nutrient_similarity_floors():
    a = np.array([[89, 1.09, 0.33, 22.84]])
    assert nutrient_similarity(a, a)[0] == pytest.approx(1.0)
    # 0.1 g vs 0.5 g fat is a 0.4 g difference against a 2 g floor, not 80 %
    b = np.array([[89, 1.09, 0.5, 22.84]])
    assert nutrient_similarity(np.array([[89, 1.09, 0.1, 22.84]]), b)[0] == pytest.approx(0.8)
    assert nutrient_similarity(a, np.array([[400, 0, 0, 100]]))[0] == pytest.approx(1 - (400 - 89) / 400)


def test_dedup_decisions(dedup):
    result, _ = dedup
    cw = result.crosswalk.set_index("record_id")
    # SR Legacy joins SR28 by NDB number; the food not in SR28 is rejected with a reason
    assert cw.loc["sr_legacy:173944", "food_id"] == "sr:09040"
    assert cw.loc["sr_legacy:173944", "method"] == "same_ndb"
    assert cw.loc["sr_legacy:999001", "status"] == "rejected"
    # Foundation kale: same name, close profile -> merged into SR kale
    assert cw.loc["foundation:323505", "food_id"] == "sr:11233"
    assert cw.loc["foundation:323505", "nutrient_sim"] >= 0.8
    # Foundation hummus has no SR twin -> its own canonical food; record without energy rejected
    assert cw.loc["foundation:321358", "status"] == "canonical"
    assert "missing energy" in cw.loc["foundation:555555", "reason"]
    # FNDDS 2021-23 banana: same food code as 2017-18, profiles close enough -> merged by code
    fid_2017 = cw.loc["fndds_2017_2018:63107010", "food_id"]
    assert cw.loc["fndds_2021_2023:63107010", "food_id"] == fid_2017
    # FNDDS banana ("Banana, raw") vs SR "Bananas, raw": identical profile, but names below 0.95 stay apart
    # unless the encoder says they are near-identical; either way the decision is recorded with scores.
    assert cw.loc["fndds_2017_2018:63107010", "status"] in {"canonical", "merged"}
    # Sugar substitute only exists in 2021-23 -> new canonical food
    assert cw.loc["fndds_2021_2023:91108000", "status"] == "canonical"
    # SR NDB numbers stay resolvable, and the SR food gets its FDC id
    foods = result.foods.set_index("food_id")
    assert foods.loc["sr:09040", "fdc_id"] == 173944
    counts = result.counts().set_index("source")
    assert counts.loc["sr28", "records_in"] == 4 and counts.loc["sr28", "canonical"] == 4
    # portions of merged records are kept on the canonical food
    por = result.food_portions
    assert set(por[por.food_id == "sr:11233"].source) == {"sr28", "foundation"}


def test_dedup_keeps_different_profiles_apart(mini_data, encoder):
    sources = usda.parse_all(mini_data)
    f = sources["foundation"]
    # Same name as SR kale but a very different profile: must not merge.
    f.nutrients.loc[(f.nutrients.record_id == "foundation:323505") & (f.nutrients.nutrient_id == 1004), "amount"] = 30.0
    result = deduplicate(sources, lambda names: encoder.encode(names))
    cw = result.crosswalk.set_index("record_id")
    assert cw.loc["foundation:323505", "status"] == "canonical"


def test_kb_builds_and_checks_pass(dedup, tmp_path):
    result, data = dedup
    kb = tmp_path / "kb.duckdb"
    outcomes = build_knowledge_base(result, usda.nutrient_definitions(data), kb)
    assert all(o.passed for o in outcomes)
    with duckdb.connect(str(kb), read_only=True) as con:
        row = con.execute("""select f.name, n.amount from foods f join food_nutrients n using (food_id)
                             where f.sr_ndb = '09040' and n.nutrient_id = 1008""").fetchone()
        assert row == ("Bananas, raw", 89.0)
        assert con.execute("select count(*) from source_records").fetchone()[0] == 4 + 3 + 3 + 2 + 3


def _bad_kb(tmp_path, dedup, mutate):
    result, data = dedup
    kb = tmp_path / "bad.duckdb"
    con = duckdb.connect(str(kb))
    from assets.knowledge_base.build import write_tables
    write_tables(con, result, usda.nutrient_definitions(data), {})
    con.execute(mutate)
    return con


@pytest.mark.parametrize("check,mutate", [
    (checks.check_unique_keys, "insert into foods select * from foods limit 1"),
    (checks.check_no_orphans, "insert into food_nutrients values ('sr:nope', 1008, 10.0)"),
    (checks.check_non_negative, "update food_nutrients set amount = -1 where nutrient_id = 1003 and food_id = 'sr:09040'"),
    (checks.check_core_nutrients, "delete from food_nutrients where food_id = 'sr:09040' and nutrient_id = 1005"),
    (checks.check_energy_agreement, "update food_nutrients set amount = amount * 3 where nutrient_id = 1008"),
])
def test_checks_fail_on_bad_data(tmp_path, dedup, check, mutate):
    con = _bad_kb(tmp_path, dedup, "select 1")
    assert check(con).passed
    con.execute(mutate)
    assert not check(con).passed


def test_failed_build_keeps_previous_kb(dedup, tmp_path):
    result, data = dedup
    kb = tmp_path / "kb.duckdb"
    build_knowledge_base(result, usda.nutrient_definitions(data), kb)
    before = kb.read_bytes()
    bad = result.food_nutrients.copy()
    bad.loc[bad.nutrient_id == 1008, "amount"] *= 3          # energy no longer agrees with macros
    result.food_nutrients = bad
    with pytest.raises(KnowledgeBaseInvalid, match="energy_agreement"):
        build_knowledge_base(result, usda.nutrient_definitions(data), kb)
    assert kb.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".kb")] == []


def test_crash_mid_build_keeps_previous_kb(dedup, tmp_path, monkeypatch):
    result, data = dedup
    kb = tmp_path / "kb.duckdb"
    build_knowledge_base(result, usda.nutrient_definitions(data), kb)
    before = kb.read_bytes()
    from assets.knowledge_base import build as build_mod

    def boom(*a, **k):
        raise KeyboardInterrupt("killed")
    monkeypatch.setattr(build_mod, "run_all", boom)
    with pytest.raises(KeyboardInterrupt):
        build_knowledge_base(result, usda.nutrient_definitions(data), kb)
    assert kb.read_bytes() == before
