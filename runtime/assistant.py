"""The assistant: one request in, one grounded JSON answer out.

``Assistant.recommend`` is the paper's pipeline: parse the request once → Stage 1 grounding of the intake →
the meal target (gap analysis, ``runtime/targets.py``) → Stage 2 foods → Stage 3 substitutes of the top food →
Stage 4 recipes under the relaxation cascade → the answer and its explanation. Allergies (stored and per
request) are hard filters in every stage. Offers are written to the preference memory so
``p = chosen/offered`` learns from choices.

It is a little over 250 lines because the explanation text is built here, beside the answer it explains.
"""
from __future__ import annotations

import datetime
import re
import time

import numpy as np

from runtime.allergens import normalize_allergies
from runtime.catalog import FoodCatalog
from runtime.config import HomeLayout
from runtime.context import RequestContext
from runtime.filters import Constraints
from runtime.memory import MEMORY_DB, MemoryStore
from runtime.meal_parser import parse_meal
from runtime.recipe_catalog import RecipeCatalog
from runtime.request import ParsedRequest, parse_request
from runtime.request_llm import llm_parse_request
from runtime.retrieval import request_seed
from runtime.stages.foods import rank_foods
from runtime.stages.ground import DEFAULT_ALPHA, GroundedItem, Grounder, totals
from runtime.stages.recipes import rank_recipes
from runtime.stages.substitutes import find_substitutes
from runtime.targets import (MEAL_ORDER, Profile, asked_target, llm_meal_target, meal_by_clock,
                             meal_target)
from runtime.text_encoder import TextEncoder, get_encoder

# Food-ness gate: a mention grounded below this confidence is "not understood" rather than a food eaten
# (calibrated on food and non-food phrases: `nutri-atlas bench foodness`, evaluation/results/foodness.json).
MIN_FOOD_CONFIDENCE = 0.77
SUGGESTED_GRAMS = 100.0   # how much of each suggested food the next asked meal assumes was eaten
# Stage 4's anchors: the foods Stage 2 ranks best in plain order (five are shown). With the meal-specific pools
# Stage 2 suggests more dishes and fewer bare ingredients, which recipes name less often; ten anchors keep the
# strict tier as full as five did before (patient study: 556 strict lunches before the pools, 515 with five
# anchors, 589 with ten; chosen on the patient study and the dev request sets, not the test part)
ANCHOR_FOODS = 10
# Morning food with no meal named is that morning's breakfast from this much energy on (two eggs and a slice of
# toast are about 230 kcal; a coffee with milk or a banana, which come before breakfast, are under 110)
BREAKFAST_EATEN_KCAL = 200.0


# after exercise the next meal leans on protein as a high-protein ask does; the ISSN position stand on protein and
# exercise (Jäger et al. 2017) puts a post-exercise dose at 20-40 g of protein
POST_WORKOUT_REASON = "after exercise: protein emphasised as for a high-protein ask (20-40 g after training, ISSN 2017)"


def occasion_emphasis(req: ParsedRequest) -> list[str]:
    """The ask's emphasis, with what its occasion adds: a post-workout meal is a high-protein one."""
    extra = ["high-protein"] if req.occasion == "post-workout" else []
    return list(dict.fromkeys([*req.emphasis, *extra]))


def asked_courses(req: ParsedRequest) -> list[tuple[str | None, str | None]]:
    """(meal, course) for each meal to suggest, in order: the meals asked for (or the clock's when none is), and a
    dessert when one is asked for, sized as a snack: after the meals ("dinner and dessert ideas"), or as the asked
    snack itself ("a dessert-y snack")."""
    asked: list[tuple[str | None, str | None]] = [(m, None) for m in req.meals]
    if req.occasion == "dessert":
        if asked and asked[-1][0] == "snack":
            asked[-1] = ("snack", "dessert")
        else:
            asked.append(("snack", "dessert"))
    return asked or [(None, None)]


