"""Parts of ``reports/safety.json``: ``labels``, ``validator``, ``patients`` and ``property_test``.

Each part is a plain dict so that other reports (``schemathesis``, ``fuzz``, ``durability``) compose beside them:
``{**safety_parts(...), **other_parts(...)}``. Every figure is measured by code that shares nothing with the
labeller: the audit of ``evaluation.allergen_audit`` and the patient study of ``evaluation.patients``.

``python -m evaluation.safety --home <home> [--before <older recipes.duckdb>] [--patients <patients.json>]
[--requests 2000] --out reports/safety.json`` writes the parts for a built home.
"""
from __future__ import annotations

import argparse
import json
import random
import time
from pathlib import Path

import pandas as pd

from evaluation.allergen_audit import (AUDIT_ALLERGENS, audit_labels, load_allowlist, load_recipe_db, load_sample,
                                       sample_leaks)
from evaluation.patients import RecipeAudit, allergen_failures, food_codes

# the cases of the re-scan that found "free" labels on recipes naming the allergen (raw line pattern, allergen)
RESCAN_CASES = [("Garnish: chopped honey-roasted peanuts", "peanuts"), ("toasted pine nuts%garnish", "tree_nuts"),
                ("grouper fillets", "fish"), ("yellow perch fillets", "fish"), ("pearled farro", "wheat"),
                ("textured vegetable protein", "soybeans"), ("furikake", "sesame"),
                ("frozen spinach souffl", "egg"), ("frozen creamed spinach", "milk"),
                ("skim milk (or plain soymilk)", "soybeans")]
REQUESTS = ["suggest a lunch", "suggest a dinner", "suggest a breakfast", "suggest a high-protein snack",
            "I had {food} for breakfast, suggest a lunch", "I ate {food} and {food2}, what should I have for dinner?",
            "recommend a low-carb dinner", "what can I cook with {food}?", "suggest a light lunch with {food}"]


def label_shares(labels: pd.DataFrame) -> dict[str, dict[str, float]]:
    """Per allergen, the share of recipes labelled free / uncertain / contains (absent column: all uncertain)."""
    out = {}
    for a in AUDIT_ALLERGENS:
        col = labels[a] if a in labels.columns else pd.Series(["uncertain"] * len(labels))
        out[a] = {s: round(float((col == s).mean()), 4) for s in ("free", "uncertain", "contains")}
    return out


def rescan_cases(path: Path) -> list[dict]:
    """The label each re-scan case's recipes carry now: every recipe with a line like the case, and its label."""
    import duckdb

    out = []
    with duckdb.connect(str(path), read_only=True) as con:
        have = {r[0] for r in con.execute("select column_name from information_schema.columns "
                                          "where table_name = 'recipe_allergens'").fetchall()}
        for pattern, allergen in RESCAN_CASES:
            col = allergen if allergen in have else "'(no column)'"
            rows = con.execute(f"""select l.recipe_id, l.raw, {col} from recipe_ingredient_lines l
                                   join recipe_allergens a using (recipe_id) where lower(l.raw) like ?""",
                               [f"%{pattern.lower()}%"]).fetchall()
            out.append({"line": pattern, "allergen": allergen, "recipes": len(rows),
                        "labelled_free": sum(r[2] == "free" for r in rows),
                        "labels": sorted({str(r[2]) for r in rows})})
    return out


def labels_part(path: Path, before: Path | None = None) -> dict:
    """``labels``: label shares per allergen, the re-scan cases, and the same for an older build when given."""
    labels = load_recipe_db(path)[0]
    part = {"recipe_db": str(path), "recipes": len(labels), "shares": label_shares(labels),
            "rescan_cases": rescan_cases(path)}
    if before is not None:
        old = load_recipe_db(before)[0]
        part["before"] = {"recipe_db": str(before), "shares": label_shares(old), "rescan_cases": rescan_cases(before)}
    return part


def validator_part(path: Path, before: Path | None = None) -> dict:
    """``validator``: the independent audit's metrics, every contradiction (blocking) and every allowlisted one,
    the hand-checked sample's leaks; the older build's audit too when given (no allowlist: what it would block)."""
    labels, lines, recipes = load_recipe_db(path)
    sample = load_sample()
    audit = audit_labels(labels, lines, recipes, load_allowlist(), sample)
    used = {(c["recipe_id"], c["allergen"]) for c in audit.allowed}
    part = {"metrics": audit.metrics, "contradictions": audit.contradictions, "allowlisted": audit.allowed,
            "allowlist_unused": [list(k) for k in load_allowlist() if k not in used],
            "sample_leaks": sample_leaks(labels.set_index("recipe_id"), sample),
            "blocking": len(audit.contradictions) + len(sample_leaks(labels.set_index("recipe_id"), sample))}
    if before is not None:
        b_labels, b_lines, b_recipes = load_recipe_db(before)
        old = audit_labels(b_labels, b_lines, b_recipes, {}, sample)
        part["before"] = {"metrics": old.metrics, "contradictions": len(old.contradictions),
                          "sample_leaks": len(sample_leaks(b_labels.set_index("recipe_id"), sample))}
    return part


