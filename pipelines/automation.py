"""Re-benchmarking: the weekly schedule, the automation conditions and sensors that re-run what changed.

* The weekly schedules (Sunday 03:00): one run per partition of every partitioned benchmark (HealthyFoodSubs
  splits, NutriBench shards, any other partitioned benchmark asset, dynamic partitions read from the instance)
  and ``benchmarks_schedule``, one run for the unpartitioned benchmarks that merge nothing.
* Partitioned benchmarks carry :func:`rerun_on_upstream_change`: when the knowledge base, the food index or
  the GAT is re-materialized, every partition below it is requested again (once nothing upstream is missing or
  in progress). ``benchmarks_rerun_sensor`` evaluates it; it is off by default on a workstation (ten
  HealthyFoodSubs splits are hours of CPU) and on in the cluster code location (``pipelines/deploy/``).
* Merges (an unpartitioned benchmark reading every partition of one) carry ``AutomationCondition.eager()``:
  once their partitions have been updated and none is missing or in progress, the merge runs.
  ``benchmarks_merge_sensor`` evaluates it and is on by default: a merge takes seconds and only follows work
  someone already started (a backfill, the schedule, one re-run partition).
* ``llm_models_sensor`` watches the models folder (``runtime.models.models_dir()``): a GGUF file with a new name
  becomes a partition of ``llm_models`` and its ``llm_model_profile`` run is requested; a known model whose
  file changed (size or modification time) is profiled again. Off by default on a workstation (one profile is
  minutes of LLM calls per model), on in the cluster code location.
"""
from __future__ import annotations

from typing import Iterable, Sequence

import json

from dagster import (AssetKey, AssetsDefinition, AutomationCondition, AutomationConditionSensorDefinition,
                     DefaultSensorStatus, RunRequest, ScheduleDefinition, ScheduleEvaluationContext,
                     SensorDefinition, SensorEvaluationContext, SensorResult, SkipReason, map_asset_specs, schedule,
                     sensor)

BENCHMARKS = "benchmarks"
WEEKLY_CRON = "0 3 * * 0"


def rerun_on_upstream_change() -> AutomationCondition:
    """True for a partition once any dependency was updated since it was last requested, with no dependency
    missing or in progress and the partition itself not in progress. Unlike ``eager()`` a partition that is
    merely missing is not requested: the first full run is a deliberate backfill, not a side effect."""
    return (AutomationCondition.any_deps_updated().since_last_handled()
            & ~AutomationCondition.any_deps_missing()
            & ~AutomationCondition.any_deps_in_progress()
            & ~AutomationCondition.in_progress()).with_label("rerun_on_upstream_change")


def _benchmarks(assets: Iterable[AssetsDefinition]) -> list[AssetsDefinition]:
    return [a for a in assets if isinstance(a, AssetsDefinition) and a.group_names_by_key.get(a.key) == BENCHMARKS]


def partitioned_benchmarks(assets: Iterable[AssetsDefinition]) -> list[AssetsDefinition]:
    """Benchmark assets with partitions (splits, shards, models)."""
    return [a for a in _benchmarks(assets) if a.partitions_def is not None]


def merge_benchmarks(assets: Sequence[AssetsDefinition]) -> list[AssetsDefinition]:
    """Unpartitioned benchmark assets that depend on a partitioned benchmark (they merge its partitions)."""
    parts = {a.key for a in partitioned_benchmarks(assets)}
    return [a for a in _benchmarks(assets) if a.partitions_def is None and set(a.dependency_keys) & parts]


def with_benchmark_automation(assets: Sequence) -> list:
    """``assets`` with the conditions above on the benchmark assets that have none of their own."""
    parts = {a.key for a in partitioned_benchmarks(assets)}
    merges = {a.key for a in merge_benchmarks(assets)}

    def apply(spec):
        if spec.automation_condition is not None:
            return spec
        if spec.key in parts:
            return spec.replace_attributes(automation_condition=rerun_on_upstream_change())
        if spec.key in merges:
            return spec.replace_attributes(automation_condition=AutomationCondition.eager())
        return spec

    return list(map_asset_specs(apply, assets))


def automation_sensors(assets: Sequence, rerun_status: DefaultSensorStatus = DefaultSensorStatus.STOPPED
                       ) -> list[AutomationConditionSensorDefinition]:
    """The merge sensor (on) and the re-run sensor (``rerun_status``) over the benchmark assets."""
    merges = [a.key for a in merge_benchmarks(assets)]
    parts = [a.key for a in partitioned_benchmarks(assets)]
    return [
        AutomationConditionSensorDefinition(
            "benchmarks_merge_sensor", target=merges, default_status=DefaultSensorStatus.RUNNING,
            description="Merges a partitioned benchmark once its partitions were updated and none is running."),
        AutomationConditionSensorDefinition(
            "benchmarks_rerun_sensor", target=parts, default_status=rerun_status,
            description="Re-runs every partition of a benchmark when the knowledge base, the food index or the "
                        "GAT it reads was re-materialized."),
    ]


