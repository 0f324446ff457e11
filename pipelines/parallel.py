"""HealthyFoodSubs splits side by side in one run, and the sequential-vs-parallel timing.

Each split is a partition of ``healthyfoodsubs_split`` and normally its own run (a backfill, the weekly
schedule, ``--partition K``); on a cluster the run launcher gives each run its own pod. On one machine
``healthyfoodsubs_splits_job`` puts several splits in one run instead: one op fans out a step per seed and the
multiprocess executor runs up to ``max_concurrent`` of them at once, each step recording the materialization of
its partition of ``healthyfoodsubs_split`` (same function, same report, same metadata as the asset). The
steps hold a :class:`resources.compute.CpuShare`, so two splits on two cores train with one torch thread each
instead of oversubscribing.

``python -m pipelines.parallel --splits 4 --epochs 3`` runs that job twice on the project home, with
``max_concurrent`` 1 and then 2, in a temporary Dagster instance (the reduced-protocol split reports and MLflow
runs go to a temporary folder too), and writes the wall-clock of each and their ratio.
"""
# no ``from __future__ import annotations``: Dagster reads the ops' config and resource annotations at runtime
import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

from dagster import AssetMaterialization, Config, DynamicOut, DynamicOutput, OpExecutionContext, job, op
from pydantic import Field

from assets.benchmarks.definitions import (HEALTHYFOODSUBS_SPLITS, HealthyFoodSubsConfig, healthyfoodsubs_split,
                                           healthyfoodsubs_split_metadata)
from resources import ArtifactStore, DataSources, MlflowTracker
from resources.compute import cpu_count

JOB = "healthyfoodsubs_splits_job"


class SplitSeedsConfig(Config):
    """Which split seeds the fan-out runs."""

    seeds: list[int] = Field(default=list(range(HEALTHYFOODSUBS_SPLITS)), description="Split seeds (0..9 as "
                             "published).")


@op(out=DynamicOut(int), description="One output per split seed.")
def healthyfoodsubs_seeds(config: SplitSeedsConfig):
    for seed in config.seeds:
        yield DynamicOutput(seed, mapping_key=f"seed_{seed}")


@op(description="One HealthyFoodSubs split; records the materialization of its healthyfoodsubs_split partition.")
def healthyfoodsubs_split_step(context: OpExecutionContext, config: HealthyFoodSubsConfig, seed: int,
                               data: DataSources, store: ArtifactStore, tracker: MlflowTracker) -> int:
    metadata = healthyfoodsubs_split_metadata(context, config, data, store, tracker, seed)
    context.log_event(AssetMaterialization(asset_key=healthyfoodsubs_split.key, partition=str(seed),
                                           metadata=metadata))
    return seed


def splits_job(executor_def):
    """The fan-out job on ``executor_def``: ``multiprocess_executor`` (pipelines/definitions.py; how many steps at
    once is run config, :func:`run_config`) or ``k8s_job_executor`` (pipelines/deploy/definitions.py)."""
    @job(name=JOB, executor_def=executor_def,
         description="HealthyFoodSubs splits as steps of one run, run side by side by the multiprocess executor; "
                     "each step materializes its partition of healthyfoodsubs_split.")
    def _job():
        healthyfoodsubs_seeds().map(healthyfoodsubs_split_step)

    return _job


def job_def():
    """The job with the code location's resources bound (``reconstructable`` target for :func:`execute_job`)."""
    from pipelines.definitions import defs

    return defs.get_job_def(JOB)


def run_config(home: str, data_dir: Optional[str], seeds: list[int], epochs: int, report_dir: str, tracking_uri: str,
               max_concurrent: int) -> dict:
    """Run config of the fan-out job for ``seeds`` at ``epochs`` with ``max_concurrent`` steps at once."""
    return {"ops": {"healthyfoodsubs_seeds": {"config": {"seeds": seeds}},
                    "healthyfoodsubs_split_step": {"config": {"epochs": epochs, "report_dir": report_dir,
                                                              "device": "cpu"}}},
            "resources": {"store": {"config": {"home": home}}, "data": {"config": {"data_dir": data_dir}},
                          "tracker": {"config": {"tracking_uri": tracking_uri}}},
            "execution": {"config": {"max_concurrent": max_concurrent,
                                     "start_method": {"forkserver": {"preload_modules": ["pipelines.definitions"]}}}}}


def step_times(instance, run_id: str) -> dict[str, dict[str, float]]:
    """Start (STEP_START) and end (epoch seconds) of each step of a run that ended, read from its event log by
    the build's own :func:`pipelines.build.step_times`."""
    from pipelines.build import step_times as run_step_times

    return {s.step: {"start": s.end - s.compute_s, "end": s.end}
            for s in run_step_times(list(instance.all_logs(run_id)))[0]}


