"""Servings per recipe, estimated from the evidence in the recipe and calibrated on Epicurious' per-serving figures.

The corpus has no servings field and only ~1 % of recipes state them. The estimate reads what a cook would:

* **stated servings and yields**: "Serves 4", "4 servings", "Makes 24 cookies", "Makes about 3 dozen", "Yield: 2
  loaves"; a yield of volume ("Makes 2 cups") is not a count of servings but says how big the batch is;
* **portioning in the directions**: "divide among 4 bowls", "shape into 12 balls", "cut into 16 squares",
  "spoon into 6 ramekins", "fill 12 muffin cups";
* **pan sizes**: a 13x9-inch dish, an 8-inch square pan, a 9-inch pie plate, a loaf pan, a Bundt pan;
* **counted main pieces** in the ingredient lines: "4 (6-ounce) salmon fillets", "6 pork chops", "8 chicken thighs";
* **dish type** from the title ("cookies", "cake", "soup", "sauce", "cocktail" ...), and
* **total mass and energy** of the grounded lines.

A gradient-boosted regressor (scikit-learn's ``HistGradientBoostingRegressor``, squared loss) maps these
features, with the recipe's meal-type tags and macro energy shares, to the log of Epicurious' energy per serving
(on the Epicurious recipes with stated nutrition); a recipe's servings are then our total energy over that
estimate. (The first version regressed log(our total / their per serving), the servings themselves; on a 5-fold
split of the training part the per-serving target correlated better, 0.569 against 0.551, and so did leaves of
20 recipes instead of 40, at 300 boosting rounds; the held-out part was not used to choose.) Recipes are split
80 / 20 by a hash of their id (:func:`held_out`); the model is fitted on the 80 % only and every reported figure
is on the 20 % it never saw. The same model then gives every recipe its servings (clipped to 1-48); a recipe
that states its servings keeps them, and one with no usable energy keeps the
300 g-per-serving rule.
"""
from __future__ import annotations

import re
import zlib
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

GRAMS_PER_SERVING = 300.0       # fallback when a recipe has no usable energy (documented rule)
MIN_SERVINGS, MAX_SERVINGS = 1, 48
HELD_OUT_SHARE = 5              # 1 in 5 recipes, by id hash, never seen by the fit
EPI_MAX_KCAL = 5000.0           # Epicurious per-serving outliers dropped before fitting (see PROVENANCE.md)
SEED = 0

_NUM_WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8, "nine": 9,
              "ten": 10, "eleven": 11, "twelve": 12, "fifteen": 15, "sixteen": 16, "eighteen": 18, "twenty": 20,
              "twenty-four": 24, "thirty": 30, "thirty-six": 36, "forty": 40, "forty-eight": 48, "a dozen": 12,
              "a couple": 2, "a few": 3}
_WORDS_RX = "|".join(sorted(map(re.escape, _NUM_WORDS), key=len, reverse=True))
_N = r"(\d{1,3}(?:\s*(?:-|to|or)\s*\d{1,3})?|" + _WORDS_RX + r")"
SERVES = re.compile(rf"\b(?:serves|servings?\s*:|to serve|feeds)\s*(?:about\s+|approximately\s+|up to\s+)?{_N}\b"
                    rf"(?!\s*(?:-inch|inch|minutes|min|hours|degrees|cups?|tablespoons?|teaspoons?|ounces?|oz|pounds?|"
                    rf"lbs?|quarts?|pints?|liters?|grams?|/|\.\d|\s\d/\d))"
                    rf"|\b{_N}\s+(?:servings|portions|people|persons|guests)\b", re.IGNORECASE)
PIECES = (r"cookies|biscuits|bars|squares|brownies|muffins|cupcakes|scones|rolls|buns|pieces|balls|truffles|"
          r"candies|patties|burgers|sandwiches|tacos|quesadillas|burritos|enchiladas|crepes|pancakes|waffles|"
          r"fritters|dumplings|empanadas|tarts|tartlets|pies|galettes|cakes|crab cakes|skewers|kebabs|wedges|"
          r"slices|triangles|rounds|sticks|wraps|pizzas|flatbreads|calzones|popovers|madeleines|macaroons|"
          r"meringues|puffs|eclairs|blini|tamales|spring rolls|egg rolls|wontons|meatballs|popsicles|pops|"
          r"shots|drinks|cocktails|glasses|cups|ramekins|servings|portions|individual|mini|small|large|dozen")
