"""The one hybrid scoring primitive every stage and benchmark calls.

``s(x) = α·cos(q_gat, x_gat) + (1−α)·cos(q_text, x_text)`` over a candidate pool. Rows of the matrices are
L2-normalized, so cosines are dot products. Where no graph embeddings are given, the graph term is absent
and the score is the text cosine alone (the caller reports that it ran text-only).
"""
from __future__ import annotations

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
