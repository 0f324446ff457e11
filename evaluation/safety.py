"""``reports/safety.json``: ``labels``, ``validator``, ``patients``, ``property_test``, ``schemathesis``, ``fuzz``
and ``durability``, one part each.

Each part is a plain dict. Every allergen figure is measured by code that shares nothing with the labeller: the
audit of ``evaluation.allergen_audit`` and the patient study of ``evaluation.patients``. ``schemathesis`` and
``fuzz`` come from ``evaluation.api_fuzz`` and ``evaluation.llm_fuzz`` and ``durability`` from
``evaluation.durability``; a part whose module is absent, or that fails, is recorded with its ``status`` and
``why``, never with made-up figures.

``nutri-atlas bench safety`` (and the ``safety_report`` asset of the benchmarks job) writes the whole report for
the project home; ``python -m evaluation.safety --home <home> --out <file>`` does the same for any built home.
"""
from __future__ import annotations

import argparse
import importlib
import inspect
import json
import random
import subprocess
import tempfile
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
# the code that writes the recipe allergen labels: a recipe database older than its last change has older labels
LABELLER_FILES = ("assets/recipes/allergens.py", "assets/recipes/knowledge.py", "runtime/allergens.py",
                  "runtime/lexicon.py")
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
    part = {"gate": report.get("gate"), "metrics": report["metrics"], "allergen_misses": report["allergen_misses"],
            "no_recipe": report.get("no_recipe", [])}
    if report.get("gate") is None:
        part |= {"status": "stale", "why": "the patient report predates the patient gate (no 'gate', no "
                 "'no_recipe'); rerun `nutri-atlas bench patients` with the current code"}
    return part


def request_property(assistant, n: int = 2000, seed: int = 13, progress: bool = False) -> dict:
    """``property_test``: ``n`` drawn requests (template, 1-3 stored allergies, foods drawn from the catalog) for
    users whose allergies are stored in memory; everything offered is checked with the independent audit.

    Returns the counts and every leak. The assistant's memory receives the users (pass a scratch store)."""
    from runtime.allergens import ALIASES, normalize_allergies

    names = sorted(ALIASES)
    audit = RecipeAudit(assistant.recipes.con)
    codes = food_codes(assistant)
    rng = random.Random(seed)
    leaks, no_recipe, t0 = [], 0, time.perf_counter()
    from tqdm.auto import tqdm

    for i in tqdm(range(n), desc="property requests", disable=not progress):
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


def not_run(why: str) -> dict:
    """A part that was not measured, and why."""
    return {"status": "not run", "why": why}


def optional_part(module: str, function: str, **kwargs) -> dict:
    """``module.function(**kwargs)`` (only the arguments it accepts), or a ``not run`` / ``failed`` record when
    the module is not in this checkout or the part fails."""
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name != module:
            return {"status": "failed", "why": f"{module} needs {exc.name}, which is not installed"}
        return not_run(f"{module} is not in this checkout")
    fn = getattr(mod, function, None)
    if fn is None:
        return not_run(f"{module} has no {function}()")
    params = inspect.signature(fn).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        kwargs = {k: v for k, v in kwargs.items() if k in params}
    t0 = time.perf_counter()
    try:
        part = fn(**kwargs)
    except Exception as exc:     # one failing part must not drop the others' figures; recorded, and exit 1
        return {"status": "failed", "why": f"{type(exc).__name__}: {exc}"}
    return part if "seconds" in part else {**part, "seconds": round(time.perf_counter() - t0, 1)}


