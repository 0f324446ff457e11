"""Benchmark assets: each runs a harness from ``evaluation/`` on its configured data and writes a report."""
from pathlib import Path
from typing import Optional

from dagster import AssetExecutionContext, Config, MaterializeResult, MetadataValue, asset
from pydantic import Field

from evaluation.nutribench import run_nutribench, summary_table
from resources import ArtifactStore, DataSources, MlflowTracker


class NutriBenchConfig(Config):
    """Which rows, knowledge-base setting and LLM the NutriBench benchmark uses."""

    data_path: Optional[str] = Field(default=None, description="CSV with NutriBench columns; default the dev split.")
    kb: str = Field(default="full", description="'full' (with FNDDS) or 'paper' (SR Legacy + Foundation only).")
    limit: Optional[int] = Field(default=None, description="First N rows only (quick runs).")
    llm: str = Field(default="tiny", description="LLM estimator only: 'tiny', a .gguf path or an OpenAI-compatible URL.")


def _nutribench(context, config: NutriBenchConfig, data: DataSources, store: ArtifactStore,
                tracker: MlflowTracker, estimator: str) -> MaterializeResult:
    path = Path(config.data_path) if config.data_path else data.root / "nutribench" / "nutribench_v2_dev.csv.gz"
    with tracker.run(context) as mlflow:
        _, metrics, cfg, paths = run_nutribench(path, estimator, config.kb, config.limit, config.llm,
                                                layout=store.layout, progress=False)
        mlflow.log_params({k: str(v) for k, v in cfg.items()})
        mlflow.log_metrics({k.replace("/", "."): v for k, v in metrics.items()})
        for p in paths.values():
            mlflow.log_artifact(str(p))
        run_id = tracker.active_run_id()
    headline = {f"{n}_acc": metrics[f"all/{n}_acc"] for n in ("carb", "protein", "fat", "energy")}
    return MaterializeResult(metadata={**headline, "meals_per_s": metrics["meals_per_s"],
                                       "dagster/row_count": int(metrics["all/rows"]), "retrieval": cfg["retrieval"],
                                       "mlflow_run_id": run_id, "report": str(paths["report"]),
                                       "summary": MetadataValue.md(summary_table(metrics))})


@asset(group_name="benchmarks", deps=["knowledge_base", "food_text_index"],
       description="NutriBench nutrient estimation with the deterministic estimator (Stage 1 grounding).")
def nutribench_deterministic(context: AssetExecutionContext, config: NutriBenchConfig, data: DataSources,
                             store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    return _nutribench(context, config, data, store, tracker, "deterministic")


@asset(group_name="benchmarks", deps=["knowledge_base", "food_text_index"],
       description="NutriBench nutrient estimation with an LLM over the retrieved references (JSON-schema grammar).")
def nutribench_llm(context: AssetExecutionContext, config: NutriBenchConfig, data: DataSources,
                   store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    return _nutribench(context, config, data, store, tracker, "llm")
