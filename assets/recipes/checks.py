"""The blocking checks on the recipe database, as plain functions over its tables: parse, grounding, per-serving
energy, and the allergen labels against the independent audit (``evaluation.allergen_audit``)."""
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


ALLERGEN_CHECK = "allergen_labels_uncontradicted"
ALLERGEN_CHECK_TEXT = ("0 recipes labelled free of an allergen that their lines, title or directions name (independent "
                       "lexicon), that Epicurious tags with an ingredient carrying it, or that the hand-checked sample "
                       "says contains; reviewed allowlist excepted")


def allergen_audit_check(path: Path) -> tuple[bool, dict]:
    """The allergen gate: no contradiction outside the reviewed allowlist and no leak on the hand-checked sample.

    Returns (passed, metadata) with the counts per allergen and the first contradictions as a markdown table."""
    from evaluation.allergen_audit import audit_recipe_db, load_recipe_db, load_sample, sample_leaks

    audit = audit_recipe_db(path)
    labels = load_recipe_db(path)[0].set_index("recipe_id")
    leaks = sample_leaks(labels, load_sample())
    bad = audit.contradictions + [{"recipe_id": x["recipe_id"], "allergen": x["allergen"], "source": "hand-checked",
                                   "evidence": f"sample says {x['truth']}: {x['note']}"} for x in leaks]
    rows = ["| recipe | allergen | source | evidence |", "|---|---|---|---|"]
    rows += [f"| {c['recipe_id']} | {c['allergen']} | {c['source']} | {str(c['evidence'])[:90]} |" for c in bad[:30]]
    meta = {"contradictions": len(audit.contradictions), "sample_leaks": len(leaks),
            "allowlisted": len(audit.allowed), "contradictions_table": "\n".join(rows),
            **{k: v for k, v in audit.metrics.items() if k.endswith((".contradictions", "free_precision",
                                                                     "free_recall"))}}
    return not bad, meta
