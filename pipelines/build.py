"""``make run``'s build of ``main_job``: skip what is unchanged, rebuild the rest, time every step.

``python -m pipelines.build`` (what ``make run`` calls) does four things:

1. **Plan.** For every asset of ``main_job`` it computes a fingerprint of its own inputs: the source of every
   project module its code imports (:func:`assets.build_cache.code_digest`), its effective config, the data
   files it reads (:data:`DATA_INPUTS`; the whole data directory where not narrowed), the text encoder's model
   checksum where it uses one, and the library versions. It compares them with the stamp the asset got when it
   was last built here, checks that its artifacts (:data:`ARTIFACTS`) are the bytes it left, and that its
   upstream assets are unchanged. An asset is skipped only if all of that holds and no upstream asset is
   rebuilt; otherwise the plan says why it is built.
2. **Run** ``dagster job execute -j main_job`` on the assets to build (with their asset checks), or on the
   whole job when everything is to be built. Nothing is launched when nothing changed.
3. **Stamp** every asset that was materialized and whose checks all passed, with the fingerprint taken before
   the run (and only if it is still the same after the run, so an edit made during a build is not hidden).
   An asset whose checks failed loses its stamp, so it is rebuilt next time.
4. **Time**: the wall-clock of every step of the run (from its process starting to its end) and what was
   skipped and why, printed, written to ``<home>/reports/build_timing.json`` and logged to MLflow.

``python -m pipelines.build plan`` prints the plan only; ``report`` prints the last build's table again.
Running ``dagster job execute -j main_job`` by hand rebuilds everything and stamps nothing: the next
``make run`` sees the artifacts changed and rebuilds them (from the caches, so quickly).
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from assets.build_cache import DigestMemo, code_digest, digest, library_versions, tree_digest
from runtime.artifacts import (FOOD_INDEX_NAME, GAT_INDEX_NAME, GAT_MODEL_NAME, GAT_NODE_INDEX_NAME,
                               GAT_RECIPE_INDEX_NAME, GRAPH_NAME, RECIPE_INDEX_NAME, write_json)
from runtime.config import RECIPE_DB

JOB = "main_job"
BUILD_TAG = "nutri_atlas/build"
# What each asset writes, relative to the project home: an asset is skipped only if these are the bytes it left.
ARTIFACTS: dict[str, list[str]] = {
    "sr28_records": ["staging/sr28"], "sr_legacy_records": ["staging/sr_legacy"],
    "foundation_records": ["staging/foundation"],
    "fndds_records": ["staging/fndds_2017_2018", "staging/fndds_2021_2023"],
    "knowledge_base": ["kb.duckdb"],
    "food_text_index": [f"artifacts/{FOOD_INDEX_NAME}"],
    "recipe_knowledge": [RECIPE_DB, "reports/recipes_validation.json"],
    "recipe_text_index": [f"artifacts/{RECIPE_INDEX_NAME}"],
    "food_graph": [f"artifacts/{GRAPH_NAME}"],
    "gat_embeddings": [f"artifacts/{n}" for n in (GAT_MODEL_NAME, GAT_INDEX_NAME, GAT_NODE_INDEX_NAME,
                                                  GAT_RECIPE_INDEX_NAME)],
}
# The data each asset reads, relative to the data directory; an asset not listed depends on the whole
# directory (the safe default: a new reader of a new file can never be skipped wrongly). A function of the
# asset's config where the config names a file.
DATA_INPUTS: dict[str, Any] = {
    "sr28_records": ["usda"], "sr_legacy_records": ["usda"], "foundation_records": ["usda"],
    "fndds_records": ["fndds"], "knowledge_base": ["usda", "fndds"],
    "food_text_index": [], "recipe_text_index": [], "gat_embeddings": [],
    "food_graph": lambda cfg: [cfg["substitutions"]],
}


# --------------------------------------------------------------------------- the job's assets


@dataclass
class AssetNode:
    """One asset of the job as the plan sees it."""

    name: str
    parents: list[str]
    check_ops: list[str]
    module: str
    config: dict[str, Any]
    resources: list[str]


def job_assets(run_config: dict | None = None) -> list[AssetNode]:
    """The assets of ``main_job`` in topological order, with their effective op config."""
    from pipelines.definitions import defs, main_job_selection

    graph = defs.resolve_asset_graph()
    selected = main_job_selection.resolve(graph)
    ops_config = (run_config or {}).get("ops", {})
    out = []
    for key in graph.toposorted_asset_keys:
        if key not in selected:
            continue
        node = graph.get(key)
        ad = node.assets_def
        fn = ad.op.compute_fn.decorated_fn
        cfg: dict[str, Any] = {}
        param = inspect.signature(fn).parameters.get("config")
        if param is not None and inspect.isclass(param.annotation):
            cfg = param.annotation().model_dump()
        cfg.update(ops_config.get(ad.op.name, {}).get("config", {}))
        name = key.to_user_string()
        out.append(AssetNode(name=name, parents=sorted(p.to_user_string() for p in node.parent_keys if p in selected),
                             check_ops=sorted(f"{key.to_python_identifier()}_{c.name}" for c in node.check_keys),
                             module=fn.__module__, config=cfg,
                             resources=sorted(k for k in ad.required_resource_keys if k != "io_manager")))
    return out


# --------------------------------------------------------------------------- fingerprints


@dataclass
class BuildContext:
    """Where the build reads and writes, and the resources' settings as the run config gives them."""

    home: Path
    data: Path
    encoder: dict[str, str]
    memo: DigestMemo
    tracker: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_run_config(cls, run_config: dict | None = None) -> "BuildContext":
        from resources import ArtifactStore, DataSources, TextEncoderResource

        res = {k: (v or {}).get("config", {}) for k, v in ((run_config or {}).get("resources") or {}).items()}
        home = ArtifactStore(**res.get("store", {})).layout.root
        data = DataSources(**res.get("data", {})).root
        encoder = TextEncoderResource(**res.get("text_encoder", {})).fingerprint()
        return cls(home=home, data=data, encoder=encoder, memo=DigestMemo(home / "build" / "digests.json"),
                   tracker=res.get("tracker", {}))

    @property
    def stamps_path(self) -> Path:
        return self.home / "build" / "stamps.json"

    def read_stamps(self) -> dict[str, dict]:
        return json.loads(self.stamps_path.read_text()) if self.stamps_path.exists() else {}

    def write_stamps(self, stamps: dict[str, dict]) -> None:
        write_json(self.stamps_path, stamps)


