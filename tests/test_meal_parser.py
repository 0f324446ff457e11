"""Meal parser on hand-written descriptions of each kind, and portion conversion."""
from __future__ import annotations

import pytest

from runtime.kb import Portion
from runtime.meal_parser import parse_meal
from runtime.portions import DEFAULT_GRAMS, grams_for


def one(text):
    ms = parse_meal(text)
    assert len(ms) == 1, [m.phrase for m in ms]
    return ms[0]


def test_grams_metric():
    ms = parse_meal("For breakfast, I had 95 grams of roti canai with 20 grams of sugar")
    assert [(m.phrase, m.grams_as_written) for m in ms] == [("roti canai", 95.0), ("sugar", 20.0)]


def test_embedded_and_postfix_weights():
    assert one("I ate a 71g orange").grams_as_written == 71.0
    assert one("a 60-gram sautéed chicken drumstick").phrase == "sautéed chicken drumstick"
    m = one("I'm eating a meatless burrito that weighs 285g")
    assert (m.phrase, m.grams_as_written) == ("meatless burrito", 285.0)
    m = one("some low-fat milk (244.0g)")
    assert (m.phrase, m.grams_as_written) == ("low-fat milk", 244.0)
    assert one("3 oz of salmon").grams_as_written == pytest.approx(85.05, abs=0.01)


def test_household_measures():
    m = one("a cup of whole milk")
    assert (m.phrase, m.quantity, m.unit, m.unit_kind) == ("whole milk", 1, "cup", "volume")
    m = one("two slices of whole wheat toast")
    assert (m.phrase, m.quantity, m.unit) == ("whole wheat toast", 2, "slice")
    m = one("a medium banana")
    assert (m.phrase, m.quantity, m.size, m.unit) == ("banana", 1, "medium", None)
    m = one("I'm having a 16.9 fl oz bottle of cola for a snack.")
    assert (m.phrase, m.quantity, m.unit) == ("cola", 16.9, "fl oz")
    m = one("a can of cola")
    assert (m.phrase, m.unit, m.unit_kind) == ("cola", "can", "count")
    m = one("half a turkey sandwich")
    assert (m.phrase, m.quantity) == ("turkey sandwich", 0.5)
    m = one("1 1/2 cups of rice")
    assert (m.quantity, m.unit) == (1.5, "cup")
    m = one("½ cup of oatmeal")
    assert m.quantity == 0.5


def test_counts_and_unquantified():
    ms = parse_meal("I had 2 eggs and some toast")
    assert [(m.phrase, m.quantity) for m in ms] == [("eggs", 2.0), ("toast", None)]
    ms = parse_meal("For lunch, I'm having a peanut butter and jelly sandwich, along with a cup of strawberry milk.")
    assert ms[0].phrase == "peanut butter and jelly sandwich" and ms[1].phrase == "strawberry milk"


def test_numbers_that_are_not_amounts():
    m = one("a Quaker Chewy 90 Calorie Granola Bar (24.0g)")
    assert m.grams_as_written == 24.0 and "90 Calorie" in m.phrase
    assert one("a container of 100% apple juice").phrase == "100% apple juice"


def test_empty_description_is_an_error():
    with pytest.raises(ValueError):
        parse_meal("  ")


PORTIONS = [Portion("cup", 1, 244, "sr28"), Portion("medium (7\" long)", 1, 118, "sr28"),
            Portion("Quantity not specified", 1, 150, "fndds"), Portion("slice", 1, 28, "fndds"),
            Portion("cake (9\" dia)", 1, 1100, "fndds")]


@pytest.mark.parametrize("text,grams,method", [
    ("120 g of rice", 120, "mass as written"),
    ("a cup of milk", 244, "portion"),
    ("two tablespoons of milk", 2 * 244 / 16, "via portion"),
    ("a medium banana", 118, "portion"),
    ("two slices of bread", 56, "portion"),
    ("some rice", 150, "typical portion"),
])
def test_grams_through_portions(text, grams, method):
    g, how = grams_for(one(text), PORTIONS)
    assert g == pytest.approx(grams, rel=1e-3) and how.startswith(method)


def test_grams_fallbacks():
    assert grams_for(one("a cup of broth"), [])[0] == pytest.approx(236.588)
    g, how = grams_for(one("a cup of oil"), [], category="Fats and Oils")
    assert g == pytest.approx(236.588 * 0.92) and "0.92 g/ml" in how
    assert grams_for(one("a cup of flour"), [], category="Cereal Grains and Pasta", name="Wheat flour")[0] < 200
    assert grams_for(one("a can of soda"), [])[0] == 355
    g, how = grams_for(one("a widget"), [])
    assert g == DEFAULT_GRAMS and "default" in how
    # whole-dish portions are the last resort for a count
    assert grams_for(one("a cake slice thing"), [Portion("cake (9\" dia)", 1, 1100, "f"), Portion("piece", 1, 80, "f")])[0] == 80


