"""The plate term of Stage 2 (MyPlate groups the day is short of) and the draw among near-equal suggestions."""
from __future__ import annotations

import numpy as np

from runtime.food_groups import GROUPS, food_group, group_need
from runtime.retrieval import dithered_order, request_seed


def test_food_groups_from_usda_and_wweia_categories():
    assert food_group("Apples, raw, with skin", "Fruits and Fruit Juices") == {"fruit": 1.0}
    assert food_group("Broccoli, cooked", "Vegetables and Vegetable Products") == {"vegetables": 1.0}
    assert food_group("Rice, brown, long-grain, cooked", "Cereal Grains and Pasta") == {"grains": 1.0}
    assert food_group("Oatmeal, regular, cooked", "Oatmeal") == {"grains": 1.0}
    assert food_group("Chicken, broilers or fryers, breast, roasted", "Poultry Products") == {"protein": 1.0}
    assert food_group("Egg, whole, cooked, hard-boiled", "Dairy and Egg Products") == {"protein": 1.0}
    assert food_group("Milk, lowfat, fluid, 1% milkfat", "Dairy and Egg Products") == {"dairy": 1.0}
    assert food_group("Ice cream sandwich", "Dairy and Egg Products") == {}
    assert food_group("Butter, salted", "Dairy and Egg Products") == {}
    assert food_group("Cookies, chocolate chip", "Cookies and brownies") == {}
    pizza = food_group("Pizza, cheese, thin crust", "Pizza")
    assert set(pizza) >= {"grains", "protein"} and abs(sum(pizza.values()) - 1.0) < 1e-9


def test_group_need_follows_what_was_eaten():
    nothing = group_need(np.zeros(len(GROUPS)), 0.35)
    assert np.allclose(nothing, 1.0)                     # an empty day needs every group
    eaten = np.zeros(len(GROUPS))
    eaten[GROUPS.index("grains")] = 240.0                # a big bowl of oatmeal: the day's grains
    eaten[GROUPS.index("fruit")] = 180.0                 # and an apple
    need = dict(zip(GROUPS, group_need(eaten, 0.35)))
    assert need["grains"] == 0.0 and 0.0 < need["fruit"] < 1.0
    assert need["protein"] == need["vegetables"] == need["dairy"] == 1.0


def test_dither_only_reorders_near_ties_and_repeats_for_the_same_seed():
    scores = np.array([1.00, 0.99, 0.985, 0.70, 0.60, 0.98])
    plain = dithered_order(scores, None, 0.04, 0.02)
    assert list(plain) == [0, 1, 2, 5, 3, 4]
    seen = set()
    for seed in range(200):
        order = dithered_order(scores, seed, 0.04, 0.02)
        assert sorted(order[:4]) == [0, 1, 2, 5] and list(order[4:]) == [3, 4]   # nothing outside the margin moves up
        seen.add(int(order[0]))
        assert list(order) == list(dithered_order(scores, seed, 0.04, 0.02))      # same seed, same order
    assert len(seen) >= 3                                  # and the near-ties do take turns
    assert request_seed("u", "lunch?", "2026-06-15") == request_seed("u", "lunch?", "2026-06-15")
    assert request_seed("u", "lunch?", "2026-06-15") != request_seed("u", "lunch?", "2026-06-16")


def test_a_meal_named_with_what_it_should_have_is_an_ask():
    from runtime.request import parse_request

    r = parse_request("no shellfish, dinner with chicken")
    assert r.meals == ["dinner"] and r.wanted == ["chicken"] and not r.not_understood
    r = parse_request("Lunch with my mom was pasta")          # company, and a statement: not an ask
    assert r.meals == [] and len(r.intake) == 1


