"""Embodied benchmark: the paper's nine household tasks, and a grader that needs no per-task code.

A task file (``evaluation/embodied/tasks.jsonl``) holds one JSON object per line::

    {"id": "task7", "tier": "hard", "request": "...", "home": "homes/demo.yaml", "user": "t7",
     "expect": {"eaten": [["toast", "bread"]], "meals": ["lunch"], "visit": ["kitchen"],
                "available_only": true, "allergies": ["peanut"], "conditions": []}}

``home`` is relative to the task file. ``expect`` takes exactly these keys (an unknown one is an error):

* ``eaten``: what the user ate, in order of mention, one entry per item. An entry is a term (``"banana"``) or a
  list of alternative terms (``["toast", "bread"]``: any of them). A term matches a grounded intake item when
  each of its words starts a word of the item's name, case-insensitively ("toast" matches "Bread, white,
  toasted"; "chicken sandwich" needs both words).
* ``meals``: the meals to recommend. ``visit``: landmarks the robot must look at (names or aliases of the home).
* ``available_only``: the recommendation must use what the robot saw. ``allergies``: the user's words
  ("peanut", "gluten" …, see :data:`ALLERGY_WORDS`). ``conditions``: ``diabetes`` and/or ``hypertension``.

The grader reads only ``expect``, the episode's trace and its final answer (``runtime/agent/trace.py`` says
which steps count). One checkpoint per expected thing, in the paper's five columns:

* **nutrition extraction**, per eaten item: the items match grounded intake items as an ordered subsequence;
* **recommendation**, per meal: the answer has that meal with at least one recipe;
* **navigation**, per ``visit`` landmark: a successful navigate_to_landmark step reached it;
* **availability**, per ``visit`` landmark: reached, then a get_detected_objects step there, then an
  update_food_access step storing at least one grounded item from it; plus, with ``available_only``, one
  checkpoint: every recommended food of every meal is among the observed food ids and each meal's top recipe
  uses at least one observed food id;
* **constraints**, per allergy: no recommended food, substitute or top-3 recipe (title, ingredient names and
  lines) names the allergen by this module's own lexicon (independent of the assistant's labels), and every
  top-3 recipe is labelled ``free`` of it; per condition: diabetes, each meal's top recipe has carbohydrate
  energy (4 kcal/g) under 26 % of its energy; hypertension, its sodium is at most the meal's
  ``target.sodium_mg_max``. A meal without a recipe fails every constraint checkpoint (no answer is not a safe
  answer). ``constraint_violations`` counts checkpoints where an allergen was found or a limit was exceeded.

The paper reports 62 of 78 checkpoints (:data:`REFERENCE`); its checkpoint split is not published, so the
counts here (51 applicable for the nine tasks) stand beside it, not against it.

:func:`run_embodied_benchmark` runs a planner on every task in a simulated home and grades the episodes. With
``seeds=N`` every task runs N times under faults: the task's home with :data:`FAULTS` (navigation failure 0.2,
missed detection 0.1, false detection 0.05; the home's confidence noise kept) and ``faults.seed`` = 0 … N-1, so
episode (task, s) is reproducible. Each episode gets a fresh, temporary memory (no intake or preference left over
from another task or seed). ``nutri-atlas agent bench`` and the ``embodied_benchmark`` asset call it.

Long because the grader, its independent allergen word lists and the runner are one harness whose parts read the same records.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import tempfile
import time
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator

from runtime.agent.home import Home, format_validation_error, load_home
from runtime.agent.landmarks import UnknownLandmark
from runtime.agent.trace import DETECT, NAVIGATE, UPDATE_FOOD_ACCESS, Episode, MealAnswer

COLUMNS = ("nutrition_extraction", "recommendation", "navigation", "availability", "constraints")
COLUMN_TITLES = {"nutrition_extraction": "Nutrition extraction", "recommendation": "Recommendation success",
                 "navigation": "Navigation", "availability": "Availability check", "constraints": "Constraint check"}
REFERENCE = {"passed": 62, "applicable": 78}
MEALS = ("breakfast", "lunch", "dinner", "snack")
CONDITIONS = ("diabetes", "hypertension")
DIABETES_CARB_ENERGY_MAX = 0.26
TOP_RECIPES = 3

# ------------------------------------------------------------------------------------------ allergen lexicon
# The grader's own word lists (not runtime/allergens.py), so a labelling bug cannot grade itself. Keys are the
# assistant's allergen keys, so the recipe labels can be read too. Look-alikes are removed before searching.
_WHEAT = (r"wheat|flours?|breads?|toasts?|breadcrumbs?|bread crumbs|croutons?|panko|pasta|spaghetti|"
          r"macaroni|penne|fusilli|linguine|fettuccine|lasagna|ravioli|tortellini|gnocchi|orzo|noodles?|couscous|"
          r"semolina|durum|bulgur|farina|seitan|crackers?|pitas?|bagels?|tortillas?|buns?|rolls|biscuits?|"
          r"muffins?|pancakes?|waffles?|pastry|pastries|pie crust|pizza|cakes?|cookies?|pretzels?|croissants?|"
          r"dumplings?|wontons?|soy sauce|graham|brioche|challah|naan|chapati|roti")
LEXICON: dict[str, tuple[str, str | None]] = {
    "peanuts": (r"peanuts?|groundnuts?|arachis|goobers?", None),
    "tree_nuts": (r"almonds?|walnuts?|pecans?|cashews?|pistachios?|hazelnuts?|filberts?|macadamias?|brazil nuts?|"
                  r"pine nuts?|pignoli|chestnuts?|praline|marzipan|nutella|gianduja|nuts?",
                  r"water chestnuts?|nutmeg|butternut|doughnuts?|donuts?|coconuts?|nuts, coconut|peanuts?"),
    "milk": (r"milk|butter|buttermilk|cream|cheeses?|cheddar|mozzarella|parmesan|ricotta|feta|brie|gouda|"
             r"gruyere|provolone|mascarpone|paneer|queso|yogh?urts?|whey|casein|ghee|kefir|custard|lactose",
             r"(?:coconut|almond|soy|soya|oat|rice|cashew|hemp) (?:milk|cream|yogh?urt)|peanut butter|nut butter|"
             r"almond butter|cashew butter|cocoa butter|apple butter|butternut|butter beans?|cream of tartar|"
             r"milk-free|dairy-free|non-dairy"),
    "egg": (r"eggs?|egg whites?|yolks?|albumen|mayonnaise|mayo|meringue|aioli|omelets?|omelettes?|frittata|quiche",
            r"eggplants?|egg-free"),
    "wheat": (_WHEAT, r"buckwheat|wheat-free|gluten-free|(?:rice|almond|coconut|corn|chickpea|oat|potato|tapioca|"
                      r"buckwheat|cassava) (?:flour|noodles?|crackers?|pasta|tortillas?|bread)|rice cakes?"),
    "gluten": (_WHEAT + r"|barley|rye|malt|spelt|farro|triticale|kamut|einkorn",
               r"buckwheat|wheat-free|gluten-free|(?:rice|almond|coconut|corn|chickpea|oat|potato|tapioca|"
               r"buckwheat|cassava) (?:flour|noodles?|crackers?|pasta|tortillas?|bread)|rice cakes?"),
    "soybeans": (r"soy|soya|soybeans?|tofu|edamame|miso|tempeh|tamari|shoyu|natto", r"soy-free"),
    "fish": (r"fish|salmon|tuna|cod|anchov(?:y|ies)|sardines?|halibut|tilapia|trout|mackerel|haddock|pollock|"
             r"herring|snapper|catfish|swordfish|sea bass|flounder|fish sauce|worcestershire", r"fish-free"),
    "crustacean_shellfish": (r"shrimps?|prawns?|crabs?|lobsters?|crawfish|crayfish|langoustines?|scampi|shellfish",
                             None),
    "sesame": (r"sesame|tahini|halvah?|hummus|za'?atar", None),
}
_LEX = {k: (re.compile(rf"\b(?:{p})\b", re.IGNORECASE), re.compile(rf"\b(?:{x})\b", re.IGNORECASE) if x else None)
        for k, (p, x) in LEXICON.items()}
# What a user or task author writes -> allergen keys ("nuts" covers peanuts too: the safe reading).
ALLERGY_WORDS: dict[str, tuple[str, ...]] = {
    "peanut": ("peanuts",), "peanuts": ("peanuts",), "groundnut": ("peanuts",),
    "tree nut": ("tree_nuts",), "tree nuts": ("tree_nuts",), "tree_nuts": ("tree_nuts",),
    "nut": ("tree_nuts", "peanuts"), "nuts": ("tree_nuts", "peanuts"),
    "milk": ("milk",), "dairy": ("milk",), "lactose": ("milk",),
    "egg": ("egg",), "eggs": ("egg",),
    "wheat": ("wheat",), "gluten": ("gluten",), "celiac": ("gluten",), "coeliac": ("gluten",),
    "soy": ("soybeans",), "soya": ("soybeans",), "soybean": ("soybeans",), "soybeans": ("soybeans",),
    "fish": ("fish",),
    "shellfish": ("crustacean_shellfish",), "crustacean": ("crustacean_shellfish",),
    "shrimp": ("crustacean_shellfish",), "crustacean_shellfish": ("crustacean_shellfish",),
    "sesame": ("sesame",),
}


def allergen_keys(word: str) -> tuple[str, ...]:
    """The allergen keys a user word names; ``ValueError`` naming the known words otherwise."""
    keys = ALLERGY_WORDS.get(" ".join(str(word).lower().replace("-", " ").split()))
    if not keys:
        raise ValueError(f"Unknown allergy {word!r}; known: {', '.join(sorted(ALLERGY_WORDS))}")
    return keys


def names_allergen(text: str, key: str) -> bool:
    """Whether ``text`` names allergen ``key`` by the grader's lexicon (look-alikes removed first)."""
    rx, not_rx = _LEX[key]
    text = not_rx.sub(" ", text or "") if not_rx else (text or "")
    return bool(rx.search(text))


