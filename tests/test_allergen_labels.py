"""Allergen labels from several signals, the independent audit, its blocking check and the patient-study gate.

Each case of the re-scan that found ``free`` labels on recipes naming the allergen is a test here, so that a
regression brings back a named failure rather than a share.
"""
from __future__ import annotations

import ast
import json
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from assets.recipes.allergens import SAFE_FOOD_WORDS, STOP_WORDS, recipe_allergens, text_allergens
from evaluation import allergen_audit as audit
from evaluation.patients import RecipeAudit, check_answer
from runtime.allergens import ALLERGENS, food_allergen_status, line_allergens, normalize_allergies

FOODS = [("Vegetarian fillets", "Legumes and Legume Products"), ("Chicken, broilers or fryers, breast, raw",
         "Poultry Products"), ("Fish, grouper, mixed species, raw", "Finfish and Shellfish Products"),
         ("Bananas, raw", "Fruits and Fruit Juices"),
         ("Rice, white, long-grain, regular, raw", "Cereal Grains and Pasta"),
         ("Milk, fat free (skim)", "Milk, nonfat"), ("Salt, table", "Spices and Herbs")]


class _Catalog:
    names = [n for n, _ in FOODS]
    categories = [c for _, c in FOODS]


def _labels(rows: list[dict], recipes: pd.DataFrame | None = None) -> pd.DataFrame:
    lines = pd.DataFrame([{"recipe_id": "r", "position": i, "food_category": "", **r} for i, r in enumerate(rows)])
    return recipe_allergens(lines, _Catalog(), recipes).set_index("recipe_id").loc["r"]


def _food(raw, name, category, grounded=True):
    return {"raw": raw, "kind": "food", "food_name": name, "food_category": category, "grounded": grounded}


# ------------------------------------------------------------------------------ the re-scan's cases


def test_garnish_and_serving_lines_are_read():
    lab = _labels([_food("1 banana", "Bananas, raw", "Fruits and Fruit Juices"),
                   {"raw": "Garnish: chopped honey-roasted peanuts", "kind": "non_food", "food_name": None,
                    "grounded": False},
                   {"raw": "Garnish: toasted pine nuts", "kind": "non_food", "food_name": None, "grounded": False}])
    assert lab["peanuts"] == "contains" and lab["tree_nuts"] == "contains"
    heading = _labels([{"raw": "For the almond crust:", "kind": "heading", "food_name": None, "grounded": False}])
    assert heading["tree_nuts"] == "contains"


@pytest.mark.parametrize("raw,name,category,allergen", [
    ("4 (6 ounce) grouper fillets", "Vegetarian fillets", "Legumes and Legume Products", "fish"),
    ("1 pound yellow perch fillets", "Perch, coated, fried, no added fat", "Fish", "fish"),
    ("1 1/2 cups pearled farro", "Farro, pearled, dry, raw", "Cereal Grains and Pasta", "wheat"),
    ("2 cups textured vegetable protein", "Textured vegetable protein, dry", "Soy and meat-alternative products",
     "soybeans"),
    ("2 tablespoons furikake (Japanese nori seasoning)", "Kamikaze", "Liquor and cocktails", "sesame"),
    ("1 12-ounce package frozen spinach soufflé, thawed", "Spinach souffle", "Vegetable dishes", "egg"),
    ("1 (9 ounce) box frozen creamed spinach, thawed", "Spinach, creamed", "Spinach", "milk"),
    ("1 cup skim milk (or plain soymilk)", "Milk, fat free (skim)", "Milk, nonfat", "soybeans"),
    ("24 littleneck clams, scrubbed", "Chicken, broilers or fryers, breast, raw", "Poultry Products", "molluscs"),
])
def test_named_allergen_is_never_free_whatever_the_grounding(raw, name, category, allergen):
    assert _labels([_food(raw, name, category)])[allergen] == "contains"


def test_a_wrong_grounding_cannot_make_a_line_free():
    # "wolffish" is a word the knowledge base's foods never use: the chicken grounding explains only "fillets"
    lab = _labels([_food("4 wolffish fillets", "Chicken, broilers or fryers, breast, raw", "Poultry Products")])
    assert all(lab[a] != "free" for a in ALLERGENS)
    # "grouper" is a fish word of the knowledge base: fish is not free even with a fish lexicon blind to it
    vocab = _labels([_food("4 grouper steaks", "Bananas, raw", "Fruits and Fruit Juices")])
    assert vocab["fish"] != "free"
    # the grounded food's category alone makes its group uncertain when its name does not say which member it is
    assert food_allergen_status("Vegetarian fillets", "Legumes and Legume Products")["soybeans"] != "free"
    assert food_allergen_status("Fish, sole, raw", "Finfish and Shellfish Products")["fish"] == "contains"
    unnamed = food_allergen_status("Gefilte balls", "Finfish and Shellfish Products")
    assert {unnamed[a] for a in ("fish", "crustacean_shellfish", "molluscs")} == {"uncertain"}
    plain = _labels([_food("2 bananas", "Bananas, raw", "Fruits and Fruit Juices")])
    assert (plain == "free").all()                                  # the rules still let a plain food be free


