"""Nutrient estimators for meal descriptions: deterministic (Stage 1 sums) and LLM-based."""
from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from runtime.stages.ground import GroundedItem, Grounder, totals
from runtime.meal_parser import parse_meal

OUTPUT_KEYS = ("carb_g", "protein_g", "fat_g", "energy_kcal")


def _items_summary(items: list[GroundedItem]) -> str:
    return "; ".join(f"{it.mention.phrase}{f' (in {it.part_of})' if it.part_of else ''} -> {it.name} "
                     f"[{it.food_id}] {it.grams:.0f} g ({it.grams_method})" for it in items)


def items_trace(items: list[GroundedItem]) -> list[dict]:
    """Per item, what the NutriBench error breakdown reads: the phrase, its food, grams and how they were found,
    whether it was grounded (and why not), and the dish it was decomposed from."""
    return [{"phrase": it.mention.phrase, "food": it.name, "food_id": it.food_id, "grams": round(it.grams, 1),
             "grams_method": it.grams_method, "score": round(it.confidence, 3), "grounded": it.grounded,
             "reason": it.reason, "part_of": it.part_of, "carb_g": round(it.nutrients.get("carb_g", 0.0), 2),
             "energy_kcal": round(it.nutrients.get("energy_kcal", 0.0), 1)} for it in items]


def ground_meals(grounder: Grounder, texts: list[str]) -> list[list[GroundedItem]]:
    """Parse and ground a batch of meal descriptions (an empty description grounds to no items), in cuisine
    mode: meals may come from any country (aliases, wet-state check, dish decomposition)."""
    mentions = []
    for t in texts:
        try:
            mentions.append(parse_meal(t))
        except ValueError:
            mentions.append([])
    return grounder.ground(mentions, cuisine=True)


class DeterministicEstimator:
    """Grams × per-100 g values of the best-ranked food, summed over the parsed mentions."""

    name = "deterministic"

    def __init__(self, grounder: Grounder) -> None:
        self.grounder = grounder

    def __call__(self, texts: list[str]) -> list[dict | None]:
        grounded = ground_meals(self.grounder, texts)
        out: list[dict | None] = []
        for items in grounded:
            if not items:
                out.append(None)         # nothing recognised: abstain (scored as -1)
                continue
            tot = totals(items)
            out.append({k: tot[k] for k in OUTPUT_KEYS} | {"items": _items_summary(items), "trace": items_trace(items)})
        return out


class NutrientAnswer(BaseModel):
    """The JSON object an LLM must return for a meal."""

    model_config = ConfigDict(extra="forbid")
    carb_g: float = Field(ge=0, le=5000)
    protein_g: float = Field(ge=0, le=5000)
    fat_g: float = Field(ge=0, le=5000)
    energy_kcal: float = Field(ge=0, le=50000)


ANSWER_SCHEMA = NutrientAnswer.model_json_schema()

SYSTEM_PROMPT = (
    "You are a nutrition analyst. Estimate the total carbohydrate, protein and fat in grams and the energy in "
    "kcal of the meal. Use the USDA reference values given (per 100 g, with household portion weights) and the "
    "amounts eaten. Answer only with a JSON object with keys carb_g, protein_g, fat_g, energy_kcal.")


def parse_answer(text: str) -> dict | None:
    """Validate an LLM answer against :class:`NutrientAnswer`; anything invalid is ``None`` (scored −1)."""
    try:
        return NutrientAnswer.model_validate_json(text.strip()).model_dump()
    except ValidationError:
        return None


def meal_prompt(meal: str, items: list[GroundedItem], max_refs: int = 3) -> list[dict]:
    """Chat messages: the meal, and for each parsed mention its amount and retrieved USDA references."""
    lines = [f"Meal: {meal}", "", "Retrieved USDA references:"]
    for it in items:
        m = it.mention
        amount = f"{m.quantity:g} {m.unit or ''}".strip() if m.quantity is not None else "unspecified amount"
        lines.append(f"- '{m.phrase}' ({amount}; about {it.grams:.0f} g by {it.grams_method}):")
        for c in it.candidates[:max_refs]:
            p = c.per_100g
            por = "; ".join(f"{q['amount']:g} {q['measure']} = {q['gram_weight']:g} g" for q in c.portions[:3])
            lines.append(f"    {c.name}: per 100 g {p['carb_g']:.1f} g carb, {p['protein_g']:.1f} g protein, "
                         f"{p['fat_g']:.1f} g fat, {p['energy_kcal']:.0f} kcal" + (f"; portions: {por}" if por else ""))
    return [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": "\n".join(lines)}]


class LLMEstimator:
    """The meal and its retrieved references in the prompt; a JSON answer under the schema's grammar."""

    name = "llm"

    def __init__(self, grounder: Grounder, client, max_tokens: int = 96, timeout_s: float = 60.0) -> None:
        self.grounder = grounder
        self.client = client
        self.max_tokens = max_tokens
        self.timeout_s = timeout_s
        self.calls: list[dict] = []

    def __call__(self, texts: list[str]) -> list[dict | None]:
        grounded = ground_meals(self.grounder, texts)
        out: list[dict | None] = []
        for text, items in zip(texts, grounded):
            call = self.client.chat(meal_prompt(text, items), schema=ANSWER_SCHEMA, max_tokens=self.max_tokens,
                                    timeout_s=self.timeout_s)
            answer = parse_answer(call.text) if call.ok else None
            self.calls.append({**call.to_dict(), "valid": answer is not None})
            out.append(None if answer is None else answer | {"items": _items_summary(items),
                                                             "trace": items_trace(items)})
        return out

    def call_stats(self) -> dict[str, float]:
        """Per-call accounting of this estimator's calls (:func:`call_stats`)."""
        return call_stats(self.calls)


def call_stats(calls: list[dict]) -> dict[str, float]:
    """Per-call accounting: latency percentiles, time to first token, tokens/s, validity."""
    import numpy as np

    if not calls:
        return {}
    total = np.array([c["total_s"] for c in calls])
    ttft = np.array([c["ttft_s"] for c in calls if c["ttft_s"] is not None] or [np.nan])
    comp = np.array([c["completion_tokens"] for c in calls])
    return {"llm_calls": float(len(calls)), "llm_valid_share": float(np.mean([c["valid"] for c in calls])),
            "llm_latency_p50_s": float(np.percentile(total, 50)), "llm_latency_p95_s": float(np.percentile(total, 95)),
            "llm_ttft_p50_s": float(np.nanpercentile(ttft, 50)),
            "llm_prompt_tokens_mean": float(np.mean([c["prompt_tokens"] for c in calls])),
            "llm_completion_tokens_mean": float(comp.mean()),
            "llm_tokens_per_s": float(comp.sum() / total.sum()) if total.sum() > 0 else float("nan")}
