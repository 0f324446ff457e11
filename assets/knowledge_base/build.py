"""Write the deduplicated knowledge base to DuckDB, atomically.

The database is built in a temporary file beside ``kb.duckdb``, every integrity check runs on it, and only
then is it renamed into place: a failed, invalid or killed build leaves the previous knowledge base intact.
"""
from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path

import duckdb
import pandas as pd

from assets.duckdb_tables import create_tables
from assets.knowledge_base.checks import CheckOutcome, run_all
from assets.knowledge_base.dedup import DedupResult
from runtime.artifacts import atomic_path


class KnowledgeBaseInvalid(RuntimeError):
    """The freshly built knowledge base failed a check; the previous one was kept."""

    def __init__(self, failed: list[CheckOutcome]):
        self.failed = failed
        super().__init__("knowledge base checks failed, previous kb.duckdb kept: "
                         + "; ".join(f"{c.name}: {c.metadata}" for c in failed))


def _categories(foods: pd.DataFrame) -> pd.DataFrame:
    system = foods.source.map(lambda s: "wweia" if s.startswith("fndds") else "fdc")
    cats = pd.DataFrame({"name": foods.category.fillna(""), "system": system}).drop_duplicates()
    cats = cats.sort_values(["system", "name"]).reset_index(drop=True)
    cats.insert(0, "category_id", range(1, len(cats) + 1))
    return cats


def write_tables(con: duckdb.DuckDBPyConnection, result: DedupResult, nutrient_defs: pd.DataFrame,
                 info: dict) -> None:
    """Create every table of the knowledge base on ``con``."""
    foods = result.foods.copy()
    cats = _categories(foods)
    foods["system"] = foods.source.map(lambda s: "wweia" if s.startswith("fndds") else "fdc")
    foods = foods.merge(cats.rename(columns={"name": "category"}), on=["category", "system"], how="left")
    foods = foods.drop(columns=["system"])
    used = set(result.food_nutrients.nutrient_id)
    nutrients = nutrient_defs[nutrient_defs.nutrient_id.isin(used)].drop_duplicates("nutrient_id")
    frames = {"foods": foods, "food_categories": cats, "nutrients": nutrients,
              "food_nutrients": result.food_nutrients, "food_portions": result.food_portions,
              "source_records": result.crosswalk}
    create_tables(con, frames)
    con.execute("create table build_info (key varchar primary key, value varchar)")
    for k, v in info.items():
        con.execute("insert into build_info values (?, ?)", [k, json.dumps(v, default=str)])
    con.execute("create index foods_ndb on foods(sr_ndb)")
    con.execute("create index fn_food on food_nutrients(food_id)")
    con.execute("create index fp_food on food_portions(food_id)")


def build_knowledge_base(result: DedupResult, nutrient_defs: pd.DataFrame, kb_path: Path,
                         info: dict | None = None) -> list[CheckOutcome]:
    """Build ``kb_path`` atomically; raise :class:`KnowledgeBaseInvalid` (keeping the old file) on a failed check."""
    info = dict(info or {})
    info["built_at"] = datetime.now(timezone.utc).isoformat()
    with atomic_path(Path(kb_path), suffix=".duckdb") as tmp:
        con = duckdb.connect(str(tmp))
        try:
            write_tables(con, result, nutrient_defs, info)
            outcomes = run_all(con)
            con.execute("insert into build_info values ('checks', ?)",
                        [json.dumps({c.name: c.passed for c in outcomes})])
            con.execute("checkpoint")
        finally:
            con.close()
        failed = [c for c in outcomes if not c.passed]
        if failed:
            raise KnowledgeBaseInvalid(failed)
    return outcomes