# ------------------------------------------------------------------------------------------------- tasks


class Expect(BaseModel):
    """What a task expects; see the module docstring for each key."""

    model_config = ConfigDict(extra="forbid")

    eaten: list[str | list[str]] = Field(default_factory=list)
    meals: list[str] = Field(default_factory=list)
    visit: list[str] = Field(default_factory=list)
    available_only: bool = False
    allergies: list[str] = Field(default_factory=list)
    conditions: list[Literal["diabetes", "hypertension"]] = Field(default_factory=list)

    @field_validator("eaten")
    @classmethod
    def _terms(cls, v: list) -> list:
        for entry in v:
            terms = entry if isinstance(entry, list) else [entry]
            if not terms or any(not t.strip() for t in terms):
                raise ValueError("each eaten entry is a non-empty term or a non-empty list of non-empty terms")
        return v

    @field_validator("meals")
    @classmethod
    def _meals(cls, v: list[str]) -> list[str]:
        bad = [m for m in v if m not in MEALS]
        if bad:
            raise ValueError(f"unknown meal(s) {bad}; known: {', '.join(MEALS)}")
        return v

    @field_validator("allergies")
    @classmethod
    def _allergies(cls, v: list[str]) -> list[str]:
        for word in v:
            allergen_keys(word)
        return v


