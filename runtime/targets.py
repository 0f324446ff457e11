"""Gap analysis: from a profile, today's intake and the next meal, a per-meal nutrient target with reasons.

Deterministic by default, from these reference tables (figures cited, code ours):

* **Energy.** A stated daily target wins. Otherwise the Estimated Energy Requirement equations for adults of
  the Institute of Medicine, *Dietary Reference Intakes for Energy, Carbohydrate, Fiber, Fat, Fatty Acids,
  Cholesterol, Protein, and Amino Acids* (2002/2005), Table 5-10 (physical-activity coefficients sedentary /
  low active / active / very active: men 1.00/1.11/1.25/1.48, women 1.00/1.12/1.27/1.45). Without body data:
  2,000 kcal, the FDA Daily Value reference. Obesity without a stated target: EER − 500 kcal (the 500 kcal/day
  deficit of the NHLBI obesity guidelines).
* **Macros.** AMDR (same IOM report): carbohydrate 45–65 %, protein 10–35 %, fat 20–35 % of energy; the
  balanced target sits at 55/18/27. Diabetes: low-carbohydrate, carbohydrate < 26 % of energy (the cut-off of
  the ADA 2019 nutrition-therapy consensus report); target 20/30/50 — low-carbohydrate patterns exceed the fat
  AMDR by construction.
* **Fibre.** Adequate Intake 14 g per 1,000 kcal (IOM 2005).
* **Sodium.** 2,300 mg/day, the Chronic Disease Risk Reduction intake (NASEM, *DRIs for Sodium and
  Potassium*, 2019); hypertension or a low-sodium restriction: 1,500 mg/day (American Heart Association).
* **Saturated fat** < 10 % of energy and **sugars** < 10 % of energy (Dietary Guidelines for Americans
  2020–2025, whose limit is for *added* sugars; applied to total sugars it is stricter); low-sugar: < 5 %.
* **Meal split.** Breakfast 25 %, lunch 35 %, dinner 30 %, snacks 10 % of the day — a project convention,
  not a reference value. The next meal gets the remaining budget in proportion to the meals still to come,
  clamped to 50–150 % of its nominal share so one large breakfast does not erase lunch.

Over 250 lines because the reference tables (EER, AMDR, sodium, meal shares) live beside the code that reads them.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

from pydantic import BaseModel, ConfigDict, Field, ValidationError

MEAL_SHARES = {"breakfast": 0.25, "lunch": 0.35, "dinner": 0.30, "snack": 0.10}
MEAL_ORDER = ["breakfast", "lunch", "dinner", "snack"]
PA_COEF = {"male": {"sedentary": 1.00, "moderate": 1.11, "active": 1.25, "very_active": 1.48},
           "female": {"sedentary": 1.00, "moderate": 1.12, "active": 1.27, "very_active": 1.45}}
MACRO_SPLIT = {"balanced": {"carb": 0.55, "protein": 0.18, "fat": 0.27},
               "low_carb": {"carb": 0.20, "protein": 0.30, "fat": 0.50}}
CARB_RANGE = {"balanced": (0.45, 0.65), "low_carb": (0.0, 0.26)}
LOW_CARB_SHARE = 0.24   # a low-carb request's carbohydrate share of energy, inside the low-carb band's 26 %
SODIUM_DAY = {"default": 2300.0, "low": 1500.0}
CONDITIONS = {"none", "diabetes", "hypertension", "obesity"}
RESTRICTIONS = {"low_sodium", "low_sugar", "vegetarian", "vegan", "pescatarian"}
ACTIVITY = {"sedentary", "moderate", "active", "very_active"}


@dataclass
class Profile:
    """What the gap analysis knows about a user; every field optional."""

    age: int | None = None
    sex: str | None = None                 # "male" / "female"
    weight_kg: float | None = None
    height_cm: float | None = None
    activity: str = "moderate"
    condition: str = "none"
    restrictions: list[str] = field(default_factory=list)
    daily_energy_kcal: float | None = None  # a stated target

    def __post_init__(self) -> None:
        self.condition = (self.condition or "none").lower()
        self.activity = (self.activity or "moderate").lower()
        self.sex = self.sex.lower() if self.sex else None
        self.restrictions = [r.lower() for r in self.restrictions if r and r.lower() != "none"]
        if self.condition not in CONDITIONS:
            raise ValueError(f"Unknown condition {self.condition!r}; use one of {sorted(CONDITIONS)}")
        if self.activity not in ACTIVITY:
            raise ValueError(f"Unknown activity {self.activity!r}; use one of {sorted(ACTIVITY)}")
        bad = [r for r in self.restrictions if r not in RESTRICTIONS]
        if bad:
            raise ValueError(f"Unknown restriction {bad[0]!r}; use any of {sorted(RESTRICTIONS)}")

    @property
    def diet(self) -> str:
        return "low_carb" if self.condition == "diabetes" else "balanced"

    @property
    def low_sodium(self) -> bool:
        return self.condition == "hypertension" or "low_sodium" in self.restrictions


@dataclass
class MealTarget:
    """A structured per-meal target: amounts to aim for, upper limits, the carbohydrate band, and why."""

    meal: str
    diet: str
    energy_kcal: float
    protein_g: float
    fat_g: float
    carb_g: float
    fiber_g: float
    carb_pct_range: tuple[float, float]
    sodium_mg_max: float
    sugars_g_max: float
    sat_fat_g_max: float
    daily_energy_kcal: float
    reasons: list[str]
    source: str = "deterministic"
    course: str | None = None        # "dessert": a snack-sized course of sweets, fruit or yogurt

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: (round(v, 1) if isinstance(v, float) else v) for k, v in d.items()}

    def macro_fractions(self) -> tuple[float, float, float]:
        """Target energy shares of protein, fat, carbohydrate."""
        e = 4 * self.protein_g + 9 * self.fat_g + 4 * self.carb_g
        return (4 * self.protein_g / e, 9 * self.fat_g / e, 4 * self.carb_g / e) if e > 0 else (1 / 3,) * 3


def daily_energy(p: Profile) -> tuple[float, str]:
    """Daily energy and how it was obtained."""
    if p.daily_energy_kcal:
        return float(p.daily_energy_kcal), "stated daily target"
    if p.age and p.sex in PA_COEF and p.weight_kg and p.height_cm:
        pa = PA_COEF[p.sex][p.activity]
        h = p.height_cm / 100.0
        if p.sex == "male":
            eer = 662 - 9.53 * p.age + pa * (15.91 * p.weight_kg + 539.6 * h)
        else:
            eer = 354 - 6.91 * p.age + pa * (9.36 * p.weight_kg + 726 * h)
        if p.condition == "obesity":
            return eer - 500, f"IOM EER {eer:.0f} kcal − 500 kcal deficit (obesity)"
        return eer, f"IOM EER ({p.sex}, {p.age} y, {p.activity})"
    return 2000.0, "FDA 2,000 kcal reference (no body data)"


def meal_by_clock(hour: float) -> str:
    """The meal a request made at ``hour`` (0-24, local time) most likely asks for."""
    return "breakfast" if hour < 10.5 else "lunch" if hour < 14.5 else "snack" if hour < 17 else \
        "dinner" if hour < 21 else "snack"


def next_meal(eaten: list[str], requested: str | None, hour: float | None = None) -> str:
    """The requested meal; else the meal after the latest one eaten today; else the meal of the clock."""
    if requested:
        if requested not in MEAL_SHARES:
            raise ValueError(f"Unknown meal {requested!r}; use one of {MEAL_ORDER}")
        return requested
    main = [m for m in eaten if m in ("breakfast", "lunch", "dinner")]
    if main:
        latest = max(MEAL_ORDER.index(m) for m in main)
        return MEAL_ORDER[latest + 1] if latest + 1 < 3 else "snack"
    if hour is None:
        import datetime

        now = datetime.datetime.now()
        hour = now.hour + now.minute / 60
    return meal_by_clock(hour)


def meal_target(profile: Profile, intake: dict[str, float] | None = None, eaten_meals: list[str] | None = None,
                meal: str | None = None, hour: float | None = None) -> MealTarget:
    """The deterministic target for the next meal given what was eaten today."""
    intake = intake or {}
    eaten = [m for m in (eaten_meals or []) if m in MEAL_SHARES]
    meal = next_meal(eaten, meal, hour)
    day_kcal, how = daily_energy(profile)
    split = MACRO_SPLIT[profile.diet]
    daily = {"energy_kcal": day_kcal, "protein_g": split["protein"] * day_kcal / 4,
             "fat_g": split["fat"] * day_kcal / 9, "carb_g": split["carb"] * day_kcal / 4,
             "fiber_g": 14.0 * day_kcal / 1000}
    remaining_meals = [m for m in MEAL_ORDER if m not in eaten and m != meal] + [meal]
    nominal = MEAL_SHARES[meal]
    frac = nominal / sum(MEAL_SHARES[m] for m in remaining_meals)
    reasons = [f"daily energy {day_kcal:.0f} kcal ({how})",
               f"{profile.diet.replace('_', '-')} split: carbohydrate {split['carb']:.0%}, protein "
               f"{split['protein']:.0%}, fat {split['fat']:.0%} of energy"]
    target = {}
    for k, v in daily.items():
        left = v - intake.get(k, 0.0)
        t = min(max(left * frac, 0.5 * nominal * v), 1.5 * nominal * v)
        target[k] = t
        if intake.get(k):
            reasons.append(f"{k.split('_')[0]}: {intake[k]:.0f} of {v:.0f} eaten today; {meal} aims at {t:.0f}")
    sodium_day = SODIUM_DAY["low" if profile.low_sodium else "default"]
    if profile.low_sodium:
        reasons.append(f"sodium limit {sodium_day:.0f} mg/day (AHA, {profile.condition if profile.condition == 'hypertension' else 'low-sodium restriction'})")
    sugar_pct = 0.05 if "low_sugar" in profile.restrictions else 0.10
    sodium_left = max(sodium_day - intake.get("sodium_mg", 0.0), 0.0)
    return MealTarget(meal=meal, diet=profile.diet, energy_kcal=target["energy_kcal"], protein_g=target["protein_g"],
                      fat_g=target["fat_g"], carb_g=target["carb_g"], fiber_g=target["fiber_g"],
                      carb_pct_range=CARB_RANGE[profile.diet],
                      sodium_mg_max=_sodium_limit(sodium_left * frac, nominal, sodium_day, reasons) if intake
                      else nominal * sodium_day,
                      sugars_g_max=sugar_pct * target["energy_kcal"] / 4,
                      sat_fat_g_max=0.10 * target["energy_kcal"] / 9, daily_energy_kcal=day_kcal, reasons=reasons)


def _sodium_limit(left_share: float, nominal: float, sodium_day: float, reasons: list[str]) -> float:
    """The meal's sodium limit from what is left today, clamped to 50-150 % of the meal's nominal share: a day
    already over its sodium budget still gets a low, reachable limit, never 0 mg."""
    lo, hi = 0.5 * nominal * sodium_day, 1.5 * nominal * sodium_day
    if left_share < lo:
        reasons.append(f"sodium: today's budget is nearly spent; this meal is held to {lo:.0f} mg")
    return min(max(left_share, lo), hi)


def adjust_for_emphasis(target: MealTarget, emphasis: list[str]) -> MealTarget:
    """Requested emphasis moves the target (documented multipliers). The macros stay one plan: more protein
    comes out of the carbohydrate, a lighter meal scales every macro with its energy; the carbohydrate band then
    follows the plan's carbohydrate share (:func:`asked_target`)."""
    if "high-protein" in emphasis:
        extra = 0.5 * target.protein_g
        target.protein_g += extra
        target.carb_g = max(0.0, target.carb_g - extra)        # same energy: the added protein replaces carbs
        target.reasons.append("high-protein request: protein target × 1.5, in place of carbohydrate")
    if "low-carb" in emphasis and target.diet != "low_carb":
        # low carbohydrate as the diabetes plan reads it: under 26 % of energy (the ADA 2019 cut-off); the energy
        # taken out goes to protein and fat in that plan's 30 : 50 proportion, so the meal's energy stays
        cap = LOW_CARB_SHARE * target.energy_kcal / 4.0
        if target.carb_g > cap:
            freed = 4.0 * (target.carb_g - cap)
            target.carb_g = cap
            lc = MACRO_SPLIT["low_carb"]
            to_protein = lc["protein"] / (lc["protein"] + lc["fat"])
            target.protein_g += to_protein * freed / 4.0
            target.fat_g += (1.0 - to_protein) * freed / 9.0
        target.reasons.append(f"low-carb request: carbohydrate at most {LOW_CARB_SHARE:.0%} of energy, "
                              "the rest from protein and fat")
    if "high-fiber" in emphasis:
        target.fiber_g *= 1.5
        target.reasons.append("high-fiber request: fibre target × 1.5")
    if "low-fat" in emphasis:
        target.fat_g *= 0.6
        target.reasons.append("low-fat request: fat target × 0.6")
    if "light" in emphasis:
        _scale_energy(target, 0.75)
        target.reasons.append("light request: energy target × 0.75")
    return target


