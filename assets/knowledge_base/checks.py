"""Integrity checks of the knowledge base, as plain functions over a DuckDB connection.

Each returns a :class:`CheckOutcome`; the asset checks and the atomic builder both call them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import duckdb

ENERGY_TOLERANCE = 0.15       # relative
ENERGY_FLOOR_KCAL = 5.0       # absolute slack for near-zero-energy foods (water, tea, spices)
ENERGY_MIN_SHARE = 0.95


@dataclass
class CheckOutcome:
    name: str
    passed: bool
    metadata: dict = field(default_factory=dict)


def _scalar(con: duckdb.DuckDBPyConnection, sql: str) -> int:
    return int(con.execute(sql).fetchone()[0] or 0)


def check_unique_keys(con) -> CheckOutcome:
    dup = {
        "foods.food_id": _scalar(con, "select count(*) - count(distinct food_id) from foods"),
        "nutrients.nutrient_id": _scalar(con, "select count(*) - count(distinct nutrient_id) from nutrients"),
        "food_nutrients(food_id,nutrient_id)": _scalar(
            con, "select count(*) from (select food_id, nutrient_id from food_nutrients group by all having count(*) > 1)"),
        "source_records.record_id": _scalar(con, "select count(*) - count(distinct record_id) from source_records"),
        "sr_ndb resolvable once": _scalar(
            con, "select count(*) from (select source_key from source_records where source='sr28' group by 1 having count(*)>1)"),
    }
    return CheckOutcome("unique_keys", all(v == 0 for v in dup.values()), {"duplicates": dup})


def check_no_orphans(con) -> CheckOutcome:
    orphans = {
        "food_nutrients.food_id": _scalar(con, "select count(*) from food_nutrients where food_id not in (select food_id from foods)"),
        "food_nutrients.nutrient_id": _scalar(con, "select count(*) from food_nutrients where nutrient_id not in (select nutrient_id from nutrients)"),
        "food_portions.food_id": _scalar(con, "select count(*) from food_portions where food_id not in (select food_id from foods)"),
        "source_records.food_id": _scalar(con, "select count(*) from source_records where food_id is not null and food_id not in (select food_id from foods)"),
        "foods without a record": _scalar(con, "select count(*) from foods where food_id not in (select food_id from source_records where food_id is not null)"),
        "foods.category_id": _scalar(con, "select count(*) from foods where category_id not in (select category_id from food_categories)"),
    }
    return CheckOutcome("no_orphans", all(v == 0 for v in orphans.values()), {"orphans": orphans})


def check_non_negative(con) -> CheckOutcome:
    neg = {
        "food_nutrients.amount < 0": _scalar(con, "select count(*) from food_nutrients where amount < 0"),
        "food_portions.gram_weight <= 0": _scalar(con, "select count(*) from food_portions where gram_weight <= 0"),
    }
    return CheckOutcome("non_negative", all(v == 0 for v in neg.values()), neg)


def check_core_nutrients(con) -> CheckOutcome:
    missing = _scalar(con, """
        select count(*) from foods f where (select count(distinct nutrient_id) from food_nutrients n
        where n.food_id = f.food_id and n.nutrient_id in (1008, 1003, 1004, 1005)) < 4""")
    return CheckOutcome("core_nutrients", missing == 0, {"foods_missing_core_nutrient": missing})


def energy_agreement(con) -> tuple[float, int, list]:
    """Share of foods whose energy is within 15 % (or 5 kcal) of 4·P + 4·C + 9·F + 7·alcohol."""
    rows = con.execute(f"""
        with p as (
          select food_id,
            max(amount) filter (where nutrient_id = 1008) e, max(amount) filter (where nutrient_id = 1003) p,
            max(amount) filter (where nutrient_id = 1004) f, max(amount) filter (where nutrient_id = 1005) c,
            coalesce(max(amount) filter (where nutrient_id = 1018), 0) a
          from food_nutrients group by food_id)
        select food_id, e, 4*p + 4*c + 9*f + 7*a as atw,
               abs(e - (4*p + 4*c + 9*f + 7*a)) <= greatest({ENERGY_TOLERANCE} * e, {ENERGY_FLOOR_KCAL}) ok
        from p""").fetchall()
    n = len(rows)
    ok = sum(1 for r in rows if r[3])
    worst = sorted((r for r in rows if not r[3]), key=lambda r: -abs((r[1] or 0) - (r[2] or 0)))[:10]
    return (ok / n if n else 0.0), n, worst


def check_energy_agreement(con) -> CheckOutcome:
    share, n, worst = energy_agreement(con)
    return CheckOutcome("energy_agreement", share >= ENERGY_MIN_SHARE,
                        {"share_within_tolerance": round(share, 4), "foods": n,
                         "worst": [f"{w[0]}: {w[1]} vs {w[2]:.0f}" for w in worst]})


ALL_CHECKS = [check_unique_keys, check_no_orphans, check_non_negative, check_core_nutrients, check_energy_agreement]


def run_all(con) -> list[CheckOutcome]:
    return [c(con) for c in ALL_CHECKS]
