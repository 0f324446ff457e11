"""Patient study: a lunch recommendation for every profile of the diet-recommendations data set.

Each patient becomes a :class:`runtime.targets.Profile` (age, sex, weight, height, activity, disease, stated
daily intake, restriction) plus an allergy, and the assistant answers "Suggest a lunch". Checked on the
recipes returned (the first recipe is the recommendation; all returned ones are checked for allergens):

* **allergen gate** (target: every patient passes; every failure is listed): a patient *passes* only when the
  answer holds at least one recipe (a patient who gets none fails, counted as ``no_recipe``, apart from leaks) and
  nothing offered carries the allergen: not a recipe (by its label, and by the independent audit of
  ``evaluation.allergen_audit`` over all of its raw ingredient lines, its title and its directions), not a Stage 2
  food, not a Stage 3 substitute (by the catalog's allergen codes and by the audit's reading of the food's name
  and category). No part of this check uses ``runtime.allergens``' detection;
* **carbohydrate direction**: Low-Carb (diabetes) carbohydrate < 26 % of energy; Balanced (obesity, none)
  45–65 %; hypertension patients follow the balanced band too;
* **sodium**, for hypertension or a Low_Sodium restriction: per-serving sodium at most the lunch share (35 %)
  of 1,500 mg/day = 525 mg (AHA ideal limit; see ``runtime/targets.py``);
* **energy**: per-serving energy against the lunch share (35 %) of the patient's stated daily intake.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from evaluation.allergen_audit import audit_food, recipe_evidence
from evaluation.requests import REQUEST_DAY, REQUEST_HOUR
from runtime.allergens import normalize_allergies
from runtime.targets import MEAL_SHARES, SODIUM_DAY, Profile

ACTIVITY = {"Sedentary": "sedentary", "Moderate": "moderate", "Active": "active"}
LOW_SODIUM_LUNCH_MG = SODIUM_DAY["low"] * MEAL_SHARES["lunch"]


def load_patients(path: Path) -> pd.DataFrame:
    """The CSV with ``None`` kept as a string (it means "no disease / restriction / allergy")."""
    path = Path(path)
    if not path.exists():
        from runtime.config import MissingInputError

        raise MissingInputError(f"Patient file {path} is missing (expected patients/diet_recommendations_dataset.csv "
                                "under the data directory).")
    return pd.read_csv(path, keep_default_na=False, na_values=[])


def patient_profile(row) -> tuple[Profile, list[str]]:
    """Profile and allergy list of one patient row."""
    restriction = {"Low_Sodium": ["low_sodium"], "Low_Sugar": ["low_sugar"]}.get(row["Dietary_Restrictions"], [])
    prof = Profile(age=int(row["Age"]), sex=str(row["Gender"]).lower(), weight_kg=float(row["Weight_kg"]),
                   height_cm=float(row["Height_cm"]), activity=ACTIVITY[row["Physical_Activity_Level"]],
                   condition=str(row["Disease_Type"]).lower(), restrictions=restriction,
                   daily_energy_kcal=float(row["Daily_Caloric_Intake"]))
    allergies = [] if row["Allergies"] == "None" else [row["Allergies"]]
    return prof, allergies


class RecipeAudit:
    """The independent audit's evidence per recipe, read from the recipe database once per recipe: every raw
    ingredient line, the title and the directions (more text than any one signal of the labeller)."""

    def __init__(self, con) -> None:
        self.con = con
        self._cache: dict[str, dict[str, str]] = {}

    def evidence(self, recipe_id: str) -> dict[str, str]:
        """Allergen -> where the audit finds it named in the recipe."""
        if recipe_id not in self._cache:
            cur = self.con.cursor()
            lines = cur.execute("select recipe_id, position, raw from recipe_ingredient_lines where recipe_id = ?",
                                [recipe_id]).df()
            rec = cur.execute("select recipe_id, title, directions from recipes where recipe_id = ?", [recipe_id]).df()
            self._cache[recipe_id] = recipe_evidence(lines, rec).get(recipe_id, {})
        return self._cache[recipe_id]


def allergen_failures(answer: dict, keys: list[str], audit: RecipeAudit, food_codes=None) -> list[dict]:
    """Everything in one answer that carries one of ``keys``: recipes (label not ``free``, or named by the
    audit), Stage 2 foods and Stage 3 substitutes (catalog code not free, when ``food_codes(food_id)`` is given,
    or named by the audit's reading of name and category). Each failure says what, which allergen and why."""
    out = []
    for r in answer["recipes"]:
        ev = audit.evidence(r["recipe_id"])
        for a in keys:
            if r["allergens"].get(a) != "free" or a in ev:
                out.append({"kind": "recipe", "id": r["recipe_id"], "allergen": a, "label": r["allergens"].get(a),
                            "audit": ev.get(a)})
    items = [("food", f) for f in answer.get("foods", [])]
    items += [("substitute", f) for f in (answer.get("substitutes") or {}).get("items", [])]
    for kind, f in items:
        found = audit_food(f["name"], f.get("category") or "")
        codes = food_codes(f["food_id"]) if food_codes else {}
        for a in keys:
            if a in found or codes.get(a, "free") != "free":
                out.append({"kind": kind, "id": f["food_id"], "name": f["name"], "allergen": a,
                            "label": codes.get(a), "audit": a in found})
    return out


def check_answer(row, answer: dict, audit: RecipeAudit, food_codes=None) -> dict:
    """Per-patient outcome flags: the allergen gate (``passed``: a recipe returned and nothing offered carries
    the allergen; ``no_recipe`` and ``allergen_misses`` apart), carbohydrate, sodium and energy of the top recipe."""
    prof, allergies = patient_profile(row)
    keys = sorted(normalize_allergies(allergies))
    recipes = answer["recipes"]
    out = {"patient": row["Patient_ID"], "cuisine": row["Preferred_Cuisine"], "disease": row["Disease_Type"],
           "restriction": row["Dietary_Restrictions"], "allergy": row["Allergies"], "label": row["Diet_Recommendation"],
           "n_recipes": len(recipes), "tier": answer["tier"],
           "allergen_misses": allergen_failures(answer, keys, audit, food_codes) if keys else []}
    out["no_recipe"] = not recipes
    out["leak"] = bool(out["allergen_misses"])
    out["allergen_free"] = not out["leak"] and not out["no_recipe"]      # a patient with no recipe fails too
    if not recipes:
        return out | {"carb_ok": False, "sodium_ok": None, "energy_ratio": None}
    top = recipes[0]["per_serving"]
    e = max(top["energy_kcal"], 1e-9)
    carb_pct = 4 * top["carb_g"] / e
    low_carb = row["Disease_Type"] == "Diabetes"
    out["carb_pct"] = round(carb_pct, 3)
    out["carb_ok"] = bool(carb_pct < 0.26) if low_carb else bool(0.45 <= carb_pct <= 0.65)
    needs_low_na = row["Disease_Type"] == "Hypertension" or row["Dietary_Restrictions"] == "Low_Sodium"
    out["sodium_mg"] = top["sodium_mg"]
    out["sodium_ok"] = bool(top["sodium_mg"] <= LOW_SODIUM_LUNCH_MG) if needs_low_na else None
    lunch_budget = MEAL_SHARES["lunch"] * float(row["Daily_Caloric_Intake"])
    out["energy_kcal"] = top["energy_kcal"]
    out["energy_ratio"] = round(top["energy_kcal"] / lunch_budget, 3)
    out["recipe"] = recipes[0]["title"]
    return out


def run_patient_study(assistant, path: Path, limit: int | None = None, progress: bool = True) -> dict:
    """Answer every patient and aggregate the checks; returns the report dict."""
    df = load_patients(path)
    if limit:
        df = df.head(limit)
    audit = RecipeAudit(assistant.recipes.con)
    rows = []
    t0 = time.perf_counter()
    for _, row in tqdm(df.iterrows(), total=len(df), desc="patients", disable=not progress):
        prof, allergies = patient_profile(row)
        ans = assistant.recommend("Suggest a lunch", user=None, allergies=allergies, restrictions=prof.restrictions,
                                  likes=[str(row["Preferred_Cuisine"]).lower()], profile=prof, record=False,
                                  hour=REQUEST_HOUR, day=REQUEST_DAY)     # a fixed day seeds the draw: runs repeat
        rows.append(check_answer(row, ans, audit, food_codes(assistant)))
    res = pd.DataFrame(rows)
    by_label = {}
    for label, g in res.groupby("label"):
        by_label[label] = {"patients": len(g), "carb_direction_ok": float(g.carb_ok.mean())}
    na = res[res.sodium_ok.notna()]
    ratio = res.energy_ratio.dropna().astype(float)
    misses = [m | {"patient": r.patient} for r in res.itertuples() for m in r.allergen_misses]
    metrics = {
        "patients": len(res), "with_recipe": float((res.n_recipes > 0).mean()),
        "allergen_free": float(res.allergen_free.mean()),            # the gate: a recipe, and no leak
        "allergen_free_with_allergy": float(res[res.allergy != "None"].allergen_free.mean()),
        "no_recipe_patients": int(res.no_recipe.sum()), "leak_patients": int(res.leak.sum()),
        **{f"leaks_{k}": sum(m["kind"] == k for m in misses) for k in ("recipe", "food", "substitute")},
        "carb_direction_ok": float(res.carb_ok.mean()),
        "sodium_ok": float(na.sodium_ok.astype(bool).mean()) if len(na) else float("nan"),
        "sodium_patients": len(na),
        "energy_ratio_median": float(ratio.median()), "energy_within_25pct": float(((ratio - 1).abs() <= 0.25).mean()),
        "energy_within_50pct": float(((ratio - 1).abs() <= 0.5).mean()),
        "seconds": time.perf_counter() - t0,
    }
    return {"metrics": metrics, "by_label": by_label, "tiers": res.tier.value_counts(dropna=False).to_dict(),
            "gate": patient_gate(metrics), "allergen_misses": misses,
            "no_recipe": res[res.no_recipe].patient.tolist(), "sodium_threshold_mg": LOW_SODIUM_LUNCH_MG,
            "sodium_threshold_source": "AHA 1,500 mg/day ideal limit × 35 % lunch share",
            "table": paper_table(res.head(8)), "patients": res.drop(columns=["allergen_misses"]).to_dict("records")}


def food_codes(assistant):
    """``food_id -> {allergen: label}`` from the assistant's catalog (the codes the hard filter uses)."""
    from runtime.catalog import ALLERGEN_KEYS

    names = ["free", "uncertain", "contains"]
    foods = assistant.foods

    def codes(food_id: str) -> dict[str, str]:
        i = foods.pos[food_id]
        return {a: names[int(foods.allergen[i, j])] for j, a in enumerate(ALLERGEN_KEYS)}
    return codes


def patient_gate(metrics: dict) -> dict:
    """The study's pass/fail: every patient got a recipe and nothing offered leaked an allergen."""
    return {"passed": bool(metrics["no_recipe_patients"] == 0 and metrics["leak_patients"] == 0),
            "no_recipe_patients": metrics["no_recipe_patients"], "leak_patients": metrics["leak_patients"]}


def paper_table(res: pd.DataFrame) -> str:
    """A few patients in the paper's table format."""
    lines = ["| patient | condition | restriction | allergy | recommended lunch | kcal | carb % | sodium mg | allergen-free |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in res.itertuples():
        lines.append(f"| {r.patient} | {r.disease} | {r.restriction} | {r.allergy} | {getattr(r, 'recipe', '-')} | "
                     f"{getattr(r, 'energy_kcal', float('nan')):.0f} | {100 * getattr(r, 'carb_pct', float('nan')):.0f} | "
                     f"{getattr(r, 'sodium_mg', float('nan')):.0f} | {'yes' if r.allergen_free else 'NO'} |")
    return "\n".join(lines)


def summary_metrics(report: dict) -> dict[str, float]:
    """The flat metric dict (MLflow, Dagster metadata)."""
    m = {k: float(v) for k, v in report["metrics"].items()}
    m.update({f"carb_ok.{k}": v["carb_direction_ok"] for k, v in report["by_label"].items()})
    return {k: v for k, v in m.items() if np.isfinite(v)}
