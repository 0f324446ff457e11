"""LLM selection as assets: one partition per model of the models folder, and the merge that chooses.

``llm_model_profile`` (dynamic partitions ``llm_models``, key = the model's manifest name in
``runtime.models.models_dir()``) profiles one model per run and writes ``reports/llm_selection/<model>.json``;
``llm_selection`` reads every registered model's profile and writes the scores, the Pareto front, the deployment
modes, both plots and ``reports/llm_selection.json`` (``evaluation/llm_selection.py`` holds the logic).
New model files are added to the partitions by the pipelines' sensor, or by hand with
``dagster instance``/the UI; ``nutri-atlas bench llm-selection`` runs the same functions without Dagster.
"""
import base64
from typing import Optional

from dagster import (AssetExecutionContext, Config, DynamicPartitionsDefinition, MaterializeResult, MetadataValue,
                     asset)
from pydantic import Field

from evaluation.llm_selection import (DEFAULT_NUTRIENT_WEIGHTS, DEFAULT_UNIFIED_WEIGHTS, SelectionConfig,
                                      load_profiles, log_to_mlflow, profile_one, select_models)
from resources import ArtifactStore, DataSources, MlflowTracker

llm_model_partitions = DynamicPartitionsDefinition(name="llm_models")


class LLMSelectionConfig(Config):
    """The profiling protocol (shared by every partition and the merge) and the scores' weights."""

    data_path: Optional[str] = Field(default=None, description="NutriBench CSV; default the dev split.")
    n_meals: int = Field(default=60, description="Size of the seeded NutriBench subset every model answers.")
    seed: int = Field(default=0, description="Seed of the subset.")
    max_tokens: int = Field(default=96, description="Answer token budget per meal.")
    timeout_s: float = Field(default=60.0, description="Per-call time limit (a timed-out answer scores -1).")
    n_ctx: int = Field(default=4096, description="llama.cpp context length.")
    n_threads: Optional[int] = Field(default=None, description="llama.cpp threads; default every core.")
    n_gpu_layers: int = Field(default=-1, description="Layers offloaded to a GPU (-1 all; ignored on CPU builds).")
    models_dir: Optional[str] = Field(default=None, description="Models folder; default $NUTRI_ATLAS_MODELS or "
                                      "<home>/models.")
    nutrient_weights: dict[str, float] = Field(default=DEFAULT_NUTRIENT_WEIGHTS,
                                               description="w_n of S_model (equal by default).")
    unified_weights: dict[str, float] = Field(default=DEFAULT_UNIFIED_WEIGHTS,
                                              description="w_g, w_r, w_m of S_unified (keys graph, rec, model).")
    graph_report: Optional[str] = Field(default=None, description="HealthyFoodSubs report for S_graph; default "
                                        "<home>/reports/healthyfoodsubs.json, else the committed copy.")
    rec_report: Optional[str] = Field(default=None, description="Recipe benchmark report for S_rec; default "
                                      "<home>/reports/recipe_bench.json, else the committed copy.")
    require_hybrid: bool = Field(default=True, description="Refuse a home whose Stage 1 lacks the GAT vectors.")

    def selection(self, data: DataSources) -> SelectionConfig:
        path = self.data_path or str(data.root / "nutribench" / "nutribench_v2_dev.csv.gz")
        return SelectionConfig(data_path=path, n_meals=self.n_meals, seed=self.seed, max_tokens=self.max_tokens,
                               timeout_s=self.timeout_s, n_ctx=self.n_ctx, n_threads=self.n_threads,
                               n_gpu_layers=self.n_gpu_layers, models_dir=self.models_dir,
                               nutrient_weights=dict(self.nutrient_weights),
                               unified_weights=dict(self.unified_weights), graph_report=self.graph_report,
                               rec_report=self.rec_report, require_hybrid=self.require_hybrid)


@asset(group_name="benchmarks", partitions_def=llm_model_partitions, code_version="1",
       deps=["knowledge_base", "food_text_index", "gat_embeddings"],
       description="One model of the models folder over the seeded NutriBench subset (hybrid retrieval): accuracy "
                   "per nutrient, answer rate, token rates, TTFT, latency, memory, energy where a sensor exists.")
def llm_model_profile(context: AssetExecutionContext, config: LLMSelectionConfig, data: DataSources,
                      store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    name = context.partition_key
    cfg = config.selection(data)
    with tracker.run(context, run_name=f"llm_model_profile[{name}]") as mlflow:
        result, path = profile_one(name, cfg, store.layout, progress=False)
        headline = {"s_model": result["s_model"], "answer_rate": result["answer_rate"],
                    "generation_tokens_per_s": result["generation_tokens_per_s"],
                    "prompt_tokens_per_s": result.get("prompt_tokens_per_s", float("nan")),
                    "ttft_p50_s": result["ttft_p50_s"], "latency_p50_s": result["latency_p50_s"],
                    "latency_p95_s": result["latency_p95_s"], "rss_peak_mb": result["memory"]["rss_peak_mb"],
                    **{f"acc_{n}": v for n, v in result["accuracy"].items()}}
        mlflow.log_params({"model": name, "quantization": result["manifest"].get("quantization"),
                           **{k: str(v) for k, v in result["protocol"].items()}})
        mlflow.log_metrics(headline)
        mlflow.log_artifact(str(path))
        run_id = tracker.active_run_id()
    energy = result["energy"]
    return MaterializeResult(metadata={**headline, "model": name, "report": str(path), "mlflow_run_id": run_id,
                                       "energy": energy["sensor"] if energy["measured"] else "not measured",
                                       "joules_per_token": energy["joules_per_token"] or float("nan"),
                                       "dagster/row_count": result["meals"]})


def _image_md(path) -> MetadataValue:
    data = base64.b64encode(path.read_bytes()).decode()
    return MetadataValue.md(f"![{path.stem}](data:image/png;base64,{data})")


@asset(group_name="benchmarks", deps=[llm_model_profile],
       description="S_model and S_unified per model, the Pareto front (accuracy, throughput, energy where "
                   "measured), the four deployment modes and their plots: reports/llm_selection.json.")
def llm_selection(context: AssetExecutionContext, config: LLMSelectionConfig, data: DataSources,
                  store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    names = sorted(context.instance.get_dynamic_partitions(llm_model_partitions.name))
    if not names:
        raise ValueError(f"No partition in {llm_model_partitions.name!r}: add the models folder's models "
                         "(the models sensor, or `dagster asset materialize` with --partition after adding it).")
    cfg = config.selection(data)
    report = select_models(load_profiles(store.layout, names, cfg.protocol()), cfg, store.layout)
    with tracker.run(context) as mlflow:
        log_to_mlflow(report, mlflow)
        run_id = tracker.active_run_id()
    modes = {k: v["model"] or "none" for k, v in report["modes"].items()}
    return MaterializeResult(metadata={
        "models": len(names), "pareto_front": ", ".join(report["pareto_front"]["models"]),
        "energy_measured": report["pareto_front"]["energy_measured"], **{f"mode_{k}": v for k, v in modes.items()},
        "s_graph": report["unified"]["s_graph"], "s_rec": report["unified"]["s_rec"],
        "report": str(report["paths"]["report"]), "mlflow_run_id": run_id,
        "table": MetadataValue.md(report["table"]),
        "front_png": MetadataValue.path(str(report["paths"]["front_png"])),
        "accuracy_png": MetadataValue.path(str(report["paths"]["accuracy_png"])),
        "front": _image_md(report["paths"]["front_png"]), "accuracy": _image_md(report["paths"]["accuracy_png"])})