MAKES_COUNT = re.compile(rf"\b(?:makes|yields?|yield\s*:|recipe makes|you will have|you'll have)\s*(?:about\s+|"
                         rf"approximately\s+|around\s+|at least\s+|up to\s+)?{_N}\s+(?:\(\S+\)\s+)?"
                         rf"(?:[\w-]+\s+){{0,3}}?(?P<what>{PIECES}|dozen)\b", re.IGNORECASE)
MAKES_DOZEN = re.compile(rf"\b(?:makes|yields?)\s*(?:about\s+|approximately\s+)?{_N}\s+dozen\b", re.IGNORECASE)
MAKES_VOLUME = re.compile(rf"\b(?:makes|yields?|yield\s*:)\s*(?:about\s+|approximately\s+|generous\s+|scant\s+)?"
                          r"(\d{1,3}(?:\s+\d/\d|\.\d+|/\d)?|\d/\d|one|two|three|four|a|half a)\s+"
                          r"(cups?|quarts?|pints?|gallons?|liters?|tablespoons?|teaspoons?|ounces?)\b", re.IGNORECASE)
MAKES_WHOLE = re.compile(r"\b(?:makes|yields?)\s*(?:about\s+)?(?:one|1|a|two|2)\s+(?:\(?\d+[\s-]*(?:inch|\")\)?[\s-]*)?"
                         r"(?:[\w-]+\s+){0,2}?(pie|tart|cake|loaf|loaves|bread|galette|torte|quiche|pizza|cheesecake|"
                         r"ring|round|batch)\b", re.IGNORECASE)
DIVIDE = re.compile(rf"\b(?:divide|distribute|portion|ladle|spoon|pour|scoop|transfer|arrange|place|serve|fill|"
                    rf"shape|form|roll|cut|slice|press|pipe)\b[^.]{{0,60}}?\b(?:among|between|into|in|onto|on)\s+"
                    rf"{_N}\s+(?:[\w()-]+\s+){{0,3}}?(?:plates|bowls|glasses|mugs|cups|ramekins|portions|pieces|"
                    rf"balls|patties|rounds|squares|bars|wedges|slices|servings|logs|disks|mounds|molds|jars|"
                    rf"dishes|triangles|rectangles|strips|skewers|tortillas|packets|parcels|muffin cups|cakes|"
                    rf"equal parts|parts|equal portions)\b", re.IGNORECASE)
PAN_13X9 = re.compile(r"\b(?:13\s*[x×-]\s*9|9\s*[x×-]\s*13|15\s*[x×-]\s*10|10\s*[x×-]\s*15|jelly[- ]roll pan|"
                      r"half[- ]sheet)", re.IGNORECASE)
PAN_SQUARE = re.compile(r"\b(?:8|9)\s*[x×-]\s*(?:8|9)\b|\b(?:8|9)[- ]inch square|\b11\s*[x×-]\s*7\b", re.IGNORECASE)
PAN_PIE = re.compile(r"\b(?:9|10|8)[- ]inch (?:pie|tart|deep[- ]dish|quiche)|\bpie (?:plate|pan|dish|shell|crust)\b|"
                     r"\btart pan\b", re.IGNORECASE)
PAN_LOAF = re.compile(r"\bloaf pans?\b|\b9\s*[x×-]\s*5\b|\b8\s*[x×-]\s*4\b", re.IGNORECASE)
PAN_TUBE = re.compile(r"\bbundt\b|\btube pan\b|\bspringform\b|\b(?:9|10)[- ]inch (?:round )?cake pans?\b|"
                      r"\blayer cake\b", re.IGNORECASE)
MUFFIN = re.compile(rf"\b{_N}\s+(?:standard\s+|regular\s+|mini\s+|large\s+)?(?:muffin|cupcake)\s+"
                    r"(?:cups|tins?|pans?)\b", re.IGNORECASE)
VESSELS = re.compile(rf"\b{_N}\s+(?:\([^)]*\)\s+)?(?:[\w-]+\s+){{0,2}}?(?:ramekins|custard cups|molds|glasses|"
                     rf"mugs|jars|bowls|skewers|tortillas|pita|buns|rolls)\b", re.IGNORECASE)
