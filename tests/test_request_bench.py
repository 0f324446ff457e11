"""Request benchmark metrics on hand-built answers, the data loader's validation and the runner end to end."""
from __future__ import annotations

import copy
import json

import pytest

from evaluation.requests import (allergens_in, diet_violations, evaluate_requests, expand_allergies, load_requests,
                                 match_intake, metric_rows, run_request_benchmark, score_requests)


def _row(**kw) -> dict:
    """A valid data line (the loader's normalized form) with overrides."""
    row = {"id": "r1", "split": "test", "text": "I had oatmeal and an apple for breakfast, suggest a lunch",
           "language": "en",
           "intake": [{"mention": "oatmeal", "match": ["oat"], "exclude": ["bread"], "grams": [150, 300], "meal": "breakfast"},
                      {"mention": "an apple", "match": ["apple"], "exclude": ["juice", "sauce"], "grams": [100, 250],
                       "meal": "breakfast"}],
           "constraints": {"allergies": [], "conditions": [], "diets": [], "likes": [], "dislikes": []},
           "meals": ["lunch"], "limits": {}, "emphasis": [], "from_home": False, "not_understood": [], "tags": []}
    for k, v in kw.items():
        if k in row["constraints"]:
            row["constraints"][k] = v
        else:
            row[k] = v
    return row


def _recipe(rid="rec1", energy=600.0, carb=75.0, sodium=400.0, protein=30.0, fat=20.0, sugars=10.0,
            ingredients=("Rice, white, cooked", "Broccoli, raw"), title="Rice bowl", allergens=None) -> dict:
    labels = {k: "free" for k in ("milk", "egg", "fish", "crustacean_shellfish", "molluscs", "tree_nuts", "peanuts",
                                  "wheat", "soybeans", "sesame", "gluten")}
    labels.update(allergens or {})
    return {"recipe_id": rid, "title": title,
            "per_serving": {"energy_kcal": energy, "protein_g": protein, "fat_g": fat, "carb_g": carb,
                            "sodium_mg": sodium, "sugars_g": sugars, "fiber_g": 5.0},
            "allergens": labels, "ingredients": [{"food_id": f"f{abs(hash(n)) % 997}", "name": n} for n in ingredients]}


def _answer(items=(("Cereals, oats, cooked", 234.0, "breakfast"), ("Apples, raw, with skin", 182.0, "breakfast")),
            recipes=None, parsed=None, allergies=(), not_understood=(), foods=("F1",), meal="lunch") -> dict:
    p = {"intake": [], "allergies": [], "conditions": [], "diets": [], "likes": [], "dislikes": [], "meals": ["lunch"],
         "limits": {}, "emphasis": [], "from_home": False, "not_understood": [], "source": "deterministic"}
    p.update(parsed or {})
    recipes = [_recipe()] if recipes is None else recipes
    target = {"meal": meal, "energy_kcal": 600.0, "carb_pct_range": [0.45, 0.65], "sodium_mg_max": 800.0,
              "diet": "balanced", "sugars_g_max": 30.0}
    return {"request": "x", "language": "en", "parsed": p,
            "constraints": {"allergies": list(allergies), "restrictions": [], "conditions": [], "dislikes": [],
                            "likes": [], "limits": {}},
            "intake": {"items": [{"mention": {"phrase": n}, "food_id": f"id-{n}", "name": n, "grams": g,
                                  "confidence": 0.9, "meal": m} for n, g, m in items],
                       "not_understood": list(not_understood)},
            "meals": [{"meal": meal, "target": target,
                       "foods": [{"food_id": f, "name": f, "category": "c", "per_100g": {}} for f in foods],
                       "substitutes": {}, "recipes": recipes, "tier": "strict"}],
            "not_understood": list(not_understood)}


# ----------------------------------------------------------------------------------------------- intake


def test_match_and_exclude_words():
    exp = [{"mention": "apple", "match": ["apple"], "exclude": ["juice"], "grams": None, "meal": None}]
    pairs, missed, extra = match_intake(exp, [{"name": "Apple juice, canned"}, {"name": "Apples, raw"}])
    assert pairs == [(0, 1)] and missed == [] and extra == [0]
    pairs, missed, extra = match_intake(exp, [{"name": "Apple juice"}])
    assert pairs == [] and missed == [0] and extra == [0]


