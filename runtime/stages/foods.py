"""Stage 2, nutrient gap → foods: rank a meal-appropriate pool against the meal target.

The text query is a prose description of the target; the graph query is the magnitude-weighted blend of the
nutrient nodes' GAT vectors. Score = hybrid + γ·macro_match (γ = 0.5) + β·(p − 0.5) from the preference memory
(+ a small bonus for liked words) + the plate term: the MyPlate groups the day is still short of
(``runtime.food_groups``; after oatmeal and an apple, grains and fruit are covered and protein foods, vegetables
and dairy lead). The list is built as a plate: one food per family, and each pick lowers what its group still
needs, so five foods spread over the groups instead of five kinds of chicken.
"""
from __future__ import annotations

import numpy as np

from runtime.context import RequestContext
from runtime.filters import wanted_rows, words_rx
from runtime.food_groups import GROUPS, group_need
from runtime.retrieval import dithered_order, hybrid_scores, request_seed
from runtime.targets import MEAL_SHARES, MealTarget

GAMMA = 0.5          # macro-match weight (the paper's γ)
BETA = 0.2           # preference weight on p − 0.5
LIKE_BONUS = 0.20   # a food the person says they like (soft, but visible)
WANTED_BONUS = 0.30  # a food the ask names ("dinner ideas with chicken")
W_MEAL = 0.08        # × log-lift of the food's recipes carrying the meal's tags (clipped to ±1): meal plausibility
W_POPULAR = 0.15     # × how many recipes of the meal use the food (0..1): what people cook for it, not obscure entries
EMPHASIS_PROSE = {"high-protein": "high in protein", "low-carb": "low in carbohydrate", "high-fiber": "high in fiber",
                  "low-fat": "low in fat", "light": "low in calories"}
W_EATEN = 0.30       # × (cosine to the most similar food eaten today − 0.5)⁺: complement the day, don't repeat it
MMR_LAMBDA = 0.7     # diversity re-rank: λ·score − (1 − λ)·max cosine to the foods already chosen
MMR_POOL = 72        # candidates the diversity re-rank chooses from
W_PLATE = 0.25       # × the food's group shares · what the meal still needs of each group (0..1)
PLATE_PER_GROUP = 12  # candidate families per MyPlate group (and as many ungrouped) for the plate pick
# variety, at every Stage 2 pick: the candidates within DITHER_MARGIN of the best are drawn with weights exp(score / DITHER_TEMPERATURE),
# seeded by the user, the request and the day. Chosen on the request benchmark's dev part (mean top-recipe hybrid
# score 0.495 -> 0.473 for distinct top recipes 0.45 -> 0.60; `nutri-atlas bench requests --no-variety` is the
# plain order)
DITHER_MARGIN, DITHER_TEMPERATURE = 0.15, 0.04
PLATE_FILL = 0.6     # a pick lowers its groups' need by this much (the next pick leans on another group)
LOW_CARB_TARGET_SHARE = 0.26   # a target whose carbohydrate share is inside the low-carb band (ADA: < 26 %)
LOW_CARB_FOOD_SHARE = 0.30     # ... draws on foods with at most this carbohydrate share of energy
LOW_CARB_VEG_G_100G = 10.0     # or vegetables with at most this much carbohydrate per 100 g
DAILY_VALUES = {"energy_kcal": 2000.0, "protein_g": 50.0, "fat_g": 78.0, "carb_g": 275.0, "fiber_g": 28.0}  # FDA DVs
# a high-fiber ask: a food scores W_FIBER × its fibre per serving over HIGH_FIBER_G (capped at 1), FDA's "high in
# fiber" claim (20 % of the 28 g daily value per serving, 21 CFR 101.54); the text query's "high in fiber" alone had
# ranked lactose-free milk and yellow rice first
HIGH_FIBER_G = 5.6
W_FIBER = 0.30


def macro_match(p: np.ndarray, f: np.ndarray, c: np.ndarray, target: tuple[float, float, float]) -> np.ndarray:
    """1 − ½·L1 distance between each item's protein/fat/carb energy shares and the target's (0..1)."""
    e = 4 * p + 9 * f + 4 * c
    safe = np.where(e > 0, e, 1.0)
    shares = np.stack([4 * p / safe, 9 * f / safe, 4 * c / safe], axis=1)
    d = np.abs(shares - np.asarray(target)[None, :]).sum(axis=1)
    return np.where(e > 0, 1.0 - 0.5 * d, 0.0)


GROUP_PROSE = {"fruit": "fruit", "vegetables": "vegetables", "grains": "grains", "protein": "protein foods",
               "dairy": "dairy"}