MAIN_PIECE = re.compile(r"\b(?:fillets?|breasts?|breast halves|thighs?|drumsticks|legs?|chops?|steaks?|cutlets?|"
                        r"shanks?|quail|hens|poussins|lobsters?|lobster tails|trout|chickens?|ducks?|duck breasts|"
                        r"sausages?|links|burgers?|patties|tortillas|pitas?|buns|rolls|potatoes|peppers|"
                        r"artichokes|eggs?)\b", re.IGNORECASE)
DISH_WORDS = ["cookie", "cookies", "biscotti", "bars", "brownies", "blondies", "truffles", "candy", "fudge", "brittle",
              "cake", "cupcakes", "cheesecake", "pie", "tart", "galette", "cobbler", "crisp", "crumble", "pudding",
              "custard", "mousse", "ice cream", "sorbet", "granita", "muffins", "scones", "bread", "loaf", "rolls",
              "biscuits", "pancakes", "waffles", "soup", "stew", "chili", "chowder", "bisque", "salad", "slaw",
              "sauce", "dressing", "vinaigrette", "salsa", "dip", "spread", "pesto", "chutney", "relish", "jam",
              "butter", "glaze", "frosting", "icing", "syrup", "marinade", "rub", "seasoning", "stock", "broth",
              "cocktail", "punch", "martini", "margarita", "smoothie", "lemonade", "tea", "coffee", "sangria",
              "roast", "turkey", "chicken", "beef", "pork", "lamb", "salmon", "shrimp", "steak", "burgers",
              "sandwich", "sandwiches", "tacos", "pizza", "pasta", "lasagna", "casserole", "risotto", "rice",
              "potatoes", "vegetables", "beans", "eggs", "frittata", "quiche", "omelet", "appetizer", "canapes",
              "crostini", "skewers", "kebabs", "wings", "meatballs", "dumplings", "stuffing", "gravy", "pickles",
              "granola", "crackers", "nuts", "popcorn", "shake", "toast", "oatmeal", "porridge", "compote"]
_DISH = [(w, re.compile(rf"\b{re.escape(w)}\b", re.IGNORECASE)) for w in DISH_WORDS]
_DISH_SINGLE = [w for w in DISH_WORDS if re.fullmatch(r"\w+", w)]        # looked up among the title's words
_DISH_MULTI = [(w, rx) for w, rx in _DISH if w not in _DISH_SINGLE]   # "ice cream": still a search
# a regex below cannot match a text that lacks all of its words: the evidence skips it (same result, less time)
_NEEDS = {"serves": ("serv", "feeds", "portions", "people", "persons", "guests"),
          "makes": ("make", "yield", "you will have", "you'll have"),
          "muffin": ("muffin", "cupcake"),
          "vessels": ("ramekins", "custard cups", "molds", "glasses", "mugs", "jars", "bowls", "skewers", "tortillas",
                      "pita", "buns", "rolls")}
MEAL_TYPES = ["appetizer", "breakfast", "brunch", "dessert", "dinner", "drink", "lunch", "side", "snack"]
FEATURES = ["log_energy", "log_grams", "energy_density", "food_lines", "grounded_share", "fat_share", "protein_share",
            "carb_share", "sugar_share", "log_sodium", "log_stated", "log_makes_count", "log_makes_volume_cups",
            "makes_whole", "log_divide", "log_muffin", "log_vessels", "pan_13x9", "pan_square", "pan_pie", "pan_loaf",
            "pan_tube", "log_main_pieces", *[f"meal_{m}" for m in MEAL_TYPES],
            *[f"dish_{w.replace(' ', '_')}" for w in DISH_WORDS]]
MIN_TRAIN = 200                 # fewer Epicurious recipes with energy than this: no model, the 300 g rule stays


def _num(s: str) -> float | None:
    """A count as written ("4", "4 to 6" -> 5, "twelve")."""
    s = s.strip().lower()
    if s in _NUM_WORDS:
        return float(_NUM_WORDS[s])
    parts = [float(p) for p in re.findall(r"\d+", s)]
    return float(np.mean(parts)) if parts else None


def _volume_cups(n: str, unit: str) -> float | None:
    n = n.strip().lower()
    words = {"one": 1.0, "two": 2.0, "three": 3.0, "four": 4.0, "a": 1.0, "half a": 0.5}
    if n in words:
        q = words[n]
    else:
        q = 0.0
        for part in n.split():
            num, _, den = part.partition("/")
            q += float(num) / float(den) if den else float(num)
    unit = unit.lower().rstrip("s")
    per_cup = {"cup": 1.0, "quart": 4.0, "pint": 2.0, "gallon": 16.0, "liter": 4.23, "tablespoon": 1 / 16,
               "teaspoon": 1 / 48, "ounce": 1 / 8}
    return q * per_cup.get(unit, 1.0)


