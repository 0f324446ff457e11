"""Recipe questions in PFoodReQ's wording, answered from the text alone.

A question such as *"What are low protein italy recipes that contain garlic, and have olive oil or basil, and do
not have butter, and contain calories from fat with desired range 20.0 % to 35.0 %?"* is parsed into hard
constraints (:func:`parse_recipe_question`): the tag(s) (names as in ``recipe_tags``, joined by "and" / "or"),
the ingredients it must or must not contain, an optional low / medium / high protein, carbohydrate or fat level
(:data:`LEVELS`, PFoodReQ's per-serving thresholds), the liked ingredients (all required), the disliked ones
(none allowed) and one guideline range (an amount, or a share of calories). :class:`RecipeQA` grounds the
ingredient phrases to KB foods with Stage 1's :class:`~runtime.stages.ground.Grounder`, keeps the recipes that
satisfy every constraint (no relaxation) and orders them with the hybrid primitive, the query being the
grounded positive foods' vectors plus the question text, as Stage 4 builds its query. A question that does not
parse gets no answer, never a guess.

An ingredient word names one food (its best Stage 1 match) by default. With a :class:`FoodSetRule` it names a
set of foods, as a general word does ("cheese", "onions"): every food of the Grounder's re-ranked top ``k``
whose score is within a margin of the best (or above a threshold); a recipe "contains" the word when it uses
any food of the set. The rule is the runtime's own retrieval, never a table of food families.
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field
from typing import Iterable

import numpy as np

from runtime.stages.recipes import query_scores

# PFoodReQ's levels (per serving, inclusive bounds; data_builder/src/config/data_config.py): a third of the daily
# 46 / 56 g protein, 45 / 60 g carbohydrate for a meal, a third of the daily 44 / 77 g fat
LEVELS = {"protein": {"low": (0.0, 15.33), "medium": (15.33, 18.67), "high": (18.67, 10000.0)},
          "carbohydrates": {"low": (0.0, 45.0), "medium": (45.0, 60.0), "high": (60.0, 10000.0)},
          "fat": {"low": (0.0, 14.67), "medium": (14.67, 25.67), "high": (25.67, 10000.0)}}
# nutrient names in questions -> per-serving columns; the Atwater factor of a "% of calories" guideline
NUTRIENT_KEY = {"calories": "energy_kcal", "protein": "protein_g", "carbohydrates": "carb_g", "fat": "fat_g",
                "saturated fat": "sat_fat_g", "sugar": "sugars_g"}
MULTIPLIER = {"protein": 4.0, "carbohydrates": 4.0, "fat": 9.0, "saturated fat": 9.0}
DEFAULT_MARGIN = 0.9     # answers within this score of the best (PFoodReQ's test margin; cosines span < 2)

_LEVEL = re.compile(r"\b(low|medium|high) (protein|carbohydrates|fat)\b")
_LEVEL_TAIL = re.compile(r"\s+(?:and|that) are\s*$")
_HEAD_END = re.compile(r"\b(?:recipes|dishes)\b")
_NEGATED = re.compile(r"\b(?:do not|don't|without)\b")
_LIST = re.compile(r"\b(?:without|contain|have|consist of|with|use)(?: ingredients?)?\s+(?P<list>.+)$")
_GUIDE_PCT = re.compile(r"^contain calories from (?P<n>.+?) with desired range (?P<lo>[\d.]+) % to (?P<hi>[\d.]+) %$")
_GUIDE_AMT = re.compile(r"^contain (?P<n>.+?) with desired range (?P<lo>[\d.]+) (?P<u>\S+) to (?P<hi>[\d.]+) \S+$")
_DISLIKE = re.compile(r"^do not have (?P<list>.+)$")
_LIKE = re.compile(r"^have (?P<list>.+)$")


@dataclass(frozen=True)
class FoodSetRule:
    """Which foods a general ingredient word names: of the Grounder's re-ranked top ``k``, the best food and every
    food scoring within ``value`` of it (``kind`` "margin") or at least ``value`` (``kind`` "threshold")."""

    kind: str
    value: float
    k: int = 200

    def __post_init__(self) -> None:
        if self.kind not in ("margin", "threshold"):
            raise ValueError(f"FoodSetRule kind must be 'margin' or 'threshold', got {self.kind!r}")

    def count(self, scores: np.ndarray) -> int:
        """How many of the best-first ``scores`` the rule keeps (at least one)."""
        cut = scores[0] - self.value if self.kind == "margin" else self.value
        return max(1, int(np.sum(scores >= cut - 1e-9)))

    def to_dict(self) -> dict:
        return asdict(self)


class RecipeQueryError(ValueError):
    """A recipe question that the parser cannot read; the message says which part."""


def tag_surface(tag: str) -> str:
    """How a ``recipe_tags`` tag is named in a question: lower case, ``_`` as a space, no "Misc.:" prefix."""
    return re.sub(r"^misc\.:\s*", "", tag.strip().lower()).replace("_", " ")


def tag_masks(con, ids: list[str]) -> dict[str, np.ndarray]:
    """Every tag of ``recipe_tags`` (by its :func:`tag_surface`; a cuisine "Italy;USA" counts for both) as a
    boolean mask over the recipe rows ``ids``."""
    pos = {r: i for i, r in enumerate(ids)}
    out: dict[str, np.ndarray] = {}
    for rid, tag in con.cursor().execute("select recipe_id, tag from recipe_tags").fetchall():
        i = pos.get(rid)
        if i is None or tag is None:
            continue
        for part in tag.split(";"):
            if part.strip():
                out.setdefault(tag_surface(part), np.zeros(len(ids), bool))[i] = True
    return out


@dataclass
class Guideline:
    """One health directive: ``nutrient`` between ``lower`` and ``upper``, in its unit or (``percent``) as the share
    of calories ``100 · multiplier · nutrient / calories``."""

    nutrient: str
    lower: float
    upper: float
    percent: bool = False
    unit: str = ""

    def values(self, nut: dict[str, np.ndarray]) -> np.ndarray:
        v = nut[NUTRIENT_KEY[self.nutrient]]
        if not self.percent:
            return v
        e = nut["energy_kcal"]
        # PFoodReQ skips the test for a recipe without calories: such a recipe passes
        return np.where(e > 0, 100.0 * MULTIPLIER[self.nutrient] * v / np.maximum(e, 1e-9), self.lower)

    def ok(self, nut: dict[str, np.ndarray]) -> np.ndarray:
        v = self.values(nut)
        return (v >= self.lower) & (v <= self.upper)


def level_ok(nut: dict[str, np.ndarray], nutrient: str, level: str) -> np.ndarray:
    """Recipes whose per-serving ``nutrient`` lies in PFoodReQ's ``level`` band (:data:`LEVELS`)."""
    lo, hi = LEVELS[nutrient][level]
    v = nut[NUTRIENT_KEY[nutrient]]
    return (v >= lo) & (v <= hi)