def _build_info(home: Path) -> dict:
    """What was measured: the home, its files' times and the code's commit (``dirty`` with local changes)."""
    from datetime import datetime, timezone

    def mtime(p: Path):
        return datetime.fromtimestamp(p.stat().st_mtime, timezone.utc).isoformat(timespec="seconds") \
            if p.exists() else None
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              check=True).stdout.strip()
    root = Path(__file__).resolve().parents[1]
    try:
        commit, dirty = git("rev-parse", "HEAD"), bool(git("status", "--porcelain", "--untracked-files=no"))
        labeller = git("log", "-1", "--format=%h %cI", "--", *LABELLER_FILES).split()
    except (OSError, subprocess.CalledProcessError):
        commit, dirty, labeller = None, None, []
    info = {"home": str(home), "kb_written": mtime(home / "kb.duckdb"),
            "recipe_db_written": mtime(home / "recipes.duckdb"), "code_commit": commit, "code_dirty": dirty}
    if len(labeller) == 2 and info["recipe_db_written"]:
        info["labeller_changed"] = {"commit": labeller[0], "at": labeller[1]}
        if datetime.fromisoformat(info["recipe_db_written"]) < datetime.fromisoformat(labeller[1]):
            info["needs_newer_build"] = (f"recipes.duckdb ({info['recipe_db_written']}) predates the labeller's last "
                                         f"change ({labeller[0]}, {labeller[1]}): labels, validator and property_test "
                                         "measure the older labels; rematerialize `recipe_knowledge` (make run)")
    return info


def safety_report(home: Path, requests: int = 2000, patients: str = "auto", before: Path | None = None,
                  api_examples: int | None = None, fuzz_n: int = 1000, writers: int = 8, ops_per_writer: int = 10_000,
                  kills: int = 50, build_kills: int = 3, seed: int = 13, skip: tuple[str, ...] = (),
                  progress: bool = True) -> dict:
    """Every part of ``reports/safety.json`` for the built ``home`` (read only; scratch memory stores).

    ``patients``: ``report`` reads ``<home>/reports/patients.json``, ``run`` answers every patient now, ``auto``
    reads the report unless it predates the patient gate. Parts named in ``skip`` are recorded as not run."""
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout, data_dir
    from runtime.memory import MemoryStore

    home = Path(home)
    layout = HomeLayout(home)
    report: dict = {"build": _build_info(home)}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="nutri-atlas-safety-") as tmp:
        assistant = None
        if {"patients", "property_test", "schemathesis"} - set(skip):
            assistant = Assistant(layout=layout, memory=MemoryStore(Path(tmp) / "memory.sqlite"))
        for name in ("labels", "validator"):
            if name in skip:
                report[name] = not_run("skipped (--skip)")
                continue
            t = time.perf_counter()
            fn = labels_part if name == "labels" else validator_part
            report[name] = {**fn(layout.recipe_db, before), "seconds": round(time.perf_counter() - t, 1)}
        if "patients" in skip:
            report["patients"] = not_run("skipped (--skip)")
        else:
            stored = layout.reports / "patients.json"
            rep = json.loads(stored.read_text()) if stored.exists() and patients != "run" else None
            if rep is None and patients == "report":
                report["patients"] = not_run(f"{stored} does not exist; run `nutri-atlas bench patients`")
            else:
                source = str(stored)
                if rep is None or (patients == "auto" and rep.get("gate") is None):
                    from evaluation.patients import run_patient_study

                    rep = run_patient_study(assistant, data_dir() / "patients" / "diet_recommendations_dataset.csv",
                                            progress=progress)
                    source = "answered now (the stored report predates the patient gate)" if stored.exists() \
                        else "answered now"
                report["patients"] = {**patients_part(rep), "source": source}
        report["property_test"] = not_run("skipped (--skip)") if "property_test" in skip or not requests else \
            request_property(assistant, n=requests, seed=seed, progress=progress)
        report["schemathesis"] = not_run("skipped (--skip)") if "schemathesis" in skip else \
            optional_part("evaluation.api_fuzz", "schemathesis_part", assistant=assistant, seed=seed,
                          progress=progress, **({"max_examples": api_examples} if api_examples else {}))
        report["fuzz"] = not_run("skipped (--skip)") if "fuzz" in skip else \
            optional_part("evaluation.llm_fuzz", "fuzz_part", n=fuzz_n, seed=seed)
        report["durability"] = not_run("skipped (--skip)") if "durability" in skip else \
            optional_part("evaluation.durability", "durability_part", writers=writers, ops_per_writer=ops_per_writer,
                          kills=kills, build_kills=build_kills, seed=seed)
    report["seconds"] = round(time.perf_counter() - t0, 1)
    return report


