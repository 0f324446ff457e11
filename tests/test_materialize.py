"""Materializing the asset graph UI-less: on the miniature data, and once on the real data (``-m slow``)."""
from __future__ import annotations

import json
from pathlib import Path

import duckdb
import pytest
from dagster import materialize

from pipelines.definitions import build_assets as all_assets
from resources import ArtifactStore, DataSources, KnowledgeBaseDB, MlflowTracker, TextEncoderResource
from runtime.config import REPO_ROOT

REAL_DATA = Path(REPO_ROOT.parent / "shared" / "data")


def _resources(home: Path, data: Path) -> dict:
    return {"data": DataSources(data_dir=str(data)), "store": ArtifactStore(home=str(home)),
            "kb": KnowledgeBaseDB(path=str(home / "kb.duckdb")), "text_encoder": TextEncoderResource(),
            "tracker": MlflowTracker(tracking_uri=f"sqlite:///{home / 'mlflow.db'}")}


def _materialize(tmp_path, data, monkeypatch):
    home = tmp_path / "home"
    monkeypatch.setenv("NUTRI_ATLAS_HOME", str(home))
    from assets.knowledge_base.definitions import kb_checks
    res = materialize([*all_assets, *kb_checks], resources=_resources(home, data))
    assert res.success
    return home, res


def _search_banana(home, monkeypatch):
    from runtime.cli import main
    import io, contextlib
    monkeypatch.setenv("NUTRI_ATLAS_HOME", str(home))
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["foods", "search", "bananas, raw", "--json", "-k", "3"]) == 0
    return json.loads(out.getvalue())


def test_materialize_mini(tmp_path, mini_data, monkeypatch):
    home, res = _materialize(tmp_path, mini_data, monkeypatch)
    checks = res.get_asset_check_evaluations()
    assert len(checks) == 5 and all(c.passed for c in checks)
    mats = {m.asset_key.to_user_string(): m for m in res.get_asset_materialization_events()}
    kb_meta = mats["knowledge_base"].materialization.metadata
    assert kb_meta["dagster/row_count"].value == kb_meta["canonical_foods"].value
    assert kb_meta["mlflow_run_id"].value
    hits = _search_banana(home, monkeypatch)
    top = hits[0]
    assert top["food_id"] == "sr:09040" and top["energy_kcal"] == 89
    assert {"food_id", "name", "source", "energy_kcal", "protein_g", "fat_g", "carb_g", "portions"} <= set(top)
    manifest = json.loads((home / "artifacts/food_text_index/manifest.json").read_text())
    assert manifest["dim"] == 384 and manifest["rows"] == kb_meta["canonical_foods"].value


@pytest.mark.slow
@pytest.mark.skipif(not (REAL_DATA / "usda").exists(), reason="../shared/data not present")
def test_materialize_real_knowledge_base(tmp_path, monkeypatch):
    """One materialization of the real knowledge base (about 2-3 minutes on 2 cores)."""
    home, res = _materialize(tmp_path, REAL_DATA, monkeypatch)
    with duckdb.connect(str(home / "kb.duckdb"), read_only=True) as con:
        n_sr = con.execute("select count(*) from source_records where source='sr28' and food_id is not null").fetchone()[0]
        assert n_sr == 8789
        assert con.execute("select count(*) from foods").fetchone()[0] > 15000
    hits = _search_banana(home, monkeypatch)
    banana = next(h for h in hits if h["sr_ndb"] == "09040")
    assert banana["energy_kcal"] == 89 and banana["source"] == "sr28"
    assert any(p["measure"].startswith("medium") and p["gram_weight"] == 118 for p in banana["portions"])
