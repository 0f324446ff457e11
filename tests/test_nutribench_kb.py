"""NutriBench: the paper KB holds no FNDDS food or portion, the report's error kinds and labels, cuisine-aware
Stage 1 (aliases, the wet-state check, dish decomposition) and the parser's metric-meal rules."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from runtime.config import HomeLayout
from runtime.cuisine import alias_phrase, match_dish
from runtime.kb import Portion
from runtime.meal_parser import parse_meal
from runtime.stages.ground import Grounder, names_dish, wet_conflict


@pytest.fixture(scope="module")
def catalog(mini_home):
    from runtime.catalog import FoodCatalog

    return FoodCatalog.load(HomeLayout(mini_home), use_gat=False)


def test_paper_kb_has_no_fndds_food_and_no_fndds_portion(catalog, encoder):
    full = Grounder(catalog, encoder, kb_setting="full")
    assert any(str(s).startswith("fndds") for s in catalog.sources)        # the full KB does hold FNDDS foods
    # an FNDDS portion merged onto an SR food, as deduplication leaves it (added here if the build had none)
    sr_row = next(i for i, s in enumerate(catalog.sources) if s == "sr28")
    catalog.portions.setdefault(sr_row, []).append(Portion("1 banana", 1.0, 126.0, "fndds_2017_2018"))
    merged = [i for i, ps in catalog.portions.items() if catalog.sources[i] in ("sr28", "foundation")
              and any(p.source.startswith("fndds") for p in ps)]
    assert merged
    paper = Grounder(catalog, encoder, kb_setting="paper")
    pool = set(paper.pool.tolist())
    assert pool and all(catalog.sources[i] in ("sr28", "foundation") for i in pool)
    assert not any(str(catalog.sources[i]).startswith("fndds") for i in pool)
    assert set(paper.portions) <= pool
    assert all(not p.source.startswith("fndds") for ps in paper.portions.values() for p in ps)
    assert all(p.source in ("sr28", "sr_legacy", "foundation") for ps in paper.portions.values() for p in ps)
    # what grounding hands out under paper: foods of the pool, portions without FNDDS
    for item in paper.ground([parse_meal("a banana and a slice of cheese pizza")])[0]:
        assert item.source in ("sr28", "foundation")
        assert all(not c.source.startswith("fndds") for c in item.candidates)
        assert all(not p["source"].startswith("fndds") for c in item.candidates for p in c.portions)
        assert "FNDDS" not in item.grams_method
    assert any(p.source.startswith("fndds") for ps in full.portions.values() for p in ps)
    assert paper.plain_row("pizza") is None or catalog.sources[paper.plain_row("pizza")] in ("sr28", "foundation")
    catalog.portions[sr_row].pop()


def test_grounded_items_say_why_they_were_not_grounded(catalog, encoder):
    g = Grounder(catalog, encoder, kb_setting="paper")
    items = g.ground([parse_meal("100 g of zorblax")], cuisine=True)[0]
    assert len(items) == 1 and not items[0].grounded
    assert "zorblax" in items[0].reason and "paper KB" in items[0].reason


def _row(desc, carb, pred, trace):
    return pd.Series({"meal_description": desc, "carb": carb, "pred_carb": pred, "energy": 0.0, "pred_energy": 0.0,
                      "trace": trace}).to_frame().T.itertuples(index=False).__next__()


def _t(phrase, grams, method="mass as written", grounded=True, part_of=None):
    return {"phrase": phrase, "grams": grams, "grams_method": method, "grounded": grounded, "reason": "",
            "part_of": part_of}


def test_error_kinds():
    from evaluation.nutribench import error_kind

    assert error_kind(_row("100g of rice", 28, 30, [_t("rice", 100)])) == "correct"
    assert error_kind(_row("100g of rice", 28, -1, [])) == "parse_miss"
    assert error_kind(_row("100g of rice and 50g of beans", 40, 28, [_t("rice", 100)])) == "parse_miss"
    assert error_kind(_row("100g of zorblax", 40, 0, [_t("zorblax", 100, grounded=False)])) == "grounding_miss"
    assert error_kind(_row("a cup of rice", 45, 20, [_t("rice", 100, "default 100 g (no portion)")])) == "portion_miss"
    assert error_kind(_row("100g of rice", 80, 28, [_t("rice", 100)])) == "value_disagreement"
    # a decomposed dish reads its written amount once
    parts = [_t("corn flour", 90, part_of="ugali"), _t("water", 210, part_of="ugali")]
    assert error_kind(_row("300g of ugali", 80, 60, parts)) == "value_disagreement"


def test_report_labels_dev_as_tuned_and_carries_the_disclosure(tmp_path):
    from evaluation.nutribench import run_benchmark, small_copy, split_label, write_report

    assert split_label(tmp_path / "nutribench_v2_dev.csv.gz") == "dev (tuned)"
    assert "dev" not in split_label(tmp_path / "heldout.csv").split(" (")[0]
    df = pd.DataFrame({"id": [1, 2], "meal_description": ["100g of rice", "a banana"], "carb": [28, 23],
                       "protein": [2, 1], "fat": [0, 0], "energy": [130, 90], "country": ["IND", "USA"],
                       "serving_type": ["metric", "natural"]})
    data = tmp_path / "rows.csv"
    df.to_csv(data, index=False)
    trace = [_t("rice", 100)]
    preds = iter([{"carb_g": 28, "protein_g": 2, "fat_g": 0, "energy_kcal": 130, "trace": trace}, None])
    pred, metrics = run_benchmark(df, lambda texts: [next(preds) for _ in texts], progress=False)
    paths = write_report(pred, metrics, {}, data, tmp_path / "reports", "deterministic", "full")
    rep = json.loads(paths["report"].read_text())
    assert rep["split"].endswith("(not the dev split)") and "FNDDS 2017-2018" in rep["disclosure"]
    assert rep["usa_vs_other"]["usa"]["carb"] == 0.0 and rep["usa_vs_other"]["other"]["carb"] == 1.0
    counts = rep["error_breakdown"]["counts"]["all/carb"]
    assert counts["correct"]["rows"] == 1 and counts["parse_miss"]["rows"] == 1
    assert len(rep["error_breakdown"]["worst_20_by_kind"]["parse_miss"]) == 1
    small = small_copy(rep, n_worst=1)
    assert "worst_20_carb" not in small and small["error_breakdown"]["counts"] == rep["error_breakdown"]["counts"]
    assert all(len(v) <= 1 for v in small["error_breakdown"]["worst_by_kind"].values())


def test_cuisine_aliases_and_dishes():
    assert alias_phrase("boiled maize") == "corn, sweet, yellow, cooked"      # the grain boiled, not the dry grain
    assert alias_phrase("maize flour") == "corn flour"
    assert alias_phrase("groundnuts") == "peanuts"
    assert "chapati or roti" in alias_phrase("chapatti")
    assert alias_phrase("rotisserie chicken") == "rotisserie chicken"
    assert match_dish("whole maize flour ugali").name == "stiff maize porridge"
    assert match_dish("hard maize grain porridge").name == "stiff maize porridge"
    # the flour's share as each table has it: Kenya's ugali, DR Congo's hard porridge, a recipe's nshima
    assert [match_dish(d).parts[0][1] for d in ("ugali", "hard maize porridge", "nshima")] == [0.18, 0.37, 0.30]
    assert match_dish("coffee mixed with sugar").name == "coffee with sugar"
    assert match_dish("tea with buffalo milk").name == "tea with milk"
    assert match_dish("boiled rice") is None
    assert names_dish("Porridge, maize, stiff", match_dish("ugali"))
    assert not names_dish("Corn flour, whole-grain, white", match_dish("ugali"))
    # a filling in a bun or roll is a sandwich; "hot dog" and "hamburger" inside it are their meat
    assert match_dish("frankfurter in a white bun").parts == (("white bun", 0.45), ("frankfurter", 0.55))
    assert match_dish("beef hot dog on a plain white bun").parts[1][0] == "beef frankfurter"
    assert match_dish("hamburger on a wheat bun").parts[1][0] == "ground beef patty, cooked"
    assert match_dish("hot dog on a bun with chili").parts[1][0] == "frankfurter with chili"
    assert match_dish("butter on a roll") is None and match_dish("egg roll") is None
    # American shorthand into SR Legacy's words, without touching neighbours
    assert "low calorie" in alias_phrase("diet pepper soft drink")
    assert alias_phrase("whole milk") == "milk, whole, 3.25% milkfat"
    assert alias_phrase("mustard") == "mustard, prepared, yellow"
    assert alias_phrase("honey mustard") == "honey mustard" and alias_phrase("mustard greens") == "mustard greens"


def test_wet_state_check():
    assert wet_conflict("maize porridge", "Cereals ready-to-eat, corn flakes", 84.0) == 1.0
    assert wet_conflict("fruit punch", "Candied fruit", 82.7) == 1.0
    assert wet_conflict("maize flour", "Corn flour, whole-grain, white", 76.9) == 0.0
    assert wet_conflict("black beans", "Beans, black, mature seeds, raw", 62.4) == 1.0
    assert wet_conflict("black beans", "Beans, black, mature seeds, cooked, boiled", 23.7) == 0.0
    assert wet_conflict("white bread", "Bread, white", 49.0) == 0.0


def test_dish_decomposition_splits_the_written_mass(catalog, encoder):
    g = Grounder(catalog, encoder, kb_setting="paper")
    items = g.ground([parse_meal("300g of ugali and a banana")], cuisine=True)[0]
    parts = [it for it in items if it.part_of]
    assert parts and {it.part_of for it in parts} == {"stiff maize porridge"}
    assert sum(it.grams for it in parts) == pytest.approx(300.0)
    assert len(g.ground([parse_meal("300g of ugali and a banana")])[0]) == 2   # without cuisine: one per mention


def test_parser_rules_for_metric_meals():
    phrases = [(m.phrase, m.grams_as_written) for m in
               parse_meal("I had 22.2g of fresh chicken wings (22.2g of chicken fresh meat, wing) and a piece of "
                          "pineapple pie that's 44.8g, plus 325g of water to wash it down.")]
    assert phrases == [("fresh chicken wings", 22.2), ("pineapple pie", 44.8), ("water", 325.0)]
    ms = parse_meal("3g of salt, 105 white sorghum flour and 1g of stock cubes")
    assert [(m.phrase, m.grams_as_written) for m in ms][1] == ("white sorghum flour", 105.0)
    assert parse_meal("3 eggs and 10g of butter")[0].unit_kind == "count"
    assert [(m.phrase, m.unit) for m in parse_meal("I'm snacking on a cup of strawberries")] == [("strawberries", "cup")]
    assert parse_meal("a glass of milk")[0].unit == "glass"          # a container word keeps its double s
    assert parse_meal("a frankfurter on a bun")[0].phrase == "frankfurter on a bun"


@pytest.mark.slow
def test_paper_kb_of_the_build_has_no_fndds():
    """On the full build (``NUTRI_ATLAS_BUILD_HOME``): the build does merge FNDDS portions onto SR and Foundation
    foods, and the paper setting hands out none of them, nor any FNDDS food."""
    import os
    from pathlib import Path

    from runtime.catalog import FoodCatalog

    home = os.environ.get("NUTRI_ATLAS_BUILD_HOME", "")
    if not home or not (Path(home) / "kb.duckdb").exists():
        pytest.skip("no full build: set NUTRI_ATLAS_BUILD_HOME to a materialized project home")
    cat = FoodCatalog.load(HomeLayout(Path(home)), use_gat=False)
    merged = sum(1 for i, ps in cat.portions.items() if cat.sources[i] in ("sr28", "foundation")
                 for p in ps if p.source.startswith("fndds"))
    assert merged > 0
    pool = cat.kb_pool("paper")
    assert not any(str(cat.sources[i]).startswith("fndds") for i in pool)
    portions = cat.kb_portions("paper")
    assert set(portions) <= set(pool.tolist())
    assert not any(p.source.startswith("fndds") for ps in portions.values() for p in ps)


def test_plainness_prefers_fndds_unspecified_forms_and_restaurant_versions_are_pushed_down():
    from runtime.stages.ground import _plainness, state_penalty
    assert _plainness("Pork chop, NS as to cooking method, NS as to fat eaten") == 0
    assert _plainness("Walnuts, excluding honey roasted") == 0
    assert _plainness("Apple, raw") == 1
    assert _plainness("Pork chop, fried, NS as to fat eaten") == 2 and _plainness("Walnuts, honey roasted") == 2
    assert state_penalty("steamed broccoli", "Broccoli, cooked, from restaurant") == 1.0
    assert state_penalty("broccoli from a restaurant", "Broccoli, cooked, from restaurant") == 0.0
    from runtime.stages.ground import brand_penalty
    assert brand_penalty("salad with grilled chicken", "McDONALD'S, Bacon Ranch Salad with Grilled Chicken") == 1.0
    assert brand_penalty("mcdonald's salad", "McDONALD'S, Bacon Ranch Salad with Grilled Chicken") == 0.0
    assert brand_penalty("salad with grilled chicken", "Chicken or turkey garden salad") == 0.0


def test_metric_meal_wordings_the_parser_reads_as_food_first():
    # a state given in a relative clause comes before the food, as USDA's names and the encoder read it
    assert [m.phrase for m in parse_meal("7.9 grams of chives that were steamed and 20 g of rice that I boiled")] \
        == ["steamed chives", "boiled rice"]
    assert parse_meal("30 g of maize flour which I've boiled")[0].phrase == "boiled maize flour"
    assert parse_meal("50 g of rice that has vegetables in it")[0].phrase == "rice that has vegetables in it"
    # the meal a sentence names, and what gathers the foods, are not foods
    assert [m.phrase for m in parse_meal("I just had a lunch that consisted of 242.7g of cabbage, 100g of chicken")] \
        == ["cabbage", "chicken"]
    for text in ("a mix of 20 g of rice and 30 g of beans", "I had a dinner plate with 20 g of rice and 30 g of beans"):
        assert [m.phrase for m in parse_meal(text)] == ["rice", "beans"]


def test_aliases_for_names_the_encoder_reads_as_another_food():
    assert alias_phrase("raw chicken egg") == "egg, whole, raw"
    assert alias_phrase("boiled hen egg") == "boiled egg, whole"
    assert alias_phrase("chicken egg whites") == "chicken egg whites"
    assert alias_phrase("semi-skimmed milk") == "milk, reduced fat (2%)"
    assert alias_phrase("boiled cowpeas") == "boiled cowpeas, common, mature seeds"
    assert alias_phrase("cowpea leaves") == "cowpea leaves"
    assert alias_phrase("salty sticks") == "pretzels, hard"
    assert alias_phrase("corn bread") == "bread, cornbread"
    assert alias_phrase("full-cream milk powder") == "milk, dry, whole, not reconstituted"
    assert alias_phrase("oats with sugar made with milk") == "oatmeal with sugar made with milk"
    assert match_dish("polenta").name == "polenta"
    for steamed in ("steamed glutinous rice", "steamed polished glutinous rice", "sticky rice"):
        assert match_dish(steamed).name == "steamed glutinous rice"
    assert alias_phrase("polished rice") == "white rice"
    assert match_dish("coconut leaf-wrapped glutinous rice").name == "steamed glutinous rice"
    assert match_dish("cooked glutinous white rice") is None     # the boiled form stays USDA's cooked glutinous rice
    assert match_dish("glutinous rice flour") is None


def test_a_weight_after_the_food_goes_to_the_food_not_to_the_verb_before_it():
    def phrases(text):
        return [(m.phrase, m.grams_as_written) for m in parse_meal(text)]
    assert phrases("I enjoyed a fast food breakfast burrito weighing 110 grams and dipped it in 10.5 grams of red "
                   "salsa.") == [("fast food breakfast burrito", 110.0), ("red salsa", 10.5)]
    assert phrases("For my snack, I poured myself 240 grams of tap water and grabbed a raw orange weighing 154 "
                   "grams.") == [("tap water", 240.0), ("raw orange", 154.0)]
    assert phrases("For lunch, I’ll be eating a raw apple weighing 200 grams along with 240 grams of tap water.") \
        == [("raw apple", 200.0), ("tap water", 240.0)]
    # an article after "on", "in", "with" is inside the food's name
    assert phrases("For lunch, I'm having a plain beef hot dog sandwich on a white bun weighing 102.0g.") \
        == [("plain beef hot dog sandwich on a white bun", 102.0)]
    assert phrases("a soft serve vanilla ice cream cone in a waffle cone (255.0g)") \
        == [("soft serve vanilla ice cream cone in a waffle cone", 255.0)]


def test_sr_words_only_for_the_paper_kb_and_airy_snacks_by_volume():
    from runtime.portions import category_density
    assert alias_phrase("chocolate milk") == "chocolate milk"                  # the full KB has FNDDS's own
    assert alias_phrase("chocolate milk", sr_words=True) == "milk, chocolate, fluid, commercial, reduced fat"
    assert alias_phrase("low-fat chocolate milk", sr_words=True) == "milk, chocolate, lowfat"
    assert alias_phrase("milk", sr_words=True) == "milk, reduced fat, fluid, 2% milkfat"
    assert alias_phrase("coconut milk", sr_words=True) == "coconut milk"
    assert alias_phrase("root beer", sr_words=True) == "root beer"
    assert alias_phrase("green iced tea", sr_words=True) == "beverages, tea, green, ready-to-drink, sweetened"
    assert "low calorie" in alias_phrase("diet cola", sr_words=True)
    assert category_density("Snacks", "Snacks, potato chips, plain, salted")[0] == 0.1
    assert category_density("Popcorn", "Popcorn, microwave, plain")[0] == 0.04
    assert category_density("Vegetable oils", "Oil, olive")[0] == 0.92


def test_a_bag_of_chips_is_a_single_serving_bag_not_a_retail_one():
    from runtime.kb import Portion
    from runtime.portions import grams_for
    retail = [Portion("bag (6 oz)", 1.0, 170.0, "sr"), Portion("oz", 1.0, 28.35, "sr")]
    chips = ("Snacks", "Snacks, potato chips, plain, salted")
    assert grams_for(parse_meal("a bag of potato chips")[0], retail, *chips)[0] == 57.0
    assert grams_for(parse_meal("a small bag of potato chips")[0], retail, *chips)[0] == 28.0
    # a food that is not an airy snack keeps its own bag, and so does a single-serving bag of chips
    assert grams_for(parse_meal("a bag of peanuts")[0], retail, "Legumes", "Peanuts, roasted")[0] == 170.0
    assert grams_for(parse_meal("a bag of potato chips")[0], [Portion("bag", 1.0, 43.0, "sr")], *chips)[0] == 43.0


def test_a_food_named_with_its_oil_is_the_food_and_the_oil_when_weighed(catalog, encoder):
    assert match_dish("lettuce salad with olive oil").parts == (("lettuce salad", 0.9), ("olive oil", 0.1))
    assert match_dish("potato stew with chicken and vegetable oil").parts == \
        (("potato stew with chicken", 0.95), ("vegetable oil", 0.05))
    assert match_dish("boiled kale with oil").parts[1] == ("vegetable oil", 0.05)
    assert match_dish("olive oil") is None
    g = Grounder(catalog, encoder, kb_setting="paper")
    weighed = g.ground([parse_meal("200 g of lettuce salad with olive oil")], cuisine=True)[0]
    assert [(it.part_of, round(it.grams)) for it in weighed] == [("lettuce salad with olive oil", 180),
                                                                 ("lettuce salad with olive oil", 20)]
    # a counted food keeps its own portion: "one fried egg cooked in oil" is not 250 g of egg
    counted = g.ground([parse_meal("one fried egg cooked in oil")], cuisine=True)[0]
    assert len(counted) == 1 and counted[0].part_of is None


def test_a_condiment_is_not_what_a_meal_item_means_unless_said():
    from runtime.stages.ground import condiment_unsaid
    assert condiment_unsaid("tomato salad", "Salad dressing, bacon and tomato") == 1.0
    assert condiment_unsaid("Fenugreek leaves Bhaji", "Spices, fenugreek seed") == 1.0
    assert condiment_unsaid("french dressing", "Salad dressing, french") == 0.0
    assert condiment_unsaid("pasta with cream sauce", "Sauce, pasta") == 0.0
    assert condiment_unsaid("tomato", "Tomatoes, raw") == 0.0
    assert match_dish("mixed salad with French dressing").parts == (("mixed salad", 0.85), ("French dressing", 0.15))
    assert alias_phrase("raw chicken without skin") == "raw chicken meat only"
    assert alias_phrase("raw medium fat beef") == "raw beef, lean and fat"
    assert alias_phrase("potatoes without skin") == "potatoes without skin"


def test_cuisine_mode_orders_below_a_food_the_candidate_adds():
    from types import SimpleNamespace

    g = Grounder.__new__(Grounder)        # the re-ranking alone, over two names
    g.catalog = SimpleNamespace(names=["Rice, cooked, with milk", "Rice, cooked, NFS"], per100=np.zeros((2, 1)),
                                col={"carb_g": 0})
    rows, scores = np.array([[0, 1]]), np.array([[0.95, 0.93]])
    assert g.rerank(["boiled rice"], rows, scores, wet_check=True)[0][0, 0] == 1
    assert g.rerank(["rice pudding with milk"], rows, scores, wet_check=True)[0][0, 0] == 0


def _one_category_grounder(catalog, encoder) -> Grounder:
    """A paper-KB grounder over a copy of the catalog whose foods are all in one USDA category."""
    import copy

    cat = copy.copy(catalog)
    cat.categories = ["Test category"] * len(catalog.categories)
    g = Grounder(cat, encoder, kb_setting="paper")
    assert len(g.pool) >= 4
    return g


def test_an_amount_the_match_has_no_portion_for_is_weighed_by_a_near_candidates_portion(catalog, encoder):
    from runtime.meal_parser import Mention

    g = _one_category_grounder(catalog, encoder)
    best, other, near, far = g.pool.tolist()[:4]
    g.catalog.categories[other] = "Another category"
    g.portions = {**g.portions, best: [], near: [Portion("packet", 1.0, 9.0, "sr28")],
                  other: [Portion("packet", 1.0, 500.0, "sr28")], far: [Portion("packet", 1.0, 12.0, "sr28")]}
    packet = Mention("ketchup", 1.0, "packet", "count", None, None, "a packet of ketchup")
    rows, scores = np.array([best, other, near, far]), np.array([0.9, 0.89, 0.85, 0.85])
    grams, how = g.grams_of(packet, rows, scores)
    # the nearest candidate of the same category with a packet, not the other category's nearer one
    assert grams == 9.0 and catalog.names[near] in how and "the match has none" in how
    # a candidate scored too far below the match lends nothing (and two foods with a packet make no median)
    grams, how = g.grams_of(packet, rows, np.array([0.9, 0.89, 0.70, 0.70]))
    assert how.startswith("packet = 50 g (a snack package")
    # the match's own portion for the unit wins over any candidate's
    g.portions[best] = [Portion("packet", 1.0, 14.0, "sr28")]
    assert g.grams_of(packet, rows, scores) == (14.0, "portion '1 packet'")
    # a mass as written is never replaced
    weighed = Mention("ketchup", 20.0, "g", "mass", None, 20.0, "20 g of ketchup")
    assert g.grams_of(weighed, rows, scores)[0] == 20.0


def test_a_unit_no_candidate_has_is_the_median_of_that_unit_in_the_matchs_category(catalog, encoder):
    from runtime.meal_parser import Mention

    g = _one_category_grounder(catalog, encoder)
    rows = g.pool.tolist()[:4]
    g.portions = {rows[0]: [Portion("cup", 1.0, 245.0, "sr28")],
                  rows[1]: [Portion("tube", 1.0, 50.0, "sr28")], rows[2]: [Portion("tubes", 2.0, 120.0, "sr28")],
                  rows[3]: [Portion("tube", 1.0, 64.0, "sr28")]}
    tube = Mention("yogurt", 1.0, "tube", "count", None, None, "a tube of yogurt")
    grams, how = g.grams_of(tube, np.array([rows[0]]), np.array([0.9]))
    assert grams == 60.0 and "median 'tube' portion of 3" in how
    # under three foods with the unit there is no median: the match's own portion stays
    del g._unit_grams
    g.portions.pop(rows[3])
    assert g.grams_of(tube, np.array([rows[0]]), np.array([0.9]))[0] == 245.0
    assert g.category_unit_grams(g.catalog.categories[rows[0]], "tube") is None
    # a retail unit takes no median even where three foods have it ("a package of peanuts" is not a 16-oz jar)
    g.portions = {rows[0]: [Portion("cup", 1.0, 245.0, "sr28")],
                  **{r: [Portion("package", 1.0, 400.0, "sr28")] for r in rows[1:4]}}
    del g._unit_grams
    package = Mention("peanuts", 1.0, "package", "count", None, None, "a package of peanuts")
    assert g.category_unit_grams(g.catalog.categories[rows[0]], "package") == (400.0, 3)
    assert "median" not in g.grams_of(package, np.array([rows[0]]), np.array([0.9]))[1]


def test_a_package_word_between_the_size_and_its_unit():
    got = [(m.phrase, m.unit, m.size) for t in ("a small single serving bag of potato chips",
                                                 "a snack-sized tub of pretzels", "a tube of low-fat yogurt",
                                                 "one school-sized container of grape juice",
                                                 "I'm snacking on a small bag of plain potato chips")
           for m in parse_meal(t)]
    assert got == [("potato chips", "bag", "small"), ("pretzels", "tub", None), ("low-fat yogurt", "tube", None),
                   ("grape juice", "container", None), ("plain potato chips", "bag", "small")]
    # "a single serving of" is still a serving, and "on a" before a food stays in its name
    assert [(m.phrase, m.unit) for m in parse_meal("a single serving of chips")] == [("chips", "serving")]
    assert [m.phrase for m in parse_meal("a hot dog on a white bun")] == ["hot dog on a white bun"]


def test_a_plain_name_ending_in_y_finds_its_plural_family(catalog, encoder):
    import copy

    cat = copy.copy(catalog)
    g0 = Grounder(catalog, encoder, kb_setting="paper")
    row = g0.pool.tolist()[0]
    cat.names = list(catalog.names)
    cat.names[row] = "Jellies"
    g = Grounder(cat, encoder, kb_setting="paper")
    assert g.plain_row("jelly") == row          # "jelly" is "Jellies", not a name with "jelly" in it


def test_sr_words_for_buns_franks_sparkling_water_and_espresso_drinks():
    assert alias_phrase("white bun", sr_words=True) == "rolls, hamburger or hotdog, plain"
    assert alias_phrase("beef hot dog", sr_words=True) == "frankfurter, beef, heated"
    assert alias_phrase("hot dog sandwich", sr_words=True) == "hot dog sandwich"   # the sandwich is a dish
    assert alias_phrase("white bun") == "white bun"                                 # the full KB has FNDDS's own
    assert alias_phrase("unsweetened carbonated water", sr_words=True) == "beverages, carbonated, club soda"
    assert alias_phrase("sweetened carbonated water", sr_words=True) == "sweetened carbonated water"
    assert alias_phrase("decaf cola", sr_words=True) == "beverages, carbonated, cola, without caffeine"
    assert match_dish("nonfat latte").name == "latte" and match_dish("a medium cappuccino").name == "cappuccino"
    assert match_dish("latte").parts[0] == ("coffee, brewed, espresso", 0.2)


def test_a_sandwich_is_decomposed_unless_the_food_names_the_mentioned_sandwich():
    dish = match_dish("plain hot dog sandwich on a white bun")
    assert dish.name == "sandwich"
    assert names_dish("Hot dog sandwich, beef, on white bun", dish, "plain hot dog sandwich on a white bun")
    # "sandwich" alone is in an ice-cream sandwich too
    assert not names_dish("Ice cream cookie sandwich", dish, "plain hot dog sandwich on a white bun")
    assert names_dish("Ice cream cookie sandwich", dish)          # without the mention: the dish's words only


def test_sr_words_keep_a_diet_soda_diet_and_name_common_us_foods():
    assert "low calorie" in alias_phrase("diet fruit-flavored soft drink", sr_words=True)
    assert alias_phrase("caffeine-free fruit-flavored soft drink", sr_words=True) == \
        "beverages, carbonated, lemon-lime soda, no caffeine"
    assert alias_phrase("yeast doughnut", sr_words=True) == "doughnuts, yeast-leavened, glazed, enriched"
    assert alias_phrase("mozzarella cheese", sr_words=True) == "cheese, mozzarella, whole milk"
    assert alias_phrase("mozzarella sticks", sr_words=True) == "mozzarella sticks"       # the fried appetizer
    assert alias_phrase("part-skim mozzarella cheese", sr_words=True) == "part-skim mozzarella cheese"
    assert "fruit punch" in alias_phrase("Capri Sun pouch", sr_words=True)


def test_a_can_is_twelve_ounces_and_a_drink_container_a_juice_cup():
    from runtime.meal_parser import Mention
    from runtime.portions import grams_for
    soda = [Portion("can or bottle (16 fl oz)", 1.0, 493.0, "sr"), Portion("fl oz", 1.0, 30.8, "sr")]
    can = Mention("root beer", 1.0, "can", "count", None, None, "a can of root beer")
    grams, how = grams_for(can, soda, "Beverages", "Beverages, carbonated, root beer")
    assert round(grams) == round(355 / 29.5735 * 30.8) and "can = 355 ml" in how
    juice = Mention("apple juice", 1.0, "container", "count", None, None, "a container of apple juice")
    grams, how = grams_for(juice, [Portion("cup", 1.0, 248.0, "sr")], "Fruits and Fruit Juices",
                           "Apple juice, canned or bottled, unsweetened")
    assert round(grams) == round(125 / 236.588 * 248) and "of a drink" in how
    # a container of yogurt is not a juice cup
    yogurt = Mention("yogurt", 1.0, "container", "count", None, None, "a container of yogurt")
    assert "of a drink" not in grams_for(yogurt, [], "Dairy and Egg Products", "Yogurt, plain, whole milk")[1]


def test_plain_names_inside_a_dish_go_to_their_plain_food(catalog, encoder):
    import copy

    g0 = Grounder(catalog, encoder, kb_setting="paper")
    rows = g0.pool.tolist()
    cat = copy.copy(catalog)
    cat.names = list(catalog.names)
    cat.names[rows[0]] = "Jellies"
    g = Grounder(cat, encoder, kb_setting="paper")
    r, s = np.array([[rows[1], rows[0], rows[2]]]), np.array([[0.9, 0.8, 0.7]])
    g._plain_first(["jelly"], r, s)
    assert r[0, 0] == rows[0] and s[0, 0] >= 1.0
    items = g.ground([parse_meal("a peanut butter and jelly sandwich")], cuisine=True)[0]
    assert any(it.part_of == "sandwich" and it.name == "Jellies" for it in items)


def test_a_container_of_fruit_in_juice_or_syrup_is_not_a_drink():
    from runtime.meal_parser import Mention
    from runtime.portions import grams_for
    fruit = Mention("canned peaches", 1.0, "container", "count", None, None, "a container of canned peaches")
    how = grams_for(fruit, [Portion("cup", 1.0, 244.0, "sr")], "Fruits and Fruit Juices",
                    "Peaches, canned, heavy syrup, drained")[1]
    assert "of a drink" not in how
    sauce = Mention("applesauce", 1.0, "pouch", "count", None, None, "a pouch of applesauce")
    assert "of a drink" not in grams_for(sauce, [], "Fruits and Fruit Juices", "Applesauce, canned, sweetened")[1]


def test_sr_words_for_milk_by_fat_level_oatmeal_and_fried_chicken_parts():
    assert alias_phrase("skim milk", sr_words=True).startswith("milk, nonfat, fluid")
    assert alias_phrase("low-fat milk", sr_words=True).startswith("milk, lowfat, fluid, 1% milkfat")
    assert alias_phrase("2% milk", sr_words=True).startswith("milk, reduced fat, fluid, 2% milkfat")
    assert alias_phrase("whole milk", sr_words=True) == "milk, whole, 3.25% milkfat, with added vitamin d"
    assert alias_phrase("low-fat chocolate milk", sr_words=True) == "milk, chocolate, lowfat"   # not plain milk
    assert alias_phrase("oatmeal", sr_words=True).startswith("cereals, oats, regular and quick")
    assert alias_phrase("fried chicken drumstick", sr_words=True) == \
        "chicken, broilers or fryers, drumstick, meat and skin, cooked, fried, batter"


def test_a_filling_on_a_biscuit_or_english_muffin_is_a_sandwich():
    assert match_dish("sausage on a biscuit").parts == (("biscuit", 0.45), ("sausage", 0.55))
    assert match_dish("egg and cheese on an english muffin").parts[0] == ("english muffin", 0.45)
    assert match_dish("cream cheese on a bagel") is None          # a spread on bread is one food


def test_commonwealth_words_and_word_traps_are_aliased():
    assert alias_phrase("sweet plain biscuits") == "cookie, butter or sugar"
    assert alias_phrase("biscuits") == "biscuits"                 # a plain biscuit may be the US one
    assert alias_phrase("crisp bread") == "crackers, crispbread"
    assert alias_phrase("high gluten white bread") == "white bread"      # not gluten-free bread
    assert alias_phrase("boiled sugar") == "sugars, granulated"
    assert alias_phrase("Bengal gram dhal sambar") == "sambar, vegetable stew"


def test_sr_words_for_snack_bars_energy_drinks_decaf_and_roast_chicken():
    assert alias_phrase("chewy granola bar", sr_words=True) == "snacks, granola bars, soft, uncoated, plain"
    assert alias_phrase("XS energy drink", sr_words=True) == "beverages, energy drink, sugar free"
    assert alias_phrase("Cheetos", sr_words=True).startswith("snacks, corn-based, extruded, puffs")
    assert alias_phrase("instant fruit-flavored oatmeal", sr_words=True).startswith("cereals, oats, instant")
    assert alias_phrase("decaffeinated coffee", sr_words=True).endswith("decaffeinated")
    assert alias_phrase("cola soft drink", sr_words=True) == "beverages, carbonated, cola, regular"
    assert alias_phrase("grilled chicken breast", sr_words=True) == "grilled chicken breast"


def test_a_sandwich_whose_best_food_adds_a_filling_is_decomposed(catalog, encoder):
    import copy

    g0 = Grounder(catalog, encoder, kb_setting="paper")
    cat = copy.copy(catalog)
    cat.names = list(catalog.names)
    added, same = g0.pool.tolist()[:2]
    cat.names[added] = "Sausage, egg and cheese breakfast biscuit"
    cat.names[same] = "Sausage on biscuit"
    g = Grounder(cat, encoder, kb_setting="paper")

    def grounded_as(top):
        r = np.array([top] + [i for i in g.pool.tolist()[:12] if i != top][:9])
        g.rank_phrases = lambda phrases, k=10, cuisine=False, person=False: (
            np.tile(r, (len(phrases), 1)), np.tile(np.linspace(0.95, 0.5, len(r)), (len(phrases), 1)))
        return g.ground([parse_meal("a sausage on a biscuit")], cuisine=True)[0]
    # the food adds egg and cheese the meal did not name: the sandwich's parts instead
    assert {it.part_of for it in grounded_as(added)} == {"sandwich"}
    # a food that is the mentioned sandwich stays one item
    assert [it.name for it in grounded_as(same)] == ["Sausage on biscuit"]


def test_a_unit_no_food_of_the_category_has_is_the_median_of_the_foods_family(catalog, encoder):
    from runtime.meal_parser import Mention
    import copy

    g0 = Grounder(catalog, encoder, kb_setting="paper")
    rows = g0.pool.tolist()[:4]
    cat = copy.copy(catalog)
    cat.names, cat.categories = list(catalog.names), list(catalog.categories)
    for r, n, c in zip(rows, ("Yogurt, plain, whole milk", "Yogurt tube", "Yogurt, low fat milk, fruit",
                              "Yogurt, Greek, fruit"), ("Dairy and Egg Products", "Yogurt", "Yogurt", "Yogurt, Greek")):
        cat.names[r], cat.categories[r] = n, c
    g = Grounder(cat, encoder, kb_setting="paper")
    g.portions = {rows[0]: [Portion("4 oz container", 1.0, 113.0, "sr28")], rows[1]: [Portion("tube", 1.0, 75.0, "sr28")],
                  rows[2]: [Portion("tube", 1.0, 64.0, "sr28")], rows[3]: [Portion("tube", 1.0, 57.0, "sr28")]}
    tube = Mention("yogurt", 2.0, "tube", "count", None, None, "two tubes of yogurt")
    grams, how = g.grams_of(tube, np.array([rows[0]]), np.array([1.0]))
    assert grams == 128.0 and "'yogurt' foods" in how


def test_milk_by_its_animal_salads_by_what_is_in_them_and_states_the_encoder_drops():
    # "cow's milk" is USDA's plain milk; the animal is said only when it is not a cow
    assert alias_phrase("cow's milk") == "milk" and alias_phrase("cow milk yogurt") == "milk yogurt"
    assert alias_phrase("cow curd") == "yogurt, plain, whole milk"
    assert alias_phrase("semi-skimmed cow milk") == "milk, reduced fat (2%)"
    assert alias_phrase("boiled cow milk") == "milk, whole" and alias_phrase("boiled whole goat milk").startswith("milk, goat")
    assert alias_phrase("ladies finger bhaji") == "okra, cooked, fat added"
    assert alias_phrase("Brinjal Bhaji") == "eggplant, cooked, fat added"
    assert alias_phrase("onion bhaji") == "onion bhaji"                     # a fritter
    assert "fat added" not in alias_phrase("Red Gram Dhal Bhaji")           # a pulse bhaji keeps its pulse's name
    assert alias_phrase("Tunisian mechouia salad") == "tomato and cucumber salad"
    assert alias_phrase("lettuce salad").startswith("lettuce, salad with assorted vegetables")
    assert alias_phrase("salad").startswith("lettuce, salad") and alias_phrase("fruit salad") == "fruit salad"
    assert alias_phrase("eggplant salad with mayo") == "eggplant dip with mayo"
    assert alias_phrase("cooked steel cut oats") == "oatmeal, made with water"
    assert alias_phrase("cocoa mix reconstituted with water").startswith("hot chocolate / cocoa, made with dry mix")
    assert alias_phrase("pork cooked in fats") == "pork fried"
    assert alias_phrase("spaghetti") == "pasta, cooked" and alias_phrase("macaroni with lamb") == "pasta with lamb"
    assert alias_phrase("macaroni and cheese") == "macaroni and cheese"
    assert alias_phrase("turkey tagine") == "turkey stew" and alias_phrase("tagine bread") == "tagine bread"
    assert alias_phrase("boiled chicken with spices") == "boiled chicken"
    assert alias_phrase("sugar-free soft drink").endswith("low calorie, cola or pepper-type")
    assert alias_phrase("bottled Rocchetta water") == "water, bottled, generic"
    assert alias_phrase("bottled flavored water") == "bottled flavored water"
    assert alias_phrase("Telemea cheese") == "cheese, feta" and alias_phrase("fruit juice") == "fruit juice, nfs"
    assert match_dish("flat fried rice noodles").parts == (("rice noodles, cooked", 0.9), ("vegetable oil", 0.1))
    assert match_dish("fried instant noodles").name == "fried noodles"
    assert match_dish("coffee mixed with milk and sugar").name == "coffee with milk and sugar"


def test_a_version_that_leaves_out_what_the_mention_has_is_ordered_down():
    from runtime.stages.ground import left_out_unsaid
    assert left_out_unsaid("meatballs", "Meatballs, meatless") == 1.0
    assert left_out_unsaid("veggie meatballs", "Meatballs, meatless") == 0.0
    assert left_out_unsaid("fried rice without any meat", "Rice, fried, meatless") == 0.0
    assert left_out_unsaid("pizza with cheese and tuna", "Pizza, no cheese, thick crust") == 1.0
    # the mention leaving the same thing out agrees with the name ("without frosting", "with no added fat")
    assert left_out_unsaid("sweet roll without frosting", "Roll, sweet, no frosting") == 0.0
    assert left_out_unsaid("cooked pinto beans with no added fat", "Pinto beans, from canned, no added fat") == 0.0
    assert left_out_unsaid("fruit punch", "Fruit punch, alcoholic") == 1.0
    assert left_out_unsaid("rum punch", "Fruit punch, alcoholic") == 0.0
    assert left_out_unsaid("stewed beans", "Beans, liquid from stewed kidney beans") == 1.0


def test_a_dish_given_more_oil_than_a_dish_takes_is_that_mass_of_the_dish_made_with_it():
    said = lambda t: [(m.phrase, m.quantity) for m in parse_meal(t)]
    assert said("For dinner, a cucumber salad with 227 grams of olive oil, 150 grams of melons.") == \
        [("cucumber salad with olive oil", 227.0), ("melons", 150.0)]
    assert said("200 grams of melons and a Tunisian salad with 113.5g of vegetable oil") == \
        [("melons", 200.0), ("Tunisian salad with vegetable oil", 113.5)]
    # a plausible amount of oil stays the oil's
    assert ("olive oil", 15.0) in said("50 grams of tomatoes, paired with 15 grams of olive oil and 100 grams of bread")
    assert ("olive oil", 10.0) in said("a salad with 10 g of olive oil")


def test_a_food_whose_match_already_has_its_dressing_takes_the_oils_grams():
    from runtime.meal_parser import Mention
    from runtime.stages.ground import DRESSED_METHOD, GroundedItem, fold_dressing

    def item(name, grams, kcal):
        return GroundedItem(Mention(name, grams, "g", "mass"), "x", name, "fndds", {}, grams, "mass as written", 1.0,
                            {"energy_kcal": kcal})
    dressed = [item("Cucumber salad, made with Italian dressing", 204.3, 239.0), item("Olive oil", 22.7, 200.0)]
    fold_dressing(dressed)
    assert dressed[0].grams == pytest.approx(227.0) and dressed[0].nutrients["energy_kcal"] == pytest.approx(265.6, 0.01)
    assert dressed[1].grams == 0.0 and dressed[1].grams_method == DRESSED_METHOD
    undressed = [item("Lettuce, salad with assorted vegetables, no dressing", 90.0, 18.0), item("Olive oil", 10.0, 88.0)]
    fold_dressing(undressed)
    assert [it.grams for it in undressed] == [90.0, 10.0]        # "no dressing" is not a dressing
    plain = [item("Lettuce, raw", 90.0, 13.0), item("Olive oil", 10.0, 88.0)]
    fold_dressing(plain)
    assert [it.grams for it in plain] == [90.0, 10.0]           # a plain food keeps the oil it was named with


def test_an_animals_part_or_a_dish_with_meat_the_mention_does_not_name_is_ordered_down():
    from runtime.stages.ground import part_unsaid
    assert part_unsaid("fried beef", "Beef liver, fried") == 1.0
    assert part_unsaid("boiled beef", "Beef, cow head, cooked") == 1.0
    assert part_unsaid("boiled pork", "Pork skin, boiled") == 1.0
    assert part_unsaid("boiled pork", "Pork, pig's feet, cooked") == 1.0
    assert part_unsaid("cooked black beans", "Black beans with meat") == 1.0
    # the part or the meat said, and the words that only qualify a cut, are no part
    assert part_unsaid("fried chicken liver", "Chicken liver, fried") == 0.0
    assert part_unsaid("fried pork skin", "Pork skin, boiled") == 0.0
    assert part_unsaid("black beans with beef", "Black beans with meat") == 0.0
    assert part_unsaid("boiled kidney beans", "Beans, kidney, all types, mature seeds, cooked, boiled") == 0.0
    assert part_unsaid("stewed chicken", "Chicken, NS as to part, stewed, skin eaten") == 0.0
    # a part said by another word, or any part said
    assert part_unsaid("pig trotters in pinaksiw", "Pork, pig's feet, pickled") == 0.0
    assert part_unsaid("pig slaughtering products", "Pork, pig's hocks, cooked") == 0.0
    assert part_unsaid("dried Jew's mallow leaves", "Jew's ear, (pepeao), raw") == 0.0   # a fungus, no animal
    assert part_unsaid("beef", "Tongue") == 1.0
    assert part_unsaid("calabrese pizza", "Pizza, with meat, whole wheat thin crust") == 0.0


def test_a_name_that_adds_what_the_mention_leaves_out_is_ordered_down():
    from runtime.stages.ground import left_out_unsaid
    assert left_out_unsaid("plain black tea without sugar", "Tea, iced, brewed, black, pre-sweetened with sugar") == 1.0
    assert left_out_unsaid("boiled okra without added salt", "Okra, cooked, boiled, drained, with salt") == 1.0
    assert left_out_unsaid("boiled okra without added salt", "Okra, cooked, boiled, drained, without salt") == 0.0
    assert left_out_unsaid("black tea", "Tea, iced, brewed, black, pre-sweetened with sugar") == 0.0


def test_aliases_for_foods_the_encoder_read_as_another():
    assert alias_phrase("raw boiled egg") == "boiled egg"            # bought raw, eaten boiled: not a raw yolk
    assert alias_phrase("raw maize flour boiled") == "corn flour boiled"
    assert alias_phrase("raw chicken egg") == "egg, whole, raw"      # raw alone stays raw
    assert alias_phrase("stir-fried soybean curd") == "stir-fried soybean curd"
    assert alias_phrase("cow curd") == "yogurt, plain, whole milk"
    assert alias_phrase("boiled pig meat") == "boiled pork"
    assert alias_phrase("sautéed pork") == "pork, ns as to cut, cooked, ns as to fat eaten" and alias_phrase("sautéed pork liver") == "sautéed pork liver"
    assert alias_phrase("boiled white corn grits") == "grits, cooked, corn or hominy"
    assert alias_phrase("briny cow cheese") == "cheese, feta"
    assert alias_phrase("Milo powder") == alias_phrase("Milo") == "malted drink mix, chocolate, powder"
    assert "prepared" in alias_phrase("Milo ready-to-drink") and "prepared" in alias_phrase("reconstituted Milo malt beverage")
    assert alias_phrase("hot chocolate powder") == "cocoa mix, powder"
    assert alias_phrase("raw sorghum cane") == alias_phrase("raw sugarcane") == "sugar cane beverage"
    assert alias_phrase("steamed chives") == "chives, raw"
    assert alias_phrase("beef stock cube") == alias_phrase("Royco") == "soup, beef broth or bouillon, powder, dry"
    assert alias_phrase("liquid potassium salt") == "salt, table"
    assert "low calorie" in alias_phrase("diet vanilla coke")
    assert alias_phrase("carbonated cola") == "carbonated beverage, cola"
    # the condensed-milk coffee is its own dish, not the general coffee with milk
    assert match_dish("coffee with condensed milk").name == "coffee with condensed milk"
    assert match_dish("coffee with sweetened condensed milk").name == "coffee with condensed milk"
    assert match_dish("coffee with whole milk").name == "coffee with milk"
    assert alias_phrase("raw rice") == "rice, white, long-grain, regular, raw, enriched"   # not wild rice
    assert alias_phrase("caffeinated cola") == "carbonated beverage, cola"
    assert alias_phrase("decaffeinated cola") == "decaffeinated cola"
    assert alias_phrase("wheat grain") == "wheat, hard red winter"
    assert alias_phrase("whole wheat grain bread") == "whole wheat grain bread"
    assert alias_phrase("sandwich bread") == alias_phrase("refined white bread") == "bread, white"
    assert alias_phrase("follow-on formula powder") == "infant formula, powder"


def test_a_fried_form_of_a_boiled_food_and_the_fat_of_a_meat_are_ordered_down():
    from runtime.stages.ground import fried_unsaid, part_unsaid
    assert fried_unsaid("boiled carp", "Carp, coated, fried") == 1.0
    assert fried_unsaid("boiled carp", "Carp, steamed or poached") == 0.0
    assert fried_unsaid("stir-fried common carp", "Carp, coated, fried") == 0.0
    assert fried_unsaid("carp", "Carp, coated, fried") == 0.0
    assert part_unsaid("fresh boiled lamb", "Lamb, Australian, imported, fresh, separable fat, cooked") == 1.0
    assert part_unsaid("raw high-fat beef", "Beef, carcass, separable lean and fat, choice, raw") == 0.0
    assert alias_phrase("omelet") == "egg, whole, cooked, omelet"
    assert alias_phrase("shrimp crackers") == "snacks, shrimp cracker"
    assert alias_phrase("boiled fresh lentils") == "lentils, mature seeds, cooked, boiled"


def test_bread_named_before_its_filling_is_a_sandwich_and_more_cuisine_words():
    assert match_dish("bread with ham").parts == (("bread", 0.5), ("ham", 0.5))
    assert match_dish("white bread with butter") is None and match_dish("toast with peanut butter") is None
    assert alias_phrase("butter cookie") == "cookie, butter or sugar"
    assert alias_phrase("jaggery") == alias_phrase("panela") == "sugars, brown"
    assert alias_phrase("peanut butter cookie") == "peanut butter cookie"
    assert alias_phrase("Nescafe 3 in") == alias_phrase("3-in-1 coffee") == "beverages, coffee, instant, mocha, sweetened"
    assert alias_phrase("chicken cooked in coconut milk") == "chicken curry"
    assert match_dish("pinol beverage").name == "soft maize porridge"
    assert match_dish("cinnamon roll with frosting") is None and match_dish("bread with sesame seeds") is None
    assert match_dish("bread with salami-type sausage").name == "sandwich"
