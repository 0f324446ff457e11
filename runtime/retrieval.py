"""The one hybrid scoring primitive every stage and benchmark calls.

``s(x) = α·cos(q_gat, x_gat) + (1−α)·cos(q_text, x_text)`` over a candidate pool. Rows of the matrices are
L2-normalized, so cosines are dot products. Where no graph embeddings are given, the graph term is absent
and the score is the text cosine alone (the caller reports that it ran text-only).
"""
from __future__ import annotations

import hashlib
import time

import numpy as np

# Cumulative time spent inside the primitive (read by the latency benchmark to report its share).
PRIMITIVE_TIMING = {"calls": 0, "seconds": 0.0}


def hybrid_scores(q_text: np.ndarray, x_text: np.ndarray, q_gat: np.ndarray | None = None,
                  x_gat: np.ndarray | None = None, alpha: float = 0.5, pool: np.ndarray | None = None) -> np.ndarray:
    """Hybrid scores of one query (1-d) or a batch of queries (2-d) against the rows of ``x_text``/``x_gat``.

    ``pool`` is an optional index array restricting the candidates; the output then has ``len(pool)``
    columns in pool order. Returns shape ``(n_queries, n_candidates)`` (or ``(n_candidates,)`` for 1-d input).
    """
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must lie in [0, 1], got {alpha}")
    t0 = time.perf_counter()
    single = q_text.ndim == 1
    qt = np.atleast_2d(q_text)
    # a large pool is cheaper to score in full and then select than to gather (copy) its rows first
    gather = pool is not None and len(pool) < 0.25 * len(x_text)
    xt = x_text[pool] if gather else x_text
    if q_gat is None or x_gat is None:
        s = qt @ xt.T
    else:
        qg = np.atleast_2d(q_gat)
        xg = x_gat[pool] if gather else x_gat
        s = alpha * (qg @ xg.T) + (1.0 - alpha) * (qt @ xt.T)
    if pool is not None and not gather:
        s = s[:, pool]
    PRIMITIVE_TIMING["calls"] += 1
    PRIMITIVE_TIMING["seconds"] += time.perf_counter() - t0
    return s[0] if single else s


def top_k(scores: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` best scores, best first (works on 1-d or row-wise on 2-d arrays)."""
    k = min(k, scores.shape[-1])
    part = np.argpartition(-scores, k - 1, axis=-1)[..., :k]
    order = np.take_along_axis(scores, part, axis=-1).argsort(axis=-1)[..., ::-1]
    return np.take_along_axis(part, order, axis=-1)


def dithered_order(scores: np.ndarray, seed: int | None, margin: float, temperature: float) -> np.ndarray:
    """Candidates best first, with the near-ties shuffled: the ones scoring within ``margin`` of the best are
    drawn without replacement with weights ``exp(score / temperature)`` (a Plackett-Luce draw), the rest follow
    by score. ``seed=None`` is the plain score order.

    Why: for the same kind of request the scorer's best few are often within its own noise of each other, and
    always showing the first one makes every answer the same. Each request (and user and day) gets its own
    seed, so the same question asked twice gets the same answer, and another question gets another of the
    equally good ones; nothing outside the margin can move ahead of anything inside it."""
    order = np.argsort(-scores, kind="stable")
    if seed is None or len(order) < 2:
        return order
    near = order[scores[order] >= scores[order[0]] - margin]
    if len(near) < 2:
        return order
    g = np.random.default_rng(seed).gumbel(size=len(near))      # Gumbel-max trick = Plackett-Luce sampling
    drawn = near[np.argsort(-(scores[near] / temperature + g), kind="stable")]
    return np.concatenate([drawn, order[len(near):]])


def request_seed(*parts: object) -> int:
    """A stable 64-bit seed from the parts of a request (user, text, meal, day)."""
    h = hashlib.sha256("\x1f".join(str(p) for p in parts).encode("utf-8")).digest()
    return int.from_bytes(h[:8], "little")
