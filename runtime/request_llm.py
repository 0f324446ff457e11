"""The request parsed by an LLM: the same structure as the deterministic parse, under a JSON schema.

The answer is validated (schema, then the vocabularies); anything invalid falls back to
:func:`runtime.request.parse_request` and says why. What the deterministic parse found is always kept: its
allergies, conditions, diets and dislikes are merged with the LLM's, and a numeric limit the LLM also states is
the stricter of the two (a maximum the lower, a minimum the higher), so an LLM can add or tighten a constraint,
never drop or loosen one. ``evaluation/llm_fuzz.py`` feeds this path malformed and adversarial answers.
"""
from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from runtime.lexicon import ALIASES, EMPHASIS
from runtime.meal_parser import Mention
from runtime.request import IntakeMention, ParsedRequest, parse_request
from runtime.targets import CONDITIONS, MEAL_ORDER, RESTRICTIONS



class LLMIntake(BaseModel):
    model_config = ConfigDict(extra="forbid")
    phrase: str = Field(min_length=1, max_length=80)
    quantity: float | None = Field(None, ge=0, le=5000)
    unit: str | None = Field(None, max_length=20)
    meal: str | None = Field(None, pattern="^(breakfast|lunch|dinner|snack)$")


class LLMRequest(BaseModel):
    """The JSON an LLM must return for a request (validated, then checked against the vocabularies)."""

    model_config = ConfigDict(extra="forbid")
    intake: list[LLMIntake] = Field(default_factory=list, max_length=20)
    allergies: list[str] = Field(default_factory=list, max_length=10)
    conditions: list[str] = Field(default_factory=list, max_length=3)
    diets: list[str] = Field(default_factory=list, max_length=5)
    likes: list[str] = Field(default_factory=list, max_length=10)
    dislikes: list[str] = Field(default_factory=list, max_length=10)
    meals: list[str] = Field(default_factory=list, max_length=4)
    limits: dict[str, Annotated[float, Field(gt=0, le=100_000, allow_inf_nan=False)]] = Field(
        default_factory=dict, max_length=6)
    emphasis: list[str] = Field(default_factory=list, max_length=5)
    from_home: bool = False
    not_understood: list[str] = Field(default_factory=list, max_length=10)


USER_ALLERGENS = {"milk", "egg", "fish", "crustacean_shellfish", "shellfish", "tree_nuts", "peanuts", "wheat",
                  "soybeans", "sesame", "gluten"}
MAX_ANSWER_CHARS = 20_000          # far above what max_tokens allows; a longer reply is not an answer
LIMIT_KEYS = {"energy_kcal_max", "carb_g_max", "protein_g_min", "sodium_mg_max", "fat_g_max", "sugar_g_max"}


def _check_llm(ans: LLMRequest) -> None:
    bad = ([a for a in ans.allergies if a not in USER_ALLERGENS] + [c for c in ans.conditions if c not in CONDITIONS]
           + [d for d in ans.diets if d not in RESTRICTIONS] + [m for m in ans.meals if m not in MEAL_ORDER]
           + [k for k in ans.limits if k not in LIMIT_KEYS] + [e for e in ans.emphasis if e not in EMPHASIS])
    if bad:
        raise ValueError(f"values outside the vocabularies: {bad[:5]}")


def merge_limits(base: dict[str, float], llm: dict[str, float]) -> dict[str, float]:
    """The deterministic parse's limits with the LLM's: a key both state gets the stricter value (the lower
    maximum, the higher minimum); a key only one states is kept."""
    out = dict(base)
    for key, value in llm.items():
        if key not in out:
            out[key] = value
        else:
            out[key] = max(out[key], value) if key.endswith("_min") else min(out[key], value)
    return out


def _first_line(exc: Exception) -> str:
    return (str(exc).splitlines() or [type(exc).__name__])[0][:120]


def llm_parse_request(client, text: str, max_tokens: int = 400) -> ParsedRequest:
    """The request parsed by an LLM under :class:`LLMRequest`'s schema; invalid output falls back to
    :func:`parse_request` and the parse's notes say why. The deterministic parse's constraints are always kept
    and its limits win where stricter (an LLM can add or tighten a constraint, never drop or loosen one)."""
    base = parse_request(text)
    msg = [{"role": "system", "content": "Extract from the user's message, as JSON: intake (foods eaten with "
                                         "quantity, unit and meal), allergies, conditions, diets, likes, dislikes, "
                                         "meals asked for, numeric limits, emphasis, from_home, not_understood."},
           {"role": "user", "content": text}]
    call = client.chat(msg, schema=LLMRequest.model_json_schema(), max_tokens=max_tokens)
    try:
        if not call.ok:
            raise ValueError(call.error or "no answer")
        if not isinstance(call.text, str) or len(call.text) > MAX_ANSWER_CHARS:
            raise ValueError(f"answer is not text of at most {MAX_ANSWER_CHARS} characters")
        ans = LLMRequest.model_validate_json(call.text.strip())
        _check_llm(ans)
    except (ValidationError, ValueError, RecursionError) as exc:    # JSONDecodeError is a ValueError
        base.notes.append(f"LLM parse rejected ({_first_line(exc)}); deterministic parse used")
        return base
    intake = [IntakeMention(Mention(i.phrase, i.quantity, i.unit, "count" if i.quantity is not None else "none"),
                            ALIASES.get(i.phrase.lower(), i.phrase) or i.phrase, i.meal) for i in ans.intake]
    return ParsedRequest(text=text, clauses=base.clauses, intake=intake,
                         allergies=list(dict.fromkeys(base.allergies + ans.allergies)),
                         conditions=list(dict.fromkeys(base.conditions + ans.conditions)),
                         diets=list(dict.fromkeys(base.diets + ans.diets)),
                         likes=list(dict.fromkeys(base.likes + ans.likes)),
                         dislikes=list(dict.fromkeys(base.dislikes + ans.dislikes)), wanted=base.wanted,
                         meals=ans.meals, skipped_meals=base.skipped_meals,
                         unspecified_meals=base.unspecified_meals, limits=merge_limits(base.limits, ans.limits),
                         emphasis=ans.emphasis,
                         from_home=ans.from_home, not_understood=ans.not_understood, language=base.language,
                         source="llm", occasion=base.occasion)
