"""The one ``Definitions`` object: assets, checks, jobs and resources."""
from __future__ import annotations

from dagster import AssetSelection, Definitions, ScheduleDefinition, define_asset_job, load_assets_from_modules

from assets.benchmarks import definitions as bench_defs
from assets.embeddings import definitions as embeddings_defs
from assets.graph import definitions as graph_defs
from assets.ingest import definitions as ingest_defs
from assets.knowledge_base import definitions as kb_defs
from assets.recipes import definitions as recipe_defs
from resources import ArtifactStore, DataSources, KnowledgeBaseDB, MlflowTracker, TextEncoderResource

all_assets = load_assets_from_modules([ingest_defs, kb_defs, recipe_defs, embeddings_defs, graph_defs, bench_defs])
# the knowledge base and its food index; the recipe layer on top of it
build_assets = [*load_assets_from_modules([ingest_defs, kb_defs]), embeddings_defs.food_text_index]
recipe_assets = [recipe_defs.recipe_knowledge, embeddings_defs.recipe_text_index]

main_job = define_asset_job(
    "main_job", selection=AssetSelection.groups("ingest", "knowledge_base", "recipes", "embeddings", "graph"),
    description="Everything the runtime needs, built from the data directory.")

benchmarks_job = define_asset_job(
    "benchmarks_job", selection=AssetSelection.groups("benchmarks"),
    description="Full-protocol benchmarks on the materialized artifacts; scheduled for re-benchmarking.")

benchmarks_schedule = ScheduleDefinition(job=benchmarks_job, cron_schedule="0 3 * * 0",
                                         description="Weekly re-benchmark, Sunday 03:00.")

resources = {
    "data": DataSources(),
    "store": ArtifactStore(),
    "kb": KnowledgeBaseDB(),
    "text_encoder": TextEncoderResource(),
    "tracker": MlflowTracker(),
}

defs = Definitions(assets=all_assets,
                   asset_checks=[*kb_defs.kb_checks, *recipe_defs.recipe_checks, *graph_defs.graph_checks],
                   jobs=[main_job, benchmarks_job], schedules=[benchmarks_schedule], resources=resources)
