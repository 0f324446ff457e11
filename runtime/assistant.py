"""The assistant: one request in, one grounded JSON answer out.

``Assistant.recommend`` is the paper's pipeline: parse the request once → Stage 1 grounding of the intake →
the meal target (gap analysis, ``runtime/targets.py``) → Stage 2 foods → Stage 3 substitutes of the top food →
Stage 4 recipes under the relaxation cascade → the answer and its explanation. Allergies (stored and per
request) are hard filters in every stage. Offers are written to the preference memory so
``p = chosen/offered`` learns from choices.
"""
from __future__ import annotations

import re
import time

from runtime.allergens import normalize_allergies
from runtime.catalog import FoodCatalog
from runtime.config import HomeLayout
from runtime.context import RequestContext
from runtime.filters import Constraints
from runtime.memory import MEMORY_DB, MemoryStore
from runtime.meal_parser import parse_meal
from runtime.recipe_catalog import RecipeCatalog
from runtime.request import adjust_for_emphasis, parse_request
from runtime.stages.foods import rank_foods
from runtime.stages.ground import DEFAULT_ALPHA, Grounder, totals
from runtime.stages.recipes import rank_recipes
from runtime.stages.substitutes import find_substitutes
from runtime.targets import Profile, llm_meal_target, meal_target
from runtime.text_encoder import TextEncoder, get_encoder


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

    def context(self, user: str | None, allergies=(), restrictions=(), dislikes=(), likes=()) -> tuple[RequestContext, dict]:
        """The request context: stored and per-request constraints merged (per-request allergies validated),
        the home's available foods; also the stored profile."""
        prefs = self.memory.user(user) if user else None
        cons = Constraints(allergies=normalize_allergies(allergies) | (prefs.allergies if prefs else set()),
                           restrictions={r.lower() for r in restrictions} | (prefs.restrictions if prefs else set()),
                           dislikes={d.lower() for d in dislikes} | (prefs.dislikes if prefs else set()),
                           likes={x.lower() for x in likes} | (prefs.likes if prefs else set()),
                           preference=self.memory.preferences(user) if user else {})
        ctx = RequestContext(self.foods, self.recipes, self.encoder, self.alpha, cons,
                             available=self.memory.available_food_ids())
        return ctx, (prefs.profile if prefs else {})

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
                  profile: Profile | None = None, k_foods: int = 5, k_recipes: int = 3, record: bool = True) -> dict:
        """Answer one request. Returns the JSON-ready answer (intake, target, foods, substitutes, recipes, tier)."""
        t0 = time.perf_counter()
        req = parse_request(request)
        ctx, stored_profile = self.context(user, allergies, restrictions, dislikes, likes)
        ctx.emphasis, ctx.from_home = req.emphasis, req.from_home
        profile = profile or Profile(**{k: v for k, v in stored_profile.items() if k in Profile.__dataclass_fields__})
        profile.restrictions = sorted(set(profile.restrictions) | (ctx.cons.restrictions & {"low_sodium", "low_sugar"}))
        grounded = self.grounder.ground([req.mentions])[0]                                    # Stage 1
        intake_now = totals(grounded) if grounded else {}
        stored_intake, stored_meals = self.memory.intake_on(user) if user else ({}, [])
        intake = {k: stored_intake.get(k, 0.0) + intake_now.get(k, 0.0) for k in set(stored_intake) | set(intake_now)}
        eaten_meals = stored_meals + ([req.eaten_meal] if req.eaten_meal else [])
        target = (llm_meal_target(self.llm, profile, intake, eaten_meals, req.meal) if self.llm is not None
                  else meal_target(profile, intake, eaten_meals, req.meal))                  # gap analysis
        target = adjust_for_emphasis(target, req.emphasis)
        t1 = time.perf_counter()
        foods = rank_foods(ctx, target, k_foods)                                              # Stage 2
        subs, scope = find_substitutes(ctx, foods[0]["food_id"], 3) if foods else ([], "none")  # Stage 3
        comp = rank_recipes(ctx, [self.foods.pos[f["food_id"]] for f in foods], target, k_recipes)  # Stage 4
        t2 = time.perf_counter()
        items = [it.to_dict() for it in grounded]
        if user and record:
            if items and req.eaten_meal:
                self.memory.record_intake(user, req.eaten_meal, items)
            self.memory.record_offers(user, [f["food_id"] for f in foods])
        answer = {"request": request, "parsed": req.to_dict(), "user": user, "constraints": ctx.cons.to_dict(),
                  "intake": {"items": items, "totals": {k: round(v, 1) for k, v in intake_now.items()},
                             "today_totals": {k: round(v, 1) for k, v in intake.items()}},
                  "target": target.to_dict(), "foods": foods,
                  "substitutes": {"for": foods[0]["food_id"] if foods else None, "scope": scope, "items": subs},
                  "recipes": comp["recipes"], "tier": comp.get("tier"), "tier_index": comp.get("tier_index"),
                  "relaxed": comp.get("relaxed", []), "retrieval": self.foods.mode,
                  "timing_ms": {"parse_ground_target": round(1000 * (t1 - t0), 2), "stages": round(1000 * (t2 - t1), 2)}}
        answer["explanation"] = explain(answer)
        answer["timing_ms"]["total"] = round(1000 * (time.perf_counter() - t0), 2)
        return answer


def explain(answer: dict) -> str:
    """A short explanation built only from the answer's own fields."""
    t = answer["target"]
    parts = []
    if answer["intake"]["items"]:
        eaten = ", ".join(f"{it['name']} ({it['grams']:.0f} g)" for it in answer["intake"]["items"])
        parts.append(f"You ate {eaten}: about {answer['intake']['totals'].get('energy_kcal', 0):.0f} kcal.")
    parts.append(f"For {t['meal']} the target is about {t['energy_kcal']:.0f} kcal with {t['protein_g']:.0f} g protein "
                 f"and {t['carb_g']:.0f} g carbohydrate ({t['diet'].replace('_', '-')}; sodium at most "
                 f"{t['sodium_mg_max']:.0f} mg).")
    if answer["foods"]:
        parts.append("Good fits: " + ", ".join(f["name"] for f in answer["foods"][:3]) + ".")
    if answer["recipes"]:
        r = answer["recipes"][0]
        parts.append(f"Try '{r['title']}' ({r['per_serving']['energy_kcal']:.0f} kcal per serving).")
        if answer["relaxed"]:
            parts.append(f"To find recipes, relaxed: {', '.join(answer['relaxed'])} (tier {answer['tier']}).")
    if answer["constraints"]["allergies"]:
        parts.append(f"Everything shown is free of {', '.join(answer['constraints']['allergies'])} "
                     "(uncertain labels excluded).")
    return " ".join(parts)
