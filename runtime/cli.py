"""The ``nutri-atlas`` command line.

The runtime's own commands live here (foods, recipes, recommend, serve, pantry, agent, landmarks; ``models`` is
registered by ``runtime/models.py``); commands of the layers above it (``data fetch`` from ``assets.ingest``,
``bench …`` from ``evaluation``) register themselves through the ``nutri_atlas.commands`` entry points, and
``agent`` subcommands (``agent bench`` from ``evaluation``) through ``nutri_atlas.agent_commands``, so
``runtime/`` imports neither.

Long because it is the one entry point: one small handler and one argument group per command.
"""
from __future__ import annotations

import argparse
import json
import sys
from importlib.metadata import entry_points

from runtime.config import MissingInputError

COMMAND_GROUP = "nutri_atlas.commands"   # entry points: ``register(subparsers)`` adding a command
AGENT_COMMAND_GROUP = "nutri_atlas.agent_commands"   # entry points: ``register(subparsers)`` adding ``agent X``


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
        con.print(f"[bold]{(t.get('course') or t['meal']).capitalize()}[/bold] target ({t['diet']}): {t['energy_kcal']:.0f} kcal, "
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
    """The HTTP API; a host other than loopback needs ``NUTRI_ATLAS_API_TOKEN`` (checked before anything loads)."""
    import os

    from runtime.server import API_TOKEN_ENV, check_bind, create_app

    token = os.environ.get(API_TOKEN_ENV) or None
    check_bind(args.host, token)                     # ValueError: main prints it and exits 2
    import uvicorn

    # with a token (a network-facing server) home files are read only under --home-dir; on loopback, any path
    home_dirs = args.home_dir or ([] if token else None)
    uvicorn.run(create_app(_assistant(args), token=token, home_dirs=home_dirs), host=args.host, port=args.port,
                log_level="info")
    return 0


def _pantry(args: argparse.Namespace) -> int:
    if args.action == "sessions" or getattr(args, "session", None):
        from runtime.memory import ALL_SESSIONS, MEMORY_DB, MemoryStore
        from runtime.config import HomeLayout

        mem = MemoryStore(HomeLayout.default().root / MEMORY_DB)     # no artifacts needed to read the store
        if args.action == "sessions":
            out = mem.sessions()
        else:
            session = ALL_SESSIONS if args.session == "all" else args.session
            out = mem.history(session) if args.history or session == ALL_SESSIONS else mem.available(session)
        print(json.dumps(out, indent=2, default=str))
        return 0
    from runtime.assistant import Assistant

    a = Assistant()
    if args.action == "add":
        out = [a.observe(n, args.location, "user") for n in args.items]
    else:
        out = a.memory.available()
    print(json.dumps(out, indent=2, default=str))
    return 0


# ------------------------------------------------------------------------------------------------ the agent


def _landmark_store(db: str | None, home_file: str | None, reset: bool = False):
    """The landmark database (``<home>/landmarks.sqlite`` unless ``--db``), seeded from a home file when empty."""
    from pathlib import Path

    from runtime.agent import LANDMARKS_DB, LandmarkStore, load_home
    from runtime.config import HomeLayout

    path = Path(db) if db else HomeLayout.default().root / LANDMARKS_DB
    if home_file:
        return LandmarkStore.from_home(load_home(home_file), path, reset=reset)
    return LandmarkStore(path)


def _landmarks(args: argparse.Namespace) -> int:
    from runtime.agent import UnknownLandmark

    store = _landmark_store(args.db, getattr(args, "home", None), getattr(args, "reset", False))
    try:
        if args.action == "add":
            out = store.add(args.name, args.x, args.y, args.alias or []).model_dump()
        elif args.action == "remove":
            out = {"removed": store.remove(args.name).model_dump()}
        else:
            out = [lm.model_dump() for lm in store.list()]
    except UnknownLandmark as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.action == "list" and not args.json:
        if not out:
            print(f"No landmarks in {store.path}; seed them with --home FILE or add one: "
                  "nutri-atlas landmarks add NAME --x X --y Y")
        for lm in out:
            aliases = f"  (also: {', '.join(lm['aliases'])})" if lm["aliases"] else ""
            print(f"{lm['name']:<20} x={lm['x']:>7.2f}  y={lm['y']:>7.2f}{aliases}")
        return 0
    print(json.dumps(out, indent=2))
    return 0


def _print_episode(ep) -> None:
    from rich.console import Console
    from rich.table import Table

    from runtime.agent.llm_planner import summarize

    con = Console()
    t = Table(title=f"Trace ({ep.planner} planner{', fell back: ' + ep.fallback if ep.fallback else ''})")
    for col in ("#", "skill", "args", "ok", "result / error", "s"):
        t.add_column(col)
    for st in ep.trace:
        if st.error:
            res = f"[red]{st.error.code}[/red]: {st.error.message}"
        elif st.skill == "get_detected_objects":
            res = "kept: " + ", ".join(d["label"] for d in st.result["detections"] if d["kept"])
        elif st.skill == "food_recommendation":
            res = "; ".join(f"{m['meal']}: {', '.join(r['title'] for r in m['recipes'][:2])}"
                            for m in st.result["meals"])
        else:
            res = summarize(st)
        changes = f" [dim](+{len(st.store_changes)} stored)[/dim]" if st.store_changes else ""
        t.add_row(str(st.i), st.skill, json.dumps(st.args)[:60], "yes" if st.ok else "[red]no[/red]", res + changes,
                  f"{st.duration_s:.2f}")
    con.print(t)
    if ep.answer:
        con.print(f"[bold]{ep.answer.explanation}[/bold]")


def _agent(args: argparse.Namespace) -> int:
    from pathlib import Path

    from runtime.agent import SimulatedHome, load_home
    from runtime.agent.session import Session
    from runtime.assistant import Assistant

    if not args.home and not args.robot:
        raise ValueError("agent needs --home FILE (a simulated home) or --robot tcp://127.0.0.1:PORT (a robot bridge).")
    home = load_home(args.home) if args.home else None
    landmarks = _landmark_store(args.landmarks_db, args.home)
    if args.robot:
        from runtime.agent.bridge import ZmqRobot

        robot = ZmqRobot(args.robot)
        try:
            if not landmarks.list():
                for lm in robot.landmarks():
                    landmarks.add(lm.name, lm.x, lm.y, lm.aliases)
        except RuntimeError as exc:            # RobotError / RobotUnavailable: name the endpoint
            robot.close()
            print(f"error: {exc}", file=sys.stderr)
            return 2
    else:
        robot = SimulatedHome(home, seed=args.seed)
    try:
        session = Session(Assistant(), robot, landmarks, args.request, user=args.user, planner=args.planner,
                          home=None if args.robot else home)
        if args.planner == "llm":
            from runtime.agent.llm_planner import LLMPlanner
            from runtime.llm import make_client

            episode = LLMPlanner(make_client(args.llm)).run(session)
        else:
            from runtime.agent.planner import DeterministicPlanner

            episode = DeterministicPlanner().run(session)
    finally:
        if args.robot:
            robot.close()
    if args.trace:
        print(f"trace: {episode.save(Path(args.trace))}", file=sys.stderr)
    if args.json:
        print(episode.model_dump_json(indent=2))
    else:
        _print_episode(episode)
    return 0


def _agent_replay(args: argparse.Namespace) -> int:
    from runtime.agent import Episode, load_home
    from runtime.agent.session import replay
    from runtime.assistant import Assistant

    episode = Episode.load(args.trace)
    report = replay(episode, Assistant(), home=load_home(args.home) if args.home else None)
    if args.json:
        print(report.model_dump_json(indent=2))
    else:
        for st in report.steps:
            print(f"{st.i:>3} {st.skill:<22} {'same' if st.match else 'DIFFERENT: ' + st.detail}")
        print(f"{report.matched}/{report.total} steps reproduced")
    return 0 if report.ok else 1


def _add_lookup_commands(sub) -> None:
    """``foods search`` and ``recipes show``."""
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


def _add_assistant_commands(sub) -> None:
    """``recommend`` and ``serve``."""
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

    sv = sub.add_parser("serve", help="the HTTP API (FastAPI; docs at /docs)",
                        description="Serves on 127.0.0.1 by default. Any other host needs NUTRI_ATLAS_API_TOKEN "
                                    "(at least 16 characters); with a token, writes and reads of a user's stored "
                                    "data need `Authorization: Bearer <token>`.")
    sv.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1; others need a token)")
    sv.add_argument("--port", type=int, default=8000)
    sv.add_argument("--home-dir", action="append", default=None,
                    help="a folder POST /agent may read home files from (repeatable; default: any path on "
                         "loopback, none with a token: send home_inline)")
    sv.add_argument("--llm", default=None)
    sv.set_defaults(func=_serve)


