"""Read a request once: what was eaten (as food mentions), at which meal, which meal is wanted, emphasis
such as "high-protein", and whether to use what the home has."""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field

from runtime.meal_parser import Mention, parse_meal
from runtime.targets import MEAL_SHARES, MealTarget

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


@dataclass
class ParsedRequest:
    """The request as the stages read it."""

    eaten_text: str
    eaten_meal: str | None
    meal: str | None
    emphasis: list[str]
    from_home: bool
    mentions: list[Mention] = field(default_factory=list)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["mentions"] = [m.to_dict() for m in self.mentions]
        return d


def parse_request(text: str) -> ParsedRequest:
    """Split a request into the eaten part (parsed into mentions), the eaten meal, the wanted meal, emphasis
    and the home flag."""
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
    try:
        mentions = parse_meal(eaten) if eaten else []
    except ValueError:
        mentions = []
    return ParsedRequest(eaten_text=eaten, eaten_meal=ate.group(1).lower() if ate else None,
                         meal=wanted.group(1).lower() if wanted else None,
                         emphasis=[k for k, rx in EMPHASIS.items() if re.search(rx, ask_part or text, re.IGNORECASE)],
                         from_home=bool(FROM_HOME.search(ask_part or text)), mentions=mentions)


def adjust_for_emphasis(target: MealTarget, emphasis: list[str]) -> MealTarget:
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
