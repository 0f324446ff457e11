"""The five MyPlate food groups of a food, and what the day still needs of each (Stage 2's plate complement).

A food's group comes from its USDA (SR Legacy) or WWEIA (FNDDS) category, with a few name rules for the
categories that mix groups ("Dairy and Egg Products": eggs are protein). Mixed dishes (pizza, burritos, soups,
sandwiches) count for several groups at once, a share each.

The daily amounts are the USDA MyPlate 2,000 kcal pattern (Dietary Guidelines for Americans 2020-2025,
Appendix 3: fruit 2 cup-eq, vegetables 2½ cup-eq, grains 6 oz-eq, protein foods 5½ oz-eq, dairy 3 cup-eq),
turned into grams with one typical weight per unit for the group (a cup of cut fruit ≈ 150 g, of vegetables
≈ 120 g, an ounce-equivalent of grains ≈ 40 g as eaten, of protein foods ≈ 30 g, a cup of dairy ≈ 200 g).
The grams are rough on purpose: the plate term only asks which groups the day is short of, not how many
cup-equivalents it holds.
"""
from __future__ import annotations

import re

import numpy as np

GROUPS = ("fruit", "vegetables", "grains", "protein", "dairy")
DAILY_GRAMS = {"fruit": 2 * 150.0, "vegetables": 2.5 * 120.0, "grains": 6 * 40.0, "protein": 5.5 * 30.0,
               "dairy": 3 * 200.0}

_RULES: list[tuple[re.Pattern, dict[str, float]]] = [(re.compile(p, re.IGNORECASE), g) for p, g in [
    # mixed dishes first: they name grains, meats or vegetables inside a category of their own
    (r"pizza|burritos|tacos|nachos|mexican mixed|sandwich|burgers|frankfurter sandwiches",
     {"grains": 0.4, "protein": 0.35, "vegetables": 0.15, "dairy": 0.1}),
    (r"meat mixed|poultry mixed|seafood mixed|stir-fry|meals, entrees|egg rolls, dumplings",
     {"protein": 0.45, "vegetables": 0.25, "grains": 0.3}),
    (r"pasta mixed|rice mixed|fried rice|macaroni and cheese|turnovers",
     {"grains": 0.6, "protein": 0.2, "vegetables": 0.1, "dairy": 0.1}),
    (r"bean, pea, legume dishes", {"protein": 0.6, "vegetables": 0.4}),
    (r"^soups|ramen", {"vegetables": 0.5, "protein": 0.25, "grains": 0.25}),
    (r"vegetable dishes|other vegetables and combinations|coleslaw|fried vegetables|vegetables on a sandwich",
     {"vegetables": 1.0}),
    (r"smoothies", {"fruit": 0.6, "dairy": 0.4}),
    (r"fruit juice|citrus juice|apple juice|fruits and fruit juices|fruit salads|^apples|^bananas|berries|grapes|"
     r"^pears|pineapple|melons|mango|peaches|strawberries|citrus fruits|dried fruits|other fruits",
     {"fruit": 1.0}),
    (r"vegetables and vegetable|vegetable juice|dark green|red and orange|starchy|potato|^corn$|^carrots|"
     r"^broccoli|^spinach|^cabbage|^onions|^tomatoes|string beans|lettuce|olives, pickles",
     {"vegetables": 1.0}),
    (r"cereal grains|baked products|breakfast cereals|ready-to-eat cereal|oatmeal|grits|yeast breads|rolls and|"
     r"bagels|biscuits, muffins|tortillas$|crackers|pasta, noodles|^rice$|pancakes|cereal bars|popcorn|pretzels",
     {"grains": 1.0}),
    (r"beef|pork|poultry|chicken|turkey|lamb|veal|game|sausage|luncheon|cold cuts|bacon|frankfurters|liver|fish|"
     r"shellfish|seafood|legumes|beans, peas|nut and seed|nuts and seeds|processed soy|soy and meat-alternative|"
     r"eggs and omelets", {"protein": 1.0}),
    (r"milk|cheese|yogurt|dairy drinks|milk shakes", {"dairy": 1.0}),
]]
_EGG = re.compile(r"^eggs?,|\begg (?:white|yolk|substitute)|\bomelet", re.IGNORECASE)
_DAIRY_NOT = re.compile(r"cream substitute|creamer|whipped|butter|sour cream|cream cheese|ice cream|frozen dessert|eggnog|"
                        r"chocolate|cocoa|malted|milk shake|milkshake", re.IGNORECASE)   # sweet drinks: not a plate's dairy
_SWEET_MIX = re.compile(r"\bwith (?:pudding|whipped cream|syrup)|\bin (?:heavy |light )?syrup", re.IGNORECASE)


def food_group(name: str, category: str) -> dict[str, float]:
    """The group shares of one food (empty for fats, sweets, drinks, condiments and the like)."""
    cat = str(category or "")
    if re.search(r"dairy and egg", cat, re.IGNORECASE):
        if _EGG.search(name):
            return {"protein": 1.0}
        return {} if _DAIRY_NOT.search(name) else {"dairy": 1.0}
    if re.search(r"baby|formula|sweets|candy|cakes|cookies|doughnuts|ice cream|pudding|gelatin|sugars|jams", cat,
                 re.IGNORECASE) or _SWEET_MIX.search(name):
        return {}
    if re.search(r"flavored milk|milk shakes|dairy drinks", cat, re.IGNORECASE) and _DAIRY_NOT.search(name):
        return {}
    for rx, groups in _RULES:
        if rx.search(cat):
            return dict(groups)
    return {}


def group_matrix(names: list[str], categories: list[str]) -> np.ndarray:
    """(n_foods, 5) group shares in the order of :data:`GROUPS`."""
    out = np.zeros((len(names), len(GROUPS)), dtype=np.float32)
    for i, (n, c) in enumerate(zip(names, categories)):
        for g, share in food_group(n, c).items():
            out[i, GROUPS.index(g)] = share
    return out


def group_need(eaten_grams: np.ndarray, meal_share: float, day_energy_kcal: float = 2000.0) -> np.ndarray:
    """How much of each group this meal should bring, 0..1 per group, from what the day has had.

    ``eaten_grams``: grams per group eaten today. A group's need is what is left of its daily amount (scaled to
    the day's energy) over this meal's share of the day, capped at 1: a group already covered scores 0."""
    daily = np.array([DAILY_GRAMS[g] for g in GROUPS]) * (day_energy_kcal / 2000.0)
    left = np.clip(daily - eaten_grams, 0.0, None)
    return np.clip(left / np.maximum(meal_share * daily * 2.0, 1e-9), 0.0, 1.0)
