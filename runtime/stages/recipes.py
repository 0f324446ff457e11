"""Stage 4, foods → recipes under the five-tier relaxation cascade.

The recommended foods' vectors are pooled into a mean query; recipes are narrowed by meal-type tag and the hard
filter, hybrid-ranked, and re-scored with ingredient overlap, pantry share, missing share, macro share, energy
fit and liked cuisine. The cascade (strict → drop_macros → loosen_overlap → drop_overlap → drop_dislikes) fills the
k places tier by tier, so a stricter tier's recipes always come first and a looser tier is used only for places
the stricter ones could not fill; inside a relaxed tier, recipes that miss fewer of the nutrition conditions
(energy, carbohydrate band, sodium, protein, fibre) come first. Allergies and restrictions are never in it.
"""
from __future__ import annotations

import numpy as np

from runtime.catalog import ALLERGEN_KEYS
from runtime.context import RequestContext
from runtime.filters import wanted_rows, without_dislikes
from runtime.retrieval import dithered_order, hybrid_scores, request_seed
from runtime.stages.foods import HIGH_FIBER_G, macro_match, target_prose
from runtime.targets import MealTarget

W_OVERLAP, W_PANTRY, W_MISSING, W_MACRO, W_ENERGY = 0.30, 0.15, 0.10, 0.20, 0.60
W_CUISINE = 0.15
W_PROSE = 0.5        # the target's prose (meal, emphasis, diet, wanted ingredients) added to the foods' text query
W_WANTED = 0.30     # a recipe with an ingredient the ask wants ("dinner ideas with chicken")
W_WANTED_HOME = 0.60  # ... when they are what the home has ("I only have chicken thighs and peas"): as much as energy fit
W_REPEAT = 0.15      # × share of a recipe's ingredients from food families already eaten today (variety)
# liked cuisines (what users say) -> recipe cuisine tags (CulinaryDB regions); a soft preference
CUISINES = {"mexican": "mexico", "indian": "indian subcontinent", "chinese": "china", "italian": "italy",
            "french": "france", "greek": "greece", "thai": "thailand", "japanese": "japan", "korean": "korea",
            "spanish": "spain", "middle eastern": "middle east", "caribbean": "caribbean", "american": "usa",
            "british": "british isles", "african": "africa"}
TIERS = ["strict", "drop_macros", "loosen_overlap", "drop_overlap", "drop_dislikes"]
TIER_RELAXES = {"strict": [], "drop_macros": ["macros"],
                "loosen_overlap": ["macros", "overlap loosened to food category"],
                "drop_overlap": ["macros", "overlap"], "drop_dislikes": ["macros", "overlap", "dislikes"]}
PROTEIN_FLOOR = 0.8    # strict tier of a high-protein ask: per-serving protein at least 80 % of the target
ENERGY_WINDOW = 0.20   # strict tier: per-serving energy within ±20 % of the meal's target
# the draw among near-equal recipes inside a tier (see runtime/stages/foods.py for the foods' own): every recipe
# of the strict tier meets the meal's constraints, so its wider draw costs relevance, not compliance; a relaxed
# tier keeps the narrow one. Temperature 0.08 (was 0.05), chosen on the three dev sets once the anchors below
# kept more meals strict: distinct top recipes 0.608 / 0.654 / 0.567 -> 0.626 / 0.659 / 0.611, compliance unchanged
RECIPE_DITHER_MARGIN, RECIPE_DITHER_TEMPERATURE = 0.20, 0.08
RELAXED_DITHER = (0.04, 0.02)
NO_RECIPE = {"recipes": [], "tier": None, "relaxed": [], "reason": "no recipe satisfies the hard constraints"}


