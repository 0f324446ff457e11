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

FOOD_LOW_SODIUM_MG_100G = 400.0     # FDA "low sodium" is 140 mg/serving; per 100 g the pool keeps ≤ 400 mg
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
    """A word-boundary pattern matching any of ``words`` (plural-tolerant); ``None`` for no words."""
    return re.compile(r"\b(?:" + "|".join(re.escape(w) for w in sorted(words)) + r")s?\b", re.IGNORECASE) if words else None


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


def disliked_allergens(dislikes: set[str]) -> set[str]:
    """Allergen keys that disliked class words name ("no dairy" -> milk, "no seafood" -> fish and shellfish): a
    food or recipe labelled as containing one is disliked even when its name does not say the word. Single foods
    ("no cheese") name no class (:data:`DISLIKE_CLASS_WORDS`)."""
    words = {d.lower().strip() for d in dislikes}
    return {k for d in words & DISLIKE_CLASS_WORDS for k in ALIASES.get(d, ())}


def without_dislikes(texts: list[str], allergen: np.ndarray, dislikes: set[str]) -> np.ndarray:
    """The dislike filter: rows that name no disliked word and contain no allergen a disliked class word names."""
    ok = without_words(texts, dislikes)
    keys = disliked_allergens(dislikes)
    return ok & ~contains_any(allergen, sorted(keys)) if keys else ok
