"""Ingredient-line parser cases, grounding of common foods, servings, allergen labels (the uncertain case),
the recipe text index and its progress lines, and a materialization of the recipe assets on the miniature data."""
from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd
import pytest

from assets.embeddings.recipe_index import RECIPE_MAX_TOKENS, build_recipe_text_index, recipe_index_texts
from assets.progress import ProgressLog, duration
from assets.recipes.allergens import recipe_allergens
from assets.recipes.lines import parse_line
from assets.recipes.nutrition import stated_servings
from runtime.allergens import ALLERGENS, line_allergens
from runtime.artifacts import EmbeddingIndex


@pytest.mark.parametrize("raw,kind,qty,unit,food", [
    ("2 cups flour", "food", 2, "cup", "flour"),
    ("1.5 pounds ground beef", "food", 1.5, "lb", "ground beef"),
    ("3/4 cup sugar", "food", 0.75, "cup", "sugar"),
    ("1 1/2 teaspoons baking soda", "food", 1.5, "tsp", "baking soda"),
    ("½ cup butter, softened", "food", 0.5, "cup", "butter"),
    ("1 ½ cups milk", "food", 1.5, "cup", "milk"),
    ("2 to 3 tablespoons olive oil", "food", 2.5, "tbsp", "olive oil"),
    ("2-3 cloves garlic, minced", "food", 2.5, "clove", "garlic"),
    ("1 (16 ounce) package spaghetti", "food", 1, "package", "spaghetti"),
    ("a pinch of salt", "food", 1, "pinch", "salt"),
    ("4 eggs, beaten", "food", 4, None, "eggs"),
    ("2 Tbsp. soy sauce", "food", 2, "tbsp", "soy sauce"),
    ("8 oz cream cheese", "food", 8, "oz", "cream cheese"),
    ("salt and pepper to taste", "food", None, None, "salt and pepper"),
    ("For the sauce:", "heading", None, None, ""),
    ("cooking spray", "non_food", None, None, "cooking spray"),
    # "a"/"one" are counts only as whole words ("Asparagus" had been 1 x "sparagus"), and "about" is not a food
    ("Asparagus spears", "food", None, None, "Asparagus spears"),
    ("All-purpose flour, for dredging", "food", None, None, "All-purpose flour"),
    ("About 2 tablespoons olive oil", "food", 2, "tbsp", "olive oil"),
    ("Accompaniment: lime wedges", "food", None, None, "lime wedges"),
])
def test_parse_line_cases(raw, kind, qty, unit, food):
    p = parse_line(raw)
    assert p.kind == kind
    assert (p.quantity == pytest.approx(qty)) if qty is not None else p.quantity is None
    assert p.unit == unit
    assert p.food == food


def test_package_size_and_prep():
    p = parse_line("1 (14 ounce) can diced tomatoes, drained")
    assert p.grams_as_written == pytest.approx(14 * 28.3495) and p.food == "tomatoes" and "drained" in p.prep
    assert parse_line("1 (12 fluid ounce) can beer").ml_as_written == pytest.approx(12 * 29.5735)


LB, OZ = 453.592, 28.3495