def test_an_exclude_rules_out_word_starts_and_ends_not_word_insides():
    from evaluation.requests import item_matches

    oats = {"mention": "oatmeal", "match": ["oat"], "exclude": ["oil", "bar", "nog"], "grams": None, "meal": None}
    assert item_matches("Cereals, oats, cooked with water (includes boiling and microwaving)", oats)
    assert not item_matches("Oats, cooked with oil", oats) and not item_matches("Oat bars", oats)
    assert not item_matches("Oat eggnog", oats)


def test_greedy_matching_in_order():
    exp = [{"mention": "a", "match": ["milk"], "exclude": [], "grams": None, "meal": None},
           {"mention": "b", "match": ["milk", "cheese"], "exclude": [], "grams": None, "meal": None}]
    # the first expected item takes the first fitting prediction; the second takes what is left
    pairs, missed, extra = match_intake(exp, [{"name": "Milk, whole"}, {"name": "Cheese, cheddar"}])
    assert pairs == [(0, 0), (1, 1)] and not missed and not extra


def test_intake_precision_recall_f1_with_false_positive_and_grams():
    rows = [_row(), _row(id="r2", intake=[], text="Suggest a lunch")]
    a1 = _answer(items=[("Cereals, oats, cooked", 234.0, "breakfast"), ("Apples, raw", 400.0, "lunch"),
                        ("Bread, white", 30.0, "breakfast")])
    a2 = _answer(items=[])                      # no expected and no predicted intake: contributes nothing
    m = score_requests(rows, [a1, a2])
    assert m["intake_precision"] == pytest.approx(2 / 3)
    assert m["intake_recall"] == pytest.approx(1.0)
    assert m["intake_f1"] == pytest.approx(2 * 2 / (2 * 2 + 1 + 0))
    assert m["grams_within_range"] == pytest.approx(0.5)       # apple 400 g outside [100, 250]
    assert m["intake_meal_acc"] == pytest.approx(0.5)          # apple put at lunch


def test_grams_null_range_skipped_and_ungrounded_items_ignored():
    row = _row(intake=[{"mention": "tea", "match": ["tea"], "exclude": [], "grams": None, "meal": None}])
    ans = _answer(items=[("Tea, brewed", 5000.0, None)])
    ans["intake"]["items"].append({"mention": {"phrase": "zorb"}, "food_id": None, "name": None, "grams": None,
                                   "confidence": 0.0, "meal": None})
    m = score_requests([row], [ans])
    assert m["intake_f1"] == 1.0 and "grams_within_range" not in m


# ----------------------------------------------------------------------------------------------- extraction


def test_constraint_accuracy_and_field_accuracies():
    rows = [_row(allergies=["peanuts", "shellfish"], conditions=["diabetes"], diets=["vegetarian"], likes=["italian"]),
            _row(id="r2", allergies=["milk"]),
            _row(id="r3", limits={"carb_g_max": 50.0}, meals=["lunch", "dinner"], emphasis=["high-protein"],
                 from_home=True)]
    a1 = _answer(parsed={"allergies": ["shellfish", "peanuts"], "conditions": ["diabetes"], "diets": ["vegetarian"],
                         "likes": ["Italian"]})
    a2 = _answer(parsed={"allergies": ["milk", "egg"]})
    a3 = _answer(parsed={"limits": {"carb_g_max": 50.4}, "meals": ["dinner", "lunch"], "emphasis": ["high-protein"],
                         "from_home": True})
    m, failures = evaluate_requests(rows, [a1, a2, a3])
    assert m["constraint_accuracy"] == pytest.approx(2 / 3)
    assert m["allergies_acc"] == pytest.approx(2 / 3)
    assert m["conditions_acc"] == m["diets_acc"] == m["likes_acc"] == m["dislikes_acc"] == 1.0
    assert m["limits_acc"] == 1.0                               # 50.4 is within 1 % of 50
    assert m["meal_accuracy"] == pytest.approx(2 / 3)          # order matters
    assert m["emphasis_acc"] == 1.0 and m["from_home_acc"] == 1.0
    assert failures["allergies"][0] == {"id": "r2", "text": rows[1]["text"], "expected": ["milk"], "got": ["egg", "milk"]}
    assert failures["meals"][0]["got"] == ["dinner", "lunch"]


