"""Crash-safe artifact writing and the embedding index format shared by pipelines and runtime.

An index is a folder with ``embeddings.npy`` (float32, L2-normalized rows), ``ids.json`` (row-aligned ids)
and ``manifest.json`` (model, dimension, row count, checksum). Every file is written under a temporary
name and renamed into place, so a killed run never leaves half an artifact behind.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from runtime.config import MissingInputError

# Artifact folder names under <home>/artifacts, shared by the assets that write them and the runtime.
FOOD_INDEX_NAME = "food_text_index"
RECIPE_INDEX_NAME = "recipe_text_index"
GAT_INDEX_NAME = "gat_food_embeddings"          # food rows only (Stage 1-3)
GAT_NODE_INDEX_NAME = "gat_node_embeddings"     # every node, ids "<type>:<id>" (nutrient vectors for Stage 2)
GAT_RECIPE_INDEX_NAME = "gat_recipe_embeddings"  # every recipe (Stage 4)
GAT_MODEL_NAME = "gat_model"                    # state_dict.pt, config.json, metrics.json, history.json
GRAPH_NAME = "food_graph"                       # graph.pt and manifest.json


@contextmanager
def atomic_path(final: Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``final``; rename it over ``final`` only if the block succeeds."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=suffix + ".tmp", dir=final.parent)
    os.close(fd)
    os.unlink(tmp)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, final)
    finally:
        if tmp_path.exists():
            if tmp_path.is_dir():
                shutil.rmtree(tmp_path)
            else:
                tmp_path.unlink()


def write_json(path: Path, obj: Any) -> None:
    """Write JSON atomically."""
    with atomic_path(Path(path)) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=str))


def l2_normalize(x: np.ndarray) -> np.ndarray:
    """Row-wise L2 normalization (zero rows stay zero)."""
    x = np.asarray(x, dtype=np.float32)
    norms = np.linalg.norm(x, axis=1, keepdims=True)
    return x / np.maximum(norms, 1e-12)


def matrix_checksum(x: np.ndarray) -> str:
    """SHA-256 of the matrix bytes, used to detect a stale or mismatched index."""
    return hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest()


@dataclass
class EmbeddingIndex:
    """Row-aligned ids and an L2-normalized float32 matrix, with its manifest."""

    ids: list[str]
    vectors: np.ndarray
    manifest: dict[str, Any]

    def save(self, folder: Path) -> None:
        """Write the index folder atomically (the whole folder is swapped in one rename)."""
        folder = Path(folder)
        with atomic_path(folder) as tmp:
            tmp.mkdir()
            np.save(tmp / "embeddings.npy", self.vectors.astype(np.float32))
            (tmp / "ids.json").write_text(json.dumps(self.ids))
            (tmp / "manifest.json").write_text(json.dumps(self.manifest, indent=2, sort_keys=True))
            if folder.exists():
                shutil.rmtree(folder)

    @classmethod
    def build(cls, ids: list[str], vectors: np.ndarray, **manifest: Any) -> "EmbeddingIndex":
        """Normalize ``vectors`` and compute the manifest fields that describe them."""
        if len(ids) != len(vectors):
            raise ValueError(f"{len(ids)} ids but {len(vectors)} vectors")
        mat = l2_normalize(vectors)
        man = dict(manifest)
        man.update(rows=len(ids), dim=int(mat.shape[1]) if mat.ndim == 2 else 0, checksum=matrix_checksum(mat))
        return cls(list(ids), mat, man)

    @classmethod
    def load(cls, folder: Path, what_to_run: str = "make run") -> "EmbeddingIndex":
        """Load an index folder, checking it against its manifest."""
        folder = Path(folder)
        needed = [folder / n for n in ("embeddings.npy", "ids.json", "manifest.json")]
        for p in needed:
            if not p.exists():
                raise MissingInputError(f"Index file {p} is missing; materialize it with `{what_to_run}`.")
        manifest = json.loads((folder / "manifest.json").read_text())
        vectors = np.load(folder / "embeddings.npy", mmap_mode=None)
        ids = json.loads((folder / "ids.json").read_text())
        if len(ids) != manifest.get("rows") or vectors.shape[0] != len(ids):
            raise MissingInputError(
                f"Index {folder} is stale: manifest says {manifest.get('rows')} rows, ids has {len(ids)}, "
                f"matrix has {vectors.shape[0]}; rebuild it with `{what_to_run}`."
            )
        if vectors.shape[1] != manifest.get("dim"):
            raise MissingInputError(f"Index {folder} dimension mismatch; rebuild it with `{what_to_run}`.")
        return cls(ids, vectors.astype(np.float32, copy=False), manifest)