class Assistant:
    """Loads every artifact once (read-only) and serves requests; thread-safe for concurrent readers."""

    def __init__(self, layout: HomeLayout | None = None, encoder: TextEncoder | None = None, llm=None,
                 memory: MemoryStore | None = None, alpha: float = DEFAULT_ALPHA) -> None:
        self.layout = layout or HomeLayout.default()
        self.foods = FoodCatalog.load(self.layout)
        self.encoder = encoder or get_encoder(self.foods.model)
        self.grounder = Grounder(self.foods, self.encoder, alpha)
        self.recipes = RecipeCatalog(self.layout, self.foods)
        self.memory = memory or MemoryStore(self.layout.root / MEMORY_DB)
        self.llm = llm
        self.alpha = alpha

    def context(self, user: str | None, allergies=(), restrictions=(), dislikes=(), likes=(),
                req: ParsedRequest | None = None) -> tuple[RequestContext, dict]:
        """The request context: stored, per-request and stated constraints merged (allergy names validated),
        the home's available foods; also the stored profile."""
        prefs = self.memory.user(user) if user else None
        said = req or ParsedRequest(text="")
        cons = Constraints(
            allergies=normalize_allergies([*allergies, *said.allergies]) | (prefs.allergies if prefs else set()),
            restrictions={r.lower() for r in [*restrictions, *said.diets]} | (prefs.restrictions if prefs else set()),
            dislikes={d.lower() for d in [*dislikes, *said.dislikes]} | (prefs.dislikes if prefs else set()),
            likes={x.lower() for x in [*likes, *said.likes]} | (prefs.likes if prefs else set()),
            preference=self.memory.preferences(user) if user else {},
            conditions=set(said.conditions), limits=dict(said.limits))
        if "hypertension" in cons.conditions:
            cons.restrictions.add("low_sodium")
        ctx = RequestContext(self.foods, self.recipes, self.encoder, self.alpha, cons,
                             available=self.memory.available_food_ids(), emphasis=occasion_emphasis(said),
                             from_home=said.from_home, wanted=list(said.wanted))
        return ctx, (prefs.profile if prefs else {})

    def parse(self, request: str) -> ParsedRequest:
        """The request parsed once: by the LLM under a schema when one is configured, else deterministically."""
        return llm_parse_request(self.llm, request) if self.llm is not None else parse_request(request)

    def ground_intake(self, req: ParsedRequest) -> tuple[list[GroundedItem], list[str]]:
        """Stage 1 over the parsed intake, behind the food-ness gate: a mention grounded below
        ``MIN_FOOD_CONFIDENCE`` is reported as not understood instead of being logged as a random food, unless
        the food's name holds every content word of the mention ("chapatis" -> "Bread, chapati or roti"), which
        the encoder may score low for a word it rarely saw."""
        items = self.grounder.ground_plain(req.mentions)
        for it, im in zip(items, req.intake):
            it.mention.phrase, it.meal = im.mention.phrase, im.meal      # report what the person wrote
        passed = [it.confidence >= MIN_FOOD_CONFIDENCE or it.named for it in items]
        return ([it for it, ok in zip(items, passed) if ok],
                [it.mention.phrase for it, ok in zip(items, passed) if not ok])

    def ground(self, text: str) -> list[dict]:
        """Stage 1 for a free-text food list."""
        return [it.to_dict() for it in self.grounder.ground([parse_meal(text)])[0]]

    def food_id(self, food: str) -> str:
        """A food id as given, or the Stage 1 grounding of a food name."""
        if re.fullmatch(r"(?:sr|fdn|fndds):[\w@.]+", food.strip()):
            if food.strip() not in self.foods.pos:
                raise KeyError(f"Unknown food id {food!r}")
            return food.strip()
        items = self.grounder.ground([parse_meal(food)])[0]
        if not items:
            raise KeyError(f"No food matches {food!r}")
        return items[0].food_id

    def substitutes(self, food: str, user: str | None = None, allergies=(), k: int = 5) -> dict:
        """Stage 3 for a food id or a food name (grounded first)."""
        ctx, _ = self.context(user, allergies)
        food_id = self.food_id(food)
        subs, scope = find_substitutes(ctx, food_id, k)
        return {"seed": self.foods.food_dict(self.foods.pos[food_id]), "scope": scope, "substitutes": subs}

    def observe(self, name: str, location: str | None = None, source: str = "user") -> dict:
        """Ground an item seen in the home to a KB food and store it in the food-accessibility store."""
        items = self.grounder.ground([parse_meal(name)])[0]
        best = items[0] if items else None
        item_id = self.memory.observe(name, best.food_id if best else None, best.name if best else None,
                                      best.confidence if best else None, location, source)
        return {"item_id": item_id, "name": name, "food_id": best.food_id if best else None,
                "food_name": best.name if best else None, "confidence": round(best.confidence, 4) if best else None,
                "location": location, "source": source}

    def recommend(self, request: str, user: str | None = None, allergies=(), restrictions=(), dislikes=(), likes=(),
                  profile: Profile | None = None, k_foods: int = 5, k_recipes: int = 3, record: bool = True,
                  hour: float | None = None, day: str | None = None, variety: bool = True) -> dict:
        """Answer one request: every meal it asks for (the second conditioned on the first), as JSON.

        ``variety``: near-equal foods and recipes are drawn with a seed of the user, the request and the ``day``
        (default today), so the same question gets the same answer that day and other questions other good ones;
        ``False`` gives the plain score order."""
        t0 = time.perf_counter()
        req = self.parse(request)
        if req.hour_now is not None:          # "it's 3pm": the person's own clock picks the next meal
            hour = req.hour_now
        ctx, stored = self.context(user, allergies, restrictions, dislikes, likes, req)
        if variety:
            ctx.variety_seed = request_seed(user or "", " ".join(request.lower().split()),
                                            day or datetime.date.today().isoformat())
        profile = self.profile(profile, stored, ctx.cons)
        if profile.condition != "none":                 # a stored or given condition is a constraint too
            ctx.cons.conditions.add(profile.condition)
            if profile.condition == "hypertension":
                ctx.cons.restrictions.add("low_sodium")
        grounded, unknown = self.ground_intake(req)                                           # Stage 1
        intake_now = totals(grounded) if grounded else {}
        stored_intake, stored_meals = self.memory.intake_on(user) if user else ({}, [])
        intake = {k: stored_intake.get(k, 0.0) + intake_now.get(k, 0.0) for k in set(stored_intake) | set(intake_now)}
        eaten = list(dict.fromkeys(stored_meals + req.eaten_meals + self.unlabelled_meal(req, grounded, hour)))
        ctx.eaten_rows = [self.foods.pos[it.food_id] for it in grounded]
        ctx.eaten_families = {int(self.foods.family[i]) for i in ctx.eaten_rows}
        ctx.eaten_group_grams = sum((self.foods.groups[self.foods.pos[it.food_id]] * float(it.grams) for it in grounded),
                                    np.zeros(self.foods.groups.shape[1]))
        meals = []
        for wanted, course in asked_courses(req):
            target = (llm_meal_target(self.llm, profile, intake, eaten, wanted) if self.llm is not None
                      else meal_target(profile, intake, eaten, wanted, hour))                   # gap analysis
            target.course = course
            target = asked_target(target, ctx.emphasis, req.limits)
            if req.occasion == "post-workout":
                target.reasons.append(POST_WORKOUT_REASON)
            plain: list[int] = []                  # what Stage 2 shows without its draw: Stage 4's anchors
            foods = rank_foods(ctx, target, k_foods, plain_out=plain, plain_k=ANCHOR_FOODS)    # Stage 2
            subs, scope = (find_substitutes(ctx, foods[0]["food_id"], 3, edible_only=True) if foods
                           else ([], "none"))                                                  # Stage 3
            comp = rank_recipes(ctx, [self.foods.pos[f["food_id"]] for f in foods], target, k_recipes,  # Stage 4
                                anchor_rows=plain)
            meals.append({"meal": target.meal, "course": course, "target": target.to_dict(), "foods": foods,
                          "substitutes": {"for": foods[0]["food_id"] if foods else None, "scope": scope, "items": subs},
                          **{k: comp.get(k) for k in ("recipes", "tier", "tier_index", "relaxed", "reason")}})
            intake = plus_meal(intake, comp["recipes"])          # the next meal is conditioned on this one
            ctx.eaten_families |= {int(self.foods.family[self.foods.pos[f["food_id"]]]) for f in foods}
            ctx.eaten_group_grams = ctx.eaten_group_grams + sum(     # the plate just suggested, ~100 g a food
                (self.foods.groups[self.foods.pos[f["food_id"]]] * SUGGESTED_GRAMS for f in foods), 0.0)
            eaten.append(target.meal)
        if user and record:
            self.remember(user, req, grounded, meals, eaten)
        answer = {"request": request, "user": user, "language": req.language, "parsed": req.to_dict(),
                  "constraints": ctx.cons.to_dict(),
                  "intake": {"items": [it.to_dict() | {"meal": it.meal} for it in grounded], "not_understood": unknown,
                             "totals": {k: round(v, 1) for k, v in intake_now.items()},
                             "today_totals": {k: round(v, 1) for k, v in intake.items()}},
                  "meals": meals, **{k: meals[0][k] for k in ("target", "foods", "substitutes", "recipes", "tier",
                                                               "tier_index")},
                  "relaxed": meals[0]["relaxed"] or [], "not_understood": req.not_understood + unknown,
                  "notes": req.notes, "retrieval": self.foods.mode,
                  "timing_ms": {"total": round(1000 * (time.perf_counter() - t0), 2)}}
        answer["explanation"] = explain(answer)
        return answer

    def profile(self, given: Profile | None, stored: dict, cons: Constraints) -> Profile:
        """The profile for the gap analysis: given, else stored; stated conditions and diets added to it."""
        profile = given or Profile(**{k: v for k, v in stored.items() if k in Profile.__dataclass_fields__})
        for cond in ("diabetes", "hypertension", "obesity"):          # one condition shapes the energy split
            if cond in cons.conditions and profile.condition == "none":
                profile.condition = cond
        extra = cons.restrictions & {"low_sodium", "low_sugar"}
        profile.restrictions = sorted(set(profile.restrictions) | extra)
        return profile

    @staticmethod
    def unlabelled_meal(req: ParsedRequest, grounded: list[GroundedItem], hour: float | None) -> list[str]:
        """Food eaten with no meal named belongs to the meal before the one asked for (or before the clock's).

        In the morning, with no meal asked, a meal's worth of food (``BREAKFAST_EATEN_KCAL``) is that morning's
        breakfast and the next meal is lunch: eggs and toast logged at 10:20 had been answered with another
        breakfast. Less than that (a coffee, a banana) is before breakfast, which is still to come."""
        loose = [it for it in grounded if it.meal is None]
        if not loose:
            return []
        hour = hour if hour is not None else _hour_now()
        asked = req.meals[0] if req.meals else meal_by_clock(hour)
        if not req.meals and asked == "breakfast" and totals(loose)["energy_kcal"] >= BREAKFAST_EATEN_KCAL:
            for it in loose:
                it.meal = "breakfast"
            return ["breakfast"]
        if asked in MEAL_ORDER[:3]:
            before = MEAL_ORDER.index(asked) - 1
            meal = MEAL_ORDER[before] if before >= 0 else None
        else:       # before a snack it was a snack too: two coffees by 3pm are not a lunch (nor a dinner)
            meal = "snack"
        for it in grounded:
            it.meal = it.meal or meal
        return [meal] if meal else []

    def remember(self, user: str, req: ParsedRequest, grounded: list[GroundedItem], meals: list[dict],
                 eaten: list[str]) -> None:
        """What a named user said about themselves is stored; what they ate is logged for the day."""
        for kind, values in (("allergy", req.allergies), ("restriction", req.diets), ("like", req.likes),
                             ("dislike", req.dislikes)):
            if values:
                self.memory.add(user, kind, values)
        if req.conditions:
            self.memory.set_profile(user, condition=req.conditions[0])
        by_meal: dict[str | None, list[dict]] = {}
        for it in grounded:
            by_meal.setdefault(it.meal, []).append(it.to_dict())
        for meal, items in by_meal.items():
            self.memory.record_intake(user, meal, items)
        for m in meals:
            self.memory.record_offers(user, [f["food_id"] for f in m["foods"]])


