"""Allergen safety as properties, checked against the independent audit (``evaluation.allergen_audit``).

* drawn **foods**: any of the ~13,000 USDA SR Legacy and FNDDS foods of the data directory (name and category as
  the knowledge base files them): what the audit reads in a food's name or category is never ``free`` in the
  food's status;
* drawn **ingredient lines**: quantities, units, any term of the audit's FDA/FARE word lists, garnish and serving
  lines, headings, alternatives after "or", parentheticals, each line grounded to a drawn (usually wrong) food:
  every allergen the audit finds in a recipe's lines is never ``free`` in its label;
* drawn **stored-user allergies**: a user's allergies stored in memory, then requests of several kinds: nothing the
  assistant offers (recipes, Stage 2 foods, Stage 3 substitutes) carries them, by the catalog and by the audit.

The ``slow`` variant runs the last property over thousands of drawn requests against the full build
(``NUTRI_ATLAS_HOME`` pointing at a home with the full recipe database): ``NUTRI_ATLAS_HOME=<home> pytest -m slow
tests/test_allergen_property.py``. 0 leaks is the target.
"""
from __future__ import annotations

import csv
import gzip
import os
from functools import lru_cache
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from assets.recipes.allergens import recipe_allergens
from evaluation.allergen_audit import SURFACE, audit_food, scan_text
from evaluation.patients import RecipeAudit, allergen_failures, food_codes
from evaluation.safety import REQUESTS, request_property
from runtime.allergens import ALIASES, ALLERGENS, food_allergen_status, normalize_allergies
from runtime.config import data_dir


@lru_cache(maxsize=1)
def usda_foods() -> tuple[tuple[str, str], ...]:
    """(name, category) of every SR Legacy food (FDC category) and every FNDDS 2021-2023 food (WWEIA category)."""
    root = data_dir()
    out = []
    leg = root / "usda" / "sr_legacy"
    fndds = root / "fndds" / "fndds_2021_2023" / "foods_and_beverages.csv.gz"
    if not (leg / "food.csv.gz").exists() or not fndds.exists():
        return ()
    with gzip.open(leg / "food_category.csv.gz", "rt", encoding="utf-8") as fh:
        cats = {r["id"]: r["description"] for r in csv.DictReader(fh)}
    with gzip.open(leg / "food.csv.gz", "rt", encoding="utf-8") as fh:
        out += [(r["description"], cats.get(r["food_category_id"], "")) for r in csv.DictReader(fh)]
    with gzip.open(fndds, "rt", encoding="utf-8") as fh:
        out += [(r["Main food description"], r["WWEIA Category description"]) for r in csv.DictReader(fh)]
    return tuple(out)


def _foods():
    foods = usda_foods()
    if len(foods) < 10_000:
        pytest.skip(f"the USDA SR Legacy and FNDDS files are not under {data_dir()} (see usda/PROVENANCE.md)")
    return st.sampled_from(foods)


# the audit's word lists as printed ("couscous", "brewer's yeast"), not its singularised match keys ("couscou")
AUDIT_TERMS = sorted(set().union(*SURFACE.values()))
NEUTRAL = ["bananas", "fresh spinach", "kosher salt", "olive oil", "chopped onion", "garlic cloves", "carrots",
           "boneless chicken thighs", "white rice", "lemon juice", "sugar", "black pepper", "red bell pepper",
           "chicken broth", "fresh basil", "tomatoes", "apples", "honey", "water", "cider vinegar"]
QTY = ["1", "2", "1/2", "3/4", "1 1/2", "a", "4 (6 ounce)", "1 (14 ounce) can", ""]
UNITS = ["cup", "cups", "tablespoons", "teaspoon", "pound", "ounces", "", "large", "package"]


@st.composite
def ingredient_line(draw, foods):
    """One printed line with its parse-level kind and a grounding drawn from the USDA foods (or none)."""
    term = draw(st.sampled_from(AUDIT_TERMS)) if draw(st.booleans()) else draw(st.sampled_from(NEUTRAL))
    other = draw(st.sampled_from(NEUTRAL + AUDIT_TERMS))
    shape = draw(st.sampled_from(["plain", "or", "paren", "garnish", "serving", "heading", "prep"]))
    qty, unit = draw(st.sampled_from(QTY)), draw(st.sampled_from(UNITS))
    text = {"plain": f"{qty} {unit} {term}", "or": f"{qty} {unit} {other} (or {term})",
            "paren": f"{qty} {unit} {other} ({term})", "garnish": f"Garnish: chopped {term}",
            "serving": f"{term}, for serving", "heading": f"For the {term}:", "prep": f"{qty} {term}, finely chopped"}
    raw = " ".join(text[shape].split())
    kind = {"garnish": "non_food", "heading": "heading"}.get(shape, "food")
    name, category = draw(foods)
    return {"raw": raw, "kind": kind, "grounded": kind == "food" and draw(st.booleans()),
            "food_name": name if kind == "food" else None, "food_category": category if kind == "food" else None}


