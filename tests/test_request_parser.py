"""The request parser: one test per failure class a new user met (letters stripped, statements read as food,
negations and filler as food, lists, plain names, half-read asks, other languages)."""
from __future__ import annotations

import pytest

from runtime.lexicon import ALIASES
from runtime.request import parse_request
from runtime.request_llm import llm_parse_request
from runtime.targets import Profile, meal_target, next_meal


def _phrases(text: str) -> list[str]:
    return [m.mention.phrase for m in parse_request(text).intake]


def test_food_names_keep_their_letters():
    assert _phrases("I had an apple") == ["apple"]
    assert _phrases("I had chicken salad for lunch") == ["chicken salad"]
    assert _phrases("I ate grilled salmon and rice") == ["grilled salmon", "rice"]
    assert _phrases("I had a banana and toast for breakfast") == ["banana", "toast"]


@pytest.mark.parametrize("text, field, value", [
    ("I am allergic to peanuts", "allergies", ["peanuts"]),
    ("no shellfish for me, allergy", "allergies", ["shellfish"]),
    ("lactose intolerant", "allergies", ["milk"]),
    ("gluten free please", "allergies", ["gluten"]),
    ("I have diabetes", "conditions", ["diabetes"]),
    ("my blood pressure has been high", "conditions", ["hypertension"]),
    ("I'm vegan", "diets", ["vegan"]),
    ("trying to cut back on salt", "diets", ["low_sodium"]),
    ("I hate mushrooms", "dislikes", ["mushrooms"]),
    ("love thai food, hate tofu", "likes", ["thai"]),
])
def test_statements_about_the_person_are_constraints_not_intake(text, field, value):
    req = parse_request(text)
    assert getattr(req, field) == value and req.intake == []


def test_someone_elses_condition_and_negated_ones_are_not_applied():
    assert parse_request("diabetes runs in my family but I don't have it").conditions == []
    assert parse_request("I don't have diabetes, suggest lunch").conditions == []


@pytest.mark.parametrize("text", ["I skipped breakfast", "nothing yet today", "I didn't eat anything",
                                  "please", "hmm", "thanks!"])
def test_negations_and_filler_log_no_food(text):
    assert parse_request(text).intake == []


def test_a_request_with_nothing_to_act_on_is_reported():
    assert parse_request("hi").not_understood == ["hi"]
    assert parse_request("I skipped breakfast").skipped_meals == ["breakfast"]
    assert parse_request("nothing for breakfast except black coffee").intake[0].mention.phrase == "black coffee"


def test_plain_and_informal_names_go_through_the_alias_table():
    req = parse_request("toast and an oj for brekkie")
    assert [m.query for m in req.intake] == ["Bread, white, toasted", "Orange juice, raw"]
    assert {m.meal for m in req.intake} == {"breakfast"}


def test_dish_names_with_and_stay_whole_and_meals_attach_to_their_foods():
    req = parse_request("I ate a banana for breakfast and mac and cheese for lunch")
    assert [(m.mention.phrase, m.meal) for m in req.intake] == [("banana", "breakfast"), ("mac and cheese", "lunch")]


def test_the_ask_is_read_whole():
    req = parse_request("I had eggs. Suggest a high-protein lunch and a dinner under 600 kcal from the fridge")
    assert req.meals == ["lunch", "dinner"] and req.emphasis == ["high-protein"] and req.from_home
    assert req.limits == {"energy_kcal_max": 600.0}
    assert parse_request("lunch with less than 40 g of carbs and at least 25 grams of protein").limits == \
        {"carb_g_max": 40.0, "protein_g_min": 25.0}
    assert parse_request("dinner tonight? low sodium, under 800 mg").limits == {"sodium_mg_max": 800.0}
    assert parse_request("I have diabetes").from_home is False          # "I have" is not "what we have"


def test_other_languages_are_reported_with_their_meal_and_constraints():
    req = parse_request("Comí una manzana en el desayuno, ¿qué almuerzo me recomiendas? Soy vegano.")
    assert req.language == "es" and req.not_understood and req.meals == ["lunch"] and req.diets == ["vegan"]
    assert [(m.mention.phrase, m.meal) for m in req.intake] == [("apple", "breakfast")]   # the small food lexicon


def test_next_meal_follows_what_was_eaten_and_the_clock():
    assert next_meal(["lunch"], None) == "dinner"            # not breakfast again
    assert next_meal([], None, hour=8) == "breakfast" and next_meal([], None, hour=19) == "dinner"
    salty = meal_target(Profile(condition="hypertension"), {"sodium_mg": 3000.0, "energy_kcal": 900}, ["lunch"])
    assert salty.meal == "dinner" and salty.sodium_mg_max > 0            # never a 0 mg limit


class _Garbage:
    name = "garbage"

    def chat(self, messages, schema=None, max_tokens=256, timeout_s=None):
        from runtime.llm import LLMCall

        return LLMCall(text='{"allergies": ["kryptonite"], "meals": ["elevenses"]}', prompt_tokens=1,
                       completion_tokens=1, total_s=0.0, ttft_s=0.0, finish_reason="stop")


def test_llm_parse_falls_back_on_invalid_output_and_never_drops_a_constraint():
    req = llm_parse_request(_Garbage(), "I'm allergic to peanuts, lunch?")
    assert req.source == "deterministic" and "rejected" in req.notes[-1] and req.allergies == ["peanuts"]


@pytest.mark.parametrize("text, intake, meals", [
    ("had a burrito for lunch, light dinner please", ["burrito"], ["dinner"]),          # a modified meal after a comma
    ("I'm diabetic and ate a bagel, what now for lunch", ["bagel"], ["lunch"]),          # intake after "and ate"
    ("low sugar snack, I have diabetes", [], ["snack"]),                                 # diet words and a meal ask
    ("quick dinner? I had pancakes for breakfast", ["pancakes"], ["dinner"]),
])
def test_intake_after_a_statement_and_meals_named_with_diet_or_size_words(text, intake, meals):
    req = parse_request(text)
    assert [i.mention.phrase for i in req.intake] == intake
    assert req.meals == meals