def stated_servings(text: str) -> int | None:
    """Servings stated in the text ("Serves 4", "4 servings", "Serves six"), else None. A yield of volume
    ("Makes 2 1/4 cups") or of a component ("to serve 1 tablespoon zest") is not servings."""
    m = SERVES.search(text or "")
    if not m:
        return None
    n = _num(next(g for g in m.groups() if g))
    return int(round(n)) if n and 1 <= n <= 100 else None


def evidence(title: str, ingredients: str, directions: str) -> dict[str, float]:
    """The text evidence of one recipe as features (NaN where the recipe says nothing).

    A pattern is searched only where the text holds one of the words it needs (:data:`_NEEDS`, on the
    case-folded text), and the single-word dish words are looked up among the title's words: the features are
    those of searching every pattern everywhere, in a fraction of the time (``tests/test_servings.py``)."""
    text = f"{title}\n{ingredients}\n{directions}"
    low = text.casefold()
    has = {k: any(w in low for w in words) for k, words in _NEEDS.items()}
    out: dict[str, float] = {}
    s = stated_servings(text) if has["serves"] else None
    out["log_stated"] = np.log(s) if s else np.nan
    made: list[float] = []
    vols: list[float] = []
    if has["makes"]:
        counts = [(_num(m.group(1)), m.group("what").lower()) for m in MAKES_COUNT.finditer(text)]
        counts = [(n * (12 if w == "dozen" else 1), w) for n, w in counts if n]
        dozen = [(_num(m.group(1)) or 0) * 12 for m in MAKES_DOZEN.finditer(text)]
        made = [n for n, _ in counts] + [d for d in dozen if d]
        vols = [v for v in (_volume_cups(m.group(1), m.group(2)) for m in MAKES_VOLUME.finditer(text)) if v]
    out["log_makes_count"] = np.log(max(made)) if made else np.nan
    out["log_makes_volume_cups"] = np.log(max(vols)) if vols else np.nan
    out["makes_whole"] = float(has["makes"] and bool(MAKES_WHOLE.search(text)))
    div = [_num(m.group(1)) for m in DIVIDE.finditer(directions or "")]
    div = [d for d in div if d and 1 < d <= 100]
    out["log_divide"] = np.log(max(div)) if div else np.nan
    muf = [_num(m.group(1)) for m in MUFFIN.finditer(text)] if has["muffin"] else []
    muf = [m for m in muf if m]
    out["log_muffin"] = np.log(max(muf)) if muf else np.nan
    ves = [_num(m.group(1)) for m in VESSELS.finditer(text)] if has["vessels"] else []
    ves = [v for v in ves if v and 1 < v <= 48]
    out["log_vessels"] = np.log(max(ves)) if ves else np.nan
    for name, rx in (("pan_13x9", PAN_13X9), ("pan_square", PAN_SQUARE), ("pan_pie", PAN_PIE),
                     ("pan_loaf", PAN_LOAF), ("pan_tube", PAN_TUBE)):
        out[name] = float(bool(rx.search(text)))
    pieces = _main_pieces(ingredients)
    out["log_main_pieces"] = np.log(pieces) if pieces else np.nan
    title_words = set(re.findall(r"\w+", (title or "").casefold()))
    for w in _DISH_SINGLE:
        out[f"dish_{w}"] = float(w in title_words)
    for w, rx in _DISH_MULTI:
        out[f"dish_{w.replace(' ', '_')}"] = float(bool(rx.search(title or "")))
    return out


def _main_pieces(ingredients: str) -> float:
    """The largest count of main pieces in one ingredient line ("4 (6-ounce) salmon fillets" -> 4)."""
    best = 0.0
    for line in (ingredients or "").splitlines():
        m = re.match(r"\s*(\d{1,2})(?:\s*(?:-|to)\s*(\d{1,2}))?\s", line)
        if m and MAIN_PIECE.search(line):
            n = (int(m.group(1)) + int(m.group(2))) / 2 if m.group(2) else int(m.group(1))
            best = max(best, float(n))
    return best


