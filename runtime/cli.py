"""The ``nutri-atlas`` command line."""
from __future__ import annotations

import argparse
import json
import sys

from runtime.config import MissingInputError


def _foods_search(args: argparse.Namespace) -> int:
    from runtime.foods import FoodSearch

    hits = FoodSearch().search(args.query, k=args.k)
    if args.json:
        print(json.dumps([h.to_dict() for h in hits], indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Foods matching {args.query!r} (per 100 g)")
    for col in ("score", "food", "source", "kcal", "protein g", "fat g", "carb g", "portions"):
        table.add_column(col)
    for h in hits:
        f = h.food
        por = "; ".join(f"{p.amount:g} {p.measure} = {p.gram_weight:g} g" for p in f.portions[:4])
        table.add_row(f"{h.score:.3f}", f"{f.name}\n[dim]{f.food_id}[/dim]", f.source, f"{f.energy_kcal:g}",
                      f"{f.protein_g:g}", f"{f.fat_g:g}", f"{f.carb_g:g}", por)
    Console().print(table)
    return 0


def _data_fetch(args: argparse.Namespace) -> int:
    from assets.ingest.fetch import fetch_all, load_manifest
    from runtime.config import data_dir

    manifest = load_manifest(args.manifest)
    target = args.data_dir or data_dir()
    for line in fetch_all(manifest, target, base_url=args.base_url, only=args.only):
        print(line)
    return 0


def _bench_nutribench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evaluation.nutribench import run_nutribench, summary_table
    from runtime.config import data_dir

    data = Path(args.data) if args.data else data_dir() / "nutribench" / "nutribench_v2_dev.csv.gz"
    _, metrics, config, paths = run_nutribench(data, args.estimator, args.kb, args.limit, args.llm)
    print(summary_table(metrics))
    extra = ""
    if args.estimator == "llm":
        extra = (f"; LLM {config['llm']}: valid {100 * metrics['llm_valid_share']:.1f} %, p50 "
                 f"{metrics['llm_latency_p50_s']:.2f} s, p95 {metrics['llm_latency_p95_s']:.2f} s, "
                 f"{metrics['llm_tokens_per_s']:.1f} tokens/s")
    print(f"{metrics['meals_per_s']:.1f} meals/s; retrieval {config['retrieval']}{extra}; report {paths['report']}")
    return 0


def _recipes_show(args: argparse.Namespace) -> int:
    from runtime.recipes import RecipeStore

    try:
        r = RecipeStore().show(args.recipe_id)
    except KeyError as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(r, indent=2, default=str))
        return 0
    from rich.console import Console
    from rich.table import Table

    con = Console()
    n = r["nutrition"]
    con.print(f"[bold]{r['title']}[/bold]  ({r['recipe_id']}, {r['source']})")
    t = Table(title="Ingredient lines")
    for col in ("line", "kind", "qty", "unit", "food", "prep", "grounded food", "conf", "grams", "how"):
        t.add_column(col)
    def text(v) -> str:
        return "" if v is None or (isinstance(v, float) and v != v) else str(v)

    def num(v, fmt: str) -> str:
        return "" if v is None or (isinstance(v, float) and v != v) else format(v, fmt)

    for ln in r["lines"]:
        food = text(ln["food_name"])
        if food and not ln["grounded"]:
            food += " [red](below threshold)[/red]"
        t.add_row(ln["raw"], ln["kind"], num(ln["quantity"], "g"), text(ln["unit"]), text(ln["food"]),
                  text(ln["prep"]), food, num(ln["confidence"], ".2f"), num(ln["grams"], ".0f"), text(ln["grams_method"]))
    con.print(t)
    con.print(f"Servings: {n['servings']} ({n['servings_method']}); grounded mass {100 * n['grounded_mass_share']:.0f} %")
    con.print("Per serving: " + ", ".join(f"{k.removesuffix('_per_serving')} {n[k]:.1f}" for k in n if k.endswith("_per_serving")))
    con.print("Tags: " + ", ".join(f"{x['type']}={x['tag']} ({x['origin']})" for x in r["tags"]))
    con.print("Allergens: " + ", ".join(f"{k}: {v}" for k, v in r["allergens"].items()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nutri-atlas", description="Nutri-ATLAS: a nutrition assistant grounded in USDA data.")
    sub = p.add_subparsers(dest="command", required=True)

    foods = sub.add_parser("foods", help="look up foods in the knowledge base").add_subparsers(dest="action", required=True)
    s = foods.add_parser("search", help="best matching foods with nutrients per 100 g and portions")
    s.add_argument("query")
    s.add_argument("-k", type=int, default=5, help="how many foods (default 5)")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.set_defaults(func=_foods_search)

    data = sub.add_parser("data", help="data sets").add_subparsers(dest="action", required=True)
    f = data.add_parser("fetch", help="download the official USDA archives, verify and unpack them")
    f.add_argument("--data-dir", default=None, help="target data directory (default NUTRI_ATLAS_DATA_DIR)")
    f.add_argument("--manifest", default=None, help="JSON manifest of archives (default: the built-in USDA list)")
    f.add_argument("--base-url", default=None, help="replace each archive URL's host and folder (mirrors, tests)")
    f.add_argument("--only", action="append", default=None, help="fetch only this archive name (repeatable)")
    f.set_defaults(func=_data_fetch)
    rec = sub.add_parser("recipes", help="the recipe knowledge").add_subparsers(dest="action", required=True)
    rs = rec.add_parser("show", help="a recipe's parsed lines, grounded foods, grams, nutrition and labels")
    rs.add_argument("recipe_id")
    rs.add_argument("--json", action="store_true")
    rs.set_defaults(func=_recipes_show)

    bench = sub.add_parser("bench", help="benchmarks").add_subparsers(dest="action", required=True)
    nb = bench.add_parser("nutribench", help="nutrient estimation on a NutriBench CSV")
    nb.add_argument("--data", default=None, help="CSV with NutriBench columns (default: the dev split)")
    nb.add_argument("--estimator", choices=["deterministic", "llm"], default="deterministic")
    nb.add_argument("--kb", choices=["paper", "full"], default="full",
                    help="paper: SR Legacy + Foundation only; full: adds FNDDS")
    nb.add_argument("--limit", type=int, default=None, help="first N rows only")
    nb.add_argument("--llm", default="tiny", help="for --estimator llm: 'tiny', a .gguf path, or an "
                    "OpenAI-compatible base URL (http://host:port/v1#model)")
    nb.set_defaults(func=_bench_nutribench)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (MissingInputError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