@pytest.mark.parametrize("raw,grams,food", [
    # a size per item, times the count
    ("1 (2 to 3 pound) whole chicken, cut into pieces", 2.5 * LB, "whole chicken"),
    ("1 5-to 6-pound leg of lamb, boned, rolled, tied", 5.5 * LB, "leg of lamb"),
    ("1 4 1/2-pound chicken, fat and giblets removed", 4.5 * LB, "chicken"),
    ("4 x 6oz boned duck breast", 24 * OZ, "boned duck breast"),
    ("4 boneless chicken breast halves (about 8 ounces each)", 32 * OZ, "boneless chicken breast halves"),
    ("2 15-ounce cans cannellini, drained", 30 * OZ, "cannellini"),
    ("5 long slender 10-ounce sweet potatoes", 50 * OZ, "long slender sweet potatoes"),
    ("1 1/4-ounce envelope active dry yeast", 0.25 * OZ, "active dry yeast"),       # one quarter-ounce envelope
    ("1 1/2-pound flank steak", 1.5 * LB, "flank steak"),                          # one steak of 1.5 lb
    ("1 (3- to 31/2-lb) boneless chuck roast", 3.25 * LB, "boneless chuck roast"),  # "31/2": a lost space
    ("1 (.25 ounce) package unflavored gelatin", 0.25 * OZ, "unflavored gelatin"),
    # the whole line's mass
    ("3 medium eggplants (2 pounds total), trimmed", 2 * LB, "eggplants"),
    ("12 large figs (about 1 1/2 pounds)", 1.5 * LB, "figs"),
    ("2 racks pork spareribs (about 6 1/2 pounds)", 6.5 * LB, "racks pork spareribs"),
    ("1 beef tenderloin, 2 1/2 to 3 lb.", 2.75 * LB, "beef tenderloin"),
    ("2 cups walnuts (about 8 ounces)", 8 * OZ, "walnuts"),
    ("14 ounces/400 g spaghetti", 14 * OZ, "spaghetti"),
    # not this food's mass
    ("1 refrigerated pie crust (from 15 ounce package), softened", None, "refrigerated pie crust"),
    ("1 qt carrot juice (from about 3 1/2 lb carrots)", None, "carrot juice"),
    ("1 bottle (12 fl oz) beer", None, "beer"),
])
def test_mass_stated_beside_the_count(raw, grams, food):
    """A mass printed beside a count or volume is the line's grams, and leaves the food phrase (the main
    ingredient of a roast had been 100 g by default, or one 14 g portion of 'chicken')."""
    p = parse_line(raw)
    assert (p.grams_as_written == pytest.approx(grams, rel=1e-3)) if grams else p.grams_as_written is None
    assert p.food == food


def test_metric_twin_of_a_volume():
    p = parse_line("1/2 cup/120 ml apple cider")
    assert p.ml_as_written == pytest.approx(120) and p.food == "apple cider"


def test_stated_servings():
    assert stated_servings("Preheat. Serves 4.") == 4
    assert stated_servings("Makes 12 cookies") == 12
    assert stated_servings("Yield: 6 to 8 servings") == 7
    assert stated_servings("Bake 25 minutes") is None


def test_allergen_rule_uncertain_never_free():
    lines = pd.DataFrame([
        {"recipe_id": "r1", "raw": "2 bananas", "kind": "food", "food_name": "Bananas, raw", "grounded": True},
        {"recipe_id": "r1", "raw": "1 cup whole milk", "kind": "food", "food_name": "Milk, whole", "grounded": True},
        {"recipe_id": "r2", "raw": "2 bananas", "kind": "food", "food_name": "Bananas, raw", "grounded": True},
        {"recipe_id": "r2", "raw": "1 packet zorblax", "kind": "food", "food_name": "Pralines", "grounded": False},
        {"recipe_id": "r3", "raw": "1 cup coconut milk", "kind": "food", "food_name": "Coconut milk", "grounded": True},
    ])
    al = recipe_allergens(lines).set_index("recipe_id")
    assert al.loc["r1", "milk"] == "contains" and al.loc["r1", "peanuts"] == "free"
    # an ungrounded line: nothing found is "uncertain", never "free"
    assert al.loc["r2", "peanuts"] == "uncertain" and al.loc["r2", "milk"] == "uncertain"
    assert al.loc["r3", "milk"] == "free" and al.loc["r3", "tree_nuts"] == "contains"   # coconut: FDA tree nut


