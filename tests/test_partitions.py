"""Benchmarks as partitions: HealthyFoodSubs splits and NutriBench shards each materialized as its own run and
merged into the report the unpartitioned benchmark writes; the regression check, the automation conditions and
schedules that re-run them; the one-run fan-out of splits on the multiprocess executor.

Everything runs the real assets on the miniature runtime home (26 foods, a briefly trained GAT) at 2 epochs.
"""
from __future__ import annotations

import datetime
import json
import os
from pathlib import Path

import pandas as pd
import pytest
from dagster import AssetKey, AssetMaterialization, DagsterInstance, materialize

from assets.benchmarks import definitions as bench
from assets.benchmarks.healthyfoodsubs import merge_split_reports, run_healthyfoodsubs
from evaluation.healthyfoodsubs import SubsConfig
from evaluation.nutribench import merge_nutribench_shards, run_nutribench, run_nutribench_shard, shard_bounds
from resources import ArtifactStore, DataSources, MlflowTracker
from runtime.config import HomeLayout
from tests.partitions_fixture import MEALS, write_partitions_home


@pytest.fixture(scope="module")
def subs_home(tmp_path_factory, encoder):
    return write_partitions_home(tmp_path_factory.mktemp("partitions"), encoder)


def _resources(home: Path, data: Path) -> dict:
    return {"data": DataSources(data_dir=str(data)), "store": ArtifactStore(home=str(home)),
            "tracker": MlflowTracker(tracking_uri=f"sqlite:///{home / 'mlflow.db'}")}


def _subs_cfg(data: Path, splits: int = 2) -> SubsConfig:
    root = data / "healthyfoodsubs"
    return SubsConfig(pairs_path=str(root / "final_substitution_2023.csv"),
                      categories_path=str(root / "usda" / "food_category.csv"), splits=splits, epochs=2)


# --------------------------------------------------------------------------- NutriBench shards


def test_shard_bounds_tile_the_rows_at_batch_multiples():
    assert shard_bounds(10, 3, 2) == [(0, 4), (4, 8), (8, 10)]
    assert shard_bounds(130, 4, 64) == [(0, 64), (64, 128), (128, 130), (130, 130)]
    for n, k, a in [(0, 2, 8), (1, 4, 1), (97, 5, 8), (640, 4, 64)]:
        b = shard_bounds(n, k, a)
        assert len(b) == k and b[0][0] == 0 and b[-1][1] == n
        assert all(s1 == e0 for (_, e0), (s1, _) in zip(b, b[1:]))
        assert all(s % a == 0 for s, _ in b if s < n)
    with pytest.raises(ValueError):
        shard_bounds(10, 0)


def test_nutribench_shards_merge_into_the_unsharded_report(subs_home):
    home, _, csv = subs_home
    layout = HomeLayout(home)
    pred, metrics, _, paths = run_nutribench(csv, "deterministic", "full", layout=layout, progress=False, batch_size=2)
    whole = json.loads(paths["report"].read_text())
    whole_pred = pd.read_csv(paths["predictions"])
    for k in range(3):
        summary, _ = run_nutribench_shard(csv, k, 3, "deterministic", "full", layout=layout, progress=False,
                                          batch_size=2)
        assert summary["end"] - summary["start"] == [4, 4, 3][k]
    mpred, mmetrics, mcfg, mpaths = merge_nutribench_shards(csv, 3, "deterministic", "full", layout=layout)
    assert mpaths["report"] == paths["report"]                  # the same file as the unsharded run
    timing = {"wall_s", "meals_per_s"}
    assert {k: v for k, v in mmetrics.items() if k not in timing} == {k: v for k, v in metrics.items() if k not in timing}
    assert 0 < metrics["all/carb_acc"] < 1                      # a benchmark that can tell rows apart
    merged = json.loads(mpaths["report"].read_text())
    assert mcfg["shards"] == 3 and merged["config"]["shards"] == 3
    for key in ("metrics", "error_breakdown", "usa_vs_other", "table", "worst_20_carb", "rows", "data_sha256"):
        if key == "metrics":
            assert {k: v for k, v in merged[key].items() if k not in timing} == \
                {k: v for k, v in whole[key].items() if k not in timing}
        else:
            assert merged[key] == whole[key], key
    pd.testing.assert_frame_equal(pd.read_csv(mpaths["predictions"]), whole_pred)
    assert mpred.pred_carb.tolist() == pred.pred_carb.tolist()


