"""The ``nutri-atlas`` command line.

The runtime's own commands live here (foods, recipes, recommend, serve, pantry); commands of the layers above
it (``data fetch`` from ``assets.ingest``, ``bench …`` from ``evaluation``) register themselves through the
``nutri_atlas.commands`` entry points, so ``runtime/`` imports neither.
"""
from __future__ import annotations

import argparse
import json
import sys
from importlib.metadata import entry_points

from runtime.config import MissingInputError

COMMAND_GROUP = "nutri_atlas.commands"   # entry points: ``register(subparsers)`` adding a command


def _foods_search(args: argparse.Namespace) -> int:
    from runtime.stages.ground import Grounder

    g = Grounder.load(use_gat=False)
    hits = [g.catalog.record(i) | {"score": round(score, 4)} for i, score in g.search(args.query, k=args.k)]
    if args.json:
        print(json.dumps(hits, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Foods matching {args.query!r} (per 100 g)")
    for col in ("score", "food", "source", "kcal", "protein g", "fat g", "carb g", "portions"):
        table.add_column(col)
    for f in hits:
        por = "; ".join(f"{p['amount']:g} {p['measure']} = {p['gram_weight']:g} g" for p in f["portions"][:4])
        table.add_row(f"{f['score']:.3f}", f"{f['name']}\n[dim]{f['food_id']}[/dim]", f["source"], f"{f['energy_kcal']:g}",
                      f"{f['protein_g']:g}", f"{f['fat_g']:g}", f"{f['carb_g']:g}", por)
    Console().print(table)
    return 0


def _recipes_show(args: argparse.Namespace) -> int:
    from runtime.recipe_catalog import open_recipe_db, show_recipe

    try:
        r = show_recipe(open_recipe_db(), args.recipe_id)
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


def _assistant(args: argparse.Namespace):
    from runtime.assistant import Assistant
    from runtime.llm import make_client

    return Assistant(llm=make_client(args.llm) if getattr(args, "llm", None) else None)


def _recommend(args: argparse.Namespace) -> int:
    from rich.console import Console

    from runtime.targets import Profile

    profile = None
    if any(v is not None for v in (args.age, args.sex, args.weight, args.height, args.condition, args.kcal)):
        profile = Profile(age=args.age, sex=args.sex, weight_kg=args.weight, height_cm=args.height,
                          activity=args.activity, condition=args.condition or "none", daily_energy_kcal=args.kcal,
                          restrictions=args.restriction or [])
    a = _assistant(args)
    ans = a.recommend(args.request, user=args.user, allergies=args.allergy or [], restrictions=args.restriction or [],
                      dislikes=args.dislike or [], likes=args.like or [], profile=profile, k_foods=args.k, k_recipes=args.recipes)
    if args.json:
        print(json.dumps(ans, indent=2, default=str))
        return 0
    con = Console()
    con.print(f"[bold]{ans['explanation']}[/bold]")
    for it in ans["intake"]["items"]:
        con.print(f"  ate   {it['mention']['phrase']!r} -> {it['name']} [{it['food_id']}], {it['grams']:.0f} g"
                  f" ({it['meal'] or 'meal not said'})")
    for m in ans["meals"]:
        t = m["target"]
        con.print(f"[bold]{t['meal'].capitalize()}[/bold] target ({t['diet']}): {t['energy_kcal']:.0f} kcal, "
                  f"P {t['protein_g']:.0f} g, F {t['fat_g']:.0f} g, C {t['carb_g']:.0f} g, sodium <= {t['sodium_mg_max']:.0f} mg")
        for f in m["foods"]:
            con.print(f"  food  {f['name']}  [{f['food_id']}]  score {f['score']:.3f}")
        for s in m["substitutes"]["items"]:
            con.print(f"  swap  {s['name']}  [{s['food_id']}]  ({m['substitutes']['scope']})")
        for r in m["recipes"]:
            p = r["per_serving"]
            con.print(f"  recipe {r['title']}  {p['energy_kcal']:.0f} kcal/serving, P {p['protein_g']:.0f} C "
                      f"{p['carb_g']:.0f} F {p['fat_g']:.0f}, Na {p['sodium_mg']:.0f} mg  [{r['recipe_id']}]")
        con.print(f"  tier: {m['tier']} (relaxed: {', '.join(m['relaxed'] or []) or 'nothing'})")
    con.print(f"{ans['timing_ms']['total']:.0f} ms")
    return 0


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from runtime.server import create_app

    uvicorn.run(create_app(_assistant(args)), host=args.host, port=args.port, log_level="info")
    return 0


def _pantry(args: argparse.Namespace) -> int:
    from runtime.assistant import Assistant

    a = Assistant()
    if args.action == "add":
        out = [a.observe(n, args.location, "user") for n in args.items]
    else:
        out = a.memory.available()
    print(json.dumps(out, indent=2, default=str))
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

    rec = sub.add_parser("recipes", help="the recipe knowledge").add_subparsers(dest="action", required=True)
    rs = rec.add_parser("show", help="a recipe's parsed lines, grounded foods, grams, nutrition and labels")
    rs.add_argument("recipe_id")
    rs.add_argument("--json", action="store_true")
    rs.set_defaults(func=_recipes_show)

    for ep in entry_points(group=COMMAND_GROUP):     # commands owned by other layers (data fetch, bench …)
        ep.load()(sub)

    r = sub.add_parser("recommend", help="answer a request: intake, target, foods, substitutes, recipes")
    r.add_argument("request", help="e.g. \"I had oatmeal and an apple for breakfast, suggest a lunch\"")
    r.add_argument("--user", default=None, help="user id (preference memory and intake history)")
    r.add_argument("--allergy", action="append", help="an allergy (repeatable): peanut, gluten, milk, ...")
    r.add_argument("--restriction", action="append", help="vegetarian, vegan, pescatarian, low_sodium, low_sugar")
    r.add_argument("--dislike", action="append", help="a disliked food word (repeatable)")
    r.add_argument("--like", action="append", help="a liked food word or cuisine (mexican, indian, ...; soft)")
    r.add_argument("--age", type=int)
    r.add_argument("--sex", choices=["male", "female"])
    r.add_argument("--weight", type=float, help="kg")
    r.add_argument("--height", type=float, help="cm")
    r.add_argument("--activity", default="moderate", choices=["sedentary", "moderate", "active", "very_active"])
    r.add_argument("--condition", choices=["none", "diabetes", "hypertension", "obesity"])
    r.add_argument("--kcal", type=float, help="stated daily energy target")
    r.add_argument("-k", type=int, default=5, help="foods to return")
    r.add_argument("--recipes", type=int, default=3, help="recipes to return")
    r.add_argument("--llm", default=None, help="optional LLM for the target: 'tiny', a .gguf path or a URL#model")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=_recommend)

    sv = sub.add_parser("serve", help="the HTTP API (FastAPI; docs at /docs)")
    sv.add_argument("--host", default="127.0.0.1")
    sv.add_argument("--port", type=int, default=8000)
    sv.add_argument("--llm", default=None)
    sv.set_defaults(func=_serve)

    pa = sub.add_parser("pantry", help="the food-accessibility store").add_subparsers(dest="action", required=True)
    pad = pa.add_parser("add", help="record items seen in the home")
    pad.add_argument("items", nargs="+")
    pad.add_argument("--location", default=None)
    pad.set_defaults(func=_pantry)
    pa.add_parser("list", help="items present").set_defaults(func=_pantry)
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
