"""Hardware-aware LLM selection: profile each model of the models folder, score it, and choose per deployment mode.

Per model (:func:`profile_model`), through the project's one LLM client (``runtime.llm``) and the NutriBench LLM
estimator (``runtime.estimators.LLMEstimator``) over a fixed seeded subset of a NutriBench file, with Stage 1's
hybrid (dense text + GAT) retrieval: per-nutrient accuracy and the answer rate (NutriBench's own metric code,
``evaluation.nutribench.run_benchmark``), prompt and generation tokens per second, time to first token, p50/p95
latency, peak memory, and energy per generated token from a real sensor (``evaluation.energy``) or recorded as not
measured.

Then (:func:`select_models`) the paper's scores and choices:

* ``S_model = Π_n (A_n / 100) ^ w_n`` over carbohydrate, protein, fat and energy accuracy (percent);
* ``S_unified = 100 · S_graph ^ w_g · S_rec ^ w_r · S_model ^ w_m``, ``S_graph`` the HealthyFoodSubs leak-free hybrid
  MAP and ``S_rec`` the recipe benchmark's MAP@10 (fractions, from their reports);
* the Pareto front over (``S_model`` ↑, weighted generation throughput ↑, energy per generated token ↓), or the
  first two where any model's energy was not measured; a model is dominated when another is at least as good in
  every objective and better in one;
* the four deployment modes, each naming a model of the front: accuracy-first (highest ``S_model``),
  performance-first (highest throughput), energy-first (least energy per token; none where energy was not
  measured), balanced (nearest the ideal point once each objective is scaled to [0, 1] over the front).

Default weights are equal and sum to one (``w_n = 1/4``, ``w_g = w_r = w_m = 1/3``): each score is then a
weighted geometric mean in [0, 1] and ``S_unified`` is in [0, 100]; the paper gives no reason to favour a
nutrient or a component, so none is favoured. All are configuration.

The weighted generation throughput is token-weighted: all tokens generated after each call's first, over all the
time after each call's first token (a call's decode rate weighted by its length), so a long answer counts more
than a short one, as it does for the user waiting on it.

Over 250 lines because profiling, scores, the front, modes, plots and the report are one benchmark.
"""
from __future__ import annotations

import gc
import json
import math
import platform
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

NUTRIENTS = ("carb", "protein", "fat", "energy")
RETRIEVAL = "hybrid"          # the Dense+GAT setting of the NutriBench harness, fixed for every model
PROFILE_DIR = "llm_selection"  # <home>/reports/llm_selection/<model>.json, one per model (partition)
REPORT = "llm_selection.json"
FRONT_PNG = "llm_selection_front.png"
ACCURACY_PNG = "llm_selection_accuracy.png"
COMMITTED = Path(__file__).resolve().parent / "results"
DEFAULT_NUTRIENT_WEIGHTS = {n: 0.25 for n in NUTRIENTS}
DEFAULT_UNIFIED_WEIGHTS = {"graph": 1 / 3, "rec": 1 / 3, "model": 1 / 3}
WARMUP_MEAL = "I ate a medium banana."


