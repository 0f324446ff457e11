"""Servings and nutrition per recipe and per serving, and their agreement with Epicurious' published values."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

GRAMS_PER_SERVING = 300.0       # servings estimate when the text states none (documented rule)
MAX_SERVINGS = 16
EPICURIOUS_NUTRITION = "recipes/epicurious_nutrition_join.csv.gz"
_SERVES = re.compile(
    r"\b(?<!to )(?:serves|servings?\s*:|yields?\s*:?|makes|to serve)\s*(?:about\s+|approximately\s+|up to\s+)?"
    r"(\d{1,3})(?:\s*(?:-|to|or)\s*(\d{1,3}))?\b(?!\s*(?:-|/|\.\d|minutes|min|hours|inch|degrees|cups?|c\.|tablespoons?|"
    r"teaspoons?|tbsp|tsp|t\b|ounces?|oz|pounds?|lbs?|quarts?|pints?|liters?|ml|grams?|g\b|dozen|\(|inches|x))"
    r"|\b(\d{1,3})(?:\s*(?:-|to)\s*(\d{1,3}))?\s+(?:servings|portions|people|persons)\b",
    re.IGNORECASE)


def stated_servings(text: str) -> int | None:
    """Servings stated in the recipe text ("Serves 4", "Makes 12 cookies", "Yield: 6", "4 servings"), else None.
    Amounts of a component ("to yield 1 Tbsp. zest", "makes 2 cups") are not servings."""
    m = _SERVES.search(text or "")
    if not m:
        return None
    lo, hi = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
    n = int(lo)
    if hi:
        n = (n + int(hi)) // 2
    return n if 1 <= n <= 100 else None


def recipe_servings(nutrition: pd.DataFrame, recipes: pd.DataFrame, lines: pd.DataFrame, tags: pd.DataFrame,
                    data_dir: Path, nutrient_keys: list[str]) -> tuple[pd.DataFrame, dict[str, float]]:
    """Servings estimated from the recipe's evidence and calibrated on Epicurious (``assets.recipes.servings``),
    per-serving nutrition recomputed; returns the table and the held-out error figures."""
    from assets.recipes.servings import estimate_servings

    path = data_dir / EPICURIOUS_NUTRITION
    epi = (pd.read_csv(path, usecols=["id", "calories"]).rename(columns={"id": "recipe_id"}) if path.exists()
           else pd.DataFrame(columns=["recipe_id", "calories"]))
    return estimate_servings(nutrition, recipes, lines, tags, epi, nutrient_keys)


def recipe_nutrition(recipes: pd.DataFrame, lines: pd.DataFrame, grounder) -> pd.DataFrame:
    """Per-recipe and per-serving nutrition, grounded mass share, servings and how they were obtained (the stated
    servings, else the 300 g rule; :func:`recipe_servings` then replaces the rule by the evidence model)."""
    keys = grounder.catalog.nutrient_keys
    out = _totals(recipes, lines, grounder.catalog.per100, keys)
    stated = [stated_servings(t) for t in _recipe_texts(recipes, lines)]
    est = np.clip(np.round(out.total_grams / GRAMS_PER_SERVING), 1, MAX_SERVINGS).astype(int)
    out["servings"] = [s if s is not None else int(e) for s, e in zip(stated, est)]
    out["servings_method"] = ["stated" if s is not None else f"estimated ({GRAMS_PER_SERVING:g} g/serving)" for s in stated]
    for k in keys:
        out[f"{k}_per_serving"] = out[k] / out.servings
    return out.rename(columns={k: f"{k}_total" for k in keys})


def _totals(recipes: pd.DataFrame, lines: pd.DataFrame, per100: np.ndarray, keys: list[str]) -> pd.DataFrame:
    """Per recipe: total and grounded grams, food and grounded line counts, nutrient sums, grounded mass share."""
    g = lines[lines.grounded & lines.grams.notna()]
    contrib = per100[g.food_row.to_numpy()] * (g.grams.to_numpy()[:, None] / 100.0)
    sums = pd.DataFrame(contrib, columns=keys).assign(recipe_id=g.recipe_id.to_numpy()).groupby("recipe_id").sum()
    mass = lines.assign(gm=lines.grams.fillna(0.0)).groupby("recipe_id").agg(
        total_grams=("gm", "sum"),
        food_lines=("kind", lambda s: int((s == "food").sum())),
        grounded_lines=("grounded", "sum"))
    grounded_mass = g.groupby("recipe_id").grams.sum().rename("grounded_grams")
    out = recipes[["recipe_id"]].merge(mass, on="recipe_id", how="left").merge(grounded_mass, on="recipe_id", how="left")
    out = out.merge(sums, left_on="recipe_id", right_index=True, how="left").fillna(0.0)
    out["grounded_mass_share"] = np.where(out.total_grams > 0, out.grounded_grams / out.total_grams, 0.0)
    return out


def _recipe_texts(recipes: pd.DataFrame, lines: pd.DataFrame) -> list[str]:
    """Title, ingredient lines and directions of each recipe: where servings are stated."""
    ings = lines.groupby("recipe_id").raw.apply(lambda s: "\n".join(s.astype(str)))
    return (recipes.title + "\n" + recipes.recipe_id.map(ings).fillna("") + "\n" + recipes.directions).tolist()


def epicurious_validation(nutrition: pd.DataFrame, data_dir: Path, max_kcal: float = 5000.0) -> dict:
    """Compare with Epicurious nutrition: servings-invariant macro energy shares and, where servings were
    stated, per-serving energy. Epicurious values above ``max_kcal`` per serving are dropped as outliers."""
    epi = pd.read_csv(data_dir / EPICURIOUS_NUTRITION,
                      usecols=["id", "title", "calories", "protein_g", "fat_g"]).rename(columns={"id": "recipe_id"})
    epi = epi.dropna(subset=["calories", "protein_g", "fat_g"])
    epi = epi[(epi.calories > 0) & (epi.calories <= max_kcal)]
    df = epi.merge(nutrition, on="recipe_id")
    df = df[df.energy_kcal_total > 0]
    out: dict = {"n_compared": int(len(df))}
    worst = []
    for macro, factor in (("protein", 4.0), ("fat", 9.0)):
        ours = factor * df[f"{macro}_g_total"] / df.energy_kcal_total
        theirs = factor * df[f"{macro}_g"] / df.calories
        ok = theirs.between(0, 1.2)
        out[f"{macro}_energy_share_pearson"] = float(np.corrcoef(ours[ok], theirs[ok])[0, 1])
        out[f"{macro}_energy_share_median_abs_err"] = float((ours[ok] - theirs[ok]).abs().median())
        if macro == "fat":
            worst = _worst_fat_shares(df, ours, theirs)
    st = df[df.servings_method == "stated"]
    if len(st) >= 3:
        out["per_serving_energy_n"] = int(len(st))
        out["per_serving_energy_pearson"] = float(np.corrcoef(st.energy_kcal_per_serving, st.calories)[0, 1])
        out["per_serving_energy_median_abs_err"] = float((st.energy_kcal_per_serving - st.calories).abs().median())
    out["worst_20"] = worst
    return out


def _worst_fat_shares(df: pd.DataFrame, ours: pd.Series, theirs: pd.Series, n: int = 20) -> list[dict]:
    """The ``n`` recipes whose fat energy share is furthest from Epicurious', with a likely reason each."""
    err = (ours - theirs).abs()
    worst = []
    for i in err.sort_values(ascending=False).index[:n]:
        r = df.loc[i]
        worst.append({"recipe_id": r.recipe_id, "title": r.title, "ours_fat_share": round(float(ours[i]), 3),
                      "epicurious_fat_share": round(float(theirs[i]), 3),
                      "grounded_mass_share": round(float(r.grounded_mass_share), 3),
                      "reason": _worst_reason(r)})
    return worst


def _worst_reason(r) -> str:
    if r.grounded_mass_share < 0.8:
        return f"only {100 * r.grounded_mass_share:.0f} % of the mass grounded"
    if r.food_lines and r.grounded_lines / r.food_lines < 0.9:
        return "several food lines not grounded"
    return "grams or food match off on a high-fat line (portion or density guess)"
