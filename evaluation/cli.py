"""``nutri-atlas bench …``: the benchmark commands, registered by the ``nutri_atlas.commands`` entry point."""
from __future__ import annotations

import argparse
import json
import sys
import time


def _bench_nutribench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evaluation.nutribench import DISCLOSURE, breakdown_table, error_breakdown, run_nutribench, split_label, \
        summary_table
    from runtime.config import data_dir

    data = Path(args.data) if args.data else data_dir() / "nutribench" / "nutribench_v2_dev.csv.gz"
    pred, metrics, config, paths = run_nutribench(data, args.estimator, args.kb, args.limit, args.llm,
                                                  retrieval=args.retrieval)
    print(f"{split_label(data)}, kb {args.kb}")
    print(summary_table(metrics))
    print()
    print(breakdown_table(error_breakdown(pred)))
    print()
    print(DISCLOSURE[args.kb])
    extra = ""
    if args.estimator == "llm":
        extra = (f"; LLM {config['llm']}: valid {100 * metrics['llm_valid_share']:.1f} %, p50 "
                 f"{metrics['llm_latency_p50_s']:.2f} s, p95 {metrics['llm_latency_p95_s']:.2f} s, "
                 f"{metrics['llm_tokens_per_s']:.1f} tokens/s")
    print(f"{metrics['meals_per_s']:.1f} meals/s; retrieval {config['retrieval']}{extra}; report {paths['report']}")
    return 0