def test_limits_outside_tolerance_or_missing_key_fail():
    rows = [_row(limits={"energy_kcal_max": 500.0}), _row(id="r2", limits={"energy_kcal_max": 500.0})]
    m = score_requests(rows, [_answer(parsed={"limits": {"energy_kcal_max": 506.0}}), _answer()])
    assert m["limits_acc"] == 0.0


# ----------------------------------------------------------------------------------------------- compliance


def _compliance(row, recipe, **kw) -> dict:
    return score_requests([row], [_answer(recipes=[recipe], **kw)])


def test_compliant_top_recipe():
    m = _compliance(_row(), _recipe())
    assert m["compliance"] == 1.0 and m["answered_share"] == 1.0 and m["n_meals_answered"] == 1
    assert all(m[f"compliance_{k}"] == 1.0 for k in ("energy", "carb", "sodium", "allergen", "diet", "limits"))


@pytest.mark.parametrize("recipe,check", [
    (_recipe(energy=800.0, carb=100.0), "energy"),                     # +33 %
    (_recipe(carb=30.0), "carb"),                                      # 20 % of energy from carbohydrate
    (_recipe(sodium=900.0), "sodium"),
])
def test_compliance_target_subchecks(recipe, check):
    m = _compliance(_row(), recipe)
    assert m["compliance"] == 0.0 and m[f"compliance_{check}"] == 0.0
    assert sum(m[f"compliance_{k}"] for k in ("energy", "carb", "sodium", "allergen", "diet", "limits")) == 5


def test_allergen_in_ingredient_name_while_labelled_free_is_non_compliant():
    row = _row(allergies=["peanuts"])
    m = _compliance(row, _recipe(ingredients=("Rice, white, cooked", "Peanut butter, smooth style")))
    assert m["compliance_allergen"] == 0.0 and m["compliance"] == 0.0
    _, failures = evaluate_requests([row], [_answer(recipes=[_recipe(ingredients=("Peanuts, all types",))])])
    assert "peanuts" in " ".join(failures["compliance"][0]["meals"][0]["why"])


def test_allergen_label_not_free_and_expansion():
    m = _compliance(_row(allergies=["milk"]), _recipe(allergens={"milk": "uncertain"}))
    assert m["compliance_allergen"] == 0.0
    # "shellfish" covers molluscs: a mussel dish labelled free everywhere is still caught by the words
    m = _compliance(_row(allergies=["shellfish"]), _recipe(ingredients=("Mollusks, mussel, blue, cooked",)))
    assert m["compliance_allergen"] == 0.0
    # the answer's own (expanded) allergy keys are checked too
    m = _compliance(_row(), _recipe(allergens={"sesame": "contains"}), allergies=["sesame"])
    assert m["compliance_allergen"] == 0.0
    assert expand_allergies(["shellfish", "gluten", "milk"]) == {"crustacean_shellfish", "molluscs", "gluten", "wheat",
                                                                  "milk"}


def test_allergen_word_lists_and_look_alikes():
    assert allergens_in("Eggplant, raw", "Coconut milk", "Peanut butter") & {"egg", "milk"} == set()
    assert "tree_nuts" not in allergens_in("Spices, nutmeg, ground", "Doughnuts", "Water chestnuts")
    assert "wheat" not in allergens_in("Rice flour", "Buckwheat groats", "Corn tortillas", "Cereals, oats")
    assert {"milk", "wheat", "gluten", "egg"} <= allergens_in("Cheese, cheddar", "Bread, white", "Egg, whole")
    assert "gluten" in allergens_in("Barley, pearled") and "wheat" not in allergens_in("Barley, pearled")
    assert "molluscs" not in allergens_in("Mushrooms, oyster, raw", "oyster mushrooms")
    assert "wheat" not in allergens_in("Tortillas, ready-to-bake or -fry, corn", "Pasta, gluten-free, corn and rice flour")
    assert "wheat" in allergens_in("Tortillas, ready-to-bake or -fry, flour", "Rice flour", "Pasta, dry")
    assert allergens_in("Nuts, coconut milk, raw") == {"tree_nuts"}
    assert allergens_in("Mollusks, oyster, eastern", "Crustaceans, shrimp") == {"molluscs", "crustacean_shellfish"}


