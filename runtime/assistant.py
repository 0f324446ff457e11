"""The assistant: one request in, one grounded JSON answer out.

``Assistant.recommend`` follows a request through the stages: parse the request (what was eaten, which meal is
wanted, emphasis such as "high-protein", whether to use what is in the kitchen) → Stage 1 grounding of the
intake → gap analysis (``runtime/targets.py``) → Stage 2 foods → Stage 3 substitutes of the top food →
Stage 4 recipes with the relaxation cascade → explanation. Allergies (stored and per request) are hard filters
in every stage. Offers are written to the preference memory so ``p = chosen/offered`` learns from choices.
"""
from __future__ import annotations

import re
import time
from runtime.allergens import normalize_allergies
from runtime.config import HomeLayout
from runtime.grounding import Grounder, totals
from runtime.memory import MEMORY_DB, MemoryStore
from runtime.meal_parser import parse_meal
from runtime.stages import Constraints, FoodCatalog, RecipeCatalog
from runtime.targets import MEAL_SHARES, Profile, llm_meal_target, meal_target
from runtime.text_encoder import TextEncoder

MAX_REQUEST_CHARS = 2000
_MEALS = "|".join(MEAL_SHARES)
ASK = re.compile(r"\b(?:suggest|recommend|what (?:should|can|could) i (?:eat|have|make|cook)|give me|ideas? for|"
                 r"plan)\b", re.IGNORECASE)
WANTED_MEAL = re.compile(rf"\b({_MEALS})\b", re.IGNORECASE)
ATE_MEAL = re.compile(rf"\bfor ({_MEALS})\b", re.IGNORECASE)
ATE_LEAD = re.compile(r"^\s*(?:today\s+)?(?:i(?:'ve| have)?\s+(?:had|ate|eaten|just had|just ate)|i had|"
                      r"this morning i had|earlier i had)\s+", re.IGNORECASE)
EMPHASIS = {"high-protein": r"high[- ]protein|protein[- ]rich|more protein", "low-carb": r"low[- ]carb",
            "high-fiber": r"high[- ]fib(?:er|re)", "low-fat": r"low[- ]fat", "light": r"\blight\b|low[- ]cal"}
FROM_HOME = re.compile(r"\b(?:kitchen|fridge|pantry|at home|i have|we have|in the house|grab)\b", re.IGNORECASE)


def parse_request(text: str) -> dict:
    """Split a request into the eaten part, the eaten meal, the wanted meal, emphasis and the home flag."""
    if not text or not text.strip():
        raise ValueError("Empty request: say what you ate and what to suggest, e.g. 'I had oatmeal, suggest a lunch'.")
    if len(text) > MAX_REQUEST_CHARS:
        raise ValueError(f"Request too long ({len(text)} characters; at most {MAX_REQUEST_CHARS}).")
    m = ASK.search(text)
    eaten_part, ask_part = (text[: m.start()], text[m.start():]) if m else ("", text)
    if not m and ATE_LEAD.search(text):
        eaten_part, ask_part = text, ""
    ate = ATE_MEAL.search(eaten_part)
    wanted = WANTED_MEAL.search(ask_part)
    eaten = ATE_LEAD.sub("", eaten_part)
    eaten = ATE_MEAL.sub(" ", eaten).strip(" ,.;:and")
    return {"eaten_text": eaten, "eaten_meal": ate.group(1).lower() if ate else None,
            "meal": wanted.group(1).lower() if wanted else None,
            "emphasis": [k for k, rx in EMPHASIS.items() if re.search(rx, ask_part or text, re.IGNORECASE)],
            "from_home": bool(FROM_HOME.search(ask_part or text))}


def adjust_for_emphasis(target, emphasis: list[str]):
    """Requested emphasis moves the target (documented multipliers; the diet's carbohydrate band stays)."""
    if "high-protein" in emphasis:
        target.protein_g *= 1.5
        target.reasons.append("high-protein request: protein target × 1.5")
    if "low-carb" in emphasis and target.diet != "low_carb":
        target.carb_g *= 0.6
        target.reasons.append("low-carb request: carbohydrate target × 0.6")
    if "high-fiber" in emphasis:
        target.fiber_g *= 1.5
        target.reasons.append("high-fiber request: fibre target × 1.5")
    if "low-fat" in emphasis:
        target.fat_g *= 0.6
        target.reasons.append("low-fat request: fat target × 0.6")
    if "light" in emphasis:
        target.energy_kcal *= 0.75
        target.reasons.append("light request: energy target × 0.75")
    return target