def feature_table(recipes: pd.DataFrame, lines: pd.DataFrame, nutrition: pd.DataFrame,
                  tags: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row of :data:`FEATURES` per recipe (index recipe_id) from the texts, the totals of ``nutrition``
    (``*_total`` columns, total_grams, food_lines, grounded_lines) and the meal-type ``tags`` (site or model)."""
    ings = lines.raw.astype(str).groupby(lines.recipe_id, sort=False).agg("\n".join)
    t = recipes[["recipe_id", "title", "directions"]].merge(nutrition, on="recipe_id", how="left")
    rows = [evidence(ti or "", ings.get(r, ""), di or "") for r, ti, di in zip(t.recipe_id, t.title, t.directions)]
    f = pd.DataFrame(rows, index=t.recipe_id)
    e = t.energy_kcal_total.fillna(0.0).to_numpy()
    g = t.total_grams.fillna(0.0).to_numpy()
    ek = np.maximum(e, 1.0)
    f["log_energy"] = np.log1p(e)
    f["log_grams"] = np.log1p(g)
    f["energy_density"] = np.where(g > 0, e / np.maximum(g, 1.0), np.nan)
    f["food_lines"] = t.food_lines.fillna(0).to_numpy()
    f["grounded_share"] = np.where(t.food_lines > 0, t.grounded_lines / t.food_lines.clip(lower=1), 0.0)
    f["fat_share"] = 9 * t.fat_g_total.fillna(0).to_numpy() / ek
    f["protein_share"] = 4 * t.protein_g_total.fillna(0).to_numpy() / ek
    f["carb_share"] = 4 * t.carb_g_total.fillna(0).to_numpy() / ek
    f["sugar_share"] = 4 * t.sugars_g_total.fillna(0).to_numpy() / ek
    f["log_sodium"] = np.log1p(t.sodium_mg_total.fillna(0).to_numpy())
    meal = tags[tags.tag_type == "meal_type"] if tags is not None else pd.DataFrame(columns=["recipe_id", "tag"])
    for m in MEAL_TYPES:
        f[f"meal_{m}"] = f.index.isin(meal.recipe_id[meal.tag == m]).astype(float)
    return f[FEATURES]


def held_out(recipe_ids) -> np.ndarray:
    """True for the held-out recipes: 1 in :data:`HELD_OUT_SHARE` by a CRC32 of the id (stable across builds)."""
    return np.array([zlib.crc32(str(r).encode()) % HELD_OUT_SHARE == 0 for r in recipe_ids])


@dataclass
class ServingsModel:
    """The fitted regressor and how it did: ``metrics`` on the held-out part (before = the 300 g rule)."""

    model: object
    metrics: dict[str, float] = field(default_factory=dict)

    def predict(self, features: pd.DataFrame) -> np.ndarray:
        """Servings per recipe (integers in [MIN_SERVINGS, MAX_SERVINGS]): the total energy over the estimated
        energy per serving."""
        per_serving = np.exp(self.model.predict(_matrix(features)))
        s = np.expm1(features["log_energy"].to_numpy(dtype=float)) / per_serving
        return np.clip(np.round(s), MIN_SERVINGS, MAX_SERVINGS).astype(int)


def fit_servings(features: pd.DataFrame, energy_total: pd.Series, epicurious: pd.DataFrame,
                 baseline_servings: pd.Series) -> ServingsModel | None:
    """Fit on the training part of the Epicurious recipes with stated per-serving energy; report held-out error.

    ``epicurious``: recipe_id, calories (per serving). ``baseline_servings``: the previous rule's servings, for the
    "before" figures on the same held-out recipes. ``None`` when too few recipes to fit (:data:`MIN_TRAIN`)."""
    from sklearn.ensemble import HistGradientBoostingRegressor

    epi = epicurious.dropna(subset=["calories"])
    epi = epi[(epi.calories > 0) & (epi.calories <= EPI_MAX_KCAL)].drop_duplicates("recipe_id")
    epi = epi[epi.recipe_id.isin(features.index)]
    e = energy_total.reindex(epi.recipe_id).to_numpy(dtype=float)
    keep = e > 0
    epi, e = epi[keep], e[keep]
    test = held_out(epi.recipe_id)
    if (~test).sum() < MIN_TRAIN or test.sum() < 3:
        return None
    x = _matrix(features.loc[epi.recipe_id])
    y = np.log(epi.calories.to_numpy(dtype=float))          # their energy per serving
    model = HistGradientBoostingRegressor(loss="squared_error", max_iter=300, learning_rate=0.05,
                                          max_leaf_nodes=31, min_samples_leaf=20, l2_regularization=1.0,
                                          random_state=SEED)
    model.fit(x[~test], y[~test])
    fitted = ServingsModel(model)
    ids = epi.recipe_id.to_numpy()[test]
    truth = epi.calories.to_numpy(dtype=float)[test]
    stated = np.exp(features.loc[ids, "log_stated"].to_numpy(dtype=float))
    model_s = fitted.predict(features.loc[ids])
    final_s = np.where(np.isfinite(stated), np.clip(np.round(stated), MIN_SERVINGS, MAX_SERVINGS), model_s)
    before = e[test] / baseline_servings.reindex(ids).to_numpy(dtype=float)
    fitted.metrics = {"servings_train_recipes": float((~test).sum()), "servings_held_out_recipes": float(test.sum()),
                      "servings_held_out_stated": float(np.isfinite(stated).sum()),
                      **_errors("before", before, truth), **_errors("after", e[test] / final_s, truth),
                      **_errors("after_model_only", e[test] / model_s, truth),
                      **_errors("after_cap2000", (e[test] / final_s)[truth <= 2000], truth[truth <= 2000])}
    return fitted


def _matrix(features: pd.DataFrame) -> np.ndarray:
    """The model's input: absent evidence (NaN) as -1, below every log count, so a tree splits on it."""
    return np.nan_to_num(features[FEATURES].to_numpy(dtype=float), nan=-1.0)


def _errors(tag: str, ours: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """Pearson (in kcal and in log kcal), median absolute error, Spearman, and the share of the squared error
    that the worst 1 % of recipes make (Pearson in kcal is mostly theirs)."""
    ok = np.isfinite(ours) & (ours > 0)
    se = np.sort((ours[ok] - truth[ok]) ** 2)[::-1]
    return {f"servings_{tag}_pearson": float(np.corrcoef(ours[ok], truth[ok])[0, 1]),
            f"servings_{tag}_log_pearson": float(np.corrcoef(np.log(ours[ok]), np.log(truth[ok]))[0, 1]),
            f"servings_{tag}_worst_1pct_sq_err_share": float(se[:max(len(se) // 100, 1)].sum() / max(se.sum(), 1e-9)),
            f"servings_{tag}_median_abs_err_kcal": float(np.median(np.abs(ours[ok] - truth[ok]))),
            f"servings_{tag}_spearman": float(pd.Series(ours[ok]).corr(pd.Series(truth[ok]), method="spearman"))}


def estimate_servings(nutrition: pd.DataFrame, recipes: pd.DataFrame, lines: pd.DataFrame, tags: pd.DataFrame,
                      epicurious: pd.DataFrame, nutrient_keys: list[str]) -> tuple[pd.DataFrame, dict[str, float]]:
    """Servings from the evidence for every recipe, and per-serving nutrition recomputed from the totals.

    A recipe that states its servings ("Serves 4") keeps them (``stated``); the others get the model's estimate
    (``estimated (evidence model)``); a recipe without usable energy keeps the 300 g rule. Returns the new
    nutrition table and the held-out figures (``servings_before_*`` for the 300 g rule, ``servings_after_*``)."""
    out = nutrition.copy()
    feats = feature_table(recipes, lines, out, tags)
    baseline = out.set_index("recipe_id").servings
    energy = out.set_index("recipe_id").energy_kcal_total
    model = fit_servings(feats, energy, epicurious, baseline)
    metrics = {"servings_model_fitted": float(model is not None)}
    if model is None:                         # too little calibration data: the rule's servings stay
        return out, metrics | {"servings_median": float(np.median(out.servings))}
    stated = np.exp(feats.loc[out.recipe_id, "log_stated"].to_numpy(dtype=float))
    has = np.isfinite(stated)
    usable = out.energy_kcal_total.to_numpy(dtype=float) > 0
    est = np.where(usable, model.predict(feats.loc[out.recipe_id]), out.servings.to_numpy())
    out["servings"] = np.where(has, np.clip(np.round(stated), MIN_SERVINGS, MAX_SERVINGS), est).astype(int)
    out["servings_method"] = np.where(has, "stated", np.where(usable, "estimated (evidence model)",
                                                              out.servings_method.to_numpy()))
    for k in nutrient_keys:
        out[f"{k}_per_serving"] = out[f"{k}_total"] / out.servings
    return out, {**model.metrics, **metrics, "servings_stated_share": float(has.mean()),
                 "servings_median": float(np.median(out.servings))}
