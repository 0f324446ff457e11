"""The MLflow tracker keeps its artifacts beside its store, never in ``./mlruns`` of the working directory."""
from __future__ import annotations

from types import SimpleNamespace

from resources import MlflowTracker
from resources.tracking import artifact_location


def test_artifact_location_beside_a_sqlite_file_else_under_the_home(tmp_path):
    assert artifact_location(f"sqlite:///{tmp_path / 'm.db'}", tmp_path / "home") == tmp_path / "m-artifacts"
    assert artifact_location(None, tmp_path / "home") == tmp_path / "home" / "artifacts"
    assert artifact_location("http://127.0.0.1:5000", tmp_path / "home") == tmp_path / "home" / "artifacts"


def test_tracker_with_a_sqlite_uri_writes_no_mlruns_in_the_cwd(tmp_path, monkeypatch):
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("NUTRI_ATLAS_HOME", str(tmp_path / "home"))
    tracker = MlflowTracker(tracking_uri=f"sqlite:///{tmp_path / 'store' / 'm.db'}", experiment="tracking-test")
    context = SimpleNamespace(has_assets_def=False, run=SimpleNamespace(run_id="dagster-run"))
    with tracker.run(context, run_name="t") as mlflow:
        mlflow.log_metric("x", 1.0)
        mlflow.log_text("hello", "note.txt")
        run_id = tracker.active_run_id()
    assert run_id and not (work / "mlruns").exists() and list(work.iterdir()) == []
    notes = list((tmp_path / "store" / "m-artifacts").rglob("note.txt"))
    assert len(notes) == 1 and notes[0].read_text() == "hello"
