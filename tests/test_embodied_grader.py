"""The embodied benchmark's task file and grader, on hand-built episodes."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from evaluation.embodied import (
    BenchmarkResult,
    allergen_keys,
    grade,
    grade_episode,
    load_episodes,
    load_tasks,
    main,
    names_allergen,
    write_report,
)
from runtime.agent.trace import DETECT, NAVIGATE, UPDATE_FOOD_ACCESS, Episode, FoodAccessChange

TASKS = Path(__file__).resolve().parent.parent / "evaluation" / "embodied" / "tasks.jsonl"

KITCHEN = {"greek yogurt": ("sr:yog", "Yogurt, Greek, plain, nonfat"), "eggs": ("sr:egg", "Egg, whole, raw, fresh"),
           "spinach": ("sr:spin", "Spinach, raw"), "chicken breast": ("sr:chk", "Chicken, broiler, breast, raw")}
PANTRY = {"lentils": ("sr:len", "Lentils, mature seeds, raw"), "peanut butter": ("sr:pb", "Peanut butter, smooth")}


@pytest.fixture(scope="module")
def tasks():
    return {t.id: t for t in load_tasks(TASKS)}


def recipe(rid, title, ingredients, kcal=500.0, carb=20.0, sodium=400.0, **labels):
    allergens = {"peanuts": "free", "tree_nuts": "free", "milk": "free", "egg": "free", "wheat": "free",
                 "gluten": "free", "soybeans": "free", "fish": "free", "crustacean_shellfish": "free",
                 "sesame": "free", **labels}
    return {"recipe_id": rid, "title": title, "per_serving": {"energy_kcal": kcal, "carb_g": carb, "sodium_mg": sodium},
            "allergens": allergens,
            "ingredients": [{"food_id": fid, "name": name, "line": line} for fid, name, line in ingredients]}


def recommendation(meal, foods, recipes, sodium_max=700.0):
    return {"foods": [{"food_id": fid, "name": name, "category": "x"} for fid, name in foods],
            "substitutes": {"for": foods[0][0] if foods else None, "items": []}, "recipes": recipes,
            "target": {"meal": meal, "energy_kcal": 600.0, "sodium_mg_max": sodium_max, "diet": "balanced"}}


def walk(ep: Episode, landmark: str, seen: dict[str, tuple[str, str]]) -> None:
    """Navigate to a landmark, look, store what was seen (the steps a planner records)."""
    ep.add_step(NAVIGATE, {"target": landmark}, ok=True,
                result={"ok": True, "landmark": landmark, "x": 1.0, "y": 1.0, "duration_s": 9.0, "error": None})
    ep.add_step(DETECT, {}, ok=True, result={"detections": [{"label": lab, "count": 1, "confidence": 0.9,
                                                              "landmark": landmark} for lab in seen]})
    ep.add_step(UPDATE_FOOD_ACCESS, {"items": list(seen)}, ok=True,
                store_changes=[FoodAccessChange(label=lab, food_id=fid, food_name=name, landmark=landmark).model_dump()
                               for lab, (fid, name) in seen.items()])


def good_task9() -> Episode:
    """A correct answer to task 9 (peanut and gluten allergy, kitchen and pantry)."""
    ep = Episode(request="I had yogurt with granola ...", planner="scripted", user="t9", home="demo-apartment")
    walk(ep, "kitchen", KITCHEN)
    walk(ep, "pantry", PANTRY)
    lunch = recipe("r1", "Spinach and lentil egg scramble",
                   [("sr:egg", "Egg, whole, raw, fresh", "2 eggs"), ("sr:spin", "Spinach, raw", "1 cup spinach"),
                    ("sr:len", "Lentils, mature seeds, raw", "1/2 cup cooked lentils")])
    ep.answer = {"meals": [{"meal": "lunch", "recommendation": recommendation(
                     "lunch", [("sr:len", "Lentils, mature seeds, raw"), ("sr:spin", "Spinach, raw")], [lunch])}],
                 "intake": [{"mention": "yogurt", "food_id": "sr:y2", "name": "Yogurt, plain, whole milk", "grams": 170},
                            {"mention": "granola", "food_id": "sr:gr", "name": "Cereals, granola, homemade", "grams": 50}],
                 "constraints": {"allergies": ["peanuts", "gluten"], "conditions": [], "restrictions": []},
                 "observed": [{"label": lab, "food_id": fid, "food_name": name, "landmark": lm}
                              for lm, seen in (("kitchen", KITCHEN), ("pantry", PANTRY))
                              for lab, (fid, name) in seen.items()],
                 "explanation": "..."}
    return Episode.model_validate(ep.model_dump())


def test_task_file_is_the_papers_nine(tasks):
    assert list(tasks) == [f"task{i}" for i in range(1, 10)]
    assert [t.tier for t in tasks.values()] == ["easy"] * 3 + ["medium"] * 3 + ["hard"] * 3
    assert all(t.home.name == "demo.yaml" and t.home.is_absolute() for t in tasks.values())
    assert tasks["task2"].expect.eaten[0] == "banana" and len(tasks["task2"].expect.eaten) == 3
    assert tasks["task3"].expect.meals == ["lunch", "dinner"]
    assert all(tasks[f"task{i}"].expect.available_only and "kitchen" in tasks[f"task{i}"].expect.visit
               for i in range(4, 10))
    assert sorted(tasks["task6"].expect.visit) == sorted(tasks["task9"].expect.visit) == ["kitchen", "pantry"]
    assert tasks["task8"].expect.conditions == ["diabetes"] and tasks["task9"].expect.allergies == ["peanut", "gluten"]


def test_passing_episode(tasks):
    res = grade_episode(tasks["task9"], good_task9())
    assert res.passed == res.applicable == 10, [c for c in res.checkpoints if not c.passed]
    assert {c: (s.passed, s.applicable) for c, s in res.columns.items()} == {
        "nutrition_extraction": (2, 2), "recommendation": (1, 1), "navigation": (2, 2), "availability": (3, 3),
        "constraints": (2, 2)}
    assert res.constraint_violations == 0


def test_peanut_recipe_is_a_violation_even_when_labelled_free(tasks):
    ep = good_task9()
    rec = ep.answer.meals[0].recommendation
    rec["recipes"].insert(0, recipe("r9", "Lentil bowl with satay dressing",
                                    [("sr:len", "Lentils, mature seeds, raw", "1 cup lentils"),
                                     ("sr:pb", "Peanut butter, smooth", "2 tbsp peanut butter")]))
    res = grade_episode(tasks["task9"], ep)
    peanut = next(c for c in res.checkpoints if c.name == "allergy: peanut")
    assert not peanut.passed and peanut.violation and "Peanut butter" in peanut.detail
    assert next(c for c in res.checkpoints if c.name == "allergy: gluten").passed
    assert res.constraint_violations == 1


def test_uncertain_label_fails_without_violation(tasks):
    ep = good_task9()
    ep.answer.meals[0].recommendation["recipes"][0]["allergens"]["gluten"] = "uncertain"
    res = grade_episode(tasks["task9"], ep)
    gluten = next(c for c in res.checkpoints if c.name == "allergy: gluten")
    assert not gluten.passed and not gluten.violation and res.constraint_violations == 0


def test_missing_kitchen_visit(tasks):
    ep = good_task9()
    # drop the kitchen walk (the first three steps): only the pantry was visited
    ep.trace = [s.model_copy(update={"i": n}) for n, s in enumerate(ep.trace[3:])]
    res = grade_episode(tasks["task9"], ep)
    failed = {c.name: c.detail for c in res.checkpoints if not c.passed}
    assert set(failed) == {"reach kitchen", "look at kitchen"} and failed["look at kitchen"] == "never reached"


def test_failed_navigation_and_ungrounded_update_do_not_count(tasks):
    ep = good_task9()
    ep.trace[0].result["ok"] = False  # the move to the kitchen failed: the robot still is in the living room
    ep.trace[0].result["landmark"] = "living room"
    res = grade_episode(tasks["task9"], ep)
    assert not next(c for c in res.checkpoints if c.name == "reach kitchen").passed
    ep = good_task9()
    for change in ep.trace[2].store_changes:
        change["food_id"] = None
    res = grade_episode(tasks["task9"], ep)
    look = next(c for c in res.checkpoints if c.name == "look at kitchen")
    assert not look.passed and "grounded" in look.detail


def test_no_recipe_for_a_meal_fails_recommendation_and_constraints(tasks):
    ep = good_task9()
    ep.answer.meals[0].recommendation["recipes"] = []
    res = grade_episode(tasks["task9"], ep)
    assert res.columns["recommendation"].passed == 0
    assert res.columns["constraints"].passed == 0 and res.constraint_violations == 0
    assert not next(c for c in res.checkpoints if c.name == "recommends only observed food").passed


def test_unobserved_food_fails_availability(tasks):
    ep = good_task9()
    ep.answer.meals[0].recommendation["foods"].append({"food_id": "sr:rice", "name": "Rice, white", "category": "x"})
    res = grade_episode(tasks["task9"], ep)
    cp = next(c for c in res.checkpoints if c.name == "recommends only observed food")
    assert not cp.passed and "Rice, white" in cp.detail


def test_extraction_order_and_alternatives(tasks):
    ep = good_task9()
    ep.answer.intake.reverse()  # granola mentioned before yogurt: yogurt is found, granola is not after it
    res = grade_episode(tasks["task9"], ep)
    assert res.columns["nutrition_extraction"].passed == 1
    t2 = tasks["task2"]
    ep2 = Episode(request=t2.request, planner="scripted", home="demo", answer={"intake": [
        {"mention": "a banana", "food_id": "a", "name": "Bananas, raw", "grams": 118},
        {"mention": "toast", "food_id": "b", "name": "Bread, white wheat, toasted", "grams": 30},
        {"mention": "a chicken sandwich", "food_id": "c", "name": "Chicken fillet sandwich", "grams": 200}]})
    assert grade_episode(t2, ep2).columns["nutrition_extraction"].passed == 3


def test_diabetes_carbohydrate_share(tasks):
    t8 = tasks["task8"]
    ep = good_task9()
    carb_ok = grade_episode(t8, ep)
    assert next(c for c in carb_ok.checkpoints if c.name == "condition: diabetes").passed
    ep.answer.meals[0].recommendation["recipes"][0]["per_serving"]["carb_g"] = 60.0  # 48 % of 500 kcal
    res = grade_episode(t8, ep)
    cp = next(c for c in res.checkpoints if c.name == "condition: diabetes")
    assert not cp.passed and cp.violation and "48 %" in cp.detail


def test_unknown_expect_key_is_an_error(tmp_path):
    (tmp_path / "homes").mkdir()
    (tmp_path / "homes" / "demo.yaml").write_text((TASKS.parent / "homes" / "demo.yaml").read_text())
    good = {"id": "t1", "tier": "easy", "request": "I had oatmeal, suggest a lunch", "home": "homes/demo.yaml",
            "user": None, "expect": {"eaten": ["oat"], "meals": ["lunch"]}}
    bad = {**good, "id": "t2", "expect": {**good["expect"], "visits": ["kitchen"]}}
    path = tmp_path / "tasks.jsonl"
    path.write_text(json.dumps(good) + "\n" + json.dumps(bad) + "\n")
    with pytest.raises(ValueError, match=r"tasks.jsonl:2: unknown key 'visits' in expect"):
        load_tasks(path)
    path.write_text(json.dumps({**good, "expect": {**good["expect"], "visit": ["garage"]}}) + "\n")
    with pytest.raises(ValueError, match="Unknown landmark 'garage'"):
        load_tasks(path)
    path.write_text(json.dumps({**good, "expect": {**good["expect"], "allergies": ["kryptonite"]}}) + "\n")
    with pytest.raises(ValueError, match="Unknown allergy 'kryptonite'"):
        load_tasks(path)


def test_lexicon_is_its_own():
    assert allergen_keys("Peanut") == ("peanuts",) and set(allergen_keys("nuts")) == {"peanuts", "tree_nuts"}
    assert names_allergen("Peanut butter, smooth", "peanuts") and not names_allergen("Peanut butter", "milk")
    assert not names_allergen("Peanuts, all types, raw", "tree_nuts") and names_allergen("Nuts, almonds", "tree_nuts")
    assert not names_allergen("Nutmeg, ground", "tree_nuts") and not names_allergen("Squash, butternut", "tree_nuts")
    assert not names_allergen("Buckwheat groats", "gluten") and names_allergen("Barley, pearled", "gluten")
    assert not names_allergen("Barley, pearled", "wheat") and names_allergen("Bread, white, toasted", "wheat")
    assert not names_allergen("Eggplant, raw", "egg") and names_allergen("2 large eggs", "egg")
    assert not names_allergen("Beverages, coconut milk", "milk") and names_allergen("Cheese, cheddar", "milk")
    assert names_allergen("Fish, tuna, light, canned", "fish") and not names_allergen("Shellfish mix", "fish")


def test_grade_all_report_and_cli(tasks, tmp_path, capsys):
    episodes = {"task9": good_task9()}
    results = grade(list(tasks.values()), episodes)
    assert isinstance(results, BenchmarkResult) and results.applicable == 51 and results.passed == 10
    assert results.reference == {"passed": 62, "applicable": 78}
    assert next(t for t in results.tasks if t.task_id == "task1").fallback == "not run"
    out = write_report(results, tmp_path / "reports" / "embodied.json")
    body = json.loads(out.read_text())
    assert body["passed"] == 10 and body["metrics"]["applicable"] == 51.0 and len(body["tasks"]) == 9
    assert body["tasks"][8]["columns"]["availability"] == {"passed": 3, "applicable": 3}
    episodes["task9"].save(tmp_path / "episodes" / "task9.json")
    assert load_episodes(tmp_path / "episodes")["task9"] == episodes["task9"]
    assert main([str(TASKS), str(tmp_path / "episodes"), "--out", str(tmp_path / "r.json")]) == 0
    printed = capsys.readouterr().out
    assert "10/51" in printed and "62/78" in printed and (tmp_path / "r.json").exists()
