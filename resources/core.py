"""Configurable resources for paths, the DuckDB knowledge base and the text encoder.

Unset path fields fall back to ``NUTRI_ATLAS_DATA_DIR`` / ``NUTRI_ATLAS_HOME`` when used (not at import).
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import duckdb
from dagster import ConfigurableResource
from pydantic import Field

from runtime.config import HomeLayout, data_dir, project_home
from assets.build_cache import cache_dir
from runtime.text_encoder import (DEFAULT_MODEL, TextEncoder, VectorCache, get_encoder, model_checksum,
                                   resolve_model_path)


class DataSources(ConfigurableResource):
    """Where the read-only data sets live."""

    data_dir: Optional[str] = Field(default=None, description="Data directory; default NUTRI_ATLAS_DATA_DIR or ../shared/data.")

    @property
    def root(self) -> Path:
        return Path(self.data_dir).expanduser().resolve() if self.data_dir else data_dir()


class ArtifactStore(ConfigurableResource):
    """Stable artifact paths under the project home, readable by ``runtime/`` without Dagster."""

    home: Optional[str] = Field(default=None, description="Project home; default NUTRI_ATLAS_HOME or .nutri_atlas/.")

    @property
    def layout(self) -> HomeLayout:
        return HomeLayout(Path(self.home).expanduser().resolve() if self.home else project_home())

    def staging_dir(self, source: str) -> Path:
        return self.layout.staging / source


class KnowledgeBaseDB(ConfigurableResource):
    """The DuckDB knowledge base file."""

    path: Optional[str] = Field(default=None, description="kb.duckdb path; default <home>/kb.duckdb.")

    @property
    def kb_path(self) -> Path:
        return Path(self.path).expanduser().resolve() if self.path else HomeLayout.default().kb_path

    def connect(self, read_only: bool = True) -> duckdb.DuckDBPyConnection:
        return duckdb.connect(str(self.kb_path), read_only=read_only)


class TextEncoderResource(ConfigurableResource):
    """Sentence-transformers encoder, loaded offline from a local directory."""

    model: str = Field(default=DEFAULT_MODEL, description=f"'{DEFAULT_MODEL}' or a local sentence-transformers directory.")
    query_prefix: str = Field(default="", description="Instruction prepended to queries (e.g. Qwen3-Embedding).")

    def get(self) -> TextEncoder:
        return get_encoder(self.model, self.query_prefix)

    def vector_cache(self, home: Path) -> VectorCache:
        """The content-addressed vector cache under ``home`` (shared by every model: the key names the model)."""
        return VectorCache(cache_dir(home) / "text_vectors.sqlite")

    def fingerprint(self) -> dict[str, str]:
        """What the encoder's vectors depend on, without loading it: the setting, the checksum of the model's
        files and the query instruction (the build plan compares it between runs)."""
        return {"model": self.model, "checksum": model_checksum(resolve_model_path(self.model)),
                "query_prefix": self.query_prefix}