def test_nutribench_merge_refuses_missing_stale_or_mismatched_shards(subs_home, tmp_path):
    home, _, csv = subs_home
    layout = HomeLayout(home)
    for k in range(2):
        run_nutribench_shard(csv, k, 2, "deterministic", "paper", layout=layout, progress=False, batch_size=4)
    merge_nutribench_shards(csv, 2, "deterministic", "paper", layout=layout)        # complete: merges
    run_nutribench_shard(csv, 0, 3, "deterministic", "paper", layout=layout, progress=False, batch_size=4)
    with pytest.raises(FileNotFoundError, match=r"shard\(s\) \[1, 2\] of 3"):
        merge_nutribench_shards(csv, 3, "deterministic", "paper", layout=layout)
    with pytest.raises(ValueError, match="limit"):
        merge_nutribench_shards(csv, 2, "deterministic", "paper", limit=5, layout=layout)
    other = tmp_path / csv.name                                 # same name, other rows: another data file
    pd.read_csv(csv).head(5).to_csv(other, index=False)
    with pytest.raises(ValueError, match="another data"):
        merge_nutribench_shards(other, 2, "deterministic", "paper", layout=layout)


def test_nutribench_shard_assets_and_merge_asset(subs_home):
    home, data, csv = subs_home
    instance = DagsterInstance.ephemeral()
    cfg = {"data_path": str(csv), "kb": "full"}
    for k in bench.nutribench_shard_partitions.get_partition_keys():
        res = materialize([bench.nutribench_deterministic_shard], partition_key=k, instance=instance,
                          resources=_resources(home, data),
                          run_config={"ops": {"nutribench_deterministic_shard": {"config": cfg}}})
        assert res.success
    assert instance.get_materialized_partitions(AssetKey("nutribench_deterministic_shard")) == {"0", "1", "2", "3"}
    res = materialize([bench.nutribench_deterministic, *bench.benchmark_checks[1:2]], instance=instance,
                      selection=[bench.nutribench_deterministic], resources=_resources(home, data),
                      run_config={"ops": {"nutribench_deterministic": {"config": cfg}}})
    assert res.success
    meta = res.get_asset_materialization_events()[0].materialization.metadata
    assert meta["shards"].value == 4 and meta["dagster/row_count"].value == len(MEALS)
    report = json.loads(Path(meta["report"].value).read_text())
    assert report["rows"] == len(MEALS) and report["config"]["shards"] == 4
    assert Path(meta["report"].value).name == "nutribench_deterministic_full.json"


# --------------------------------------------------------------------------- HealthyFoodSubs splits


def test_healthyfoodsubs_split_partitions_merge_like_one_run(subs_home):
    home, data, _ = subs_home
    instance = DagsterInstance.ephemeral()
    run_cfg = {"ops": {"healthyfoodsubs_split": {"config": {"epochs": 2, "device": "cpu"}}}}
    # partition 1 fails first (its pair file is missing) and is re-run alone
    bad = {"ops": {"healthyfoodsubs_split": {"config": {"epochs": 2, "pairs_path": str(data / "nope.csv")}}}}
    failed = materialize([bench.healthyfoodsubs_split], partition_key="1", instance=instance,
                         resources=_resources(home, data), run_config=bad, raise_on_error=False)
    assert not failed.success
    for k in ("0", "1"):
        assert materialize([bench.healthyfoodsubs_split], partition_key=k, instance=instance,
                           resources=_resources(home, data), run_config=run_cfg).success
    key = AssetKey("healthyfoodsubs_split")
    assert instance.get_materialized_partitions(key) == {"0", "1"}
    layout = HomeLayout(home)
    with pytest.raises(FileNotFoundError, match=r"seed\(s\) \[2\]"):
        merge_split_reports(layout, [0, 1, 2])
    res = materialize([bench.healthyfoodsubs, bench.benchmark_checks[0]], instance=instance,
                      resources=_resources(home, data),
                      run_config={"ops": {"healthyfoodsubs": {"config": {"seeds": [0, 1]}}}})
    assert res.success
    merged = json.loads((layout.reports / "healthyfoodsubs.json").read_text())
    assert merged["splits_run"] == 2 and merged["seeds"] == [0, 1] and merged["config"]["epochs"] == 2
    # the same two splits in one process: the same report, figure for figure
    one, _ = run_healthyfoodsubs(_subs_cfg(data), layout, progress=False, device="cpu")
    for variant in ("faithful", "leak_free"):
        for ranker in ("GAT", "Text", "Hybrid"):
            for m in ("MAP", "RR@10"):
                assert merged["rankers"][variant][ranker][m]["mean"] == \
                    pytest.approx(one["rankers"][variant][ranker][m]["mean"], abs=1e-6)
    assert merged["comparison_table"].count("\n") == one["comparison_table"].count("\n")
    assert merged["kb_checksum"] == one["kb_checksum"] and merged["data_checksum"] == one["data_checksum"]
    check = res.get_asset_check_evaluations()[0]
    assert check.passed and check.metadata["reason"].value == "no previous materialization"


