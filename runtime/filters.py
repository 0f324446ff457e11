"""The user's constraints and the one hard filter every stage applies before it ranks anything.

Allergies (an allergen labelled anything but *free*, so *uncertain* is excluded) and stated restrictions
(vegetarian, vegan, pescatarian, low sodium, low sugar) are hard: no stage and no tier of the recipe cascade
relaxes them. Foods and recipes expose the same arrays (allergen codes, meat / fish / animal flags, sodium and
sugars), so one function filters both.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from runtime.allergens import ALIASES
from runtime.catalog import ALLERGEN_KEYS, contains_any
from runtime.meal_parser import singular

FOOD_LOW_SODIUM_MG_100G = 400.0     # FDA "low sodium" is 140 mg/serving; per 100 g the pool keeps ≤ 400 mg
FOOD_LOW_SODIUM_MG_SERVING = 480.0  # and per household serving (FDA's "healthy" ceiling for one food): 1 cup of
#                                     canned soup at 300 mg/100 g passes the per-100 g limit but not this one
FOOD_LOW_SUGAR_G_100G = 10.0


@dataclass
class Constraints:
    """Hard filters (never relaxed) and soft preferences for one request."""

    allergies: set[str] = field(default_factory=set)       # canonical allergen keys
    restrictions: set[str] = field(default_factory=set)    # vegetarian, vegan, pescatarian, low_sodium, low_sugar
    dislikes: set[str] = field(default_factory=set)
    likes: set[str] = field(default_factory=set)
    preference: dict[str, float] = field(default_factory=dict)   # food_id -> p
    conditions: set[str] = field(default_factory=set)      # diabetes, hypertension, obesity (shape the target)
    limits: dict[str, float] = field(default_factory=dict)  # stated per-meal limits (hard filters on recipes)

    def to_dict(self) -> dict:
        return {"allergies": sorted(self.allergies), "restrictions": sorted(self.restrictions),
                "dislikes": sorted(self.dislikes), "likes": sorted(self.likes), "conditions": sorted(self.conditions),
                "limits": dict(self.limits)}


def hard_filter(allergen: np.ndarray, meat: np.ndarray, fish: np.ndarray, animal: np.ndarray,
                sodium: np.ndarray, sugars: np.ndarray, cons: Constraints, sodium_max: float,
                sugars_max: float) -> np.ndarray:
    """Rows that pass every hard constraint: each allergy *free*, each diet, and the sodium and sugar limits
    (``sodium_max`` / ``sugars_max`` in the rows' own unit: per 100 g for foods, per serving for recipes)."""
    ok = np.ones(len(allergen), dtype=bool)
    for a in cons.allergies:
        ok &= allergen[:, ALLERGEN_KEYS.index(a)] == 0
    r = cons.restrictions
    if r & {"vegetarian", "vegan", "pescatarian"}:
        ok &= ~meat
    if r & {"vegetarian", "vegan"}:
        ok &= ~fish
    if "vegan" in r:
        ok &= ~animal
    if "low_sodium" in r:
        ok &= sodium <= sodium_max
    if "low_sugar" in r:
        ok &= sugars <= sugars_max
    return ok


LIMIT_COLUMNS = {"energy_kcal_max": ("energy_kcal", "max"), "carb_g_max": ("carb_g", "max"),
                 "sodium_mg_max": ("sodium_mg", "max"), "fat_g_max": ("fat_g", "max"),
                 "sugar_g_max": ("sugars_g", "max"), "protein_g_min": ("protein_g", "min")}


def within_limits(per_serving: dict[str, np.ndarray], limits: dict[str, float]) -> np.ndarray:
    """Rows whose per-serving amounts honour every stated limit ("under 600 kcal", "at least 30 g protein")."""
    n = len(next(iter(per_serving.values())))
    ok = np.ones(n, dtype=bool)
    for key, value in limits.items():
        col, kind = LIMIT_COLUMNS[key]
        ok &= per_serving[col] <= value if kind == "max" else per_serving[col] >= value
    return ok


def words_rx(words: set[str]) -> re.Pattern | None:
    """A word-boundary pattern matching any of ``words`` (plural-tolerant both ways: "eggs" matches "Bread, egg",
    "egg" matches "Eggs, scrambled"); ``None`` for no words."""
    if not words:
        return None
    forms = sorted({f for w in words for f in (w.lower().strip(), singular(w)) if f}, key=lambda f: (-len(f), f))
    return re.compile(r"\b(?:" + "|".join(re.escape(f) for f in forms) + r")(?:s|es)?\b", re.IGNORECASE)


# words of a wanted phrase that say how a food is kept, not which food ("frozen peas", "canned tomatoes")
_HOW_KEPT = {"frozen", "canned", "fresh", "dried", "leftover", "leftovers", "some", "cooked", "raw", "boneless",
             "skinless", "organic", "bag", "box", "can", "of", "the", "a", "an", "few", "little", "bit", "my", "our"}


def names_all_words(texts: list[str], phrase: str) -> np.ndarray:
    """Texts that name every word of ``phrase`` in any order, plural-tolerant ("chicken thighs" is "Chicken, thigh,
    meat only"; "canned tomatoes" is "Tomatoes, red, ripe"), the words of how a food is kept aside."""
    words = [w for w in re.findall(r"[a-z]+", phrase.lower()) if w not in _HOW_KEPT] or re.findall(r"[a-z]+", phrase.lower())
    if not words:
        return np.zeros(len(texts), bool)
    rxs = [re.compile(rf"\b{re.escape(re.sub(r'(?:es|s)$', '', w) if len(w) > 3 else w)}(?:s|es)?\b", re.IGNORECASE)
           for w in words]
    return np.array([all(rx.search(t) for rx in rxs) for t in texts])


def without_words(texts: list[str], words: set[str]) -> np.ndarray:
    """Mask of the texts that name none of ``words`` (the dislike filter)."""
    rx = words_rx(words)
    return np.ones(len(texts), bool) if rx is None else np.array([not rx.search(t) for t in texts])


# Dislikes that name a whole class of foods whose members' names need not say the word (salmon is fish, tofu is
# soy, tahini is sesame). A dislike of one food ("cheese", "shrimp", "milk", "eggs") is that food's own word only:
# "no cheese" must not drop yogurt, "no shrimp" must not drop clams.
DISLIKE_CLASS_WORDS = {"dairy", "lactose", "seafood", "shellfish", "crustacean", "crustaceans", "molluscs", "mollusc",
                       "mollusk", "mollusks", "fish", "nuts", "nut", "tree nuts", "tree nut", "gluten", "soy", "soya",
                       "sesame"}


# Dislikes that name a class of meats whose members' names need not say the word: "no red meat" is bacon, ham, a
# burger and a steak too; "no pork" is bacon and ham; "no beef" is a burger and pastrami. "meat" (and "meats")
# uses the rows' own meat flag (``meat=``), as the vegetarian filter does. Poultry and meatless versions of those
# foods ("turkey bacon", "Bacon, meatless") are not red meat.
_RED_MEAT = (r"beef|pork|lamb|veal|mutton|goat|venison|bison|buffalo|elk|boar|rabbit|ham|hams|bacon|sausages?|"
             r"pepperoni|salami|bologna|chorizo|prosciutto|pancetta|guanciale|mortadella|pastrami|steaks?|sirloin|"
             r"rib-?eye|t-bone|brisket|tenderloin|filet mignon|oxtail|burgers?|hamburgers?|cheeseburgers?|meatballs?|"
             r"meatloaf|hot ?dogs?|frankfurters?|franks?|wieners?|bratwursts?|kielbasa|spare ?ribs|short ribs|"
             r"back ribs|pork chops?|lard|jerky|gyros?|carnitas|barbacoa|corned|liver|kidneys?|tripe")
_PORK = (r"pork|ham|hams|bacon|prosciutto|pancetta|guanciale|pepperoni|salami|chorizo|mortadella|lard|spare ?ribs|"
         r"back ribs|carnitas|sausages?|hot ?dogs?|frankfurters?|bratwursts?|kielbasa")
_BEEF = (r"beef|steaks?|sirloin|rib-?eye|t-bone|brisket|filet mignon|oxtail|burgers?|hamburgers?|cheeseburgers?|"
         r"pastrami|corned|veal|barbacoa|meatballs?|meatloaf")
_POULTRY = r"chicken|turkey|duck|goose|hen|poultry|quail|pheasant|squab"
MEAT_CLASS_DISLIKES = {"red meat": _RED_MEAT, "red meats": _RED_MEAT, "pork": _PORK, "beef": _BEEF, "poultry": _POULTRY}
MEAT_FLAG_DISLIKES = {"meat", "meats", "animal meat"}
_OTHER_VERSION = re.compile(rf"\b(?:{_POULTRY}|soy|tofu)\s+(?:bacon|ham|sausages?|burgers?|hot ?dogs?|frankfurters?|"
                            r"bologna|salami|pastrami|pepperoni|meatballs?|meatloaf|jerky|chorizo)\b", re.IGNORECASE)
_MEATLESS = re.compile(r"\b(?:meatless|vegetarian|vegan|veggie|plant-based|imitation|meat substitutes?)\b", re.IGNORECASE)


def _names_meat_class(texts: list[str], word: str) -> np.ndarray:
    """Rows whose text names a member of the disliked meat class ``word`` (:data:`MEAT_CLASS_DISLIKES`); for the
    red-meat classes, not the poultry versions ("turkey bacon") nor a meatless food ("Bacon, meatless")."""
    rx = re.compile(rf"\b(?:{MEAT_CLASS_DISLIKES[word]})\b", re.IGNORECASE)
    if word == "poultry":
        return np.array([bool(rx.search(t)) for t in texts])
    return np.array([bool(rx.search(_OTHER_VERSION.sub(" ", t))) and not _MEATLESS.search(t) for t in texts])


def wanted_rows(texts: list[str], phrase: str, allergen: np.ndarray | None = None) -> np.ndarray:
    """Rows that are what a wanted ``phrase`` names: a class word ("fish", "seafood", "nuts") by the rows' allergen
    labels (a salmon fillet is fish, fish-shaped crackers are not), a meat class ("poultry", "red meat") by its
    members' names, anything else by every word of the phrase (:func:`names_all_words`)."""
    w = phrase.lower().strip()
    keys = disliked_allergens({w})           # the class words' allergen keys, as for a dislike of the class
    if keys and allergen is not None:
        return contains_any(allergen, sorted(keys))
    if w in MEAT_CLASS_DISLIKES:
        return _names_meat_class(texts, w)
    return names_all_words(texts, phrase)


def disliked_allergens(dislikes: set[str]) -> set[str]:
    """Allergen keys that disliked class words name ("no dairy" -> milk, "no seafood" -> fish and shellfish): a
    food or recipe labelled as containing one is disliked even when its name does not say the word. Single foods
    ("no cheese") name no class (:data:`DISLIKE_CLASS_WORDS`)."""
    words = {d.lower().strip() for d in dislikes}
    return {k for d in words & DISLIKE_CLASS_WORDS for k in ALIASES.get(d, ())}


def without_dislikes(texts: list[str], allergen: np.ndarray, dislikes: set[str],
                     meat: np.ndarray | None = None) -> np.ndarray:
    """The dislike filter: rows that name no disliked word, contain no allergen a disliked class word names, name
    no member of a disliked meat class ("red meat": bacon, a burger) and, for "no meat", carry no meat flag."""
    ok = without_words(texts, dislikes)
    keys = disliked_allergens(dislikes)
    if keys:
        ok &= ~contains_any(allergen, sorted(keys))
    words = {d.lower().strip() for d in dislikes}
    for w in sorted(words & set(MEAT_CLASS_DISLIKES)):
        ok &= ~_names_meat_class(texts, w)
    if words & MEAT_FLAG_DISLIKES and meat is not None:
        ok &= ~np.asarray(meat, bool)
    return ok