@dataclass
class RecipeQuery:
    """The constraints a question states."""

    tags: list[str]
    tag_op: str                     # "none" (one tag), "and", "or"
    ingredients: list[str]
    negated: bool                   # the recipes must contain none of ``ingredients`` (else all of them)
    level: tuple[str, str] | None = None        # (nutrient, low|medium|high)
    likes: list[str] = field(default_factory=list)
    dislikes: list[str] = field(default_factory=list)
    guideline: Guideline | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def _split_list(text: str, *, with_or: bool = False) -> list[str]:
    parts = re.split(r",\s*|\s+or\s+" if with_or else r",\s*", text.strip())
    return [p.strip() for p in parts if p.strip()]


def _find_tags(head: str, vocabulary: list[str]) -> tuple[list[str], str]:
    """The tags named in ``head`` (longest names first, whole words, no overlaps) and how they are joined."""
    taken = np.zeros(len(head), bool)
    found: list[tuple[int, int, str]] = []
    for name in vocabulary:
        for m in re.finditer(rf"(?<![\w&]){re.escape(name)}(?![\w&])", head):
            if not taken[m.start():m.end()].any():
                taken[m.start():m.end()] = True
                found.append((m.start(), m.end(), name))
    found.sort()
    if not found:
        raise RecipeQueryError(f"no known tag in {head.strip()!r}")
    if len(found) == 1:
        return [found[0][2]], "none"
    joins = {head[a[1]:b[0]].strip() for a, b in zip(found, found[1:])}
    if joins == {"and"} or joins <= {"and", ","}:
        return [t for _, _, t in found], "and"
    if joins == {"or"} or joins <= {"or", ","}:
        return [t for _, _, t in found], "or"
    raise RecipeQueryError(f"tags {[t for _, _, t in found]} are not joined by one 'and' or 'or' in {head.strip()!r}")


