"""The one ``Definitions`` object: assets, checks, jobs, resources and the executor.

The main job runs one step per core at most, each step in a process forked from a server that has imported
this module once (``forkserver`` with ``preload_modules``), so a step starts in about a second instead of
re-importing torch, Dagster and the assets. Torch-heavy steps that run side by side share the cores through
``resources.compute.CpuShare`` rather than each starting one thread per core, so two OpenMP pools never spin
against each other. OpenMP keeps its default wait policy: ``OMP_WAIT_POLICY=PASSIVE`` (set here before) made
the GAT's many small parallel regions 1.43x slower per epoch on two threads (17.9 s against 25.7 s on the
whole graph, interleaved runs; evaluation/results/omp_wait_policy.json) and did not change the text encoder's speed.

The long benchmarks are partitioned (``assets/benchmarks/definitions.py``): each HealthyFoodSubs split and
NutriBench shard is its own run, merged by the asset that writes the report. Re-benchmarking (the weekly
schedule, the merge and re-run sensors) is in ``pipelines/automation.py``; the one-run fan-out of splits on the
multiprocess executor in ``pipelines/parallel.py``; the cluster configuration in ``pipelines/deploy/``.
"""
from dagster import (AssetSelection, Definitions, define_asset_job, load_assets_from_modules,
                     multiprocess_executor)

from assets.benchmarks import definitions as bench_defs
from assets.benchmarks import llm_selection as llm_selection_defs
from assets.embeddings import definitions as embeddings_defs
from assets.graph import definitions as graph_defs
from assets.ingest import definitions as ingest_defs
from assets.knowledge_base import definitions as kb_defs
from assets.recipes import definitions as recipe_defs
from resources import ArtifactStore, DataSources, KnowledgeBaseDB, MlflowTracker, TextEncoderResource
from resources.compute import cpu_count
from pipelines.automation import (automation_sensors, benchmark_schedules, llm_models_sensor,
                                  partitioned_benchmarks, with_benchmark_automation)
from pipelines.parallel import splits_job

all_assets = load_assets_from_modules([ingest_defs, kb_defs, recipe_defs, embeddings_defs, graph_defs, bench_defs,
                                      llm_selection_defs])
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

all_assets = with_benchmark_automation(all_assets)
# a run holds one partition of assets sharing a partitions definition: the unpartitioned benchmarks (merges
# included) are one job, the splits and the shards one job each
benchmarks_job = define_asset_job(
    "benchmarks_job", selection=AssetSelection.groups("benchmarks") - AssetSelection.assets(
        *partitioned_benchmarks(all_assets)),
    description="The unpartitioned benchmarks on the materialized artifacts, and the merges of the partitioned "
                "ones (their partitions first: healthyfoodsubs_split_job, nutribench_shards_job).")
healthyfoodsubs_split_job = define_asset_job(
    "healthyfoodsubs_split_job", selection=[bench_defs.healthyfoodsubs_split],
    description="One HealthyFoodSubs split per run (partition = split seed).")
nutribench_shards_job = define_asset_job(
    "nutribench_shards_job", selection=[bench_defs.nutribench_deterministic_shard, bench_defs.nutribench_llm_shard],
    description="One NutriBench row shard per run, both estimators.")
# HealthyFoodSubs splits as steps of one run, side by side on the multiprocess executor (max_concurrent and the
# start method from run config: pipelines/parallel.py's run_config; default one step per core)
healthyfoodsubs_splits_job = splits_job(multiprocess_executor)
benchmarks_schedules = benchmark_schedules(all_assets)

resources = {
    "data": DataSources(),
    "store": ArtifactStore(),
    "kb": KnowledgeBaseDB(),
    "text_encoder": TextEncoderResource(),
    "tracker": MlflowTracker(),
}

all_checks = [*kb_defs.kb_checks, *recipe_defs.recipe_checks, *graph_defs.graph_checks, *bench_defs.benchmark_checks]
jobs = [main_job, benchmarks_job, healthyfoodsubs_split_job, nutribench_shards_job, healthyfoodsubs_splits_job]

# the models-folder sensor feeds llm_model_profile's partitions: there when the LLM-selection assets are loaded
sensors = [*automation_sensors(all_assets),
           *([llm_models_sensor()] if any(a.key.to_user_string() == "llm_model_profile" for a in all_assets) else [])]

defs = Definitions(assets=all_assets, asset_checks=all_checks, jobs=jobs, schedules=benchmarks_schedules,
                   sensors=sensors, resources=resources)