def own_inputs(node: AssetNode, ctx: BuildContext, libraries: dict[str, str]) -> dict[str, Any]:
    """The asset's own inputs, each as a digest map: code files, config, data files, encoder, libraries."""
    spec = DATA_INPUTS.get(node.name)
    paths = spec(node.config) if callable(spec) else spec
    if paths is None:
        data = tree_digest(ctx.data, ctx.memo)
    else:
        data = {}
        for rel in paths:
            data.update({f"{rel}/{k}" if (ctx.data / rel).is_dir() else rel: v
                         for k, v in tree_digest(ctx.data / rel, ctx.memo).items()})
            if not (ctx.data / rel).exists():
                data[rel] = "missing"
    return {"code": code_digest(node.module), "config": node.config, "data": data,
            "encoder": ctx.encoder if "text_encoder" in node.resources else None, "libraries": libraries}


def artifact_identity(name: str, ctx: BuildContext) -> tuple[str | None, list[str]]:
    """Digest of an asset's artifacts and the declared paths that are missing (``None`` when undeclared)."""
    if name not in ARTIFACTS:
        return None, []
    files, missing = {}, []
    for rel in ARTIFACTS[name]:
        path = ctx.home / rel
        if not path.exists():
            missing.append(rel)
            continue
        files.update({f"{rel}/{k}" if path.is_dir() else rel: v for k, v in tree_digest(path, ctx.memo).items()})
    return digest(files), missing


def _changed(old: dict, new: dict, what: str, limit: int = 4) -> list[str]:
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    if not keys:
        return []
    shown = ", ".join(keys[:limit]) + (f" (+{len(keys) - limit} more)" if len(keys) > limit else "")
    return [f"{what} changed: {shown}"]


