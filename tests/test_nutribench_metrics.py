"""NutriBench metric code on hand-computed cases, including the −1 convention."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from evaluation.nutribench import accuracy_metrics, load_nutribench, run_benchmark


def test_strict_tolerance_and_abstentions():
    gt = np.array([10.0, 10.0, 5.0, 100.0])
    pred = np.array([17.5, 17.4, -1.0, -1.0])     # 7.5 off is NOT correct; -1 vs gt 5 IS correct (6 < 7.5)
    m = accuracy_metrics(pred, gt, 7.5)
    assert m["acc"] == pytest.approx(2 / 4)
    assert m["mae"] == pytest.approx((7.5 + 7.4 + 6 + 101) / 4)
    assert m["answer_rate"] == pytest.approx(0.5)


def _frame():
    return pd.DataFrame({"meal_description": ["a", "b", "c"], "carb": [10, 20, 30], "protein": [1, 2, 3],
                         "fat": [1, 1, 1], "energy": [100, 200, 300], "country": ["USA", "USA", "IND"],
                         "serving_type": ["metric", "natural", "metric"]})


def test_run_benchmark_counts_none_as_minus_one():
    preds = iter([{"carb_g": 12, "protein_g": 1, "fat_g": 1, "energy_kcal": 100}, None,
                  {"carb_g": 50, "protein_g": 3, "fat_g": 1, "energy_kcal": 360}])
    out, m = run_benchmark(_frame(), lambda texts: [next(preds) for _ in texts], batch_size=2, progress=False)
    assert out.pred_carb.tolist() == [12, -1, 50]
    assert m["all/carb_acc"] == pytest.approx(1 / 3)
    assert m["all/carb_answer_rate"] == pytest.approx(2 / 3)
    assert m["usa/carb_acc"] == pytest.approx(0.5) and m["non_usa/rows"] == 1
    assert m["all/energy_acc"] == pytest.approx(1 / 3)      # |360-300| = 60 >= 50
    assert m["natural/carb_mae"] == pytest.approx(21)


def test_loader_names_missing_columns(tmp_path):
    p = tmp_path / "x.csv"
    pd.DataFrame({"meal_description": ["x"]}).to_csv(p, index=False)
    with pytest.raises(ValueError, match="carb"):
        load_nutribench(p)
