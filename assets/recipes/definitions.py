"""Recipe knowledge assets: the parsed, grounded recipe database and its blocking checks."""
from typing import Optional

from dagster import (AssetCheckResult, AssetExecutionContext, Config, MaterializeResult, MetadataValue, asset,
                     asset_check)
from pydantic import Field

from assets.recipes.checks import ALLERGEN_CHECK, ALLERGEN_CHECK_TEXT, CHECKS, allergen_audit_check, check_recipe_db
from assets.recipes.knowledge import build_recipe_knowledge
from resources import ArtifactStore, DataSources, MlflowTracker, TextEncoderResource
from runtime.artifacts import write_json
from runtime.stages.ground import Grounder
from runtime.config import RECIPE_DB


class RecipeConfig(Config):
    """How much of the corpus to build (all by default)."""

    limit: Optional[int] = Field(default=None, description="First N recipes only (quick runs and tests).")


@asset(group_name="recipes", code_version="1", deps=["knowledge_base", "food_text_index"],
       description="Recipes parsed line by line, grounded to canonical foods, with grams, servings, per-serving "
                   "nutrition, normalized tags (meal-type model for untagged recipes) and allergen labels.")
def recipe_knowledge(context: AssetExecutionContext, config: RecipeConfig, data: DataSources, store: ArtifactStore,
                     text_encoder: TextEncoderResource, tracker: MlflowTracker) -> MaterializeResult:
    grounder = Grounder.load(store.layout, text_encoder.get(), use_gat=False)   # upstream of the GAT
    built = build_recipe_knowledge(data.root, grounder, store.layout.root / RECIPE_DB, limit=config.limit,
                                   log=context.log.info)
    report = store.layout.reports / "recipes_validation.json"
    write_json(report, {"figures": built.figures, "worst_20": built.worst_20})
    with tracker.run(context) as mlflow:
        mlflow.log_metrics({k: float(v) for k, v in built.figures.items()})
        mlflow.log_artifact(str(report))
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={"dagster/row_count": built.figures["recipes"], **built.figures,
                                       "mlflow_run_id": run_id, "preview": MetadataValue.md(built.preview)})


def _recipe_check(name: str, threshold_text: str):
    def body(store: ArtifactStore) -> AssetCheckResult:
        passed, value = check_recipe_db(store.layout.root / RECIPE_DB)[name]
        return AssetCheckResult(passed=bool(passed), metadata={"value": float(value), "threshold": threshold_text})
    body.__name__ = name
    return asset_check(asset=recipe_knowledge, blocking=True, name=name,
                       description=f"{name.replace('_', ' ')} {threshold_text}")(body)


@asset_check(asset=recipe_knowledge, blocking=True, name=ALLERGEN_CHECK, description=ALLERGEN_CHECK_TEXT)
def allergen_labels_uncontradicted(store: ArtifactStore) -> AssetCheckResult:
    passed, meta = allergen_audit_check(store.layout.root / RECIPE_DB)
    table = meta.pop("contradictions_table")
    return AssetCheckResult(passed=passed, metadata={**meta, "contradictions_table": MetadataValue.md(table),
                                                     "threshold": ALLERGEN_CHECK_TEXT})


recipe_checks = [*(_recipe_check(name, threshold) for name, threshold in CHECKS.items()),
                 allergen_labels_uncontradicted]