def _hour_now() -> float:
    import datetime

    now = datetime.datetime.now()
    return now.hour + now.minute / 60


def plus_meal(intake: dict[str, float], recipes: list[dict]) -> dict[str, float]:
    """Today's intake plus one serving of the top recipe (how a second asked meal sees the first)."""
    if not recipes:
        return intake
    per = recipes[0]["per_serving"]
    return {k: intake.get(k, 0.0) + float(per.get(k, 0.0)) for k in set(intake) | set(per)}


def _sentence(text: str) -> str:
    """A note as a sentence of the explanation: capital first letter, closing full stop."""
    text = text.strip()
    return (text[:1].upper() + text[1:] + ("" if text.endswith((".", "!", "?", ")")) else ".")) if text else text


def explain(answer: dict) -> str:
    """A short explanation built only from the answer's own fields."""
    parts = []
    if answer["intake"]["items"]:
        eaten = ", ".join(f"{it['name']} ({it['grams']:.0f} g)" for it in answer["intake"]["items"])
        parts.append(f"You ate {eaten}: about {answer['intake']['totals'].get('energy_kcal', 0):.0f} kcal.")
    if answer["not_understood"]:
        parts.append("Not understood: " + "; ".join(f"'{x}'" for x in answer["not_understood"][:5]) + ".")
    parts += [_sentence(n) for n in answer["notes"]]
    c = answer["constraints"]
    parsed = answer["parsed"]
    said = [f"allergic to {', '.join(parsed['allergies'])}"] if parsed["allergies"] else []
    said += parsed["conditions"] + parsed["diets"]
    said += [f"avoiding {', '.join(parsed['dislikes'])}"] if parsed.get("dislikes") else []
    said = [x.replace("_", " ") for x in said]
    if said:
        parts.append("Noted: " + "; ".join(said) + ".")
    for m in answer["meals"]:
        t = m["target"]
        plan = ", ".join(dict.fromkeys([t["diet"].replace("_", "-"), *parsed.get("emphasis", []),    # "balanced,
                                        *([parsed["occasion"]] if parsed.get("occasion") == "post-workout" else [])]))
        parts.append(f"For {t.get('course') or t['meal']} the target is about {t['energy_kcal']:.0f} kcal with "
                     f"{t['protein_g']:.0f} g protein and {t['carb_g']:.0f} g carbohydrate ({plan}; sodium at most "
                     f"{t['sodium_mg_max']:.0f} mg).")
        if m["foods"]:
            parts.append("Good fits: " + ", ".join(f["name"] for f in m["foods"][:3]) + ".")
        if m["recipes"]:
            r = m["recipes"][0]
            parts.append(f"Try '{r['title']}' ({r['per_serving']['energy_kcal']:.0f} kcal per serving).")
            if m["relaxed"]:
                parts.append(f"To find recipes, relaxed: {', '.join(m['relaxed'])} (tier {m['tier']}).")
        else:
            parts.append(f"No recipe for {t.get('course') or t['meal']}: "
                         f"{m.get('reason') or 'none passed the constraints'}.")
    if c["allergies"]:
        parts.append(f"Everything shown is free of {', '.join(c['allergies']).replace('_', ' ')} "
                     "(uncertain labels excluded).")
        if {"crustacean_shellfish", "molluscs"} <= set(c["allergies"]):
            parts.append("Shellfish is read as crustaceans and molluscs (clams, mussels, oysters, scallops, squid).")
        if {"peanuts", "tree_nuts"} <= set(c["allergies"]) and "nuts" in " ".join(answer["parsed"]["allergies"]):
            parts.append("Nuts are read as tree nuts and peanuts.")
    return " ".join(parts)
