"""The request parsed by an LLM: the same structure as the deterministic parse, under a JSON schema.

The answer is validated (schema, then the vocabularies); anything invalid falls back to
:func:`runtime.request.parse_request` and says why. Allergies, conditions and diets the deterministic parse
found are always kept: an LLM can add a constraint, never drop one.
"""
from __future__ import annotations

import json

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
    limits: dict[str, float] = Field(default_factory=dict)
    emphasis: list[str] = Field(default_factory=list, max_length=5)
    from_home: bool = False
    not_understood: list[str] = Field(default_factory=list, max_length=10)


USER_ALLERGENS = {"milk", "egg", "fish", "crustacean_shellfish", "shellfish", "tree_nuts", "peanuts", "wheat",
                  "soybeans", "sesame", "gluten"}
LIMIT_KEYS = {"energy_kcal_max", "carb_g_max", "protein_g_min", "sodium_mg_max", "fat_g_max", "sugar_g_max"}


def _check_llm(ans: LLMRequest) -> None:
    bad = ([a for a in ans.allergies if a not in USER_ALLERGENS] + [c for c in ans.conditions if c not in CONDITIONS]
           + [d for d in ans.diets if d not in RESTRICTIONS] + [m for m in ans.meals if m not in MEAL_ORDER]
           + [k for k in ans.limits if k not in LIMIT_KEYS] + [e for e in ans.emphasis if e not in EMPHASIS])
    if bad:
        raise ValueError(f"values outside the vocabularies: {bad[:5]}")


def llm_parse_request(client, text: str, max_tokens: int = 400) -> ParsedRequest:
    """The request parsed by an LLM under :class:`LLMRequest`'s schema; invalid output falls back to
    :func:`parse_request` and the parse's notes say why. Allergies and conditions found by the deterministic
    parse are always kept (an LLM can add a constraint, never drop one)."""
    base = parse_request(text)
    msg = [{"role": "system", "content": "Extract from the user's message, as JSON: intake (foods eaten with "
                                         "quantity, unit and meal), allergies, conditions, diets, likes, dislikes, "
                                         "meals asked for, numeric limits, emphasis, from_home, not_understood."},
           {"role": "user", "content": text}]
    call = client.chat(msg, schema=LLMRequest.model_json_schema(), max_tokens=max_tokens)
    try:
        if not call.ok:
            raise ValueError(call.error or "no answer")
        ans = LLMRequest.model_validate_json(call.text.strip())
        _check_llm(ans)
    except (ValidationError, ValueError, json.JSONDecodeError) as exc:
        base.notes.append(f"LLM parse rejected ({str(exc).splitlines()[0][:120]}); deterministic parse used")
        return base
    intake = [IntakeMention(Mention(i.phrase, i.quantity, i.unit, "count" if i.quantity is not None else "none"),
                            ALIASES.get(i.phrase.lower(), i.phrase) or i.phrase, i.meal) for i in ans.intake]
    return ParsedRequest(text=text, clauses=base.clauses, intake=intake,
                         allergies=list(dict.fromkeys(base.allergies + ans.allergies)),
                         conditions=list(dict.fromkeys(base.conditions + ans.conditions)),
                         diets=list(dict.fromkeys(base.diets + ans.diets)), likes=ans.likes, dislikes=ans.dislikes,
                         meals=ans.meals, skipped_meals=base.skipped_meals, limits=ans.limits, emphasis=ans.emphasis,
                         from_home=ans.from_home, not_understood=ans.not_understood, language=base.language,
                         source="llm")