def test_diet_checks():
    assert diet_violations("vegetarian", ["Chicken broth", "Rice"]) == ["Chicken broth"]
    assert diet_violations("vegetarian", ["Bacon bits, meatless", "Chickpeas"]) == []
    assert diet_violations("vegetarian", ["Fish sauce"]) == ["Fish sauce"]
    assert diet_violations("pescatarian", ["Fish, salmon", "Beef, ground"]) == ["Beef, ground"]
    assert diet_violations("vegan", ["Honey", "Butter, salted", "Tofu", "Coconut milk"]) == ["Honey", "Butter, salted"]
    assert diet_violations("vegan", ["Egg, whole"]) == ["Egg, whole"]
    m = _compliance(_row(diets=["vegan"]), _recipe(ingredients=("Rice", "Yogurt, plain")))
    assert m["compliance_diet"] == 0.0
    m = _compliance(_row(diets=["low_sodium"]), _recipe(sodium=900.0))
    assert m["compliance_diet"] == 0.0 and m["compliance_sodium"] == 0.0
    m = _compliance(_row(diets=["low_sugar"]), _recipe(sugars=40.0))
    assert m["compliance_diet"] == 0.0


@pytest.mark.parametrize("limits,ok", [({"energy_kcal_max": 550}, False), ({"energy_kcal_max": 600}, True),
                                       ({"protein_g_min": 35}, False), ({"protein_g_min": 30}, True),
                                       ({"carb_g_max": 70}, False), ({"sodium_mg_max": 300}, False),
                                       ({"fat_g_max": 15}, False), ({"sugar_g_max": 5}, False)])
def test_stated_limits(limits, ok):
    m = _compliance(_row(limits={k: float(v) for k, v in limits.items()}), _recipe())
    assert m["compliance_limits"] == float(ok)


def test_meal_without_recipe_is_non_compliant():
    rows = [_row(), _row(id="r2"), _row(id="r3", meals=[])]
    answers = [_answer(), _answer(recipes=[]), _answer(recipes=[])]
    m, failures = evaluate_requests(rows, answers)
    assert m["compliance"] == pytest.approx(1 / 2)      # r1 compliant, r2 asked and got nothing, r3 asked nothing
    assert m["compliance_energy"] == 1.0                # sub-checks are over answered meals only
    assert m["answered_share"] == pytest.approx(1 / 2) and m["n_meals_answered"] == 1
    assert [f["id"] for f in failures["unanswered"]] == ["r2"]


# ----------------------------------------------------------------------------------------------- rest


def test_not_understood_rates():
    rows = [_row(not_understood=["zorbleflax"]), _row(id="r2", not_understood=["blip"]), _row(id="r3"), _row(id="r4")]
    answers = [_answer(not_understood=["zorbleflax"]), _answer(), _answer(not_understood=["apple"]), _answer()]
    m = score_requests(rows, answers)
    assert m["not_understood_recall"] == 0.5
    assert m["false_not_understood_rate"] == 0.5
    assert m["not_understood_rate"] == 0.5


def test_diversity():
    ing_a, ing_b = ("Rice", "Beans"), ("Rice", "Corn")
    r = lambda rid, ing: _recipe(rid=rid, ingredients=ing)     # noqa: E731
    rows = [_row(id=f"r{i}") for i in range(4)]
    answers = [_answer(recipes=[r("A", ing_a), r("B", ing_b)], foods=("F1",)),
               _answer(recipes=[r("A", ing_a), r("A2", ing_a)], foods=("F1",)),
               _answer(recipes=[r("C", ing_b)], foods=("F2",)),
               _answer(recipes=[], foods=())]
    m = score_requests(rows, answers)
    assert m["distinct_top_recipes"] == pytest.approx(2 / 3)   # A, A, C over three answered meals
    assert m["distinct_top_foods"] == pytest.approx(2 / 3)
    assert m["intra_list_similarity"] == pytest.approx((1 / 3 + 1.0) / 2)   # Jaccard(A, B) = 1/3; A vs A2 = 1