def parse_recipe_question(text: str, tag_vocabulary: Iterable[str]) -> RecipeQuery:
    """The constraints of a PFoodReQ-style question; :class:`RecipeQueryError` naming the part that does not parse.

    The question is the raw query (tag(s) before "recipes"/"dishes", the ingredient list after its verb, an
    optional "low/medium/high protein|carbohydrates|fat") followed by ", and ..." clauses: "have L1 or L2"
    (likes), "do not have D1, D2" (dislikes), "contain N with desired range a U to b U" or "contain calories from
    N with desired range a % to b %" (the guideline)."""
    t = " ".join(text.lower().split()).rstrip("?").strip()
    raw, *clauses = t.split(", and ")
    likes: list[str] = []
    dislikes: list[str] = []
    guideline = None
    for c in clauses:
        c = c.strip()
        if m := _GUIDE_PCT.match(c):
            n = m["n"].strip()
            if n not in MULTIPLIER:
                raise RecipeQueryError(f"unknown nutrient {n!r} in {c!r}")
            guideline = Guideline(n, float(m["lo"]), float(m["hi"]), percent=True, unit="%")
        elif m := _GUIDE_AMT.match(c):
            n = m["n"].strip()
            if n not in NUTRIENT_KEY:
                raise RecipeQueryError(f"unknown nutrient {n!r} in {c!r}")
            guideline = Guideline(n, float(m["lo"]), float(m["hi"]), unit=m["u"])
        elif m := _DISLIKE.match(c):
            dislikes += _split_list(m["list"])
        elif m := _LIKE.match(c):
            likes += _split_list(m["list"], with_or=True)
        else:
            raise RecipeQueryError(f"unrecognised clause {c!r}")
    level = None
    if m := _LEVEL.search(raw):
        level = (m[2], m[1])
        raw = (raw[:m.start()] + raw[m.end():]).strip()
        raw = _LEVEL_TAIL.sub("", " ".join(raw.split()))
    end = _HEAD_END.search(raw)
    if end is None:
        raise RecipeQueryError(f"no 'recipes' or 'dishes' in {raw!r}")
    head, tail = raw[:end.start()], raw[end.end():]
    vocab = sorted(set(tag_vocabulary), key=lambda s: (-len(s), s))
    tags, op = _find_tags(head, vocab)
    m = _LIST.search(tail)
    if m is None:
        raise RecipeQueryError(f"no ingredient list in {tail.strip()!r}")
    ingredients = _split_list(m["list"])
    if not ingredients:
        raise RecipeQueryError(f"empty ingredient list in {tail.strip()!r}")
    return RecipeQuery(tags, op, ingredients, bool(_NEGATED.search(tail)), level, likes, dislikes, guideline)


