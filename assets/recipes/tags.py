"""Recipe tags in the project vocabulary: meal type (site tags, else a trained model), diet, health, cuisine."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from runtime.config import MissingInputError

CUISINES = "recipes/culinarydb_cuisine_join.csv.gz"
TAG_COLUMNS = ["recipe_id", "tag_type", "tag", "origin"]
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
    pick = lambda vocab: sorted(k for k, words in vocab.items() if low & set(words))  # noqa: E731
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


def cuisines(data_dir: Path) -> pd.DataFrame:
    """CulinaryDB cuisine regions joined by normalized title (recipe_id, cuisine)."""
    path = data_dir / CUISINES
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
    rows = (_site_tag_rows(recipes.recipe_id, norm) + _model_meal_type_rows(model, recipes.recipe_id, text, untagged_idx)
            + _cuisine_rows(cuisines(data_dir)))
    tags = pd.DataFrame(rows, columns=TAG_COLUMNS).drop_duplicates()
    tags = tags[tags.recipe_id.isin(set(recipes.recipe_id))]
    metrics["recipes_with_site_meal_type"] = int(tagged.sum())
    metrics["recipes_with_model_meal_type"] = int(len(untagged_idx))
    return tags, metrics


def _site_tag_rows(recipe_ids: pd.Series, norm: pd.Series) -> list[tuple]:
    """Meal type, diet and health tags read from the site's own tags."""
    return [(rid, ttype, t, "site") for rid, d in zip(recipe_ids, norm) for ttype in ("meal_type", "diet", "health")
            for t in d[ttype]]


def _model_meal_type_rows(model, recipe_ids: pd.Series, text: list[str], untagged_idx: np.ndarray) -> list[tuple]:
    """The model's most likely meal type for each recipe without a site meal type."""
    if not len(untagged_idx):
        return []
    proba = model.predict_proba([text[i] for i in untagged_idx])
    classes = model.label_names
    return [(recipe_ids.iat[i], "meal_type", classes[int(p.argmax())], "model") for i, p in zip(untagged_idx, proba)]


def _cuisine_rows(cz: pd.DataFrame) -> list[tuple]:
    """One row per CulinaryDB region (``|``-separated) of each joined recipe."""
    return [(rid, "cuisine", region.strip(), "culinarydb") for rid, c in zip(cz.recipe_id, cz.cuisine)
            for region in str(c).split("|") if region.strip()]
