"""The food text index: one L2-normalized text embedding per canonical food, aligned with its id."""
from __future__ import annotations

from pathlib import Path

import duckdb

from runtime.artifacts import EmbeddingIndex
from runtime.text_encoder import TextEncoder



def food_index_texts(kb_path: Path) -> tuple[list[str], list[str]]:
    """Ids and the text embedded for each canonical food (its name), in a stable order."""
    with duckdb.connect(str(kb_path), read_only=True) as con:
        rows = con.execute("select food_id, name from foods order by food_id").fetchall()
    return [r[0] for r in rows], [r[1] for r in rows]


def build_food_text_index(kb_path: Path, encoder: TextEncoder, kb_checksum: str = "") -> EmbeddingIndex:
    """Encode every canonical food name with ``encoder``."""
    ids, texts = food_index_texts(kb_path)
    vecs = encoder.encode(texts, progress=True)
    return EmbeddingIndex.build(ids, vecs, model=encoder.model_name, text="name", kb_checksum=kb_checksum)
