"""``recipes.duckdb``: the recipe tables the runtime reads, written atomically."""
from __future__ import annotations

from pathlib import Path

import duckdb
import pandas as pd

from assets.duckdb_tables import create_tables
from runtime.artifacts import atomic_path

LINE_COLUMNS = ["recipe_id", "position", "raw", "kind", "quantity", "unit", "unit_kind", "food", "prep",
                "grams_as_written", "ml_as_written", "food_id", "food_name", "food_category", "confidence", "grounded",
                "grams", "grams_method"]


def write_recipe_db(path: Path, recipes: pd.DataFrame, lines: pd.DataFrame, nutrition: pd.DataFrame,
                    tags: pd.DataFrame, allergens: pd.DataFrame) -> None:
    """Write ``recipes.duckdb`` atomically (site tags stored ``|``-joined)."""
    rec = recipes.drop(columns=["site_tags"]).assign(site_tags=recipes.site_tags.map(lambda t: "|".join(t)))
    frames = {"recipes": rec, "recipe_ingredient_lines": lines[LINE_COLUMNS], "recipe_nutrition": nutrition,
              "recipe_tags": tags, "recipe_allergens": allergens}
    with atomic_path(path, suffix=".duckdb") as tmp:
        con = duckdb.connect(str(tmp))
        try:
            create_tables(con, frames)
            con.execute("create index ril_recipe on recipe_ingredient_lines(recipe_id)")
            con.execute("checkpoint")
        finally:
            con.close()