def _add_store_commands(sub) -> None:
    """``pantry`` (the food-accessibility store) and ``landmarks`` (the agent's map)."""
    pa = sub.add_parser("pantry", help="the food-accessibility store").add_subparsers(dest="action", required=True)
    pad = pa.add_parser("add", help="record items seen in the home")
    pad.add_argument("items", nargs="+")
    pad.add_argument("--location", default=None)
    pad.set_defaults(func=_pantry)
    pl = pa.add_parser("list", help="items present")
    pl.add_argument("--session", default=None, help="an agent session's items (an id from `pantry sessions`, or all)")
    pl.add_argument("--history", action="store_true", help="with --session: every item stored, removed ones too")
    pl.set_defaults(func=_pantry)
    pa.add_parser("sessions", help="the agent's food-access sessions, newest first").set_defaults(func=_pantry)

    lm = sub.add_parser("landmarks", help="the landmark database the agent navigates by").add_subparsers(
        dest="action", required=True)
    for name, text in (("list", "every landmark"), ("add", "add a landmark"), ("remove", "remove a landmark")):
        x = lm.add_parser(name, help=text)
        x.add_argument("--db", default=None, help="landmark database (default <home>/landmarks.sqlite)")
        x.add_argument("--home", default=None, help="home YAML file that seeds an empty database")
        if name == "list":
            x.add_argument("--reset", action="store_true", help="with --home: replace the database by the home's")
            x.add_argument("--json", action="store_true")
        if name in ("add", "remove"):
            x.add_argument("name", help="name (remove: a name or alias)")
        if name == "add":
            x.add_argument("--x", type=float, required=True, help="map x, metres")
            x.add_argument("--y", type=float, required=True, help="map y, metres")
            x.add_argument("--alias", action="append", help="another name (repeatable)")
        x.set_defaults(func=_landmarks)


