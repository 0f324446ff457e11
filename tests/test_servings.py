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


def _evidence_searching_everything(title: str, ingredients: str, directions: str) -> dict[str, float]:
    """The evidence as first written: every pattern searched over the whole text, every dish word a search of
    the title. :func:`evidence` skips searches that cannot match; its features must be these."""
    from assets.recipes import servings as s

    text = f"{title}\n{ingredients}\n{directions}"
    made = [n * (12 if m.group("what").lower() == "dozen" else 1)
            for m in s.MAKES_COUNT.finditer(text) if (n := s._num(m.group(1)))]
    made += [d for m in s.MAKES_DOZEN.finditer(text) if (d := (s._num(m.group(1)) or 0) * 12)]
    vols = [v for m in s.MAKES_VOLUME.finditer(text) if (v := s._volume_cups(m.group(1), m.group(2)))]
    div = [d for m in s.DIVIDE.finditer(directions) if (d := s._num(m.group(1))) and 1 < d <= 100]
    muf = [x for m in s.MUFFIN.finditer(text) if (x := s._num(m.group(1)))]
    ves = [v for m in s.VESSELS.finditer(text) if (v := s._num(m.group(1))) and 1 < v <= 48]
    stated, pieces = stated_servings(text), s._main_pieces(ingredients)
    log_max = lambda xs: np.log(max(xs)) if xs else np.nan  # noqa: E731
    out = {"log_stated": np.log(stated) if stated else np.nan, "log_makes_count": log_max(made),
           "log_makes_volume_cups": log_max(vols), "makes_whole": float(bool(s.MAKES_WHOLE.search(text))),
           "log_divide": log_max(div), "log_muffin": log_max(muf), "log_vessels": log_max(ves),
           "log_main_pieces": np.log(pieces) if pieces else np.nan}
    for name, rx in (("pan_13x9", s.PAN_13X9), ("pan_square", s.PAN_SQUARE), ("pan_pie", s.PAN_PIE),
                     ("pan_loaf", s.PAN_LOAF), ("pan_tube", s.PAN_TUBE)):
        out[name] = float(bool(rx.search(text)))
    for w, rx in s._DISH:
        out[f"dish_{w.replace(' ', '_')}"] = float(bool(rx.search(title)))
    return out


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(a[k] == b[k] or (np.isnan(a[k]) and np.isnan(b[k])) for k in a)


@pytest.mark.parametrize("title,ings,dirs", [
    ("ICE CREAM Pie", "4 PORK CHOPS", "SERVES 4. MAKES 12 COOKIES. Spoon into 6 RAMEKINS."),
    ("Mini Muffins", "", "Fill 24 mini muffin cups; makes 2 dozen."),
    ("ſoup for ſix", "", "ſerves 6; feeds a crowd"),            # long s folds to s, as re.IGNORECASE does
    ("Tacos", "8 tortillas", "You'll have 8 tacos. Divide between 4 plates."),
    ("Cheesecake-Bars (Vegan)", "1 9-inch pie shell", "Yield: 16 bars. Cut into 16 squares in a 9x13 pan."),
    ("", "", ""),
])
def test_evidence_equals_searching_every_pattern(title, ings, dirs):
    assert _same(evidence(title, ings, dirs), _evidence_searching_everything(title, ings, dirs))


def test_evidence_equals_searching_every_pattern_on_the_corpus():
    from assets.recipes.corpus import CORPUS, load_corpus
    from runtime.config import data_dir

    if not (data_dir() / CORPUS).exists():
        pytest.skip(f"the recipe corpus is not under {data_dir()} (see recipes/PROVENANCE.md)")
    recipes, lines = load_corpus(data_dir(), limit=1500)
    ings = lines.raw.astype(str).groupby(lines.recipe_id, sort=False).agg("\n".join)
    differ = [r.recipe_id for r in recipes.itertuples()
              if not _same(evidence(r.title or "", ings.get(r.recipe_id, ""), r.directions or ""),
                           _evidence_searching_everything(r.title or "", ings.get(r.recipe_id, ""),
                                                          r.directions or ""))]
    assert differ == []