def _by_partitions_def(assets: Sequence) -> list[tuple[object, list[AssetKey]]]:
    """Partitioned benchmarks grouped by partitions definition (one run may hold a partition of each)."""
    groups: dict[str, tuple[object, list[AssetKey]]] = {}
    for a in partitioned_benchmarks(assets):
        groups.setdefault(repr(a.partitions_def), (a.partitions_def, []))[1].append(a.key)
    return list(groups.values())


def _tick(context: ScheduleEvaluationContext) -> str:
    return context.scheduled_execution_time.strftime("%Y%m%dT%H%M")


def _partition_schedule(pdef, keys: list[AssetKey]) -> ScheduleDefinition:
    @schedule(name=f"{keys[0].to_python_identifier()}_schedule", cron_schedule=WEEKLY_CRON, target=keys,
              description=f"Weekly, Sunday 03:00: every partition of {', '.join(k.to_user_string() for k in keys)} "
                          "as its own run.")
    def _schedule(context: ScheduleEvaluationContext) -> list[RunRequest]:
        return [RunRequest(run_key=f"{keys[0].to_user_string()}:{pk}:{_tick(context)}", partition_key=pk)
                for pk in pdef.get_partition_keys(dynamic_partitions_store=context.instance)]

    return _schedule


def benchmark_schedules(assets: Sequence) -> list[ScheduleDefinition]:
    """The weekly re-benchmark (Sunday 03:00). A schedule targets one job and a job one partitions definition,
    so there is one schedule per partitions definition (``<first asset>_schedule``: one run per partition,
    dynamic partitions read from the instance at the tick) beside ``benchmarks_schedule`` (one run of the
    unpartitioned benchmarks that merge nothing). The merges follow their partitions (benchmarks_merge_sensor)."""
    schedules = []
    for pdef, keys in _by_partitions_def(assets):
        schedules.append(_partition_schedule(pdef, keys))
    merges = {a.key for a in merge_benchmarks(assets)}
    rest = [a.key for a in _benchmarks(assets) if a.partitions_def is None and a.key not in merges]
    schedules.append(ScheduleDefinition(
        name="benchmarks_schedule", cron_schedule=WEEKLY_CRON, target=rest,
        description="Weekly re-benchmark, Sunday 03:00: the unpartitioned benchmarks (the partitioned ones have a "
                    "schedule each; their merges follow through benchmarks_merge_sensor)."))
    return schedules


def model_files(folder) -> dict[str, list[float]]:
    """Model name -> [size, mtime] for every GGUF of the models folder: registered models by their manifest
    name, files dropped in by hand by the name registering them would give (``runtime.models.safe_name``)."""
    from runtime.models import list_models, safe_name, unregistered

    out = {}
    for m in list_models(folder):
        st = m.path(folder).stat()
        out[m.name] = [st.st_size, st.st_mtime]
    for p in unregistered(folder):
        st = p.stat()
        out[safe_name(p.stem)] = [st.st_size, st.st_mtime]
    return out


def llm_models_sensor(default_status: DefaultSensorStatus = DefaultSensorStatus.STOPPED) -> SensorDefinition:
    """New or changed GGUF files of the models folder -> partitions of ``llm_models`` and profile runs."""
    from assets.benchmarks.llm_selection import llm_model_partitions, llm_model_profile

    @sensor(name="llm_models_sensor", target=[llm_model_profile], minimum_interval_seconds=60,
            default_status=default_status,
            description="Adds each new model of the models folder to the llm_models partitions and profiles "
                        "it; re-profiles a model whose file changed.")
    def _sensor(context: SensorEvaluationContext):
        from runtime.models import models_dir

        folder = models_dir(create=False)
        if not folder.is_dir():
            return SkipReason(f"no models folder at {folder} (`nutri-atlas models add` creates it)")
        files = model_files(folder)
        seen = json.loads(context.cursor) if context.cursor else {}
        known = set(context.instance.get_dynamic_partitions(llm_model_partitions.name))
        new = sorted(set(files) - known)
        changed = sorted(n for n in set(files) & known if n in seen and seen[n] != files[n])
        cursor = json.dumps(files, sort_keys=True)       # what the folder held at this tick
        if not new and not changed:
            return SensorResult(skip_reason=f"{len(files)} model(s) in {folder}, none new or changed", cursor=cursor)
        context.log.info(f"models folder {folder}: new {new}, changed {changed}")
        return SensorResult(
            run_requests=[RunRequest(partition_key=n, run_key=f"{n}:{files[n][0]}:{files[n][1]}")
                          for n in [*new, *changed]],
            dynamic_partitions_requests=[llm_model_partitions.build_add_request(new)] if new else [],
            cursor=cursor)

    return _sensor
