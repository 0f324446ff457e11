"""Nutrient estimators for meal descriptions: deterministic (Stage 1 sums) and LLM-based."""
from __future__ import annotations

import json

from runtime.grounding import Grounder, GroundedItem, totals
from runtime.meal_parser import parse_meal

OUTPUT_KEYS = ("carb_g", "protein_g", "fat_g", "energy_kcal")


def _items_summary(items: list[GroundedItem]) -> str:
    return "; ".join(f"{it.mention.phrase} -> {it.name} [{it.food_id}] {it.grams:.0f} g ({it.grams_method})"
                     for it in items)


class DeterministicEstimator:
    """Grams × per-100 g values of the best-ranked food, summed over the parsed mentions."""

    name = "deterministic"

    def __init__(self, grounder: Grounder) -> None:
        self.grounder = grounder

    def __call__(self, texts: list[str]) -> list[dict | None]:
        mentions = []
        for t in texts:
            try:
                mentions.append(parse_meal(t))
            except ValueError:
                mentions.append([])
        grounded = self.grounder.ground(mentions)
        out: list[dict | None] = []
        for items in grounded:
            if not items:
                out.append(None)         # nothing recognised: abstain (scored as -1)
                continue
            tot = totals(items)
            out.append({k: tot[k] for k in OUTPUT_KEYS} | {"items": _items_summary(items)})
        return out
