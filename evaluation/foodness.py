"""Calibrate the food-ness gate: the Stage 1 confidence below which a mention is "not understood".

Positives are food phrases: the intake mentions of the request benchmark's dev part (never its test part) and a
seeded sample of NutriBench item names (so the calibration shares those names with NutriBench's ground truth);
negatives are the hand-written non-food phrases of
``evaluation/data/non_foods.txt`` (household objects, chit-chat, conditions, keyboard noise, instruction-like
labels). Both are grounded through the runtime's own Stage 1 (the same ``Grounder`` the assistant uses), and the
threshold that maximizes balanced accuracy is reported with its true- and false-acceptance rates.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from runtime.lexicon import ALIASES
from runtime.meal_parser import parse_meal

NON_FOODS = Path(__file__).parent / "data" / "non_foods.txt"


def load_non_foods(path: Path = NON_FOODS) -> list[str]:
    """The negative phrases (comments and blank lines skipped)."""
    lines = [ln.strip() for ln in Path(path).read_text().splitlines()]
    return [ln for ln in lines if ln and not ln.startswith("#")]


def food_phrases(requests_jsonl: Path, nutribench_items: list[Path], n: int = 600, seed: int = 0) -> list[str]:
    """Food phrases as people type them (the intake mentions of the request benchmark's *dev* part, English) and,
    for variety, NutriBench item names (their first two comma parts), a seeded sample up to ``n`` in all."""
    import gzip
    import json

    phrases = []
    for line in Path(requests_jsonl).read_text().splitlines():
        row = json.loads(line)
        if row["split"] == "dev" and row["language"] == "en":
            phrases += [it["mention"] for it in row["intake"]]
    names = []
    for path in nutribench_items:
        with gzip.open(path, "rt") as fh:
            for line in fh:
                for it in json.loads(line)["items"]:
                    name = re.sub(r"\*[^*]*\*|\([^)]*\)|\*", " ", it["name"])
                    names.append(" ".join(", ".join(name.split(",")[:2]).split()))
    rng = np.random.default_rng(seed)
    names = sorted(set(names))
    extra = [names[i] for i in rng.permutation(len(names))[: max(n - len(phrases), 0)]]
    return phrases + extra


def query_text(phrase: str) -> str:
    """What the assistant grounds for a phrase: the parsed mention, through the alias table."""
    try:
        mentions = parse_meal(phrase)
    except ValueError:
        return phrase
    p = mentions[0].phrase if mentions else phrase
    return ALIASES.get(p.lower().strip(), p) or p


def rates_at(pos: np.ndarray, neg: np.ndarray, threshold: float) -> dict[str, float]:
    """What a gate at ``threshold`` keeps: the share of food phrases accepted, of non-food phrases let through,
    and their balanced accuracy."""
    tpr, fpr = float((pos >= threshold).mean()), float((neg >= threshold).mean())
    return {"threshold": float(threshold), "food_accepted": tpr, "non_food_accepted": fpr,
            "balanced_accuracy": (tpr + 1 - fpr) / 2}


def calibrate(pos: np.ndarray, neg: np.ndarray) -> dict[str, float]:
    """The threshold maximizing balanced accuracy (midpoint between adjacent scores), with its rates."""
    cuts = np.unique(np.concatenate([pos, neg]))
    mids = np.concatenate([[cuts[0] - 1e-6], (cuts[:-1] + cuts[1:]) / 2, [cuts[-1] + 1e-6]])
    best = max(mids, key=lambda t: (r := rates_at(pos, neg, t))["food_accepted"] - r["non_food_accepted"])
    from sklearn.metrics import roc_auc_score

    auc = float(roc_auc_score(np.concatenate([np.ones(len(pos)), np.zeros(len(neg))]), np.concatenate([pos, neg])))
    return {**rates_at(pos, neg, best), "auc": auc, "n_food": float(len(pos)), "n_non_food": float(len(neg))}


def run_foodness(grounder, requests_jsonl: Path, nutribench_items: list[Path], n: int = 600, seed: int = 0) -> dict:
    """Ground both sets with ``grounder`` and calibrate; returns the report (metrics and the worst cases)."""
    foods, non_foods = food_phrases(requests_jsonl, nutribench_items, n, seed), load_non_foods()
    pos = np.array([float(s[0]) for s in grounder.rank_phrases([query_text(p) for p in foods], k=10)[1]])
    neg = np.array([float(s[0]) for s in grounder.rank_phrases([query_text(p) for p in non_foods], k=10)[1]])
    metrics = calibrate(pos, neg)
    t = metrics["threshold"]
    from runtime.assistant import MIN_FOOD_CONFIDENCE      # the gate the runtime applies, against the calibration

    gate = rates_at(pos, neg, MIN_FOOD_CONFIDENCE)
    rejected = sorted(((float(s), p) for p, s in zip(foods, pos) if s < t))[:20]
    accepted = sorted(((float(s), p) for p, s in zip(non_foods, neg) if s >= t), reverse=True)[:20]
    return {"metrics": metrics, "runtime_gate": gate, "retrieval": grounder.mode, "config": {"n": n, "seed": seed, "requests": str(requests_jsonl),
                                                                     "nutribench_items": [str(p) for p in nutribench_items]},
            "shares_rows_with": "the request benchmark's dev part and NutriBench's item names (positives)",
            "foods_rejected": [{"phrase": p, "score": round(s, 4)} for s, p in rejected],
            "non_foods_accepted": [{"phrase": p, "score": round(s, 4)} for s, p in accepted]}