def test_split_reports_of_another_protocol_or_knowledge_base_are_refused(subs_home, tmp_path):
    from assets.benchmarks.healthyfoodsubs import run_healthyfoodsubs_split

    home, data, _ = subs_home
    layout = HomeLayout(home)
    for seed in (0, 1):
        run_healthyfoodsubs_split(_subs_cfg(data), seed, layout, progress=False, device="cpu", report_dir=tmp_path)
    assert merge_split_reports(layout, [0, 1], tmp_path)[0]["splits_run"] == 2
    other = json.loads((tmp_path / "seed_1.json").read_text())
    (tmp_path / "seed_1.json").write_text(json.dumps({**other, "config": {**other["config"], "epochs": 3}}))
    with pytest.raises(ValueError, match="protocol.*epochs"):
        merge_split_reports(layout, [0, 1], tmp_path)
    (tmp_path / "seed_1.json").write_text(json.dumps({**other, "kb_checksum": "0" * 16}))
    with pytest.raises(ValueError, match=r"seed\(s\) \[1\] were computed on another knowledge base"):
        merge_split_reports(layout, [0, 1], tmp_path)


def test_regression_check_flags_a_drop_beyond_the_tolerance(tmp_path):
    from dagster import AssetSelection

    instance = DagsterInstance.ephemeral()
    key = AssetKey("healthyfoodsubs")
    same = {"splits": 10, "epochs": 90, "data_checksum": "abc"}

    def report(**figures):
        instance.report_runless_asset_event(AssetMaterialization(asset_key=key, metadata={**same, **figures}))

    def evaluate():
        res = materialize([bench.healthyfoodsubs, bench.benchmark_checks[0]], instance=instance,
                          selection=AssetSelection.checks(bench.benchmark_checks[0]),
                          resources=_resources(tmp_path, tmp_path))
        return res.get_asset_check_evaluations()[0]

    report(leak_free_Hybrid_MAP=0.300, leak_free_Hybrid_RR_at_10=0.7)
    report(leak_free_Hybrid_MAP=0.285)                       # -1.5 points: within the 2-point tolerance
    assert evaluate().passed
    report(leak_free_Hybrid_MAP=0.255)                       # -3 points against the previous one
    ev = evaluate()
    assert not ev.passed and ev.metadata["compared"].value is True
    assert "leak_free_Hybrid_MAP" in ev.metadata["regressions"].value
    assert ev.metadata["delta_leak_free_Hybrid_MAP"].value == pytest.approx(-0.03)
    instance.report_runless_asset_event(AssetMaterialization(asset_key=key, metadata={
        **same, "epochs": 3, "leak_free_Hybrid_MAP": 0.10}))  # a quick run is not compared with a full one
    ev = evaluate()
    assert ev.passed and ev.metadata["compared"].value is False and "epochs" in ev.metadata["reason"].value
    assert bench.regressions({"a": 0.5}, {"a": 0.52}, ("a",), 0.01) == {
        "a": {"previous": 0.52, "current": 0.5, "delta": pytest.approx(-0.02)}}


# --------------------------------------------------------------------------- schedules and automation


def test_weekly_schedules_request_every_partition(tmp_path):
    from dagster import build_schedule_context

    from pipelines.definitions import defs

    instance = DagsterInstance.local_temp(tempdir=str(tmp_path))     # a schedule reads it through a reference
    schedules = {s.name: s for s in defs.get_repository_def().schedule_defs}
    assert {"benchmarks_schedule", "healthyfoodsubs_split_schedule", "nutribench_deterministic_shard_schedule"} <= \
        set(schedules)
    ctx = build_schedule_context(instance=instance, scheduled_execution_time=datetime.datetime(2026, 12, 20, 3))
    splits = schedules["healthyfoodsubs_split_schedule"](ctx)
    assert sorted(r.partition_key for r in splits) == [str(s) for s in range(10)]
    assert len({r.run_key for r in splits}) == 10
    shards = schedules["nutribench_deterministic_shard_schedule"](ctx)
    assert sorted(r.partition_key for r in shards) == ["0", "1", "2", "3"]
    repo = defs.get_repository_def()
    shard_job = repo.get_job(schedules["nutribench_deterministic_shard_schedule"].job_name)
    assert {k.to_user_string() for k in shard_job.asset_layer.selected_asset_keys} == {
        "nutribench_deterministic_shard", "nutribench_llm_shard"}
    job = repo.get_job(schedules["benchmarks_schedule"].job_name)
    targeted = {k.to_user_string() for k in job.asset_layer.selected_asset_keys}
    assert "recipe_bench" in targeted and not targeted & {"healthyfoodsubs", "healthyfoodsubs_split",
                                                         "nutribench_deterministic", "nutribench_llm_shard"}
    assert all(s.cron_schedule == "0 3 * * 0" for s in schedules.values())


