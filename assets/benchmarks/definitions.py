"""Benchmark assets: each runs a harness from ``evaluation/`` on its configured data and writes a report.

The two long benchmarks are partitioned, each partition materialized as its own run and merged by a downstream
asset that writes the report the unpartitioned benchmark wrote before (same file, same keys):

* ``healthyfoodsubs_split`` (one partition per split seed, 10 as published) -> ``healthyfoodsubs``;
* ``nutribench_<estimator>_shard`` (:data:`NUTRIBENCH_SHARDS` contiguous row ranges) -> ``nutribench_<estimator>``.

A failed split or shard is re-run alone (``--partition K``); the merge refuses missing or stale parts. Every
merged benchmark has a non-blocking check that flags a drop of its headline figures against the previous
materialization (:func:`regression_check`).
"""
from pathlib import Path
from typing import Optional

from dagster import (AllPartitionMapping, AssetCheckResult, AssetCheckSeverity, AssetDep, AssetExecutionContext,
                     AssetKey, Config, MaterializeResult, MetadataValue, StaticPartitionsDefinition, asset,
                     asset_check)
from pydantic import Field

from evaluation.nutribench import merge_nutribench_shards, run_nutribench_shard, summary_table
from resources import ArtifactStore, DataSources, MlflowTracker
from resources.compute import CpuShare

HEALTHYFOODSUBS_SPLITS = 10          # the published protocol: split seeds 0..9
NUTRIBENCH_SHARDS = 4
healthyfoodsubs_partitions = StaticPartitionsDefinition([str(s) for s in range(HEALTHYFOODSUBS_SPLITS)])
nutribench_shard_partitions = StaticPartitionsDefinition([str(k) for k in range(NUTRIBENCH_SHARDS)])


class NutriBenchConfig(Config):
    """Which rows, knowledge-base setting and LLM the NutriBench benchmark uses."""

    data_path: Optional[str] = Field(default=None, description="CSV with NutriBench columns; default the dev split.")
    kb: str = Field(default="full", description="'full' (with FNDDS) or 'paper' (SR Legacy + Foundation only).")
    limit: Optional[int] = Field(default=None, description="First N rows only (quick runs).")
    retrieval: Optional[str] = Field(default=None, description="'hybrid' or 'text'; default text for kb 'paper' "
                                     "(no FNDDS in its ranking either), hybrid for 'full'.")
    llm: str = Field(default="tiny", description="LLM estimator only: 'tiny', a .gguf path or an OpenAI-compatible URL.")


def _data_path(config: NutriBenchConfig, data: DataSources) -> Path:
    return Path(config.data_path) if config.data_path else data.root / "nutribench" / "nutribench_v2_dev.csv.gz"


def _nutribench_shard(context, config: NutriBenchConfig, data: DataSources, store: ArtifactStore,
                      estimator: str) -> MaterializeResult:
    shard = int(context.partition_key)
    summary, paths = run_nutribench_shard(_data_path(config, data), shard, NUTRIBENCH_SHARDS, estimator, config.kb,
                                          config.limit, config.llm, layout=store.layout, progress=False,
                                          retrieval=config.retrieval)
    m = summary["metrics"]
    return MaterializeResult(metadata={"rows": f"{summary['start']}:{summary['end']} of {summary['rows_total']}",
                                       "dagster/row_count": summary["end"] - summary["start"],
                                       "wall_s": summary["wall_s"], "all_carb_acc": m["all/carb_acc"],
                                       "data_sha256": summary["data_sha256"], "predictions": str(paths["predictions"])})