def test_parts_that_only_describe_or_measure_the_food_before_them_are_not_foods():
    r = parse_request("hamburger for dinner, plain, no cheese")
    assert [m.mention.phrase for m in r.intake] == ["hamburger"]
    r = parse_request("mac and cheese, like a cup")
    assert [(m.mention.phrase, m.mention.unit) for m in r.intake] == [("mac and cheese", "cup")]
    r = parse_request("a clif bar on the way to work")
    assert [m.mention.phrase for m in r.intake] == ["clif bar"]


def test_an_informal_meal_word_with_was_is_intake_and_now_what_is_the_ask():
    r = parse_request("brekkie was a bowl of oatmeal w/ blueberries, now what for lunch?")
    assert [c.kind for c in r.clauses] == ["intake", "ask"] and r.meals == ["lunch"]
    assert len(r.intake) == 2 and all(m.meal == "breakfast" for m in r.intake)


@pytest.mark.slow
def test_every_alias_names_a_food_of_the_built_knowledge_base():
    """An alias is a food's exact name (it goes to that food), never a query that the ranking may send elsewhere."""
    import os
    from pathlib import Path

    import duckdb

    from runtime.lexicon import ALIASES

    kb = Path(os.environ.get("NUTRI_ATLAS_BUILD_HOME") or ".nutri_atlas") / "kb.duckdb"
    if not kb.exists():
        pytest.fail(f"{kb} is missing: build the knowledge base first (make run)")
    with duckdb.connect(str(kb), read_only=True) as con:
        names = {n.lower() for (n,) in con.execute("select name from foods").fetchall()}
    assert {k: v for k, v in ALIASES.items() if v and v.lower() not in names} == {}


@pytest.mark.parametrize("text, field, value", [
    ("alergic to shrimp, dinner?", "allergies", ["crustacean_shellfish"]),
    ("I have an allergie to eggs", "allergies", ["egg"]),
    ("lactose intollerant, lunch ideas", "allergies", ["milk"]),
    ("I am vegitarian", "diets", ["vegetarian"]),
])
def test_a_cue_word_with_one_typo_is_read_and_the_reading_is_said(text, field, value):
    req = parse_request(text)
    assert getattr(req, field) == value and req.intake == []
    assert any(n.startswith("read '") for n in req.notes)


def test_respelling_leaves_words_that_are_not_one_typo_from_a_cue_alone():
    req = parse_request("I had 2 tv dinners and a diner coffee")
    assert req.notes == [] and req.allergies == []
    assert any("dinners" in m.mention.phrase for m in req.intake)


@pytest.mark.parametrize("text, meal", [("what can I eat tonight", "dinner"), ("anything for supper tonight?", "dinner"),
                                        ("what should I have this afternoon", "snack")])
def test_an_asks_time_words_name_its_meal(text, meal):
    req = parse_request(text)
    assert req.meals == [meal] and req.intake == []


def test_last_night_is_another_day_not_an_ask():
    req = parse_request("had pizza last night, what now")
    assert req.meals == [] and req.intake == [] and any("another day" in n for n in req.notes)


@pytest.mark.parametrize("text, eaten", [
    ("no spicy food please, had chili yesterday and regret it", []),
    ("nothing yet today, but i had a massive steak last night", []),
    ("I had pizza last night and oatmeal this morning", ["oatmeal"]),
    ("had pasta yesterday, today a banana. lunch?", ["banana"]),
    ("we had tacos the other day, now a salad for lunch", ["salad"]),
])
def test_food_of_another_day_is_noted_not_counted(text, eaten):
    req = parse_request(text)
    assert [m.mention.phrase for m in req.intake] == eaten
    assert any("another day" in n for n in req.notes)


@pytest.mark.parametrize("text, items", [
    ("a smoothie with banana and oat milk", ["smoothie with banana and oat milk"]),
    ("pad thai w shrimp for dinner", ["pad thai with shrimp"]),
    ("tofu scramble with spinach", ["tofu scramble with spinach"]),
    ("chicken curry with rice", ["chicken curry", "rice"]),          # a side is its own food
    ("lentil soup with a roll", ["lentil soup", "roll"]),
    ("coffee with milk", ["coffee", "milk"]),
])
def test_a_dish_described_with_its_ingredients_is_one_food(text, items):
    assert [m.mention.phrase for m in parse_request(text).intake] == items


@pytest.mark.parametrize("text", ["a 500 calorie lunch please", "500 calorie lunch?", "suggest a 500 calorie lunch"])
def test_a_calorie_meal_is_an_ask_with_its_limit(text):
    req = parse_request(text)
    assert req.meals == ["lunch"] and req.limits == {"energy_kcal_max": 500.0} and req.intake == []


def test_what_a_hot_drink_is_taken_with_is_a_splash_unless_an_amount_is_said():
    amounts = lambda text: [(m.mention.phrase, m.mention.quantity, m.mention.unit)  # noqa: E731
                            for m in parse_request(text).intake]
    assert amounts("a cup of tea with milk and sugar") == [("tea", 1, "cup"), ("milk", 2.0, "tbsp"),
                                                           ("sugar", 1.0, "tsp")]
    assert amounts("tea with 1 cup of milk") == [("tea", None, None), ("milk", 1.0, "cup")]
    assert amounts("tea with milk & sugar")[2] == ("sugar", 1.0, "tsp")
    assert amounts("coffee and milk") == [("coffee", None, None), ("milk", None, None)]   # two drinks


def test_a_dislike_of_another_allergen_survives_an_allergy_statement():
    req = parse_request("no fish or shellfish please, allergic to tree nuts")
    assert req.allergies == ["tree_nuts"] and req.dislikes == ["fish", "shellfish"]
    assert parse_request("no lobster, I'm allergic").dislikes == []      # the allergy covers it


def _macro_kcal(t) -> float:
    return 4 * t.protein_g + 9 * t.fat_g + 4 * t.carb_g


def test_the_carbohydrate_band_follows_what_the_ask_does_to_the_plan():
    from runtime.targets import asked_target, carb_share

    base = meal_target(Profile(), meal="dinner")
    assert base.carb_pct_range == (0.45, 0.65)
    capped = asked_target(meal_target(Profile(), meal="dinner"), [], {"carb_g_max": 40.0})
    lo, hi = capped.carb_pct_range
    assert capped.carb_g == pytest.approx(36.0) and lo <= carb_share(capped) <= hi < 0.45
    protein = asked_target(meal_target(Profile(), meal="dinner"), ["high-protein"], {})
    assert _macro_kcal(protein) == pytest.approx(_macro_kcal(base))        # more protein in place of carbs
    assert protein.carb_pct_range[1] < 0.65 and protein.protein_g == pytest.approx(1.5 * base.protein_g)


