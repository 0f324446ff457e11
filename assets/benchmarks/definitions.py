"""Benchmark assets: each runs a harness from ``evaluation/`` on its configured data and writes a report."""
from pathlib import Path
from typing import Optional

from dagster import AssetExecutionContext, Config, MaterializeResult, MetadataValue, asset
from pydantic import Field

from evaluation.nutribench import load_nutribench, run_benchmark, summary_table, write_report
from resources import ArtifactStore, DataSources, MlflowTracker
from runtime.estimators import DeterministicEstimator
from runtime.grounding import Grounder


class NutriBenchConfig(Config):
    """Which rows, estimator and knowledge-base setting the NutriBench benchmark uses."""

    data_path: Optional[str] = Field(default=None, description="CSV with NutriBench columns; default the dev split.")
    kb: str = Field(default="full", description="'full' (with FNDDS) or 'paper' (SR Legacy + Foundation only).")
    limit: Optional[int] = Field(default=None, description="First N rows only (quick runs).")


@asset(group_name="benchmarks", deps=["knowledge_base", "food_text_index"],
       description="NutriBench nutrient estimation, deterministic estimator (Stage 1 grounding).")
def nutribench_deterministic(context: AssetExecutionContext, config: NutriBenchConfig, data: DataSources,
                             store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    path = Path(config.data_path) if config.data_path else data.root / "nutribench" / "nutribench_v2_dev.csv.gz"
    df = load_nutribench(path, config.limit)
    grounder = Grounder(layout=store.layout, kb_setting=config.kb)
    with tracker.run(context) as mlflow:
        pred, metrics = run_benchmark(df, DeterministicEstimator(grounder))
        cfg = {"estimator": "deterministic", "kb": config.kb, "retrieval": grounder.mode, "limit": config.limit}
        paths = write_report(pred, metrics, cfg, path, store.layout.reports, "deterministic", config.kb)
        mlflow.log_params(cfg)
        mlflow.log_metrics({k.replace("/", "."): v for k, v in metrics.items()})
        mlflow.log_artifact(str(paths["predictions"]))
        run_id = tracker.active_run_id()
    headline = {f"{n}_acc": metrics[f"all/{n}_acc"] for n in ("carb", "protein", "fat", "energy")}
    return MaterializeResult(metadata={**headline, "meals_per_s": metrics["meals_per_s"], "rows": len(df),
                                       "retrieval": grounder.mode, "mlflow_run_id": run_id,
                                       "report": str(paths["report"]),
                                       "summary": MetadataValue.md(summary_table(metrics))})