def _add_agent_commands(sub) -> None:
    """``agent run|replay`` here; ``agent bench`` from the package that owns it (entry point)."""
    ag = sub.add_parser("agent", help="the embodied agent: one request in a (simulated) home, traced",
                        description='nutri-atlas agent "REQUEST" --home FILE [...] runs one episode; '
                                    "`agent replay TRACE` re-runs a saved one; `agent bench` runs the benchmark.")
    agsub = ag.add_subparsers(dest="agent_action", required=True)
    ar = agsub.add_parser("run", help='one episode (the default: nutri-atlas agent "REQUEST" ...)')
    ar.add_argument("request", help='e.g. "I had toast for breakfast; recommend a lunch from what is in the kitchen"')
    ar.add_argument("--home", default=None, help="home YAML file (see evaluation/embodied/homes/demo.yaml)")
    ar.add_argument("--user", default=None, help="user id (preference memory and intake history)")
    ar.add_argument("--planner", choices=["deterministic", "llm"], default="deterministic")
    ar.add_argument("--llm", default="tiny", help="for --planner llm: 'tiny', a .gguf path or an OpenAI-compatible "
                    "base URL (http://127.0.0.1:8080/v1#model, tool calling)")
    ar.add_argument("--seed", type=int, default=None, help="simulation seed (default the home file's faults.seed)")
    ar.add_argument("--robot", default=None, help="a robot bridge endpoint tcp://127.0.0.1:PORT instead of the "
                    "simulation (runtime/agent/bridge.py)")
    ar.add_argument("--landmarks-db", default=None, help="landmark database (default <home>/landmarks.sqlite)")
    ar.add_argument("--json", action="store_true", help="print the episode (trace and answer) as JSON")
    ar.add_argument("--trace", default=None, help="save the episode JSON to this file (replay it with agent replay)")
    ar.set_defaults(func=_agent)
    ap = agsub.add_parser("replay", help="re-run a saved trace's skill calls in a fresh simulated home and compare")
    ap.add_argument("trace")
    ap.add_argument("--home", default=None, help="the home to replay against (default the one saved in the trace)")
    ap.add_argument("--json", action="store_true")
    ap.set_defaults(func=_agent_replay)
    for ep in entry_points(group=AGENT_COMMAND_GROUP):     # agent commands of other layers (agent bench)
        ep.load()(agsub)


def build_parser() -> argparse.ArgumentParser:
    """The whole command line: the runtime's commands and those other layers register by entry point."""
    p = argparse.ArgumentParser(prog="nutri-atlas", description="Nutri-ATLAS: a nutrition assistant grounded in USDA data.")
    sub = p.add_subparsers(dest="command", required=True)
    _add_lookup_commands(sub)
    for ep in entry_points(group=COMMAND_GROUP):     # commands owned by other layers (data fetch, bench …)
        ep.load()(sub)
    _add_assistant_commands(sub)
    _add_store_commands(sub)
    _add_agent_commands(sub)
    from runtime.models import add_models_command

    add_models_command(sub)                          # models list|add|quantize (runtime/models.py)
    return p


def _agent_argv(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``agent "REQUEST" ...`` is ``agent run "REQUEST" ...``: insert ``run`` unless a subcommand is named."""
    if argv[:1] != ["agent"] or len(argv) < 2 or argv[1].startswith("-"):
        return argv
    sub = next(a for a in parser._subparsers._group_actions if isinstance(a, argparse._SubParsersAction))
    agent = sub.choices["agent"]
    actions = next(a for a in agent._subparsers._group_actions if isinstance(a, argparse._SubParsersAction)).choices
    return argv if argv[1] in actions else [argv[0], "run", *argv[1:]]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_agent_argv(list(sys.argv[1:] if argv is None else argv), parser))
    try:
        return args.func(args)
    except (MissingInputError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