def macro_misses(ctx: RequestContext, target: MealTarget) -> np.ndarray:
    """How many of the meal's nutrition conditions each recipe misses (0 to 5): per-serving energy within
    ±``ENERGY_WINDOW`` of the target, carbohydrate inside the diet's band, sodium within the limit, when the ask is
    high-protein at least ``PROTEIN_FLOOR`` of the target's protein (a "high-protein snack" of 4 g protein is not
    one), and when it is high-fiber at least ``HIGH_FIBER_G`` of fibre per serving (FDA's "high in fiber")."""
    nut = ctx.recipes.nut
    e = nut["energy_kcal"]
    carb_pct = np.where(e > 0, 4 * nut["carb_g"] / np.maximum(e, 1e-9), 0)
    lo, hi = target.carb_pct_range
    energy = (e >= (1 - ENERGY_WINDOW) * target.energy_kcal) & (e <= (1 + ENERGY_WINDOW) * target.energy_kcal)
    protein = nut["protein_g"] >= (PROTEIN_FLOOR * target.protein_g if "high-protein" in ctx.emphasis else 0.0)
    fiber = nut["fiber_g"] >= (HIGH_FIBER_G if "high-fiber" in ctx.emphasis else 0.0)
    return (~energy).astype(np.int8) + ~((carb_pct >= lo) & (carb_pct <= hi)) + ~(nut["sodium_mg"] <= target.sodium_mg_max) \
        + ~protein + ~fiber


def recipe_pool(ctx: RequestContext, target: MealTarget, k: int = 3) -> tuple[np.ndarray, np.ndarray | None]:
    """Hard-compliant dishes of the meal type (any meal type when none of that type passes): never a sauce or a
    dressing, desserts and plain loaves or rolls only for a snack, only desserts for the dessert course. When the
    ask says what the home has ("we have salmon and potatoes"), the dishes that use the most of it, as long as ``k``
    of them pass; when it only wants ingredients ("a dinner with fish"), the dishes that have any of them, as long
    as ``k`` pass. Returns the pool and, when the ask wants ingredients, each pool recipe's :func:`wanted_share`
    (``None`` otherwise)."""
    r = ctx.recipes
    hard = r.allowed(ctx.cons, target.sodium_mg_max, target.sugars_g_max) & ~r.not_a_dish
    if target.meal != "snack":
        hard &= ~r.dessert & ~r.bread_loaf
    meal = r.meal[target.meal]
    if target.course == "dessert":      # a dessert is one of the desserts, of any meal type
        meal = r.dessert
    pool = np.flatnonzero(hard & meal if (hard & meal).any() else hard)
    if not ctx.wanted:
        return pool, None
    share = wanted_share([r.ingredient_text[i] for i in pool], ctx.wanted, r.allergen[pool])
    if ctx.from_home:
        for level in sorted(set(share[share > 0].tolist()), reverse=True):
            if (share >= level).sum() >= k:
                return pool[share >= level], share[share >= level]
    elif (share > 0).sum() >= k:
        # "a dinner with fish": the dishes that have some of what is wanted, as long as k of them pass (a score
        # bonus alone had left the answer to dishes without it, which met the cascade's stricter tiers)
        return pool[share > 0], share[share > 0]
    return pool, share


def mean_query(vectors: np.ndarray | None, rows: np.ndarray) -> np.ndarray | None:
    if vectors is None:
        return None
    q = vectors[rows].mean(axis=0)
    return q / max(np.linalg.norm(q), 1e-9)


def query_scores(foods, recipes, rows: np.ndarray, prose: np.ndarray, alpha: float, pool: np.ndarray) -> np.ndarray:
    """The hybrid primitive over the recipes ``pool``: the text query is the foods' (``rows``) mean text vector
    plus ``W_PROSE`` × the encoded ``prose`` (the prose alone when no food is given), the GAT query the foods'
    mean GAT vector (none without foods or GAT vectors)."""
    if len(rows):
        q_text = mean_query(foods.text, rows) + W_PROSE * prose
        q_gat = mean_query(foods.gat, rows) if recipes.gat is not None else None
    else:
        q_text, q_gat = prose, None
    return hybrid_scores(q_text / max(np.linalg.norm(q_text), 1e-9), recipes.text, q_gat, recipes.gat, alpha, pool=pool)


