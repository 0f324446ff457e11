"""Crash-safe artifact writing and the embedding index format shared by pipelines and runtime.

An index is a folder with ``embeddings.npy`` (float32, L2-normalized rows), ``ids.json`` (row-aligned ids)
and ``manifest.json`` (model, dimension, row count, checksum). Every file is written under a temporary
name, flushed to disk and renamed into place, so a killed run never leaves half an artifact behind. A folder
cannot be renamed over a non-empty one, so the old folder is first renamed aside (``.<name>.previous``), the new
one renamed in, and only then the old one deleted; readers go through :func:`serving_path`, which falls back to
the previous folder if a writer was killed between the two renames. Temporary names carry the writer's process
id, and a later write of the same artifact deletes those of writers no longer running.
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


def _previous(final: Path) -> Path:
    """Where a folder artifact's previous version waits while its new version is renamed in."""
    return final.with_name(f".{final.name}.previous")


def serving_path(final: Path) -> Path:
    """The complete copy of an artifact to read: ``final``, or the previous version of a folder artifact when a
    writer was killed after moving it aside and before renaming the new one in."""
    final = Path(final)
    if not final.exists() and _previous(final).is_dir():
        return _previous(final)
    return final


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _fsync(path: Path) -> None:
    """Flush a file, or every file of a folder, and the folder itself, to disk."""
    files = [p for p in path.rglob("*") if p.is_file()] if path.is_dir() else [path]
    for f in files:
        with open(f, "rb") as fh:
            os.fsync(fh.fileno())
    _fsync_dir(path if path.is_dir() else path.parent)


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:           # a platform that cannot open folders: the rename is still atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # exists, owned by another user
        return True
    return True


def sweep_orphans(final: Path) -> list[Path]:
    """Delete the temporary copies of ``final`` left by writers that were killed (their process is gone from
    this machine: writers of one home run on one machine)."""
    final = Path(final)
    head = f".{final.name}."
    removed = []
    if not final.parent.is_dir():
        return removed
    for p in final.parent.iterdir():
        if not p.name.startswith(head) or ".tmp" not in p.name:
            continue
        pid = p.name[len(head):].split(".", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            _remove(p)
            removed.append(p)
    return removed


def _swap_in(tmp: Path, final: Path) -> None:
    """Rename ``tmp`` over ``final``; a folder goes through ``.<name>.previous`` (see the module docstring)."""
    if not tmp.is_dir():
        os.replace(tmp, final)
        _fsync_dir(final.parent)
        return
    prev = _previous(final)
    if final.exists():
        if prev.exists():     # left by a writer killed after its rename in: ``final`` is complete
            _remove(prev)
        os.rename(final, prev)
    os.rename(tmp, final)
    _fsync_dir(final.parent)
    _remove(prev)


@contextmanager
def atomic_path(final: Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``final`` (a file or a folder the block creates); flush it and rename it
    over ``final`` only if the block succeeds. ``final`` stays as it was until that rename."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    sweep_orphans(final)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.{os.getpid()}.", suffix=suffix + ".tmp", dir=final.parent)
    os.close(fd)
    os.unlink(tmp)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        _fsync(tmp_path)
        _swap_in(tmp_path, final)
    finally:
        for p in (tmp_path, tmp_path.with_name(tmp_path.name + ".wal")):    # DuckDB's journal beside its file
            if p.exists():
                _remove(p)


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
        folder = serving_path(Path(folder))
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
