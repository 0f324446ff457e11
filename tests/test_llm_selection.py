"""LLM selection: the paper's scores, Pareto dominance (two and three objectives), the deployment modes, the
report, the energy sensors' arithmetic, and a real profiling run of the tiny model over three meals."""
from __future__ import annotations

import json
import math

import pytest

from evaluation.energy import RaplMeter, detect_energy_meter, parse_tegrastats_power
from evaluation.llm_selection import (SelectionConfig, call_metrics, deployment_modes, dominates, objectives,
                                      pareto_front, retrieval_scores, s_model, s_unified, select_models)
from runtime.config import HomeLayout


def _profile(name, acc, tps, jpt=None, answer=1.0):
    accuracy = dict(zip(("carb", "protein", "fat", "energy"), acc))
    return {"name": name, "accuracy": accuracy, "s_model": s_model(accuracy), "generation_tokens_per_s": tps,
            "prompt_tokens_per_s": 10 * tps, "answer_rate": answer, "ttft_p50_s": 0.1, "latency_p50_s": 1.0,
            "latency_p95_s": 2.0, "memory": {"rss_peak_mb": 100.0}, "manifest": {"quantization": "Q4_0",
                                                                                  "size_bytes": 2**20},
            "energy": {"measured": True, "joules_per_token": jpt} if jpt is not None
            else {"measured": False, "joules_per_token": None, "reason": "no sensor"},
            "protocol": {"n_meals": 3}}


def test_s_model_is_the_weighted_product():
    acc = {"carb": 50.0, "protein": 80.0, "fat": 40.0, "energy": 20.0}
    assert s_model(acc) == pytest.approx((0.5 * 0.8 * 0.4 * 0.2) ** 0.25)
    w = {"carb": 1.0, "protein": 0.0, "fat": 0.0, "energy": 0.0}
    assert s_model(acc, w) == pytest.approx(0.5)
    assert s_model({**acc, "fat": 0.0}) == 0.0
    with pytest.raises(KeyError, match="lacks nutrients"):
        s_model({"carb": 10.0})


def test_s_unified():
    assert s_unified(1.0, 1.0, 1.0) == pytest.approx(100.0)
    assert s_unified(0.2, 0.8, 0.5) == pytest.approx(100 * (0.2 * 0.8 * 0.5) ** (1 / 3))
    assert s_unified(0.2, 0.8, 0.5, {"graph": 0.0, "rec": 0.0, "model": 1.0}) == pytest.approx(50.0)
    with pytest.raises(ValueError, match="S_rec"):
        s_unified(0.2, 80.0, 0.5)


def test_dominance_and_front_two_objectives():
    a, b, c, d = (_profile("a", (60, 60, 60, 60), 10), _profile("b", (40, 40, 40, 40), 30),
                  _profile("c", (40, 40, 40, 40), 20), _profile("d", (60, 60, 60, 60), 10))
    obj = objectives([a, b, c, d])
    assert obj == {"s_model": "max", "generation_tokens_per_s": "max"}      # energy not measured: two objectives
    assert dominates(b, c, obj) and not dominates(c, b, obj)
    assert not dominates(a, b, obj) and not dominates(b, a, obj)             # a trade-off
    assert not dominates(a, d, obj) and not dominates(d, a, obj)             # equal points: neither dominates
    assert pareto_front([a, b, c, d], obj) == ["a", "b", "d"]
    nan = _profile("nan", (70, 70, 70, 70), float("nan"))
    assert dominates(a, _profile("slow", (60, 60, 60, 60), float("nan")), obj)
    assert "nan" in pareto_front([a, b, nan], obj)                           # best accuracy still on the front


def test_front_and_modes_with_energy():
    ps = [_profile("acc", (80, 80, 80, 80), 5, 0.5), _profile("fast", (40, 40, 40, 40), 50, 0.3),
          _profile("green", (50, 50, 50, 50), 20, 0.05), _profile("worse", (45, 45, 45, 45), 15, 0.2)]
    obj = objectives(ps)
    assert "joules_per_token" in obj
    front = pareto_front(ps, obj)
    assert front == ["acc", "fast", "green"]                                 # 'worse' is dominated by 'green'
    modes = deployment_modes(ps, front, obj)
    assert list(modes) == ["accuracy_first", "energy_first", "performance_first", "balanced"]
    assert modes["accuracy_first"]["model"] == "acc" and modes["performance_first"]["model"] == "fast"
    assert modes["energy_first"]["model"] == "green" and modes["balanced"]["model"] in front
    # a trade-off of the energy axis: 'worse' joins the front when 'green' costs more energy per token
    ps[2]["energy"]["joules_per_token"] = 0.9
    assert "worse" in pareto_front(ps, objectives(ps))