def input_changes(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Why two sets of :func:`own_inputs` differ, in words (empty when they are the same)."""
    reasons = _changed(old.get("code", {}), new["code"], "code")
    if old.get("config") != new["config"]:
        keys = sorted(k for k in set(old.get("config", {})) | set(new["config"])
                      if old.get("config", {}).get(k) != new["config"].get(k))
        reasons.append("config changed: " + ", ".join(f"{k} {old.get('config', {}).get(k)!r} -> "
                                                      f"{new['config'].get(k)!r}" for k in keys))
    reasons += _changed(old.get("data", {}), new["data"], "data")
    if old.get("encoder") != new["encoder"]:
        reasons.append("text encoder changed")
    if old.get("libraries") != new["libraries"]:
        lib_old, lib_new = old.get("libraries", {}), new["libraries"]
        reasons.append("libraries changed: " + ", ".join(f"{k} {lib_old.get(k)} -> {lib_new.get(k)}" for k in
                                                         sorted(set(lib_old) | set(lib_new))
                                                         if lib_old.get(k) != lib_new.get(k)))
    return reasons


# --------------------------------------------------------------------------- the plan


@dataclass
class AssetPlan:
    """What the build does with one asset, and why."""

    name: str
    build: bool
    reasons: list[str]
    inputs: dict[str, Any] = field(repr=False)
    parents: list[str]
    check_ops: list[str]
    stamp: dict | None = field(default=None, repr=False)

    @property
    def why(self) -> str:
        if self.build:
            return "; ".join(self.reasons)
        s = self.stamp or {}
        return f"unchanged since run {str(s.get('run_id', '?'))[:8]} ({s.get('built_at', '?')})"


def make_plan(nodes: list[AssetNode], ctx: BuildContext, force: bool = False) -> list[AssetPlan]:
    """Decide, in topological order, which assets are rebuilt (see the module docstring)."""
    stamps = ctx.read_stamps()
    libraries = library_versions()
    plans: dict[str, AssetPlan] = {}
    for node in nodes:
        inputs = own_inputs(node, ctx, libraries)
        stamp = stamps.get(node.name)
        reasons: list[str] = []
        ident, missing = artifact_identity(node.name, ctx)
        if force:
            reasons.append("forced")
        if node.name not in ARTIFACTS:
            reasons.append("its artifacts are not declared in pipelines/build.py: always built")
        elif stamp is None:
            reasons.append("never built by `make run` in this home (no stamp)")
        else:
            reasons += input_changes(stamp["inputs"], inputs)
            if missing:
                reasons.append("artifact missing: " + ", ".join(missing))
            elif ident != stamp.get("identity"):
                reasons.append("its artifacts changed since it was built")
        rebuilt = [u for u in node.parents if plans[u].build]
        if rebuilt:
            reasons.append("upstream rebuilt: " + ", ".join(rebuilt))
        changed = [u for u in node.parents if stamp is not None and not plans[u].build
                   and artifact_identity(u, ctx)[0] != stamp.get("upstream", {}).get(u)]
        if changed:
            reasons.append("upstream changed since it was built: " + ", ".join(changed))
        plans[node.name] = AssetPlan(node.name, bool(reasons), reasons, inputs, node.parents, node.check_ops, stamp)
    ctx.memo.save()
    return list(plans.values())


def print_plan(plans: list[AssetPlan], ctx: BuildContext, out=sys.stdout) -> None:
    print(f"build plan for {JOB} (home {ctx.home}, data {ctx.data}):", file=out)
    for p in plans:
        print(f"  {p.name:<20} {'build' if p.build else 'skip ':<5}  {p.why}", file=out)


# --------------------------------------------------------------------------- run, stamp, time


def op_selection(plans: list[AssetPlan]) -> list[str] | None:
    """The ops to execute (assets to build and their checks); ``None`` = the whole job."""
    todo = [p for p in plans if p.build]
    if len(todo) == len(plans):
        return None
    return [name for p in todo for name in [p.name, *p.check_ops]]


def run_job(selection: list[str] | None, config_files: list[str], build_id: str) -> int:
    """``dagster job execute`` the selection (streaming its output); returns its exit status."""
    cmd = [str(Path(sys.executable).with_name("dagster")), "job", "execute", "-m", "pipelines.definitions", "-j", JOB,
           "--tags", json.dumps({BUILD_TAG: build_id})]
    if selection is not None:
        cmd += ["-o", ",".join(selection)]
    for f in config_files:
        cmd += ["-c", f]
    return subprocess.call(cmd)


def run_events(build_id: str) -> tuple[str | None, list]:
    """The Dagster run launched with ``build_id`` and its event records (oldest first)."""
    from dagster import DagsterInstance, RunsFilter

    instance = DagsterInstance.get()
    runs = instance.get_runs(filters=RunsFilter(tags={BUILD_TAG: build_id}), limit=1)
    if not runs:
        return None, []
    return runs[0].run_id, instance.all_logs(runs[0].run_id)


@dataclass
class StepTime:
    """One step of the run: its wall-clock from the process starting to its end, its compute from STEP_START to
    its end, how it ended and when (epoch seconds)."""

    step: str
    status: str
    wall_s: float
    compute_s: float
    end: float


def step_times(events: list) -> tuple[list[StepTime], float, set[str], dict[str, bool]]:
    """Per-step times, the run's wall-clock, the assets materialized and every check's outcome (by op)."""
    from dagster import DagsterEventType as E

    first: dict[str, float] = {}
    start: dict[str, float] = {}
    steps: list[StepTime] = []
    materialized: set[str] = set()
    checks: dict[str, bool] = {}
    t0 = events[0].timestamp if events else 0.0
    t1 = events[-1].timestamp if events else 0.0
    for rec in events:
        ev = rec.dagster_event
        if ev is None:
            continue
        key = ev.step_key
        if ev.event_type == E.STEP_WORKER_STARTING:             # the step's process is being launched
            first[key] = rec.timestamp
        elif ev.event_type == E.STEP_START:
            start[key] = rec.timestamp
            first.setdefault(key, rec.timestamp)
        elif ev.event_type in (E.STEP_SUCCESS, E.STEP_FAILURE, E.STEP_SKIPPED):
            status = {E.STEP_SUCCESS: "built", E.STEP_FAILURE: "failed", E.STEP_SKIPPED: "not run"}[ev.event_type]
            steps.append(StepTime(key, status, rec.timestamp - first.get(key, rec.timestamp),
                                  rec.timestamp - start.get(key, rec.timestamp), rec.timestamp))
        elif ev.event_type == E.ASSET_MATERIALIZATION:
            materialized.add(ev.asset_key.to_user_string())
        elif ev.event_type == E.ASSET_CHECK_EVALUATION:
            checks[key] = bool(ev.event_specific_data.passed)
    return steps, t1 - t0, materialized, checks


def stamp_built(plans: list[AssetPlan], nodes: list[AssetNode], ctx: BuildContext, run_id: str | None,
                materialized: set[str], checks: dict[str, bool]) -> dict[str, str]:
    """Stamp the assets built with all checks passed and inputs unchanged since the plan; unstamp the rest of
    those planned for a build. Returns a note per planned asset that did not get a stamp."""
    stamps = ctx.read_stamps()
    notes: dict[str, str] = {}
    libraries = library_versions()
    by_name = {n.name: n for n in nodes}
    for p in plans:
        if not p.build:
            continue
        failed = [c for c in p.check_ops if not checks.get(c, False)]
        if p.name not in materialized:
            notes[p.name] = "not materialized"
        elif failed:
            notes[p.name] = "checks failed or did not run: " + ", ".join(failed)
        elif p.name not in ARTIFACTS:
            notes[p.name] = "artifacts not declared"
        elif input_changes(p.inputs, own_inputs(by_name[p.name], ctx, libraries)):
            notes[p.name] = "inputs changed during the build: rebuilt next time"
        if p.name in notes:
            stamps.pop(p.name, None)
            continue
        ident, _ = artifact_identity(p.name, ctx)
        stamps[p.name] = {"inputs": p.inputs, "identity": ident, "run_id": run_id,
                          "built_at": time.strftime("%Y-%m-%d %H:%M:%S"),
                          "upstream": {u: artifact_identity(u, ctx)[0] for u in p.parents}}
    ctx.write_stamps(stamps)
    ctx.memo.save()
    return notes


def timing_report(plans: list[AssetPlan], steps: list[StepTime], run_s: float, total_s: float, run_id: str | None,
                  notes: dict[str, str]) -> dict[str, Any]:
    """The build's table: one row per asset (its checks summed into it) and the totals."""
    by_step = {s.step: s for s in steps}
    rows = []
    for p in plans:
        own = by_step.get(p.name)
        check_s = sum(by_step[c].wall_s for c in p.check_ops if c in by_step)
        if not p.build:
            status, wall = "skipped", 0.0
        elif own is None:
            status, wall = "not run", 0.0
        else:
            status, wall = own.status, own.wall_s
        rows.append({"asset": p.name, "status": status, "wall_s": round(wall, 1),
                     "compute_s": round(own.compute_s, 1) if own and p.build else 0.0,
                     "checks_s": round(check_s, 1), "why": p.why, "note": notes.get(p.name, "")})
    return {"job": JOB, "run_id": run_id, "run_s": round(run_s, 1), "build_s": round(total_s, 1),
            "built": sum(r["status"] == "built" for r in rows), "skipped": sum(r["status"] == "skipped" for r in rows),
            "failed": sum(r["status"] == "failed" for r in rows), "steps": rows}


def format_report(report: dict[str, Any]) -> str:
    lines = [f"{report['job']} build: {report['built']} built, {report['skipped']} skipped, {report['failed']} failed "
             f"in {report['build_s']:.0f} s (Dagster run {str(report['run_id'] or '-')[:8]}: {report['run_s']:.0f} s)",
             f"  {'asset':<20} {'status':<8} {'wall s':>8} {'checks s':>8}  why"]
    for r in report["steps"]:
        why = r["why"] + (f" [{r['note']}]" if r["note"] else "")
        lines.append(f"  {r['asset']:<20} {r['status']:<8} {r['wall_s']:>8.1f} {r['checks_s']:>8.1f}  {why}")
    return "\n".join(lines)


def log_to_mlflow(report: dict[str, Any], path: Path, tracker: dict[str, Any]) -> str:
    """One MLflow run per build: every asset's wall-clock as ``step_s.<asset>``, the totals, the table."""
    from resources import MlflowTracker

    with MlflowTracker(**tracker).start(run_name=f"{JOB} build", tags={"dagster.run_id": report["run_id"] or "",
                                                              "nutri_atlas.kind": "build"}) as mlflow:
        mlflow.log_metrics({f"step_s.{r['asset']}": r["wall_s"] + r["checks_s"] for r in report["steps"]})
        mlflow.log_metrics({"build_s": report["build_s"], "run_s": report["run_s"], "assets_built": report["built"],
                            "assets_skipped": report["skipped"], "assets_failed": report["failed"]})
        mlflow.log_artifact(str(path))
        return MlflowTracker.active_run_id()


def load_run_config(files: list[str]) -> dict:
    """Merge run config files the way ``dagster job execute -c`` does (the first file wins per key)."""
    import yaml

    merged: dict = {}

    def merge(a: dict, b: dict) -> dict:
        for k, v in b.items():
            if k in a and isinstance(a[k], dict) and isinstance(v, dict):
                merge(a[k], v)
            else:
                a.setdefault(k, v)
        return a

    for f in files:
        merge(merged, yaml.safe_load(Path(f).read_text()) or {})
    return merged


def build(config_files: list[str], force: bool = False, plan_only: bool = False) -> int:
    """Plan, run, stamp and time one build; returns the job's exit status (0 when nothing was to be built)."""
    t0 = time.perf_counter()
    run_config = load_run_config(config_files)
    ctx = BuildContext.from_run_config(run_config)
    nodes = job_assets(run_config)
    plans = make_plan(nodes, ctx, force)
    print_plan(plans, ctx)
    if plan_only:
        return 0
    os.environ.setdefault("DAGSTER_HOME", str(ctx.home / "dagster"))
    Path(os.environ["DAGSTER_HOME"]).mkdir(parents=True, exist_ok=True)
    build_id = uuid.uuid4().hex
    rc, run_id, steps, run_s, materialized, checks = 0, None, [], 0.0, set(), {}
    if any(p.build for p in plans):
        rc = run_job(op_selection(plans), config_files, build_id)
        run_id, events = run_events(build_id)
        steps, run_s, materialized, checks = step_times(events)
    notes = stamp_built(plans, nodes, ctx, run_id, materialized, checks)
    report = timing_report(plans, steps, run_s, time.perf_counter() - t0, run_id, notes)
    path = ctx.home / "reports" / "build_timing.json"
    write_json(path, report)
    report["mlflow_run_id"] = log_to_mlflow(report, path, ctx.tracker)
    write_json(path, report)
    print(format_report(report))
    return rc


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.build", description=__doc__.split("\n")[0])
    parser.add_argument("command", nargs="?", default="run", choices=["run", "plan", "report"])
    parser.add_argument("-c", "--config", action="append", default=[], help="Dagster run config file(s).")
    parser.add_argument("--force", action="store_true", help="Rebuild every asset.")
    args = parser.parse_args(argv)
    if args.command == "report":
        from runtime.config import HomeLayout

        path = HomeLayout.default().reports / "build_timing.json"
        if not path.exists():
            print(f"No build report at {path}: run `make run` first.", file=sys.stderr)
            return 2
        print(format_report(json.loads(path.read_text())))
        return 0
    return build(args.config, force=args.force, plan_only=args.command == "plan")


if __name__ == "__main__":
    sys.exit(main())
