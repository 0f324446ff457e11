"""The build's caches and skip logic: a changed input invalidates exactly what depends on it, nothing else.

Tiny fixtures only (the session encoder, a few texts, a synthetic graph, a fake asset graph in a tmp home).
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import duckdb
import numpy as np
import pytest

from assets.build_cache import (DigestMemo, GroundingCache, ResultCache, code_closure, code_digest, digest,
                                tree_digest)
from pipelines import build as b
from runtime.text_encoder import VectorCache

TEXTS = ["Banana Milk Shake: bananas, whole milk", "Apple Snack: apples", "Kale Salad: kale", "Apple Snack: apples"]


# --------------------------------------------------------------------------- text vectors


def test_vector_cache_encodes_each_new_text_once_and_serves_the_rest(tmp_path, encoder):
    cache = VectorCache(tmp_path / "v.sqlite")
    done = []
    first = encoder.encode(TEXTS, cache=cache, on_batch=done.append)
    assert cache.stats == {"hits": 0, "misses": 3} and len(cache) == 3      # the duplicate is encoded once
    assert sum(done) == 4
    plain = encoder.encode(TEXTS)
    assert np.allclose(first, plain, atol=1e-6) and np.array_equal(first[1], first[3])
    again = encoder.encode(TEXTS, cache=VectorCache(tmp_path / "v.sqlite"))
    assert np.array_equal(again, first)                                      # the stored bits, no re-encoding
    changed = [*TEXTS[:2], "Kale Salad: kale, lemon", TEXTS[3]]
    c2 = VectorCache(tmp_path / "v.sqlite")
    out = encoder.encode(changed, cache=c2)
    assert c2.stats == {"hits": 2, "misses": 1}                             # one changed text, one encode
    assert np.array_equal(out[:2], first[:2]) and np.allclose(out[2], encoder.encode([changed[2]])[0], atol=1e-6)


def test_vector_cache_key_names_model_length_and_exact_text(encoder, monkeypatch):
    k = encoder.cache_keys(["milk", "milk ", "Milk"])
    assert len(set(k)) == 3                                                  # exact text, no normalization
    assert encoder.cache_keys(["milk"], max_tokens=48) != encoder.cache_keys(["milk"], max_tokens=64)
    assert encoder.cache_keys(["milk"], max_tokens=48) == encoder.cache_keys(["milk"], max_tokens=48)
    monkeypatch.setattr(encoder, "_identity", "another model or library version")
    assert encoder.cache_keys(["milk"]) != k[:1]


def test_recipe_index_rebuild_reencodes_only_the_changed_recipe(tmp_path, encoder):
    from assets.embeddings.recipe_index import build_recipe_text_index

    db = tmp_path / "recipes.duckdb"

    def write(title_of_r5: str) -> None:
        with duckdb.connect(str(db)) as con:
            con.execute("create or replace table recipes as select 'r' || lpad(i::varchar, 2, '0') as recipe_id, "
                        "'Dish ' || i as title from range(40) t(i)")
            con.execute("update recipes set title = ? where recipe_id = 'r05'", [title_of_r5])
            con.execute("create or replace table recipe_ingredient_lines as select * from (values "
                        "('r01', 'bananas', true), ('r01', 'whole milk', true)) t(recipe_id, food, grounded)")

    cache = VectorCache(tmp_path / "v.sqlite")
    write("Dish 5")
    first = build_recipe_text_index(db, encoder, progress=False, cache=cache)
    assert first.manifest["encoded"] == 40 and first.manifest["cached"] == 0
    same = build_recipe_text_index(db, encoder, progress=False, cache=cache)
    assert same.manifest["encoded"] == 0 and same.manifest["checksum"] == first.manifest["checksum"]
    write("Lentil Soup")
    one = build_recipe_text_index(db, encoder, progress=False, cache=cache)
    assert one.manifest["encoded"] == 1 and one.manifest["cached"] == 39
    diff = np.flatnonzero(np.abs(one.vectors - first.vectors).max(axis=1) > 0)
    assert [one.ids[i] for i in diff] == ["r05"]
    shorter = build_recipe_text_index(db, encoder, progress=False, cache=cache, max_tokens=32)
    assert shorter.manifest["encoded"] == 40                                 # another length: other vectors


# --------------------------------------------------------------------------- grounding


def test_grounding_cache_matches_each_phrase_once_per_context(mini_home, encoder, monkeypatch):
    import pandas as pd

    from assets.recipes import grounding
    from runtime.config import HomeLayout
    from runtime.stages.ground import Grounder

    grounder = Grounder.load(HomeLayout(mini_home), encoder, use_gat=False)
    lines = pd.DataFrame({"kind": ["food", "food", "non_food", "food"],
                          "food": ["Bananas", "whole milk", "", "bananas"],
                          "quantity": [2.0, 1.0, None, 1.0], "unit": [None, "cup", None, None],
                          "grams_as_written": [None] * 4, "ml_as_written": [None] * 4})
    calls = []
    real = grounding.match_unique_phrases

    def counted(phrases, *args, **kwargs):
        calls.append(list(phrases))
        return real(phrases, *args, **kwargs)

    monkeypatch.setattr(grounding, "match_unique_phrases", counted)
    cache = GroundingCache(mini_home / "g.sqlite")
    plain = grounding.ground_lines(lines, grounder, progress=False)
    first = grounding.ground_lines(lines, grounder, progress=False, cache=cache)
    assert calls[-1] == ["bananas", "whole milk"]
    again = grounding.ground_lines(lines, grounder, progress=False, cache=cache)
    assert len(calls) == 2                                                   # nothing left to match
    for df in (first, again):
        assert df.food_id.tolist() == plain.food_id.tolist() and df.grams.equals(plain.grams)
    # ("apples" would not do: it is one of INGREDIENT_NAMES, named exactly without the ranking)
    more = pd.concat([lines, lines.iloc[[1]].assign(food="pears")], ignore_index=True)
    grounding.ground_lines(more, grounder, progress=False, cache=cache)
    assert calls[-1] == ["pears"]                                            # only the new phrase
    # another knowledge base (or food index, encoder, grounder code): another context, everything re-matched
    monkeypatch.setattr(grounding, "kb_checksum", lambda _p: "another knowledge base")
    grounding.ground_lines(lines, grounder, progress=False, cache=cache)
    assert calls[-1] == ["bananas", "whole milk"]


# --------------------------------------------------------------------------- code and files


def test_code_closure_follows_imports_and_only_them():
    gat = code_digest("assets.graph.definitions")
    assert "assets/graph/gat/training.py" in gat and "runtime/artifacts.py" in gat
    assert "assets/recipes/lines.py" not in gat and "runtime/assistant.py" not in gat
    recipes = code_closure("assets.recipes.definitions")
    assert {"runtime.stages.ground", "runtime.portions", "assets.recipes.grounding"} <= set(recipes)
    with pytest.raises(ValueError, match="not a module of this project"):
        code_closure("numpy")


def test_tree_digest_sees_content_not_times(tmp_path):
    (tmp_path / "d").mkdir()
    f = tmp_path / "d" / "a.csv"
    f.write_text("x,1\n")
    memo = DigestMemo(tmp_path / "memo.json")
    first = tree_digest(tmp_path / "d", memo)
    os.utime(f, ns=(1, 1))                                                   # touched, same bytes
    assert tree_digest(tmp_path / "d", memo) == first
    f.write_text("x,2\n")
    assert tree_digest(tmp_path / "d", memo) != first
    (tmp_path / "d" / ".tmp").write_text("half written")                    # hidden names are not inputs
    assert set(tree_digest(tmp_path / "d", memo)) == {"a.csv"}


# --------------------------------------------------------------------------- the plan


def _fake_graph(home: Path, data: Path, monkeypatch) -> list[b.AssetNode]:
    """a -> b -> c, and d beside them; every asset writes one file and has one check."""
    names = ["a", "b", "c", "d"]
    monkeypatch.setattr(b, "ARTIFACTS", {n: [f"out/{n}.bin"] for n in names})
    monkeypatch.setattr(b, "DATA_INPUTS", {"a": ["src_a"], "b": [], "c": [], "d": ["src_d"]})
    for n in ("src_a", "src_d"):
        (data / n).mkdir(parents=True, exist_ok=True)
        (data / n / "f.txt").write_text(n)
    parents = {"a": [], "b": ["a"], "c": ["b"], "d": []}
    return [b.AssetNode(n, parents[n], [f"{n}_ok"], "assets.progress", {"k": 1}, []) for n in names]


def _build(plans, ctx, nodes, failed_checks=()):
    for p in plans:
        if p.build:
            out = ctx.home / "out" / f"{p.name}.bin"
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(os.urandom(8))                                   # a rebuild writes new bytes
    built = {p.name for p in plans if p.build}
    checks = {f"{n}_ok": f"{n}_ok" not in failed_checks for n in built}
    return b.stamp_built(plans, nodes, ctx, "run1", built, checks)


def _status(plans):
    return {p.name: p.build for p in plans}


def test_plan_skips_unchanged_and_rebuilds_exactly_the_dependents_of_a_change(tmp_path, monkeypatch):
    home, data = tmp_path / "home", tmp_path / "data"
    nodes = _fake_graph(home, data, monkeypatch)
    ctx = b.BuildContext(home=home, data=data, encoder={}, memo=DigestMemo(home / "build" / "digests.json"))
    plans = b.make_plan(nodes, ctx)
    assert all(p.build for p in plans) and "no stamp" in plans[0].why
    _build(plans, ctx, nodes)
    plans = b.make_plan(nodes, ctx)
    assert not any(p.build for p in plans) and plans[0].why.startswith("unchanged since run run1")
    assert b.op_selection(plans) == []

    (data / "src_a" / "f.txt").write_text("new data")                       # a's data: a, b, c; not d
    plans = b.make_plan(nodes, ctx)
    assert _status(plans) == {"a": True, "b": True, "c": True, "d": False}
    assert plans[0].reasons == ["data changed: src_a/f.txt"] and "upstream rebuilt: a" in plans[1].why
    assert b.op_selection(plans) == ["a", "a_ok", "b", "b_ok", "c", "c_ok"]
    _build(plans, ctx, nodes)
    assert not any(p.build for p in b.make_plan(nodes, ctx))

    nodes[1].config = {"k": 2}                                               # b's config: b and c
    plans = b.make_plan(nodes, ctx)
    assert _status(plans) == {"a": False, "b": True, "c": True, "d": False}
    assert plans[1].reasons == ["config changed: k 1 -> 2"]
    _build(plans, ctx, nodes)

    (home / "out" / "c.bin").write_bytes(b"edited by hand")                  # c's artifact: c only
    assert _status(b.make_plan(nodes, ctx)) == {"a": False, "b": False, "c": True, "d": False}
    _build(b.make_plan(nodes, ctx), ctx, nodes)
    (home / "out" / "b.bin").unlink()                                        # a missing artifact: b and c
    plans = b.make_plan(nodes, ctx)
    assert _status(plans) == {"a": False, "b": True, "c": True, "d": False} and "missing" in plans[1].why


def test_code_and_library_changes_invalidate_and_failed_checks_never_stamp(tmp_path, monkeypatch):
    home, data = tmp_path / "home", tmp_path / "data"
    nodes = _fake_graph(home, data, monkeypatch)
    ctx = b.BuildContext(home=home, data=data, encoder={}, memo=DigestMemo(home / "build" / "digests.json"))
    _build(b.make_plan(nodes, ctx), ctx, nodes)
    real = b.code_digest
    monkeypatch.setattr(b, "code_digest", lambda m: {**real(m), "assets/progress.py": "edited"})
    plans = b.make_plan(nodes, ctx)
    assert all(p.build for p in plans) and plans[3].reasons == ["code changed: assets/progress.py"]
    notes = _build(plans, ctx, nodes, failed_checks={"b_ok"})
    assert notes == {"b": "checks failed or did not run: b_ok"}
    plans = b.make_plan(nodes, ctx)                                          # b (and so c) are built again
    assert _status(plans) == {"a": False, "b": True, "c": True, "d": False}
    _build(plans, ctx, nodes)
    monkeypatch.setattr(b, "library_versions", lambda: {"python": "3.11", "torch": "9.9"})
    plans = b.make_plan(nodes, ctx)
    assert all(p.build for p in plans) and plans[0].reasons[0].startswith("libraries changed:")


def test_an_input_edited_during_the_build_is_not_stamped(tmp_path, monkeypatch):
    home, data = tmp_path / "home", tmp_path / "data"
    nodes = _fake_graph(home, data, monkeypatch)
    ctx = b.BuildContext(home=home, data=data, encoder={}, memo=DigestMemo(home / "build" / "digests.json"))
    plans = b.make_plan(nodes, ctx)
    (data / "src_d" / "f.txt").write_text("edited while building")
    notes = _build(plans, ctx, nodes)
    assert notes == {"d": "inputs changed during the build: rebuilt next time"}
    assert _status(b.make_plan(nodes, ctx))["d"]


def test_every_main_job_asset_declares_its_artifacts():
    nodes = b.job_assets()
    assert {n.name for n in nodes} == set(b.ARTIFACTS)
    by = {n.name: n for n in nodes}
    assert by["recipe_text_index"].parents == ["recipe_knowledge"]
    assert {"recipe_knowledge_food_lines_grounded", "recipe_knowledge_per_serving_energy_in_range"} <= \
        set(by["recipe_knowledge"].check_ops)                                 # check ops as the job names them
    assert by["gat_embeddings"].config["epochs"] == 90 and by["recipe_text_index"].config["max_tokens"] > 0
    override = b.job_assets({"ops": {"gat_embeddings": {"config": {"epochs": 3}}}})
    assert {n.name: n for n in override}["gat_embeddings"].config["epochs"] == 3


def test_timing_report_rows_and_text():
    plans = [b.AssetPlan("a", False, [], {}, [], ["a_ok"], {"run_id": "0123456789", "built_at": "t"}),
             b.AssetPlan("b", True, ["data changed: x"], {}, ["a"], ["b_ok"])]
    steps = [b.StepTime("b", "built", 12.5, 11.0, 0.0), b.StepTime("b_ok", "built", 1.5, 0.2, 0.0)]
    rep = b.timing_report(plans, steps, 15.0, 20.0, "run2", {})
    assert rep["built"] == 1 and rep["skipped"] == 1
    assert rep["steps"][0] == {"asset": "a", "status": "skipped", "wall_s": 0.0, "compute_s": 0.0, "checks_s": 0.0,
                               "why": "unchanged since run 01234567 (t)", "note": ""}
    assert rep["steps"][1]["wall_s"] == 12.5 and rep["steps"][1]["checks_s"] == 1.5
    text = b.format_report(rep)
    assert "1 built, 1 skipped" in text and "data changed: x" in text


# --------------------------------------------------------------------------- GAT training, cores


def test_training_key_follows_the_graph_and_settings_not_threads():
    from assets.graph import build as gb, gat
    from assets.graph.definitions import graph_digest, training_key
    from tests.test_graph import tiny_pairs, tiny_tables

    t = tiny_tables()
    g = gb.build_graph(t, tiny_pairs(t.foods))
    cfg = gat.GATConfig(epochs=3, seed=0)
    key = training_key(g, cfg, None, "cpu")
    assert key == training_key(gb.build_graph(t, tiny_pairs(t.foods)), cfg, None, "cpu")
    assert key == training_key(g, gat.GATConfig(epochs=3, seed=0, threads=1), None, "cpu")
    assert key != training_key(g, gat.GATConfig(epochs=4, seed=0), None, "cpu")
    assert key != training_key(g, cfg, np.zeros(40, dtype=int), "cpu")
    shuffled = tiny_tables()                                                 # DuckDB rows in another order
    shuffled.food_nutrient = shuffled.food_nutrient.sample(frac=1.0, random_state=1).reset_index(drop=True)
    shuffled.recipe_food = shuffled.recipe_food.sample(frac=1.0, random_state=2).reset_index(drop=True)
    assert graph_digest(gb.build_graph(shuffled, tiny_pairs(t.foods))) == graph_digest(g)
    t2 = tiny_tables()
    t2.food_nutrient.loc[0, "amount"] += 1.0                                 # one edge attribute
    assert graph_digest(gb.build_graph(t2, tiny_pairs(t2.foods))) != graph_digest(g)


def test_result_cache_roundtrip_and_unreadable_entries(tmp_path):
    cache = ResultCache(tmp_path / "gat")
    assert cache.get("k") is None
    cache.put("k", {"metrics": {"auc": 0.7}})
    assert cache.get("k") == {"metrics": {"auc": 0.7}}
    cache.path("bad").write_bytes(b"not a pickle")
    assert cache.get("bad") is None


def test_cpu_share_divides_the_cores_among_live_leases(tmp_path):
    from resources.compute import CpuShare

    other = tmp_path / f"{os.getppid()}.lease"
    other.write_text(json.dumps({"name": "gat_embeddings", "pid": os.getppid()}))
    (tmp_path / "999999999.lease").write_text(json.dumps({"name": "dead", "pid": 999999999}))
    lines = []
    with CpuShare("recipe_text_index", lines.append, folder=tmp_path, cores=2, min_interval_s=0) as cpu:
        assert cpu.threads == 1 and cpu.holders() == ["gat_embeddings", "recipe_text_index"]
        assert not (tmp_path / "999999999.lease").exists()                  # a dead process's lease is dropped
        other.unlink()
        assert cpu.checkpoint(128) == 2 and cpu.threads == 2
    assert not list(tmp_path.glob("*.lease"))
    assert "sharing with gat_embeddings" in lines[0] and lines[-1].startswith("recipe_text_index: 2 torch")


def test_digest_is_canonical():
    assert digest({"a": 1, "b": [1, 2]}) == digest({"b": [1, 2], "a": 1})