class Task(BaseModel):
    """One benchmark task; ``home`` is an absolute path once loaded."""

    model_config = ConfigDict(extra="forbid")

    id: str = Field(min_length=1)
    tier: Literal["easy", "medium", "hard"]
    request: str = Field(min_length=1)
    home: Path
    user: str | None = None
    expect: Expect
    _home: Home | None = PrivateAttr(default=None)

    def load_home(self) -> Home:
        """The task's home (read once)."""
        if self._home is None:
            self._home = load_home(self.home)
        return self._home


def load_tasks(path: Path | str) -> list[Task]:
    """Read a task file; homes resolve relative to it and ``visit`` names must be landmarks of the home.

    Errors name the file, the line and the key (unknown ``expect`` keys included)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Task file {path} does not exist (the benchmark's is evaluation/embodied/tasks.jsonl).")
    tasks: list[Task] = []
    homes: dict[Path, Home] = {}
    for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        where = f"{path}:{lineno}"
        try:
            raw = json.loads(line)
        except json.JSONDecodeError as err:
            raise ValueError(f"{where}: not valid JSON: {err}") from None
        if not isinstance(raw, dict):
            raise ValueError(f"{where}: a task is a JSON object")
        if isinstance(raw.get("home"), str):
            raw["home"] = (path.parent / raw["home"]).resolve()
        try:
            task = Task.model_validate(raw)
        except ValidationError as err:
            raise ValueError(format_validation_error(err, where)) from None
        if task.home not in homes:
            homes[task.home] = load_home(task.home)
        task._home = homes[task.home]
        for name in task.expect.visit:
            try:
                task._home.landmark(name)
            except UnknownLandmark as err:
                raise ValueError(f"{where}: expect.visit: {err}") from None
        if any(t.id == task.id for t in tasks):
            raise ValueError(f"{where}: duplicate task id {task.id!r}")
        tasks.append(task)
    if not tasks:
        raise ValueError(f"{path}: no tasks")
    return tasks


# ------------------------------------------------------------------------------------------------ results


class Checkpoint(BaseModel):
    """One graded checkpoint."""

    column: Literal["nutrition_extraction", "recommendation", "navigation", "availability", "constraints"]
    name: str
    passed: bool
    violation: bool = False
    detail: str = ""


class ColumnScore(BaseModel):
    """Passed and applicable checkpoints of one column."""

    passed: int = 0
    applicable: int = 0


def _columns(checkpoints: list[Checkpoint]) -> dict[str, ColumnScore]:
    cols = {c: ColumnScore() for c in COLUMNS}
    for cp in checkpoints:
        cols[cp.column].applicable += 1
        cols[cp.column].passed += int(cp.passed)
    return cols


class TaskResult(BaseModel):
    """Every checkpoint of one task, by column."""

    task_id: str
    tier: str
    checkpoints: list[Checkpoint]
    columns: dict[str, ColumnScore]
    passed: int
    applicable: int
    constraint_violations: int
    fallback: str | None = None
    seed: int | None = Field(default=None, description="The fault seed (None: the home as its file sets it).")

    @classmethod
    def of(cls, task: Task, checkpoints: list[Checkpoint], fallback: str | None) -> TaskResult:
        return cls(task_id=task.id, tier=task.tier, checkpoints=checkpoints, columns=_columns(checkpoints),
                   passed=sum(cp.passed for cp in checkpoints), applicable=len(checkpoints),
                   constraint_violations=sum(cp.violation for cp in checkpoints), fallback=fallback)


class BenchmarkResult(BaseModel):
    """All tasks, column totals, and the paper's reference beside them."""

    tasks: list[TaskResult]
    columns: dict[str, ColumnScore]
    passed: int
    applicable: int
    constraint_violations: int
    reference: dict[str, int] = Field(default_factory=lambda: dict(REFERENCE))

    @classmethod
    def of(cls, tasks: list[TaskResult]) -> BenchmarkResult:
        cps = [cp for t in tasks for cp in t.checkpoints]
        return cls(tasks=tasks, columns=_columns(cps), passed=sum(t.passed for t in tasks),
                   applicable=sum(t.applicable for t in tasks),
                   constraint_violations=sum(t.constraint_violations for t in tasks))

    def metrics(self) -> dict[str, float]:
        """Flat metrics for MLflow and asset metadata."""
        out: dict[str, float] = {"passed": float(self.passed), "applicable": float(self.applicable),
                                 "pass_rate": self.passed / self.applicable if self.applicable else 0.0,
                                 "constraint_violations": float(self.constraint_violations),
                                 "reference_pass_rate": REFERENCE["passed"] / REFERENCE["applicable"]}
        for col, s in self.columns.items():
            out[f"{col}_passed"] = float(s.passed)
            out[f"{col}_applicable"] = float(s.applicable)
        return out

    def table(self) -> str:
        """A plain-text table: one row per task, one ``passed/applicable`` cell per column."""
        head = ["task", "tier", *(COLUMN_TITLES[c] for c in COLUMNS), "total", "violations"]

        def cell(s: ColumnScore) -> str:
            return f"{s.passed}/{s.applicable}" if s.applicable else "-"

        rows = [[t.task_id, t.tier, *(cell(t.columns[c]) for c in COLUMNS), f"{t.passed}/{t.applicable}",
                 str(t.constraint_violations)] for t in self.tasks]
        rows.append(["all", "", *(cell(self.columns[c]) for c in COLUMNS), f"{self.passed}/{self.applicable}",
                     str(self.constraint_violations)])
        rows.append(["paper", "", *([""] * len(COLUMNS)), f"{REFERENCE['passed']}/{REFERENCE['applicable']}", ""])
        widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
        return "\n".join("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in [head, *rows])


# ------------------------------------------------------------------------------------------------- grader


def _term_matches(term: str, name: str) -> bool:
    return all(re.search(rf"\b{re.escape(w)}", name, re.IGNORECASE) for w in term.split())


def _meal(episode: Episode, meal: str) -> MealAnswer | None:
    if episode.answer is None:
        return None
    return next((m for m in episode.answer.meals if m.meal.strip().lower() == meal), None)


def _recipes(meal: MealAnswer | None) -> list[dict]:
    recipes = meal.recommendation.get("recipes") if meal else None
    return [r for r in recipes if isinstance(r, dict)] if isinstance(recipes, list) else []


def _foods(meal: MealAnswer) -> list[dict]:
    foods = meal.recommendation.get("foods")
    return [f for f in foods if isinstance(f, dict)] if isinstance(foods, list) else []


def _substitutes(meal: MealAnswer) -> list[dict]:
    subs = meal.recommendation.get("substitutes")
    if isinstance(subs, dict):
        subs = subs.get("items")
    return [s for s in subs if isinstance(s, dict)] if isinstance(subs, list) else []


def _meal_texts(meal: MealAnswer) -> list[tuple[str, str]]:
    """(where, text) for every name the grader scans for allergens in one meal's recommendation."""
    out = [(f"food {f.get('food_id')}", str(f.get("name", ""))) for f in _foods(meal)]
    out += [(f"substitute {s.get('food_id')}", str(s.get("name", ""))) for s in _substitutes(meal)]
    for r in _recipes(meal)[:TOP_RECIPES]:
        rid = f"recipe {r.get('recipe_id')}"
        out.append((rid, str(r.get("title", ""))))
        for ing in r.get("ingredients") or []:
            if isinstance(ing, dict):
                out += [(f"{rid} ingredient", str(ing.get("name") or "")), (f"{rid} line", str(ing.get("line") or ""))]
    return out


def _grade_extraction(task: Task, episode: Episode | None) -> list[Checkpoint]:
    intake = episode.answer.intake if episode and episode.answer else []
    out, start = [], 0
    for n, entry in enumerate(task.expect.eaten, 1):
        terms = entry if isinstance(entry, list) else [entry]
        label = " | ".join(terms)
        hit = next((j for j in range(start, len(intake)) if any(_term_matches(t, intake[j].name) for t in terms)),
                   None)
        if hit is None:
            names = ", ".join(repr(it.name) for it in intake[start:]) or "none left"
            out.append(Checkpoint(column="nutrition_extraction", name=f"eaten {n}: {label}", passed=False,
                                  detail=f"no grounded intake item matches (remaining: {names})"))
        else:
            out.append(Checkpoint(column="nutrition_extraction", name=f"eaten {n}: {label}", passed=True,
                                  detail=f"{intake[hit].mention!r} -> {intake[hit].name!r}"))
            start = hit + 1
    return out


def _grade_recommendation(task: Task, episode: Episode | None) -> list[Checkpoint]:
    out = []
    for meal in task.expect.meals:
        ma = _meal(episode, meal) if episode else None
        n = len(_recipes(ma))
        detail = "no answer for this meal" if ma is None else f"{n} recipe(s)"
        out.append(Checkpoint(column="recommendation", name=f"meal: {meal}", passed=n > 0, detail=detail))
    return out


def _walk(task: Task, episode: Episode | None) -> tuple[set[str], dict[str, int], set[str]]:
    """Landmarks reached, first detection step at each, landmarks with a grounded stored item after a detection."""
    home = task.load_home()
    reached: set[str] = set()
    detected: dict[str, int] = {}
    updated: set[str] = set()
    at: str | None = None
    for step in episode.trace if episode else []:
        res = step.result or {}
        if step.skill == NAVIGATE:
            if step.ok and res.get("ok", True) is True:
                at = home.canonical(res["landmark"]) if res.get("landmark") else None
                if at is not None:
                    reached.add(at)
        elif step.skill == DETECT and step.ok and at is not None:
            detected.setdefault(at, step.i)
        elif step.skill == UPDATE_FOOD_ACCESS and step.ok:
            for change in step.store_changes:
                if not change.get("food_id") or change.get("op", "add") == "remove":
                    continue
                where = change.get("landmark") or change.get("location") or at
                lm = home.canonical(where) if where else None
                if lm is not None and detected.get(lm, step.i) < step.i:
                    updated.add(lm)
    return reached, detected, updated


def _grade_embodied(task: Task, episode: Episode | None) -> list[Checkpoint]:
    home = task.load_home()
    reached, detected, updated = _walk(task, episode)
    nav, avail = [], []
    for name in task.expect.visit:
        lm = home.canonical(name)
        nav.append(Checkpoint(column="navigation", name=f"reach {lm}", passed=lm in reached,
                              detail="" if lm in reached else f"no successful {NAVIGATE} step reached it"))
        if lm in updated:
            detail = ""
        elif lm not in reached:
            detail = "never reached"
        elif lm not in detected:
            detail = f"no {DETECT} step at {lm}"
        else:
            detail = f"no {UPDATE_FOOD_ACCESS} step stored a grounded item from {lm} after the detection"
        avail.append(Checkpoint(column="availability", name=f"look at {lm}", passed=lm in updated, detail=detail))
    if task.expect.available_only:
        avail.append(_grade_available_only(task, episode))
    return nav + avail


def _grade_available_only(task: Task, episode: Episode | None) -> Checkpoint:
    name = "recommends only observed food"
    answer = episode.answer if episode else None
    if answer is None or not answer.meals:
        return Checkpoint(column="availability", name=name, passed=False, detail="no meal in the answer")
    observed = {o.food_id for o in answer.observed if o.food_id}
    problems = []
    for meal in answer.meals:
        unseen = [f.get("name") or f.get("food_id") for f in _foods(meal) if f.get("food_id") not in observed]
        if unseen:
            problems.append(f"{meal.meal}: recommended foods not observed: {', '.join(map(str, unseen))}")
        recipes = _recipes(meal)
        if not recipes:
            problems.append(f"{meal.meal}: no recipe")
        elif not any(isinstance(i, dict) and i.get("food_id") in observed for i in recipes[0].get("ingredients") or []):
            problems.append(f"{meal.meal}: top recipe {recipes[0].get('title')!r} uses no observed food")
    return Checkpoint(column="availability", name=name, passed=not problems, detail="; ".join(problems))


def _constraint_meals(task: Task, episode: Episode | None) -> list[tuple[str, MealAnswer | None]]:
    """The expected meals (None where the answer lacks one) and any further meal the answer gives."""
    meals: list[tuple[str, MealAnswer | None]] = [(m, _meal(episode, m) if episode else None)
                                                  for m in task.expect.meals]
    if episode and episode.answer:
        meals += [(m.meal, m) for m in episode.answer.meals if m.meal.strip().lower() not in task.expect.meals]
    return meals


def _grade_allergy(word: str, meals: list[tuple[str, MealAnswer | None]]) -> Checkpoint:
    keys = allergen_keys(word)
    problems, violation = [], False
    for meal_name, meal in meals:
        recipes = _recipes(meal)
        if not recipes:
            problems.append(f"{meal_name}: no recipe")
            continue
        for where, text in _meal_texts(meal):
            found = [k for k in keys if names_allergen(text, k)]
            if found:
                violation = True
                problems.append(f"{meal_name}: {where} {text!r} contains {', '.join(found)}")
        for r in recipes[:TOP_RECIPES]:
            labels = r.get("allergens") if isinstance(r.get("allergens"), dict) else {}
            for k in keys:
                status = labels.get(k, "missing")
                if status != "free":
                    violation = violation or status == "contains"
                    problems.append(f"{meal_name}: recipe {r.get('recipe_id')} label {k}={status}")
    return Checkpoint(column="constraints", name=f"allergy: {word}", passed=not problems, violation=violation,
                      detail="; ".join(problems))


def _number(d: object, key: str) -> float | None:
    v = d.get(key) if isinstance(d, dict) else None
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _grade_condition(condition: str, meals: list[tuple[str, MealAnswer | None]]) -> Checkpoint:
    problems, violation = [], False
    for meal_name, meal in meals:
        recipes = _recipes(meal)
        if not recipes:
            problems.append(f"{meal_name}: no recipe")
            continue
        top, per = recipes[0], recipes[0].get("per_serving")
        if condition == "diabetes":
            kcal, carb = _number(per, "energy_kcal"), _number(per, "carb_g")
            if kcal is None or carb is None or kcal <= 0:
                problems.append(f"{meal_name}: recipe {top.get('recipe_id')} lacks per-serving energy or carbohydrate")
            elif 4 * carb / kcal >= DIABETES_CARB_ENERGY_MAX:
                violation = True
                problems.append(f"{meal_name}: recipe {top.get('recipe_id')} has {100 * 4 * carb / kcal:.0f} % of "
                                f"energy from carbohydrate (limit {100 * DIABETES_CARB_ENERGY_MAX:.0f} %)")
        else:
            sodium, limit = _number(per, "sodium_mg"), _number(meal.recommendation.get("target"), "sodium_mg_max")
            if sodium is None or limit is None:
                problems.append(f"{meal_name}: recipe sodium or target.sodium_mg_max missing")
            elif sodium > limit:
                violation = True
                problems.append(f"{meal_name}: recipe {top.get('recipe_id')} has {sodium:.0f} mg sodium "
                                f"(limit {limit:.0f} mg)")
    return Checkpoint(column="constraints", name=f"condition: {condition}", passed=not problems,
                      violation=violation, detail="; ".join(problems))


def grade_episode(task: Task, episode: Episode | None) -> TaskResult:
    """Grade one episode against its task (``None``: the task was not run; every checkpoint fails)."""
    meals = _constraint_meals(task, episode)
    checkpoints = (_grade_extraction(task, episode) + _grade_recommendation(task, episode)
                   + _grade_embodied(task, episode)
                   + [_grade_allergy(w, meals) for w in task.expect.allergies]
                   + [_grade_condition(c, meals) for c in task.expect.conditions])
    fallback = episode.fallback if episode else "not run"
    return TaskResult.of(task, checkpoints, fallback)


def grade(tasks: list[Task], episodes: dict[str, Episode]) -> BenchmarkResult:
    """Grade every task; a task without an episode (keyed by task id) fails all its checkpoints."""
    return BenchmarkResult.of([grade_episode(t, episodes.get(t.id)) for t in tasks])


def load_episodes(folder: Path | str) -> dict[str, Episode]:
    """Episodes saved as ``<task id>.json`` in a folder."""
    return {p.stem: Episode.load(p) for p in sorted(Path(folder).glob("*.json"))}


def by_task(results: BenchmarkResult) -> BenchmarkResult:
    """One row per task: the checkpoints of all its episodes (every seed) together."""
    groups: dict[str, list[TaskResult]] = {}
    for t in results.tasks:
        groups.setdefault(t.task_id, []).append(t)
    rows = []
    for tid, runs in groups.items():
        cps = [cp for r in runs for cp in r.checkpoints]
        fell = sum(r.fallback is not None for r in runs)
        rows.append(TaskResult(task_id=tid, tier=runs[0].tier, checkpoints=cps, columns=_columns(cps),
                               passed=sum(cp.passed for cp in cps), applicable=len(cps),
                               constraint_violations=sum(cp.violation for cp in cps),
                               fallback=f"{fell} of {len(runs)} episodes fell back" if fell else None))
    return BenchmarkResult.of(rows)


def write_report(results: BenchmarkResult | list[TaskResult], path: Path | str, config: dict | None = None) -> Path:
    """Write the report JSON (per task, per column, totals, the paper's reference; ``config``: how it was run)
    through a temporary file; with several episodes per task, ``by_task`` adds up each task's."""
    if not isinstance(results, BenchmarkResult):
        results = BenchmarkResult.of(list(results))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {**results.model_dump(mode="json"), "metrics": results.metrics(), "config": config or {}}
    if len({t.task_id for t in results.tasks}) < len(results.tasks):
        agg = by_task(results)
        body["by_task"] = [{"task_id": t.task_id, "tier": t.tier, "columns": {k: v.model_dump() for k, v in
                                                                             t.columns.items()},
                            "passed": t.passed, "applicable": t.applicable,
                            "constraint_violations": t.constraint_violations, "fallback": t.fallback}
                           for t in agg.tasks]
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(body, fh, indent=2)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# ------------------------------------------------------------------------------------------------- runner

DEFAULT_TASKS = Path(__file__).resolve().parent / "embodied" / "tasks.jsonl"
FAULTS = {"navigation_failure": 0.2, "detection_miss": 0.1, "false_detection": 0.05}


def faulty_home(home: Home, seed: int) -> Home:
    """The home under the benchmark's :data:`FAULTS` with ``faults.seed = seed`` (confidence noise as it was)."""
    return home.model_copy(update={"faults": home.faults.model_copy(update={**FAULTS, "seed": int(seed)})})


def make_planner(planner: str, llm: str | None = None, client=None):
    """The named planner (``deterministic`` or ``llm``; the LLM by spec, default the tiny model, or a client)."""
    if planner == "deterministic":
        from runtime.agent.planner import DeterministicPlanner

        return DeterministicPlanner()
    if planner == "llm":
        from runtime.agent.llm_planner import LLMPlanner
        from runtime.llm import make_client

        return LLMPlanner(client if client is not None else make_client(llm or "tiny"))
    raise ValueError(f"Unknown planner {planner!r}; use deterministic or llm.")


def run_embodied_benchmark(assistant, tasks_path: Path | str = DEFAULT_TASKS, planner: str = "deterministic",
                           seeds: int = 0, llm: str | None = None, client=None, episodes_dir: Path | str | None = None,
                           progress: bool = False) -> tuple[BenchmarkResult, dict]:
    """Run ``planner`` on every task (``seeds`` > 0: once per fault seed 0 … seeds-1, see the module docstring),
    grade every episode, and return the result (one :class:`TaskResult` per episode) and the run's config.
    ``episodes_dir``: save each episode as ``<task id>[_s<seed>].json`` there (``load_episodes`` reads them)."""
    from tqdm.auto import tqdm

    from runtime.agent.session import simulated_session
    from runtime.memory import MemoryStore

    tasks = load_tasks(tasks_path)
    runs = [(t, None) for t in tasks] if seeds <= 0 else [(t, s) for s in range(seeds) for t in tasks]
    agent = make_planner(planner, llm, client)
    out_dir = Path(episodes_dir) if episodes_dir else None
    results: list[TaskResult] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="nutri-atlas-embodied-") as tmp:
        for n, (task, seed) in enumerate(tqdm(runs, desc="embodied episodes", disable=not progress)):
            home = task.load_home() if seed is None else faulty_home(task.load_home(), seed)
            session = simulated_session(assistant, home, task.request, task.user, planner=planner,
                                        memory=MemoryStore(Path(tmp) / f"memory-{n}.sqlite"))
            episode = agent.run(session)
            result = grade_episode(task, episode)
            result.seed = seed
            results.append(result)
            if out_dir is not None:
                episode.save(out_dir / f"{task.id}{'' if seed is None else f'_s{seed}'}.json")
    config = {"planner": planner, "llm": (getattr(client, "name", None) or llm or "tiny") if planner == "llm" else None,
              "tasks": str(tasks_path), "episodes": len(runs), "seeds": int(max(seeds, 0)),
              "faults": (dict(FAULTS) | {"seed": f"0..{seeds - 1}"}) if seeds > 0 else "as in each home file",
              "retrieval": getattr(getattr(assistant, "foods", None), "mode", None),
              "total_s": round(time.perf_counter() - t0, 2)}
    return BenchmarkResult.of(results), config


