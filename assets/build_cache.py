"""Content fingerprints and the content-addressed caches of the build (Dagster-free).

* :func:`file_digest` / :func:`tree_digest`: SHA-256 of files and folders, remembered per (size, mtime) in a
  small JSON beside the caches so an unchanged 100 MB artifact is not read twice.
* :func:`code_digest`: SHA-256 of the source of a module and of every project module it imports, directly or
  not (found by reading the import statements, including imports inside functions), so any edit to code an
  asset runs changes its fingerprint, and an edit elsewhere does not.
* :func:`library_versions`: the versions of the libraries whose numerics or parsing shape the artifacts.
* :class:`GroundingCache`: the grounded food and score of each ingredient phrase, keyed by the phrase and a
  context digest (knowledge base checksum, food text index checksum, encoder identity, grounder code).
* :class:`ResultCache`: pickled results (a trained GAT) under the digest of everything that made them.

The text vectors' own cache is :class:`runtime.text_encoder.VectorCache`.
"""
from __future__ import annotations

import ast
import hashlib
import json
import pickle
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable

from runtime.artifacts import atomic_path
from runtime.config import REPO_ROOT
from runtime.sqlite_cache import SqliteCache

PROJECT_PACKAGES = ("assets", "runtime", "resources", "evaluation", "pipelines")
LIBRARIES = ("numpy", "pandas", "pyarrow", "duckdb", "scipy", "scikit-learn", "torch", "torch_geometric",
             "transformers", "sentence-transformers", "tokenizers", "openpyxl")
CACHE_DIR = "cache"          # under the project home: text vectors, grounding, trained models


def digest(obj: Any) -> str:
    """SHA-256 of a JSON-serializable value in canonical form (sorted keys)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


# --------------------------------------------------------------------------- files


class DigestMemo:
    """File digests remembered by (path, size, mtime_ns) in a JSON file; a changed file is read again."""

    def __init__(self, path: Path | None) -> None:
        self.path = Path(path) if path else None
        self._memo: dict[str, list] = {}
        self._dirty = False
        if self.path and self.path.exists():
            try:
                self._memo = json.loads(self.path.read_text())
            except json.JSONDecodeError:
                self._memo = {}

    def file(self, path: Path) -> str:
        path = Path(path).resolve()
        st = path.stat()
        key = str(path)
        hit = self._memo.get(key)
        if hit and hit[0] == st.st_size and hit[1] == st.st_mtime_ns:
            return hit[2]
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        self._memo[key] = [st.st_size, st.st_mtime_ns, h.hexdigest()]
        self._dirty = True
        return h.hexdigest()

    def save(self) -> None:
        if self.path and self._dirty:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(self.path) as tmp:
                tmp.write_text(json.dumps(self._memo))
            self._dirty = False


def file_digest(path: Path, memo: DigestMemo | None = None) -> str:
    """SHA-256 of one file's bytes."""
    return (memo or DigestMemo(None)).file(path)


def tree_files(root: Path) -> list[Path]:
    """Every regular file under ``root`` (or ``root`` itself), sorted; temporary and hidden names left out."""
    root = Path(root)
    if root.is_file():
        return [root]
    if not root.exists():
        return []
    return sorted(p for p in root.rglob("*") if p.is_file() and not any(part.startswith(".") for part in
                                                                         p.relative_to(root).parts))


def tree_digest(root: Path, memo: DigestMemo | None = None) -> dict[str, str]:
    """``{relative path: sha256}`` of every file under ``root`` (``{}`` when it does not exist)."""
    root = Path(root)
    memo = memo or DigestMemo(None)
    base = root if root.is_dir() else root.parent
    return {str(p.relative_to(base)): memo.file(p) for p in tree_files(root)}


# --------------------------------------------------------------------------- code


