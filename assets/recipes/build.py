"""Recipe knowledge: ingest, parse, ground, grams, servings, nutrition, tags, allergens.

Plain functions; the recipe assets call them. Grounding and grams reuse the runtime's Stage 1 code
(``runtime.stages.ground.Grounder`` and ``runtime.portions.grams_for``), so recipes and meals are matched the same way.
"""
from __future__ import annotations

import gzip
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd

from assets.recipes.lines import parse_line
from runtime.allergens import ALLERGENS, composite_allergens, is_prepared, line_allergens
from runtime.config import MissingInputError
from runtime.meal_parser import Mention
from runtime.portions import grams_for

GROUNDING_THRESHOLD = 0.55      # re-ranked text score above which a food line counts as grounded
GRAMS_PER_SERVING = 300.0       # servings estimate when the text states none (documented rule)
MAX_SERVINGS = 16
CORPUS = "recipes/dpapathanasiou_recipes.jsonl.gz"


def load_corpus(data_dir: Path, limit: int | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``recipes`` (id, title, source, url, directions, tags) and ``recipe_ingredient_lines`` (id, position, raw)."""
    path = data_dir / CORPUS
    if not path.exists():
        raise MissingInputError(f"Missing input file {path}: the recipe corpus (see recipes/PROVENANCE.md).")
    recs, lines = [], []
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        for i, line in enumerate(fh):
            if limit is not None and i >= limit:
                break
            r = json.loads(line)
            recs.append({"recipe_id": r["id"], "title": r["title"], "source": r["source"], "url": r["url"],
                         "directions": "\n".join(r.get("directions") or []), "site_tags": r.get("tags") or []})
            for pos, raw in enumerate(r.get("ingredients") or []):
                lines.append({"recipe_id": r["id"], "position": pos, "raw": raw})
    return pd.DataFrame(recs), pd.DataFrame(lines)


def parse_lines(lines: pd.DataFrame) -> pd.DataFrame:
    """Add the parse of every raw line."""
    parsed = pd.DataFrame([parse_line(x).to_dict() for x in lines.raw])
    return pd.concat([lines.reset_index(drop=True), parsed.drop(columns=["raw"])], axis=1)


def _mention(r) -> Mention:
    if r.grams_as_written is not None and not pd.isna(r.grams_as_written):
        return Mention(r.food, r.quantity, "g", "mass", grams_as_written=float(r.grams_as_written))
    if r.ml_as_written is not None and not pd.isna(r.ml_as_written):
        return Mention(r.food, float(r.ml_as_written), "ml", "volume")
    q = None if r.quantity is None or pd.isna(r.quantity) else float(r.quantity)
    unit = r.unit if isinstance(r.unit, str) else None
    size = unit if unit in ("small", "medium", "large", "extra large", "jumbo") else None
    if size:
        unit = None
    kind = "count" if q is not None else "none"
    return Mention(r.food, q, unit, kind, size=size)


def ground_lines(lines: pd.DataFrame, grounder, progress: bool = True) -> pd.DataFrame:
    """Ground each food line's phrase (unique phrases encoded once) and convert its amount to grams."""
    food = lines.kind == "food"
    phrases = lines.loc[food, "food"].str.lower().str.strip()
    uniq = sorted(set(phrases))
    best, score = grounder.match_phrases(uniq, progress=progress)
    pos = {p: i for i, p in enumerate(uniq)}
    idx = phrases.map(pos).to_numpy()
    out = lines.copy()
    out["food_row"] = -1
    out.loc[food, "food_row"] = best[idx]
    out["confidence"] = np.nan
    out.loc[food, "confidence"] = score[idx]
    out["food_id"] = None
    out.loc[food, "food_id"] = [grounder.catalog.ids[i] for i in best[idx]]
    out["food_name"] = None
    out.loc[food, "food_name"] = [grounder.catalog.names[i] for i in best[idx]]
    out["food_category"] = None
    out.loc[food, "food_category"] = [grounder.catalog.categories[i] for i in best[idx]]
    out["grounded"] = food & (out.confidence >= GROUNDING_THRESHOLD)
    grams, methods = [], []
    for r in out.itertuples(index=False):
        if not r.grounded:
            g = r.grams_as_written if r.kind == "food" and r.grams_as_written is not None and not pd.isna(r.grams_as_written) else np.nan
            grams.append(g)
            methods.append("mass as written (not grounded)" if not pd.isna(g) else "")
            continue
        m = _mention(r)
        if m.quantity is None and m.grams_as_written is None:
            grams.append(0.0)          # "salt to taste": no amount, counted as a trace
            methods.append("unquantified (trace, 0 g)")
            continue
        row = int(r.food_row)
        g, how = grams_for(m, grounder.catalog.portions.get(row, []), grounder.catalog.categories[row], grounder.catalog.names[row])
        grams.append(g)
        methods.append(how)
    out["grams"] = grams
    out["grams_method"] = methods
    return out


NUTRIENT_COLS = ["energy_kcal", "protein_g", "fat_g", "carb_g", "sugars_g", "fiber_g", "sodium_mg", "sat_fat_g"]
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


def recipe_nutrition(recipes: pd.DataFrame, lines: pd.DataFrame, grounder) -> pd.DataFrame:
    """Per-recipe and per-serving nutrition, grounded mass share, servings and how they were obtained."""
    per100 = grounder.catalog.per100
    keys = grounder.catalog.nutrient_keys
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
    ings = lines.groupby("recipe_id").raw.apply(lambda s: "\n".join(s.astype(str)))
    text = (recipes.title + "\n" + recipes.recipe_id.map(ings).fillna("") + "\n" + recipes.directions).tolist()
    stated = [stated_servings(t) for t in text]
    est = np.clip(np.round(out.total_grams / GRAMS_PER_SERVING), 1, MAX_SERVINGS).astype(int)
    out["servings"] = [s if s is not None else int(e) for s, e in zip(stated, est)]
    out["servings_method"] = ["stated" if s is not None else f"estimated ({GRAMS_PER_SERVING:g} g/serving)" for s in stated]
    for k in keys:
        out[f"{k}_per_serving"] = out[k] / out.servings
    return out.rename(columns={k: f"{k}_total" for k in keys})


# ---- tags ---------------------------------------------------------------------------------------------------
MEAL_TYPES = {
    "breakfast": ["breakfast"], "brunch": ["brunch"], "lunch": ["lunch"],
    "dinner": ["dinner", "main dish", "main", "entree", "main course"], "dessert": ["dessert", "desserts"],
    "snack": ["snack", "snacks"], "appetizer": ["appetizer", "appetizers", "cocktail party", "hors d'oeuvre"],
    "side": ["side", "side dish", "side dishes"], "drink": ["drink", "drinks", "alcoholic", "cocktail", "beverage"],
}
DIETS = {"vegetarian": ["vegetarian"], "vegan": ["vegan"], "pescatarian": ["pescatarian"], "paleo": ["paleo"],
         "kosher": ["kosher"], "gluten_free": ["wheat/gluten-free", "gluten-free", "gluten free"],
         "dairy_free": ["dairy free", "dairy-free"], "peanut_free": ["peanut free"], "tree_nut_free": ["tree nut free"],
         "soy_free": ["soy free"]}
HEALTH = {"healthy": ["healthy"], "low_cal": ["low cal", "low calorie"], "low_fat": ["low fat"],
          "low_carb": ["low carb"], "low_sodium": ["low sodium"], "high_fiber": ["high fiber"],
          "sugar_conscious": ["sugar conscious"], "kidney_friendly": ["kidney friendly"]}


def normalize_tags(site_tags: list[str]) -> dict[str, list[str]]:
    """Map site tags to the project vocabulary: meal types, diets, health labels."""
    low = {t.strip().lower() for t in site_tags}
    pick = lambda vocab: sorted(k for k, words in vocab.items() if low & set(words))
    return {"meal_type": pick(MEAL_TYPES), "diet": pick(DIETS), "health": pick(HEALTH)}


def train_meal_type_model(texts: list[str], labels: list[list[str]], seed: int = 0) -> tuple[object, dict]:
    """One-vs-rest logistic regression over TF-IDF of title + ingredient phrases, trained on tagged recipes.

    Returns the fitted model and held-out metrics on a seeded 20 % split: top-1 accuracy (the predicted type is
    among the recipe's tags), micro/macro F1 of the multi-label prediction.
    """
    from sklearn.feature_extraction.text import TfidfVectorizer
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import f1_score
    from sklearn.model_selection import train_test_split
    from sklearn.multiclass import OneVsRestClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import MultiLabelBinarizer

    mlb = MultiLabelBinarizer(classes=sorted(MEAL_TYPES))
    y = mlb.fit_transform(labels)
    xtr, xte, ytr, yte = train_test_split(texts, y, test_size=0.2, random_state=seed)
    model = make_pipeline(TfidfVectorizer(ngram_range=(1, 2), min_df=2, max_features=200_000, sublinear_tf=True),
                          OneVsRestClassifier(LogisticRegression(max_iter=1000, C=4.0)))
    model.fit(xtr, ytr)
    proba = model.predict_proba(xte)
    top1 = proba.argmax(axis=1)
    acc = float(np.mean(yte[np.arange(len(yte)), top1] == 1))
    pred = (proba >= 0.5).astype(int)
    pred[np.arange(len(pred)), top1] = 1
    metrics = {"meal_type_top1_accuracy": acc, "meal_type_micro_f1": float(f1_score(yte, pred, average="micro")),
               "meal_type_macro_f1": float(f1_score(yte, pred, average="macro", zero_division=0)),
               "meal_type_train": len(xtr), "meal_type_test": len(xte)}
    model.fit(texts, y)          # final model on all tagged recipes
    model.label_names = list(mlb.classes_)
    return model, metrics


# ---- allergens (vocabulary and detection live in runtime.allergens) ---------------------------------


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
        rows.append({"recipe_id": rid, **{a: ("contains" if a in contains else "uncertain" if uncertain else "free")
                                          for a in ALLERGENS}})
    return pd.DataFrame(rows)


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


# ---- tags, cuisines, validation, storage ------------------------------------------------------------------------
def cuisines(data_dir: Path) -> pd.DataFrame:
    """CulinaryDB cuisine regions joined by normalized title (recipe_id, cuisine)."""
    path = data_dir / "recipes" / "culinarydb_cuisine_join.csv.gz"
    if not path.exists():
        raise MissingInputError(f"Missing input file {path} (see recipes/PROVENANCE.md).")
    df = pd.read_csv(path, usecols=["id", "cuisine_regions"])
    return df.rename(columns={"id": "recipe_id", "cuisine_regions": "cuisine"})


def build_tags(recipes: pd.DataFrame, lines: pd.DataFrame, data_dir: Path) -> tuple[pd.DataFrame, dict]:
    """Long table (recipe_id, tag_type, tag, origin) and the meal-type model's held-out metrics.

    Meal types come from site tags where present (origin ``site``) and from the model otherwise (``model``).
    """
    norm = recipes.site_tags.map(normalize_tags)
    foods = lines[lines.kind == "food"].groupby("recipe_id").food.apply(lambda s: " ".join(s.astype(str)))
    text = (recipes.title + " | " + recipes.recipe_id.map(foods).fillna("")).tolist()
    meal = norm.map(lambda d: d["meal_type"])
    tagged = meal.map(bool).to_numpy()
    model, metrics = train_meal_type_model([t for t, k in zip(text, tagged) if k], [m for m, k in zip(meal, tagged) if k])
    untagged_idx = np.flatnonzero(~tagged)
    rows = []
    for rid, d in zip(recipes.recipe_id, norm):
        for ttype in ("meal_type", "diet", "health"):
            rows += [(rid, ttype, t, "site") for t in d[ttype]]
    if len(untagged_idx):
        proba = model.predict_proba([text[i] for i in untagged_idx])
        classes = model.label_names
        for i, p in zip(untagged_idx, proba):
            rows.append((recipes.recipe_id.iat[i], "meal_type", classes[int(p.argmax())], "model"))
    cz = cuisines(data_dir)
    for rid, c in zip(cz.recipe_id, cz.cuisine):
        for region in str(c).split("|"):
            if region.strip():
                rows.append((rid, "cuisine", region.strip(), "culinarydb"))
    tags = pd.DataFrame(rows, columns=["recipe_id", "tag_type", "tag", "origin"]).drop_duplicates()
    tags = tags[tags.recipe_id.isin(set(recipes.recipe_id))]
    metrics["recipes_with_site_meal_type"] = int(tagged.sum())
    metrics["recipes_with_model_meal_type"] = int(len(untagged_idx))
    return tags, metrics


def epicurious_validation(nutrition: pd.DataFrame, data_dir: Path, max_kcal: float = 5000.0) -> dict:
    """Compare with Epicurious nutrition: servings-invariant macro energy shares and, where servings were
    stated, per-serving energy. Epicurious values above ``max_kcal`` per serving are dropped as outliers."""
    epi = pd.read_csv(data_dir / "recipes" / "epicurious_nutrition_join.csv.gz",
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
            err = (ours - theirs).abs()
            for i in err.sort_values(ascending=False).index[:20]:
                r = df.loc[i]
                worst.append({"recipe_id": r.recipe_id, "title": r.title, "ours_fat_share": round(float(ours[i]), 3),
                              "epicurious_fat_share": round(float(theirs[i]), 3),
                              "grounded_mass_share": round(float(r.grounded_mass_share), 3),
                              "reason": _worst_reason(r)})
    st = df[df.servings_method == "stated"]
    if len(st) >= 3:
        out["per_serving_energy_n"] = int(len(st))
        out["per_serving_energy_pearson"] = float(np.corrcoef(st.energy_kcal_per_serving, st.calories)[0, 1])
        out["per_serving_energy_median_abs_err"] = float((st.energy_kcal_per_serving - st.calories).abs().median())
    out["worst_20"] = worst
    return out


def _worst_reason(r) -> str:
    if r.grounded_mass_share < 0.8:
        return f"only {100 * r.grounded_mass_share:.0f} % of the mass grounded"
    if r.food_lines and r.grounded_lines / r.food_lines < 0.9:
        return "several food lines not grounded"
    return "grams or food match off on a high-fat line (portion or density guess)"


def recipe_checks(lines: pd.DataFrame, nutrition: pd.DataFrame) -> dict[str, tuple[bool, float]]:
    """The three blocking checks: parsed/labelled lines ≥ 97 %, grounded food lines ≥ 90 %,
    per-serving energy within 50–2,500 kcal for ≥ 95 % of recipes."""
    labelled = float((lines.kind != "unparsed").mean())
    food = lines.kind == "food"
    grounded = float(lines.loc[food, "grounded"].mean()) if food.any() else 0.0
    e = nutrition.energy_kcal_per_serving
    in_range = float(((e >= 50) & (e <= 2500)).mean())
    return {"lines_parsed_or_labelled": (labelled >= 0.97, labelled),
            "food_lines_grounded": (grounded >= 0.90, grounded),
            "per_serving_energy_in_range": (in_range >= 0.95, in_range)}


def write_recipe_db(path: Path, recipes: pd.DataFrame, lines: pd.DataFrame, nutrition: pd.DataFrame,
                    tags: pd.DataFrame, allergens: pd.DataFrame) -> None:
    """Write ``recipes.duckdb`` atomically."""
    import duckdb

    from runtime.artifacts import atomic_path

    rec = recipes.drop(columns=["site_tags"]).assign(site_tags=recipes.site_tags.map(lambda t: "|".join(t)))
    keep = ["recipe_id", "position", "raw", "kind", "quantity", "unit", "unit_kind", "food", "prep",
            "grams_as_written", "ml_as_written", "food_id", "food_name", "food_category", "confidence", "grounded",
            "grams", "grams_method"]
    frames = {"recipes": rec, "recipe_ingredient_lines": lines[keep], "recipe_nutrition": nutrition,
              "recipe_tags": tags, "recipe_allergens": allergens}
    with atomic_path(path, suffix=".duckdb") as tmp:
        con = duckdb.connect(str(tmp))
        try:
            for name, df in frames.items():
                con.register("_df", df)
                con.execute(f"create table {name} as select * from _df")
                con.unregister("_df")
            con.execute("create index ril_recipe on recipe_ingredient_lines(recipe_id)")
            con.execute("checkpoint")
        finally:
            con.close()