def _nutribench(context, config: NutriBenchConfig, data: DataSources, store: ArtifactStore,
                tracker: MlflowTracker, estimator: str) -> MaterializeResult:
    from evaluation.nutribench import file_checksum, split_label

    path = _data_path(config, data)
    with tracker.run(context) as mlflow:
        _, metrics, cfg, paths = merge_nutribench_shards(path, NUTRIBENCH_SHARDS, estimator, config.kb, config.limit,
                                                         config.llm, layout=store.layout, retrieval=config.retrieval)
        mlflow.log_params({k: str(v) for k, v in cfg.items()})
        mlflow.log_metrics({k.replace("/", "."): v for k, v in metrics.items()})
        for p in paths.values():
            mlflow.log_artifact(str(p))
        run_id = tracker.active_run_id()
    headline = {f"{g}_{n}_acc": metrics[f"{k}/{n}_acc"] for g, k in (("all", "all"), ("usa", "usa"), ("other", "non_usa"))
                for n in ("carb", "protein", "fat", "energy") if f"{k}/{n}_acc" in metrics}
    return MaterializeResult(metadata={**headline, "split": split_label(path), "meals_per_s": metrics["meals_per_s"],
                                       "dagster/row_count": int(metrics["all/rows"]), "retrieval": cfg["retrieval"],
                                       "kb": config.kb, "llm": str(cfg.get("llm")), "shards": NUTRIBENCH_SHARDS,
                                       "data_sha256": file_checksum(path),
                                       "mlflow_run_id": run_id, "report": str(paths["report"]),
                                       "summary": MetadataValue.md(summary_table(metrics))})


_NB_DEPS = ["knowledge_base", "food_text_index", "gat_embeddings"]    # hybrid retrieval reads the GAT vectors


@asset(group_name="benchmarks", deps=_NB_DEPS, partitions_def=nutribench_shard_partitions,
       description="One row shard of NutriBench with the deterministic estimator (merged by nutribench_deterministic).")
def nutribench_deterministic_shard(context: AssetExecutionContext, config: NutriBenchConfig, data: DataSources,
                                   store: ArtifactStore) -> MaterializeResult:
    return _nutribench_shard(context, config, data, store, "deterministic")


@asset(group_name="benchmarks", deps=_NB_DEPS, partitions_def=nutribench_shard_partitions,
       description="One row shard of NutriBench with the LLM estimator (merged by nutribench_llm).")
def nutribench_llm_shard(context: AssetExecutionContext, config: NutriBenchConfig, data: DataSources,
                         store: ArtifactStore) -> MaterializeResult:
    return _nutribench_shard(context, config, data, store, "llm")


@asset(group_name="benchmarks",
       deps=[AssetDep(nutribench_deterministic_shard, partition_mapping=AllPartitionMapping())],
       description="NutriBench nutrient estimation with the deterministic estimator (Stage 1 grounding): every "
                   "shard scored as one run.")