def _module_file(name: str) -> Path | None:
    """The source file of project module ``name`` (a package's ``__init__.py``), or None if not a project one."""
    if name.split(".")[0] not in PROJECT_PACKAGES:
        return None
    base = REPO_ROOT.joinpath(*name.split("."))
    if (base / "__init__.py").exists():
        return base / "__init__.py"
    if base.with_suffix(".py").exists():
        return base.with_suffix(".py")
    return None


def _imports(path: Path, module: str) -> set[str]:
    """Project modules named by any import statement in ``path`` (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                found.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            parts = base.split(".")
            found.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
            found.update(f"{base}.{alias.name}" for alias in node.names)   # "from pkg import module"
    return {m for m in found if _module_file(m) is not None}


def code_closure(*modules: str) -> dict[str, Path]:
    """Every project module reachable from ``modules`` through imports, with its source file."""
    seen: dict[str, Path] = {}
    todo = list(modules)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        path = _module_file(name)
        if path is None:
            raise ValueError(f"{name} is not a module of this project ({', '.join(PROJECT_PACKAGES)})")
        seen[name] = path
        todo.extend(_imports(path, name) - set(seen))
    return seen


def code_digest(*modules: str) -> dict[str, str]:
    """``{repo-relative file: sha256}`` of the sources ``modules`` run (see :func:`code_closure`), plus the
    data files kept beside them (JSON, CSV … in the same folders)."""
    files: set[Path] = set(code_closure(*modules).values())
    for folder in {p.parent for p in files}:
        files.update(p for p in folder.iterdir() if p.is_file() and p.suffix not in (".py", ".pyc")
                     and not p.name.startswith("."))
    return {str(p.relative_to(REPO_ROOT)): _source_digest(p, p.stat().st_mtime_ns, p.stat().st_size)
            for p in sorted(files)}


@lru_cache(maxsize=4096)
def _source_digest(path: Path, _mtime: int, _size: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def code_version(*modules: str) -> str:
    """One short digest of :func:`code_digest` (a Dagster ``code_version`` or a cache key part)."""
    return digest(code_digest(*modules))[:16]


def library_versions() -> dict[str, str]:
    """Python and the versions of :data:`LIBRARIES` that are installed."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": ".".join(map(str, sys.version_info[:3]))}
    for name in LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            continue
    return out


def cache_dir(home: Path) -> Path:
    """The caches' folder under a project home."""
    return Path(home) / CACHE_DIR


# --------------------------------------------------------------------------- grounding


class GroundingCache(SqliteCache):
    """``(context, phrase) -> (food_id, score)`` in one SQLite file; safe for several processes."""

    SCHEMA = ("create table if not exists grounding (context text, phrase text, food_id text, score real, "
              "primary key (context, phrase)) without rowid")

    @classmethod
    def for_home(cls, home: Path) -> "GroundingCache":
        return cls(cache_dir(home) / "grounding.sqlite")

    def get_many(self, context: str, phrases: list[str]) -> dict[str, tuple[str, float]]:
        found = {phrase: (food_id, float(score)) for phrase, food_id, score in self._select_in(
            "select phrase, food_id, score from grounding where context = ? and phrase in ({marks})", phrases,
            lead=[context])}
        self._count(len(found), len(phrases))
        return found

    def put_many(self, context: str, rows: Iterable[tuple[str, str, float]]) -> None:
        with self._connect() as con:
            con.executemany("insert or replace into grounding values (?, ?, ?, ?)",
                            [(context, p, f, float(s)) for p, f, s in rows])


# --------------------------------------------------------------------------- results


class ResultCache:
    """Pickled results under ``<folder>/<key>.pkl`` (written atomically), for work worth minutes."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def get(self, key: str) -> Any | None:
        p = self.path(key)
        if not p.exists():
            return None
        try:
            with open(p, "rb") as fh:
                return pickle.load(fh)
        except (pickle.UnpicklingError, EOFError, AttributeError, ModuleNotFoundError):
            return None          # written by other code: recompute (and overwrite)

    def put(self, key: str, value: Any) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.path(key)) as tmp:
            with open(tmp, "wb") as fh:
                pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
