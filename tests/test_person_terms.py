"""Stage 1's terms for a person's own words (``runtime/stages/person_terms.py``) and the parser's amount and
place rules they rely on: pure functions over small name lists, no build needed."""
from __future__ import annotations

from runtime.request import parse_request
from runtime.stages.person_terms import FoodVocabulary, extra_words, name_head_missing, unasked_additions

NAMES = ["Apples, raw", "Apple juice, 100%", "Apple pie", "Turkey submarine sandwich", "Meat loaf made with beef",
         "Meat loaf, NS as to type of meat", "Meat loaf made with ham", "Meatloaf sandwich", "Asparagus, raw",
         "Asparagus, NS as to form, cooked", "Bread, chapati or roti, plain", "Corn, sweet, kernels on cob",
         "Nuts, mixed, all flavors except macadamia", "Pickles, dill", "Ale, pale", "Layer cake"]


def vocab() -> FoodVocabulary:
    return FoodVocabulary(NAMES, list(range(len(NAMES))), keep={"like", "half"})


def test_spelling_is_read_as_the_knowledge_base_word():
    v = vocab()
    assert v.correct("aple juice") == "apple juice"
    assert v.correct("pickel") == "pickle"           # two neighbours swapped
    assert v.correct("like half") == "like half"     # the parser's own words are never "corrected"
    assert v.correct("Apple juice") == "Apple juice"  # nothing to correct: the phrase as typed


def test_a_compound_the_names_write_apart_is_split():
    assert vocab().correct("meatloaf") == "meat loaf"


def test_containment_reaches_the_plain_form_and_drops_state_words_only_when_needed():
    v = vocab()
    rows = v.containing("steamed asparagus")
    assert {NAMES[r] for r in rows} == {"Asparagus, raw", "Asparagus, NS as to form, cooked"}
    assert {NAMES[r] for r in v.containing("apple juice")} == {"Apple juice, 100%"}
    assert v.containing("2 big") == set()


def test_additions_heads_and_extra_words():
    assert unasked_additions("pad thai", "Pad Thai with chicken") == 1
    assert unasked_additions("pad thai with chicken", "Pad Thai with chicken") == 0
    assert unasked_additions("rice", "Rice, white, cooked, made with oil") == 0     # how it was made
    assert name_head_missing("meatloaf", "Meatloaf sandwich") == 1
    assert name_head_missing("grilled cheese", "Grilled cheese sandwich, NFS") == 0  # the dish's short name
    assert name_head_missing("ginger ale", "Soft drink, ginger ale") == 0           # a category, not a compound
    assert name_head_missing("footlong turkey sub", "Turkey submarine sandwich") == 0
    assert extra_words("hash browns", "Potato, hash brown, NFS") < \
        extra_words("hash browns", "Potato, hash brown, from school lunch")
    assert extra_words("rotisserie chicken", "Chicken, NS as to part, rotisserie, NS as to skin eaten") == 0


def test_a_mention_named_in_full_passes_the_gate_only_where_the_name_names_a_food():
    v = vocab()
    assert v.names_all("chapatis", "Bread, chapati or roti, plain")
    assert not v.names_all("cob", "Corn, sweet, kernels on cob")
    assert not v.names_all("except", "Nuts, mixed, all flavors except macadamia")


def test_part_eaten_sizes_and_places():
    (im,) = parse_request("ordered a burger but only ate half of it, no fries").intake
    assert im.mention.phrase == "burger" and im.mention.quantity == 0.5
    assert im.query == "Hamburger, NFS"                  # a plain burger, not a chain's
    req = parse_request("ate a cheeseburger and medium fries at like 8pm")
    assert [m.phrase for m in req.mentions] == ["cheeseburger", "Potato, french fries, NFS"]
    req = parse_request("grabbed a bag of peanuts from the vending machine")
    assert [m.phrase for m in req.mentions] == ["peanuts"]
    (m,) = parse_request("a stack of 3 buttermilk pancakes").mentions     # three pancakes, not one stack
    assert m.phrase == "buttermilk pancakes" and m.quantity == 3