def headline(report: dict) -> dict:
    """One line per part: its status, or the figure that gates it."""
    def line(name: str, part) -> str:
        if not isinstance(part, dict):
            return str(part)
        if "status" in part and part["status"] != "stale":
            return f"{part['status']}: {part.get('why', '')}"
        if name == "validator":
            return f"blocking contradictions and sample leaks: {part['blocking']}"
        if name == "patients":
            gate = part.get("gate") or {}
            return (f"gate passed {gate.get('passed')} (no recipe {gate.get('no_recipe_patients')}, leaks "
                    f"{gate.get('leak_patients')})" + (f"; {part['why']}" if part.get("status") == "stale" else ""))
        if name == "property_test":
            return f"{part['leaks']} leaks in {part['requests']} requests"
        if name == "durability":
            return (f"ok {part['ok']}: {part['ops']} writes, {part['lost_updates']} lost; {part['kills']} kills, "
                    f"{part['corrupt_reads']} corrupt reads")
        if name == "labels":
            return f"{part['recipes']} recipes; re-scan cases labelled free: " \
                   f"{sum(c['labelled_free'] for c in part['rescan_cases'])}"
        return ", ".join(f"{k} {v}" for k, v in part.items() if isinstance(v, (int, float, bool)))[:200]
    return {k: line(k, v) for k, v in report.items() if k not in ("build", "seconds")}


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The options of ``nutri-atlas bench safety`` and ``python -m evaluation.safety``."""
    ap.add_argument("--before", default=None, help="an older recipes.duckdb to compare labels and audit with")
    ap.add_argument("--patients", choices=["auto", "report", "run"], default="auto",
                    help="auto: the stored patients.json unless it predates the patient gate; run: answer now")
    ap.add_argument("--requests", type=int, default=2000, help="drawn requests for the property check (0: skip)")
    ap.add_argument("--api-examples", type=int, default=None, help="schemathesis examples per operation")
    ap.add_argument("--fuzz", type=int, default=1000, help="malformed model outputs per structured LLM call")
    ap.add_argument("--writers", type=int, default=8, help="concurrent writer processes (durability)")
    ap.add_argument("--ops", type=int, default=10_000, help="writes per writer process (durability)")
    ap.add_argument("--kills", type=int, default=50, help="killed memory writers (durability)")
    ap.add_argument("--build-kills", type=int, default=3, help="killed builds per artifact and kill point")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--skip", default="", help="comma-separated parts to record as not run")


def run_from_args(args: argparse.Namespace, home: Path, out: Path) -> int:
    """Write the report to ``out`` and print the headline; exit 1 when a part failed or a gate is not met."""
    from runtime.artifacts import write_json

    report = safety_report(home, requests=args.requests, patients=args.patients,
                           before=Path(args.before) if args.before else None, api_examples=args.api_examples,
                           fuzz_n=args.fuzz, writers=args.writers, ops_per_writer=args.ops, kills=args.kills,
                           build_kills=args.build_kills, seed=args.seed,
                           skip=tuple(p for p in args.skip.split(",") if p))
    write_json(out, report)
    if "needs_newer_build" in report["build"]:
        print(f"note: {report['build']['needs_newer_build']}")
    for k, v in headline(report).items():
        print(f"{k:14s} {v}")
    print(f"report: {out}")
    failed = [k for k, v in report.items() if isinstance(v, dict) and v.get("status") == "failed"]
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Write reports/safety.json for a built project home.")
    ap.add_argument("--home", required=True, help="a built project home (recipes.duckdb, indexes)")
    ap.add_argument("--out", default=None, help="default <home>/reports/safety.json")
    add_arguments(ap)
    args = ap.parse_args(argv)
    home = Path(args.home)
    return run_from_args(args, home, Path(args.out) if args.out else home / "reports" / "safety.json")


if __name__ == "__main__":
    raise SystemExit(main())