def test_title_and_directions_are_a_signal():
    recipes = pd.DataFrame([{"recipe_id": "r", "title": "Red Onion and Caviar Quesadillas",
                             "directions": "Fold the tortillas. Garnish with: 2 tablespoons caviar"}])
    lab = _labels([_food("2 bananas", "Bananas, raw", "Fruits and Fruit Juices")], recipes)
    assert lab["fish"] == "uncertain" and lab["milk"] == "free"
    assert text_allergens("Dairy-Free Sorbet", "Roll out the dough; shape into balls the size of a walnut.") == set()
    assert {"wheat", "egg", "milk"} <= text_allergens("Dairy-Free Brownies", "")    # brownies: a composite


def test_shellfish_covers_molluscs_in_labels_and_audit():
    assert normalize_allergies(["shellfish"]) == {"crustacean_shellfish", "molluscs"}
    assert "molluscs" in ALLERGENS and "molluscs" in audit.AUDIT_ALLERGENS
    assert "molluscs" in line_allergens("1 pound mussels") and "molluscs" in audit.scan_text("1 pound mussels")
    assert "molluscs" not in line_allergens("8 ounces oyster mushrooms")


def test_stop_and_safe_words_name_no_allergen_by_either_lexicon():
    for w in STOP_WORDS | SAFE_FOOD_WORDS:
        assert not line_allergens(w), w
        assert not audit.scan_text(w), w


# ------------------------------------------------------------------------------ the independent audit