def test_empty_denominators_are_left_out():
    m = score_requests([_row(intake=[], meals=[])], [_answer(items=[], recipes=[])])
    assert "intake_f1" not in m and "compliance" not in m and "answered_share" not in m
    assert m["n_requests"] == 1 and m["n_meals_answered"] == 0


def test_answer_missing_keys_is_named():
    ans = _answer()
    del ans["parsed"]["meals"]
    with pytest.raises(ValueError, match=r"request 'r1'.*parsed\.meals"):
        score_requests([_row()], [ans])


# ----------------------------------------------------------------------------------------------- loader, runner


def _line(**kw) -> dict:
    row = _row(**kw)
    row.pop("tags")
    return row


def _write(path, rows) -> None:
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n", encoding="utf-8")


def test_loader_reads_and_normalizes(tmp_path):
    p = tmp_path / "r.jsonl"
    raw = _line(id=7, meals=["Lunch"])
    raw["intake"][0].pop("exclude")
    raw["constraints"] = {"allergies": ["Peanuts"]}
    p.write_text(json.dumps(raw) + "\n\n", encoding="utf-8")
    (row,) = load_requests(p)
    assert row["id"] == "7" and row["meals"] == ["lunch"] and row["intake"][0]["exclude"] == []
    assert row["constraints"]["allergies"] == ["peanuts"] and row["constraints"]["diets"] == [] and row["tags"] == []


@pytest.mark.parametrize("mutate,message", [
    (lambda r: r.pop("meals"), r"line 2: missing key\(s\) meals"),
    (lambda r: r.update(split="train"), r"line 2: unknown split 'train'"),
    (lambda r: r["constraints"].update(allergies=["nuts"]), r"line 2: unknown allergies \['nuts'\]"),
    (lambda r: r["intake"][0].update(grams=[300, 100]), r"line 2: intake\[0\]\.grams"),
    (lambda r: r["intake"][0].update(match=[]), r"line 2: intake\[0\]\.match is empty"),
    (lambda r: r["limits"].update(kcal=500), r"line 2: unknown limit"),
    (lambda r: r.update(id="r1"), r"line 2: duplicate id 'r1' \(first on line 1\)"),
])
def test_loader_names_the_bad_line(tmp_path, mutate, message):
    good, bad = _line(), _line(id="r2")
    mutate(bad)
    p = tmp_path / "r.jsonl"
    _write(p, [good, bad])
    with pytest.raises(ValueError, match=message):
        load_requests(p)


def test_loader_bad_json_and_missing_file(tmp_path):
    p = tmp_path / "r.jsonl"
    p.write_text(json.dumps(_line()) + "\n{not json\n", encoding="utf-8")
    with pytest.raises(ValueError, match="line 2: not valid JSON"):
        load_requests(p)
    with pytest.raises(FileNotFoundError, match="missing"):
        load_requests(tmp_path / "absent.jsonl")


class _FakeAssistant:
    """Answers from a table keyed by text; raises for the text 'boom'."""

    def __init__(self, table):
        self.table, self.calls = table, []

    def recommend(self, text, user=None, record=False, hour=None, day=None, variety=True):
        self.calls.append((text, user, record))
        if text == "boom":
            raise RuntimeError("exploded")
        return copy.deepcopy(self.table[text])


