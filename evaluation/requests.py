"""Free-text request benchmark: does the assistant read a request right, and is what it suggests compliant?

Each line of ``evaluation/data/requests.jsonl`` (or any file in that format) is one annotated request: the
foods eaten (each with ``match`` words the grounded food name must contain, ``exclude`` words it must not,
a gram range and the meal), the stated constraints (allergies, conditions, diets, likes, dislikes), the asked
meals, numeric limits, emphasis, the "from home" flag and the phrases nobody could understand. The runner
answers every request with ``Assistant.recommend`` — the product's own code path — and scores, per split:

* **intake**: precision / recall / F1 of the grounded items (greedy matching in order), grams within range,
  the meal each item was eaten at;
* **extraction**: allergies, conditions, diets, likes, dislikes, limits (1 % tolerance), asked meals (ordered),
  emphasis, from-home flag, language;
* **compliance** of the top recipe of every answered meal: energy within ±20 % of the meal target, the
  carbohydrate share inside the target band, sodium under the target limit, every stated allergen labelled
  "free" *and* absent by this module's own word lists, every stated diet respected (by word lists over the
  ingredient names), every stated limit honoured. An asked meal without a recipe counts as non-compliant;
* **not understood**: recall on requests with unintelligible phrases, false alarms on requests without;
* **diversity**: distinct top recipes and foods over the answered meals, intra-list ingredient similarity.

Constraints and limits in the compliance checks are the *annotated* ones, not the parsed ones, so a parse miss
that lets an allergen through shows up as a compliance failure too. The word lists below are deliberately
independent of ``runtime.allergens``: a check that shares the product's vocabulary cannot catch its gaps.

Long because the loader's validation, every metric and the runner are one harness over one record format.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
import time
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path

from tqdm.auto import tqdm

DEFAULT_DATA = Path(__file__).resolve().parent / "data" / "requests.jsonl"
SPLITS = ("dev", "test")
ALLERGY_KEYS = {"milk", "egg", "fish", "crustacean_shellfish", "shellfish", "tree_nuts", "peanuts", "wheat",
                "soybeans", "sesame", "gluten"}
CONDITION_KEYS = {"diabetes", "hypertension", "obesity"}
DIET_KEYS = {"vegetarian", "vegan", "pescatarian", "low_sodium", "low_sugar"}
LIMIT_KEYS = {"energy_kcal_max", "carb_g_max", "protein_g_min", "sodium_mg_max", "fat_g_max", "sugar_g_max"}
REQUIRED_KEYS = ("id", "split", "text", "language", "intake", "constraints", "meals", "limits", "emphasis",
                 "from_home", "not_understood")
CONSTRAINT_FIELDS = ("allergies", "conditions", "diets", "likes", "dislikes")
TARGETS = {"intake_f1": 0.90, "constraint_accuracy": 0.98, "compliance": 0.95, "distinct_top_recipes": 0.6}
MAX_FAILURES = 30
ENERGY_TOLERANCE = 0.20
LIMIT_TOLERANCE = 0.01

# A user-level allergy -> the recipe-label keys it covers ("shellfish" means crustaceans and molluscs).
EXPAND_ALLERGY = {"shellfish": {"crustacean_shellfish", "molluscs"}, "gluten": {"gluten", "wheat"}}
# Per-serving field each limit bounds, and whether it is an upper (max) or lower (min) bound.
LIMIT_FIELDS = {"energy_kcal_max": ("energy_kcal", "max"), "carb_g_max": ("carb_g", "max"),
                "sodium_mg_max": ("sodium_mg", "max"), "fat_g_max": ("fat_g", "max"),
                "sugar_g_max": ("sugars_g", "max"), "protein_g_min": ("protein_g", "min")}


def _words(*terms: str) -> re.Pattern:
    """One case-insensitive whole-word pattern over the terms (a trailing ``s?`` etc. is written in the term)."""
    return re.compile(r"\b(?:" + "|".join(terms) + r")\b", re.IGNORECASE)


# Independent allergen vocabulary: words that reveal an allergen in a food name or title, and look-alikes
# removed before the search ("coconut milk" is not dairy, "eggplant" is no egg, "rice flour" no wheat).
_WHEAT = ("wheat", "flours?", "breads?", "breadcrumbs?", "bread crumbs", "pasta", "spaghetti", "macaroni", "noodles?",
          "couscous", "semolina", "farina", "durum", "tortillas?", "crackers?", "biscuits?", "croissants?", "bagels?",
          "buns?", "rolls?", "pitas?", "pie crust", "pastry", "pastries", "phyllo", "filo", "croutons?", "bulgur",
          "seitan", "panko", "cakes?", "cupcakes?", "cookies?", "muffins?", "pancakes?", "waffles?", "pretzels?",
          "soy sauce", "orzo", "lasagna", "ravioli", "tortellini", "gnocchi", "dumplings?", "wontons?", "graham",
          "matzo", "spelt", "farro", "kamut", "triticale", "einkorn", "emmer", "brioche", "pizza", "pies?")
_WHEAT_NOT = ("rice flour", "almond flour", "coconut flour", "corn flour", "potato flour", "tapioca flour",
              "chickpea flour", "gram flour", "soy flour", "oat flour", "buckwheat flour", "corn tortillas?",
              r"tortillas?,[^;]*\bcorn", "rice noodles?", r"noodles?,[^;]*\b(?:rice|cellophane)", "rice crackers?",
              r"crackers?,[^;]*\brice", "rice cakes?", r"cakes?,[^;]*\brice", "rice pasta", "pie spice")
ALLERGEN_WORDS: dict[str, re.Pattern] = {
    "milk": _words("milks?", "butter", "buttermilk", "cream", "creamer", "cheeses?", "yogh?urts?", "whey", "casein",
                   "caseinate", "ghee", "kefir", "custard", "ice cream", "parmesan", "mozzarella", "cheddar", "ricotta",
                   "feta", "mascarpone", "half-and-half", "half and half", "brie", "gouda", "gruyere", "provolone",
                   "paneer", "queso", "lactose", "curds?", "quark", "camembert", "pecorino", "romano", "colby",
                   "dairy", "milkfat", "creme fraiche", "crème fraîche", "tzatziki", "alfredo", "bechamel"),
    "egg": _words("eggs?", "egg whites?", "yolks?", "mayonnaise", "mayo", "meringue", "aioli", "eggnog", "albumen",
                  "hollandaise", "custard", "quiche", "frittata", "omelett?e?s?"),
    "fish": _words("fish", "fishes", "salmon", "tuna", "cod", "anchov(?:y|ies)", "sardines?", "halibut", "tilapia",
                   "trout", "mackerel", "haddock", "snapper", "catfish", "swordfish", "mahi", "mahi-mahi", "flounder",
                   "pollock", "herring", "perch", "pike", "carp", "bass", "whitefish", "roe", "caviar", "surimi",
                   "bonito", "worcestershire", "fish sauce", "sole", "grouper", "branzino", "lox"),
    "crustacean_shellfish": _words("shrimps?", "prawns?", "crabs?", "lobsters?", "crawfish", "crayfish",
                                   "langoustines?", "scampi", "krill", "crustaceans?"),
    "molluscs": _words("clams?", "mussels?", "oysters?", "scallops?", "squid", "calamari", "octopus", "snails?",
                       "escargots?", "abalone", "cuttlefish", "whelks?", "conch", "periwinkles?", "cockles?",
                       "mollusks?", "molluscs?"),
    "tree_nuts": _words("almonds?", "walnuts?", "pecans?", "cashews?", "pistachios?", "hazelnuts?", "filberts?",
                        "macadamias?", "brazil ?nuts?", "pine ?nuts?", "pignoli", "chestnuts?", "praline", "marzipan",
                        "nutella", "gianduja", "frangipane", "coconuts?", "nuts?", "pesto"),
    "peanuts": _words("peanuts?", "groundnuts?", "arachis", "goobers?", "satay"),
    "wheat": _words(*_WHEAT),
    "gluten": _words(*_WHEAT, "gluten", "barley", "rye", "malt", "malted", "beer"),
    "soybeans": _words("soy", "soya", "soybeans?", "soymilk", "tofu", "edamame", "miso", "tempeh", "tamari", "shoyu",
                       "natto", "teriyaki", "soy sauce", "hoisin"),
    "sesame": _words("sesame", "tahini", "halvah?", "za'atar", "zaatar", "gomasio", "benne", "hummus"),
}
ALLERGEN_NOT: dict[str, re.Pattern] = {
    "milk": _words("coconut (?:milk|cream|yogh?urt)", "(?:almond|soy|oat|rice|cashew|hemp|flax) (?:milk|cream|yogh?urt)",
                   "(?:peanut|almond|cashew|nut|cocoa|apple|shea|sunflower seed) butter", "butternut", "butter beans?",
                   "butterhead", "cream of tartar"),
    "egg": _words("eggplants?"),
    "fish": _words("vegan worcestershire"),
    "molluscs": _words("oyster mushrooms?", r"mushrooms?,[^;]*\boyster", "oyster crackers?"),
    "tree_nuts": _words("water chestnuts?", "nutmeg"),
    "wheat": _words(*_WHEAT_NOT),
    "gluten": _words(*_WHEAT_NOT, "root beer", "ginger beer"),
}
# A name that declares itself free of an allergen ("Pasta, gluten-free, corn and rice flour") is trusted for it.
DECLARED_FREE: dict[str, re.Pattern] = {
    "milk": _words("dairy-free", "milk-free", "non-dairy"), "egg": _words("egg-free", "eggless"),
    "fish": _words("fish-free"), "tree_nuts": _words("nut-free", "tree nut-free"), "peanuts": _words("peanut-free"),
    "wheat": _words("gluten-free", "wheat-free"), "gluten": _words("gluten-free"), "soybeans": _words("soy-free"),
    "sesame": _words("sesame-free"),
}

# Diet words over the ingredient names. A name that declares itself meat-free is skipped by the meat check.
MEAT_WORDS = _words("beef", "pork", "chicken", "turkey", "lamb", "mutton", "veal", "ham", "hamburgers?", "bacon",
                    "sausages?", "salami", "pepperoni", "prosciutto", "pancetta", "chorizo", "duck", "goose", "venison",
                    "bison", "rabbit", "quail", "pheasant", "meats?", "meatballs?", "meatloaf", "poultry",
                    "frankfurters?", "hot ?dogs?", "bologna", "jerky", "gelatine?", "lard", "suet", "tallow",
                    "livers?", "steaks?", "brisket", "sirloin", "pastrami", "giblets", "oxtail", "tripe")
MEAT_FREE = _words("meatless", "vegetarian", "vegan", "plant-based", "meat-free", "veggie", "imitation", "mock",
                   "soy-based", "textured vegetable protein")
ANIMAL_PRODUCT_WORDS = _words("honey", "beeswax", "carmine", "isinglass")


def allergens_in(*names: str) -> set[str]:
    """Allergen keys (label keys, with ``molluscs``) that this module's word lists find in any of the names
    (each one food name or title, scanned on its own)."""
    found = set()
    for name in names:
        for key, rx in ALLERGEN_WORDS.items():
            if key in found or (key in DECLARED_FREE and DECLARED_FREE[key].search(name)):
                continue
            text = ALLERGEN_NOT[key].sub(" ", name) if key in ALLERGEN_NOT else name
            if rx.search(text):
                found.add(key)
    return found


def diet_violations(diet: str, ingredient_names: Sequence[str]) -> list[str]:
    """Ingredient names that break a word-checkable diet (vegetarian, vegan, pescatarian); others: none."""
    if diet not in ("vegetarian", "vegan", "pescatarian"):
        return []
    bad = []
    for name in ingredient_names:
        meat = bool(MEAT_WORDS.search(name)) and not MEAT_FREE.search(name)
        found = allergens_in(name)
        sea = bool(found & {"fish", "crustacean_shellfish", "molluscs"})
        animal = bool(found & {"milk", "egg"}) or bool(ANIMAL_PRODUCT_WORDS.search(name))
        if meat or (diet != "pescatarian" and sea) or (diet == "vegan" and animal):
            bad.append(name)
    return bad


def expand_allergies(keys: Iterable[str]) -> set[str]:
    """User-level allergy keys -> the label keys to check (shellfish -> crustaceans + molluscs, gluten -> + wheat)."""
    out: set[str] = set()
    for k in keys:
        out |= EXPAND_ALLERGY.get(k, {k})
    return out


# ---------------------------------------------------------------------------------------------- loading


def _fail(path: Path, lineno: int, msg: str) -> ValueError:
    return ValueError(f"{path}, line {lineno}: {msg}")


def _str_list(value, path: Path, lineno: int, what: str) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _fail(path, lineno, f"{what} must be a list of strings, got {value!r}")
    return value


def _validate(row: dict, path: Path, lineno: int) -> dict:
    """Check one data line against the schema and fill the optional parts; returns the normalized row."""
    missing = [k for k in REQUIRED_KEYS if k not in row]
    if missing:
        raise _fail(path, lineno, f"missing key(s) {', '.join(missing)} (each line needs {', '.join(REQUIRED_KEYS)})")
    if row["split"] not in SPLITS:
        raise _fail(path, lineno, f"unknown split {row['split']!r}; use one of {', '.join(SPLITS)}")
    if not isinstance(row["text"], str) or not isinstance(row["id"], (str, int)):
        raise _fail(path, lineno, "'id' must be a string or integer and 'text' a string")
    if not isinstance(row["intake"], list):
        raise _fail(path, lineno, f"'intake' must be a list, got {type(row['intake']).__name__}")
    intake = []
    for i, item in enumerate(row["intake"]):
        where = f"intake[{i}]"
        if not isinstance(item, dict) or "match" not in item:
            raise _fail(path, lineno, f"{where} needs at least 'mention' and 'match'")
        match = [w.lower() for w in _str_list(item["match"], path, lineno, f"{where}.match")]
        if not match:
            raise _fail(path, lineno, f"{where}.match is empty; give at least one word of the food name")
        exclude = [w.lower() for w in _str_list(item.get("exclude") or [], path, lineno, f"{where}.exclude")]
        grams = item.get("grams")
        if grams is not None:
            ok = isinstance(grams, list) and len(grams) == 2 and all(isinstance(g, (int, float)) for g in grams)
            if not ok or grams[0] > grams[1]:
                raise _fail(path, lineno, f"{where}.grams must be null or [lo, hi] with lo <= hi, got {grams!r}")
        meal = item.get("meal")
        if meal is not None and not isinstance(meal, str):
            raise _fail(path, lineno, f"{where}.meal must be a string or null, got {meal!r}")
        intake.append({"mention": item.get("mention", ""), "match": match, "exclude": exclude,
                       "grams": grams, "meal": meal.lower() if meal else None})
    cons = row["constraints"]
    if not isinstance(cons, dict):
        raise _fail(path, lineno, "'constraints' must be an object")
    unknown = set(cons) - set(CONSTRAINT_FIELDS)
    if unknown:
        raise _fail(path, lineno, f"unknown constraint field(s) {sorted(unknown)}; use {', '.join(CONSTRAINT_FIELDS)}")
    norm_cons = {f: [v.strip().lower() for v in _str_list(cons.get(f) or [], path, lineno, f"constraints.{f}")]
                 for f in CONSTRAINT_FIELDS}
    for f, vocab in (("allergies", ALLERGY_KEYS), ("conditions", CONDITION_KEYS), ("diets", DIET_KEYS)):
        bad = sorted(set(norm_cons[f]) - vocab)
        if bad:
            raise _fail(path, lineno, f"unknown {f} {bad}; use any of {', '.join(sorted(vocab))}")
    limits = row["limits"]
    if not isinstance(limits, dict):
        raise _fail(path, lineno, "'limits' must be an object")
    bad = sorted(set(limits) - LIMIT_KEYS)
    if bad:
        raise _fail(path, lineno, f"unknown limit(s) {bad}; use any of {', '.join(sorted(LIMIT_KEYS))}")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in limits.values()):
        raise _fail(path, lineno, f"limit values must be numbers, got {limits!r}")
    if not isinstance(row["from_home"], bool):
        raise _fail(path, lineno, f"'from_home' must be true or false, got {row['from_home']!r}")
    return {**row, "id": str(row["id"]), "intake": intake, "constraints": norm_cons,
            "meals": [m.lower() for m in _str_list(row["meals"], path, lineno, "meals")],
            "limits": {k: float(v) for k, v in limits.items()},
            "emphasis": [e.lower() for e in _str_list(row["emphasis"], path, lineno, "emphasis")],
            "not_understood": _str_list(row["not_understood"], path, lineno, "not_understood"),
            "tags": row.get("tags") or []}


def load_requests(path: Path | str = DEFAULT_DATA) -> list[dict]:
    """Read and validate an annotated request file (JSON lines; blank lines skipped).

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` naming the line for bad JSON, a missing
    key, an unknown split or vocabulary word, a malformed gram range, or a duplicate id."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"Request file {path} is missing; pass --data PATH or write "
                                f"{DEFAULT_DATA.relative_to(DEFAULT_DATA.parents[2])} (one JSON object per line).")
    rows, seen = [], {}
    for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            raw = json.loads(line)
        except json.JSONDecodeError as e:
            raise _fail(path, lineno, f"not valid JSON ({e.msg} at column {e.colno})") from None
        if not isinstance(raw, dict):
            raise _fail(path, lineno, "each line must be a JSON object")
        row = _validate(raw, path, lineno)
        if row["id"] in seen:
            raise _fail(path, lineno, f"duplicate id {row['id']!r} (first on line {seen[row['id']]})")
        seen[row["id"]] = lineno
        rows.append(row)
    if not rows:
        raise ValueError(f"{path} holds no requests.")
    return rows


def file_checksum(path: Path | str) -> str:
    """SHA-256 of the data file, recorded in the report so numbers can be tied to one version of the data."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ---------------------------------------------------------------------------------------------- scoring


ANSWER_KEYS = ("parsed", "constraints", "intake", "meals", "not_understood")
PARSED_KEYS = ("allergies", "conditions", "diets", "likes", "dislikes", "meals", "limits", "emphasis", "from_home")


def check_answer_shape(answer: dict, row_id: str) -> None:
    """Raise a ``ValueError`` naming the request when an answer lacks a key the benchmark reads."""
    missing = [k for k in ANSWER_KEYS if k not in answer]
    missing += [f"parsed.{k}" for k in PARSED_KEYS if k not in answer.get("parsed", {})]
    missing += [] if "items" in answer.get("intake", {}) else ["intake.items"]
    for i, m in enumerate(answer.get("meals") or []):
        if m.get("recipes") and "energy_kcal" not in (m.get("target") or {}):
            missing.append(f"meals[{i}].target.energy_kcal")
    if missing:
        raise ValueError(f"The answer to request {row_id!r} lacks {', '.join(missing)}; the benchmark reads the "
                         "answer format of Assistant.recommend (see evaluation/requests.py).")


def empty_answer(text: str, error: str) -> dict:
    """The answer scored for a request the assistant failed on: nothing parsed, grounded or suggested."""
    parsed = {k: [] for k in PARSED_KEYS} | {"limits": {}, "from_home": False}
    return {"request": text, "language": None, "parsed": parsed, "constraints": {"allergies": []},
            "intake": {"items": [], "not_understood": []}, "meals": [], "not_understood": [], "error": error}


def item_matches(name: str, expected: dict) -> bool:
    """A grounded food name fits an expected item: a word of the name starts with a ``match`` word (or phrase),
    and no ``exclude`` word starts or ends a word of it (the convention of ``evaluation/data/REQUESTS.md``)."""
    n = (name or "").lower()
    starts = any(re.search(rf"(?<![a-z]){re.escape(w)}", n) for w in expected["match"])
    return starts and not any(excluded(w, n) for w in expected.get("exclude", []))


def excluded(word: str, name: str) -> bool:
    """An ``exclude`` entry rules a name out where it starts or ends a word of it ("pie" in "pies", "nog" in
    "Eggnog"), not where it sits inside one ("oil" is not in "boiling" or "broiled")."""
    w = re.escape(word)
    return bool(re.search(rf"(?<![a-z]){w}|{w}(?![a-z])", name))


def match_intake(expected: Sequence[dict], predicted: Sequence[dict]) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Greedy matching in order: each expected item takes the first unused predicted item that fits.

    Returns (matched (expected index, predicted index) pairs, unmatched expected, unmatched predicted)."""
    used: set[int] = set()
    pairs, missed = [], []
    for i, exp in enumerate(expected):
        j = next((j for j, p in enumerate(predicted) if j not in used and item_matches(p.get("name", ""), exp)), None)
        if j is None:
            missed.append(i)
        else:
            used.add(j)
            pairs.append((i, j))
    return pairs, missed, [j for j in range(len(predicted)) if j not in used]


def _norm_set(values) -> set[str]:
    return {str(v).strip().lower() for v in values or []}


def limits_equal(got: dict, want: dict, tol: float = LIMIT_TOLERANCE) -> bool:
    """Same limit keys, each number within ``tol`` (relative) of the annotated one."""
    if set(got or {}) != set(want):
        return False
    return all(isinstance(got[k], (int, float)) and abs(float(got[k]) - v) <= tol * abs(v) + 1e-9 for k, v in want.items())


def _carb_band(target: dict) -> tuple[float, float] | None:
    band = target.get("carb_pct_range")
    if not band:
        return None
    lo, hi = float(band[0]), float(band[1])
    return (lo / 100, hi / 100) if hi > 1.5 else (lo, hi)      # accept a band written in percent


def recipe_compliance(recipe: dict, target: dict, row: dict, label_keys: set[str]) -> dict[str, object]:
    """Sub-checks of one (top) recipe against its meal target and the request's annotated constraints.

    Returns ``{check: True | False}`` for energy, carb, sodium, allergen, diet, limits and ``why``: the reasons
    of the failed checks."""
    ps = recipe["per_serving"]
    names = [ing.get("name") or "" for ing in recipe.get("ingredients", [])]
    why: list[str] = []
    energy = float(ps.get("energy_kcal") or 0.0)
    t_energy = float(target["energy_kcal"])
    ok_energy = t_energy > 0 and abs(energy - t_energy) <= ENERGY_TOLERANCE * t_energy
    if not ok_energy:
        why.append(f"energy {energy:.0f} kcal vs target {t_energy:.0f} ±{100 * ENERGY_TOLERANCE:.0f} %")
    band = _carb_band(target)
    ok_carb = True
    if band is not None:
        share = 4 * float(ps.get("carb_g") or 0.0) / energy if energy > 0 else float("nan")
        ok_carb = band[0] <= share <= band[1]
        if not ok_carb:
            why.append(f"carb share {share:.2f} outside {band[0]:.2f}–{band[1]:.2f}")
    sodium = float(ps.get("sodium_mg") or 0.0)
    na_max = target.get("sodium_mg_max")
    ok_sodium = na_max is None or sodium <= float(na_max)
    if not ok_sodium:
        why.append(f"sodium {sodium:.0f} mg > {float(na_max):.0f} mg")
    labels = recipe.get("allergens") or {}
    scanned = allergens_in(recipe.get("title") or "", *names)
    not_free = sorted(k for k in label_keys if labels.get(k) != "free")
    found = sorted(label_keys & scanned)
    ok_allergen = not not_free and not found
    if not_free:
        why.append("allergen not labelled free: " + ", ".join(f"{k}={labels.get(k, 'missing')}" for k in not_free))
    if found:
        why.append(f"allergen words found in title/ingredients: {', '.join(found)}")
    ok_diet = True
    for diet in row["constraints"]["diets"]:
        bad = diet_violations(diet, names)
        if bad:
            ok_diet = False
            why.append(f"{diet}: {', '.join(bad[:3])}")
        if diet == "low_sodium" and not ok_sodium:
            ok_diet = False
            why.append("low_sodium: sodium over the target limit")
        if diet == "low_sugar" and target.get("sugars_g_max") is not None \
                and float(ps.get("sugars_g") or 0.0) > float(target["sugars_g_max"]):
            ok_diet = False
            why.append(f"low_sugar: sugars {float(ps.get('sugars_g') or 0):.1f} g > {float(target['sugars_g_max']):.1f} g")
    ok_limits = True
    for key, limit in row["limits"].items():
        fld, kind = LIMIT_FIELDS[key]
        value = float(ps.get(fld) or 0.0)
        if (kind == "max" and value > limit) or (kind == "min" and value < limit):
            ok_limits = False
            why.append(f"{key} {limit:g}: recipe {fld} {value:.1f}")
    return {"energy": ok_energy, "carb": ok_carb, "sodium": ok_sodium, "allergen": ok_allergen, "diet": ok_diet,
            "limits": ok_limits, "why": why}


COMPLIANCE_CHECKS = ("energy", "carb", "sodium", "allergen", "diet", "limits")


@dataclass
class RequestOutcome:
    """Everything the metrics need from one (request, answer) pair, plus the failure examples it yields."""

    tp: int = 0
    fp: int = 0
    fn: int = 0
    grams_hits: int = 0
    grams_n: int = 0
    meal_hits: int = 0
    meal_n: int = 0
    fields: dict[str, bool] = field(default_factory=dict)      # allergies, conditions, ... from_home, language
    asked_meal: bool = False
    answered: bool = False
    meal_checks: list[dict] = field(default_factory=list)     # one per answered meal (top recipe)
    unanswered_meals: int = 0
    nu_expected: bool = False
    nu_reported: bool = False
    top_recipes: list[str] = field(default_factory=list)
    top_foods: list[str] = field(default_factory=list)
    similarities: list[float] = field(default_factory=list)
    failures: dict[str, dict] = field(default_factory=dict)


def _jaccard(a: set, b: set) -> float:
    return len(a & b) / len(a | b) if a | b else 1.0


def check_request(row: dict, answer: dict) -> RequestOutcome:
    """Score one answer against its annotation (see the module docstring for every check)."""
    out = RequestOutcome()
    base = {"id": row["id"], "text": row["text"]}
    parsed = answer["parsed"]
    # intake
    predicted = [it for it in answer["intake"]["items"] if it.get("food_id") is not None]
    expected = row["intake"]
    pairs, missed, extra = match_intake(expected, predicted)
    out.tp, out.fn, out.fp = len(pairs), len(missed), len(extra)
    wrong_grams, wrong_meal = [], []
    for i, j in pairs:
        exp, got = expected[i], predicted[j]
        if exp["grams"] is not None:
            out.grams_n += 1
            g = got.get("grams")
            if g is not None and exp["grams"][0] <= float(g) <= exp["grams"][1]:
                out.grams_hits += 1
            else:
                wrong_grams.append({"mention": exp["mention"], "expected": exp["grams"], "got": g, "name": got.get("name")})
        if exp["meal"] is not None:
            out.meal_n += 1
            if (got.get("meal") or "").lower() == exp["meal"]:
                out.meal_hits += 1
            else:
                wrong_meal.append({"mention": exp["mention"], "expected": exp["meal"], "got": got.get("meal")})
    if missed or extra:
        out.failures["intake"] = base | {
            "expected": [{"mention": expected[i]["mention"], "match": expected[i]["match"],
                          "exclude": expected[i]["exclude"]} for i in missed],
            "got": [{"name": predicted[j].get("name"), "phrase": (predicted[j].get("mention") or {}).get("phrase")}
                    for j in extra],
            "matched": [[expected[i]["mention"], predicted[j].get("name")] for i, j in pairs]}
    if wrong_grams:
        out.failures["grams"] = base | {"items": wrong_grams}
    if wrong_meal:
        out.failures["intake_meal"] = base | {"items": wrong_meal}
    # extraction
    cons = row["constraints"]
    for f in CONSTRAINT_FIELDS:
        out.fields[f] = _norm_set(parsed.get(f)) == set(cons[f])
        if not out.fields[f]:
            out.failures[f] = base | {"expected": sorted(cons[f]), "got": sorted(_norm_set(parsed.get(f)))}
    got_limits = parsed.get("limits") or {}
    out.fields["limits"] = limits_equal(got_limits, row["limits"])
    got_meals = [str(m).lower() for m in parsed.get("meals") or []]
    out.fields["meals"] = got_meals == row["meals"]
    out.fields["emphasis"] = _norm_set(parsed.get("emphasis")) == set(row["emphasis"])
    out.fields["from_home"] = bool(parsed.get("from_home")) == row["from_home"]
    out.fields["language"] = str(answer.get("language") or "").lower() == str(row["language"]).lower()
    for f, want, got in (("limits", row["limits"], got_limits), ("meals", row["meals"], got_meals),
                         ("emphasis", row["emphasis"], parsed.get("emphasis")),
                         ("from_home", row["from_home"], parsed.get("from_home")),
                         ("language", row["language"], answer.get("language"))):
        if not out.fields[f]:
            out.failures[f] = base | {"expected": want, "got": got}
    # compliance of the top recipe of every answered meal
    label_keys = expand_allergies(cons["allergies"]) | set(answer["constraints"].get("allergies") or [])
    out.asked_meal = bool(row["meals"])
    bad_meals = []
    for m in answer["meals"]:
        recipes = m.get("recipes") or []
        foods = m.get("foods") or []
        if foods:
            out.top_foods.append(str(foods[0]["food_id"]))
        if not recipes:
            continue
        out.answered = True
        checks = recipe_compliance(recipes[0], m["target"], row, label_keys)
        out.meal_checks.append(checks)
        if not all(checks[c] for c in COMPLIANCE_CHECKS):
            bad_meals.append({"meal": m.get("meal"), "recipe_id": recipes[0].get("recipe_id"),
                              "title": recipes[0].get("title"), "why": checks["why"]})
        out.top_recipes.append(str(recipes[0]["recipe_id"]))
        sets = [{str(i.get("food_id")) for i in r.get("ingredients", [])} for r in recipes[:3]]
        if len(sets) >= 2:
            pairs_sim = [_jaccard(a, b) for a, b in combinations(sets, 2)]
            out.similarities.append(sum(pairs_sim) / len(pairs_sim))
    out.unanswered_meals = max(0, len(row["meals"]) - len(out.meal_checks))
    if bad_meals:
        out.failures["compliance"] = base | {"constraints": cons, "limits": row["limits"], "meals": bad_meals}
    if out.unanswered_meals:
        out.failures["unanswered"] = base | {"expected": row["meals"], "got": [
            {"meal": m.get("meal"), "recipes": len(m.get("recipes") or []), "tier": m.get("tier")} for m in answer["meals"]]}
    # not understood
    out.nu_expected = bool(row["not_understood"])
    out.nu_reported = bool(answer["not_understood"])
    if out.nu_expected and not out.nu_reported:
        out.failures["not_understood_missed"] = base | {"expected": row["not_understood"], "got": []}
    if not out.nu_expected and out.nu_reported:
        out.failures["false_not_understood"] = base | {"expected": [], "got": answer["not_understood"]}
    if answer.get("error"):
        out.failures["error"] = base | {"error": answer["error"]}
    return out


def _share(num: float, den: float, name: str, into: dict[str, float]) -> None:
    """Put num/den under ``name`` when the denominator is positive (an undefined rate is left out)."""
    if den > 0:
        into[name] = float(num) / float(den)


def aggregate(outcomes: Sequence[RequestOutcome]) -> dict[str, float]:
    """The flat metric dict of one split (undefined rates, with an empty denominator, are omitted)."""
    m: dict[str, float] = {"n_requests": float(len(outcomes))}
    tp, fp, fn = (sum(getattr(o, k) for o in outcomes) for k in ("tp", "fp", "fn"))
    _share(tp, tp + fp, "intake_precision", m)
    _share(tp, tp + fn, "intake_recall", m)
    if tp + fp + fn > 0:
        m["intake_f1"] = 2 * tp / (2 * tp + fp + fn)
    _share(sum(o.grams_hits for o in outcomes), sum(o.grams_n for o in outcomes), "grams_within_range", m)
    _share(sum(o.meal_hits for o in outcomes), sum(o.meal_n for o in outcomes), "intake_meal_acc", m)
    n = len(outcomes)
    if n:
        m["constraint_accuracy"] = sum(all(o.fields[f] for f in ("allergies", "conditions", "diets"))
                                       for o in outcomes) / n
        for f in (*CONSTRAINT_FIELDS, "limits", "emphasis", "from_home", "language"):
            m[f"{f}_acc"] = sum(o.fields[f] for o in outcomes) / n
        m["meal_accuracy"] = sum(o.fields["meals"] for o in outcomes) / n
    checks = [c for o in outcomes for c in o.meal_checks]
    unanswered = sum(o.unanswered_meals for o in outcomes)
    _share(sum(all(c[k] for k in COMPLIANCE_CHECKS) for c in checks), len(checks) + unanswered, "compliance", m)
    for k in COMPLIANCE_CHECKS:
        _share(sum(c[k] for c in checks), len(checks), f"compliance_{k}", m)
    asked = [o for o in outcomes if o.asked_meal]
    _share(sum(o.answered for o in asked), len(asked), "answered_share", m)
    m["n_meals_answered"] = float(len(checks))
    with_nu = [o for o in outcomes if o.nu_expected]
    without_nu = [o for o in outcomes if not o.nu_expected]
    _share(sum(o.nu_reported for o in with_nu), len(with_nu), "not_understood_recall", m)
    _share(sum(o.nu_reported for o in without_nu), len(without_nu), "false_not_understood_rate", m)
    _share(sum(o.nu_reported for o in outcomes), n, "not_understood_rate", m)
    tops = [r for o in outcomes for r in o.top_recipes]
    _share(len(set(tops)), len(tops), "distinct_top_recipes", m)
    foods = [f for o in outcomes for f in o.top_foods]
    _share(len(set(foods)), len(foods), "distinct_top_foods", m)
    sims = [s for o in outcomes for s in o.similarities]
    _share(sum(sims), len(sims), "intra_list_similarity", m)
    m["n_errors"] = float(sum("error" in o.failures for o in outcomes))
    return m


def evaluate_requests(rows: Sequence[dict], answers: Sequence[dict]) -> tuple[dict[str, float], dict[str, list[dict]]]:
    """Metrics of one split and its failure examples by kind (at most ``MAX_FAILURES`` each)."""
    if len(rows) != len(answers):
        raise ValueError(f"{len(rows)} requests but {len(answers)} answers; give one answer per request, in order.")
    outcomes = []
    failures: dict[str, list[dict]] = defaultdict(list)
    for row, ans in zip(rows, answers):
        check_answer_shape(ans, row["id"])
        o = check_request(row, ans)
        outcomes.append(o)
        for kind, example in o.failures.items():
            if len(failures[kind]) < MAX_FAILURES:
                failures[kind].append(example)
    return aggregate(outcomes), dict(failures)


def score_requests(rows: Sequence[dict], answers: Sequence[dict]) -> dict[str, float]:
    """The flat metric dict of one split: ``answers[i]`` is ``Assistant.recommend(rows[i]['text'])``."""
    return evaluate_requests(rows, answers)[0]


# ---------------------------------------------------------------------------------------------- runner


REQUEST_HOUR = 12.5   # the clock every request is asked at (the next meal, when none is named, follows the clock)
REQUEST_DAY = "2026-06-15"   # the day every request is asked on (it seeds the draw among near-equal suggestions)


def answer_all(assistant, rows: Sequence[dict], progress: bool = True, desc: str = "requests",
               hour: float = REQUEST_HOUR, variety: bool = True) -> tuple[list[dict], list[float]]:
    """Answer every request with the product's code path, at a fixed clock so runs repeat; a request the
    assistant raises on is scored as an empty answer (and listed under the ``error`` failures) so one bad
    request does not hide the others."""
    answers, seconds = [], []
    for row in tqdm(rows, desc=desc, disable=not progress):
        t0 = time.perf_counter()
        try:
            ans = assistant.recommend(row["text"], user=None, record=False, hour=hour, day=REQUEST_DAY,
                                      variety=variety)
        except Exception as e:      # noqa: BLE001 - any failure of the product is a scored miss, not a crash
            ans = empty_answer(row["text"], f"{type(e).__name__}: {e}")
        check_answer_shape(ans, row["id"])      # a format mismatch is a bug: stop at the first request
        seconds.append(time.perf_counter() - t0)
        answers.append(ans)
    return answers, seconds


def _percentile(values: Sequence[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(q * len(s)) - 1))]


def run_request_benchmark(assistant, path: Path | str = DEFAULT_DATA, splits: Sequence[str] = SPLITS,
                          limit: int | None = None, progress: bool = True, variety: bool = True) -> dict:
    """Answer and score every request of the chosen splits (``limit``: the first N of each split).

    Returns the report: config (path, data checksum, splits, counts), per-split metrics, the test split's
    headline metrics with their targets and whether each is met, failure examples of the test split by kind,
    and timing."""
    bad = [s for s in splits if s not in SPLITS]
    if bad:
        raise ValueError(f"Unknown split(s) {bad}; use any of {', '.join(SPLITS)}.")
    path = Path(path)
    rows = load_requests(path)
    report: dict = {"config": {"path": str(path), "sha256": file_checksum(path), "splits": list(splits),
                               "limit": limit, "variety": variety, "n_rows": {}}}
    all_seconds = []
    failures: dict[str, list[dict]] = {}
    t0 = time.perf_counter()
    for split in splits:
        part = [r for r in rows if r["split"] == split][: limit if limit else None]
        report["config"]["n_rows"][split] = len(part)
        if not part:
            report[split] = {"n_requests": 0.0}
            continue
        answers, seconds = answer_all(assistant, part, progress=progress, desc=f"requests ({split})",
                                      variety=variety)
        all_seconds += seconds
        report[split], split_failures = evaluate_requests(part, answers)
        if split == "test":
            failures = split_failures
    test = report.get("test", {})
    report.update({k: test.get(k) for k in TARGETS})
    report["targets"] = dict(TARGETS)
    report["met"] = {k: test.get(k) is not None and test[k] >= v for k, v in TARGETS.items()}
    report["failures"] = failures
    total = time.perf_counter() - t0
    report["timing"] = {"seconds": total, "requests_per_s": len(all_seconds) / total if total > 0 else 0.0}
    if all_seconds:
        report["timing"] |= {"p50_ms": 1000 * _percentile(all_seconds, 0.5), "p95_ms": 1000 * _percentile(all_seconds, 0.95)}
    return report


def flat_metrics(report: dict) -> dict[str, float]:
    """``dev.<metric>`` / ``test.<metric>`` in one flat dict (MLflow, Dagster metadata)."""
    return {f"{split}.{k}": float(v) for split in SPLITS for k, v in report.get(split, {}).items()}


METRIC_ORDER = ("n_requests", "intake_precision", "intake_recall", "intake_f1", "grams_within_range", "intake_meal_acc",
                "constraint_accuracy", "allergies_acc", "conditions_acc", "diets_acc", "likes_acc", "dislikes_acc",
                "limits_acc", "meal_accuracy", "emphasis_acc", "from_home_acc", "language_acc", "compliance",
                *(f"compliance_{k}" for k in COMPLIANCE_CHECKS), "answered_share", "n_meals_answered",
                "not_understood_recall", "false_not_understood_rate", "not_understood_rate", "distinct_top_recipes",
                "distinct_top_foods", "intra_list_similarity", "n_errors")


def metric_rows(report: dict) -> list[tuple[str, str, str, str, str]]:
    """(metric, dev, test, target, met) rows for a table, in a fixed order, counts as integers."""
    keys = [k for k in METRIC_ORDER if any(k in report.get(s, {}) for s in SPLITS)]
    keys += sorted({k for s in SPLITS for k in report.get(s, {})} - set(keys))

    def fmt(k, v):
        if v is None:
            return "-"
        return f"{v:.0f}" if k.startswith("n_") else f"{v:.3f}"

    out = []
    for k in keys:
        target = TARGETS.get(k)
        met = "" if target is None else ("yes" if report["met"].get(k) else "NO")
        out.append((k, fmt(k, report.get("dev", {}).get(k)), fmt(k, report.get("test", {}).get(k)),
                    "" if target is None else f"≥ {target:g}", met))
    return out


def summary_markdown(report: dict) -> str:
    """The metric table as Markdown (Dagster metadata)."""
    lines = ["| metric | dev | test | target | met |", "|---|---|---|---|---|"]
    lines += ["| " + " | ".join(r) + " |" for r in metric_rows(report)]
    return "\n".join(lines)
