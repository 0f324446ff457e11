"""Are the suggestions sensible? A blind pairwise judgement of two versions' answers to the same requests.

The request benchmark (``evaluation.requests``) checks that an answer reads the request and complies with it;
it cannot say whether "Good fits: Plum, canned, Pepper, for use on a sandwich" is something a person would eat
for lunch. This harness measures that with a judge:

1. ``answers``: a sample of request texts (``--data`` files, shuffled with ``--seed``, rows ``--start`` to
   ``--start + --n``) answered by the code on ``PYTHONPATH`` (``Assistant.recommend``, optional fixed
   ``--hours`` cycled over the rows so lunch, dinner and snack asks appear, not only the machine clock's meal);
   each answer keeps the meals, their Stage 2 foods and their Stage 4 recipe titles.
2. ``pairs``: two answer files (say, before and after a change) as blinded A/B items, the side of each version
   drawn per item; the key is written apart from the items.
3. A judge who sees only the items marks every food and recipe 1 (a sensible thing to suggest for that meal and
   that person) or 0, and prefers A, B or neither.
4. ``score``: the key un-blinds the marks: the share of foods and of recipes judged sensible per version and per
   meal, and how often each version was preferred (``--out`` a small report JSON).

What it shares with what it measures: nothing but the request texts, which come from the request benchmark's dev
sets. A sample whose judged failures were read to change the code is a tuned sample; the report says which.
"""
from __future__ import annotations

import argparse
import json
import random
import sys
from collections import defaultdict
from pathlib import Path


def sample_requests(paths: list[str], seed: int, start: int, n: int) -> list[dict]:
    rows = [json.loads(line) for p in paths for line in Path(p).read_text().splitlines() if line.strip()]
    random.Random(seed).shuffle(rows)
    return rows[start:start + n]


def answers(paths: list[str], seed: int, start: int, n: int, hours: list[float] | None) -> list[dict]:
    """The sample answered by the code on the path: meals, their foods and recipe titles."""
    from runtime.assistant import Assistant

    a = Assistant()
    out = []
    for i, r in enumerate(sample_requests(paths, seed, start, n)):
        ans = a.recommend(r["text"], hour=hours[i % len(hours)] if hours else None)
        out.append({"id": r["id"], "text": r["text"],
                    "meals": [{"meal": m["target"]["meal"], "foods": [x["name"] for x in m["foods"]],
                               "recipes": [x["title"] for x in m["recipes"]]} for m in ans["meals"]]})
    return out


def pairs(first: list[dict], second: list[dict], seed: int) -> tuple[list[dict], dict[str, str]]:
    """Blinded A/B items (``first`` and ``second`` on sides drawn per item) and the key that un-blinds them."""
    rng = random.Random(seed)
    items, key = [], {}
    for a, b in zip(first, second, strict=True):
        if a["id"] != b["id"]:
            raise ValueError(f"answer files are not aligned: {a['id']} against {b['id']}")
        swap = rng.random() < 0.5
        key[a["id"]] = "A=second" if swap else "A=first"
        left, right = (b, a) if swap else (a, b)
        items.append({"id": a["id"], "request": a["text"], "A": left["meals"], "B": right["meals"]})
    return items, key


def score(judged: list[dict], key: dict[str, str], first: list[dict], second: list[dict]) -> dict:
    """Shares of foods and recipes judged sensible, per version and meal, and the preferences."""
    answers_of = {"first": {a["id"]: a for a in first}, "second": {a["id"]: a for a in second}}
    total = {v: {"foods": [0, 0], "recipes": [0, 0]} for v in answers_of}
    by_meal: dict[tuple[str, str], list[int]] = defaultdict(lambda: [0, 0])
    preferred = {"first": 0, "second": 0, "tie": 0}
    for j in judged:
        side = {"A": "second", "B": "first"} if key[j["id"]] == "A=second" else {"A": "first", "B": "second"}
        for s, version in side.items():
            meals = answers_of[version][j["id"]]["meals"]
            food_meals = [m["meal"] for m in meals for _ in m["foods"]]
            n_recipes = sum(len(m["recipes"]) for m in meals)
            marks_f, marks_r = j[s]["foods"], j[s]["recipes"]
            if len(marks_f) != len(food_meals) or len(marks_r) != n_recipes:
                raise ValueError(f"{j['id']}: the judgement does not cover the answer's foods and recipes")
            total[version]["foods"][0] += sum(marks_f)
            total[version]["foods"][1] += len(marks_f)
            total[version]["recipes"][0] += sum(marks_r)
            total[version]["recipes"][1] += len(marks_r)
            for meal, mark in zip(food_meals, marks_f):
                by_meal[(version, meal)][0] += mark
                by_meal[(version, meal)][1] += 1
        preferred[side[j["prefer"]] if j["prefer"] in side else "tie"] += 1
    return {"items": len(judged), "preferred": preferred,
            "versions": {v: {f"{k}_sensible_share": (t[k][0] / t[k][1] if t[k][1] else None) for k in t} | {
                f"{k}_judged": t[k][1] for k in t} for v, t in total.items()},
            "foods_by_meal": {f"{v}/{m}": {"sensible": a, "judged": b} for (v, m), (a, b) in sorted(by_meal.items())}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m evaluation.suggestions", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("answers", help="answer a request sample with the code on PYTHONPATH")
    a.add_argument("--data", nargs="+", required=True)
    a.add_argument("--seed", type=int, default=26)
    a.add_argument("--start", type=int, default=0)
    a.add_argument("--n", type=int, default=60)
    a.add_argument("--hours", type=float, nargs="*", help="hours of the day cycled over the rows (default: now)")
    a.add_argument("--out", required=True)
    p = sub.add_parser("pairs", help="blinded A/B items from two answer files")
    p.add_argument("first")
    p.add_argument("second")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--items", required=True)
    p.add_argument("--key", required=True)
    s = sub.add_parser("score", help="un-blind a judgement and report")
    s.add_argument("judged")
    s.add_argument("key")
    s.add_argument("first")
    s.add_argument("second")
    s.add_argument("--label", default="")
    s.add_argument("--out")
    args = ap.parse_args(argv)
    if args.cmd == "answers":
        Path(args.out).write_text(json.dumps(answers(args.data, args.seed, args.start, args.n, args.hours), indent=1))
    elif args.cmd == "pairs":
        items, key = pairs(json.loads(Path(args.first).read_text()), json.loads(Path(args.second).read_text()),
                           args.seed)
        Path(args.items).write_text(json.dumps(items, indent=1))
        Path(args.key).write_text(json.dumps(key, indent=1))
    else:
        load = lambda p: json.loads(Path(p).read_text())  # noqa: E731
        report = {"label": args.label, **score(load(args.judged), load(args.key), load(args.first), load(args.second))}
        text = json.dumps(report, indent=1)
        if args.out:
            Path(args.out).write_text(text)
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
