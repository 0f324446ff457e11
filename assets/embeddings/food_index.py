"""The food text index: one L2-normalized text embedding per canonical food, aligned with its id."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import duckdb

from runtime.artifacts import EmbeddingIndex
from runtime.text_encoder import TextEncoder, VectorCache


def food_index_texts(kb_path: Path) -> tuple[list[str], list[str]]:
    """Ids and the text embedded for each canonical food (its name), in a stable order."""
    with duckdb.connect(str(kb_path), read_only=True) as con:
        rows = con.execute("select food_id, name from foods order by food_id").fetchall()
    return [r[0] for r in rows], [r[1] for r in rows]


def build_food_text_index(kb_path: Path, encoder: TextEncoder, kb_checksum: str = "",
                          cache: VectorCache | None = None, progress: bool = True,
                          on_batch: Callable[[int], None] | None = None) -> EmbeddingIndex:
    """Encode every canonical food name with ``encoder`` (with ``cache``, only names it lacks)."""
    ids, texts = food_index_texts(kb_path)
    misses = cache.stats["misses"] if cache is not None else 0
    vecs = encoder.encode(texts, progress=progress, cache=cache, on_batch=on_batch)
    encoded = cache.stats["misses"] - misses if cache is not None else len(texts)
    return EmbeddingIndex.build(ids, vecs, model=encoder.model_name, text="name", kb_checksum=kb_checksum,
                                encoded=int(encoded), cached=int(len(texts) - encoded))