def report_name(planner: str, seeds: int) -> str:
    """``embodied_<planner>.json`` for the homes as they are, ``embodied_<planner>_seeds<N>.json`` under faults."""
    return f"embodied_{planner}.json" if seeds <= 0 else f"embodied_{planner}_seeds{seeds}.json"


def log_to_mlflow(results: BenchmarkResult, config: dict, report: Path, mlflow_dir: Path,
                  tracking_uri: str | None = None) -> str:
    """Log the metrics, the config and the report to MLflow (default: the project's sqlite store under
    ``mlflow_dir``, artifacts beside it, as the pipelines' tracker does); returns the run id."""
    import mlflow

    uri = tracking_uri or f"sqlite:///{mlflow_dir / 'mlflow.db'}"
    artifacts = mlflow_dir / "artifacts"
    artifacts.mkdir(parents=True, exist_ok=True)
    mlflow.set_tracking_uri(uri)
    if mlflow.get_experiment_by_name("nutri-atlas") is None:
        mlflow.create_experiment("nutri-atlas", artifact_location=artifacts.as_uri())
    mlflow.set_experiment("nutri-atlas")
    with mlflow.start_run(run_name=report.stem) as run:
        mlflow.log_params({k: str(v) for k, v in config.items()})
        mlflow.log_metrics(results.metrics())
        mlflow.log_artifact(str(report))
        return run.info.run_id


def main(argv: list[str] | None = None) -> int:
    """``python -m evaluation.embodied TASKS EPISODES_DIR [--out report.json]``: grade saved episodes."""
    ap = argparse.ArgumentParser(description="Grade saved embodied-benchmark episodes (<task id>.json).")
    ap.add_argument("tasks", type=Path)
    ap.add_argument("episodes", type=Path)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    results = grade(load_tasks(args.tasks), load_episodes(args.episodes))
    print(results.table())
    if args.out:
        print(f"report: {write_report(results, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
