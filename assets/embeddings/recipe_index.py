"""The recipe text index: one L2-normalized text embedding per recipe.

Three texts can be embedded (``RECIPE_TEXTS``); the measured trade-off between them and the truncation length
is in ``evaluation/text_length.py`` and the README:

* ``main`` (the default): the title and the :data:`MAIN_FOODS` heaviest grounded food phrases, heaviest first
  ("Johnnycake Bread: whole milk, all-purpose flour, cornmeal, eggs, mild-flavored molasses"); 28 tokens on average, so 64 tokens
  truncate none. Of the texts measured it ranked recipes that contain the queried foods best and fastest;
* ``foods``: the title and the distinct grounded food phrases, sorted (the text before: 48 tokens truncated a
  third of them);
* ``lines``: the title and every ingredient line as written ("title: 2 cups flour; 1 egg; ...").

Every text is built in a fixed order, so the same recipe always gives the same text and the vector cache
(:class:`runtime.text_encoder.VectorCache`) re-embeds only recipes whose text changed.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import duckdb

from assets.progress import Log, ProgressLog
from runtime.artifacts import EmbeddingIndex
from runtime.text_encoder import TextEncoder, VectorCache

RECIPE_TEXT = "main"
RECIPE_MAX_TOKENS = 64   # the main text is ~28 tokens: none is truncated, and nothing is paid for longer inputs
MAIN_FOODS = 5
_FOODS = """select r.recipe_id, r.title || ': ' || coalesce(string_agg(distinct l.food, ', ' order by l.food), '')
    from recipes r left join recipe_ingredient_lines l on l.recipe_id = r.recipe_id and l.grounded
    group by r.recipe_id, r.title order by r.recipe_id"""
_LINES = """select r.recipe_id, r.title || ': ' || coalesce(string_agg(l.raw, '; ' order by l.position), '')
    from recipes r left join recipe_ingredient_lines l on l.recipe_id = r.recipe_id and l.kind <> 'heading'
    group by r.recipe_id, r.title order by r.recipe_id"""


def _main_sql(columns: set[str]) -> str:
    """The ``main`` text's query; a recipe database without grams (or positions) ranks its foods by name."""
    weight = "sum(coalesce(grams, 0))" if "grams" in columns else "0"
    first = "min(position)" if "position" in columns else "0"
    return f"""with f as (select recipe_id, food, {weight} as g, {first} as pos
                       from recipe_ingredient_lines where grounded group by recipe_id, food),
    ranked as (select *, row_number() over (partition by recipe_id order by g desc, pos, food) as k from f)
    select r.recipe_id, r.title || ': ' || coalesce(string_agg(x.food, ', ' order by x.k), '')
    from recipes r left join (select * from ranked where k <= {MAIN_FOODS}) x on x.recipe_id = r.recipe_id
    group by r.recipe_id, r.title order by r.recipe_id"""


RECIPE_TEXTS = {"main": _main_sql, "foods": _FOODS, "lines": _LINES}
TEXT_LABELS = {"main": f"title + {MAIN_FOODS} heaviest foods", "foods": "title + grounded foods",
               "lines": "title + ingredient lines"}


def recipe_index_texts(recipe_db: Path, text: str = RECIPE_TEXT) -> tuple[list[str], list[str]]:
    """Ids and the text embedded for each recipe (see the module docstring), ordered by id."""
    if text not in RECIPE_TEXTS:
        raise ValueError(f"Unknown recipe text {text!r}; choose one of {', '.join(RECIPE_TEXTS)}.")
    with duckdb.connect(str(recipe_db), read_only=True) as con:
        sql = RECIPE_TEXTS[text]
        if callable(sql):
            sql = sql({r[0] for r in con.execute("describe recipe_ingredient_lines").fetchall()})
        rows = con.execute(sql).fetchall()
    return [r[0] for r in rows], [r[1] for r in rows]


def build_recipe_text_index(recipe_db: Path, encoder: TextEncoder, progress: bool = True,
                            log: Log | None = None, cache: VectorCache | None = None,
                            max_tokens: int = RECIPE_MAX_TOKENS, text: str = RECIPE_TEXT,
                            on_batch: Callable[[int], None] | None = None) -> EmbeddingIndex:
    """Encode every recipe of ``recipe_db`` with ``encoder``; ``progress`` shows a tqdm bar, ``log`` gets a
    line every 10 % with the rate and the time left. With ``cache``, only texts it lacks are encoded; the
    manifest says how many were (``encoded``) and how many came from the cache (``cached``)."""
    ids, texts = recipe_index_texts(recipe_db, text)
    report = ProgressLog(len(texts), "recipe text index", log, unit="recipes")

    def step(n: int) -> None:
        report.advance(n)
        if on_batch is not None:
            on_batch(n)

    misses = cache.stats["misses"] if cache is not None else 0
    vecs = encoder.encode(texts, progress=progress, max_tokens=max_tokens, cache=cache, on_batch=step)
    encoded = cache.stats["misses"] - misses if cache is not None else len(texts)
    return EmbeddingIndex.build(ids, vecs, model=encoder.model_name, text=TEXT_LABELS[text], text_kind=text,
                                max_tokens=max_tokens, encoded=int(encoded), cached=int(len(texts) - encoded))
