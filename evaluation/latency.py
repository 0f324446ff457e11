"""End-to-end recommend latency (no LLM) over varied requests, with the hybrid primitive's share and RSS.

Requests are built from templates × meals × foods × emphasis × allergies (seeded), so the set is varied but
reproducible. The first few requests warm caches and are excluded (``warmup``). Timings are wall-clock
``perf_counter`` per request; the primitive's share is its cumulative time over the total.
"""
from __future__ import annotations

import resource
import time

import numpy as np

from runtime import retrieval

FOODS = ["oatmeal and an apple", "two eggs and toast", "a bowl of cereal with milk", "a banana", "yogurt with berries",
         "a turkey sandwich", "rice and beans", "a cup of coffee and a bagel", "pancakes with syrup",
         "a salad with chicken", "120 g rice and broccoli", "a slice of pizza", "a smoothie", "two slices of avocado toast"]
MEALS = ["breakfast", "lunch", "dinner"]
ASKS = ["suggest a {meal}", "what should I eat for {meal}?", "suggest a high-protein {meal}", "suggest a light {meal}",
        "suggest a high-protein snack I can grab from the kitchen", "recommend a low-carb {meal}"]
ALLERGIES = [[], [], ["peanut"], ["gluten"], ["milk"], ["shellfish", "tree nuts"]]


def make_requests(n: int = 200, seed: int = 0) -> list[tuple[str, list[str]]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        eaten_meal = MEALS[int(rng.integers(0, 2))]
        want = MEALS[MEALS.index(eaten_meal) + 1]
        ask = ASKS[int(rng.integers(0, len(ASKS)))].format(meal=want)
        text = f"I had {FOODS[int(rng.integers(0, len(FOODS)))]} for {eaten_meal}, {ask}" if rng.random() < 0.8 else \
            ask[0].upper() + ask[1:]
        out.append((text, ALLERGIES[int(rng.integers(0, len(ALLERGIES)))]))
    return out


def run_latency(assistant, n: int = 200, warmup: int = 5, seed: int = 0, query_cache: bool = True) -> dict[str, float]:
    """p50/p95/mean latency in ms, the primitive's share, and resident memory of the loaded runtime.

    ``query_cache=False`` disables the encoder's query cache (every mention and target is encoded afresh),
    the cold-path figure; with it on, repeated mentions are served from the cache (its hit rate is reported)."""
    enc = assistant.encoder
    saved = enc.query_cache
    enc.query_cache = enc.query_cache if query_cache else 0
    enc._cache.clear()
    try:
        return _measure(assistant, n, warmup, seed)
    finally:
        enc.query_cache = saved


def run_latency_report(assistant, n: int = 200, load_s: float | None = None) -> dict:
    """Cold (query cache off) and cached runs in one flat dict, with the targets beside them."""
    out = {"load_s": load_s} if load_s is not None else {}
    out.update({f"cold.{k}": v for k, v in run_latency(assistant, n=n, query_cache=False).items()})
    out.update({f"cached.{k}": v for k, v in run_latency(assistant, n=n, query_cache=True).items()})
    return out | {"target.p50_ms": 50.0, "target.p95_ms": 150.0, "target.rss_gb": 1.5}


def _measure(assistant, n: int, warmup: int, seed: int) -> dict[str, float]:
    reqs = make_requests(n + warmup, seed)
    for text, allergies in reqs[:warmup]:
        assistant.recommend(text, allergies=allergies, record=False)
    retrieval.PRIMITIVE_TIMING.update(calls=0, seconds=0.0)
    stats = assistant.encoder.cache_stats
    stats.update(hits=0, misses=0)
    lat = []
    for text, allergies in reqs[warmup:]:
        t0 = time.perf_counter()
        assistant.recommend(text, allergies=allergies, record=False)
        lat.append(time.perf_counter() - t0)
    lat_ms = 1000 * np.array(lat)
    prim = retrieval.PRIMITIVE_TIMING
    return {"requests": float(n), "p50_ms": float(np.percentile(lat_ms, 50)), "p95_ms": float(np.percentile(lat_ms, 95)),
            "mean_ms": float(lat_ms.mean()), "max_ms": float(lat_ms.max()),
            "primitive_share": float(prim["seconds"] / max(lat_ms.sum() / 1000, 1e-9)),
            "primitive_calls_per_request": float(prim["calls"] / n),
            "query_cache_hit_rate": float(stats["hits"] / max(stats["hits"] + stats["misses"], 1)),
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
            "current_rss_gb": current_rss_gb()}


def current_rss_gb() -> float:
    """Resident set size now (Linux ``/proc``), in GB."""
    try:
        with open("/proc/self/statm") as fh:
            pages = int(fh.read().split()[1])
        return pages * resource.getpagesize() / 1e9
    except OSError:
        return float("nan")