def rescore(ctx: RequestContext, pool: np.ndarray, rows: np.ndarray, target: MealTarget, s: np.ndarray,
            anchors: np.ndarray | None = None, shares: np.ndarray | None = None) -> dict:
    """The re-scoring terms over ``pool`` for the recommended food ``rows``; returns the score and the terms the
    cascade's tiers read. ``anchors``: the foods a recipe may share to count as overlapping in the tiers (the
    recommended ones by default); the overlap score counts the recommended ones only. ``shares``: the pool's
    :func:`wanted_share`, when :func:`recipe_pool` has it already (computed here otherwise)."""
    f, r = ctx.foods, ctx.recipes
    ing = r.ing[pool]
    anchors = rows if anchors is None else anchors
    # overlap counts ingredients of the same food family as a recommended food ("yogurt", "chicken"); the
    # loosened overlap accepts any ingredient of a recommended food's category
    shown = ing @ np.isin(f.family, f.family[rows]).astype(np.float32)
    overlap = ing @ np.isin(f.family, f.family[anchors]).astype(np.float32)
    loose_overlap = ing @ np.isin(f.category_code, f.category_code[anchors]).astype(np.float32)
    n_ing = np.maximum(r.n_ing[pool], 1)
    pantry, missing = np.zeros(len(pool)), np.zeros(len(pool))
    if ctx.available:
        have = ing @ f.mask(ctx.available).astype(np.float32)
        pantry, missing = have / n_ing, (r.n_ing[pool] - have) / n_ing
    if ctx.from_home and ctx.available:
        # "from what we have": a recipe counts as overlapping only when it uses something the home has
        overlap, loose_overlap, shown = overlap * (pantry > 0), loose_overlap * (pantry > 0), shown * (pantry > 0)
    mm = macro_match(r.nut["protein_g"][pool], r.nut["fat_g"][pool], r.nut["carb_g"][pool], target.macro_fractions())
    liked = {CUISINES[x] for x in ctx.cons.likes if x in CUISINES}
    cuisine = np.array([W_CUISINE if liked & r.cuisine.get(int(i), set()) else 0.0 for i in pool]) if liked \
        else np.zeros(len(pool))
    energy_fit = np.clip(1.0 - np.abs(r.nut["energy_kcal"][pool] / max(target.energy_kcal, 1.0) - 1.0), 0.0, 1.0)
    repeat = 0.0
    if ctx.eaten_families:
        eaten = np.isin(f.family, list(ctx.eaten_families)).astype(np.float32)
        repeat = (ing @ eaten) / n_ing
    wanted = 0.0
    if ctx.wanted:
        if shares is None:
            shares = wanted_share([r.ingredient_text[i] for i in pool], ctx.wanted, r.allergen[pool])
        wanted = (W_WANTED_HOME if ctx.from_home else W_WANTED) * shares
    score = (s + W_OVERLAP * shown / max(len(rows), 1) + W_PANTRY * pantry - W_MISSING * missing + W_MACRO * mm
             + W_ENERGY * energy_fit + cuisine - W_REPEAT * repeat + wanted)
    return {"score": score, "overlap": overlap, "shown": shown, "loose_overlap": loose_overlap, "pantry": pantry}


def wanted_share(texts: list[str], wanted: list[str], allergen: np.ndarray | None = None) -> np.ndarray:
    """The share of the wanted ingredients each recipe text names: with salmon and potatoes at home, a salmon
    and potato dish (1.0) comes before a chicken curry with potatoes (0.5). A class word ("a dinner with fish")
    is met by the recipes' allergen labels, so a salmon dish has fish (:func:`runtime.filters.wanted_rows`)."""
    return sum(wanted_rows(texts, w, allergen).astype(float) for w in wanted) / max(len(wanted), 1)