def test_modes_without_energy_and_without_accuracy():
    ps = [_profile("a", (80, 80, 80, 80), 5), _profile("b", (40, 40, 40, 40), 50), _profile("z", (0, 50, 50, 50), 99)]
    obj = objectives(ps)
    modes = deployment_modes(ps, pareto_front(ps, obj), obj)
    assert modes["energy_first"]["model"] is None and "not measured" in modes["energy_first"]["reason"]
    assert modes["performance_first"]["model"] == "b"          # 'z' is fastest but S_model 0: not eligible
    assert modes["balanced"]["model"] in ("a", "b")
    none = deployment_modes([ps[2]], ["z"], obj)
    assert all(v["model"] is None for v in none.values())


def test_report_keys_scores_and_plots(tmp_path):
    layout = HomeLayout(tmp_path / "home")
    graph = tmp_path / "hfs.json"
    graph.write_text(json.dumps({"rankers": {"leak_free": {"Hybrid": {"MAP": {"mean": 0.2}}}}, "splits_run": 2}))
    rec = tmp_path / "rec.json"
    rec.write_text(json.dumps({"map": 0.8, "n_questions": 10}))
    cfg = SelectionConfig(graph_report=str(graph), rec_report=str(rec))
    ps = [_profile("a", (60, 60, 60, 60), 10), _profile("b", (30, 30, 30, 30), 40), _profile("c", (20, 20, 20, 20), 5)]
    report = select_models(ps, cfg, layout, out_dir=tmp_path / "out")
    assert {"models", "pareto_front", "unified", "modes"} <= set(report)
    assert report["pareto_front"]["models"] == ["a", "b"] and report["pareto_front"]["dominated"] == ["c"]
    assert report["pareto_front"]["energy_measured"] is False
    assert report["unified"]["per_model"]["a"] == pytest.approx(100 * (0.2 * 0.8 * 0.6) ** (1 / 3))
    assert report["modes"]["accuracy_first"]["model"] == "a"
    on_disk = json.loads((tmp_path / "out" / "llm_selection.json").read_text())
    assert on_disk["modes"] == report["modes"] and "| a |" in on_disk["table"]
    for key in ("front_png", "accuracy_png"):
        assert report["paths"][key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_retrieval_scores_from_the_committed_reports(tmp_path):
    rs = retrieval_scores(SelectionConfig(), HomeLayout(tmp_path))      # an empty home: the committed copies
    assert rs["graph_report"].endswith("healthyfoodsubs_full_gat.json")
    assert rs["s_graph"] == pytest.approx(0.1965, abs=1e-3) and rs["s_rec"] == pytest.approx(0.779, abs=1e-3)
    with pytest.raises(FileNotFoundError):
        retrieval_scores(SelectionConfig(graph_report=str(tmp_path / "none.json")), HomeLayout(tmp_path))


def test_call_metrics_token_weighting():
    calls = [{"total_s": 2.0, "ttft_s": 1.0, "completion_tokens": 11, "prompt_tokens": 100, "valid": True,
              "prompt_eval_s": 0.5, "prompt_eval_tokens": 50, "gen_s": 0.8, "gen_tokens": 11},
             {"total_s": 4.0, "ttft_s": 1.0, "completion_tokens": 31, "prompt_tokens": 100, "valid": False,
              "prompt_eval_s": 0.5, "prompt_eval_tokens": 150, "gen_s": 2.0, "gen_tokens": 31}]
    m = call_metrics(calls)
    assert m["generation_tokens_per_s"] == pytest.approx(40 / 4.0)        # not the mean of 10 and 10
    assert m["prompt_tokens_per_s"] == pytest.approx(200 / 1.0) and m["valid_share"] == 0.5
    assert m["latency_p50_s"] == pytest.approx(3.0) and m["decode_tokens_per_s"] == pytest.approx(42 / 2.8)


def test_rapl_meter_handles_wrap_and_tegrastats_lines(tmp_path):
    for name, e in (("intel-rapl:0", 900), ("intel-rapl:0:0", 5), ("intel-rapl:1", 100)):
        d = tmp_path / name
        d.mkdir()
        (d / "name").write_text(f"package-{name[-1]}\n")
        (d / "energy_uj").write_text(str(e))
        (d / "max_energy_range_uj").write_text("1000")
    meter = RaplMeter(RaplMeter.find(tmp_path))
    assert [p.name for p in meter.domains] == ["intel-rapl:0", "intel-rapl:1"]     # sub-domains not counted twice
    meter.start()
    (tmp_path / "intel-rapl:0" / "energy_uj").write_text("100")               # wrapped: 900 -> 1000 -> 100
    (tmp_path / "intel-rapl:1" / "energy_uj").write_text("400")
    assert meter.stop() == pytest.approx((200 + 300) / 1e6)
    found, _ = detect_energy_meter(tmp_path)
    assert found is not None and "rapl" in found.name
    assert parse_tegrastats_power("RAM 2000/7000MB CPU [5%@1200] VDD_IN 5120mW/5100mW VDD_CPU_GPU_CV 800mW") == 5.12
    assert parse_tegrastats_power("RAM 1500/3964MB POM_5V_IN 3012/3012 POM_5V_GPU 0/0") == pytest.approx(3.012)
    assert parse_tegrastats_power("RAM 1500/3964MB") is None


def test_tiny_model_profile_over_three_meals(mini_home, encoder):
    from evaluation.llm_selection import profile_model
    from runtime.llm import tiny_model_path
    from runtime.stages.ground import Grounder

    import pandas as pd

    meals = pd.DataFrame({"meal_description": ["For breakfast, I had 120 g of bananas and a cup of whole milk.",
                                               "I ate a medium banana.", "An apple, raw, with skin."],
                          "carb": [33.0, 27.0, 25.0], "protein": [9.0, 1.3, 0.5], "fat": [8.0, 0.4, 0.3],
                          "energy": [250.0, 105.0, 95.0], "country": ["USA"] * 3, "serving_type": ["metric"] * 3})
    grounder = Grounder.load(HomeLayout(mini_home), encoder=encoder)
    cfg = SelectionConfig(n_meals=3, max_tokens=64, n_ctx=1024, require_hybrid=False)
    r = profile_model(tiny_model_path(), "tiny", grounder, meals, cfg, progress=False, protocol={"n_meals": 3})
    assert r["meals"] == 3 and r["calls"] == 3.0 and set(r["accuracy"]) == {"carb", "protein", "fat", "energy"}
    assert 0.0 <= r["answer_rate"] <= 1.0 and r["answer_rate"] == r["valid_share"]
    assert r["generation_tokens_per_s"] > 0 and r["prompt_tokens_per_s"] > 0 and r["ttft_p50_s"] > 0
    assert r["prompt_tokens_per_s_source"] == "llama.cpp counters"
    assert r["latency_p95_s"] >= r["latency_p50_s"] > 0 and r["memory"]["rss_peak_mb"] > 0
    assert r["s_model"] == pytest.approx(s_model(r["accuracy"]))
    meter, _ = detect_energy_meter()
    assert r["energy"]["measured"] is (meter is not None)
    if meter is None:
        assert r["energy"]["joules_per_token"] is None and "no energy sensor" in r["energy"]["reason"]
    else:
        assert r["energy"]["joules_per_token"] > 0 and not math.isnan(r["energy"]["joules_per_token"])


def test_partitioned_profile_and_merge_assets(mini_home, tmp_path):
    """One dynamic partition per model, each its own run, then the merge: report, plots and metadata."""
    from dagster import DagsterInstance, materialize

    from assets.benchmarks.llm_selection import llm_model_partitions, llm_model_profile, llm_selection
    from resources import ArtifactStore, DataSources, MlflowTracker
    from runtime.llm import tiny_model_path
    from runtime.models import add_model

    import pandas as pd

    models = tmp_path / "models"
    name = add_model(tiny_model_path(), models, mode="symlink").name
    data = tmp_path / "nb.csv"
    pd.DataFrame({"meal_description": ["I ate a medium banana.", "An apple, raw, with skin."], "carb": [27.0, 25.0],
                  "protein": [1.3, 0.5], "fat": [0.4, 0.3], "energy": [105.0, 95.0], "country": ["USA", "Kenya"],
                  "serving_type": ["natural", "natural"]}).to_csv(data, index=False)
    config = {"data_path": str(data), "n_meals": 2, "max_tokens": 64, "n_ctx": 1024, "models_dir": str(models),
              "require_hybrid": False}
    resources = {"data": DataSources(data_dir=str(tmp_path)), "store": ArtifactStore(home=str(mini_home)),
                 "tracker": MlflowTracker(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")}
    instance = DagsterInstance.ephemeral()
    instance.add_dynamic_partitions(llm_model_partitions.name, [name])
    res = materialize([llm_model_profile], partition_key=name, instance=instance, resources=resources,
                      run_config={"ops": {"llm_model_profile": {"config": config}}})
    assert res.success
    meta = res.asset_materializations_for_node("llm_model_profile")[0].metadata
    assert meta["model"].value == name and meta["dagster/row_count"].value == 2
    res = materialize([llm_model_profile, llm_selection], selection=[llm_selection], instance=instance,
                      resources=resources, run_config={"ops": {"llm_selection": {"config": config}}})
    assert res.success
    meta = res.asset_materializations_for_node("llm_selection")[0].metadata
    report = json.loads((mini_home / "reports" / "llm_selection.json").read_text())
    assert {"models", "pareto_front", "unified", "modes"} <= set(report) and report["models"][0]["meals"] == 2
    assert meta["pareto_front"].value == name                                # one model: the front
    # two meals may leave a nutrient at 0 % (S_model 0): then no mode may name it
    chosen = name if report["models"][0]["s_model"] > 0 else "none"
    assert meta["mode_accuracy_first"].value == chosen and meta["mode_balanced"].value == chosen
    assert "data:image/png;base64," in meta["front"].value