class RecipeQA:
    """Answers recipe questions over a loaded :class:`~runtime.recipe_catalog.RecipeCatalog`: parse, ground the
    ingredient words (Stage 1: one food each, or a set with ``food_rule``), filter by every stated constraint,
    rank the survivors (hybrid primitive)."""

    def __init__(self, foods, recipes, grounder, encoder, alpha: float, margin: float | None = DEFAULT_MARGIN,
                 food_rule: FoodSetRule | None = None) -> None:
        self.foods, self.recipes, self.grounder, self.encoder = foods, recipes, grounder, encoder
        self.alpha, self.margin, self.food_rule = alpha, margin, food_rule
        self.tags = tag_masks(recipes.con, recipes.ids)
        self.vocabulary = sorted(self.tags)
        self.ing = recipes.ing.tocsc()
        self.used = np.diff(self.ing.indptr) > 0          # foods some recipe uses
        self._ranked: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]] = {}
        sat = dict(recipes.con.cursor().execute(
            "select recipe_id, sat_fat_g_per_serving from recipe_nutrition").fetchall())
        self.nut = dict(recipes.nut) | {"sat_fat_g": np.array([sat.get(r) or 0.0 for r in recipes.ids], dtype=float)}

    @classmethod
    def from_assistant(cls, assistant, margin: float | None = DEFAULT_MARGIN,
                       food_rule: FoodSetRule | None = None) -> "RecipeQA":
        return cls(assistant.foods, assistant.recipes, assistant.grounder, assistant.encoder, assistant.alpha, margin,
                   food_rule)

    def _has(self, rows: list[int]) -> np.ndarray:
        """Per recipe, how many of the food ``rows`` it contains."""
        n = np.zeros(self.ing.shape[0], dtype=np.int32)
        for j in dict.fromkeys(rows):
            n[self.ing.indices[self.ing.indptr[j]:self.ing.indptr[j + 1]]] += 1
        return n

    def ground(self, phrases: list[str]) -> dict[str, int]:
        """Each distinct phrase's best food row (Stage 1's ranking, as the recipe lines were grounded)."""
        uniq = list(dict.fromkeys(phrases))
        if not uniq:
            return {}
        best, _ = self.grounder.match_phrases(uniq)
        return {p: int(b) for p, b in zip(uniq, best)}

    def ranked(self, words: list[str], k: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each word's Stage 1 top ``k`` (food rows and re-ranked scores, best first), computed once per word."""
        todo = [w for w in dict.fromkeys(words) if (w, k) not in self._ranked]
        if todo:
            rows, scores = self.grounder.rank_phrases(todo, k)
            for w, r, sc in zip(todo, rows, scores):
                self._ranked[(w, k)] = (r.astype(np.int64), sc.astype(float))
        return {w: self._ranked[(w, k)] for w in words}

    def food_sets(self, words: list[str]) -> tuple[dict[str, int], dict[str, list[int]]]:
        """Each word's best food row (the ranking query) and the rows it names for filtering: the best alone
        without ``food_rule``, else the rule's share of the top k, kept to foods some recipe uses."""
        if self.food_rule is None:
            best = self.ground(words)
            return best, {w: [r] for w, r in best.items()}
        ranked = self.ranked(list(dict.fromkeys(words)), self.food_rule.k)
        best = {w: int(r[0]) for w, (r, _) in ranked.items()}
        sets = {w: [int(j) for j in r[: self.food_rule.count(sc)] if self.used[j]] for w, (r, sc) in ranked.items()}
        return best, sets

    def candidates(self, q: RecipeQuery, sets: dict[str, list[int]]) -> np.ndarray:
        """Rows of the recipes satisfying every constraint of ``q``; ``sets`` maps each ingredient word to the food
        rows it names (a recipe has the word when it uses any of them)."""
        masks = [self.tags.get(t, np.zeros(len(self.recipes.ids), bool)) for t in q.tags]
        ok = np.logical_or.reduce(masks) if q.tag_op == "or" else np.logical_and.reduce(masks)
        ok = ok & self.recipes.valid
        has = {w: self._has(sets[w]) > 0 for w in dict.fromkeys(q.ingredients + q.likes + q.dislikes)}
        asked = np.logical_or.reduce([has[w] for w in q.ingredients])
        ok &= ~asked if q.negated else np.logical_and.reduce([has[w] for w in q.ingredients])
        if q.level is not None:
            ok &= level_ok(self.nut, *q.level)
        for w in q.likes:
            ok &= has[w]
        for w in q.dislikes:
            ok &= ~has[w]
        if q.guideline is not None:
            ok &= q.guideline.ok(self.nut)
        return np.flatnonzero(ok)

    def answer(self, text: str) -> dict:
        """The ranked recipe ids for one question, what was parsed and grounded, or the parse error. ``grounded``
        maps each ingredient word to its food id (one food) or to the list of food ids it names (``food_rule``)."""
        try:
            q = parse_recipe_question(text, self.vocabulary)
        except RecipeQueryError as e:
            return {"recipes": [], "scores": [], "parsed": None, "grounded": {}, "error": str(e)}
        rows, sets = self.food_sets(q.ingredients + q.likes + q.dislikes)
        pool = self.candidates(q, sets)
        grounded = ({p: self.foods.ids[r] for p, r in rows.items()} if self.food_rule is None
                    else {p: [self.foods.ids[r] for r in rs] for p, rs in sets.items()})
        if not len(pool):
            return {"recipes": [], "scores": [], "parsed": q.to_dict(), "grounded": grounded, "error": None}
        positive = np.array(list(dict.fromkeys(([] if q.negated else [rows[p] for p in q.ingredients])
                                               + [rows[p] for p in q.likes])), dtype=np.int64)
        s = query_scores(self.foods, self.recipes, positive, self.encoder.encode([text], query=True)[0], self.alpha,
                         pool)
        order = np.argsort(-s, kind="stable")
        if self.margin is not None:
            order = order[s[order] >= s[order[0]] - self.margin]
        return {"recipes": [self.recipes.ids[pool[j]] for j in order], "scores": [float(s[j]) for j in order],
                "parsed": q.to_dict(), "grounded": grounded, "error": None}