def nutribench_deterministic(context: AssetExecutionContext, config: NutriBenchConfig, data: DataSources,
                             store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    return _nutribench(context, config, data, store, tracker, "deterministic")


@asset(group_name="benchmarks", deps=[AssetDep(nutribench_llm_shard, partition_mapping=AllPartitionMapping())],
       description="NutriBench nutrient estimation with an LLM over the retrieved references (JSON-schema grammar): "
                   "every shard scored as one run.")
def nutribench_llm(context: AssetExecutionContext, config: NutriBenchConfig, data: DataSources,
                   store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    return _nutribench(context, config, data, store, tracker, "llm")


class HealthyFoodSubsConfig(Config):
    """HealthyFoodSubs protocol settings of one split; paths default to the data directory's copies."""

    pairs_path: Optional[str] = Field(default=None, description="Substitution pairs; default final_substitution_2023.csv.")
    categories_path: Optional[str] = Field(default=None, description="SR food groups; default usda/food_category.csv.")
    epochs: int = Field(default=90, description="GATv2 epochs per split (fewer for a quick or timing run).")
    device: Optional[str] = Field(default=None, description="'cpu' or 'cuda'; default cuda when available.")
    report_dir: Optional[str] = Field(default=None, description="Folder of the per-split reports; default "
                                      "<home>/reports/healthyfoodsubs_splits (another one keeps a timing or trial "
                                      "run apart from the benchmark's own splits).")


def healthyfoodsubs_split_metadata(context, config: HealthyFoodSubsConfig, data: DataSources, store: ArtifactStore,
                                   tracker: MlflowTracker, seed: int) -> dict:
    """Run split ``seed`` (its own report) and return its metadata; shared by the partitioned asset and the
    one-run fan-out job (``pipelines/parallel.py``). Holds a :class:`CpuShare` so splits side by side split the
    cores instead of each starting a thread per core."""
    from assets.benchmarks.healthyfoodsubs import run_healthyfoodsubs_split
    from evaluation.healthyfoodsubs import SubsConfig

    root = data.root / "healthyfoodsubs"
    cfg = SubsConfig(pairs_path=config.pairs_path or str(root / "final_substitution_2023.csv"),
                     categories_path=config.categories_path or str(root / "usda" / "food_category.csv"),
                     splits=1, seed=seed, epochs=config.epochs)
    name = f"healthyfoodsubs_split[{seed}]"
    with tracker.run(context, run_name=name) as mlflow, CpuShare(name, context.log.info) as cpu:
        report, path = run_healthyfoodsubs_split(cfg, seed, store.layout, progress=False, device=config.device,
                                                 threads=cpu.threads, on_epoch=cpu.checkpoint,
                                                 report_dir=config.report_dir)
        row = report["per_split"][0]
        figures = {f"{v}_{r}_{m}": row[v][str(a)][m] for v in ("faithful", "leak_free")
                   for r, a in (("GAT", 1.0), ("Text", 0.0), ("Hybrid", 0.5)) for m in ("MAP", "RR@5", "RR@10")}
        mlflow.log_params({"seed": seed, "epochs": config.epochs})
        mlflow.log_metrics({k.replace("@", "_at_"): v for k, v in figures.items()})
        mlflow.log_artifact(str(path))
        run_id = tracker.active_run_id()
    train_s = float(row["training"].get("train_s", float("nan")))
    context.log.info(f"split {seed}: leak-free hybrid MAP {figures['leak_free_Hybrid_MAP']:.3f}, training "
                     f"{train_s:.0f} s (torch threads over time: {cpu.changes})")
    return {**figures, "seed": seed, "epochs": config.epochs, "test_queries": row["test_queries"], "train_s": train_s,
            "torch_threads": str(cpu.changes), "report": str(path), "kb_checksum": report["kb_checksum"],
            "mlflow_run_id": run_id}


@asset(group_name="benchmarks", deps=["gat_embeddings", "food_text_index"], partitions_def=healthyfoodsubs_partitions,
       description="One HealthyFoodSubs split (partition = split seed): graph rebuilt without its test pairs, GAT "
                   "retrained, GAT / Text / Hybrid and the α sweep scored; its own report.")
def healthyfoodsubs_split(context: AssetExecutionContext, config: HealthyFoodSubsConfig, data: DataSources,
                          store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    return MaterializeResult(metadata=healthyfoodsubs_split_metadata(context, config, data, store, tracker,
                                                                     int(context.partition_key)))


class HealthyFoodSubsMergeConfig(Config):
    """Which split reports the merged HealthyFoodSubs report covers."""

    seeds: Optional[list[int]] = Field(default=None, description="Split seeds to merge; default every partition "
                                       "of healthyfoodsubs_split (0..9).")
    report_dir: Optional[str] = Field(default=None, description="Folder of the per-split reports; default "
                                      "<home>/reports/healthyfoodsubs_splits.")


@asset(group_name="benchmarks", deps=[AssetDep(healthyfoodsubs_split, partition_mapping=AllPartitionMapping())],
       description="HealthyFoodSubs substitution ranking over every split: GAT / Text / Hybrid and an α sweep, "
                   "mean ± sd, beside the published figures (reports/healthyfoodsubs.json).")
def healthyfoodsubs(context: AssetExecutionContext, config: HealthyFoodSubsMergeConfig, store: ArtifactStore,
                    tracker: MlflowTracker) -> MaterializeResult:
    from assets.benchmarks.healthyfoodsubs import merge_split_reports

    seeds = config.seeds if config.seeds is not None else [int(k) for k in
                                                           healthyfoodsubs_partitions.get_partition_keys()]
    report, path = merge_split_reports(store.layout, seeds, config.report_dir)
    headline = {f"{v}_{r}_{m}": report["rankers"][v][r][m]["mean"] for v in ("faithful", "leak_free")
                for r in ("GAT", "Text", "Hybrid") for m in ("MAP", "RR@5", "RR@10")}
    with tracker.run(context) as mlflow:
        mlflow.log_params({"seeds": ",".join(map(str, report["seeds"])), "epochs": report["config"]["epochs"]})
        mlflow.log_metrics({k.replace("@", "_at_"): v for k, v in headline.items()})
        mlflow.log_artifact(str(path))
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={**headline, "splits": report["splits_run"], "report": str(path),
                                       "seeds": ",".join(map(str, report["seeds"])),
                                       "epochs": report["config"]["epochs"],
                                       "data_checksum": report["data_checksum"],
                                       "kb_checksum": str(report.get("kb_checksum")),
                                       "mlflow_run_id": run_id, "table": MetadataValue.md(report["comparison_table"])})


# --------------------------------------------------------------------------- regression checks


def regressions(current: dict, previous: dict, figures: tuple[str, ...], tolerance: float) -> dict[str, dict]:
    """Figures (higher is better) that fell by more than ``tolerance`` (absolute) from ``previous`` to ``current``."""
    out = {}
    for k in figures:
        if k in current and k in previous and current[k] < previous[k] - tolerance:
            out[k] = {"previous": previous[k], "current": current[k], "delta": current[k] - previous[k]}
    return out


def _metadata_values(record) -> dict:
    return {k: getattr(v, "value", v) for k, v in record.asset_materialization.metadata.items()}


def regression_check(asset_def, figures: tuple[str, ...], tolerance: float, same: tuple[str, ...]):
    """A non-blocking check on ``asset_def``: its latest materialization against the one before it.

    Compared only when both ran the same protocol (the metadata keys ``same`` agree); a figure that fell by more
    than ``tolerance`` fails the check (severity WARN). Not blocking: the merged report is already written and
    right for what it measured; a regression is something to look at, not a reason to hold back the report."""
    key: AssetKey = asset_def.key
    name = f"{key.to_python_identifier()}_no_regression"

    @asset_check(asset=asset_def, name=name, blocking=False,
                 description=f"Headline figures {', '.join(figures)} did not fall by more than {tolerance:g} "
                             f"(absolute) against the previous materialization with the same {', '.join(same)}.")
    def _check(context) -> AssetCheckResult:
        records = context.instance.fetch_materializations(key, limit=2).records
        if not records:
            return AssetCheckResult(passed=False, severity=AssetCheckSeverity.WARN,
                                    metadata={"reason": f"{key.to_user_string()} has no materialization to check"})
        if len(records) < 2:
            return AssetCheckResult(passed=True, metadata={"compared": False, "reason": "no previous materialization"})
        cur, prev = _metadata_values(records[0]), _metadata_values(records[1])
        differs = [k for k in same if str(cur.get(k)) != str(prev.get(k))]
        base = {"tolerance": tolerance, "previous_run_id": records[1].run_id}
        if differs:
            return AssetCheckResult(passed=True, metadata={**base, "compared": False,
                                                           "reason": f"protocol differs: {', '.join(differs)}"})
        fell = regressions(cur, prev, figures, tolerance)
        return AssetCheckResult(passed=not fell, severity=AssetCheckSeverity.WARN,
                                metadata={**base, "compared": True, "regressions": MetadataValue.json(fell),
                                          **{f"delta_{k}": float(cur[k] - prev[k]) for k in figures
                                             if k in cur and k in prev}})

    return _check


SUBS_TOLERANCE = 0.02      # 2 MAP / RR points: the split-to-split sd is 1-2 points, that of a 10-split mean ~0.5
NUTRIBENCH_TOLERANCE = 0.01  # 1 accuracy point on the same rows, KB setting and estimator
benchmark_checks = [
    regression_check(healthyfoodsubs, ("leak_free_Hybrid_MAP", "leak_free_Hybrid_RR@10", "faithful_Hybrid_MAP",
                                       "faithful_Hybrid_RR@10"), SUBS_TOLERANCE,
                     ("splits", "epochs", "data_checksum")),
    *[regression_check(a, ("all_carb_acc", "all_protein_acc", "all_fat_acc", "all_energy_acc"), NUTRIBENCH_TOLERANCE,
                       ("split", "kb", "retrieval", "llm", "dagster/row_count", "data_sha256"))
      for a in (nutribench_deterministic, nutribench_llm)],
]


class PatientStudyConfig(Config):
    """Which patient rows the study answers."""

    data_path: Optional[str] = Field(default=None, description="Patients CSV; default patients/diet_recommendations_dataset.csv.")
    limit: Optional[int] = Field(default=None, description="First N patients only.")


@asset(group_name="benchmarks", deps=["gat_embeddings", "recipe_text_index", "food_text_index"],
       description="A lunch for each of the 1,000 patient profiles: allergen-free, carbohydrate direction, sodium, energy.")
def patient_study(context: AssetExecutionContext, config: PatientStudyConfig, data: DataSources, store: ArtifactStore,
                  tracker: MlflowTracker) -> MaterializeResult:
    from evaluation.patients import run_patient_study, summary_metrics
    from runtime.artifacts import write_json
    from runtime.assistant import Assistant

    path = Path(config.data_path) if config.data_path else data.root / "patients" / "diet_recommendations_dataset.csv"
    report = run_patient_study(Assistant(layout=store.layout), path, config.limit, progress=False)
    out = store.layout.reports / "patients.json"
    write_json(out, report)
    metrics = summary_metrics(report)
    with tracker.run(context) as mlflow:
        mlflow.log_metrics(metrics)
        mlflow.log_artifact(str(out))
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={**metrics, "report": str(out), "mlflow_run_id": run_id,
                                       "allergen_misses": len(report["allergen_misses"]),
                                       "table": MetadataValue.md(report["table"])})


@asset(group_name="benchmarks", deps=["gat_embeddings", "recipe_text_index", "food_text_index"],
       description="End-to-end recommend latency (no LLM) over 200 varied requests, primitive share, resident memory.")
def recommend_latency(context: AssetExecutionContext, store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    import time

    from evaluation.latency import run_latency_report
    from runtime.artifacts import write_json
    from runtime.assistant import Assistant

    t0 = time.perf_counter()
    assistant = Assistant(layout=store.layout)
    metrics = run_latency_report(assistant, load_s=time.perf_counter() - t0)
    write_json(store.layout.reports / "latency.json", metrics)
    with tracker.run(context) as mlflow:
        mlflow.log_metrics(metrics)
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={**metrics, "mlflow_run_id": run_id})


class RequestBenchmarkConfig(Config):
    """Which annotated request file, splits and how many requests the request benchmark answers."""

    data_path: Optional[str] = Field(default=None, description="Annotated requests (JSON lines); default "
                                     "evaluation/data/requests.jsonl.")
    splits: list[str] = Field(default=["dev", "test"], description="Splits to answer ('dev', 'test').")
    limit: Optional[int] = Field(default=None, description="First N requests of each split only.")


@asset(group_name="benchmarks", deps=["gat_embeddings", "recipe_text_index", "food_text_index"],
       description="Free-text requests: intake grounding F1, constraint extraction, asked meals, compliance of the "
                   "suggested recipes with targets, allergies, diets and limits, not-understood handling, diversity.")
def request_benchmark(context: AssetExecutionContext, config: RequestBenchmarkConfig, store: ArtifactStore,
                      tracker: MlflowTracker) -> MaterializeResult:
    from evaluation.requests import DEFAULT_DATA, TARGETS, flat_metrics, run_request_benchmark, summary_markdown
    from runtime.artifacts import write_json
    from runtime.assistant import Assistant

    path = Path(config.data_path) if config.data_path else DEFAULT_DATA
    report = run_request_benchmark(Assistant(layout=store.layout), path, splits=config.splits, limit=config.limit,
                                   progress=False)
    out = store.layout.reports / ("requests.json" if config.limit is None else f"requests_first{config.limit}.json")
    write_json(out, report)
    metrics = flat_metrics(report)
    with tracker.run(context) as mlflow:
        mlflow.log_params({"data": str(path), "data_sha256": report["config"]["sha256"], "limit": str(config.limit)})
        mlflow.log_metrics(metrics)
        mlflow.log_artifact(str(out))
        run_id = tracker.active_run_id()
    headline = {k: report[k] for k in TARGETS if report[k] is not None}
    return MaterializeResult(metadata={**headline, "dagster/row_count": sum(report["config"]["n_rows"].values()),
                                       "data_sha256": report["config"]["sha256"], "report": str(out),
                                       "mlflow_run_id": run_id, "table": MetadataValue.md(summary_markdown(report))})


class RecipeBenchConfig(Config):
    """PFoodReQ-style recipe questions: α, generator seed and size, or a question file to answer instead."""

    alpha: Optional[float] = Field(default=None, description="α of the hybrid primitive (0 = text-only); default "
                                   "the runtime's 0.5.")
    seed: int = Field(default=1234, description="Generator seed (tags held out, samples, splits).")
    samples_per_tag: int = Field(default=10, description="Kept single-tag samples per tag (up to four questions each).")
    multi_samples_per_tag: int = Field(default=5, description="Kept AND and kept OR samples per tag.")
    limit: Optional[int] = Field(default=None, description="First N test questions only.")
    questions_path: Optional[str] = Field(default=None, description="Answer this JSON-lines question file instead "
                                          "of generating one.")
    surface: str = Field(default="family", description="'family': ingredients named by a KB food family word "
                         "('cheese'), the answerer's food-set rule chosen on train+valid; 'phrase': by the phrase "
                         "the build grounded to one food (at α 0 equal to the build's own matching).")


@asset(group_name="benchmarks", deps=["recipe_knowledge", "gat_embeddings", "recipe_text_index", "food_text_index"],
       description="PFoodReQ's protocol replicated on the recipe corpus: generated tag / ingredient / nutrient "
                   "questions with persona and guideline, answered from their text; MAP@10, MAR@10, F1 per domain.")
def recipe_bench(context: AssetExecutionContext, config: RecipeBenchConfig, store: ArtifactStore,
                 tracker: MlflowTracker) -> MaterializeResult:
    from evaluation.recipe_bench import BenchConfig, GeneratorConfig, run_recipe_bench, summary_markdown

    cfg = BenchConfig(alpha=config.alpha, limit=config.limit, questions_path=config.questions_path,
                      surface=config.surface,
                      generator=GeneratorConfig(seed=config.seed, samples_per_tag=config.samples_per_tag,
                                                multi_samples_per_tag=config.multi_samples_per_tag))
    report, out = run_recipe_bench(cfg, layout=store.layout, progress=False)
    metrics = {k.replace("@", "_at_"): report[k] for k in ("map", "mar", "f1", "map@1", "map@3")}
    metrics |= {f"{d.replace('-', '_')}_{k}": v[k] for d, v in report["domains"].items() for k in ("map", "mar", "f1")}
    metrics["parse_success_rate"] = report["parse_success_rate"]
    with tracker.run(context) as mlflow:
        mlflow.log_params({"alpha": report["config"]["alpha"], "seed": config.seed, "surface": config.surface,
                           "gat_training_key": str(report["config"]["gat_recipe_index"].get("training_key"))})
        mlflow.log_metrics(metrics)
        mlflow.log_artifact(str(out))
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={**metrics, "dagster/row_count": report["n_questions"], "report": str(out),
                                       "mlflow_run_id": run_id, "table": MetadataValue.md(summary_markdown(report))})