def target_prose(target: MealTarget, emphasis: list[str], wanted: list[str] = (), diets: set[str] = frozenset(),
                 need: np.ndarray | None = None) -> str:
    """The text side of the target: the meal, the groups the day is short of (when some are covered), the
    emphasis, the diet and the ingredients the ask wants. Amounts are left to the macro-match term and the graph
    side (digits in a text query match food names that carry numbers, such as "12 grams protein per 8 ounce", not
    foods that fit the amounts)."""
    short = []
    if need is not None and need.min() < 0.5:             # some group is covered today: name what is not
        short = [GROUP_PROSE[GROUPS[g]] for g in np.argsort(-need) if need[g] >= 0.5]
    parts = [f"{target.course or target.meal} food" + (f" with {' and '.join(short)}" if short else ""),
             *(EMPHASIS_PROSE.get(e, e) for e in emphasis),
             *sorted(d.replace("_", " ") for d in diets), *wanted]
    if target.diet == "low_carb":
        parts.append("low carbohydrate")
    return ", ".join(parts)


def target_queries(ctx: RequestContext, target: MealTarget,
                   need: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The target encoded twice: prose for the text side (with the plate's ``need``, default
    :func:`plate_need`), nutrient-node blend for the graph side."""
    need = plate_need(ctx, target) if need is None else need
    prose = target_prose(target, ctx.emphasis, [*ctx.wanted, *sorted(ctx.cons.likes)],
                         ctx.cons.restrictions & {"vegan", "vegetarian", "pescatarian"}, need)
    q_text = ctx.encoder.encode([prose], query=True)[0]
    nv = ctx.foods.nutrient_vectors
    if not nv or ctx.foods.gat is None:
        return q_text, None
    w = {k: getattr(target, k) / DAILY_VALUES[k] for k in DAILY_VALUES if k in nv}
    blend = sum(w[k] * nv[k] for k in w)
    return q_text, blend / max(np.linalg.norm(blend), 1e-9)


def food_pool(ctx: RequestContext, target: MealTarget) -> np.ndarray:
    """Rows Stage 2 may suggest: the meal (or snack) pool under the hard filter, foods that recipes use (or of a
    family they use) or FNDDS foods as eaten, narrowed to what the home has when the request asks for it and the
    home has any such food."""
    f = ctx.foods
    base = f.pool_for(target.course or target.meal) & ctx.allowed_foods()
    if ctx.recipes is not None:     # what people eat: an FNDDS food as eaten, or an ingredient some recipe uses
        used = ctx.recipes.food_popularity > 0     # by its family too: cooked chicken counts
        base &= used | np.array([str(x).startswith("fndds") for x in f.sources])
    if target.macro_fractions()[2] <= LOW_CARB_TARGET_SHARE:     # a low-carb meal is built of low-carb foods
        low = low_carb_foods(f)
        if (base & low).any():
            base = base & low
    if ctx.from_home and ctx.available:
        avail = f.mask(ctx.available)
        if (base & avail).any():
            base = base & avail
    return np.flatnonzero(base)


def low_carb_foods(f) -> np.ndarray:
    """Foods fit for a low-carb plate: carbohydrate at most :data:`LOW_CARB_FOOD_SHARE` of their energy, or mainly
    a vegetable with at most :data:`LOW_CARB_VEG_G_100G` g per 100 g (broccoli is carbohydrate by energy, not by
    amount). A lasagna, jambalaya or a granola bar is neither."""
    c = f.col
    p, fat, carb = f.per100[:, c["protein_g"]], f.per100[:, c["fat_g"]], f.per100[:, c["carb_g"]]
    e = np.maximum(4 * p + 9 * fat + 4 * carb, 1e-9)
    veg = f.groups[:, GROUPS.index("vegetables")] >= 0.5
    return (4 * carb / e <= LOW_CARB_FOOD_SHARE) | (veg & (carb <= LOW_CARB_VEG_G_100G))


def rank_foods(ctx: RequestContext, target: MealTarget, k: int = 5, plain_out: list[int] | None = None,
               plain_k: int | None = None) -> list[dict]:
    """Stage 2: the top-k foods for ``target``: one per food family, none of a family already eaten today,
    chosen by maximal marginal relevance so the list is varied. ``plain_out`` receives the rows the same
    ranking chooses without the request's draw among near-ties (Stage 4's anchors), from the same scores:
    ``plain_k`` of them (default ``k``)."""
    f = ctx.foods
    pool = food_pool(ctx, target)
    if len(pool) == 0:
        return []
    need = plate_need(ctx, target)
    q_text, q_gat = target_queries(ctx, target, need)
    s = hybrid_scores(q_text, f.text, q_gat, f.gat if q_gat is not None else None, ctx.alpha, pool=pool)
    c = f.col
    mm = macro_match(f.per100[pool, c["protein_g"]], f.per100[pool, c["fat_g"]], f.per100[pool, c["carb_g"]],
                     target.macro_fractions())
    pref = ctx.preference_row()[pool]
    like = _name_bonus(f.names, pool, ctx.cons.likes, LIKE_BONUS)
    if ctx.wanted:           # a food the ask names, every word of it ("chicken thighs": "Chicken, thigh, …")
        names = [f.names[i] for i in pool]
        like = like + WANTED_BONUS * np.clip(sum(wanted_rows(names, w, f.allergen[pool]).astype(float)
                                                 for w in ctx.wanted), 0, 1)
    if "high-fiber" in ctx.emphasis:
        fiber = f.per100[pool, c["fiber_g"]] * f.serving_grams[pool] / 100.0
        like = like + W_FIBER * np.clip(fiber / HIGH_FIBER_G, 0.0, 1.0)
    prior = 0.0
    if ctx.recipes is not None:
        prior = (W_MEAL * np.clip(ctx.recipes.food_meal_lift[target.meal][pool], -1.0, 1.0)
                 + W_POPULAR * ctx.recipes.food_meal_popularity[target.meal][pool])
    eaten = 0.0
    if ctx.eaten_rows:
        eaten = W_EATEN * np.clip((f.text[pool] @ f.text[ctx.eaten_rows].T).max(axis=1) - 0.5, 0.0, None)
    total = s + GAMMA * mm + BETA * (pref - 0.5) + like + prior - eaten
    chosen = mmr_select(ctx, pool, total, k, need)
    if plain_out is not None:
        seed, ctx.variety_seed = ctx.variety_seed, None
        try:
            n = plain_k or k
            plain_out += [int(pool[j]) for j in (mmr_select(ctx, pool, total, n, need)
                                                 if seed is not None or n != k else chosen)]
        finally:
            ctx.variety_seed = seed
    groups = f.groups[pool]
    return [f.food_dict(int(pool[j])) | {"score": round(float(total[j]), 4), "hybrid": round(float(s[j]), 4),
                                         "macro_match": round(float(mm[j]), 4), "preference": round(float(pref[j]), 3),
                                         "group": _group_name(groups[j])}
            for j in chosen]


def plate_need(ctx: RequestContext, target: MealTarget) -> np.ndarray:
    """What this meal should bring of each MyPlate group, given the groups eaten today (all 1 when nothing was).
    A snack is not a plate: its need is flat."""
    eaten = ctx.eaten_group_grams if ctx.eaten_group_grams is not None else np.zeros(len(GROUPS))
    if target.meal == "snack":
        return np.full(len(GROUPS), 0.5)
    return group_need(eaten, MEAL_SHARES[target.meal], target.daily_energy_kcal or 2000.0)


def _group_name(shares: np.ndarray) -> str | None:
    return GROUPS[int(np.argmax(shares))] if shares.max() > 0 else None


def _name_bonus(names: list[str], pool: np.ndarray, words: set[str], bonus: float) -> np.ndarray | float:
    rx = words_rx(words)
    return np.array([bonus if rx.search(names[i]) else 0.0 for i in pool]) if rx else 0.0


def mmr_select(ctx: RequestContext, pool: np.ndarray, total: np.ndarray, k: int,
               need: np.ndarray | None = None) -> list[int]:
    """Positions in ``pool`` chosen greedily by maximal marginal relevance over the best ``MMR_POOL``, one per
    food family and none of the families eaten today; with ``need`` (per MyPlate group) each pick also scores
    ``W_PLATE`` × its groups' remaining need, which the pick then lowers."""
    f = ctx.foods
    groups = f.groups[pool]
    need = np.ones(len(GROUPS)) if need is None else np.asarray(need, dtype=float).copy()
    order = [int(j) for j in np.argsort(-(total + W_PLATE * (groups @ need)))]   # cut on the day's needs
    families, cand = set(ctx.eaten_families), []
    main = np.where(groups.max(axis=1) > 0, groups.argmax(axis=1), len(GROUPS))
    per_group = np.zeros(len(GROUPS) + 1, dtype=int)
    for j in order:                      # the best candidates of each new family, a few of every group
        fam = f.family[pool[j]]
        if fam not in families and per_group[main[j]] < PLATE_PER_GROUP:
            families.add(fam)
            cand.append(j)
            per_group[main[j]] += 1
        if len(cand) == MMR_POOL:
            break
    chosen: list[int] = []
    seed = None if ctx.variety_seed is None else request_seed(ctx.variety_seed, "foods")
    while cand and len(chosen) < k:
        value = total[cand] + W_PLATE * (groups[cand] @ need)
        if chosen:
            sim = f.text[pool[cand]] @ f.text[pool[chosen]].T
            value = MMR_LAMBDA * value - (1 - MMR_LAMBDA) * sim.max(axis=1)
        # every pick: near-ties drawn with the request's seed (one draw per place), so two requests with
        # nearly the same target get different plates rather than the same five foods
        pick_seed = None if seed is None else request_seed(seed, len(chosen))
        best = int(dithered_order(value, pick_seed, DITHER_MARGIN, DITHER_TEMPERATURE)[0])
        j = cand.pop(best)
        chosen.append(j)
        need = np.clip(need - PLATE_FILL * groups[j], 0.0, None)
    return chosen
