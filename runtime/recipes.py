"""Read-only access to the materialized recipe database (``recipes.duckdb``)."""
from __future__ import annotations

from pathlib import Path

import duckdb

from runtime.config import HomeLayout, MissingInputError

RECIPE_DB = "recipes.duckdb"


class RecipeStore:
    """Recipes with their parsed lines, nutrition, tags and allergen labels."""

    def __init__(self, path: Path | None = None) -> None:
        self.path = Path(path) if path else HomeLayout.default().root / RECIPE_DB
        if not self.path.exists():
            raise MissingInputError(f"Recipe database {self.path} not found: materialize it with `make run` "
                                    "(or `dagster asset materialize -m pipelines.definitions --select recipe_knowledge`).")
        self.con = duckdb.connect(str(self.path), read_only=True)

    def show(self, recipe_id: str) -> dict:
        """Everything known about one recipe; ``KeyError`` naming the id when absent (thread-safe: each call
        uses its own cursor on the shared read-only connection)."""
        con = self.con.cursor()
        rec = con.execute("select recipe_id, title, source, url from recipes where recipe_id = ?", [recipe_id]).fetchone()
        if rec is None:
            hint = con.execute("select recipe_id from recipes where recipe_id ilike ? limit 3",
                                    [f"%{recipe_id.split('/')[-1][:20]}%"]).fetchall()
            raise KeyError(f"No recipe {recipe_id!r}" + (f"; did you mean {', '.join(h[0] for h in hint)}?" if hint else "."))
        lines = con.execute("""select position, raw, kind, quantity, unit, food, prep, food_id, food_name,
            confidence, grounded, grams, grams_method from recipe_ingredient_lines where recipe_id = ? order by position""",
                                 [recipe_id]).df()
        nut = con.execute("select * from recipe_nutrition where recipe_id = ?", [recipe_id]).df().iloc[0].to_dict()
        tags = con.execute("select tag_type, tag, origin from recipe_tags where recipe_id = ? order by 1, 2",
                                [recipe_id]).fetchall()
        allergens = con.execute("select * exclude (recipe_id) from recipe_allergens where recipe_id = ?",
                                     [recipe_id]).df().iloc[0].to_dict()
        return {"recipe_id": rec[0], "title": rec[1], "source": rec[2], "url": rec[3],
                "lines": lines.to_dict(orient="records"), "nutrition": nut,
                "tags": [{"type": t, "tag": g, "origin": o} for t, g, o in tags], "allergens": allergens}