@dataclass
class SelectionConfig:
    """The protocol every model is profiled under, and the scores' weights and inputs."""

    data_path: str | None = None          # NutriBench CSV; default the dev split in the data directory
    n_meals: int = 60                     # the seeded subset's size
    seed: int = 0
    kb: str = "full"
    max_tokens: int = 96
    timeout_s: float = 60.0
    n_ctx: int = 4096
    n_threads: int | None = None          # default every core
    n_gpu_layers: int = -1                # every layer on the GPU when llama.cpp has one
    models: list[str] | None = None       # names in the models folder; default all
    models_dir: str | None = None
    nutrient_weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_NUTRIENT_WEIGHTS))
    unified_weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_UNIFIED_WEIGHTS))
    graph_report: str | None = None       # HealthyFoodSubs report; default <home>/reports, else the committed copy
    rec_report: str | None = None         # recipe benchmark report; same default rule
    rec_metric: str = "map"               # the recipe report's key used as S_rec
    min_s_model: float = 0.0              # modes choose among front models with S_model above this
    require_hybrid: bool = True           # refuse a home without GAT vectors (tests on a miniature home: False)

    def resolved_data(self) -> Path:
        from runtime.config import data_dir

        return Path(self.data_path) if self.data_path else data_dir() / "nutribench" / "nutribench_v2_dev.csv.gz"

    def protocol(self) -> dict[str, Any]:
        """What two profiles must share to be compared (the merge refuses to mix protocols)."""
        from evaluation.nutribench import file_checksum

        data = self.resolved_data()
        return {"data": data.name, "data_sha256": file_checksum(data), "n_meals": self.n_meals, "seed": self.seed,
                "kb": self.kb, "retrieval": RETRIEVAL, "max_tokens": self.max_tokens, "timeout_s": self.timeout_s,
                "n_ctx": self.n_ctx}


# ------------------------------------------------------------------------------------------------ profiling

def meal_subset(data_path: Path, n: int, seed: int) -> pd.DataFrame:
    """``n`` rows drawn without replacement with ``seed`` from a NutriBench file, in file order."""
    from evaluation.nutribench import load_nutribench

    df = load_nutribench(data_path)
    if n > len(df):
        raise ValueError(f"n_meals {n} exceeds the {len(df)} rows of {data_path}.")
    return df.sample(n=n, random_state=seed).sort_index()


class MeteredClient:
    """The project's LLM client with an energy sensor read around each call (the grounding between calls is not
    counted); the joules of each call go into its record."""

    def __init__(self, client, meter):
        self.client = client
        self.meter = meter
        self.name = client.name
        self.joules: list[float] = []

    def chat(self, messages, schema=None, max_tokens=256, timeout_s=60.0):
        if self.meter is None:
            return self.client.chat(messages, schema=schema, max_tokens=max_tokens, timeout_s=timeout_s)
        self.meter.start()
        call = self.client.chat(messages, schema=schema, max_tokens=max_tokens, timeout_s=timeout_s)
        self.joules.append(self.meter.stop())
        return call


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def call_metrics(calls: list[dict]) -> dict[str, float]:
    """Token rates, time to first token and latency over a model's calls.

    Prompt tokens/s and decode tokens/s come from llama.cpp's own counters where the client reports them (tokens
    it evaluated, the cached prompt prefix excluded); generation tokens/s is timed from the stream (tokens after the
    first over the time after the first token, grammar and sampling included), token-weighted over calls."""
    total = [c["total_s"] for c in calls]
    ttft = [c["ttft_s"] for c in calls if c["ttft_s"] is not None]
    after = [(c["completion_tokens"] - 1, c["total_s"] - c["ttft_s"]) for c in calls
             if c["ttft_s"] is not None and c["completion_tokens"] > 1]
    gen_tokens, gen_time = sum(t for t, _ in after), sum(s for _, s in after)
    pe = [(c["prompt_eval_tokens"], c["prompt_eval_s"]) for c in calls if c.get("prompt_eval_s")]
    de = [(c["gen_tokens"], c["gen_s"]) for c in calls if c.get("gen_s")]
    out = {"calls": float(len(calls)), "valid_share": float(np.mean([c["valid"] for c in calls])) if calls else 0.0,
           "latency_p50_s": _pct(total, 50), "latency_p95_s": _pct(total, 95),
           "ttft_p50_s": _pct(ttft, 50), "ttft_p95_s": _pct(ttft, 95),
           "prompt_tokens_mean": float(np.mean([c["prompt_tokens"] for c in calls])) if calls else float("nan"),
           "completion_tokens_mean": float(np.mean([c["completion_tokens"] for c in calls])) if calls else float("nan"),
           "generation_tokens_per_s": gen_tokens / gen_time if gen_time > 0 else float("nan"),
           "end_to_end_tokens_per_s": (sum(c["completion_tokens"] for c in calls) / sum(total)) if sum(total) > 0
           else float("nan")}
    if pe:
        out["prompt_tokens_per_s"] = sum(t for t, _ in pe) / sum(s for _, s in pe)
        out["prompt_tokens_per_s_source"] = "llama.cpp counters"
    elif ttft:      # a server without counters: the whole prompt over the time to the first token
        pairs = [(c["prompt_tokens"], c["ttft_s"]) for c in calls if c["ttft_s"]]
        out["prompt_tokens_per_s"] = sum(t for t, _ in pairs) / sum(s for _, s in pairs)
        out["prompt_tokens_per_s_source"] = "prompt tokens / time to first token"
    if de:
        out["decode_tokens_per_s"] = sum(t for t, _ in de) / sum(s for _, s in de)
    cached = [c.get("cached_prompt_tokens") for c in calls if c.get("cached_prompt_tokens") is not None]
    if cached:
        out["cached_prompt_share"] = float(sum(cached) / max(sum(c["prompt_tokens"] for c in calls), 1))
    return out