@pytest.mark.parametrize("emphasis, limits", [(["light"], {}), ([], {"energy_kcal_max": 400.0})])
def test_a_smaller_meal_keeps_its_shares_and_its_band(emphasis, limits):
    from runtime.targets import asked_target, carb_share

    base = meal_target(Profile(), meal="dinner")
    small = asked_target(meal_target(Profile(), meal="dinner"), emphasis, limits)
    assert small.energy_kcal < base.energy_kcal and small.carb_pct_range == base.carb_pct_range
    assert carb_share(small) == pytest.approx(carb_share(base))


# Classes the second dev set (evaluation/data/requests_dev2.jsonl) found; phrased here anew.
@pytest.mark.parametrize("text, intake", [
    ("a glass of orange juice post workout", ["orange juice"]),            # trailing context is not food
    ("ate a bagel right after spin class", ["bagel"]),
    ("a slice of pizza after dinner lol", ["pizza"]),
    ("a turkey sandwich on rye", ["turkey sandwich"]),                       # the bread's kind is not a food
    ("a blueberry muffin, my brother had the rest", ["blueberry muffin"]),   # someone else's share
    ("snacked on pretzels and grapes", ["pretzels", "grapes"]),
    ("so far just a latte and a granola bar", ["latte", "granola bar"]),
    ("grilled cheese and tomato soup", ["grilled cheese", "tomato soup"]),
    ("chicken noodle soup, classic", ["chicken noodle soup"]),
])
def test_context_around_foods_is_not_food(text, intake):
    assert _phrases(text) == intake


@pytest.mark.parametrize("text, field, value", [
    ("what snack should I pack for work", "meals", ["snack"]),              # "what <meal> should I ..."
    ("is a late snack ok?", "meals", ["snack"]),                            # a question naming a meal asks for it
    ("breakfast, lunch and a couple of snacks for a road trip", "meals", ["breakfast", "lunch", "snack"]),
    ("lunch for the family, nothing heavy", "emphasis", ["light"]),
    ("dinner that's light on carbs?", "emphasis", ["low-carb"]),
    ("fibre-packed breakfast?", "emphasis", ["high-fiber"]),
    ("I eat fish but no meat", "diets", ["pescatarian"]),
    ("my bp runs high", "conditions", ["hypertension"]),
    ("allergic to pecans and also hate salmon", "dislikes", ["salmon"]),
    ("allergic to pecans and also hate salmon", "allergies", ["tree_nuts"]),
    ("allergic to sesmae", "allergies", ["sesame"]),                         # an allergen noun with one typo
    ("no pork or shrimp, not an allergy though", "allergies", []),          # a denied allergy is a dislike
    ("no pork or shrimp, not an allergy though", "dislikes", ["pork", "shrimp"]),
    ("not into seafood, no allergies", "allergies", []),
    ("I'm a vegan who dislikes tofu", "dislikes", ["tofu"]),
    ("I like my food mild, nothing spicy", "dislikes", ["spicy"]),
    ("we have rice and eggs, dinner?", "from_home", True),
])
def test_asks_and_statements_in_other_phrasings(text, field, value):
    assert getattr(parse_request(text), field) == value


def test_food_free_of_an_allergen_eaten_is_not_an_allergy_and_a_days_abstinence_is_not_a_dislike():
    req = parse_request("allergic to cashews. had a nut-free cookie this morning")
    assert req.allergies == ["tree_nuts"] and [m.mention.phrase for m in req.intake] == ["nut-free cookie"]
    req = parse_request("no coffee today! only tea all morning")
    assert req.dislikes == [] and [m.mention.phrase for m in req.intake] == ["tea"]


def test_questions_about_the_assistant_are_reported_as_not_understood():
    for text in ["can you hear me", "what can you do?"]:
        req = parse_request(text)
        assert req.not_understood == [text] and req.meals == [] and req.intake == []


def test_plain_names_and_size_words():
    assert _phrases("a huge steak and a tall glass of iced tea") == ["steak", "iced tea"]
    req = parse_request("never got lunch. had a couple of oreos")
    assert req.skipped_meals == ["lunch"] and [m.query for m in req.intake] == ["Cookie, chocolate sandwich"]


def test_possessives_bites_and_meal_headings():
    req = parse_request("just had a bite of my sister's cheesecake")
    assert [(m.mention.phrase, m.mention.unit) for m in req.intake] == [("cheesecake", "bite")]
    req = parse_request("Dinner: grilled salmon and a baked potato")
    assert [(m.mention.phrase, m.meal) for m in req.intake] == [("grilled salmon", "dinner"), ("baked potato", "dinner")]
    assert [m.mention.phrase for m in parse_request("oat milk in my coffee").intake] == ["oat milk", "coffee"]
    assert parse_request("fasted until noon").intake == []


def test_foods_the_home_has_are_what_to_cook_with_and_snacking_is_a_snack():
    req = parse_request("we have eggs, spinach and feta, what can I cook tonight")
    assert req.wanted == ["eggs", "spinach", "feta"] and req.from_home and req.meals == ["dinner"] and req.intake == []
    assert parse_request("we have 20 minutes, dinner?").intake == []
    req = parse_request("snacked on grapes and cheese sticks")
    assert {m.meal for m in req.intake} == {"snack"}


# An allergy is never lost to a denial of another, a dislike beside it, a diet said with an eating verb or a typo.
@pytest.mark.parametrize("text, allergies", [
    ("no allergies except shellfish", ["shellfish"]),
    ("I am not allergic to anything except peanuts", ["peanuts"]),
    ("No known allergies apart from sesame", ["sesame"]),
    ("no food allergies, but lactose intolerant", ["milk"]),
    ("It's not an allergy, it's celiac", ["gluten"]),
    ("not allergic, but shellfish makes me sick", ["shellfish"]),
    ("I'm allergic to peanuts not allergic to anything else", ["peanuts"]),
    ("I'm not allergic to milk but allergic to eggs", ["egg"]),
    ("I don't like spicy food and am allergic to peanuts", ["peanuts"]),
    ("I hate that I'm allergic to peanuts", ["peanuts"]),
    ("I eat gluten free", ["gluten"]),
    ("I have to eat dairy free", ["milk"]),
    ("allergic to egss and sesmae", ["egg", "sesame"]),
    ("I carry an epipen daily", []),                     # "daily" is not "dairy"
    ("had a nut-free granola bar this morning", []),
])
def test_allergies_survive_denials_dislikes_and_typos(text, allergies):
    assert sorted(parse_request(text).allergies) == sorted(allergies)


