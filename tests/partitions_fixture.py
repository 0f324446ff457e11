"""A miniature home for the partitioned benchmarks: the runtime fixture home, HealthyFoodSubs pairs and SR
categories over its foods, and a NutriBench-style CSV of eleven meals (fixture-scale truths)."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from tests.runtime_fixture import FOODS, write_runtime_home

SUB_URI = "http://idea.rpi.edu/heals/kb/usda#"
MEALS = [  # meal, carb, fat, energy, protein, country, serving type (fixture-scale truths)
    ("a banana", 27.0, 0.4, 105.0, 1.3, "USA", "natural"),
    ("1 cup of whole milk", 11.7, 8.0, 149.0, 7.7, "USA", "natural"),
    ("200 g of brown rice, cooked", 52.0, 2.0, 246.0, 5.4, "USA", "metric"),
    ("an apple and a slice of cheddar cheese", 26.0, 9.5, 208.0, 6.9, "KEN", "natural"),
    ("150 g of lentils and 100 g of carrots", 39.6, 0.8, 215.0, 14.4, "IND", "metric"),
    ("a cup of cooked quinoa", 38.9, 3.5, 222.0, 8.1, "USA", "natural"),
    ("2 hard-boiled eggs and a slice of whole-wheat bread", 14.4, 12.1, 236.0, 16.8, "USA", "natural"),
    ("100 g of salmon with 50 g of spinach", 1.8, 12.2, 218.0, 23.5, "NOR", "metric"),
    ("a greek yogurt with almonds", 7.0, 5.4, 175.0, 14.2, "USA", "natural"),
    ("zorblax stew", 30.0, 10.0, 300.0, 12.0, "USA", "natural"),
    ("a cup of tofu and broccoli", 18.5, 23.2, 420.0, 46.6, "CHN", "natural"),
]


def write_partitions_home(root: Path, encoder) -> tuple[Path, Path, Path]:
    """The runtime fixture home under ``root/home`` plus ``root/data`` with HealthyFoodSubs pairs (every pair of
    same-category foods) and SR categories, and ``root/data/meals.csv`` in NutriBench's columns.
    Returns (home, data directory, meals CSV)."""
    home = write_runtime_home(root / "home", encoder, train_gat=True)
    data = root / "data" / "healthyfoodsubs"
    (data / "usda").mkdir(parents=True)
    codes = {c: f"{i + 1:02d}00" for i, c in enumerate(sorted({f[2] for f in FOODS}))}
    pd.DataFrame({"NDB_No": [f[0][3:] for f in FOODS], "FdGrp_Cd": [codes[f[2]] for f in FOODS]}).to_csv(
        data / "usda" / "food_category.csv", index=False)
    lines = ["q;qn;s;sn"]
    for i, a in enumerate(FOODS):
        for b in FOODS[i + 1:]:
            if a[2] == b[2]:
                lines.append(f"{SUB_URI}{a[0][3:]};{a[1]};{SUB_URI}{b[0][3:]};{b[1]}")
    (data / "final_substitution_2023.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    csv = root / "data" / "meals.csv"
    pd.DataFrame(MEALS, columns=["meal_description", "carb", "fat", "energy", "protein", "country",
                                 "serving_type"]).to_csv(csv, index=False)
    return Path(home), root / "data", csv
