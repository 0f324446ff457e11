"""The three blocking checks on the recipe database, as plain functions over its tables."""
from __future__ import annotations

from pathlib import Path

import duckdb
import pandas as pd

CHECKS = {"lines_parsed_or_labelled": ">= 97 %", "food_lines_grounded": ">= 90 %",
          "per_serving_energy_in_range": "50-2500 kcal for >= 95 %"}


def recipe_checks(lines: pd.DataFrame, nutrition: pd.DataFrame) -> dict[str, tuple[bool, float]]:
    """The three blocking checks: parsed/labelled lines ≥ 97 %, grounded food lines ≥ 90 %,
    per-serving energy within 50–2,500 kcal for ≥ 95 % of recipes."""
    labelled = float((lines.kind != "unparsed").mean())
    food = lines.kind == "food"
    grounded = float(lines.loc[food, "grounded"].mean()) if food.any() else 0.0
    e = nutrition.energy_kcal_per_serving
    in_range = float(((e >= 50) & (e <= 2500)).mean())
    return {"lines_parsed_or_labelled": (labelled >= 0.97, labelled),
            "food_lines_grounded": (grounded >= 0.90, grounded),
            "per_serving_energy_in_range": (in_range >= 0.95, in_range)}


def check_recipe_db(path: Path) -> dict[str, tuple[bool, float]]:
    """:func:`recipe_checks` on a written ``recipes.duckdb``."""
    with duckdb.connect(str(path), read_only=True) as con:
        lines = con.execute("select kind, grounded from recipe_ingredient_lines").df()
        nutrition = con.execute("select energy_kcal_per_serving from recipe_nutrition").df()
    return recipe_checks(lines, nutrition)
