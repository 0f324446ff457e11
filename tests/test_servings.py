"""Servings from the evidence: the text features, the held-out split, the fit and its reported error."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from assets.recipes.servings import (FEATURES, MIN_TRAIN, estimate_servings, evidence, feature_table, fit_servings,
                                     held_out, stated_servings)


@pytest.mark.parametrize("text,n", [("Preheat. Serves 4.", 4), ("Serves six", 6), ("Yield: 6 to 8 servings", 7),
                                    ("Makes 2 1/4 cups.", None), ("Bake 25 minutes", None),
                                    ("to serve 1 tablespoon zest", None), ("8 servings", 8)])
def test_stated_servings(text, n):
    assert stated_servings(text) == n


def test_evidence_reads_yields_portions_pans_and_pieces():
    f = evidence("Oatmeal Cookies", "2 cups flour\n4 (6 ounce) salmon fillets",
                 "Makes about 3 dozen cookies. Divide among 4 bowls. Bake in a 13x9-inch pan; fill 12 muffin cups.")
    assert np.exp(f["log_makes_count"]) == pytest.approx(36)
    assert np.exp(f["log_divide"]) == pytest.approx(4) and np.exp(f["log_muffin"]) == pytest.approx(12)
    assert f["pan_13x9"] == 1.0 and np.exp(f["log_main_pieces"]) == pytest.approx(4)
    assert f["dish_cookies"] == 1.0 and f["dish_soup"] == 0.0
    vol = evidence("Pesto", "", "Makes 1 1/2 cups.")
    assert np.exp(vol["log_makes_volume_cups"]) == pytest.approx(1.5) and np.isnan(vol["log_makes_count"])
    none = evidence("Salad", "1 head lettuce", "Toss.")
    assert np.isnan(none["log_stated"]) and np.isnan(none["log_divide"])


def test_held_out_split_is_stable_and_about_a_fifth():
    ids = [f"r/{i}" for i in range(5000)]
    a, b = held_out(ids), held_out(list(reversed(ids)))[::-1]
    assert (a == b).all() and 0.17 < a.mean() < 0.23


def _synthetic(n: int, seed: int = 0):
    """Recipes whose true servings follow their dish type and pieces; Epicurious energy = total / true servings."""
    rng = np.random.default_rng(seed)
    ids = [f"s/{i}" for i in range(n)]
    kind = rng.choice(["Cookies", "Soup", "Roast"], n)
    pieces = rng.integers(2, 9, n)
    true = np.where(kind == "Cookies", 24, np.where(kind == "Soup", 6, pieces))
    energy = true * rng.uniform(150, 600, n)
    recipes = pd.DataFrame({"recipe_id": ids, "title": [f"Easy {k}" for k in kind], "directions": "Cook."})
    lines = pd.DataFrame({"recipe_id": ids, "raw": [f"{p} pork chops" for p in pieces]})
    nut = pd.DataFrame({"recipe_id": ids, "total_grams": energy / 2, "food_lines": 5, "grounded_lines": 5,
                        "servings": np.clip(np.round(energy / 2 / 300), 1, 16).astype(int),
                        "servings_method": "estimated (300 g/serving)",
                        "energy_kcal_total": energy, "protein_g_total": energy / 20, "fat_g_total": energy / 30,
                        "carb_g_total": energy / 10, "sugars_g_total": energy / 40, "sodium_mg_total": energy})
    epi = pd.DataFrame({"recipe_id": ids, "calories": energy / true})
    return recipes, lines, nut, epi, true


def test_fit_beats_the_300_gram_rule_on_held_out_recipes():
    recipes, lines, nut, epi, _ = _synthetic(1500)
    feats = feature_table(recipes, lines, nut)
    assert list(feats.columns) == FEATURES
    model = fit_servings(feats, nut.set_index("recipe_id").energy_kcal_total, epi, nut.set_index("recipe_id").servings)
    m = model.metrics
    assert m["servings_held_out_recipes"] > 200 and m["servings_train_recipes"] > 1000
    assert m["servings_after_pearson"] > 0.9 > m["servings_before_pearson"]
    assert m["servings_after_median_abs_err_kcal"] < 0.5 * m["servings_before_median_abs_err_kcal"]


def test_estimate_keeps_stated_servings_and_recomputes_per_serving():
    recipes, lines, nut, epi, _ = _synthetic(1500, seed=1)
    recipes.loc[0, "directions"] = "Cook. Serves 3."
    out, m = estimate_servings(nut, recipes, lines, pd.DataFrame(columns=["recipe_id", "tag_type", "tag"]), epi,
                               ["energy_kcal", "protein_g"])
    assert out.loc[0, "servings"] == 3 and out.loc[0, "servings_method"] == "stated"
    assert (out.servings_method.iloc[1:] == "estimated (evidence model)").all() and m["servings_model_fitted"] == 1
    assert np.allclose(out.energy_kcal_per_serving, out.energy_kcal_total / out.servings)


def test_too_few_epicurious_recipes_keep_the_rule():
    recipes, lines, nut, epi, _ = _synthetic(MIN_TRAIN // 2)
    out, m = estimate_servings(nut, recipes, lines, None, epi, ["energy_kcal"])
    assert m["servings_model_fitted"] == 0 and (out.servings == nut.servings).all()