def _scale_energy(target: MealTarget, factor: float) -> None:
    """Energy and the three macros scaled together, so their shares stay those of the plan."""
    target.energy_kcal *= factor
    target.protein_g *= factor
    target.fat_g *= factor
    target.carb_g *= factor


def apply_limits(target: MealTarget, limits: dict[str, float]) -> MealTarget:
    """Stated numeric limits cap the target (and Stage 4 enforces them as hard filters)."""
    if "energy_kcal_max" in limits and target.energy_kcal > limits["energy_kcal_max"]:
        _scale_energy(target, limits["energy_kcal_max"] * 0.9 / target.energy_kcal)
        target.reasons.append(f"stated limit: under {limits['energy_kcal_max']:.0f} kcal")
    if "carb_g_max" in limits and target.carb_g > limits["carb_g_max"]:
        target.carb_g = limits["carb_g_max"] * 0.9
        target.reasons.append(f"stated limit: under {limits['carb_g_max']:.0f} g carbohydrate")
    if "sodium_mg_max" in limits:
        target.sodium_mg_max = min(target.sodium_mg_max, limits["sodium_mg_max"])
        target.reasons.append(f"stated limit: at most {limits['sodium_mg_max']:.0f} mg sodium")
    if "fat_g_max" in limits and target.fat_g > limits["fat_g_max"]:
        target.fat_g = limits["fat_g_max"] * 0.9
    if "sugar_g_max" in limits:
        target.sugars_g_max = min(target.sugars_g_max, limits["sugar_g_max"])
    if "protein_g_min" in limits and target.protein_g < limits["protein_g_min"]:
        target.protein_g = limits["protein_g_min"] * 1.1
        target.reasons.append(f"stated minimum: {limits['protein_g_min']:.0f} g protein")
    return target