def rank_recipes(ctx: RequestContext, food_rows: list[int], target: MealTarget, k: int = 3,
                 anchor_rows: list[int] | None = None) -> dict:
    """Stage 4: up to ``k`` recipes for the recommended foods, the tier that gave them and what was relaxed.

    ``anchor_rows`` (besides ``food_rows``): more foods a recipe may use to count as overlapping in the tiers.
    The assistant passes the foods Stage 2 ranks best without its draw among near-ties, so the draw varies the
    foods shown but not which recipes qualify for the strict tier (with the drawn foods alone, 18 of 227 dev
    meals fell to a macro-relaxed tier that the plain order had filled strictly)."""
    r = ctx.recipes
    pool, shares = recipe_pool(ctx, target, k)
    if not len(food_rows):
        return NO_RECIPE | {"reason": "no food passed the hard constraints"}
    if not len(pool):
        return dict(NO_RECIPE)
    rows = np.array(food_rows, dtype=np.int64)
    prose = target_prose(target, ctx.emphasis, ctx.wanted, ctx.cons.restrictions & {"vegan", "vegetarian", "pescatarian"})
    s = query_scores(ctx.foods, r, rows, ctx.encoder.encode([prose], query=True)[0], ctx.alpha, pool)
    anchors = rows if not anchor_rows else np.unique(np.concatenate([rows, np.asarray(anchor_rows, dtype=np.int64)]))
    widened = len(anchors) > len(np.unique(rows))      # the anchors add foods beyond the ones shown
    t = rescore(ctx, pool, rows, target, s, anchors, shares)
    no_dislike = without_dislikes([r.ingredient_text[i] for i in pool], r.allergen[pool], ctx.cons.dislikes, r.meat[pool])
    misses = macro_misses(ctx, target)[pool]
    macro = misses == 0
    masks = {"strict": macro & (t["overlap"] > 0) & no_dislike, "drop_macros": (t["overlap"] > 0) & no_dislike,
             "loosen_overlap": (t["loose_overlap"] > 0) & no_dislike, "drop_overlap": no_dislike,
             "drop_dislikes": np.ones(len(pool), bool)}
    counts = [int(masks[name].sum()) for name in TIERS]
    # fill from the tiers in order: every recipe of a stricter tier comes before any of a looser one, and the
    # cascade goes only as far as it must to reach k (the last tier holds every hard-compliant recipe); inside a
    # tier the near-ties are drawn with the request's seed
    chosen: list[tuple[int, str]] = []
    taken: set[int] = set()
    titles: set[str] = set()      # one recipe per title: the corpus has one dish under one name several times
    seed = None if ctx.variety_seed is None else request_seed(ctx.variety_seed, target.meal, "recipes")
    for name in TIERS:
        cand = np.flatnonzero(masks[name])
        # the wide draw only where every candidate meets the meal's constraints; a relaxed tier keeps close to
        # its best, which is most often the one nearest the target
        margin, temp = (RECIPE_DITHER_MARGIN, RECIPE_DITHER_TEMPERATURE) if name == "strict" else RELAXED_DITHER
        order = cand[dithered_order(t["score"][cand], seed, margin, temp)]
        if widened:
            # recipes that use a food shown come first; those that overlap only an anchor fill what they leave
            order = order[np.argsort(t["shown"][order] <= 0, kind="stable")]
        if name != "strict":
            # a relaxed tier relaxes as little as it can: recipes missing fewer of the nutrition conditions
            # (energy, carbohydrate band, sodium, protein) come first, each group in its score order
            order = order[np.argsort(misses[order], kind="stable")]
        for j in order:
            if len(chosen) >= k:
                break
            title = " ".join(r.titles[pool[j]].lower().split())
            if int(j) not in taken and title not in titles:
                chosen.append((int(j), name))
                taken.add(int(j))
                titles.add(title)
        if len(chosen) >= k:
            break
    last = chosen[-1][1] if chosen else TIERS[-1]
    return {"recipes": [recipe_dict(ctx, int(pool[j]), float(t["score"][j]), float(s[j]), int(t["shown"][j]),
                                    float(t["pantry"][j]), bool(macro[j])) | {"tier": name} for j, name in chosen],
            "tier": last, "tier_index": TIERS.index(last) + 1, "relaxed": TIER_RELAXES[last],
            "candidates": counts[TIERS.index(last)], "tier_counts": dict(zip(TIERS, counts))}


def recipe_dict(ctx: RequestContext, i: int, score: float, hybrid: float, overlap: int, pantry: float,
                meets_macros: bool) -> dict:
    """The JSON-ready record of recipe row ``i`` in an answer."""
    r = ctx.recipes
    return {"recipe_id": r.ids[i], "title": r.titles[i], "servings": int(r.servings[i]),
            "per_serving": {k: round(float(v[i]), 1) for k, v in r.nut.items()},
            "allergens": {a: ["free", "uncertain", "contains"][int(r.allergen[i, j])] for j, a in enumerate(ALLERGEN_KEYS)},
            "ingredients": r.ingredients(i, ctx.foods),
            "score": round(score, 4), "hybrid": round(hybrid, 4), "overlap": overlap,
            "pantry_share": round(pantry, 3), "meets_macros": meets_macros}