def profile_model(model_path: Path, name: str, grounder, meals: pd.DataFrame, cfg: SelectionConfig,
                  manifest: dict | None = None, progress: bool = True, client_factory: Callable | None = None,
                  protocol: dict | None = None) -> dict:
    """One model over the subset: accuracy per nutrient, answer rate, token rates, TTFT, latency, memory, energy.

    ``client_factory(path)`` builds the client (default :class:`runtime.llm.LlamaCppClient` with the config's
    context, threads and GPU layers); ``protocol`` is recorded for the merge (default ``cfg.protocol()``)."""
    from evaluation.energy import MemorySampler, detect_energy_meter, rss_bytes
    from evaluation.nutribench import run_benchmark
    from runtime.estimators import LLMEstimator

    import os

    meter, energy_reasons = detect_energy_meter()
    load_before = os.getloadavg()
    rss_before = rss_bytes()
    t0 = time.perf_counter()
    with MemorySampler() as mem:
        if client_factory is not None:
            client = client_factory(model_path)
        else:
            from runtime.llm import LlamaCppClient

            client = LlamaCppClient(model_path, n_ctx=cfg.n_ctx, n_threads=cfg.n_threads,
                                    n_gpu_layers=cfg.n_gpu_layers)
        load_s = time.perf_counter() - t0
        warm = LLMEstimator(grounder, client, max_tokens=cfg.max_tokens, timeout_s=cfg.timeout_s)
        warm([WARMUP_MEAL])                         # first call pages the weights in; not counted
        metered = MeteredClient(client, meter)
        est = LLMEstimator(grounder, metered, max_tokens=cfg.max_tokens, timeout_s=cfg.timeout_s)
        pred, metrics = run_benchmark(meals, est, batch_size=8, progress=progress)
    if hasattr(meter, "close"):
        meter.close()
    accuracy = {n: 100.0 * metrics[f"all/{n}_acc"] for n in NUTRIENTS}
    calls = call_metrics(est.calls)
    gen_tokens = sum(c["completion_tokens"] for c in est.calls)
    if meter is not None:
        joules = float(sum(metered.joules))
        energy = {"measured": True, "sensor": meter.name, "scope": meter.scope, "joules": joules,
                  "joules_per_token": joules / gen_tokens if gen_tokens else float("nan"),
                  "joules_per_meal": joules / len(meals), "note": "total sensor energy during the LLM calls "
                                                                 "(idle power included)"}
    else:
        energy = {"measured": False, "sensor": None, "joules_per_token": None,
                  "reason": "no energy sensor readable here: " + "; ".join(energy_reasons)}
    result = {"name": name, "file": str(model_path), "manifest": manifest or {}, "client": client.name,
              "retrieval": grounder.mode,
              "accuracy": accuracy, "mae": {n: metrics[f"all/{n}_mae"] for n in NUTRIENTS},
              "answer_rate": metrics["all/carb_answer_rate"], **calls,
              "load_s": load_s, "wall_s": metrics["wall_s"], "meals": int(len(meals)),
              "memory": {"rss_before_load_mb": rss_before / 2**20, "rss_peak_mb": mem.peak_rss / 2**20,
                         "model_rss_mb": (mem.peak_rss - rss_before) / 2**20,
                         "gpu_used_peak_mb": None if mem.peak_gpu is None else mem.peak_gpu / 2**20},
              "energy": energy, "s_model": s_model(accuracy, cfg.nutrient_weights),
              "load_average": {"before": list(load_before), "after": list(os.getloadavg()),
                               "note": "1/5/15-minute load averages: above the core count, other work shared the "
                                       "cores and the timings are low"},
              "protocol": protocol if protocol is not None else cfg.protocol(), "host": host_info(), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
              "errors": _error_counts(est.calls)}
    del est, warm, metered, client
    gc.collect()
    return result


