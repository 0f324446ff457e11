"""The assistant reads plain requests end to end (fixture home: 26 foods, 14 recipes, a briefly trained GAT)."""
from __future__ import annotations

import pytest

from runtime.config import HomeLayout
from runtime.memory import MemoryStore
from tests.runtime_fixture import write_runtime_home


@pytest.fixture(scope="module")
def home(tmp_path_factory, encoder):
    return write_runtime_home(tmp_path_factory.mktemp("requests") / "home", encoder)


@pytest.fixture(scope="module")
def assistant(home, encoder, tmp_path_factory):
    from runtime.assistant import Assistant

    return Assistant(layout=HomeLayout(home), encoder=encoder,
                     memory=MemoryStore(tmp_path_factory.mktemp("mem") / "memory.sqlite"))


def test_statements_are_applied_not_eaten(assistant):
    ans = assistant.recommend("I am allergic to peanuts and I have diabetes. Suggest a lunch", record=False)
    assert ans["intake"]["items"] == [] and "peanuts" in ans["constraints"]["allergies"]
    assert ans["target"]["diet"] == "low_carb" and ans["parsed"]["conditions"] == ["diabetes"]
    assert all(r["allergens"]["peanuts"] == "free" for r in ans["recipes"])


def test_nonsense_is_not_understood_rather_than_logged_as_food(assistant):
    ans = assistant.recommend("I ate a zorblax and a banana, suggest a lunch", record=False)
    assert [i["food_id"] for i in ans["intake"]["items"]] == ["sr:09040"]
    assert "zorblax" in " ".join(ans["not_understood"]) and "Not understood" in ans["explanation"]


def test_every_asked_meal_is_answered_the_second_after_the_first(assistant):
    ans = assistant.recommend("I had oatmeal for breakfast. Suggest a lunch and a dinner", record=False)
    assert [m["meal"] for m in ans["meals"]] == ["lunch", "dinner"]
    first, second = ans["meals"]
    assert first["recipes"] and second["recipes"]
    assert {f["food_id"] for f in first["foods"]}.isdisjoint({f["food_id"] for f in second["foods"]})


def test_a_stated_limit_is_a_hard_filter(assistant):
    ans = assistant.recommend("suggest a lunch under 300 kcal", record=False)
    assert ans["parsed"]["limits"] == {"energy_kcal_max": 300.0}
    assert ans["recipes"] and all(r["per_serving"]["energy_kcal"] <= 300 for r in ans["recipes"])


def test_a_named_users_statements_and_intake_persist_across_requests(assistant):
    assistant.recommend("I'm allergic to sesame. I had a banana for breakfast", user="carol", hour=9)
    later = assistant.recommend("and a cup of milk for lunch, what now?", user="carol", hour=13)
    assert "sesame" in later["constraints"]["allergies"]
    assert later["target"]["meal"] == "dinner"                   # after lunch comes dinner, not breakfast
    assert later["intake"]["today_totals"]["energy_kcal"] > later["intake"]["totals"]["energy_kcal"]
    assert later["target"]["sodium_mg_max"] > 0


def test_the_answer_says_how_it_read_a_typo_and_every_stated_avoidance(assistant):
    ans = assistant.recommend("no fish or shellfish please, alergic to peanuts. suggest a dinner", record=False)
    assert ans["parsed"]["allergies"] == ["peanuts"] and ans["parsed"]["dislikes"] == ["fish", "shellfish"]
    text = ans["explanation"]
    assert "Read 'alergic' as 'allergic'." in text
    assert "Noted: allergic to peanuts; avoiding fish, shellfish." in text


def test_the_time_the_request_says_picks_the_next_meal(assistant):
    """The person's own clock wins over the machine's: at 3pm with only coffee since morning, the next meal is
    the afternoon snack, not breakfast."""
    ans = assistant.recommend("I've had two cups of coffee and nothing else today, it's 3pm", record=False, hour=8)
    assert ans["target"]["meal"] == "snack"
    assert ans["parsed"]["hour_now"] == 15.0
    # food eaten today with no meal named, before a snack, was a snack too (it had been labelled dinner, and
    # as lunch it would make the next meal dinner)
    from types import SimpleNamespace
    from runtime.assistant import Assistant
    from runtime.request import parse_request
    item = SimpleNamespace(meal=None)
    assert Assistant.unlabelled_meal(parse_request("two coffees, snack?"), [item], 15.0) == ["snack"]
    assert item.meal == "snack"
    assert Assistant.unlabelled_meal(parse_request("two coffees, lunch?"), [SimpleNamespace(meal=None)], 15.0) == \
        ["breakfast"]
    # in the morning with no meal asked, a meal's worth of food is this morning's breakfast (next: lunch); a
    # coffee is before breakfast, which is still to come
    eggs = SimpleNamespace(meal=None, nutrients={"energy_kcal": 230.0})
    assert Assistant.unlabelled_meal(parse_request("had eggs and toast"), [eggs], 10.3) == ["breakfast"]
    assert eggs.meal == "breakfast"
    coffee = SimpleNamespace(meal=None, nutrients={"energy_kcal": 40.0})
    assert Assistant.unlabelled_meal(parse_request("had a coffee"), [coffee], 7.5) == []
    assert coffee.meal is None
    assert Assistant.unlabelled_meal(parse_request("had eggs, what for breakfast?"),
                                     [SimpleNamespace(meal=None, nutrients={"energy_kcal": 230.0})], 10.3) == []


def test_a_dessert_asked_for_is_a_snack_sized_course_after_the_meals(assistant):
    alone = assistant.recommend("suggest a dessert", record=False, hour=19.0)
    assert [(m["meal"], m["course"]) for m in alone["meals"]] == [("snack", "dessert")]
    assert "For dessert the target" in alone["explanation"]
    dinner = assistant.recommend("dinner and dessert ideas?", record=False, hour=19.0)
    assert [(m["meal"], m["course"]) for m in dinner["meals"]] == [("dinner", None), ("snack", "dessert")]
    assert dinner["meals"][1]["target"]["energy_kcal"] < dinner["meals"][0]["target"]["energy_kcal"]


def test_a_meal_after_exercise_leans_on_protein(assistant):
    plain = assistant.recommend("what should I eat for dinner?", record=False, hour=19.0)
    after = assistant.recommend("just got back from the gym, what should I eat for dinner?", record=False, hour=19.0)
    assert after["parsed"]["occasion"] == "post-workout" and plain["parsed"]["occasion"] is None
    assert after["target"]["protein_g"] > 1.4 * plain["target"]["protein_g"]
    assert "post-workout" in after["explanation"]
