"""Stage 3, food → substitutes: the foods most like a seed, by direct lookup of the seed's own vectors.

The pool is the home's available foods when the inventory holds any allowed food, else all foods; the seed is
excluded and the hard filter applies. Inside a recommendation the pool is also narrowed to what people eat as
part of a meal or a snack (Stage 2's pools): a swap for a suggested soup is another dish, not a gravy.
"""
from __future__ import annotations

import numpy as np

from runtime.context import RequestContext
from runtime.retrieval import hybrid_scores, top_k


def find_substitutes(ctx: RequestContext, food_id: str, k: int = 5,
                     edible_only: bool = False) -> tuple[list[dict], str]:
    """Stage 3: up to ``k`` substitutes of ``food_id`` and the scope searched (available or all foods);
    ``edible_only``: only foods of the meal or snack pools (the recommendation's swaps)."""
    f = ctx.foods
    if food_id not in f.pos:
        raise KeyError(f"Unknown food id {food_id!r}")
    seed = f.pos[food_id]
    ok = ctx.allowed_foods()
    if edible_only:
        ok &= f.meal_ok | f.snack_ok
    ok[seed] = False
    scope = "all_foods"
    if ctx.available:
        avail = f.mask(ctx.available) & ok
        if avail.any():
            ok, scope = avail, "available_foods"
    pool = np.flatnonzero(ok)
    if len(pool) == 0:
        return [], scope
    q_gat = f.gat[seed] if f.gat is not None else None
    s = hybrid_scores(f.text[seed], f.text, q_gat, f.gat, ctx.alpha, pool=pool)
    return [f.food_dict(int(pool[j])) | {"score": round(float(s[j]), 4)} for j in top_k(s, k)], scope