def test_a_new_gat_reruns_every_split_and_the_merge_follows_them():
    from dagster import evaluate_automation_conditions

    from pipelines.definitions import defs

    instance = DagsterInstance.ephemeral()
    split, merge = AssetKey("healthyfoodsubs_split"), AssetKey("healthyfoodsubs")
    first = evaluate_automation_conditions(defs=defs, instance=instance)
    assert first.get_requested_partitions(split) == set()      # missing splits are a backfill, not a side effect
    for k in ("food_text_index", "gat_embeddings"):
        instance.report_runless_asset_event(AssetMaterialization(asset_key=k))
    second = evaluate_automation_conditions(defs=defs, instance=instance, cursor=first.cursor)
    assert second.get_requested_partitions(split) == {str(s) for s in range(10)}
    assert second.get_requested_partitions(merge) == set()
    assert second.get_requested_partitions(AssetKey("nutribench_deterministic_shard")) == set()  # no KB yet
    for s in range(10):
        instance.report_runless_asset_event(AssetMaterialization(asset_key=split, partition=str(s)))
    third = evaluate_automation_conditions(defs=defs, instance=instance, cursor=second.cursor)
    assert third.get_num_requested(merge) == 1
    assert third.get_requested_partitions(split) == set()        # its own update does not re-run it


# --------------------------------------------------------------------------- the one-run fan-out


def test_multiprocess_executor_runs_split_partitions_side_by_side(subs_home, monkeypatch):
    from pipelines.parallel import measure

    home, data, _ = subs_home
    monkeypatch.setenv("DAGSTER_HOME", os.environ.get("DAGSTER_HOME", str(home)))
    report = measure(home, str(data), splits=2, epochs=2, parallel=2)
    seq, par = report["runs"]["sequential"], report["runs"]["parallel"]
    assert set(seq["splits"]) == set(par["splits"]) == {"0", "1"}
    assert seq["overlap_s"] == 0 and report["parallel_overlap_s"] > 0     # one at a time, then side by side
    assert report["max_leak_free_hybrid_map_difference"] < 0.05     # only torch's thread count differs
    assert report["speedup_parallel_vs_sequential"] == pytest.approx(seq["wall_s"] / par["wall_s"])
    assert len([k for k in par["steps"] if k.startswith("healthyfoodsubs_split_step")]) == 2


def test_models_sensor_adds_new_gguf_files_as_partitions_and_reprofiles_changed_ones(tmp_path, monkeypatch):
    from dagster import build_sensor_context

    from pipelines.automation import llm_models_sensor

    monkeypatch.setenv("NUTRI_ATLAS_MODELS", str(tmp_path / "models"))
    sensor = llm_models_sensor()
    instance = DagsterInstance.ephemeral()
    assert "no models folder" in sensor(build_sensor_context(instance=instance)).skip_message
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "tiny model Q4.gguf").write_bytes(b"GGUF" + bytes(16))     # dropped in by hand
    first = sensor(build_sensor_context(instance=instance))
    assert [r.partition_key for r in first.run_requests] == ["tiny-model-Q4"]
    (add,) = first.dynamic_partitions_requests
    assert add.partitions_def_name == "llm_models" and list(add.partition_keys) == ["tiny-model-Q4"]
    instance.add_dynamic_partitions("llm_models", ["tiny-model-Q4"])           # what the daemon does with it
    second = sensor(build_sensor_context(instance=instance, cursor=first.cursor))
    assert not second.run_requests and "none new or changed" in second.skip_reason.skip_message
    with open(tmp_path / "models" / "tiny model Q4.gguf", "ab") as fh:          # the file is replaced
        fh.write(bytes(8))
    third = sensor(build_sensor_context(instance=instance, cursor=second.cursor))
    assert [r.partition_key for r in third.run_requests] == ["tiny-model-Q4"] and not third.dynamic_partitions_requests