def carb_share(target: MealTarget) -> float:
    """The plan's carbohydrate share of its energy."""
    return 4 * target.carb_g / target.energy_kcal if target.energy_kcal > 0 else 0.0


def asked_target(target: MealTarget, emphasis: list[str], limits: dict[str, float]) -> MealTarget:
    """The meal target moved by the ask: emphasis, then stated limits; the carbohydrate band moves by as much as
    the plan's carbohydrate share did, so a request for under 40 g of carbohydrate, a low-carb or a high-protein
    meal is not held to the diet's 45-65 % band that its own numbers leave (the band is what Stage 4's strict
    tier and the request benchmark check)."""
    before = carb_share(target)
    target = apply_limits(adjust_for_emphasis(target, emphasis), limits)
    shift = carb_share(target) - before
    if abs(shift) >= 0.01:
        lo, hi = target.carb_pct_range
        new = (max(0.0, lo + shift), max(0.0, hi + shift))
        target.carb_pct_range = (round(new[0], 3), round(new[1], 3))
        target.reasons.append(f"carbohydrate band {100 * lo:.0f}-{100 * hi:.0f} % moved with the ask to "
                              f"{100 * new[0]:.0f}-{100 * new[1]:.0f} %")
    return target


# --------------------------------------------------------------------------- optional LLM target