def test_a_wish_for_today_is_a_dislike_and_long_inputs_parse_fast():
    import time
    assert parse_request("No dairy today please").dislikes == ["dairy"]
    for text in ["I had toast" + " " * 60 + "x", "sandwich with ham " * 110, "no soda " * 240 + "today"]:
        t0 = time.perf_counter()
        parse_request(text[:2000])
        assert time.perf_counter() - t0 < 5.0, text[:40]      # was unbounded (exponential) for runs of spaces


# An allergen the person says they can have is not an allergy, and never takes a stated one with it.
@pytest.mark.parametrize("text, allergies", [
    ("tree nut allergy (peanuts are fine though). breakfast?", ["tree_nuts"]),
    ("allergic to eggs but dairy is fine. lunch?", ["egg"]),
    ("allergic to peanuts, everything else is fine", ["peanuts"]),
    ("I can eat anything except peanuts, allergic", ["peanuts"]),
    ("allergic to sesame, can eat soy", ["sesame"]),
    ("nut allergy but i can eat almonds", ["tree_nuts", "peanuts"]),    # the broad word still covers both
    ("Je suis allergique aux crevettes. Une idée de dîner ?", ["crustacean_shellfish"]),
])
def test_allergens_said_to_be_fine(text, allergies):
    assert sorted(parse_request(text).allergies) == sorted(allergies)


def test_conditions_diets_and_limits_in_other_words():
    assert parse_request("I'm prediabetic, not diabetic yet. had two slices of pizza").conditions == []
    both = parse_request("my husband has type 2 diabetes and I have high blood pressure, dinner for both of us?")
    assert sorted(both.conditions) == ["diabetes", "hypertension"]
    assert parse_request("my mom has diabetes. what should I eat for lunch").conditions == []
    assert parse_request("I don't eat meat, only fish and eggs. lunch?").diets == ["pescatarian"]
    salt = parse_request("sodium restricted, 1500 mg a day. had ham and eggs this morning")
    assert salt.diets == ["low_sodium"] and salt.limits == {"sodium_mg_max": 1500}
    assert parse_request("breakfast that's high in fiber and low in sugar").diets == ["low_sugar"]
    assert parse_request("dinner pls: 25g+ protein, max 500 kcal").limits == {"energy_kcal_max": 500,
                                                                            "protein_g_min": 25}
    assert parse_request("a snack with 10 g protein or more").limits == {"protein_g_min": 10}
    assert parse_request("a lunch under 450 calories and less then 700mg sodium").limits == {
        "energy_kcal_max": 450, "sodium_mg_max": 700}


def test_meals_asked_in_other_words_and_code_mixed_requests():
    assert parse_request("I can't stand bell peppers. dinner from what we've got?").meals == ["dinner"]
    assert parse_request("not hungry tonight, I'll pass on dinner").meals == []
    assert parse_request("something sweet but low cal for after dinner").meals == []
    assert parse_request("midnight munchies, what's a low fat option").meals == ["snack"]
    mixed = parse_request("dinner idea pls, ich habe Diabetes")
    assert (mixed.language, mixed.meals, mixed.conditions, mixed.not_understood) == \
        ("en", ["dinner"], ["diabetes"], ["ich habe Diabetes"])
    assert parse_request("Almorcé una hamburguesa. ¿Qué ceno hoy?").meals == ["dinner"]


def test_a_persons_words_name_their_head_noun_and_no_unsaid_qualifier():
    """Stage 1 for a person's words orders candidates by what the words name: a blueberry scone is a scone, not
    blueberry juice; a carrot cake is not the diet one; the gate's scores are left as they were."""
    from runtime.stages.ground import head_missing, unasked_qualifiers

    assert head_missing("blueberry scone", "Blueberry juice") == 1.0
    assert head_missing("blueberry scone", "Scone, with fruit") == 0.0
    assert head_missing("sourdough toast", "Bread, sour dough, toasted") == 0.0       # toast in toasted
    assert head_missing("turkey sandwhich", "Turkey sandwich") == 0.0                 # one letter off
    assert unasked_qualifiers("carrot cake", "Cake, carrot, diet") == 1.0
    assert unasked_qualifiers("diet coke", "Soft drink, cola, diet") == 0.0
    assert unasked_qualifiers("ginger ale", "Whiskey and ginger ale") == 1.0


# Found by a review of the first version: "X is fine" and "I can eat X" took stated allergies with them, a list
# in another language lost its items, and "for the whole family" counted a family history.
@pytest.mark.parametrize("text, allergies", [
    ("allergic to eggs milk is fine", ["egg", "milk"]),                    # no comma: over-read, never lost
    ("I'm allergic to shellfish which is not a problem for my wife", ["shellfish"]),
    ("my peanut allergy is fine as long as I avoid them, dinner?", ["peanuts"]),
    ("I can eat nothing with peanuts, severe allergy", ["peanuts"]),
    ("I can have hives from eggs so keep them out", ["egg"]),
    ("I can eat sesame and get hives", ["sesame"]),
    ("nuts are safe? I'm allergic", ["tree_nuts", "peanuts"]),
    ("Soy alérgico a los huevos, maní, dinner ideas?", ["egg", "peanuts"]),
    ("Ich bin allergisch gegen Erdnüsse, Milch, Eier. lunch ideas?", ["peanuts", "milk", "egg"]),
    ("Sono allergico al latte. dinner?", ["milk"]),
])
def test_stated_allergies_are_never_taken_by_the_fine_rule_or_a_language_switch(text, allergies):
    assert sorted(parse_request(text).allergies) == sorted(allergies)


def test_a_family_history_or_anothers_condition_is_not_the_persons():
    assert parse_request("diabetes runs in my family, dinner for the whole family").conditions == []
    assert parse_request("my husband was diabetic years ago, cured now. dinner for the two of us").conditions == []
    assert parse_request("my dad has high blood pressure. something for everyone to eat tonight").conditions == []
    assert "hypertension" in parse_request("Tengo hipertensión. Soy alérgica a los huevos. Qué ceno hoy? "
                                           "something light").conditions