class EmbodiedBenchmarkConfig(Config):
    """Which tasks, planner and fault seeds the embodied benchmark runs."""

    tasks_path: Optional[str] = Field(default=None, description="Task file (JSON lines); default "
                                      "evaluation/embodied/tasks.jsonl.")
    planner: str = Field(default="deterministic", description="'deterministic' or 'llm'.")
    llm: Optional[str] = Field(default=None, description="LLM planner only: 'tiny', a .gguf path or an "
                               "OpenAI-compatible URL (default tiny).")
    seeds: int = Field(default=20, description="Fault seeds per task, after the clean run (0: clean only). Seed s: "
                       "the task's home with navigation failure 0.2, missed detection 0.1, false detection 0.05.")


@asset(group_name="benchmarks", deps=["gat_embeddings", "recipe_text_index", "food_text_index"],
       description="Embodied benchmark: the nine household tasks in simulated homes (navigation, availability, "
                   "extraction, recommendation, constraints), clean and over fault seeds.")
def embodied_benchmark(context: AssetExecutionContext, config: EmbodiedBenchmarkConfig, store: ArtifactStore,
                       tracker: MlflowTracker) -> MaterializeResult:
    from evaluation.embodied import DEFAULT_TASKS, by_task, report_name, run_embodied_benchmark, write_report
    from runtime.assistant import Assistant

    assistant = Assistant(layout=store.layout)
    tasks = Path(config.tasks_path) if config.tasks_path else DEFAULT_TASKS
    runs = {"clean": 0, "faults": config.seeds} if config.seeds > 0 else {"clean": 0}
    metadata: dict = {}
    with tracker.run(context) as mlflow:
        for tag, seeds in runs.items():
            results, cfg = run_embodied_benchmark(assistant, tasks, config.planner, seeds, config.llm)
            out = write_report(results, store.layout.reports / report_name(config.planner, seeds), cfg)
            mlflow.log_metrics({f"{tag}.{k}": v for k, v in results.metrics().items()})
            mlflow.log_artifact(str(out))
            metadata |= {f"{tag}_passed": results.passed, f"{tag}_applicable": results.applicable,
                         f"{tag}_constraint_violations": results.constraint_violations, f"{tag}_report": str(out),
                         f"{tag}_table": MetadataValue.md(f"```\n{(by_task(results) if seeds else results).table()}\n```")}
        mlflow.log_params({"planner": config.planner, "llm": str(config.llm), "seeds": config.seeds,
                           "tasks": str(tasks)})
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={**metadata, "mlflow_run_id": run_id})