def test_prepared_foods_carry_allergens_or_uncertainty():
    lines = pd.DataFrame([
        {"recipe_id": "cake", "raw": "1 (16 ounce) loaf frozen pound cake", "kind": "food", "food_name": "Cake, pound",
         "food_category": "Baked Products", "grounded": True},
        {"recipe_id": "jello", "raw": "1 (3 ounce) package JELL-O Cherry Gelatin", "kind": "food",
         "food_name": "Gelatin dessert", "food_category": "Sweets", "grounded": True},
        {"recipe_id": "fruit", "raw": "2 bananas", "kind": "food", "food_name": "Bananas, raw",
         "food_category": "Fruits and Fruit Juices", "grounded": True},
    ])
    al = recipe_allergens(lines).set_index("recipe_id")
    assert {a for a in ALLERGENS if al.loc["cake", a] == "contains"} == {"wheat", "gluten", "egg", "milk"}
    assert al.loc["cake", "peanuts"] == "uncertain"          # a prepared food is never proof of "free"
    assert (al.loc["jello"] == "uncertain").all()            # branded, prepared: nothing is "free"
    assert (al.loc["fruit"] == "free").all()


def test_line_allergens_look_alikes():
    assert line_allergens("1 cup peanut butter") == {"peanuts"}
    assert "egg" not in line_allergens("1 eggplant, cubed")
    assert "tree_nuts" not in line_allergens("1 tsp nutmeg")
    assert {"wheat", "gluten"} <= line_allergens("2 cups all-purpose flour")
    assert "wheat" not in line_allergens("1 cup rice flour")


def test_progress_log_every_tenth_with_rate_and_eta():
    lines = []
    report = ProgressLog(1000, "grounding phrases", lines.append, unit="phrases")
    for _ in range(250):
        report.advance(4)
    assert len(lines) == 10
    assert lines[0].startswith("grounding phrases: 100/1,000 phrases (10 %),") and "phrases/s" in lines[0]
    assert lines[-1].startswith("grounding phrases: 1,000/1,000 phrases (100 %)") and "ETA 0s" in lines[-1]
    ProgressLog(10, "quiet", None).advance(10)          # no log: nothing to call
    assert (duration(59), duration(75), duration(4000)) == ("59s", "1m15s", "1h06m")


def test_recipe_text_index_logs_progress_and_equals_one_plain_encode(tmp_path, encoder):
    db = tmp_path / "recipes.duckdb"
    with duckdb.connect(str(db)) as con:
        con.execute("create table recipes as select 'r' || lpad(i::varchar, 3, '0') as recipe_id, "
                    "'Dish ' || i as title from range(300) t(i)")
        con.execute("create table recipe_ingredient_lines as select * from (values ('r001', 'bananas', true), "
                    "('r001', 'whole milk', true), ('r001', 'zorblax', false)) t(recipe_id, food, grounded)")
    ids, texts = recipe_index_texts(db)
    assert ids[:2] == ["r000", "r001"] and texts[0] == "Dish 0: " and texts[1].startswith("Dish 1: ")
    assert {"bananas", "whole milk"} == set(texts[1].removeprefix("Dish 1: ").split(", "))
    lines = []
    index = build_recipe_text_index(db, encoder, progress=False, log=lines.append)
    assert index.ids == ids and index.manifest["max_tokens"] == RECIPE_MAX_TOKENS
    # the progress hook only observes: the same bits as one plain encode call
    plain = EmbeddingIndex.build(ids, encoder.encode(texts, max_tokens=RECIPE_MAX_TOKENS))
    assert np.array_equal(index.vectors, plain.vectors)
    assert len(lines) >= 3 and lines[-1].startswith("recipe text index: 300/300 recipes (100 %)")
    assert all("recipes/s" in line and "ETA" in line for line in lines)
    assert not encoder._model._forward_hooks            # the hook is removed afterwards


