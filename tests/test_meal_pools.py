"""What Stage 2 may suggest for a meal, meat-class dislikes, the low-carb plate and low-sodium servings."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from runtime.catalog import ALLERGEN_KEYS, NUTRIENTS, animal_foods, meal_pool_masks
from runtime.filters import without_dislikes
from runtime.food_groups import group_matrix
from runtime.request import parse_request
from runtime.stages.foods import low_carb_foods
from runtime.stages.recipes import wanted_share
from runtime.targets import MealTarget, adjust_for_emphasis

FOODS = [  # (name, category)
    ("Cucumber, for use on a sandwich", "Vegetables on a sandwich"),
    ("Lasagna with chicken or turkey", "Pasta mixed dishes, excludes macaroni and cheese"),
    ("Cheese, cheddar", "Cheese"),
    ("Tomatoes, canned, red, ripe, diced", "Vegetables and Vegetable Products"),
    ("Carrots, raw", "Vegetables and Vegetable Products"),
    ("Broccoli, cooked, boiled, drained, without salt", "Vegetables and Vegetable Products"),
    ("Grapefruit, raw, pink and red, all areas", "Fruits and Fruit Juices"),
    ("Orange juice, raw", "Fruits and Fruit Juices"),
    ("Hot chocolate / cocoa, reduced sugar, made with non-dairy milk", "Plant-based milk"),
    ("Milk, low fat (1%)", "Milk, lowfat"),
    ("Oatmeal, made with milk, fat added", "Oatmeal"),
    ("Doughnut, glazed", "Doughnuts, sweet rolls, pastries"),
    ("Coconut cream, canned, sweetened", "Milk substitutes"),
    ("Cheeseburger (McDonalds)", "Burgers (single code)"),
    ("Chicken breast, roasted", "Chicken, whole pieces"),
    ("Yogurt, Greek, plain, nonfat", "Yogurt, Greek"),
    ("Fruit smoothie, NFS", "Smoothies and grain drinks"),
    ("Egg, whole, cooked, hard-boiled", "Dairy and Egg Products"),
    ("Cream, fluid, half and half", "Dairy and Egg Products"),
    ("Fruit, chocolate covered", "Candy containing chocolate"),
    ("Soup, chicken, canned", "Soups"),
    ("Beans and brown rice", "Bean, pea, legume dishes"),
    ("Egg omelet or scrambled egg, with cheese", "Eggs and omelets"),
    ("Rolls, dinner, egg", "Yeast breads"),
    ("Bacon, pan-fried", "Pork Products"),
    ("Pork chop, broiled", "Pork Products"),
    ("Congee", "Rice"),
    ("Cookies, oatmeal, refrigerated dough", "Baked Products"),
    ("Buttermilk", "Milk, whole"),
    ("Wheat germ, crude", "Cereal Grains and Pasta"),
    ("Milk, canned, evaporated, without added vitamin A and vitamin D", "Dairy and Egg Products"),
]


@pytest.fixture(scope="module")
def pools():
    names = [n for n, _ in FOODS]
    masks = meal_pool_masks(names, [c for _, c in FOODS], np.ones(len(FOODS), bool))
    return {m: {n for n, ok in zip(names, mask) if ok} for m, mask in masks.items()}


def test_parts_of_other_foods_and_sweets_are_never_suggested(pools):
    for meal in ("breakfast", "lunch", "dinner", "snack"):
        for name in ("Cucumber, for use on a sandwich", "Tomatoes, canned, red, ripe, diced", "Doughnut, glazed",
                     "Coconut cream, canned, sweetened", "Cheeseburger (McDonalds)", "Cream, fluid, half and half",
                     "Fruit, chocolate covered"):
            assert name not in pools[meal], (meal, name)


def test_drinks_and_breakfast_dishes_by_meal(pools):
    assert "Hot chocolate / cocoa, reduced sugar, made with non-dairy milk" not in pools["dinner"]
    assert "Orange juice, raw" in pools["breakfast"] and "Orange juice, raw" not in pools["lunch"]
    assert "Milk, low fat (1%)" in pools["dinner"]                      # plain milk is MyPlate dairy
    assert "Oatmeal, made with milk, fat added" in pools["breakfast"]   # a dish that names milk is not a drink
    assert "Oatmeal, made with milk, fat added" not in pools["dinner"]
    assert "Grapefruit, raw, pink and red, all areas" in pools["lunch"]  # "Fruits and Fruit Juices" is not a drink


def test_breakfast_is_what_people_have_for_breakfast(pools):
    b = pools["breakfast"]
    assert {"Egg omelet or scrambled egg, with cheese", "Bacon, pan-fried", "Congee", "Orange juice, raw",
            "Yogurt, Greek, plain, nonfat", "Grapefruit, raw, pink and red, all areas"} <= b
    assert not b & {"Soup, chicken, canned", "Beans and brown rice", "Pork chop, broiled", "Chicken breast, roasted",
                    "Broccoli, cooked, boiled, drained, without salt", "Cookies, oatmeal, refrigerated dough",
                    "Buttermilk", "Wheat germ, crude"}
    assert "Milk, canned, evaporated, without added vitamin A and vitamin D" not in pools["dinner"]
    assert "Rolls, dinner, egg" not in pools["dinner"] and "Yogurt, Greek, plain, nonfat" not in pools["dinner"]
    assert "Beans and brown rice" in pools["dinner"]


def test_a_snack_is_what_people_snack_on(pools):
    snack = pools["snack"]
    assert {"Cheese, cheddar", "Carrots, raw", "Yogurt, Greek, plain, nonfat", "Fruit smoothie, NFS",
            "Egg, whole, cooked, hard-boiled", "Grapefruit, raw, pink and red, all areas"} <= snack
    # "excludes macaroni and cheese" is not the cheese category; cooked broccoli is a side, not a snack
    assert not snack & {"Lasagna with chicken or turkey", "Broccoli, cooked, boiled, drained, without salt",
                        "Chicken breast, roasted"}


@pytest.mark.parametrize("dislike,gone,kept", [
    ("red meat", ["Bacon, lettuce, tomato sandwich on wheat", "Hamburger, plain", "Ham and cheese sandwich",
                  "Beef, ground"], ["Turkey bacon, cooked", "Bacon, meatless", "Chicken breast, roasted",
                                    "Beefsteak tomatoes, raw"]),
    ("pork", ["Bacon, lettuce, tomato sandwich on wheat", "Pork and beans"], ["Beef, ground", "Turkey ham"]),
    ("beef", ["Hamburger, plain", "Chicken and beef stir fry"], ["Ham and cheese sandwich"]),
    ("poultry", ["Turkey bacon, cooked", "Chicken breast, roasted"], ["Beef, ground"]),
])
def test_meat_class_dislikes_name_their_members(dislike, gone, kept):
    texts = gone + kept
    ok = without_dislikes(texts, np.zeros((len(texts), 11), np.int8), {dislike})
    assert not ok[:len(gone)].any() and ok[len(gone):].all()


@pytest.mark.parametrize("dislike,gone,kept", [
    # a dislike said in the plural reaches the singular name ("no eggs please" had kept "Bread, egg") and back
    ("eggs", ["Bread, egg", "Egg, cheese, and steak on bagel", "Eggs, scrambled"], ["Eggplant, raw", "Milk, whole"]),
    ("egg", ["Eggs, scrambled", "Bread, egg"], ["Eggplant, raw"]),
    ("cheeses", ["Cheese, cheddar"], ["Yogurt, plain"]),
    ("blueberries", ["Blueberries, raw", "Muffin, blueberry"], ["Strawberries, raw"]),
])
def test_a_dislike_matches_the_singular_and_the_plural(dislike, gone, kept):
    texts = gone + kept
    ok = without_dislikes(texts, np.zeros((len(texts), 11), np.int8), {dislike})
    assert not ok[:len(gone)].any() and ok[len(gone):].all()


def test_no_meat_uses_the_meat_flag():
    texts = ["Beans and franks", "Rice, white, cooked"]
    ok = without_dislikes(texts, np.zeros((2, 11), np.int8), {"meat"}, meat=np.array([True, False]))
    assert ok.tolist() == [False, True]


def test_low_carb_plate_keeps_vegetables_and_drops_starchy_dishes():
    names = ["Broccoli, cooked", "Chicken breast, roasted", "Lasagna, meat", "Granola bar", "Cheese, cheddar"]
    per100 = np.zeros((len(names), len(NUTRIENTS)))
    col = {k: j for j, k in enumerate(NUTRIENTS)}
    for i, (p, f, c) in enumerate([(2.4, 0.4, 7.2), (31, 3.6, 0), (8, 6, 16), (10, 20, 64), (25, 33, 1.3)]):
        per100[i, col["protein_g"]], per100[i, col["fat_g"]], per100[i, col["carb_g"]] = p, f, c
    cats = ["Vegetables and Vegetable Products", "Poultry Products", "Pasta mixed dishes", "Cereal bars", "Cheese"]
    f = SimpleNamespace(col=col, per100=per100, groups=group_matrix(names, cats))
    assert low_carb_foods(f).tolist() == [True, True, False, False, True]


def test_a_low_carb_request_is_under_the_low_carb_band_at_the_same_energy():
    t = MealTarget(meal="dinner", diet="balanced", energy_kcal=700.0, protein_g=30.0, fat_g=22.0, carb_g=96.0,
                   fiber_g=9.0, carb_pct_range=(0.45, 0.65), sodium_mg_max=700.0, sugars_g_max=25.0,
                   sat_fat_g_max=8.0, daily_energy_kcal=2000.0, reasons=[])
    e0 = 4 * t.protein_g + 9 * t.fat_g + 4 * t.carb_g
    adjust_for_emphasis(t, ["low-carb"])
    e1 = 4 * t.protein_g + 9 * t.fat_g + 4 * t.carb_g
    assert 4 * t.carb_g / t.energy_kcal <= 0.26 and abs(e1 - e0) < 1e-6


@pytest.mark.parametrize("text,dislikes", [("I avoid beef. lunch?", ["beef"]),
                                           ("I try to avoid red meat, what is good for dinner", ["red meat"]),
                                           ("I stay away from dairy and pork, lunch ideas", ["dairy", "pork"]),
                                           ("I avoid carbs, dinner?", [])])
def test_avoid_is_a_dislike_but_not_for_nutrients(text, dislikes):
    assert parse_request(text).dislikes == dislikes


def test_a_micronutrient_asked_for_is_reported_not_an_ingredient():
    p = parse_request("I'm pregnant and vegetarian, suggest a breakfast with iron")
    assert p.wanted == [] and any("iron" in x for x in p.not_understood)
    assert parse_request("lunch that's lighter please").emphasis == ["light"]


def test_vegan_reads_milk_and_egg_labels_and_categories():
    names = ["Mozzarella sticks, breaded, baked, or fried", "Lasagna, meatless", "Tofu, raw, firm", "Eggplant, raw"]
    cats = ["Cheese", "Pasta mixed dishes, excludes macaroni and cheese", "Legumes and Legume Products",
            "Vegetables and Vegetable Products"]
    allergen = np.zeros((4, len(ALLERGEN_KEYS)), np.int8)
    allergen[1, ALLERGEN_KEYS.index("milk")] = 2          # the label says the meatless lasagna holds cheese
    assert animal_foods(names, cats, allergen, np.zeros(4, bool)).tolist() == [True, True, False, False]


def test_each_wanted_ingredient_counts():
    texts = ["Baked salmon | salmon, potatoes, dill", "Chicken curry | chicken, potatoes", "Tofu stir fry | tofu"]
    assert wanted_share(texts, ["salmon", "potatoes"]).tolist() == [1.0, 0.5, 0.0]


def test_a_wanted_class_word_is_met_by_the_allergen_labels_not_the_name():
    # "a healthy dinner with fish": a salmon dish has fish though its text never says the word, and fish-shaped
    # crackers do not, though theirs does
    texts = ["Baked salmon | salmon, dill", "Goldfish snack | crackers, fish-shaped", "Chicken curry | chicken"]
    allergen = np.zeros((3, len(ALLERGEN_KEYS)), np.int8)
    allergen[0, ALLERGEN_KEYS.index("fish")] = 2
    assert wanted_share(texts, ["fish"], allergen).tolist() == [1.0, 0.0, 0.0]
    assert wanted_share(texts, ["fish", "dill"], allergen).tolist() == [1.0, 0.0, 0.0]
    assert wanted_share(texts, ["poultry"], allergen).tolist() == [0.0, 0.0, 1.0]
    assert wanted_share(texts, ["fish"]).tolist() == [0.0, 1.0, 0.0]   # without labels, the words


@pytest.mark.parametrize("title,pets,loaf", [
    ("Heavenly Health Dog Biscuits", True, False), ("Doggie Treats II", True, False),
    ("Chili Dogs with Cheese", False, False), ("Corn Dog Bites", False, False), ("Confetti White Puppy Chow", False, False),
    ("Italian Bread I", False, True), ("Angie's Perfect Dinner Rolls", False, True), ("Banana Bread", False, False),
    ("Cinnamon Baked French Toast", False, False), ("Salmon Loaf", False, False), ("Steak in Lettuce Rolls", False, False),
])
def test_pet_food_and_plain_loaves_are_not_meal_recipes(title, pets, loaf):
    from runtime.recipe_catalog import BREAD_DISH, BREAD_LOAF, FOR_PETS

    assert bool(FOR_PETS.search(title)) == pets
    assert (bool(BREAD_LOAF.search(title)) and not BREAD_DISH.search(title)) == loaf


def test_what_the_home_has_is_read_inside_a_longer_ask():
    p = parse_request("I only have chicken thighs and frozen peas at home what's for dinner")
    assert p.wanted == ["chicken thighs", "frozen peas"] and p.from_home and p.meals == ["dinner"]
    p = parse_request("what can I cook from my pantry tonight I have rice, beans and canned tomatoes")
    assert p.wanted == ["rice", "beans", "canned tomatoes"]
    assert parse_request("I have 20 minutes and a kitchen, lunch?").wanted == []


def test_a_wanted_food_is_every_word_of_it_in_any_order():
    from runtime.filters import names_all_words

    names = ["Chicken, thigh, meat only, cooked", "Tomatoes, red, ripe, raw", "Chickpeas, canned", "Peas, green, cooked"]
    assert names_all_words(names, "chicken thighs").tolist() == [True, False, False, False]
    assert names_all_words(names, "canned tomatoes").tolist() == [False, True, False, False]
    assert names_all_words(names, "frozen peas").tolist() == [False, False, False, True]


@pytest.mark.parametrize("text,meals", [("Un dîner pauvre en glucides, s'il vous plaît ?", ["dinner"]),
                                        ("Una cena vegetariana por favor", ["dinner"]),
                                        ("Le déjeuner était une salade, que manger ce soir ?", ["dinner"])])
def test_a_meal_asked_for_after_an_indefinite_article(text, meals):
    assert parse_request(text).meals == meals


def test_an_allergen_refused_of_any_kind_is_kept_out_like_an_allergy():
    p = parse_request("no nuts of any kind, tree nuts or peanuts. what can i pack for lunch")
    assert set(p.allergies) == {"tree_nuts", "peanuts"} and p.meals == ["lunch"]
    assert parse_request("no mushrooms of any kind please, dinner?").dislikes == ["mushrooms"]


def test_the_time_one_just_arrived_is_now():
    assert parse_request("just got home from the gym at 7pm, starving, what should I eat").hour_now == 19.0
    assert parse_request("just got back at 5 miles an hour").hour_now is None


@pytest.mark.parametrize("title,lines,drink,alcoholic", [
    ("Tolstoi Stoli Bloody Mary", "vodka, tomato juice", False, True),
    ("Whale Watcher", "2 oz rum, pineapple juice", True, True),
    ("Mango-Banana Smoothie", "mango, banana, yogurt", True, False),
    ("Coq au Vin", "chicken, red wine, mushrooms", False, False),
    ("Hasenfeffer (Sour Rabbit Stew)", "rabbit, red wine, vinegar", False, False),
])
def test_an_alcoholic_drink_is_not_suggested(title, lines, drink, alcoholic):
    from runtime.recipe_catalog import is_alcoholic_drink

    assert is_alcoholic_drink(title, lines, drink) == alcoholic


def test_a_dessert_is_sweets_fruit_or_yogurt_not_candy_juice_or_dough(pools):
    dessert = pools["dessert"]
    assert {"Yogurt, Greek, plain, nonfat", "Grapefruit, raw, pink and red, all areas"} <= dessert
    assert not dessert & {"Fruit, chocolate covered", "Orange juice, raw", "Cookies, oatmeal, refrigerated dough",
                          "Chicken breast, roasted", "Cheese, cheddar", "Carrots, raw"}
    sweets = meal_pool_masks(["Ice creams, vanilla", "Pie fillings, apple, canned", "Puddings, rice, ready-to-eat"],
                             ["Sweets", "Sweets", "Sweets"], np.ones(3, bool))["dessert"]
    assert sweets.tolist() == [True, False, True]
