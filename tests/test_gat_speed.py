"""``bench gat-speed`` on the miniature runtime home: every variant trains in its own process and the report
carries per-epoch times, peak memory and the ratio against the stock trainer."""
from __future__ import annotations

from pathlib import Path

from evaluation.gat_speed import run_gat_speed
from tests.runtime_fixture import FOODS, write_runtime_home


def test_gat_speed_times_both_trainers_on_the_runtime_graph(tmp_path, encoder):
    home = write_runtime_home(tmp_path / "home", encoder, train_gat=False)
    data = tmp_path / "data" / "healthyfoodsubs"
    data.mkdir(parents=True)
    uri = "http://idea.rpi.edu/heals/kb/usda#"
    a, b = FOODS[0][0][3:], FOODS[1][0][3:]
    (data / "final_substitution_2023.csv").write_text(f"q;qn;s;sn\n{uri}{a};x;{uri}{b};y\n", encoding="utf-8")
    report = run_gat_speed(Path(home), tmp_path / "data", epochs=2, variants=["stock", "relational+sampled"],
                           threads=1, device="cpu", log=lambda _: None)
    rows = {r["variant"]: r for r in report["variants"]}
    assert set(rows) == {"stock", "relational+sampled"} and not any("error" in r for r in rows.values())
    for r in rows.values():
        assert r["epochs"] == 2 and r["epoch_s"] > 0 and r["peak_rss_gb"] > 0 and r["nodes"] > len(FOODS)
    assert rows["stock"]["speedup_vs_stock"] == 1.0 and rows["relational+sampled"]["speedup_vs_stock"] > 0
    assert report["baseline"] == "stock" and report["graph"] == "full"