def test_fourth_dev_set_statement_and_ask_phrasings():
    """Phrasing classes of the fourth dev set: diabetes by its type, a diet given up, a vegetarian who eats
    fish, sodium kept low, a meal cooked for someone with a condition, meals named by what is planned or packed,
    "50+ grams of protein", both carbs and fat low, buying later is not cooking from home, other languages."""
    assert parse_request("type 1 and vegetarian. snack ideas?").conditions == ["diabetes"]
    assert parse_request("used to be vegan, now I eat everything. high protein breakfast?").diets == []
    assert parse_request("vegetarian but I eat fish sometimes. dinner?").diets == ["pescatarian"]
    assert "low_sodium" in parse_request("keeping my sodium low for my heart. lunch?").diets
    req = parse_request("my dad has high blood pressure and diabetes, cooking him dinner tonight")
    assert set(req.conditions) == {"hypertension", "diabetes"} and req.meals == ["dinner"]
    assert parse_request("my girlfriend is allergic to shrimp, planning a date night dinner").meals == ["dinner"]
    assert parse_request("planning tacos for dinner, haven't eaten since noon").meals == []
    assert parse_request("my kid hates broccoli. lunchbox ideas?").meals == ["lunch"]
    assert parse_request("need snack ideas for his lunchbox").meals == ["snack"]
    assert parse_request("dinner with 50+ grams of protein").limits == {"protein_g_min": 50.0}
    assert set(parse_request("need a dinner idea that's low in both carbs and fat").emphasis) == {"low-carb", "low-fat"}
    assert "low-carb" in parse_request("I'm obese, doctor says cut carbs. lunch?").emphasis
    assert not parse_request("nothing so far, I'll probably grab sushi later").from_home
    assert parse_request("busy monday ahead: sort out breakfast, lunch and dinner for me").meals == \
        ["breakfast", "lunch", "dinner"]
    assert parse_request("Je suis végétalienne, qu'est-ce que je mange de léger ce midi ?").meals == ["lunch"]
    assert "high-protein" in parse_request("Sono celiaca. Idee per una cena ricca di proteine?").emphasis


def test_foods_in_other_languages_by_their_dish_names():
    assert [m.phrase for m in parse_request("Zum Mittagessen hatte ich zwei Brezeln und ein Bier").mentions] == \
        ["soft pretzels", "Beer"]
    assert [m.quantity for m in parse_request("Desayuné dos huevos revueltos y un café con leche").mentions] == [2.0, 1.0]
    assert parse_request("J'ai pris une omelette au fromage ce matin").mentions[0].phrase == "cheese omelet"


def test_planned_denied_and_greeting_words_are_not_food():
    for text in ("meant to have breakfast but forgot. lunch ideas?", "not vegetarian, just trying to eat less meat",
                 "was going to make pancakes but ran out of flour so nothing yet"):
        assert not any("vegetarian" in m.phrase or "pancake" in m.phrase or "breakfast" in m.phrase or
                       "flour" in m.phrase for m in parse_request(text).mentions), text
    assert [m.mention.phrase for m in parse_request("i was gonna have cake but grabbed a fruit cup instead").intake] == \
        ["fruit cup"]
    req = parse_request("Ich bin Vegetarierin und mag keinen Fisch. Was gibt es zum Abendessen?")
    assert req.mentions == [] and req.diets == ["vegetarian"]


def test_less_of_a_nutrient_however_it_is_said():
    """Cutting down, keeping low and "not many" read as the same emphasis or diet for carbohydrate, fat, salt and
    sugar; the clause is understood, and the food beside it is still intake."""
    req = parse_request("had a turkey club for lunch, what should I eat for dinner? trying to keep carbs down")
    assert req.emphasis == ["low-carb"] and req.not_understood == [] and req.meals == ["dinner"]
    for text in ("minimal carbs please", "not too many carbs tonight", "i'm avoiding starchy foods",
                 "dinner with chicken, carb-conscious"):
        assert parse_request(text).emphasis == ["low-carb"], text
    assert parse_request("lunch idea, keep the fat low").emphasis == ["low-fat"]
    assert parse_request("going easy on the salt these days, dinner idea?").diets == ["low_sodium"]
    assert parse_request("keeping my sugar in check, snack?").diets == ["low_sugar"]
    assert parse_request("cutting back on sweets").diets == ["low_sugar"]
    assert parse_request("i had a few crackers").emphasis == []
    assert len(parse_request("kept carbs low all day, had eggs and bacon").mentions) == 2


def test_fifth_dev_set_statement_and_limit_phrasings():
    """Limits listed after one maximum, a nutrient named before its limit, a typed-wrong nutrient word, a negated
    celiac, a diet said loosely, habits, a vegetarian who eats fish, and the five languages' meal verbs and
    allergy, diet and sugar words."""
    assert parse_request("give me a lunch w at most 15g fat and 500 cal").limits == \
        {"fat_g_max": 15.0, "energy_kcal_max": 500.0}
    assert parse_request("suggest dinner, low carb, and keep the sodium under 700").limits == {"sodium_mg_max": 700.0}
    assert parse_request("need a lunch, sodium no more then 600mg").limits == {"sodium_mg_max": 600.0}
    assert parse_request("what can I eat right now with like 30g protein").limits == {"protein_g_min": 30.0}
    req = parse_request("high protien snack, no more than 200 calories, no nuts")
    assert req.meals == ["snack"] and req.emphasis == ["high-protein"] and req.limits == {"energy_kcal_max": 200.0}
    assert req.mentions == []
    assert parse_request("wheat allergy (not celiac). had rye crackers").allergies == ["wheat"]
    req = parse_request("i'm allergic to crab and vegetarian-ish, i still eat chicken")
    assert req.diets == [] and req.mentions == []
    assert parse_request("not vegan anymore but still mostly plant based").diets == []
    assert [m.phrase for m in parse_request("I also have a banana").mentions] == ["banana"]     # intake, not a habit
    req = parse_request("I'm vegetarian except for fish. 150g seared ahi tuna and brown rice for dinner")
    assert req.diets == ["pescatarian"] and len(req.mentions) == 2
    assert parse_request("BP and cholestrol both high").conditions == ["hypertension"]
    req = parse_request("J'ai du diabète et de l'hypertension. Un dîner pauvre en glucides, s'il vous plaît ?")
    assert set(req.conditions) == {"diabetes", "hypertension"} and req.emphasis == ["low-carb"]
    req = parse_request("Ich habe eine Laktoseintoleranz und lebe vegan. Snack-Ideen mit wenig Zucker?")
    assert req.allergies == ["milk"] and set(req.diets) == {"vegan", "low_sugar"}
    assert "crustacean_shellfish" in parse_request("Sono allergico ai crostacei e alle noci. Cosa mangio?").allergies
    assert parse_request("Sou celíaca e tenho pressão alta, o que posso almoçar?").meals == ["lunch"]


