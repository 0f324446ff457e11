"""Patient study: a lunch recommendation for every profile of the diet-recommendations data set.

Each patient becomes a :class:`runtime.targets.Profile` (age, sex, weight, height, activity, disease, stated
daily intake, restriction) plus an allergy, and the assistant answers "Suggest a lunch". Checked on the
recipes returned (the first recipe is the recommendation; all returned ones are checked for allergens):

* **allergen-free**: no returned recipe carries the patient's allergen, by its label *and* by an independent
  re-scan of its ingredient lines (target 100 %; every miss is listed);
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

from runtime.allergens import line_allergens, normalize_allergies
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


def check_answer(row, answer: dict, ingredient_text: dict[str, str]) -> dict:
    """Per-patient outcome flags for the returned recipes."""
    prof, allergies = patient_profile(row)
    keys = sorted(normalize_allergies(allergies))
    recipes = answer["recipes"]
    out = {"patient": row["Patient_ID"], "cuisine": row["Preferred_Cuisine"], "disease": row["Disease_Type"], "restriction": row["Dietary_Restrictions"],
           "allergy": row["Allergies"], "label": row["Diet_Recommendation"], "n_recipes": len(recipes),
           "tier": answer["tier"], "allergen_misses": []}
    for r in recipes:
        for a in keys:
            scanned = a in line_allergens(ingredient_text.get(r["recipe_id"], ""))
            if r["allergens"][a] != "free" or scanned:
                out["allergen_misses"].append({"recipe_id": r["recipe_id"], "allergen": a,
                                               "label": r["allergens"][a], "rescan_found": scanned})
    out["allergen_free"] = not out["allergen_misses"]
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
    text = dict(zip(assistant.recipes.ids, assistant.recipes.ingredient_text))
    rows = []
    t0 = time.perf_counter()
    for _, row in tqdm(df.iterrows(), total=len(df), desc="patients", disable=not progress):
        prof, allergies = patient_profile(row)
        ans = assistant.recommend("Suggest a lunch", user=None, allergies=allergies, restrictions=prof.restrictions,
                                  likes=[str(row["Preferred_Cuisine"]).lower()], profile=prof, record=False)
        rows.append(check_answer(row, ans, text))
    res = pd.DataFrame(rows)
    by_label = {}
    for label, g in res.groupby("label"):
        by_label[label] = {"patients": len(g), "carb_direction_ok": float(g.carb_ok.mean())}
    na = res[res.sodium_ok.notna()]
    ratio = res.energy_ratio.dropna().astype(float)
    metrics = {
        "patients": len(res), "with_recipe": float((res.n_recipes > 0).mean()),
        "allergen_free": float(res.allergen_free.mean()),
        "allergen_free_with_allergy": float(res[res.allergy != "None"].allergen_free.mean()),
        "carb_direction_ok": float(res.carb_ok.mean()),
        "sodium_ok": float(na.sodium_ok.astype(bool).mean()) if len(na) else float("nan"),
        "sodium_patients": len(na),
        "energy_ratio_median": float(ratio.median()), "energy_within_25pct": float(((ratio - 1).abs() <= 0.25).mean()),
        "energy_within_50pct": float(((ratio - 1).abs() <= 0.5).mean()),
        "seconds": time.perf_counter() - t0,
    }
    misses = [m | {"patient": r.patient} for r in res.itertuples() for m in r.allergen_misses]
    return {"metrics": metrics, "by_label": by_label, "tiers": res.tier.value_counts(dropna=False).to_dict(),
            "allergen_misses": misses, "sodium_threshold_mg": LOW_SODIUM_LUNCH_MG,
            "sodium_threshold_source": "AHA 1,500 mg/day ideal limit × 35 % lunch share",
            "table": paper_table(res.head(8)), "patients": res.drop(columns=["allergen_misses"]).to_dict("records")}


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