def test_meat_named_outside_the_meat_categories_is_meat():
    from runtime.catalog import MEAT_NAME, NOT_MEAT_NAME

    def meat(name: str) -> bool:
        return bool(MEAT_NAME.search(name)) and not NOT_MEAT_NAME.search(name)

    for name in ["Soup, cream of chicken, canned, condensed", "Gravy, beef, canned", "Chiles rellenos, filled with meat",
                 "Soup, pho, with meat", "Lard"]:
        assert meat(name), name
    for name in ["Bacon, meatless", "Soup, pho, no meat", "Chickpeas (garbanzo beans), cooked", "Vegetarian meatloaf",
                 "Tomatoes, red, ripe, raw, beefsteak", "Graham crackers", "Hamburger buns"]:
        assert not meat(name), name


def test_a_disliked_class_word_excludes_what_contains_it_even_unnamed():
    import numpy as np

    from runtime.catalog import ALLERGEN_CODE, ALLERGEN_KEYS
    from runtime.filters import disliked_allergens, without_dislikes

    assert disliked_allergens({"dairy"}) == {"milk"} and disliked_allergens({"okra"}) == set()
    allergen = np.zeros((3, len(ALLERGEN_KEYS)), dtype=np.int8)
    allergen[1, ALLERGEN_KEYS.index("milk")] = ALLERGEN_CODE["contains"]
    allergen[2, ALLERGEN_KEYS.index("milk")] = ALLERGEN_CODE["uncertain"]
    names = ["Rice, white", "Yogurt, Greek, plain", "Soup, mixed"]
    assert without_dislikes(names, allergen, {"dairy"}).tolist() == [True, False, True]
    assert without_dislikes(names, allergen, {"yogurt"}).tolist() == [True, False, True]   # a plain word still reads names
    # one food is not its class: "no cheese" keeps the yogurt, "no shrimp" keeps clams
    assert disliked_allergens({"cheese"}) == set() and disliked_allergens({"shrimp"}) == set()
    assert without_dislikes(names, allergen, {"cheese"}).tolist() == [True, True, True]
    assert disliked_allergens({"seafood"}) == {"fish", "crustacean_shellfish", "molluscs"}


def test_food_made_for_infants_is_not_offered_as_a_dish():
    from runtime.recipe_catalog import FOR_INFANTS

    assert FOR_INFANTS.search("First Baby Food: Peas") and FOR_INFANTS.search("Creamed Banana Baby Food")
    assert not FOR_INFANTS.search("Baby Food Cake II") and not FOR_INFANTS.search("Baby Back Ribs")


def test_dishes_whose_names_hide_their_meat_are_meat():
    """USDA dish names that never say meat (franks, pho, menudo, meat gravies and broths, chain sandwiches, meat
    chili), and dishes USDA leaves unspecified that also come meatless, are not offered to a vegetarian; the
    meat-free forms and the vegetarian brands stay vegetarian."""
    from runtime.catalog import is_meat_food

    for name in ["Beans and franks", "Pho", "Menudo soup, home recipe", "Soup, sopa or caldo de pollo", "Gravy, poultry",
                 "Gravy, au jus, canned", "Soup, broth", "Cuban sandwich, with spread", "McDONALD'S, McCHICKEN Sandwich",
                 "McDONALD'S, BIG MAC", "APPLEBEE'S, chili", "Chili con carne with beans, canned entree",
                 "Chili with beans, canned", "Tamale, NFS", "Sandwich, NFS", "Wonton, dumpling or pot sticker, fried",
                 "Corn dogs, frozen, prepared", "Italian Wedding Soup", "Marshmallow"]:
        assert is_meat_food(name, "Soups"), name
    for name in ["Soup, pho, no meat", "Chili with beans, without meat", "Chili, vegetarian", "Tamale, no meat",
                 "WORTHINGTON Chili, canned, unprepared", "LOMA LINDA Big Franks, canned, unprepared",
                 "Vegetable broth, bouillon", "Soybean soup, miso broth", "Spices, chili powder",
                 "Cheese dip with chili pepper", "Spices, poultry seasoning", "Crackers, wonton",
                 "Wonton wrappers (includes egg roll wrappers)", "Enchilada with beans, meatless, red-chile or enchilada sauce",
                 "Pizza, cheese, NFS", "Photos"]:
        assert not is_meat_food(name, "Legumes"), name
    assert is_meat_food("Anything at all", "Beef Products")
