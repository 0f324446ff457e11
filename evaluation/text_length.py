"""The recipe text index's length trade-off, measured: Stage 4 agreement and mean cosine against time.

No recipe retrieval benchmark exists yet (HealthyFoodSubs ranks foods, not recipes), so quality is agreement
with a reference index, here the richest text at the model's full length (``lines`` at 256 tokens: the title
and every ingredient line). For a fixed, seeded set of queries built from foods (1 to 3 foods that recipes use,
pooled by the runtime's Stage 4 ``mean_query`` over the food text index), every variant ranks the same seeded
sample of recipes with the one retrieval primitive (text term only, as Stage 4's text half), and we report

* ``overlap@10``: the share of the reference's top 10 that the variant's top 10 keeps (mean over queries);
* ``mean_cos``: the mean cosine between a recipe's variant vector and its reference vector;
* ``coverage_at_10`` (a relevance proxy, not agreement): the mean share of a query's foods that each of the
  variant's top 10 recipes has among its grounded ingredients (what Stage 4 is asked for), with the paired
  bootstrap interval of its difference to the previous index (``foods`` at 48 tokens);
* ``texts_per_s``: encoder throughput on a seeded 1,024-recipe subset, median over rounds, each round timing
  every variant back to back so the ratio to the reference is taken under the same load.

``python -m evaluation.text_length --home DIR [--out evaluation/results/text_length.json]``; the home needs
``recipes.duckdb`` and the food text index. Vectors go through a :class:`runtime.text_encoder.VectorCache`
(``--cache``), so a rerun only times.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import duckdb
import numpy as np

from assets.embeddings.recipe_index import TEXT_LABELS, recipe_index_texts
from runtime.artifacts import FOOD_INDEX_NAME, EmbeddingIndex
from runtime.config import HomeLayout
from runtime.retrieval import hybrid_scores, top_k
from runtime.stages.recipes import mean_query
from runtime.text_encoder import TextEncoder, VectorCache, get_encoder

REFERENCE = ("lines", 256)
PREVIOUS = ("foods", 48)          # the index's text and length before this study
VARIANTS = [("lines", 256), ("lines", 128), ("lines", 64), ("foods", 256), ("foods", 128), ("foods", 64),
            ("foods", 48), ("main", 64), ("main", 32)]


def food_queries(recipe_db: Path, food_ids: list[str], n: int, seed: int) -> list[list[int]]:
    """``n`` seeded queries of 1-3 food rows, drawn from the foods grounded in at least 5 recipes."""
    with duckdb.connect(str(recipe_db), read_only=True) as con:
        used = con.execute("""select food_id from recipe_ingredient_lines where grounded and food_id is not null
                              group by food_id having count(distinct recipe_id) >= 5 order by food_id""").fetchall()
    pos = {f: i for i, f in enumerate(food_ids)}
    pool = [pos[f] for (f,) in used if f in pos]
    rng = np.random.default_rng(seed)
    return [sorted(rng.choice(pool, size=int(rng.integers(1, 4)), replace=False).tolist()) for _ in range(n)]


def recipe_foods(recipe_db: Path, recipe_ids: list[str], food_ids: list[str]) -> list[set[int]]:
    """The grounded food rows of each recipe."""
    with duckdb.connect(str(recipe_db), read_only=True) as con:
        rows = con.execute("""select distinct recipe_id, food_id from recipe_ingredient_lines
                              where grounded and food_id is not null""").fetchall()
    pos, rpos = {f: i for i, f in enumerate(food_ids)}, {r: i for i, r in enumerate(recipe_ids)}
    out: list[set[int]] = [set() for _ in recipe_ids]
    for r, f in rows:
        if r in rpos and f in pos:
            out[rpos[r]].add(pos[f])
    return out


def coverage_per_query(ranks: np.ndarray, queries: list[list[int]], foods: list[set[int]], k: int = 10) -> np.ndarray:
    """Per query: the mean share of its foods found among the grounded ingredients of each top-``k`` recipe."""
    return np.array([np.mean([len(set(q) & foods[j]) / len(q) for j in row[:k]]) for row, q in zip(ranks, queries)])


def paired_ci(a: np.ndarray, b: np.ndarray, seed: int = 1, n: int = 2000) -> tuple[float, float, float]:
    """Mean of ``a - b`` over the same queries and its 95 % bootstrap interval."""
    d = a - b
    rng = np.random.default_rng(seed)
    boots = [d[rng.integers(0, len(d), len(d))].mean() for _ in range(n)]
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return float(d.mean()), float(lo), float(hi)


def overlap_at(ref: np.ndarray, other: np.ndarray, k: int = 10) -> float:
    """Mean share of each row's top-``k`` in ``ref`` that is in ``other``'s top-``k``."""
    return float(np.mean([len(set(a[:k]) & set(b[:k])) / k for a, b in zip(ref, other)]))


def token_counts(encoder: TextEncoder, texts: list[str]) -> np.ndarray:
    tok = encoder._model.tokenizer
    return np.array([len(ids) for ids in tok(texts, add_special_tokens=True)["input_ids"]])


def throughput(encoder: TextEncoder, variants: dict[tuple[str, int], list[str]], rounds: int) -> dict:
    """Texts per second of every variant, each round timing all of them back to back (no cache)."""
    times: dict[tuple[str, int], list[float]] = {v: [] for v in variants}
    for _ in range(rounds):
        for (kind, length), texts in variants.items():
            t0 = time.perf_counter()
            encoder.encode(texts, max_tokens=length)
            times[(kind, length)].append(len(texts) / (time.perf_counter() - t0))
    return times


def evaluate(home: Path, cache: Path, sample: int = 10_000, queries: int = 500, timing: int = 1024,
             rounds: int = 3, seed: int = 0, batch_size: int | None = None) -> dict:
    """Every variant of :data:`VARIANTS` against :data:`REFERENCE` (see the module docstring)."""
    layout = HomeLayout(home)
    encoder = get_encoder()
    if batch_size:
        encoder.batch_size = batch_size
    texts = {k: recipe_index_texts(layout.recipe_db, k) for k in TEXT_LABELS}
    ids = texts["lines"][0]
    assert all(t[0] == ids for t in texts.values()), "recipe texts must share one id order"
    rng = np.random.default_rng(seed)
    rows = np.sort(rng.choice(len(ids), size=min(sample, len(ids)), replace=False))
    food = EmbeddingIndex.load(layout.index_dir(FOOD_INDEX_NAME))
    qrows = food_queries(layout.recipe_db, food.ids, queries, seed)
    q = np.stack([mean_query(food.vectors, np.array(r)) for r in qrows])
    store = VectorCache(cache)
    ingredients = recipe_foods(layout.recipe_db, [ids[i] for i in rows], food.ids)
    vecs, ranks, tokens, coverage = {}, {}, {}, {}
    for kind, length in VARIANTS:
        batch = [texts[kind][1][i] for i in rows]
        t0 = time.perf_counter()
        vecs[(kind, length)] = encoder.encode(batch, max_tokens=length, cache=store)
        print(f"{kind}@{length}: {len(batch):,} texts ready in {time.perf_counter() - t0:.0f} s", flush=True)
        ranks[(kind, length)] = top_k(hybrid_scores(q, vecs[(kind, length)]), 10)
        coverage[(kind, length)] = coverage_per_query(ranks[(kind, length)], qrows, ingredients)
        if kind not in tokens:
            tokens[kind] = token_counts(encoder, batch)
    sub = rng.choice(len(rows), size=min(timing, len(rows)), replace=False)
    timed = {v: [texts[v[0]][1][rows[i]] for i in sub] for v in VARIANTS}
    encoder.encode(timed[REFERENCE][:64], max_tokens=REFERENCE[1])                    # warm-up
    rates = throughput(encoder, timed, rounds)
    ref_rate = rates[REFERENCE]
    out = []
    for v in VARIANTS:
        kind, length = v
        ratio = statistics.median(r / b for r, b in zip(rates[v], ref_rate))
        rate = statistics.median(rates[v])
        out.append({"text": kind, "label": TEXT_LABELS[kind], "max_tokens": length,
                    "truncated_share": round(float(np.mean(tokens[kind] > length)), 4),
                    "mean_tokens": round(float(np.mean(np.minimum(tokens[kind], length))), 1),
                    "overlap_at_10": round(overlap_at(ranks[REFERENCE], ranks[v]), 4),
                    "overlap_at_10_vs_foods_256": round(overlap_at(ranks[("foods", 256)], ranks[v]), 4),
                    "mean_cos": round(float(np.mean(np.sum(vecs[v] * vecs[REFERENCE], axis=1))), 4),
                    "coverage_at_10": round(float(coverage[v].mean()), 4),
                    "coverage_minus_previous_ci95": [round(x, 4) for x in paired_ci(coverage[v], coverage[PREVIOUS])],
                    "overlap_at_10_vs_previous": round(overlap_at(ranks[PREVIOUS], ranks[v]), 4),
                    "texts_per_s": round(rate, 1), "speed_vs_reference": round(ratio, 2),
                    "rates_per_round": [round(r, 1) for r in rates[v]],
                    "full_corpus_min_at_this_rate": round(len(ids) / rate / 60, 1)})
    import torch

    return {"reference": {"text": REFERENCE[0], "max_tokens": REFERENCE[1]},
            "previous": {"text": PREVIOUS[0], "max_tokens": PREVIOUS[1]}, "recipes": len(ids),
            "sample": len(rows), "queries": len(qrows), "timing_texts": len(sub), "rounds": rounds, "seed": seed,
            "batch_size": encoder.batch_size, "torch_threads": torch.get_num_threads(),
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", ""), "load_avg": os.getloadavg(),
            "model": encoder.model_name, "variants": out}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evaluation.text_length", description=__doc__.split("\n")[0])
    p.add_argument("--home", type=Path, default=None, help="Project home (default NUTRI_ATLAS_HOME).")
    p.add_argument("--cache", type=Path, default=None, help="Vector cache file (default <home>/cache/...).")
    p.add_argument("--sample", type=int, default=10_000)
    p.add_argument("--queries", type=int, default=500)
    p.add_argument("--timing", type=int, default=1024)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--batch-size", type=int, default=None)
    p.add_argument("--out", type=Path, default=None)
    a = p.parse_args(argv)
    home = a.home or HomeLayout.default().root
    report = evaluate(home, a.cache or home / "cache" / "text_length_vectors.sqlite", a.sample, a.queries, a.timing,
                      a.rounds, batch_size=a.batch_size)
    text = json.dumps(report, indent=2)
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(text + "\n")
    for v in report["variants"]:
        print(f"{v['text']:>6}@{v['max_tokens']:<4} overlap@10 {v['overlap_at_10']:.3f}  cos {v['mean_cos']:.3f}  "
              f"coverage@10 {v['coverage_at_10']:.3f}  "
              f"{v['texts_per_s']:6.1f} texts/s  x{v['speed_vs_reference']:.2f}  "
              f"truncated {v['truncated_share']:.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