class TargetAnswer(BaseModel):
    """The JSON an LLM must return to set the target (validated before use)."""

    model_config = ConfigDict(extra="forbid")
    energy_kcal: float = Field(ge=100, le=2500)
    protein_g: float = Field(ge=0, le=200)
    fat_g: float = Field(ge=0, le=200)
    carb_g: float = Field(ge=0, le=400)
    reason: str = Field(max_length=300)


# The LLM may move the meal's energy within the band the deterministic split itself allows a meal (50-150 % of
# its share): a stated daily target, an obesity deficit or a light request is never undone by the model.
LLM_ENERGY_BAND = (0.5, 1.5)


def llm_meal_target(client, profile: Profile, intake: dict[str, float], eaten_meals: list[str],
                    meal: str | None = None, max_tokens: int = 160) -> MealTarget:
    """Ask the LLM for the target under :class:`TargetAnswer`'s schema; any invalid or inconsistent answer
    (outside the low-carb band, energy outside ``LLM_ENERGY_BAND`` of the reference) falls back to the
    deterministic target (the reason says so). The limits (sodium, sugars, saturated fat, the carbohydrate band)
    are always the deterministic target's."""
    base = meal_target(profile, intake, eaten_meals, meal)
    msg = [{"role": "system", "content": "You are a dietitian. Return only JSON with energy_kcal, protein_g, fat_g, "
                                         "carb_g and a one-sentence reason for the user's next meal."},
           {"role": "user", "content": json.dumps({"profile": asdict(profile), "eaten_today": intake,
                                                   "next_meal": base.meal, "reference_target": base.to_dict()})}]
    call = client.chat(msg, schema=TargetAnswer.model_json_schema(), max_tokens=max_tokens)
    try:
        if not call.ok:
            raise ValueError(call.error or "no answer")
        if not isinstance(call.text, str) or len(call.text) > 4 * max_tokens + 400:
            raise ValueError("answer longer than max_tokens allows")
        ans = TargetAnswer.model_validate_json(call.text.strip())
        if profile.diet == "low_carb" and 4 * ans.carb_g > CARB_RANGE["low_carb"][1] * ans.energy_kcal:
            raise ValueError("carbohydrate above the low-carb band")
        lo, hi = LLM_ENERGY_BAND
        if not lo * base.energy_kcal <= ans.energy_kcal <= hi * base.energy_kcal:
            raise ValueError(f"energy {ans.energy_kcal:.0f} kcal outside {lo:.0%}-{hi:.0%} of the reference "
                             f"{base.energy_kcal:.0f} kcal")
    except (ValidationError, ValueError, RecursionError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0][:120]
        base.reasons.append(f"LLM target rejected ({first}); deterministic target used")
        return base
    return MealTarget(**{**asdict(base), "energy_kcal": ans.energy_kcal, "protein_g": ans.protein_g,
                         "fat_g": ans.fat_g, "carb_g": ans.carb_g, "reasons": base.reasons + [ans.reason],
                         "source": "llm"})
