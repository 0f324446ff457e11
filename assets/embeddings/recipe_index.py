"""The recipe text index: one L2-normalized text embedding per recipe (title + grounded ingredient names)."""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import duckdb

from assets.progress import Log, ProgressLog
from runtime.artifacts import EmbeddingIndex
from runtime.text_encoder import TextEncoder

RECIPE_MAX_TOKENS = 48   # title and the first ingredients; longer inputs cost time and add little
RECIPE_TEXTS = """select r.recipe_id, r.title || ': ' || coalesce(string_agg(distinct l.food, ', '), '')
    from recipes r left join recipe_ingredient_lines l on l.recipe_id = r.recipe_id and l.grounded
    group by r.recipe_id, r.title order by r.recipe_id"""


def recipe_index_texts(recipe_db: Path) -> tuple[list[str], list[str]]:
    """Ids and the text embedded for each recipe ("title: food, food, ..."), ordered by id."""
    with duckdb.connect(str(recipe_db), read_only=True) as con:
        rows = con.execute(RECIPE_TEXTS).fetchall()
    return [r[0] for r in rows], [r[1] for r in rows]


def build_recipe_text_index(recipe_db: Path, encoder: TextEncoder, progress: bool = True,
                            log: Log | None = None) -> EmbeddingIndex:
    """Encode every recipe of ``recipe_db`` with ``encoder``; ``progress`` shows a tqdm bar, ``log`` gets a
    line every 10 % with the rate and the time left."""
    ids, texts = recipe_index_texts(recipe_db)
    with _batch_progress(encoder, len(texts), log):
        vecs = encoder.encode(texts, progress=progress, max_tokens=RECIPE_MAX_TOKENS)
    return EmbeddingIndex.build(ids, vecs, model=encoder.model_name, text="title + ingredients",
                                max_tokens=RECIPE_MAX_TOKENS)


@contextmanager
def _batch_progress(encoder: TextEncoder, total: int, log: Log | None) -> Iterator[None]:
    """Count encoded texts batch by batch through a forward hook on the encoder's model.

    The encoder takes no progress callback, and encoding in chunks would change the batches and so the last
    bits of the vectors; the hook only observes, so the vectors are those of one plain ``encode`` call."""
    model = getattr(encoder, "_model", None)
    if log is None or not hasattr(model, "register_forward_hook"):
        yield
        return
    report = ProgressLog(total, "recipe text index", log, unit="recipes")
    handle = model.register_forward_hook(lambda _m, _args, out: report.advance(len(out["sentence_embedding"])))
    try:
        yield
    finally:
        handle.remove()