def _bench_patients(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evaluation.patients import run_patient_study
    from runtime.artifacts import write_json
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout, data_dir

    path = Path(args.data) if args.data else data_dir() / "patients" / "diet_recommendations_dataset.csv"
    report = run_patient_study(Assistant(), path, limit=args.limit, progress=not args.check)
    name = "patients.json" if args.limit is None else f"patients_first{args.limit}.json"
    out = HomeLayout.default().reports / name
    write_json(out, report)
    print(json.dumps(report["metrics"], indent=2))
    print(report["table"])
    print(f"report: {out}")
    if args.check and report["metrics"]["allergen_free"] < 1.0:
        print(f"FAILED: {len(report['allergen_misses'])} allergen misses: {report['allergen_misses'][:5]}", file=sys.stderr)
        return 1
    return 0


def _bench_latency(args: argparse.Namespace) -> int:
    from evaluation.latency import run_latency_report
    from runtime.artifacts import write_json
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout

    t0 = time.perf_counter()
    a = Assistant()
    load_s = time.perf_counter() - t0
    m = run_latency_report(a, n=args.n, load_s=load_s)
    write_json(HomeLayout.default().reports / "latency.json", m)
    print(json.dumps(m, indent=2))
    return 0


def _bench_requests(args: argparse.Namespace) -> int:
    from pathlib import Path

    from rich.console import Console
    from rich.table import Table

    from evaluation.requests import DEFAULT_DATA, metric_rows, run_request_benchmark
    from runtime.artifacts import write_json
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout

    path = Path(args.data) if args.data else DEFAULT_DATA
    report = run_request_benchmark(Assistant(), path, limit=args.limit, variety=not args.no_variety)
    name = ("requests" + ("" if args.limit is None else f"_first{args.limit}")
            + ("_no_variety" if args.no_variety else "") + ".json")
    out = HomeLayout.default().reports / name
    write_json(out, report)
    if args.json:
        print(json.dumps(report, indent=2, default=str))
        return 0
    counts = ", ".join(f"{s} {n}" for s, n in report["config"]["n_rows"].items())
    table = Table(title=f"Requests: {path.name} ({counts}; sha256 {report['config']['sha256'][:12]})")
    for col, justify in (("metric", "left"), ("dev", "right"), ("test", "right"), ("target", "right"), ("met", "center")):
        table.add_column(col, justify=justify)
    for row in metric_rows(report):
        table.add_row(*row)
    console = Console()
    console.print(table)
    kinds = ", ".join(f"{k} {len(v)}" for k, v in sorted(report["failures"].items())) or "none"
    console.print(f"test failure examples (at most 30 each): {kinds}")
    console.print(f"report: {out}")
    return 0


def _bench_foodness(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evaluation.foodness import run_foodness
    from runtime.artifacts import write_json
    from runtime.config import HomeLayout, data_dir
    from runtime.stages.ground import Grounder

    from evaluation.requests import DEFAULT_DATA

    items = sorted((data_dir() / "nutribench").glob("nutribench_v2_dev_items_*.jsonl.gz"))
    report = run_foodness(Grounder.load(), Path(args.data) if args.data else DEFAULT_DATA, items, n=args.n)
    out = HomeLayout.default().reports / "foodness.json"
    write_json(out, report)
    print(json.dumps(report["metrics"], indent=2))
    g = report["runtime_gate"]
    print(f"the runtime's gate at {g['threshold']}: {g['food_accepted']:.1%} of food phrases kept, "
          f"{g['non_food_accepted']:.1%} of non-food phrases let through (balanced accuracy {g['balanced_accuracy']:.3f})")
    print(f"report: {out}")
    return 0


def _bench_recipes(args: argparse.Namespace) -> int:
    from evaluation.recipe_bench import BenchConfig, GeneratorConfig, run_recipe_bench, summary_markdown

    cfg = BenchConfig(alpha=args.alpha, margin=args.margin, split=args.split, limit=args.limit,
                      questions_path=args.questions, data_out=args.data_out, surface=args.surface,
                      food_margin=args.food_margin, food_threshold=args.food_threshold,
                      generator=GeneratorConfig(seed=args.seed, samples_per_tag=args.samples_per_tag,
                                                multi_samples_per_tag=args.multi_samples_per_tag))
    report, out = run_recipe_bench(cfg)
    print(summary_markdown(report))
    print(f"errors: {report['error_breakdown']}; {report['seconds']['answer']:.0f} s answering "
          f"({report['seconds']['per_question_ms']:.0f} ms a question); questions {report['config']['questions']}")
    print(f"report: {out}")
    return 0


def _register_recipes(bench) -> None:
    """``bench recipes``: PFoodReQ's protocol replicated on the recipe corpus (evaluation/recipe_bench.py)."""
    b = bench.add_parser("recipes", help="PFoodReQ-style recipe questions generated over the recipe database and "
                         "answered from their text: MAP@10, MAR@10, F1 overall and per domain")
    b.add_argument("--data-out", default=None, help="write the generated questions (JSON lines) here (default "
                   "<home>/reports/recipe_bench_questions_<surface>.jsonl)")
    b.add_argument("--surface", choices=["family", "phrase"], default="family",
                   help="how questions name ingredients: 'family' (default), a general word for a KB food family "
                   "('cheese', 'onions'; a recipe has it when it uses any food of the family), or 'phrase', the "
                   "phrase the build grounded to one food (at α 0 this equals the build's own matching)")
    rule = b.add_mutually_exclusive_group()
    rule.add_argument("--food-margin", type=float, default=None, help="family surface: a word names every food "
                      "within this Stage 1 score of its best (default: the rule chosen on train+valid)")
    rule.add_argument("--food-threshold", type=float, default=None, help="family surface: a word names every food "
                      "scoring at least this (default: the rule chosen on train+valid)")
    b.add_argument("--questions", default=None, help="answer this question file (JSON lines with qText and answers) "
                   "instead of generating one")
    b.add_argument("--limit", type=int, default=None, help="first N questions of the split only")
    b.add_argument("--alpha", type=float, default=None, help="α of the hybrid primitive for grounding and ranking "
                   "(0 = text-only; default the runtime's 0.5)")
    b.add_argument("--margin", type=float, default=None, help="answers within this score of the best (default 0.9)")
    b.add_argument("--seed", type=int, default=1234)
    b.add_argument("--split", choices=["train", "valid", "test"], default="test")
    b.add_argument("--samples-per-tag", type=int, default=10, help="kept single-tag samples per tag (default 10)")
    b.add_argument("--multi-samples-per-tag", type=int, default=5, help="kept AND and OR samples per tag (default 5)")
    b.set_defaults(func=_bench_recipes)


# ------------------------------------------------------------------------------------ bench api-fuzz, llm-fuzz

def _fuzz_assistant(home: str | None):
    """An assistant over a built project home, or None (the fuzz modules then use the tests' fixture home)."""
    if home is None:
        return None
    from pathlib import Path

    from runtime.assistant import Assistant
    from runtime.config import HomeLayout

    return Assistant(layout=HomeLayout(Path(home)))


def _fuzz_report(report: dict, default_name: str, out: str | None, headline: tuple[str, ...]) -> int:
    from pathlib import Path

    from runtime.artifacts import write_json
    from runtime.config import HomeLayout

    path = Path(out) if out else HomeLayout.default().reports / default_name
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, report)
    print(json.dumps({k: report[k] for k in headline}, indent=2))
    print(f"report: {path}")
    return 0


def _bench_api_fuzz(args: argparse.Namespace) -> int:
    from evaluation.api_fuzz import schemathesis_part

    report = schemathesis_part(_fuzz_assistant(args.home), max_examples=args.max_examples, seed=args.seed,
                               progress=True)
    return _fuzz_report(report, "api_fuzz.json", args.out, ("operations", "test_cases", "server_errors_5xx",
                                                            "schema_violations", "input_mismatches", "auth_failures"))


def _bench_llm_fuzz(args: argparse.Namespace) -> int:
    from evaluation.llm_fuzz import fuzz_part

    report = fuzz_part(n=args.n, seed=args.seed, assistant=_fuzz_assistant(args.home), progress=True)
    for name, part in report["calls"].items():
        print(f"{name:<9} cases {part['cases']:>5}  fallbacks {part['fallbacks']:>5}  crashes {part['crashes']}  "
              f"relaxed {part['relaxed']}  no answer {part['no_answer']}")
    return _fuzz_report(report, "llm_fuzz.json", args.out, ("cases", "fallbacks", "crashes", "relaxed", "no_answer"))


def _register_fuzz(bench) -> None:
    """``bench api-fuzz`` (schemathesis over the HTTP API) and ``bench llm-fuzz`` (hostile model output)."""
    home_help = "a built project home (default: the tests' small fixture home in a temporary folder)"
    ba = bench.add_parser("api-fuzz", help="schemathesis over the HTTP API's OpenAPI schema: 5xx, schema violations")
    ba.add_argument("--max-examples", type=int, default=200, help="examples per operation and phase (default 200)")
    ba.add_argument("--seed", type=int, default=0)
    ba.add_argument("--home", default=None, help=home_help)
    ba.add_argument("--out", default=None, help="report path (default <home>/reports/api_fuzz.json)")
    ba.set_defaults(func=_bench_api_fuzz)
    bz = bench.add_parser("llm-fuzz", help="hostile LLM replies through every structured LLM call: crashes, "
                          "fallbacks, relaxed constraints")
    bz.add_argument("-n", type=int, default=1000, help="replies per call (default 1000)")
    bz.add_argument("--seed", type=int, default=0)
    bz.add_argument("--home", default=None, help=home_help + " (for the planner's episodes)")
    bz.add_argument("--out", default=None, help="report path (default <home>/reports/llm_fuzz.json)")
    bz.set_defaults(func=_bench_llm_fuzz)


def register(sub) -> None:
    """Add ``bench nutribench|patients|latency|requests|foodness|recipes|safety|api-fuzz|llm-fuzz`` to the
    ``nutri-atlas`` subcommands."""
    bench = sub.add_parser("bench", help="benchmarks").add_subparsers(dest="action", required=True)
    nb = bench.add_parser("nutribench", help="nutrient estimation on a NutriBench CSV")
    nb.add_argument("--data", default=None, help="CSV with NutriBench columns (default: the dev split)")
    nb.add_argument("--estimator", choices=["deterministic", "llm"], default="deterministic")
    nb.add_argument("--kb", choices=["paper", "full"], default="full",
                    help="paper: SR Legacy + Foundation only (no FNDDS food or portion); full: adds FNDDS 2017-2018 "
                    "and 2021-2023, whose 2017-2018 foods and portions are the USA rows' ground truth")
    nb.add_argument("--retrieval", choices=["hybrid", "text"], default=None,
                    help="Stage 1 ranking: hybrid (text + GAT) or text only; default text for --kb paper (its GAT "
                         "vectors were trained with FNDDS foods in the graph), hybrid for --kb full")
    nb.add_argument("--limit", type=int, default=None, help="first N rows only")
    nb.add_argument("--llm", default="tiny", help="for --estimator llm: 'tiny', a .gguf path, or an "
                    "OpenAI-compatible base URL (http://host:port/v1#model)")
    nb.set_defaults(func=_bench_nutribench)
    bp = bench.add_parser("patients", help="lunch for every patient profile; allergen, carb, sodium, energy checks")
    bp.add_argument("--data", default=None, help="patients CSV (default: the data directory's copy)")
    bp.add_argument("--limit", type=int, default=None, help="first N patients (report patients_firstN.json)")
    bp.add_argument("--check", action="store_true", help="exit 1 unless every answer is allergen-free (make run)")
    bp.set_defaults(func=_bench_patients)
    bl = bench.add_parser("latency", help="end-to-end recommend latency (no LLM) and resident memory")
    bl.add_argument("-n", type=int, default=200, help="requests (default 200)")
    bl.set_defaults(func=_bench_latency)
    br = bench.add_parser("requests", help="free-text requests: intake, constraints, meals, compliance, diversity")
    br.add_argument("--data", default=None, help="annotated requests, JSON lines (default evaluation/data/requests.jsonl)")
    br.add_argument("--limit", type=int, default=None, help="first N requests of each split (report requests_firstN.json)")
    br.add_argument("--no-variety", action="store_true",
                    help="plain score order, no draw among near-equal suggestions (report requests_no_variety.json)")
    br.add_argument("--json", action="store_true", help="print the whole report as JSON instead of the table")
    br.set_defaults(func=_bench_requests)
    bf = bench.add_parser("foodness", help="calibrate the food-ness gate (food vs non-food phrases through Stage 1)")
    bf.add_argument("--data", default=None, help="annotated requests whose dev intake mentions are food phrases")
    bf.add_argument("-n", type=int, default=600, help="food phrases to sample (default 600)")
    bf.set_defaults(func=_bench_foodness)
    _register_recipes(bench)
    _register_gat_speed(bench)
    _register_safety(bench)
    _register_fuzz(bench)
    _register_llm_selection(bench)


# ------------------------------------------------------------------------------------------- bench gat-speed

def _bench_gat_speed(args: argparse.Namespace) -> int:
    from evaluation.gat_speed import VARIANTS, run_gat_speed
    from runtime.artifacts import write_json
    from runtime.config import HomeLayout, data_dir

    variants = args.variants.split(",") if args.variants else list(VARIANTS)
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        print(f"unknown variants {unknown}; choose from {list(VARIANTS)}", file=sys.stderr)
        return 2
    layout = HomeLayout.default()
    report = run_gat_speed(layout.root, data_dir(), epochs=args.epochs, variants=variants, threads=args.threads,
                           device=args.device, graph=args.graph)
    path = layout.reports / ("gat_speed.json" if args.graph == "full" else f"gat_speed_{args.graph}.json")
    write_json(path, report)
    print(f"{'variant':20} {'s/epoch':>8} {'first':>7} {'peak GB':>8} {'x stock':>8} {'90 ep. min':>10}")
    for r in report["variants"]:
        if "error" in r:
            print(f"{r['variant']:20} failed: {r['error']}")
            continue
        print(f"{r['variant']:20} {r['epoch_s']:8.1f} {r['first_epoch_s']:7.1f} {r['peak_rss_gb']:8.2f} "
              f"{r.get('speedup_vs_stock', float('nan')):8.2f} {r['projected_train_min']:10.1f}")
    print(f"report: {path}")
    return 0


def _register_gat_speed(bench) -> None:
    """``bench gat-speed``: the stock trainer against the relation-aware one on the runtime graph."""
    b = bench.add_parser("gat-speed", help="GAT seconds per epoch and peak memory, stock PyG trainer vs the fast "
                         "relation-aware one, on the full graph (reports/gat_speed.json)")
    b.add_argument("--epochs", type=int, default=4, help="epochs per variant (the first is reported as warm-up)")
    b.add_argument("--variants", default=None, help="comma-separated subset of stock,stock+sampled,relational,"
                   "relational+sampled")
    b.add_argument("--threads", type=int, default=None, help="torch threads (default: every core)")
    b.add_argument("--device", default=None, help="cpu or cuda (default cuda when available)")
    b.add_argument("--graph", choices=["full", "sample"], default="full",
                   help="full: the runtime graph; sample: the earlier 6,000-recipe, 18-nutrient graph")
    b.set_defaults(func=_bench_gat_speed)


# ---------------------------------------------------------------------------------------------- bench safety

def _bench_safety(args: argparse.Namespace) -> int:
    from evaluation.safety import run_from_args
    from runtime.config import HomeLayout

    layout = HomeLayout.default()
    return run_from_args(args, layout.root, layout.reports / "safety.json")


def _register_safety(bench) -> None:
    from evaluation.safety import add_arguments

    bs = bench.add_parser("safety", help="reports/safety.json: allergen labels and validator, patient gate, "
                          "property test, API and LLM fuzzing, durability")
    add_arguments(bs)
    bs.set_defaults(func=_bench_safety)


# ------------------------------------------------------------------------------ bench llm-selection, llm-profile

def _selection_config(args: argparse.Namespace):
    from evaluation.llm_selection import SelectionConfig

    return SelectionConfig(data_path=args.data, n_meals=args.meals, seed=args.seed, max_tokens=args.max_tokens,
                           n_threads=args.threads, n_ctx=args.n_ctx, models_dir=args.dir,
                           models=args.models.split(",") if args.models else None,
                           graph_report=args.graph_report, rec_report=args.rec_report)


def _bench_llm_selection(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evaluation.llm_selection import log_to_mlflow, run_llm_selection
    from runtime.config import HomeLayout

    layout = HomeLayout.default()
    report = run_llm_selection(_selection_config(args), layout, out_dir=Path(args.out) if args.out else None)
    print(report["table"])
    print(f"Pareto front ({', '.join(report['pareto_front']['objectives'])}): "
          f"{', '.join(report['pareto_front']['models'])}")
    for mode, v in report["modes"].items():
        print(f"{mode:18} {v['model'] or 'none: ' + v['reason']}")
    u = report["unified"]
    print(f"S_graph {u['s_graph']:.3f} ({u['graph_report']}), S_rec {u['s_rec']:.3f} ({u['rec_report']})")
    if args.mlflow:
        import mlflow

        root = layout.mlflow_dir          # the pipelines' tracker's default store: sqlite, artifacts beside it
        (root / "artifacts").mkdir(parents=True, exist_ok=True)
        mlflow.set_tracking_uri(f"sqlite:///{root / 'mlflow.db'}")
        if mlflow.get_experiment_by_name("nutri-atlas") is None:
            mlflow.create_experiment("nutri-atlas", artifact_location=(root / "artifacts").as_uri())
        mlflow.set_experiment("nutri-atlas")
        with mlflow.start_run(run_name="llm_selection") as run:
            log_to_mlflow(report, mlflow)
            print(f"MLflow run {run.info.run_id}")
    print(f"report: {report['paths']['report']}")
    return 0


def _bench_llm_profile(args: argparse.Namespace) -> int:
    from evaluation.llm_profile import profile_llm_path
    from evaluation.llm_selection import SelectionConfig, load_grounder, meal_subset
    from runtime.artifacts import write_json
    from runtime.config import HomeLayout
    from runtime.llm import tiny_model_path

    layout = HomeLayout.default()
    cfg = SelectionConfig(data_path=args.data, n_meals=args.meals, seed=args.seed, max_tokens=args.max_tokens)
    meals = meal_subset(cfg.resolved_data(), cfg.n_meals, cfg.seed).meal_description.astype(str).tolist()
    model = args.model if args.model != "tiny" else str(tiny_model_path())
    report = profile_llm_path(model, load_grounder(layout, cfg), meals, max_tokens=args.max_tokens)
    report["command"] = (f"nutri-atlas bench llm-profile --meals {args.meals} --seed {args.seed}"
                         + ("" if args.model == "tiny" else f" --model {args.model}"))
    out = layout.reports / "llm_profile.json"
    write_json(out, report)
    raw = report["raw"]
    print(f"llama.cpp raw: pp{raw['prompt_tokens']} {raw['prompt_tokens_per_s']:.0f} tok/s, "
          f"tg{raw['gen_tokens']} {raw['gen_tokens_per_s']:.1f} tok/s; load {report['load_s']:.2f} s")
    print(f"{'path':24} {'p50 s':>6} {'mean s':>7} {'prompt s':>8} {'decode s':>8} {'other s':>8} "
          f"{'pp tok/s':>8} {'gen tok/s':>9}")
    for name, p in report["paths"].items():
        print(f"{name:24} {p['latency_p50_s']:6.2f} {p['latency_mean_s']:7.2f} {p['prompt_eval_s_mean']:8.2f} "
              f"{p['decode_s_mean']:8.2f} {p['other_s_mean']:8.2f} {p['prompt_tokens_per_s']:8.0f} "
              f"{p['generation_tokens_per_s']:9.1f}")
    print("ratios: " + ", ".join(f"{k} {v:.2f}" for k, v in report["ratios"].items()))
    print(f"report: {out}")
    return 0


def _register_llm_selection(bench) -> None:
    """``bench llm-selection`` (profile every model of the folder, score, front, modes) and ``bench llm-profile``
    (where the LLM estimator's time goes, against llama.cpp's own speed)."""
    def common(b, meals: int) -> None:
        b.add_argument("--data", default=None, help="NutriBench CSV (default: the dev split)")
        b.add_argument("--meals", type=int, default=meals, help=f"size of the seeded subset (default {meals})")
        b.add_argument("--seed", type=int, default=0)
        b.add_argument("--max-tokens", type=int, default=96)

    bs = bench.add_parser("llm-selection", help="every model of the models folder over a seeded NutriBench subset: "
                          "accuracy, token rates, latency, memory, energy; S_model, S_unified, Pareto front, modes "
                          "(reports/llm_selection.json and two PNGs)")
    common(bs, 60)
    bs.add_argument("--models", default=None, help="comma-separated model names (default every model in the folder)")
    bs.add_argument("--dir", default=None, help="models folder (default $NUTRI_ATLAS_MODELS, else <home>/models)")
    bs.add_argument("--threads", type=int, default=None, help="llama.cpp threads (default every core)")
    bs.add_argument("--n-ctx", type=int, default=4096)
    bs.add_argument("--graph-report", default=None, help="HealthyFoodSubs report for S_graph (default the home's, "
                    "else evaluation/results/healthyfoodsubs_full_gat.json)")
    bs.add_argument("--rec-report", default=None, help="recipe benchmark report for S_rec (default the home's, "
                    "else evaluation/results/recipe_bench_full_gat.json)")
    bs.add_argument("--out", default=None, help="folder for the report and PNGs (default <home>/reports)")
    bs.add_argument("--mlflow", action="store_true", help="also log the figures, report and plots to MLflow")
    bs.set_defaults(func=_bench_llm_selection)
    bp = bench.add_parser("llm-profile", help="the NutriBench LLM estimator's time split (prompt, decode, the rest) "
                          "for several paths against llama.cpp's own speed on the same file (reports/llm_profile.json)")
    common(bp, 20)
    bp.add_argument("--model", default="tiny", help="'tiny' or a .gguf path")
    bp.set_defaults(func=_bench_llm_profile)


def _agent_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from evaluation.embodied import by_task, log_to_mlflow, report_name, run_embodied_benchmark, write_report
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout

    layout = HomeLayout.default()
    results, config = run_embodied_benchmark(Assistant(layout=layout), Path(args.tasks), planner=args.planner,
                                             seeds=args.seeds, llm=args.llm, episodes_dir=args.episodes,
                                             progress=not args.json)
    out = write_report(results, layout.reports / report_name(args.planner, args.seeds), config)
    if args.mlflow:
        config["mlflow_run_id"] = log_to_mlflow(results, config, out, layout.mlflow_dir)
    if args.json:
        print(out.read_text(encoding="utf-8"))
        return 0
    print((by_task(results) if args.seeds > 0 else results).table())
    print(f"{results.passed}/{results.applicable} checkpoints, {results.constraint_violations} constraint violations; "
          f"{config['episodes']} episodes in {config['total_s']:.0f} s; report {out}")
    return 0


def register_agent_bench(sub) -> None:
    """Add ``agent bench`` (the embodied benchmark) to the ``nutri-atlas agent`` subcommands."""
    from evaluation.embodied import DEFAULT_TASKS

    ab = sub.add_parser("bench", help="the embodied benchmark: every task in its simulated home, graded",
                        description="Runs the planner on every task and grades the episodes (five columns). "
                                    "--seeds N repeats every task over fault seeds 0..N-1: the task's home with "
                                    "navigation failure 0.2, missed detection 0.1, false detection 0.05.")
    ab.add_argument("--tasks", default=str(DEFAULT_TASKS), help="task file, JSON lines (default the nine tasks)")
    ab.add_argument("--planner", choices=["deterministic", "llm"], default="deterministic")
    ab.add_argument("--llm", default="tiny", help="for --planner llm: 'tiny', a .gguf path or an OpenAI-compatible URL")
    ab.add_argument("--seeds", type=int, default=0, help="fault seeds per task (0: each home as its file sets it)")
    ab.add_argument("--episodes", default=None, help="save every episode JSON into this folder")
    ab.add_argument("--mlflow", action="store_true", help="also log the metrics and report to MLflow")
    ab.add_argument("--json", action="store_true", help="print the report JSON (totals: passed, applicable, "
                    "constraint_violations)")
    ab.set_defaults(func=_agent_bench)