def run_splits(instance, config: dict) -> dict:
    """Execute the fan-out job in ``instance``; wall-clock, step times and the per-split metadata."""
    from dagster import execute_job, reconstructable

    t0 = time.perf_counter()
    with execute_job(reconstructable(job_def), instance=instance, run_config=config) as result:
        wall = time.perf_counter() - t0
        if not result.success:
            failed = [e.step_key for e in result.all_events if e.is_step_failure]
            raise RuntimeError(f"{JOB} failed (steps {failed}); see run {result.run_id} in {instance.root_directory}")
        mats = [e.event_specific_data.materialization for e in result.all_events if e.is_step_materialization]
        run_id = result.run_id
    return {"wall_s": wall, "run_id": run_id, "steps": step_times(instance, run_id),
            "splits": {m.partition: {k: getattr(v, "value", v) for k, v in m.metadata.items()
                                     if k in ("train_s", "leak_free_Hybrid_MAP", "torch_threads", "test_queries")}
                       for m in mats}}


def overlap_s(steps: dict[str, dict[str, float]]) -> float:
    """Seconds during which at least two split steps ran at once."""
    spans = sorted((v["start"], v["end"]) for k, v in steps.items() if k.startswith("healthyfoodsubs_split_step")
                   and "start" in v and "end" in v)
    total = 0.0
    for i, (s1, e1) in enumerate(spans):
        for s2, e2 in spans[i + 1:]:
            total += max(0.0, min(e1, e2) - max(s1, s2))
    return total


def _measure_in(tmp: str, home: Path, data_dir: Optional[str], seeds: list[int], epochs: int, parallel: int,
                out: dict) -> None:
    from dagster import DagsterInstance

    tracking_uri = f"sqlite:///{Path(tmp) / 'mlflow.db'}"
    MlflowTracker(tracking_uri=tracking_uri)._setup()    # one process creates the store, not two steps at once
    with DagsterInstance.get() as instance:
        for label, conc in (("sequential", 1), ("parallel", parallel)):
            cfg = run_config(str(home), data_dir, seeds, epochs, str(Path(tmp) / f"splits_{label}"), tracking_uri,
                             conc)
            print(f"{label}: {len(seeds)} splits at {epochs} epochs, max_concurrent {conc} ...", flush=True)
            out[label] = {"max_concurrent": conc, **run_splits(instance, cfg)}
            out[label]["overlap_s"] = overlap_s(out[label]["steps"])
            print(f"{label}: {out[label]['wall_s']:.0f} s", flush=True)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def measure(home: Path, data_dir: Optional[str], splits: int, epochs: int, parallel: int) -> dict:
    """Sequential (one step at a time) then parallel (``parallel`` at once) runs of the same splits, in a
    temporary Dagster instance; their wall-clock, step spans and per-split figures."""
    seeds = list(range(splits))
    out: dict = {}
    load_before = os.getloadavg()
    old_home = os.environ.get("DAGSTER_HOME")
    with tempfile.TemporaryDirectory(prefix="hfs-timing-") as tmp:
        os.environ["DAGSTER_HOME"] = tmp           # the steps' processes open the same instance
        try:
            _measure_in(tmp, home, data_dir, seeds, epochs, parallel, out)
        finally:
            if old_home is None:
                os.environ.pop("DAGSTER_HOME", None)
            else:
                os.environ["DAGSTER_HOME"] = old_home
    seq, par = out["sequential"], out["parallel"]
    # the runs differ only in torch's thread count (two per split alone, one each side by side)
    diff = max(abs(seq["splits"][k]["leak_free_Hybrid_MAP"] - par["splits"][k]["leak_free_Hybrid_MAP"])
               for k in seq["splits"])
    return {"protocol": {"splits": splits, "seeds": seeds, "epochs": epochs,
                         "note": f"reduced protocol: {splits} splits at {epochs} GAT epochs (the benchmark runs 10 "
                                 "at 90); the same job, steps and reports, only the executor's max_concurrent differs"},
            "home": str(home), "cores": cpu_count(), "cpu": _cpu_model(), "python": sys.version.split()[0],
            "command": f"python -m pipelines.parallel --splits {splits} --epochs {epochs} --parallel {parallel}",
            "sequential_wall_s": seq["wall_s"], "parallel_wall_s": par["wall_s"],
            "speedup_parallel_vs_sequential": seq["wall_s"] / par["wall_s"],
            "parallel_overlap_s": par["overlap_s"], "max_leak_free_hybrid_map_difference": diff,
            "loadavg_1_5_15_before": load_before, "loadavg_1_5_15_after": os.getloadavg(),
            "runs": out}


def main(argv: Optional[list[str]] = None) -> int:
    from runtime.config import project_home

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--splits", type=int, default=4)
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--parallel", type=int, default=2, help="max_concurrent of the parallel run")
    ap.add_argument("--home", default=None, help="project home (default NUTRI_ATLAS_HOME)")
    ap.add_argument("--data-dir", default=None)
    ap.add_argument("--out", default="evaluation/results/healthyfoodsubs_partitions_timing.json")
    args = ap.parse_args(argv)
    home = Path(args.home) if args.home else project_home()
    from pipelines import parallel     # the job by its module name, not __main__, for the steps' processes

    report = parallel.measure(home, args.data_dir, args.splits, args.epochs, args.parallel)
    Path(args.out).write_text(json.dumps(report, indent=2, sort_keys=True, default=str) + "\n")
    print(f"sequential {report['sequential_wall_s']:.0f} s, parallel {report['parallel_wall_s']:.0f} s: "
          f"{report['speedup_parallel_vs_sequential']:.2f}x -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