def test_recipe_assets_materialize(mini_home, tmp_path, monkeypatch):
    from dagster import materialize

    from assets.recipes.definitions import recipe_checks
    from pipelines.definitions import recipe_assets
    from resources import ArtifactStore, DataSources, MlflowTracker, TextEncoderResource
    from runtime.cli import main

    data = mini_home.parent / "data"
    monkeypatch.setenv("NUTRI_ATLAS_HOME", str(mini_home))
    res = materialize([*recipe_assets, *recipe_checks], raise_on_error=False, resources={
        "data": DataSources(data_dir=str(data)), "store": ArtifactStore(home=str(mini_home)),
        "text_encoder": TextEncoderResource(), "tracker": MlflowTracker(tracking_uri=f"sqlite:///{tmp_path / 'm.db'}")})
    checks = {c.check_name: c for c in res.get_asset_check_evaluations()}
    assert checks["lines_parsed_or_labelled"].passed and checks["per_serving_energy_in_range"].passed
    # The miniature KB has no peanut butter or salt, and the corpus has a made-up food: 3 of 17 food lines stay
    # ungrounded, below the 90 % bar, so the blocking check fails and the recipe index is not built.
    grounded = checks["food_lines_grounded"]
    assert not grounded.passed and grounded.metadata["value"].value < 0.9
    assert not res.success
    assert not (mini_home / "artifacts" / "recipe_text_index").exists()
    with duckdb.connect(str(mini_home / "recipes.duckdb"), read_only=True) as con:
        shake = con.execute("select food_id, grams from recipe_ingredient_lines where recipe_id='b/banana-milk-shake' "
                            "order by position").fetchall()
        assert shake[0][0] in ("sr:09040", "fndds:63107010") and shake[1][0].startswith(("sr:01077", "fndds:"))
        nut = con.execute("select servings, servings_method, energy_kcal_per_serving from recipe_nutrition "
                          "where recipe_id='b/banana-milk-shake'").fetchone()
        assert nut[0] == 2 and nut[1] == "stated" and 100 < nut[2] < 300
        kale = con.execute("select kind from recipe_ingredient_lines where recipe_id='k/kale-salad' order by position").fetchall()
        assert [k[0] for k in kale][:3] == ["heading", "food", "non_food"]
        al = con.execute("select peanuts, milk from recipe_allergens where recipe_id='b/banana-bowl'").fetchone()
        assert al == ("contains", "contains")
        model_tags = con.execute("select count(*) from recipe_tags where origin='model'").fetchone()[0]
        assert model_tags >= 2      # the untagged Allrecipes recipes got a predicted meal type
    assert main(["recipes", "show", "b/banana-milk-shake", "--json"]) == 0
    assert main(["recipes", "show", "no/such-recipe"]) == 2


def test_frequent_ingredient_phrases_skip_the_ranking():
    """'milk' in a recipe is cow's milk (the ranking had given 'Milk, human' to 7,163 lines), and a name the
    catalog lacks leaves its phrase to the ranking."""
    import numpy as np
    import pandas as pd

    from assets.recipes.grounding import NAMED_SCORE, ground_lines, ingredient_rows

    class Catalog:
        names = ["Milk, human", "Milk, whole", "Flour, barley"]
        ids = ["h", "w", "b"]
        categories = ["Human milk", "Dairy and Egg Products", "Cereal Grains and Pasta"]
        portions: dict = {}

    class Grounder:
        catalog = Catalog()
        ranked: list[str] = []

        def match_phrases(self, phrases, batch=4096):
            self.ranked += phrases
            return np.zeros(len(phrases), dtype=np.int64), np.full(len(phrases), 0.9, dtype=np.float32)

    assert ingredient_rows(Catalog()) == {p: 1 for p in ("milk", "cold milk", "warm milk", "hot milk")}
    g = Grounder()
    lines = pd.DataFrame({"recipe_id": ["r", "r"], "kind": ["food", "food"], "food": ["Milk", "flour"],
                          "quantity": [None, None], "unit": [None, None], "grams_as_written": [None, None],
                          "ml_as_written": [None, None]})
    out = ground_lines(lines, g, progress=False)
    assert g.ranked == ["flour"]                       # "Flour, wheat, all-purpose ..." is not in this catalog
    assert out.food_name.tolist() == ["Milk, whole", "Milk, human"]
    assert out.confidence.iloc[0] == NAMED_SCORE and out.grounded.all()