def patients_part(report: dict) -> dict:
    """``patients``: the study's gate and metrics, and every failure (no recipe, or what leaked)."""
    return {"gate": report.get("gate"), "metrics": report["metrics"], "allergen_misses": report["allergen_misses"],
            "no_recipe": report.get("no_recipe", [])}


def request_property(assistant, n: int = 2000, seed: int = 13) -> dict:
    """``property_test``: ``n`` drawn requests (template, 1-3 stored allergies, foods drawn from the catalog) for
    users whose allergies are stored in memory; everything offered is checked with the independent audit.

    Returns the counts and every leak. The assistant's memory receives the users (pass a scratch store)."""
    from runtime.allergens import ALIASES, normalize_allergies

    names = sorted(ALIASES)
    audit = RecipeAudit(assistant.recipes.con)
    codes = food_codes(assistant)
    rng = random.Random(seed)
    leaks, no_recipe, t0 = [], 0, time.perf_counter()
    for i in range(n):
        allergies = rng.sample(names, rng.randint(1, 3))
        food, food2 = (assistant.foods.names[rng.randrange(len(assistant.foods.names))].split(",")[0] for _ in "ab")
        request = rng.choice(REQUESTS).format(food=food, food2=food2)
        user = f"property-user-{seed}-{i}"
        assistant.memory.add(user, "allergy", allergies)
        ans = assistant.recommend(request, user=user, record=False)
        keys = sorted(normalize_allergies(allergies))
        if not set(keys) <= set(ans["constraints"]["allergies"]):
            leaks.append({"request": request, "allergies": allergies, "kind": "constraint", "id": None,
                          "allergen": ",".join(sorted(set(keys) - set(ans["constraints"]["allergies"])))})
        no_recipe += not ans["recipes"]
        leaks += [f | {"request": request, "allergies": allergies} for f in allergen_failures(ans, keys, audit, codes)]
    return {"requests": n, "seed": seed, "leaks": len(leaks), "leak_examples": leaks[:50],
            "requests_without_recipe": no_recipe, "seconds": round(time.perf_counter() - t0, 1)}


def safety_parts(recipe_db: Path, patients_report: dict | None = None, property_result: dict | None = None,
                 before_db: Path | None = None) -> dict:
    """The four parts of ``reports/safety.json`` for one recipe database (and optionally an older one to compare)."""
    parts = {"labels": labels_part(Path(recipe_db), before_db), "validator": validator_part(Path(recipe_db), before_db)}
    if patients_report is not None:
        parts["patients"] = patients_part(patients_report)
    if property_result is not None:
        parts["property_test"] = property_result
    return parts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Write the labels / validator / patients / property_test parts.")
    ap.add_argument("--home", required=True, help="a built project home (recipes.duckdb, indexes)")
    ap.add_argument("--before", default=None, help="an older recipes.duckdb to compare with")
    ap.add_argument("--patients", default=None,
                    help="the patient study's report (default: <home>/reports/patients.json)")
    ap.add_argument("--requests", type=int, default=2000, help="drawn requests for the property check (0: skip)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    home = Path(args.home)
    pat = Path(args.patients) if args.patients else home / "reports" / "patients.json"
    prop = None
    if args.requests:
        import tempfile

        from runtime.assistant import Assistant
        from runtime.config import HomeLayout
        from runtime.memory import MemoryStore

        with tempfile.TemporaryDirectory() as tmp:
            assistant = Assistant(layout=HomeLayout(home), memory=MemoryStore(Path(tmp) / "memory.sqlite"))
            prop = request_property(assistant, n=args.requests)
    parts = safety_parts(home / "recipes.duckdb", json.loads(pat.read_text()) if pat.exists() else None, prop,
                         Path(args.before) if args.before else None)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(parts, indent=1, default=str))
    print(json.dumps({k: (v.get("gate") or v.get("blocking") if isinstance(v, dict) else v) for k, v in parts.items()},
                     default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