class Assistant:
    """Loads every artifact once (read-only) and serves requests; thread-safe for concurrent readers."""

    def __init__(self, layout: HomeLayout | None = None, encoder: TextEncoder | None = None, llm=None,
                 memory: MemoryStore | None = None, alpha: float = 0.5) -> None:
        self.layout = layout or HomeLayout.default()
        self.grounder = Grounder(layout=self.layout, encoder=encoder, alpha=alpha)
        self.encoder = self.grounder.encoder
        self.foods = FoodCatalog(self.grounder)
        self.recipes = RecipeCatalog(self.layout, self.foods)
        self.memory = memory or MemoryStore(self.layout.root / MEMORY_DB)
        self.llm = llm
        self.alpha = alpha

    # ------------------------------------------------------------------ building blocks

    def constraints(self, user: str | None, allergies=(), restrictions=(), dislikes=(), likes=()) -> tuple[Constraints, dict]:
        """Stored and per-request constraints merged; per-request allergies are validated."""
        prefs = self.memory.user(user) if user else None
        allergies_set = normalize_allergies(allergies) | (prefs.allergies if prefs else set())
        cons = Constraints(allergies=allergies_set,
                           restrictions={r.lower() for r in restrictions} | (prefs.restrictions if prefs else set()),
                           dislikes={d.lower() for d in dislikes} | (prefs.dislikes if prefs else set()),
                           likes={x.lower() for x in likes} | (prefs.likes if prefs else set()))
        return cons, (prefs.profile if prefs else {})

    def ground(self, text: str) -> list[dict]:
        """Stage 1 for a free-text food list."""
        return [it.to_dict() for it in self.grounder.ground([parse_meal(text)])[0]]

    def substitutes(self, food: str, user: str | None = None, allergies=(), k: int = 5) -> dict:
        """Stage 3 for a food id or a food name (grounded first)."""
        cons, _ = self.constraints(user, allergies)
        if re.fullmatch(r"(?:sr|fdn|fndds):[\w@.]+", food.strip()):
            if food.strip() not in self.foods.pos:
                raise KeyError(f"Unknown food id {food!r}")
            food_id = food.strip()
        else:
            items = self.grounder.ground([parse_meal(food)])[0]
            if not items:
                raise KeyError(f"No food matches {food!r}")
            food_id = items[0].food_id
        available = self.memory.available_food_ids()
        subs, scope = self.foods.substitutes(food_id, cons, k, available, self.alpha)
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

    # ------------------------------------------------------------------ the full request

    def recommend(self, request: str, user: str | None = None, allergies=(), restrictions=(), dislikes=(), likes=(),
                  profile: Profile | None = None, k_foods: int = 5, k_recipes: int = 3,
                  record: bool = True) -> dict:
        """Answer one request. Returns the JSON-ready answer (intake, target, foods, substitutes, recipes, tier)."""
        t0 = time.perf_counter()
        req = parse_request(request)
        cons, stored_profile = self.constraints(user, allergies, restrictions, dislikes, likes)
        if profile is None:
            profile = Profile(**{k: v for k, v in stored_profile.items() if k in Profile.__dataclass_fields__})
        profile.restrictions = sorted(set(profile.restrictions) | (cons.restrictions & {"low_sodium", "low_sugar"}))
        grounded = []
        if req["eaten_text"]:
            try:
                grounded = self.grounder.ground([parse_meal(req["eaten_text"])])[0]
            except ValueError:
                grounded = []
        items = [it.to_dict() for it in grounded]
        intake_now = totals(grounded) if grounded else {}
        stored_intake, stored_meals = self.memory.intake_on(user) if user else ({}, [])
        intake = {k: stored_intake.get(k, 0.0) + intake_now.get(k, 0.0) for k in set(stored_intake) | set(intake_now)}
        eaten_meals = stored_meals + ([req["eaten_meal"]] if req["eaten_meal"] else [])
        if self.llm is not None:
            target = llm_meal_target(self.llm, profile, intake, eaten_meals, req["meal"])
        else:
            target = meal_target(profile, intake, eaten_meals, req["meal"])
        target = adjust_for_emphasis(target, req["emphasis"])
        if user:
            cons.preference = self.memory.preferences(user)
        available = self.memory.available_food_ids()
        t1 = time.perf_counter()
        foods = self.foods.recommend(target, self.encoder, cons, k_foods, req["emphasis"],
                                     available if req["from_home"] else None, self.alpha)
        subs, scope = ([], "none")
        if foods:
            subs, scope = self.foods.substitutes(foods[0]["food_id"], cons, 3, available, self.alpha)
        rows = [self.foods.pos[f["food_id"]] for f in foods]
        comp = self.recipes.compose(self.foods, rows, target, cons, available, k_recipes, self.alpha) if rows else \
            {"recipes": [], "tier": None, "relaxed": [], "reason": "no food passed the hard constraints"}
        t2 = time.perf_counter()
        if user and record:
            if items and req["eaten_meal"]:
                self.memory.record_intake(user, req["eaten_meal"], items)
            self.memory.record_offers(user, [f["food_id"] for f in foods])
        answer = {"request": request, "parsed": req, "user": user,
                  "constraints": {"allergies": sorted(cons.allergies), "restrictions": sorted(cons.restrictions),
                                  "dislikes": sorted(cons.dislikes), "likes": sorted(cons.likes)},
                  "intake": {"items": items, "totals": {k: round(v, 1) for k, v in intake_now.items()},
                             "today_totals": {k: round(v, 1) for k, v in intake.items()}},
                  "target": target.to_dict(), "foods": foods,
                  "substitutes": {"for": foods[0]["food_id"] if foods else None, "scope": scope, "items": subs},
                  "recipes": comp["recipes"], "tier": comp.get("tier"), "tier_index": comp.get("tier_index"),
                  "relaxed": comp.get("relaxed", []), "retrieval": self.grounder.mode,
                  "timing_ms": {"parse_ground_target": round(1000 * (t1 - t0), 2),
                                "stages": round(1000 * (t2 - t1), 2)}}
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
