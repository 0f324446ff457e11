"""One SQLite file as a cache that several processes share (the text-vector and the grounding caches)."""
from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Iterator, Sequence

CHUNK = 900          # bound parameters per lookup (SQLite's default limit is 999)


class SqliteCache:
    """A WAL-journalled SQLite file made on first use; writers wait for each other (up to 120 s).

    Subclasses give ``SCHEMA`` (the ``create table if not exists`` statement) and their own get/put methods;
    ``stats`` counts the hits and misses of their lookups."""

    SCHEMA = ""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.stats = {"hits": 0, "misses": 0}
        with self._connect() as con:
            con.execute(self.SCHEMA)

    def _connect(self) -> sqlite3.Connection:
        con = sqlite3.connect(self.path, timeout=120)
        con.execute("pragma journal_mode=wal")
        con.execute("pragma synchronous=normal")
        return con

    def _select_in(self, sql: str, keys: Sequence, lead: Sequence = ()) -> Iterator[tuple]:
        """Rows of ``sql`` (ending in ``in ({marks})``) for ``keys``, in chunks of ``CHUNK``; ``lead`` are the
        parameters before the list."""
        with self._connect() as con:
            for start in range(0, len(keys), CHUNK):
                chunk = list(keys[start:start + CHUNK])
                yield from con.execute(sql.format(marks=",".join("?" * len(chunk))), [*lead, *chunk])

    def _count(self, hits: int, asked: int) -> None:
        self.stats["hits"] += hits
        self.stats["misses"] += asked - hits
