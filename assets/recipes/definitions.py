"""Recipe knowledge assets: the parsed, grounded recipe database and its blocking checks."""
from typing import Optional

from dagster import (AssetCheckResult, AssetExecutionContext, Config, MaterializeResult, MetadataValue, asset,
                     asset_check)
from pydantic import Field

from assets.recipes import build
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
    recipes, lines = build.load_corpus(data.root, config.limit)
    lines = build.parse_lines(lines)
    grounder = Grounder.load(store.layout, text_encoder.get(), use_gat=False)   # upstream of the GAT
    lines = build.ground_lines(lines, grounder, progress=False)
    nutrition = build.recipe_nutrition(recipes, lines, grounder)
    tags, tag_metrics = build.build_tags(recipes, lines, data.root)
    allergens = build.recipe_allergens(lines)
    checks = build.recipe_checks(lines, nutrition)
    validation = build.epicurious_validation(nutrition, data.root)
    allergen_metrics = build.allergen_validation(allergens, recipes)
    build.write_recipe_db(store.layout.root / RECIPE_DB, recipes, lines, nutrition, tags, allergens)
    figures = {**{k: v for k, v in validation.items() if k != "worst_20"}, **tag_metrics, **allergen_metrics,
               **{k: v[1] for k, v in checks.items()}, "recipes": len(recipes), "ingredient_lines": len(lines),
               "servings_stated_share": float((nutrition.servings_method == "stated").mean())}
    write_json(store.layout.reports / "recipes_validation.json", {"figures": figures, "worst_20": validation["worst_20"]})
    with tracker.run(context) as mlflow:
        mlflow.log_metrics({k: float(v) for k, v in figures.items()})
        mlflow.log_artifact(str(store.layout.reports / "recipes_validation.json"))
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={"dagster/row_count": len(recipes), **figures, "mlflow_run_id": run_id,
                                       "preview": MetadataValue.md(nutrition.head(5)[["recipe_id", "servings",
                                                                   "energy_kcal_per_serving"]].to_markdown(index=False))})


def _recipe_check(name: str, threshold_text: str):
    def body(store: ArtifactStore) -> AssetCheckResult:
        import duckdb

        with duckdb.connect(str(store.layout.root / RECIPE_DB), read_only=True) as con:
            lines = con.execute("select kind, grounded from recipe_ingredient_lines").df()
            nutrition = con.execute("select energy_kcal_per_serving from recipe_nutrition").df()
        passed, value = build.recipe_checks(lines, nutrition)[name]
        return AssetCheckResult(passed=bool(passed), metadata={"value": float(value), "threshold": threshold_text})
    body.__name__ = name
    return asset_check(asset=recipe_knowledge, blocking=True, name=name,
                       description=f"{name.replace('_', ' ')} {threshold_text}")(body)


recipe_checks = [_recipe_check("lines_parsed_or_labelled", ">= 97 %"), _recipe_check("food_lines_grounded", ">= 90 %"),
                 _recipe_check("per_serving_energy_in_range", "50-2500 kcal for >= 95 %")]