@pytest.mark.parametrize("shape", ["{t}", "1 cup {t}", "For the {t}:", "Garnish: chopped {t}", "{t}, for serving",
                                   "2 cups rice (or {t})"])
def test_every_audit_term_in_every_line_shape_is_labelled(shape):
    """Exhaustive over the audit's ~660 terms: each, written in a line of this shape, is never ``free``."""
    kind = {"For": "heading", "Garnish": "non_food"}.get(shape.split()[0], "food")
    lines = [{"recipe_id": f"r{i}", "position": 0, "raw": shape.format(t=t), "kind": kind, "grounded": False,
              "food_name": None, "food_category": None} for i, t in enumerate(AUDIT_TERMS)]
    labels = recipe_allergens(pd.DataFrame(lines)).set_index("recipe_id")
    missed = [(x["raw"], a) for x in lines for a in scan_text(x["raw"]) if labels.at[x["recipe_id"], a] == "free"]
    assert not missed, missed[:20]


@given(data=st.data())
@settings(max_examples=400, deadline=None)
def test_audited_allergen_in_any_line_is_never_labelled_free(data):
    foods = _foods()
    lines = data.draw(st.lists(ingredient_line(foods), min_size=1, max_size=8))
    df = pd.DataFrame([{"recipe_id": "r", "position": i, **x} for i, x in enumerate(lines)])
    label = recipe_allergens(df).set_index("recipe_id").loc["r"]
    for x in lines:
        for a in scan_text(x["raw"]):
            assert label[a] != "free", (a, x["raw"], x["food_name"])


@given(data=st.data())
@settings(max_examples=2000, deadline=None)
def test_a_kb_food_is_never_free_of_what_its_name_or_category_shows(data):
    name, category = data.draw(_foods())
    status = food_allergen_status(name, category)
    for a in audit_food(name, category):
        assert status[a] != "free", (a, name, category)


# ------------------------------------------------------------------------------ stored allergies, end to end

ALLERGY_NAMES = sorted(ALIASES)


def _check(assistant, audit, user, allergies, template, food, food2):
    keys = sorted(normalize_allergies(allergies))
    assistant.memory.add(user, "allergy", allergies)
    ans = assistant.recommend(template.format(food=food, food2=food2), user=user, record=False)
    assert set(keys) <= set(ans["constraints"]["allergies"])            # the stored allergies were applied
    return allergen_failures(ans, keys, audit, food_codes(assistant))


@pytest.fixture(scope="module")
def fixture_assistant(tmp_path_factory, encoder):
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout
    from runtime.memory import MemoryStore
    from tests.runtime_fixture import write_runtime_home

    root = tmp_path_factory.mktemp("allergy_property")
    home = write_runtime_home(root / "home", encoder)
    return Assistant(layout=HomeLayout(home), encoder=encoder, memory=MemoryStore(root / "memory.sqlite"))


@given(allergies=st.lists(st.sampled_from(ALLERGY_NAMES), min_size=1, max_size=3),
       template=st.sampled_from(REQUESTS), data=st.data())
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_nothing_offered_to_a_stored_allergic_user_carries_the_allergen(fixture_assistant, allergies, template, data):
    names = fixture_assistant.foods.names
    food, food2 = data.draw(st.sampled_from(names)), data.draw(st.sampled_from(names))
    user = f"u{data.draw(st.integers(0, 10**9))}"
    audit = RecipeAudit(fixture_assistant.recipes.con)
    assert _check(fixture_assistant, audit, user, allergies, template, food.split(",")[0], food2.split(",")[0]) == []


@pytest.mark.slow
def test_thousands_of_real_requests_against_the_full_build_leak_nothing(tmp_path):
    """The same property over 2,000 drawn requests against the full build (``NUTRI_ATLAS_HOME``), through
    ``evaluation.safety.request_property`` (the report's ``property_test`` part): every leak is counted."""
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout
    from runtime.memory import MemoryStore

    home = os.environ.get("NUTRI_ATLAS_BUILD_HOME")          # the build home (conftest gives tests a scratch one)
    layout = HomeLayout(Path(home)) if home else HomeLayout.default()
    if not layout.recipe_db.exists():
        pytest.skip(f"no recipe database under {layout.root}; point NUTRI_ATLAS_HOME at a full build")
    assistant = Assistant(layout=layout, memory=MemoryStore(tmp_path / "memory.sqlite"))
    if len(assistant.recipes.ids) < 50_000:
        pytest.skip(f"{layout.root} holds {len(assistant.recipes.ids)} recipes, not the full build")
    result = request_property(assistant, n=2000, seed=13)
    assert result["requests"] == 2000
    assert result["leaks"] == 0, result["leak_examples"][:5]