def test_length_measures_and_mass_only_portions():
    # "6 inch sub" = 184 g is one six-inch sub (its amount is a length), not six subs of 31 g
    sub = [Portion("inch sub", 6, 184, "sr28"), Portion("inch sub", 12, 367, "sr28")]
    assert grams_for(one("a turkey sub"), sub)[0] == 184
    assert grams_for(one("2 turkey subs"), sub)[0] == 368
    # a unitless count of a food listed only by mass takes the listed serving, not one ounce
    tamale = [Portion("oz", 4, 113, "sr28")]
    assert grams_for(one("one tamale filled with meat"), tamale)[0] == 113
    # ... but a named unit that the food lacks still counts that mass once per unit
    assert grams_for(one("2 slices of meatloaf"), tamale)[0] == pytest.approx(2 * 113 / 4)



def test_counts_take_one_whole_item_not_a_piece_of_it():
    avocado = [Portion("slice", 1, 15, "f"), Portion("fruit", 1, 150, "f"), Portion("cup", 1, 150, "f")]
    assert grams_for(one("half an avocado"), avocado)[0] == 75                     # half a fruit, not half a slice
    melon = [Portion("cube", 1, 15, "f"), Portion("medium wedge/slice", 1, 70, "f"), Portion("medium melon", 1, 550, "f")]
    assert grams_for(one("half a cantaloupe"), melon)[0] == 275
    cakes = [Portion("cake", 1, 9, "f"), Portion("small or medium single serving bag", 1, 45, "f")]
    assert grams_for(one("2 rice cakes"), cakes)[0] == 18                          # "cake" is what is counted
    bar = [Portion("Butterfinger BB's", 10, 30, "f"), Portion("bar (1.6 oz)", 1, 45, "f")]
    assert grams_for(one("a Butterfinger bar"), bar)[0] == 45
    pizza = [Portion('medium pizza (11-12" diameter)', 1, 883, "f"), Portion("piece, NFS", 1, 164, "f")]
    assert grams_for(one("a cheese pizza"), pizza)[0] == 164                       # a piece, not the whole pie
    bread = [Portion("slice, snack-size", 1, 10, "f"), Portion("medium or regular slice", 1, 32, "f")]
    assert grams_for(one("two slices of rye bread"), bread)[0] == 64


def test_handfuls_and_hot_drinks():
    berries = [Portion("berry", 1, 2, "f"), Portion("cup", 1, 150, "f")]
    assert grams_for(one("a handful of blueberries"), berries, name="Blueberries, raw")[0] == 75
    assert grams_for(one("a handful of almonds"), [], category="Nut and Seed Products", name="Almonds")[0] == \
        pytest.approx(28.35)
    coffee = [Portion("fl oz", 1, 30, "f"), Portion("medium", 1, 480, "f")]
    assert grams_for(one("a coffee"), coffee, name="Coffee, brewed")[0] == pytest.approx(240, rel=0.02)
    cream = [Portion("container, individual", 1, 15, "f"), Portion("fl oz", 1, 30, "f")]
    assert grams_for(one("cream"), cream, name="Cream, fluid, light (coffee cream or table cream)")[0] == 15
    soda = [Portion("fl oz", 1, 30, "f"), Portion("medium drink", 1, 495, "f")]
    assert grams_for(one("a diet coke"), soda, name="Soft drink, cola, diet")[0] == pytest.approx(355, rel=0.02)


def test_a_smoothie_is_twelve_ounces_not_a_chain_medium():
    smoothie = [Portion("fl oz", 1, 27, "fndds"), Portion("cup", 1, 216, "fndds"), Portion("medium", 1, 864, "fndds"),
                Portion("large", 1, 1080, "fndds"), Portion("Quantity not specified", 1, 324, "fndds")]
    g, how = grams_for(one("a smoothie"), smoothie, name="Fruit smoothie, NFS")
    assert g == pytest.approx(355 / 29.5735 * 27, rel=1e-3) and "smoothie" in how
    assert grams_for(one("a large smoothie"), smoothie, name="Fruit smoothie, NFS")[0] == 1080   # a size said wins


def test_an_unsized_slice_is_fndds_unspecified_piece():
    pizza = [Portion("piece, NFS", 1, 119, "fndds"), Portion("piece, small pizza", 1, 80, "fndds"),
             Portion("piece, medium pizza", 1, 86, "fndds"), Portion("piece, large pizza", 1, 119, "fndds")]
    assert grams_for(one("two slices of pizza"), pizza)[0] == 238
    assert grams_for(one("two small slices of pizza"), pizza)[0] == 160        # a size said still picks its piece


def test_a_protein_shake_is_twelve_ounces_not_a_bottle_or_box():
    shake = [Portion("cup", 1, 256, "fndds"), Portion("fl oz", 1, 32, "fndds"),
             Portion("Quantity not specified", 1, 256, "fndds"), Portion("bottle or box, NFS", 1, 544, "fndds")]
    g, _ = grams_for(one("a protein shake"), shake, name="Nutritional drink or shake, high protein, ready-to-drink, NFS")
    assert g == pytest.approx(355 / 29.5735 * 32, rel=1e-3)