def test_what_the_person_was_doing_is_not_a_food():
    req = parse_request("two bananas and a protein shake right after lifting weights")
    # a protein shake is the ready-to-drink shake (the annotations' reading), not its powder
    assert [m.phrase for m in req.mentions] == ["bananas", "Nutritional drink or shake, high protein, ready-to-drink, NFS"]
    req = parse_request("sipped a chai latte on the train")
    assert len(req.mentions) == 1
    req = parse_request("two eggs over easy, hash browns & wheat toast")
    assert len(req.mentions) == 3 and req.mentions[0].quantity == 2


def test_a_typo_keeps_its_first_letter():
    v = FoodVocabulary(["Rye grain", "Pike, raw"], [0, 1])
    assert v.correct("train") == "train" and v.correct("like") == "like"


def test_a_bag_is_a_package_not_one_piece():
    from runtime.meal_parser import parse_meal
    from runtime.portions import PACKAGE_G, Portion, grams_for

    (m,) = parse_meal("a bag of peanuts")
    one_peanut = [Portion("peanut, without shell", 1.0, 1.0, "fndds_2017_2018")]
    grams, how = grams_for(m, one_peanut, "Legumes", "Peanuts, NFS")
    assert grams == PACKAGE_G and "package" in how


def test_food_eaten_after_a_skipped_meal_or_a_fast_and_sandwiches_by_their_parts():
    req = parse_request("skipped dinner last night; this morning only a coffee")
    assert len(req.mentions) == 1 and req.intake[0].meal == "breakfast"
    (m,) = parse_request("intermittent fasting till 2, then a big bowl of chicken soup").mentions
    assert m.phrase == "chicken soup" and m.unit == "bowl"
    req = parse_request("left the bun on the plate, ate the patty and a few pickle slices")
    assert [m.phrase for m in req.mentions] == ["patty", "pickle slices"]
    assert [m.phrase for m in parse_request("a ham & swiss on wheat").mentions] == ["ham & swiss sandwich"]
    assert [m.phrase for m in parse_request("turkey on rye").mentions] == ["turkey sandwich"]
    assert len(parse_request("a pb&j on wheat").mentions) == 1
    (im,) = parse_request("spaghetti w/ meat sauce, about 2 cups").intake
    assert im.mention.phrase == "spaghetti with meat sauce" and im.mention.quantity == 2


def test_unspecified_form_under_another_family_wins_over_a_specific_form():
    from runtime.stages.ground import UNSPECIFIED
    from runtime.stages.person_terms import extra_words as xw
    assert UNSPECIFIED.search("Cheese, cottage, NFS") and not UNSPECIFIED.search("Cottage cheese, farmer's")
    assert xw("cottage cheese", "Cheese, cottage, NFS") == 0 and xw("peas", "Blackeyed peas, NFS") == 1


def test_plural_typos_and_leading_state_words():
    v = FoodVocabulary(["Nuts, almonds", "Milk, whole"], [0, 1])
    assert v.correct("almods") == "almonds" or v.correct("almods") == "almond"
    (m,) = parse_request("shredded wheat with warm milk").mentions[1:]
    assert m.phrase == "Milk, whole"


def test_what_a_name_lacks_is_not_contained_and_buns_belong_to_their_burger():
    v = FoodVocabulary(["Chicken, canned, no broth", "Soup, chicken broth, ready-to-serve"], [0, 1])
    assert {r for r in v.containing("chicken broth")} == {1}
    req = parse_request("a veggie burger on a whole wheat bun")
    assert len(req.mentions) == 1
    assert len(parse_request("peanut butter on a bagel").mentions) == 2


def test_the_share_of_an_unfinished_food():
    (m,) = parse_request("I didn't finish my sandwich, only had half").mentions
    assert m.phrase == "sandwich" and m.quantity == 0.5
    (m,) = parse_request("I didnt finish my smoothie, drank maybe a third").mentions
    assert abs(m.quantity - 1 / 3) < 1e-9
    assert parse_request("didn't finish lunch. dinner?").mentions == []


def test_the_head_of_a_dish_said_with_its_ingredients_is_the_dish():
    from runtime.stages.ground import head_missing
    assert head_missing("kale salad with chickpeas", "Chickpeas, from canned, no added fat") == 1
    assert head_missing("kale salad with chickpeas", "Kale salad") == 0
    assert head_missing("smoothie made with soy milk", "Soy milk") == 1
    assert head_missing("blueberry scone", "Scone, with fruit") == 0       # no "with": the last word, as before
