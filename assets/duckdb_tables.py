"""The one way the pipelines turn pandas tables into DuckDB tables."""
from __future__ import annotations

import duckdb
import pandas as pd


def create_tables(con: duckdb.DuckDBPyConnection, frames: dict[str, pd.DataFrame]) -> None:
    """``create table <name> as select * from <frame>`` for each entry, in order (column types from pandas)."""
    for name, df in frames.items():
        con.register("_df", df)
        try:
            con.execute(f"create table {name} as select * from _df")
        finally:
            con.unregister("_df")
