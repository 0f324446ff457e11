"""A thin MLflow tracker: sets the tracking URI and opens runs tagged with the Dagster run and asset.

Every experiment it creates gets an explicit artifact location beside its store, so MLflow never falls back
to ``./mlruns`` in whatever directory the process happens to run in.
"""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Optional

from dagster import ConfigurableResource
from pydantic import Field

from runtime.config import HomeLayout

SQLITE_FILE = "sqlite:///"


def artifact_location(tracking_uri: Optional[str], mlflow_dir: Path) -> Path:
    """Where an experiment's artifacts go: beside the store file for a ``sqlite:///`` URI
    (``<dir>/<db stem>-artifacts``), else ``<mlflow_dir>/artifacts`` (the default store's folder)."""
    if tracking_uri and tracking_uri.startswith(SQLITE_FILE):
        db = Path(tracking_uri.removeprefix(SQLITE_FILE).split("?", 1)[0])
        if db.name:
            db = db.expanduser().resolve()
            return db.with_name(f"{db.stem}-artifacts")
    return mlflow_dir / "artifacts"


class MlflowTracker(ConfigurableResource):
    """MLflow tracking; default a sqlite store and artifact folder under the project home."""

    tracking_uri: Optional[str] = Field(default=None, description="Any MLflow tracking URI; default sqlite under "
                                                                  "<home>/mlflow. Artifacts go beside a sqlite "
                                                                  "file, else under <home>/mlflow/artifacts.")
    experiment: str = Field(default="nutri-atlas", description="Experiment name.")

    def _setup(self):
        import mlflow

        root = HomeLayout.default().mlflow_dir
        uri = self.tracking_uri or f"{SQLITE_FILE}{root / 'mlflow.db'}"
        artifacts = artifact_location(self.tracking_uri, root)
        artifacts.mkdir(parents=True, exist_ok=True)       # also creates the sqlite file's folder
        mlflow.set_tracking_uri(uri)
        if mlflow.get_experiment_by_name(self.experiment) is None:
            mlflow.create_experiment(self.experiment, artifact_location=artifacts.as_uri())
        mlflow.set_experiment(self.experiment)
        return mlflow

    @contextmanager
    def start(self, run_name: str, tags: Optional[dict[str, str]] = None) -> Iterator[object]:
        """Open an MLflow run outside an asset (the build's timing table); yields the ``mlflow`` module."""
        mlflow = self._setup()
        with mlflow.start_run(run_name=run_name, tags=tags or {}):
            yield mlflow

    @contextmanager
    def run(self, context, run_name: Optional[str] = None) -> Iterator[object]:
        """Open an MLflow run tagged with the Dagster run id and asset key; yields the ``mlflow`` module."""
        mlflow = self._setup()
        key = context.asset_key.to_user_string() if getattr(context, "has_assets_def", True) else ""
        tags = {"dagster.run_id": context.run.run_id, "dagster.asset_key": key}
        with mlflow.start_run(run_name=run_name or key, tags=tags):
            yield mlflow

    @staticmethod
    def active_run_id() -> str:
        import mlflow

        run = mlflow.active_run()
        return run.info.run_id if run else ""