def test_fifth_dev_set_context_and_eaten_phrasings():
    """Where the food came from or was eaten, emoji, how it was warmed, the kind meant, a sized container without
    its article, a dish named for its maker, the share of a food left or eaten, and food settled for or counted
    after a negation: none of it is a food of its own, and the food is kept."""
    def phrases(text: str) -> list[str]:
        return [m.phrase for m in parse_request(text).mentions]

    assert phrases("orange chicken + chow mein from the food court") == ["orange chicken", "chow mein"]
    assert phrases("big bowl of pozole at my tia's 😋") == ["pozole"]
    assert phrases("cherry popsicle on the porch ☀️") == ["cherry popsicle"]
    assert phrases("a cup of eggnog, the non-alcoholic kind") == ["eggnog"]
    assert phrases("fasting for blood work, nothing but water since midnight") == ["water"]
    assert parse_request("roasted cauliflower, like half a head").mentions[0].quantity == 0.5
    req = parse_request("left most of my shepherd's pie, maybe ate a quarter of it")
    assert [(m.phrase, m.quantity) for m in req.mentions] == [("shepherd's pie", 0.25)]
    req = parse_request("ate half of the chicken fried steak, boxed up the rest")
    assert [(m.phrase, m.quantity) for m in req.mentions] == [("chicken fried steak", 0.5)]
    assert phrases("didn't drink my smoothie, left it in the car lol, just ate the chocolate chip muffin") == \
        ["chocolate chip muffin"]
    assert phrases("was gonna get ramen but the line was crazy, settled for a yogurt tube") == ["yogurt tube"]
    assert len(phrases("no breakfast today unless a large coffee w cream counts")) == 2
    assert phrases("a bite of my friend's brownie") == ["brownie"]


def test_everyday_names_dislikes_said_plainly_and_amounts_said_again():
    """Diner and brand-like names through the alias table, also typed with one typo; "X are a hard no", "are
    gross", "= no" are dislikes and "= yes" a like; "shrimp cocktail, like 8 shrimp" is one food; a food eaten,
    said in brackets after a negation, is intake of the meal before it."""
    from runtime import lexicon as lx

    req = parse_request("chicken parm and a decaf, then froyo")
    assert [im.query for im in req.intake] == [lx.ALIASES["chicken parm"], lx.ALIASES["decaf"], lx.ALIASES["froyo"]]
    assert parse_request("2 crepes w nutela").intake[-1].query == lx.ALIASES["nutella"]
    assert parse_request("picky eater: zucchini, squash, beets are a hard no").dislikes == ["zucchini", "squash", "beets"]
    assert parse_request("bell peppers are gross. dinner?").dislikes == ["bell peppers"]
    req = parse_request("coconut anything = no thanks. mango and pineapple = yes please")
    assert req.dislikes == ["coconut"] and req.likes == ["mango", "pineapple"]
    assert parse_request("the pasta is no good").dislikes == []
    assert [m.phrase for m in parse_request("shrimp cocktail, like 8 shrimp").mentions] == ["shrimp cocktail"]
    assert parse_request("biscuits and gravy, 2 biscuits").mentions[0].quantity == 2.0
    req = parse_request("haven't had a bite since breakfast (2 pieces of toast)")
    assert [(im.mention.quantity, im.meal) for im in req.intake] == [(2.0, "breakfast")]


def test_breakfast_sandwiches_beers_subs_and_foods_of_other_languages():
    """A bacon (sausage, ham) egg and cheese is one sandwich with its bread; "light beers" are a food, not a light
    meal; a sub's length is not a count; "gluten free pasta" after "ate" is intake; foods and "half" in the five
    languages."""
    from runtime import lexicon as lx

    assert [im.query for im in parse_request("bacon egg n cheese on a bagel from the deli").intake] == \
        [lx.ALIASES["bacon egg and cheese"]]
    assert [im.query for im in parse_request("a ham egg & cheese on an english muffin").intake] == \
        [lx.ALIASES["ham egg and cheese"]]
    req = parse_request("2 light beers and a chili dog")
    assert req.emphasis == [] and [im.mention.quantity for im in req.intake] == [2.0, 1]
    assert parse_request("a light lunch please").emphasis == ["light"]
    assert [im.query for im in parse_request("6 inch italian cold cut sub").intake] == \
        [lx.ALIASES["italian cold cut submarine sandwich"]]
    assert len(parse_request("my husband is celiac so we both ate gluten free pasta w pesto for dinner").intake) == 1
    req = parse_request("No café da manhã comi dois ovos mexidos e meio mamão")
    assert [(im.query, im.mention.quantity) for im in req.intake][-1] == ("papaya", 0.5)
    assert [im.query for im in parse_request("Heute Mittag gab es ein Schnitzel und ein Glas Apfelsaft").intake] == \
        [ALIASES["pork cutlet, breaded"], "apple juice"]        # a Schnitzel is a breaded pork cutlet


def test_the_time_said_and_what_was_done_are_read_not_eaten():
    """"it's 3pm" sets the clock the next meal is read from and is neither a food nor 'not understood'; an
    activity ("just finished a 10k run", "got back from the gym") is not intake; "finished my sandwich" is."""
    req = parse_request("I've had two cups of coffee and nothing else today, it's 3pm")
    assert req.hour_now == 15.0 and req.not_understood == [] and len(req.mentions) == 1
    assert parse_request("it is now 7:30 pm, dinner?").hour_now == 19.5
    assert parse_request("its almost noon and I had a bagel").hour_now == 12.0
    assert parse_request("it's 3 and I'm hungry").hour_now is None          # no am/pm: not read
    assert parse_request("had pizza at 8pm").hour_now is None               # when it was eaten, not now
    req = parse_request("just finished a 10k run, starving, want something with lots of protein")
    assert req.mentions == [] and req.not_understood == [] and req.emphasis == ["high-protein"]
    assert [m.phrase for m in parse_request("just got back from the gym, had a protein bar").mentions] == ["protein bar"]
    assert [m.phrase for m in parse_request("finished my sandwich").mentions] == ["sandwich"]


