"""GAT training speed and memory on the runtime's graph: the stock trainer against the fast one, in one run.

``nutri-atlas bench gat-speed`` builds the graph the ``food_graph`` asset builds (every recipe with three or more
grounded foods, every nutrient carried by 10 % of foods) and trains each variant for a few epochs, each in its
own process so that its peak resident memory is its own (``--graph sample``: the 6,000-recipe, 18-nutrient graph
the runtime used before, which is what a HealthyFoodSubs split trained on before):

* ``stock``: PyG ``GATv2Conv`` over the typed homogeneous graph (edge type one-hot in the attention feature),
  the whole training edge set in every epoch's loss: the trainer as it was before the relation-aware encoder;
* ``stock+sampled``: the same encoder with the per-epoch supervision sample;
* ``relational``: the relation-aware encoder (narrow scoring, sparse aggregation), every training edge;
* ``relational+sampled``: the default.

An epoch is what ``train_gat`` times: one training step and the validation pass. The first epoch (warm-up:
allocations, sparse layouts) is reported apart; the per-epoch figure is the median of the others. Ratios are
against ``stock`` measured in the same run, since these machines are noisy.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

VARIANTS = {
    "stock": {"encoder": "typed", "supervision_per_epoch": None},
    "stock+sampled": {"encoder": "typed"},
    "relational": {"encoder": "relational", "supervision_per_epoch": None},
    "relational+sampled": {"encoder": "relational"},
}
BASELINE = "stock"
DEFAULT = "relational+sampled"


def _graph(home: Path, data_dir: Path, graph: str = "full"):
    from assets.graph import build
    from runtime.config import RECIPE_DB

    kb = home / "kb.duckdb"
    spec = build.GraphSpec() if graph == "full" else build.SAMPLE_SPEC
    tables = build.read_graph_tables(kb, home / RECIPE_DB, spec)
    pairs = build.load_substitution_pairs(data_dir / "healthyfoodsubs" / "final_substitution_2023.csv", kb)
    return build.build_graph(tables, pairs), build.food_categories(kb, tables.foods)


def child(spec: dict) -> dict:
    """One variant in this process: build the graph, train ``epochs`` epochs, report times and peak memory."""
    import numpy as np

    from assets.graph import gat

    t0 = time.perf_counter()
    graph, cats = _graph(Path(spec["home"]), Path(spec["data_dir"]), spec.get("graph", "full"))
    build_s = time.perf_counter() - t0
    cfg = gat.GATConfig(epochs=spec["epochs"], threads=spec.get("threads"), **VARIANTS[spec["variant"]])
    res = gat.train_gat(graph, cfg, food_category=cats, progress=False, device=spec.get("device"))
    epochs = [row["epoch_s"] for row in res.history]
    return {"variant": spec["variant"], "settings": VARIANTS[spec["variant"]], "epochs": len(epochs),
            "first_epoch_s": epochs[0], "epoch_s": float(np.median(epochs[1:] if len(epochs) > 1 else epochs)),
            "epoch_s_all": epochs, "peak_rss_gb": res.metrics["peak_rss_gb"], "graph_build_s": build_s,
            "nodes": res.metrics["nodes"], "edges_message_passing": res.metrics["edges_message_passing"],
            "val_rmse_last": res.history[-1]["val_rmse"]}


def run_gat_speed(home: Path, data_dir: Path, epochs: int = 4, variants: list[str] | None = None,
                  threads: int | None = None, device: str | None = None, full_epochs: int = 90,
                  graph: str = "full", log=print) -> dict:
    """Every variant in its own process; ratios against ``stock`` and the projected full training time."""
    rows = []
    for v in variants or list(VARIANTS):
        spec = {"variant": v, "home": str(home), "data_dir": str(data_dir), "epochs": epochs, "threads": threads,
                "device": device, "graph": graph}
        log(f"gat-speed: {v} ({epochs} epochs) ...")
        out = subprocess.run([sys.executable, "-m", "evaluation.gat_speed", json.dumps(spec)], capture_output=True,
                             text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})
        if out.returncode != 0:
            rows.append({"variant": v, "error": out.stderr.strip().splitlines()[-1:] or ["exit %d" % out.returncode]})
            log(f"gat-speed: {v} failed: {rows[-1]['error']}")
            continue
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        log(f"gat-speed: {v}: {rows[-1]['epoch_s']:.1f} s/epoch, peak {rows[-1]['peak_rss_gb']:.1f} GB")
    base = next((r for r in rows if r["variant"] == BASELINE and "error" not in r), None)
    for r in rows:
        if "error" in r:
            continue
        r["projected_train_min"] = (r["first_epoch_s"] + (full_epochs - 1) * r["epoch_s"]) / 60
        if base is not None:
            r["speedup_vs_stock"] = base["epoch_s"] / r["epoch_s"]
    return {"graph": graph, "variants": rows, "baseline": BASELINE, "default": DEFAULT, "epochs_timed": epochs,
            "full_epochs": full_epochs, "threads": threads or os.cpu_count(), "cpu_count": os.cpu_count(),
            "device": device or "cpu", "targets": {"full_train_min": 20, "peak_rss_gb": 6, "speedup_vs_stock": 3}}


if __name__ == "__main__":
    print(json.dumps(child(json.loads(sys.argv[1]))))