def test_audit_shares_no_code_with_the_labeller():
    tree = ast.parse(Path(audit.__file__).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)} | \
        {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not {m for m in imported if m and m.split(".")[0] in ("runtime", "assets")}


@pytest.mark.parametrize("text,found", [
    ("1 cup chopped nuts", {"tree_nuts", "peanuts"}), ("1/2 cup pine nuts", {"tree_nuts"}),
    ("1 cup coconut milk", {"tree_nuts"}), ("1 tsp nutmeg", set()), ("1 eggplant", set()),
    ("2 cups all-purpose flour", {"wheat", "gluten"}), ("1 cup rice flour", set()), ("1 can ginger ale", set()),
    ("1 tablespoon Worcestershire sauce", {"fish"}), ("1/3 cup coconut aminos (soy-free)", {"tree_nuts"}),
    ("1 cup non-dairy creamer", {"milk"}), ("4 ounces oyster mushrooms", set()),
])
def test_audit_lexicon(text, found):
    assert set(audit.scan_text(text)) == found


def _db(path: Path, label: str, raw: str, tags: str = "", title: str = "T") -> Path:
    with duckdb.connect(str(path)) as con:
        con.execute("create table recipe_allergens as select 'r1' recipe_id, " +
                    ", ".join(f"'{label if a == 'peanuts' else 'free'}' {a}" for a in ALLERGENS))
        con.execute("create table recipe_ingredient_lines as select 'r1' recipe_id, 0 position, ? raw", [raw])
        con.execute("create table recipes as select 'r1' recipe_id, 'www.epicurious.com' source, ? site_tags, "
                    "? title, 'Mix.' directions", [tags, title])
    return path


def test_contradictions_block_and_the_allowlist_is_explicit(tmp_path):
    from assets.recipes.checks import allergen_audit_check

    bad = _db(tmp_path / "bad.duckdb", "free", "Garnish: chopped peanuts")
    passed, meta = allergen_audit_check(bad)
    assert not passed and meta["contradictions"] == 1 and "peanuts" in meta["contradictions_table"]
    tagged = _db(tmp_path / "tag.duckdb", "free", "2 bananas", tags="Peanut|Dessert")
    assert not allergen_audit_check(tagged)[0]
    good = _db(tmp_path / "good.duckdb", "contains", "Garnish: chopped peanuts")
    assert allergen_audit_check(good)[0]
    labels, lines, recipes = audit.load_recipe_db(tagged)
    entry = {"recipe_id": "r1", "allergen": "peanuts", "evidence": "epicurious_tag:peanut",
             "reason": "test", "reviewed": "test"}
    allowed = audit.audit_labels(labels, lines, recipes, {("r1", "peanuts"): entry}, [])
    assert not allowed.contradictions and len(allowed.allowed) == 1
    (tmp_path / "allow.jsonl").write_text(json.dumps({"recipe_id": "r1", "allergen": "peanuts"}) + "\n")
    with pytest.raises(ValueError, match="lacks"):
        audit.load_allowlist(tmp_path / "allow.jsonl")


def test_committed_allowlist_and_sample_are_well_formed():
    allow = audit.load_allowlist()
    assert allow and all(e["reason"] and e["reviewed"] for e in allow.values())
    sample = audit.load_sample()
    assert len(sample) == audit.SAMPLE_SIZE and len({e["recipe_id"] for e in sample}) == audit.SAMPLE_SIZE
    for e in sample:
        assert set(e["contains"]) <= set(audit.AUDIT_ALLERGENS) and not set(e["contains"]) & set(e["uncertain"])
        assert "wheat" not in e["contains"] or "gluten" in e["contains"]
    assert audit.draw_sample([e["recipe_id"] for e in sample], n=5) == audit.draw_sample(
        [e["recipe_id"] for e in sample], n=5)


def test_sample_metrics_count_uncertain_truth_as_not_free():
    lab = pd.DataFrame({a: ["free", "free"] for a in audit.AUDIT_ALLERGENS}, index=["a", "b"])
    lab.loc["b", "milk"] = "uncertain"
    sample = [{"recipe_id": "a", "contains": [], "uncertain": ["milk"]}, {"recipe_id": "b", "contains": ["milk"]}]
    m = audit.sample_metrics(lab, sample, list(audit.AUDIT_ALLERGENS))
    assert m["milk.sample_free_precision"] == 0.0 and m["milk.sample_free_leaks"] == 1.0
    assert m["egg.sample_free_precision"] == 1.0 and m["egg.sample_free_recall"] == 1.0
    assert [x["recipe_id"] for x in audit.sample_leaks(lab, sample)] == ["a"]


# ------------------------------------------------------------------------------ the patient-study gate


@pytest.fixture()
def recipe_con(tmp_path):
    path = tmp_path / "recipes.duckdb"
    with duckdb.connect(str(path)) as con:
        con.execute("create table recipe_ingredient_lines as select * from (values ('ok', 0, '2 bananas'), "
                    "('nutty', 0, '2 bananas'), ('nutty', 1, 'Garnish: crushed peanuts')) t(recipe_id, position, raw)")
        con.execute("create table recipes as select * from (values ('ok', 'Banana Bowl', 'Slice.'), "
                    "('nutty', 'Banana Bowl', 'Slice.')) t(recipe_id, title, directions)")
    con = duckdb.connect(str(path), read_only=True)
    yield con
    con.close()


def _row(allergy="Peanuts"):
    return {"Patient_ID": "P1", "Preferred_Cuisine": "Mexican", "Disease_Type": "None", "Dietary_Restrictions": "None",
            "Allergies": allergy, "Diet_Recommendation": "Balanced", "Age": 40, "Gender": "Female", "Weight_kg": 60,
            "Height_cm": 165, "Physical_Activity_Level": "Moderate", "Daily_Caloric_Intake": 2000}


def _recipe(rid, label="free"):
    return {"recipe_id": rid, "title": "Banana Bowl", "allergens": {a: label for a in ALLERGENS},
            "per_serving": {"energy_kcal": 500, "carb_g": 60, "sodium_mg": 300}}


def test_patient_with_no_recipe_fails_apart_from_leaks(recipe_con):
    out = check_answer(_row(), {"recipes": [], "foods": [], "substitutes": {"items": []}, "tier": "strict"},
                       RecipeAudit(recipe_con))
    assert out["no_recipe"] and not out["leak"] and not out["allergen_free"]
    ok = check_answer(_row(), {"recipes": [_recipe("ok")], "foods": [], "tier": "strict"}, RecipeAudit(recipe_con))
    assert ok["allergen_free"] and not ok["no_recipe"]


def test_patient_gate_rescans_recipes_and_checks_foods_and_substitutes(recipe_con):
    audit_ = RecipeAudit(recipe_con)
    leak = check_answer(_row(), {"recipes": [_recipe("nutty")], "foods": [], "tier": "strict"}, audit_)
    assert leak["leak"] and leak["allergen_misses"][0]["kind"] == "recipe" and leak["allergen_misses"][0]["audit"]
    food = {"food_id": "sr:1", "name": "Peanuts, all types, raw", "category": "Legumes and Legume Products"}
    sub = {"food_id": "sr:2", "name": "Bananas, raw", "category": "Fruits and Fruit Juices"}
    ans = {"recipes": [_recipe("ok")], "foods": [food], "substitutes": {"items": [sub]}, "tier": "strict"}
    out = check_answer(_row(), ans, audit_, food_codes=lambda f: {"peanuts": "uncertain" if f == "sr:2" else "free"})
    assert {m["kind"] for m in out["allergen_misses"]} == {"food", "substitute"} and not out["allergen_free"]
