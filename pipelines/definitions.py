"""The one ``Definitions`` object: assets, checks, jobs, resources and the executor.

The main job runs one step per core at most, each step in a process forked from a server that has imported
this module once (``forkserver`` with ``preload_modules``), so a step starts in about a second instead of
re-importing torch, Dagster and the assets. Torch-heavy steps that run side by side share the cores through
``resources.compute.CpuShare`` rather than each starting one thread per core. OpenMP threads wait passively
(``OMP_WAIT_POLICY=PASSIVE``, set before torch is imported): with the default spinning, two thread pools on
two cores (or one beside another program) ran the text encoder three times slower than one thread.
"""
import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")    # read by OpenMP when torch loads it: keep above imports

from dagster import (AssetSelection, Definitions, ScheduleDefinition, define_asset_job,  # noqa: E402
                     load_assets_from_modules, multiprocess_executor)

from assets.benchmarks import definitions as bench_defs  # noqa: E402
from assets.embeddings import definitions as embeddings_defs  # noqa: E402
from assets.graph import definitions as graph_defs  # noqa: E402
from assets.ingest import definitions as ingest_defs  # noqa: E402
from assets.knowledge_base import definitions as kb_defs  # noqa: E402
from assets.recipes import definitions as recipe_defs  # noqa: E402
from resources import ArtifactStore, DataSources, KnowledgeBaseDB, MlflowTracker, TextEncoderResource  # noqa: E402
from resources.compute import cpu_count  # noqa: E402

all_assets = load_assets_from_modules([ingest_defs, kb_defs, recipe_defs, embeddings_defs, graph_defs, bench_defs])
# the knowledge base and its food index; the recipe layer on top of it
build_assets = [*load_assets_from_modules([ingest_defs, kb_defs]), embeddings_defs.food_text_index]
recipe_assets = [recipe_defs.recipe_knowledge, embeddings_defs.recipe_text_index]

build_executor = multiprocess_executor.configured(
    {"max_concurrent": cpu_count(),
     "start_method": {"forkserver": {"preload_modules": ["pipelines.definitions"]}}},
    name="build_executor")

main_job_selection = AssetSelection.groups("ingest", "knowledge_base", "recipes", "embeddings", "graph")
main_job = define_asset_job(
    "main_job", selection=main_job_selection, executor_def=build_executor,
    description="Everything the runtime needs, built from the data directory (`make run` skips what is "
                "unchanged: pipelines/build.py).")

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