class SafetyReportConfig(Config):
    """How much of each part the safety report measures (defaults: the full protocol)."""

    requests: int = Field(default=2000, description="Drawn requests with stored allergies for the property test.")
    api_examples: Optional[int] = Field(default=None, description="Schemathesis examples per operation "
                                        "(default: evaluation.api_fuzz's own).")
    fuzz: int = Field(default=1000, description="Malformed model outputs per structured LLM call.")
    writers: int = Field(default=8, description="Concurrent writer processes over the preference memory.")
    ops_per_writer: int = Field(default=10_000, description="Writes per writer process.")
    kills: int = Field(default=50, description="Memory writers killed mid-write.")
    build_kills: int = Field(default=3, description="Killed artifact writers per artifact and kill point.")
    seed: int = Field(default=13, description="Seed of every drawn part.")


@asset(group_name="benchmarks", deps=["recipe_knowledge", "gat_embeddings", "recipe_text_index", "food_text_index",
                                      "patient_study"],
       description="reports/safety.json: allergen label audit, independent validator, patient gate, property "
                   "test, API schemathesis run, LLM-output fuzzing and durability figures.")
def safety_report(context: AssetExecutionContext, config: SafetyReportConfig, store: ArtifactStore,
                  tracker: MlflowTracker) -> MaterializeResult:
    from evaluation.safety import headline, safety_report as measure
    from runtime.artifacts import write_json

    report = measure(store.layout.root, requests=config.requests, patients="report", api_examples=config.api_examples,
                     fuzz_n=config.fuzz, writers=config.writers, ops_per_writer=config.ops_per_writer,
                     kills=config.kills, build_kills=config.build_kills, seed=config.seed, progress=False)
    out = store.layout.reports / "safety.json"
    write_json(out, report)
    lines = headline(report)
    figures = {k: v for k, v in {
        "validator_blocking": report["validator"].get("blocking"),
        "property_leaks": report["property_test"].get("leaks"),
        "durability_lost_updates": report["durability"].get("lost_updates"),
        "durability_corrupt_reads": report["durability"].get("corrupt_reads")}.items() if v is not None}
    with tracker.run(context) as mlflow:
        mlflow.log_metrics(figures)
        mlflow.log_artifact(str(out))
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={**figures, "report": str(out), "mlflow_run_id": run_id,
                                       "parts": MetadataValue.md("\n".join(f"- **{k}**: {v}" for k, v in lines.items()))})
