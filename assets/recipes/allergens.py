"""Allergen labels per recipe (``contains`` / ``free`` / ``uncertain``) and their check against Epicurious' tags.

The allergen vocabulary and the line-level detection live in ``runtime.allergens``, shared with the assistant.
"""
from __future__ import annotations

import pandas as pd

from runtime.allergens import ALLERGENS, composite_allergens, is_prepared, line_allergens

# Epicurious ingredient tags that contradict a "free" label (a recipe tagged "Peanut" is not peanut-free).
EPI_INGREDIENT_TAGS = {
    "peanuts": {"peanut", "peanut butter"},
    "tree_nuts": {"almond", "walnut", "pecan", "cashew", "pistachio", "hazelnut", "pine nut", "macadamia nut",
                  "tree nut", "nut", "chestnut", "coconut"},
    "milk": {"milk/cream", "cheese", "butter", "yogurt", "dairy", "sour cream", "cream cheese", "parmesan",
             "mozzarella", "feta", "goat cheese", "blue cheese", "ricotta", "buttermilk", "brie", "cheddar"},
    "gluten": {"bread", "pasta", "flour", "pizza", "wheat", "barley", "couscous", "noodle", "pie", "cake",
               "cookie", "muffin", "tart", "biscuit", "pastry"},
    "soybeans": {"soy", "tofu", "soy sauce", "miso", "edamame"},
}
EPI_FREE_TAGS = {"peanuts": "peanut free", "tree_nuts": "tree nut free", "gluten": "wheat/gluten-free",
                 "milk": "dairy free", "soybeans": "soy free"}


def recipe_allergens(lines: pd.DataFrame) -> pd.DataFrame:
    """Per recipe and allergen: ``contains``, ``free`` or ``uncertain``.

    A recipe contains an allergen when any line's raw text or grounded food name names it, or when a line's
    food is a prepared food known to carry it (cake: wheat, gluten, egg, milk). It is ``free`` only when no
    line names it, every food line was grounded with confidence, and no line is a prepared, composite or
    branded food (whose full ingredient list is unknown here). Otherwise an allergen not found is
    ``uncertain``, never ``free``.
    """
    rows = []
    cat_col = "food_category" in lines.columns
    for rid, grp in lines.groupby("recipe_id", sort=False):
        contains, uncertain = _scan_lines(grp, cat_col)
        rows.append({"recipe_id": rid, **{a: ("contains" if a in contains else "uncertain" if uncertain else "free")
                                          for a in ALLERGENS}})
    return pd.DataFrame(rows)


def _scan_lines(grp: pd.DataFrame, cat_col: bool) -> tuple[set[str], bool]:
    """The allergens one recipe's lines name, and whether any line leaves the rest uncertain."""
    contains: set[str] = set()
    uncertain = False
    for r in grp.itertuples(index=False):
        if r.kind in ("heading", "non_food"):
            continue
        name = r.food_name if isinstance(r.food_name, str) else ""
        contains |= line_allergens(r.raw) | composite_allergens(r.raw)
        if name and r.grounded:
            contains |= line_allergens(name) | composite_allergens(name)
        category = r.food_category if cat_col and isinstance(r.food_category, str) else ""
        if r.kind == "unparsed" or not r.grounded or is_prepared(r.raw, name, category):
            uncertain = True
    return contains, uncertain


def allergen_validation(allergens: pd.DataFrame, recipes: pd.DataFrame) -> dict[str, float]:
    """Our "free" label against Epicurious, on Epicurious recipes.

    Precision and recall against the "… Free" tags (a recipe without the tag is taken as not free, which
    understates precision: the tags are not exhaustive), and the number of recipes we call free although
    Epicurious tags them with an ingredient carrying the allergen ("Peanut", "Cheese", …): definite misses.
    """
    epi = recipes[recipes.source == "www.epicurious.com"][["recipe_id", "site_tags"]]
    df = epi.merge(allergens, on="recipe_id")
    out = {}
    for a, tag in EPI_FREE_TAGS.items():
        truth = df.site_tags.map(lambda ts: tag in {t.lower() for t in ts}).to_numpy()
        ours = (df[a] == "free").to_numpy()
        tp = int((ours & truth).sum())
        out[f"{a}_free_precision"] = tp / max(int(ours.sum()), 1)
        out[f"{a}_free_recall"] = tp / max(int(truth.sum()), 1)
        out[f"{a}_free_predicted"] = int(ours.sum())
        out[f"{a}_uncertain_share"] = float((df[a] == "uncertain").mean())
        contradicted = df.site_tags.map(lambda ts: bool({t.lower() for t in ts} & EPI_INGREDIENT_TAGS[a])).to_numpy()
        out[f"{a}_free_contradicted"] = int((ours & contradicted).sum())
        out[f"{a}_free_contradicted_share"] = float((ours & contradicted).sum() / max(int(ours.sum()), 1))
    return out