def _error_counts(calls: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for c in calls:
        kind = "valid" if c["valid"] else (c["error"] or "invalid JSON").split(" after ")[0].split(":")[0]
        out[kind] = out.get(kind, 0) + 1
    return out


def host_info() -> dict[str, Any]:
    """The machine a profile ran on: CPU, cores, llama.cpp's build flags and whether it offloads to a GPU."""
    import os

    info: dict[str, Any] = {"machine": platform.machine(), "processor": platform.processor() or "",
                            "cores": os.cpu_count()}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import llama_cpp

        info["llama_cpp_python"] = llama_cpp.__version__
        info["llama_cpp_system"] = llama_cpp.llama_print_system_info().decode().strip()
        info["gpu_offload"] = bool(llama_cpp.llama_supports_gpu_offload())
    except ImportError:
        pass
    return info


def profile_path(layout, name: str) -> Path:
    return layout.reports / PROFILE_DIR / f"{name}.json"


def load_grounder(layout, cfg: SelectionConfig):
    """Stage 1 with the hybrid retrieval, as ``run_nutribench`` builds it for the LLM estimator."""
    from runtime.stages.ground import Grounder

    return Grounder.load(layout, kb_setting=cfg.kb, use_gat=RETRIEVAL == "hybrid")


def profile_one(name: str, cfg: SelectionConfig, layout, grounder=None, progress: bool = True) -> tuple[dict, Path]:
    """Profile the folder's model ``name`` and write ``reports/llm_selection/<name>.json``."""
    from runtime.artifacts import write_json
    from runtime.config import MissingInputError
    from runtime.models import ensure_manifest, models_dir

    folder = models_dir(cfg.models_dir)
    manifest = ensure_manifest(name, folder)
    grounder = grounder or load_grounder(layout, cfg)
    if cfg.require_hybrid and grounder.mode != RETRIEVAL:
        raise MissingInputError(f"Stage 1 runs {grounder.mode} on {layout.root}: the GAT vectors are missing or "
                                "stale; materialize gat_embeddings (make run) before profiling models.")
    meals = meal_subset(cfg.resolved_data(), cfg.n_meals, cfg.seed)
    result = profile_model(manifest.path(folder), name, grounder, meals, cfg, manifest.to_dict(), progress)
    out = profile_path(layout, name)
    write_json(out, result)
    return result, out


# --------------------------------------------------------------------------------------------------- scores

def s_model(accuracy: dict[str, float], weights: dict[str, float] | None = None) -> float:
    """``Π_n (A_n / 100) ^ w_n`` over the four nutrients (accuracy in percent)."""
    weights = weights or DEFAULT_NUTRIENT_WEIGHTS
    missing = [n for n in weights if n not in accuracy]
    if missing:
        raise KeyError(f"accuracy lacks nutrients {missing}; has {sorted(accuracy)}")
    return float(np.prod([(accuracy[n] / 100.0) ** w for n, w in weights.items()]))


def s_unified(s_graph: float, s_rec: float, s_mod: float, weights: dict[str, float] | None = None) -> float:
    """``100 · S_graph ^ w_g · S_rec ^ w_r · S_model ^ w_m`` (every S a fraction in [0, 1])."""
    w = weights or DEFAULT_UNIFIED_WEIGHTS
    for label, v in (("S_graph", s_graph), ("S_rec", s_rec), ("S_model", s_mod)):
        if not 0.0 <= v <= 1.0:
            raise ValueError(f"{label} = {v} is not a fraction in [0, 1]")
    return 100.0 * s_graph ** w["graph"] * s_rec ** w["rec"] * s_mod ** w["model"]


def _default_report(layout, home_name: str, committed: str) -> Path:
    home = layout.reports / home_name
    return home if home.exists() else COMMITTED / committed


def retrieval_scores(cfg: SelectionConfig, layout) -> dict[str, Any]:
    """S_graph (HealthyFoodSubs leak-free hybrid MAP) and S_rec (recipe benchmark ``rec_metric``), with the files
    they came from: the configured ones, else the home's reports, else the committed copies."""
    gpath = Path(cfg.graph_report) if cfg.graph_report else _default_report(layout, "healthyfoodsubs.json",
                                                                            "healthyfoodsubs_full_gat.json")
    rpath = Path(cfg.rec_report) if cfg.rec_report else _default_report(layout, "recipe_bench.json",
                                                                        "recipe_bench_full_gat.json")
    for label, p in (("HealthyFoodSubs", gpath), ("recipe benchmark", rpath)):
        if not p.exists():
            raise FileNotFoundError(f"{label} report {p} not found; run its benchmark or pass its path.")
    g = json.loads(gpath.read_text())
    try:
        s_graph = float(g["rankers"]["leak_free"]["Hybrid"]["MAP"]["mean"])
    except KeyError as exc:
        raise KeyError(f"{gpath} has no rankers.leak_free.Hybrid.MAP.mean; is it a HealthyFoodSubs report?") from exc
    r = json.loads(rpath.read_text())
    if cfg.rec_metric not in r:
        raise KeyError(f"{rpath} has no {cfg.rec_metric!r}; keys: {sorted(k for k in r if not isinstance(r[k], dict))}")
    return {"s_graph": s_graph, "s_rec": float(r[cfg.rec_metric]),
            "graph_report": str(gpath), "graph_metric": "rankers.leak_free.Hybrid.MAP.mean",
            "graph_splits": g.get("splits_run"), "rec_report": str(rpath), "rec_metric": cfg.rec_metric,
            "rec_questions": r.get("n_questions")}


# ------------------------------------------------------------------------------------------ front and modes

def objectives(profiles: list[dict]) -> dict[str, str]:
    """Objective -> "max"/"min": accuracy and throughput, plus energy per token when every model has it."""
    obj = {"s_model": "max", "generation_tokens_per_s": "max"}
    if profiles and all(p["energy"].get("measured") for p in profiles):
        obj["joules_per_token"] = "min"
    return obj


def _value(p: dict, key: str) -> float:
    v = p["energy"]["joules_per_token"] if key == "joules_per_token" else p[key]
    return float("nan") if v is None else float(v)


def dominates(a: dict, b: dict, obj: dict[str, str]) -> bool:
    """``a`` is at least as good as ``b`` in every objective and strictly better in one (NaN counts as worst)."""
    better = False
    for key, sense in obj.items():
        va, vb = _value(a, key), _value(b, key)
        if sense == "min":
            va, vb = -va, -vb
        va = -math.inf if math.isnan(va) else va
        vb = -math.inf if math.isnan(vb) else vb
        if va < vb:
            return False
        better = better or va > vb
    return better


def pareto_front(profiles: list[dict], obj: dict[str, str]) -> list[str]:
    """Names of the models no other model dominates, in input order."""
    return [p["name"] for p in profiles if not any(dominates(q, p, obj) for q in profiles if q is not p)]


def deployment_modes(profiles: list[dict], front: list[str], obj: dict[str, str], min_s_model: float = 0.0) -> dict:
    """The four modes, each a front model above ``min_s_model`` (or none, with the reason)."""
    cand = [p for p in profiles if p["name"] in front and p["s_model"] > min_s_model]
    if not cand:
        why = f"no model of the front has S_model above {min_s_model}"
        return {m: {"model": None, "reason": why} for m in ("accuracy_first", "energy_first", "performance_first",
                                                              "balanced")}
    modes = {
        "accuracy_first": max(cand, key=lambda p: (p["s_model"], _value(p, "generation_tokens_per_s"))),
        "performance_first": max(cand, key=lambda p: (_value(p, "generation_tokens_per_s"), p["s_model"])),
    }
    out = {k: {"model": v["name"], "rule": rule} for (k, v), rule in zip(modes.items(), (
        "highest S_model (ties: higher throughput)", "highest generation tokens/s (ties: higher S_model)"))}
    if "joules_per_token" in obj:
        e = min(cand, key=lambda p: (_value(p, "joules_per_token"), -p["s_model"]))
        out["energy_first"] = {"model": e["name"], "rule": "least energy per generated token (ties: higher S_model)"}
    else:
        out["energy_first"] = {"model": None, "reason": "energy per token was not measured for every model (no "
                                                        "sensor); it is never estimated"}
    # balanced: nearest the ideal point once each objective is scaled to [0, 1] over the candidates
    scaled = []
    for p in cand:
        d = 0.0
        for key, sense in obj.items():
            vals = [_value(q, key) for q in cand]
            lo, hi = min(vals), max(vals)
            x = 1.0 if hi == lo else (_value(p, key) - lo) / (hi - lo)
            x = 1.0 - x if sense == "min" else x
            d += (1.0 - x) ** 2
        scaled.append((math.sqrt(d), -p["s_model"], p["name"]))
    dist, _, name = min(scaled)
    out["balanced"] = {"model": name, "rule": f"nearest the ideal point over {list(obj)} scaled to [0, 1] over the "
                                              f"front (distance {dist:.3f})"}
    return {k: out[k] for k in ("accuracy_first", "energy_first", "performance_first", "balanced")}


# --------------------------------------------------------------------------------------------------- plots

def plot_front(profiles: list[dict], front: list[str], obj: dict[str, str], path: Path) -> Path:
    """S_model against weighted generation throughput; front models in colour with their names, the dominated
    in grey; energy per token as the marker size where measured."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from runtime.artifacts import atomic_path

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    energy = "joules_per_token" in obj
    for p in profiles:
        on = p["name"] in front
        size = 40 + (200 * _value(p, "joules_per_token") / max(_value(q, "joules_per_token") for q in profiles)
                     if energy else 0)
        ax.scatter(_value(p, "generation_tokens_per_s"), 100 * p["s_model"], s=size,
                   c="tab:blue" if on else "0.7", edgecolors="k" if on else "0.6", zorder=3 if on else 2)
        ax.annotate(p["name"], (_value(p, "generation_tokens_per_s"), 100 * p["s_model"]), fontsize=7,
                    color="k" if on else "0.5", xytext=(4, 3), textcoords="offset points")
    pts = sorted(((_value(p, "generation_tokens_per_s"), 100 * p["s_model"]) for p in profiles
                  if p["name"] in front))
    if len(pts) > 1 and not energy:
        ax.plot(*zip(*pts), color="tab:blue", lw=1, alpha=0.6, drawstyle="steps-pre")   # the dominated region's edge
    ax.set_xlabel("weighted generation throughput (tokens/s)")
    ax.set_ylabel("S_model × 100")
    ax.set_title("Pareto front" + (" (marker size: J/token)" if energy else " (energy not measured: 2 objectives)"),
                 fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


def plot_accuracy(profiles: list[dict], path: Path) -> Path:
    """Per-nutrient accuracy bars, one group per nutrient, one bar per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from runtime.artifacts import atomic_path

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    width = 0.8 / max(len(profiles), 1)
    x = np.arange(len(NUTRIENTS))
    for i, p in enumerate(profiles):
        ax.bar(x + i * width - 0.4 + width / 2, [p["accuracy"][n] for n in NUTRIENTS], width, label=p["name"])
    ax.set_xticks(x, [f"{n} (±{'50 kcal' if n == 'energy' else '7.5 g'})" for n in NUTRIENTS])
    ax.set_ylabel("accuracy (%)")
    ax.set_title("NutriBench accuracy per nutrient (seeded subset, hybrid retrieval)", fontsize=10)
    ax.legend(fontsize=6, ncol=2)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


# -------------------------------------------------------------------------------------------------- report

def load_profiles(layout, names: list[str], protocol: dict | None = None) -> list[dict]:
    """The profiles of ``names`` (``reports/llm_selection/<name>.json``); refuses missing ones and mixed
    protocols (another subset, data file, retrieval or token budget)."""
    paths = {n: profile_path(layout, n) for n in names}
    missing = [n for n, p in paths.items() if not p.exists()]
    if missing:
        raise FileNotFoundError(f"No profile for {missing} under {layout.reports / PROFILE_DIR}; profile them "
                                "first (the llm_model_profile partitions, or bench llm-selection).")
    profiles = [json.loads(p.read_text()) for p in paths.values()]
    want = protocol or profiles[0]["protocol"]
    for p in profiles:
        if p["protocol"] != want:
            diff = {k: (p["protocol"].get(k), want.get(k)) for k in want if p["protocol"].get(k) != want.get(k)}
            raise ValueError(f"Profile {p['name']} was made under another protocol {diff} (profile, wanted); "
                             "re-profile it.")
    return profiles


def select_models(profiles: list[dict], cfg: SelectionConfig, layout, out_dir: Path | None = None) -> dict:
    """Scores, front, modes and plots over the profiles; writes ``reports/llm_selection.json`` and its PNGs
    (under ``out_dir``, default the home's reports) and returns the report (``paths`` names the files)."""
    from runtime.artifacts import write_json

    if not profiles:
        raise ValueError("No model profiles to select from.")
    out_dir = out_dir or layout.reports
    rs = retrieval_scores(cfg, layout)
    for p in profiles:           # the weights are the merge's: recompute S_model under them
        p["s_model"] = s_model(p["accuracy"], cfg.nutrient_weights)
    obj = objectives(profiles)
    front = pareto_front(profiles, obj)
    modes = deployment_modes(profiles, front, obj, cfg.min_s_model)
    unified = {p["name"]: s_unified(rs["s_graph"], rs["s_rec"], p["s_model"], cfg.unified_weights) for p in profiles}
    paths = {"report": out_dir / REPORT, "front_png": plot_front(profiles, front, obj, out_dir / FRONT_PNG),
             "accuracy_png": plot_accuracy(profiles, out_dir / ACCURACY_PNG)}
    report = {
        "models": [{k: v for k, v in p.items() if k != "protocol"} | {"on_front": p["name"] in front,
                                                                        "s_unified": unified[p["name"]]}
                   for p in profiles],
        "pareto_front": {"models": front, "objectives": obj,
                         "dominated": [p["name"] for p in profiles if p["name"] not in front],
                         "energy_measured": "joules_per_token" in obj},
        "unified": {"per_model": unified, **rs, "weights": cfg.unified_weights,
                    "nutrient_weights": cfg.nutrient_weights},
        "modes": modes, "protocol": profiles[0]["protocol"], "table": summary_table(profiles, unified, front),
        "definitions": {
            "s_model": "prod_n (A_n/100)^w_n over carb, protein, fat, energy (NutriBench accuracy, %)",
            "s_unified": "100 * S_graph^w_g * S_rec^w_r * S_model^w_m",
            "generation_tokens_per_s": "weighted generation throughput: sum over calls of tokens after the first / "
                                       "sum of time after the first token (grammar and sampling included)",
            "prompt_tokens_per_s": "prompt tokens llama.cpp evaluated / its prompt-evaluation time (cached prefix "
                                   "excluded)",
            "joules_per_token": "sensor energy during the LLM calls / generated tokens; null when no sensor",
            "dominance": "a dominates b when a is at least as good in every objective and better in one",
            "default_weights": "equal and summing to one: weighted geometric means; no component is favoured"},
        "config": {k: v for k, v in asdict(cfg).items()},
        "files": {k: str(v) for k, v in paths.items()},
    }
    write_json(paths["report"], report)
    report["paths"] = paths
    return report


def summary_table(profiles: list[dict], unified: dict[str, float], front: list[str]) -> str:
    """The README table: accuracy per nutrient, answer rate, token rates, latency, memory, energy, scores."""
    rows = ["| model | quant | size MB | carb / protein / fat / energy % | answered | prompt tok/s | gen tok/s | "
            "TTFT p50 s | p50 / p95 s | peak RSS MB | energy J/token | S_model | S_unified | front |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in profiles:
        m = p.get("manifest", {})
        a = p["accuracy"]
        e = p["energy"]
        rows.append(
            f"| {p['name']} | {m.get('quantization', '?')} | {m.get('size_bytes', 0) / 2**20:.0f} | "
            + " / ".join(f"{a[n]:.1f}" for n in NUTRIENTS)
            + f" | {100 * p['answer_rate']:.0f} % | {p.get('prompt_tokens_per_s', float('nan')):.0f} | "
              f"{p['generation_tokens_per_s']:.1f} | {p['ttft_p50_s']:.2f} | {p['latency_p50_s']:.2f} / "
              f"{p['latency_p95_s']:.2f} | {p['memory']['rss_peak_mb']:.0f} | "
            + (f"{e['joules_per_token']:.3f}" if e.get("measured") else "not measured")
            + f" | {p['s_model']:.3f} | {unified[p['name']]:.1f} | {'yes' if p['name'] in front else 'no'} |")
    return "\n".join(rows)


def run_llm_selection(cfg: SelectionConfig, layout=None, progress: bool = True, out_dir: Path | None = None,
                      log: Callable[[str], None] = print) -> dict:
    """Profile every model of the folder (or ``cfg.models``) one after another in this process, then select:
    what the ``llm_model_profile`` partitions and the ``llm_selection`` asset do, without Dagster."""
    from runtime.config import HomeLayout
    from runtime.models import list_models, models_dir

    layout = layout or HomeLayout.default()
    folder = models_dir(cfg.models_dir)
    names = cfg.models or [m.name for m in list_models(folder)]
    if not names:
        raise FileNotFoundError(f"No models in {folder}; `nutri-atlas models add FILE.gguf` adds one.")
    grounder = load_grounder(layout, cfg)
    for name in names:
        log(f"profiling {name} ({cfg.n_meals} meals)")
        result, out = profile_one(name, cfg, layout, grounder, progress)
        log(f"  {name}: S_model {result['s_model']:.3f}, {result['generation_tokens_per_s']:.1f} gen tok/s, "
            f"p50 {result['latency_p50_s']:.2f} s -> {out}")
    return select_models(load_profiles(layout, names, cfg.protocol()), cfg, layout, out_dir)


def log_to_mlflow(report: dict, mlflow, prefix: str = "") -> None:
    """Headline figures per model, the report and both plots into the active MLflow run."""
    for m in report["models"]:
        tag = m["name"].replace("/", "_")
        mlflow.log_metrics({f"{prefix}{tag}.s_model": m["s_model"], f"{prefix}{tag}.s_unified": m["s_unified"],
                            f"{prefix}{tag}.gen_tokens_per_s": m["generation_tokens_per_s"],
                            f"{prefix}{tag}.latency_p50_s": m["latency_p50_s"],
                            **{f"{prefix}{tag}.acc_{n}": m["accuracy"][n] for n in NUTRIENTS}})
    for key in ("report", "front_png", "accuracy_png"):
        mlflow.log_artifact(str(report["paths"][key]))

