"""A thin MLflow tracker: sets the tracking URI and opens runs tagged with the Dagster run and asset."""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator, Optional

from dagster import ConfigurableResource
from pydantic import Field

from runtime.config import HomeLayout


class MlflowTracker(ConfigurableResource):
    """MLflow tracking; default a sqlite store and artifact folder under the project home."""

    tracking_uri: Optional[str] = Field(default=None, description="Any MLflow tracking URI; default sqlite under <home>/mlflow.")
    experiment: str = Field(default="nutri-atlas", description="Experiment name.")

    def _setup(self):
        import mlflow

        root = HomeLayout.default().mlflow_dir
        root.mkdir(parents=True, exist_ok=True)
        uri = self.tracking_uri or f"sqlite:///{root / 'mlflow.db'}"
        mlflow.set_tracking_uri(uri)
        if mlflow.get_experiment_by_name(self.experiment) is None:
            artifacts = None if self.tracking_uri else (root / "artifacts").as_uri()
            mlflow.create_experiment(self.experiment, artifact_location=artifacts)
        mlflow.set_experiment(self.experiment)
        return mlflow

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
