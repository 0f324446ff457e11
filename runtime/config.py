"""Where the project keeps its data and artifacts.

Two settings, both environment variables so the pipelines, the runtime and the tests agree:

* ``NUTRI_ATLAS_HOME`` (default ``.nutri_atlas/`` in the repository root): the knowledge base
  ``kb.duckdb``, the MLflow store, the Dagster home, artifacts and ``reports/``.
* ``NUTRI_ATLAS_DATA_DIR`` (default ``../shared/data`` beside the repository): the read-only data sets.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
RECIPE_DB = "recipes.duckdb"


class MissingInputError(FileNotFoundError):
    """An input file or artifact is absent; the message says how to obtain it."""


def project_home() -> Path:
    """The project home folder (created on first use)."""
    home = Path(os.environ.get("NUTRI_ATLAS_HOME", REPO_ROOT / ".nutri_atlas")).expanduser().resolve()
    home.mkdir(parents=True, exist_ok=True)
    return home


def data_dir() -> Path:
    """The data directory holding ``usda/``, ``fndds/``, ``recipes/`` … (not created)."""
    return Path(os.environ.get("NUTRI_ATLAS_DATA_DIR", REPO_ROOT.parent / "shared" / "data")).expanduser().resolve()


@dataclass(frozen=True)
class HomeLayout:
    """Stable paths under the project home, shared by pipelines and runtime."""

    root: Path

    @classmethod
    def default(cls) -> "HomeLayout":
        return cls(project_home())

    @property
    def kb_path(self) -> Path:
        return self.root / "kb.duckdb"

    @property
    def staging(self) -> Path:
        return self.root / "staging"

    @property
    def artifacts(self) -> Path:
        return self.root / "artifacts"

    @property
    def reports(self) -> Path:
        return self.root / "reports"

    @property
    def mlflow_dir(self) -> Path:
        return self.root / "mlflow"

    @property
    def recipe_db(self) -> Path:
        return self.root / RECIPE_DB

    def index_dir(self, name: str) -> Path:
        return self.artifacts / name