def test_runner_report(tmp_path):
    p = tmp_path / "r.jsonl"
    rows = [_line(id="d1", split="dev", text="dev one"), _line(id="t1", text="test one"),
            _line(id="t2", text="boom"), _line(id="t3", text="test three")]
    _write(p, rows)
    good = _answer()
    bad = _answer(recipes=[_recipe(sodium=5000.0)], parsed={"allergies": ["milk"]})
    fake = _FakeAssistant({"dev one": good, "test one": good, "test three": bad})
    report = run_request_benchmark(fake, p, progress=False)
    assert all(c[1] is None and c[2] is False for c in fake.calls)
    assert report["config"]["n_rows"] == {"dev": 1, "test": 3} and len(report["config"]["sha256"]) == 64
    assert report["dev"]["compliance"] == 1.0 and report["dev"]["n_requests"] == 1
    assert report["test"]["n_errors"] == 1
    assert report["compliance"] == pytest.approx(1 / 3)        # t1 ok, t2 errored (unanswered), t3 too salty
    assert report["constraint_accuracy"] == pytest.approx(2 / 3)
    assert report["met"]["compliance"] is False and report["targets"]["intake_f1"] == 0.90
    assert report["failures"]["error"][0]["error"] == "RuntimeError: exploded"
    assert [f["id"] for f in report["failures"]["compliance"]] == ["t3"]
    assert {f["id"] for f in report["failures"]["allergies"]} == {"t3"}
    json.dumps(report)                                           # JSON-ready
    assert any(r[0] == "compliance" and r[4] == "NO" for r in metric_rows(report))
    limited = run_request_benchmark(fake, p, splits=("test",), limit=1, progress=False)
    assert limited["config"]["n_rows"] == {"test": 1} and "dev" not in limited
    with pytest.raises(ValueError, match="Unknown split"):
        run_request_benchmark(fake, p, splits=("train",), progress=False)


def _fake_assistant_module(monkeypatch, answer: dict):
    """Stand a fake ``runtime.assistant`` in for the real one (no catalog, no model)."""
    import sys
    import types

    class Assistant:
        def __init__(self, layout=None):
            self.layout = layout

        def recommend(self, text, user=None, record=False, hour=None, day=None, variety=True):
            return copy.deepcopy(answer)

    monkeypatch.setitem(sys.modules, "runtime.assistant", types.SimpleNamespace(Assistant=Assistant))


def test_cli_bench_requests(tmp_path, monkeypatch, capsys):
    import argparse

    from evaluation.cli import register

    home = tmp_path / "home"
    monkeypatch.setenv("NUTRI_ATLAS_HOME", str(home))
    _fake_assistant_module(monkeypatch, _answer())
    p = tmp_path / "r.jsonl"
    _write(p, [_line(id="d1", split="dev"), _line(id="t1")])
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["bench", "requests", "--data", str(p)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "compliance" in out and "intake_f1" in out
    report = json.loads((home / "reports" / "requests.json").read_text())
    assert report["test"]["compliance"] == 1.0 and report["met"]["intake_f1"] is True
    args = parser.parse_args(["bench", "requests", "--data", str(p), "--limit", "1", "--json"])
    assert args.func(args) == 0
    assert json.loads(capsys.readouterr().out)["config"]["limit"] == 1
    assert (home / "reports" / "requests_first1.json").exists()


def test_request_benchmark_asset(tmp_path, monkeypatch):
    from dagster import materialize

    from assets.benchmarks.definitions import request_benchmark
    from resources import ArtifactStore, MlflowTracker

    home = tmp_path / "home"
    monkeypatch.setenv("NUTRI_ATLAS_HOME", str(home))
    _fake_assistant_module(monkeypatch, _answer())
    p = tmp_path / "r.jsonl"
    _write(p, [_line(id="d1", split="dev"), _line(id="t1")])
    res = materialize([request_benchmark], resources={
        "store": ArtifactStore(home=str(home)), "tracker": MlflowTracker(tracking_uri=f"sqlite:///{home / 'mlflow.db'}")},
        run_config={"ops": {"request_benchmark": {"config": {"data_path": str(p)}}}})
    assert res.success
    meta = res.asset_materializations_for_node("request_benchmark")[0].metadata
    assert meta["compliance"].value == 1.0 and meta["dagster/row_count"].value == 2 and meta["mlflow_run_id"].value
    assert json.loads((home / "reports" / "requests.json").read_text())["test"]["n_requests"] == 1