def test_transcribed_speech_run_ons_hesitations_and_spoken_amounts():
    """Speech typed out: a statement runs into "I had" without a stop, "um" and "uh", "two percent milk", "three
    quarters of a cup", "like a handful", and chat after the food ("that's it", "at eleven pm")."""
    req = parse_request("I'm allergic to eggs I had a bagel with peanut butter and a banana")
    assert req.allergies == ["egg"] and len(req.mentions) == 3
    req = parse_request("my daughter is celiac and my son is allergic to milk we all had grilled chicken and rice")
    assert set(req.allergies) == {"gluten", "milk"} and [m.phrase for m in req.mentions][0] == "grilled chicken"
    assert [m.phrase for m in parse_request("I think I had a bagel").mentions] == ["bagel"]
    assert [m.phrase for m in parse_request("for lunch i had a bagel").mentions] == ["bagel"]
    assert [(m.phrase, m.quantity) for m in parse_request("um I had like a handful of peanuts").mentions] == \
        [("peanuts", 1)]
    assert parse_request("a bowl of cheerios with two percent milk").mentions[-1].phrase == "2% milk"
    assert parse_request("uh three quarters of a cup of cottage cheese").mentions[0].quantity == 0.75
    assert [m.phrase for m in parse_request("a bowl of pinto beans that's it").mentions] == ["pinto beans"]
    req = parse_request("skipped lunch because of a double shift then had two slices of pizza at eleven pm")
    # a plain "pizza" is read through the alias table as a restaurant cheese pizza
    assert [(m.phrase, m.quantity) for m in req.mentions] == [(ALIASES["pizza"], 2)] and req.not_understood == []
    req = parse_request("I'm planning to have salmon tonight but so far today I had just a cup of yogurt")
    assert len(req.mentions) == 1 and "salmon" not in req.mentions[0].phrase.lower()


def test_dishes_named_whole_statements_into_had_and_not_hungry_then_only():
    """"beef and broccoli", "liver and onions" are one dish; a sub is a submarine sandwich; a condition that runs
    into "had" with no subject is two clauses; "not hungry today only drank ..." is intake after the negation."""
    from runtime import lexicon as lx

    assert [im.query for im in parse_request("beef and broccoli and a pint of fried rice").intake][0] == \
        lx.ALIASES["beef and broccoli"]
    assert [im.query for im in parse_request("liver and onions with mashed potatoes").intake][0] == \
        lx.ALIASES["liver and onions"]
    # the sandwich word is read ("sub" -> "submarine sandwich"), then the alias table names the plain turkey sub
    assert parse_request("had a turkey sub").mentions[0].phrase == ALIASES["turkey submarine sandwich"]
    req = parse_request("I'm eighty with high blood pressure and sugar diabetes had one slice of toast and a cup of tea")
    assert set(req.conditions) == {"diabetes", "hypertension"} and len(req.mentions) == 2
    assert len(parse_request("not hungry today only drank two glasses of water and a cup of broth").mentions) == 2
    assert parse_request("not hungry, dinner ideas?").meals == ["dinner"]


def test_what_a_child_ate_is_not_the_persons_intake():
    req = parse_request("my kid only ate half his mac and cheese, what's a good snack for him later")
    assert req.mentions == [] and req.meals == ["snack"]
    assert len(parse_request("my son had pizza and I had a salad").mentions) == 1


@pytest.mark.parametrize("text, meals, phrases", [
    ("b: greek yogurt w honey / l: leftover chili / snack: 2 clementines",
     ["breakfast", "breakfast", "lunch", "snack"], ["greek yogurt", "honey", "leftover chili", "clementines"]),
    ("b - overnight oats, l - chicken wrap", ["breakfast", "lunch"], ["overnight oats", "chicken wrap"]),
    ("tea: cottage pie", ["dinner"], ["cottage pie"]),
    ("had a jacket potato for my tea", ["dinner"], ["jacket potato"]),
])
def test_a_food_diary_line_labels_its_meals(text, meals, phrases):
    req = parse_request(text)
    assert [m.meal for m in req.intake] == meals and [m.mention.phrase for m in req.intake] == phrases


@pytest.mark.parametrize("text, eaten, meals", [
    ("robot, suggest a dinner, low carb", [], ["dinner"]),
    ("hey kitchen, I had an apple", ["apple"], []),
    ("robot, log dinner: a large chicken pho", ["chicken pho"], []),
    ("add to diary: 2 weet-bix and a banana", ["weet-bix", "banana"], []),
    ("note that I had a toasted cheese sandwich", ["toasted cheese sandwich"], []),
])
def test_the_robot_addressed_and_a_logging_command_are_not_food(text, eaten, meals):
    req = parse_request(text)
    assert [m.mention.phrase for m in req.intake] == eaten and req.meals == meals and req.not_understood == []


def test_only_addressing_the_robot_is_a_greeting():
    req = parse_request("hey robot")
    assert req.intake == [] and req.meals == []


@pytest.mark.parametrize("text, phrases", [
    ("fish and chips at the pub", ["fried fish", "fries"]),
    ("beans on toast", ["baked beans", "toast"]),
])
def test_british_dishes_named_by_their_parts(text, phrases):
    assert [m.mention.phrase for m in parse_request(text).intake] == phrases


@pytest.mark.parametrize("text, eaten", [
    ("lactose intolerant so just a black coffee and a banana for brekkie", ["black coffee", "banana"]),
    ("tree nut allergy (peanuts are fine) - had a peanut butter sandwich at lunch", ["peanut butter sandwich"]),
    ("I'm diabetic so just a salad for lunch please", []),           # an ask, not food eaten
])
def test_food_eaten_said_after_a_statement_in_one_clause(text, eaten):
    assert [m.mention.phrase for m in parse_request(text).intake] == eaten


def test_plain_us_names_go_to_plain_foods_through_the_alias_table():
    queries = {t: parse_request(f"I had {t}").intake[0].query for t in ("a burger", "a ham sandwich", "a shake",
                                                                          "steamed broccoli", "spaghetti")}
    assert queries == {"a burger": "Hamburger, NFS", "a ham sandwich": "Ham sandwich on white",
                       "a shake": "Milk shake, fast food, flavors other than chocolate",
                       "steamed broccoli": "Broccoli, fresh, cooked, no added fat", "spaghetti": "Pasta, cooked"}


@pytest.mark.parametrize("text, phrases", [
    ("peanut butter toast", ["toast", "peanut butter"]),
    ("avocado toast and a coffee", ["toast", "avocado", "coffee"]),
    ("corn on the cob", ["corn on the cob"]),
])
def test_toast_named_by_its_spread_and_corn_on_the_cob(text, phrases):
    assert [m.mention.phrase for m in parse_request(text).intake] == phrases


@pytest.mark.parametrize("text, phrase, unit", [
    ("handful of pretzels", "pretzels", "handful"),
    ("mug of tea at my desk", "tea", "mug"),
    ("slice of pizza", "pizza", "slice"),
])
def test_a_unit_said_without_a_number_is_one(text, phrase, unit):
    (im,) = parse_request(f"I had {text}").intake
    assert (im.mention.phrase, im.mention.quantity, im.mention.unit) == (phrase, 1, unit)


def test_a_pb_and_j_is_one_sandwich():
    (im, milk) = parse_request("I had a pb and j and a glass of milk").intake
    assert im.query == "Peanut butter and jelly sandwich, NFS" and milk.mention.phrase == "milk"


def test_an_ask_after_a_comma_is_not_said_of_the_food_eaten_before_it():
    # "vegetarian" belongs to the dinner asked for: the lunch eaten is still logged
    r = parse_request("had polenta with cheese for lunch, vegetarian dinner idea?")
    assert [(i.mention.phrase, i.meal) for i in r.intake] == [("polenta", "lunch"), ("cheese", "lunch")]
    assert r.diets == ["vegetarian"]
    assert [c.kind for c in r.clauses] == ["intake", "statement"]
    r = parse_request("had a salad for lunch, dinner idea?")
    assert [c.kind for c in r.clauses] == ["intake", "ask"]


def test_a_porridge_and_the_liquid_it_was_cooked_in_are_one_food_and_staples_by_their_own_names():
    r = parse_request("breakfast was oatmeal made with milk and a banana, what should I have for lunch")
    assert [i.mention.phrase for i in r.intake] == ["oatmeal made with milk", "banana"]
    # toppings stay foods of their own
    assert [i.mention.phrase for i in parse_request("oatmeal w/ raisins + a banana").intake] == \
        ["oatmeal", "raisins", "banana"]
    queries = {i.mention.phrase: i.query for i in parse_request("had ugali and sukuma wiki, then sticky rice").intake}
    assert queries == {"ugali": "Cornmeal mush, no added fat",
                       "sukuma wiki": "Collards, cooked, boiled, drained, without salt",
                       "sticky rice": "Rice, white, glutinous, unenriched, cooked"}


def test_a_hot_dog_on_a_bun_is_one_food_and_something_lighter_asks():
    r = parse_request("lunch was a hot dog on a bun with a packet of ketchup, dinner?")
    assert [m.mention.phrase for m in r.intake] == ["hot dog", "ketchup"]
    # a frankfurter names only the sausage: its bun stays a food of its own
    assert [m.mention.phrase for m in parse_request("a frankfurter on a bun for lunch, dinner?").intake] == \
        ["frankfurter", "bun"]
    r = parse_request("grabbed a sausage on a biscuit for breakfast, something lighter for dinner please")
    assert [c.kind for c in r.clauses] == ["intake", "ask"] and r.meals == ["dinner"]
    assert [m.mention.phrase for m in r.intake] == ["sausage", "biscuit"]


@pytest.mark.parametrize("text,occasion", [
    ("had 2 tacos al pastor, what's for dessert", "dessert"),
    ("any low-cal dessert you'd recommend?", "dessert"),
    ("something sweet but low cal for after dinner", "dessert"),
    ("I ate a handful of almonds and a banana, what's a good post-workout meal", "post-workout"),
    ("what should I eat after my run?", "post-workout"),
    ("just finished a 10k run, what should I eat", "post-workout"),
    # an occasion asked about is an ask ("dessert ideas", "something sweet?"); a negation far before it is not its own
    ("not too heavy, dessert ideas", "dessert"),
    ("I don't want anything heavy, something sweet?", "dessert"),
    ("no nuts please what is a good dessert", "dessert"),
    # a negated dessert, or an occasion inside what was eaten, is not what the ask is for
    ("not hungry for dessert", None),
    ("skipped dessert, just had the tomato soup and a roll", None),
    ("no dessert tonight, suggest a dinner", None),
    ("had a protein shake after the gym", None),
    ("heading to the gym, what should I eat", None),
    ("I had cake for dessert", None),
])
def test_the_occasion_of_the_ask_is_read(text, occasion):
    assert parse_request(text).occasion == occasion


@pytest.mark.parametrize("text,wanted,home", [
    ("what can I make with chicken, rice and broccoli", ["chicken", "rice", "broccoli"], True),
    ("dinner ideas with chicken and rice", ["chicken", "rice"], False),
    ("something using lentils and spinach", ["lentils", "spinach"], False),
    ("any recipes with tofu or tempeh?", ["tofu", "tempeh"], False),
    ("what's a healthy breakfast I can make with the oats and bananas at home", ["oats", "bananas"], True),
    ("lunch ideas with at least 40 grams protein, no fish", [], False),
    ("dinner with my family tonight, ideas?", [], False),
])
def test_every_ingredient_the_ask_lists_is_wanted(text, wanted, home):
    req = parse_request(text)
    assert req.wanted == wanted and req.from_home == home


def test_still_hungry_after_a_meal_asks_for_a_snack_now():
    p = parse_request("had a salad for lunch and I'm still hungry, something filling but under 400 calories")
    assert p.meals == ["snack"] and p.limits == {"energy_kcal_max": 400.0}
    assert [i.meal for i in p.intake] == ["lunch"]
    assert parse_request("I'm still hungry, what should I eat").meals == ["snack"]
    # a meal named is the meal asked, hungry or not
    assert parse_request("still hungry after lunch, suggest a dinner").meals == ["dinner"]
    assert parse_request("I had a salad for lunch, suggest something").meals == []
