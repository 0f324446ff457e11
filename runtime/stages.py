"""Stages 2–4 over catalogs loaded once: nutrition → food, food → similar food, foods → recipes.

Every ranking goes through :func:`runtime.retrieval.hybrid_scores`; the stage-specific terms are added on top:

* **Stage 2** ranks a SQL-filtered pool of meal-appropriate foods for a :class:`~runtime.targets.MealTarget`.
  The text query is a prose description of the target; the graph query is the magnitude-weighted blend of the
  nutrient nodes' GAT embeddings. Score = hybrid + γ·macro_match (γ = 0.5) + β·(p − 0.5) from the preference
  memory.
* **Stage 3** ranks substitutes of a seed by direct lookup of the seed's own vectors, over the available foods
  when the home's inventory is known, else over all foods, seed excluded.
* **Stage 4** pools the recommended foods' vectors into a mean query, narrows recipes by meal-type tag,
  hybrid-ranks, re-scores with ingredient overlap, pantry, macro-share and energy-fit terms, and applies the five-tier cascade.

Hard constraints (allergies, including *uncertain* allergen labels, and stated restrictions) are applied
before any ranking and are never part of the cascade.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import duckdb
import numpy as np
from scipy import sparse

from runtime.allergens import ALLERGENS, food_allergen_status
from runtime.artifacts import GAT_NODE_INDEX_NAME, GAT_RECIPE_INDEX_NAME, RECIPE_INDEX_NAME, EmbeddingIndex
from runtime.config import HomeLayout, MissingInputError
from runtime.grounding import Grounder
from runtime.recipes import RECIPE_DB
from runtime.retrieval import hybrid_scores, top_k
from runtime.targets import MealTarget

ALLERGEN_KEYS = list(ALLERGENS)
GAMMA = 0.5          # Stage 2 macro-match weight (the paper's γ)
BETA = 0.2           # preference weight on p − 0.5
# Stage 4 re-scoring weights
W_OVERLAP, W_PANTRY, W_MISSING, W_MACRO, W_ENERGY = 0.30, 0.15, 0.10, 0.20, 0.20

# Stage 2's SQL filter: categories that are not a meal component on their own, and raw/dry states.
NOT_MEAL_CATEGORY = (r"baby|formula|spices|fats and oils|butter|margarine|sugar substitutes|water|liquor|beer|wine|"
                     r"coffee|tea$|soft drinks|not included|human milk|powders|jams|sugars|mustard|condiments|"
                     r"dressings|mayonnaise|dips, gravies|sport and energy|diet |nutritional beverages|alaska native|"
                     r"cream and cream substitutes|leavening")
NOT_MEAL_NAME = (r"\b(?:raw|dry|dried|uncooked|unprepared|powder|flour|mix|concentrate|dehydrated|frozen|"
                 r"infant|supplement|imitation|with added|fortified|industrial|commercial)\b")
RAW_OK = r"(fruit|vegetable|nut|seed)"   # raw is fine for fruit, vegetables, nuts
SNACK_CATEGORY = r"fruit|nut|seed|snack|yogurt|cheese|dairy|cereal bars|nutrition bars|vegetables|popcorn|crackers"
MEAT_CATEGORY = re.compile(r"beef|pork|poultry|chicken|turkey|lamb|veal|game|sausage|luncheon|meat|bacon|frankfurter|"
                           r"ham|liver|organ", re.IGNORECASE)
FISH_CATEGORY = re.compile(r"fish|shellfish|seafood", re.IGNORECASE)
ANIMAL_NAME = re.compile(r"\b(?:milk|cheese|egg|eggs|yogurt|butter|cream|honey|whey|gelatin)\b", re.IGNORECASE)
MEAL_TAGS = {"breakfast": ("breakfast", "brunch"), "lunch": ("lunch", "dinner", "brunch"),
             "dinner": ("dinner", "lunch"), "snack": ("snack", "appetizer", "side")}
# liked cuisines (what users say) -> recipe cuisine tags (CulinaryDB regions); a soft Stage 4 preference
CUISINES = {"mexican": "mexico", "indian": "indian subcontinent", "chinese": "china", "italian": "italy",
            "french": "france", "greek": "greece", "thai": "thailand", "japanese": "japan", "korean": "korea",
            "spanish": "spain", "middle eastern": "middle east", "caribbean": "caribbean", "american": "usa",
            "british": "british isles", "african": "africa"}
W_CUISINE = 0.15
TIERS = ["strict", "drop_macros", "loosen_overlap", "drop_overlap", "drop_dislikes"]


@dataclass
class Constraints:
    """Hard filters (never relaxed) and soft preferences for one request."""

    allergies: set[str] = field(default_factory=set)       # canonical allergen keys
    restrictions: set[str] = field(default_factory=set)    # vegetarian, vegan, pescatarian, low_sodium, low_sugar
    dislikes: set[str] = field(default_factory=set)
    likes: set[str] = field(default_factory=set)
    preference: dict[str, float] = field(default_factory=dict)   # food_id -> p


def _words_rx(words: set[str]) -> re.Pattern | None:
    return re.compile(r"\b(?:" + "|".join(re.escape(w) for w in sorted(words)) + r")s?\b", re.IGNORECASE) if words else None


def macro_match(p: np.ndarray, f: np.ndarray, c: np.ndarray, target: tuple[float, float, float]) -> np.ndarray:
    """1 − ½·L1 distance between each item's protein/fat/carb energy shares and the target's (0..1)."""
    e = 4 * p + 9 * f + 4 * c
    safe = np.where(e > 0, e, 1.0)
    shares = np.stack([4 * p / safe, 9 * f / safe, 4 * c / safe], axis=1)
    d = np.abs(shares - np.asarray(target)[None, :]).sum(axis=1)
    return np.where(e > 0, 1.0 - 0.5 * d, 0.0)


class FoodCatalog:
    """Foods with text and GAT vectors, nutrients, allergen status and the meal-appropriate pools."""

    def __init__(self, grounder: Grounder) -> None:
        self.g = grounder
        self.ids = grounder.ids
        self.pos = {f: i for i, f in enumerate(self.ids)}
        self.text = grounder.index.vectors
        self.gat = grounder.gat
        self.cats = np.array(grounder.categories, dtype=object)
        self.names = grounder.names
        self.col = {k: j for j, k in enumerate(grounder.nutrient_keys)}
        self.per100 = grounder.per100
        status = [food_allergen_status(n, c) for n, c in zip(self.names, grounder.categories)]
        # 0 free, 1 uncertain, 2 contains
        code = {"free": 0, "uncertain": 1, "contains": 2}
        self.allergen = np.array([[code[s[a]] for a in ALLERGEN_KEYS] for s in status], dtype=np.int8)
        self.meat = np.array([bool(MEAT_CATEGORY.search(c or "")) for c in self.cats])
        self.fish = np.array([bool(FISH_CATEGORY.search(c or "")) for c in self.cats])
        self.animal = self.meat | self.fish | np.array([bool(ANIMAL_NAME.search(n)) or "dairy" in (c or "").lower()
                                                         for n, c in zip(self.names, self.cats)])
        fam = [n.split(",")[0].strip().lower() for n in self.names]
        fam_ids = {f: i for i, f in enumerate(sorted(set(fam)))}
        self.family = np.array([fam_ids[f] for f in fam], dtype=np.int64)   # "Yogurt, plain, …" -> "yogurt"
        cat_ids = {c: i for i, c in enumerate(sorted(set(self.cats.tolist())))}
        self.category_code = np.array([cat_ids[c] for c in self.cats], dtype=np.int64)
        self.meal_ok, self.snack_ok = self._pools(grounder.layout)
        self.nutrient_vectors = self._nutrient_vectors(grounder.layout)

    def _pools(self, layout: HomeLayout) -> tuple[np.ndarray, np.ndarray]:
        """The SQL filter for meal-appropriate foods (and the snack subset)."""
        with duckdb.connect(str(layout.kb_path), read_only=True) as con:
            ok = set(r[0] for r in con.execute(f"""
                select f.food_id from foods f join food_nutrients e on e.food_id = f.food_id and e.nutrient_id = 1008
                where e.amount >= 15
                  and not regexp_matches(lower(coalesce(f.category, '')), '{NOT_MEAL_CATEGORY}')
                  and (not regexp_matches(lower(f.name), '{NOT_MEAL_NAME}')
                       or (regexp_matches(lower(f.name), '\\braw\\b')
                           and regexp_matches(lower(coalesce(f.category, '')), '{RAW_OK}')
                           and not regexp_matches(lower(f.name), '\\b(?:dry|dried|flour|powder|mix)\\b')))
            """).fetchall())
            snack = set(r[0] for r in con.execute(
                f"select food_id from foods where regexp_matches(lower(coalesce(category, '')), '{SNACK_CATEGORY}')").fetchall())
        meal = self.mask(ok)
        return meal, meal & self.mask(snack)

    def _nutrient_vectors(self, layout: HomeLayout) -> dict[str, np.ndarray]:
        from runtime.grounding import NUTRIENTS

        folder = layout.index_dir(GAT_NODE_INDEX_NAME)
        if not (folder / "manifest.json").exists():
            return {}
        idx = EmbeddingIndex.load(folder)
        pos = {i: j for j, i in enumerate(idx.ids)}
        return {k: idx.vectors[pos[f"nutrient:{nid}"]] for k, nid in NUTRIENTS.items() if f"nutrient:{nid}" in pos}

    # ------------------------------------------------------------------ hard filters

    def allowed(self, cons: Constraints) -> np.ndarray:
        """Foods that pass every hard filter: allergen status must be *free* for each user allergen."""
        ok = np.ones(len(self.ids), dtype=bool)
        for a in cons.allergies:
            ok &= self.allergen[:, ALLERGEN_KEYS.index(a)] == 0
        if cons.restrictions & {"vegetarian", "vegan", "pescatarian"}:
            ok &= ~self.meat
            if "vegetarian" in cons.restrictions or "vegan" in cons.restrictions:
                ok &= ~self.fish
            if "vegan" in cons.restrictions:
                ok &= ~self.animal
        if "low_sodium" in cons.restrictions:
            ok &= self.per100[:, self.col["sodium_mg"]] <= 400      # FDA "low sodium" is 140 mg/serving
        if "low_sugar" in cons.restrictions:
            ok &= self.per100[:, self.col["sugars_g"]] <= 10
        return ok

    def not_disliked(self, cons: Constraints) -> np.ndarray:
        rx = _words_rx(cons.dislikes)
        return np.ones(len(self.ids), bool) if rx is None else np.array([not rx.search(n) for n in self.names])

    # ------------------------------------------------------------------ Stage 2

    def target_queries(self, target: MealTarget, encoder, emphasis: list[str]) -> tuple[np.ndarray, np.ndarray | None, str]:
        """The target encoded twice: prose for the text side, nutrient-node blend for the graph side."""
        # amounts rounded (kcal to 50, grams to 5): the text side needs magnitudes, not digits, and rounded
        # prose repeats across requests, so the encoder's query cache serves it
        r5 = lambda v: 5 * round(v / 5)  # noqa: E731
        parts = [f"{target.meal} food", *emphasis, f"about {50 * round(target.energy_kcal / 50)} kcal",
                 f"{r5(target.protein_g)} g protein", f"{r5(target.carb_g)} g carbohydrate",
                 f"{r5(target.fiber_g)} g fiber"]
        if target.diet == "low_carb":
            parts.append("low carbohydrate")
        prose = ", ".join(parts)
        q_text = encoder.encode([prose], query=True)[0]
        if not self.nutrient_vectors or self.gat is None:
            return q_text, None, prose
        ref = {"energy_kcal": 2000.0, "protein_g": 50.0, "fat_g": 78.0, "carb_g": 275.0, "fiber_g": 28.0}  # FDA DVs
        w = {k: getattr(target, k) / ref[k] for k in ref if k in self.nutrient_vectors}
        blend = sum(w[k] * self.nutrient_vectors[k] for k in w)
        return q_text, blend / max(np.linalg.norm(blend), 1e-9), prose

    def recommend(self, target: MealTarget, encoder, cons: Constraints, k: int = 5, emphasis: list[str] = (),
                  available: set[str] | None = None, alpha: float = 0.5) -> list[dict]:
        """Stage 2: top-k foods for the target (one per food family, so the list is not five kinds of chicken)."""
        base = (self.snack_ok if target.meal == "snack" else self.meal_ok) & self.allowed(cons) & self.not_disliked(cons)
        if available:
            avail = self.mask(available)
            if (base & avail).any():
                base = base & avail
        pool = np.flatnonzero(base)
        if len(pool) == 0:
            return []
        q_text, q_gat, _ = self.target_queries(target, encoder, list(emphasis))
        s = hybrid_scores(q_text, self.text, q_gat, self.gat if q_gat is not None else None, alpha, pool=pool)
        c = self.col
        mm = macro_match(self.per100[pool, c["protein_g"]], self.per100[pool, c["fat_g"]],
                         self.per100[pool, c["carb_g"]], target.macro_fractions())
        pref_all = np.full(len(self.ids), 0.5)
        for f, p in cons.preference.items():
            if f in self.pos:
                pref_all[self.pos[f]] = p
        pref = pref_all[pool]
        like_rx = _words_rx(cons.likes)
        like = np.array([0.05 if like_rx.search(self.names[i]) else 0.0 for i in pool]) if like_rx else 0.0
        total = s + GAMMA * mm + BETA * (pref - 0.5) + like
        out, families = [], set()
        for j in np.argsort(-total):
            i = int(pool[j])
            if self.family[i] in families:
                continue
            families.add(self.family[i])
            out.append(self.food_dict(i) | {"score": round(float(total[j]), 4), "hybrid": round(float(s[j]), 4),
                                            "macro_match": round(float(mm[j]), 4), "preference": round(float(pref[j]), 3)})
            if len(out) == k:
                break
        return out

    def mask(self, food_ids: set[str]) -> np.ndarray:
        """Boolean row mask of ``food_ids`` (unknown ids ignored)."""
        m = np.zeros(len(self.ids), dtype=bool)
        m[[self.pos[f] for f in food_ids if f in self.pos]] = True
        return m

    def food_dict(self, i: int) -> dict:
        return {"food_id": self.ids[i], "name": self.names[i], "category": self.cats[i],
                "per_100g": {k: round(float(v), 2) for k, v in zip(self.col, self.per100[i])},
                "source_ids": self.g.source_ids[i]}

    # ------------------------------------------------------------------ Stage 3

    def substitutes(self, food_id: str, cons: Constraints, k: int = 5, available: set[str] | None = None,
                    alpha: float = 0.5) -> tuple[list[dict], str]:
        """Stage 3: foods most like ``food_id`` (seed excluded) over the available pool, else all foods."""
        if food_id not in self.pos:
            raise KeyError(f"Unknown food id {food_id!r}")
        seed = self.pos[food_id]
        ok = self.allowed(cons) & self.not_disliked(cons)
        ok[seed] = False
        scope = "all_foods"
        if available:
            avail = self.mask(available) & ok
            if avail.any():
                ok, scope = avail, "available_foods"
        pool = np.flatnonzero(ok)
        if len(pool) == 0:
            return [], scope
        q_gat = self.gat[seed] if self.gat is not None else None
        s = hybrid_scores(self.text[seed], self.text, q_gat, self.gat, alpha, pool=pool)
        best = top_k(s, k)
        return [self.food_dict(int(pool[j])) | {"score": round(float(s[j]), 4)} for j in best], scope


class RecipeCatalog:
    """Recipes with per-serving nutrition, meal-type tags, allergen labels, ingredient matrix and vectors."""

    def __init__(self, layout: HomeLayout, foods: FoodCatalog) -> None:
        path = layout.root / RECIPE_DB
        if not path.exists():
            raise MissingInputError(f"Recipe database {path} not found: materialize it with `make run`.")
        with duckdb.connect(str(path), read_only=True) as con:
            rec = con.execute("""select r.recipe_id, r.title, n.servings, n.energy_kcal_per_serving, n.protein_g_per_serving,
                                        n.fat_g_per_serving, n.carb_g_per_serving, n.sodium_mg_per_serving,
                                        n.sugars_g_per_serving, n.fiber_g_per_serving
                                 from recipes r join recipe_nutrition n using (recipe_id) order by r.recipe_id""").df()
            tags = con.execute("select recipe_id, tag_type, tag from recipe_tags").df()
            alg = con.execute(f"select recipe_id, {', '.join(ALLERGEN_KEYS)} from recipe_allergens").df()
            lines = con.execute("""select distinct recipe_id, food_id from recipe_ingredient_lines
                                   where grounded and food_id is not null""").df()
            names = con.execute("""select recipe_id, string_agg(coalesce(food_name, food, raw), ' | ') as text
                                   from recipe_ingredient_lines where kind not in ('heading') group by 1""").df()
        self.ids = rec.recipe_id.tolist()
        self.pos = {r: i for i, r in enumerate(self.ids)}
        self.titles = rec.title.fillna("").tolist()
        self.servings = rec.servings.fillna(1).to_numpy()
        self.nut = {k: rec[f"{k}_per_serving"].fillna(0).to_numpy(dtype=float) for k in
                    ("energy_kcal", "protein_g", "fat_g", "carb_g", "sodium_mg", "sugars_g", "fiber_g")}
        n = len(self.ids)
        self.meal = {m: np.zeros(n, bool) for m in MEAL_TAGS}
        self.diet = {d: np.zeros(n, bool) for d in ("vegetarian", "vegan", "pescatarian")}
        self.cuisine: dict[int, set[str]] = {}
        tpos = tags.recipe_id.map(self.pos)
        for (i, tt, tag) in zip(tpos, tags.tag_type, tags.tag):
            if np.isnan(i):
                continue
            if tt == "meal_type":
                for m, allowed in MEAL_TAGS.items():
                    if tag in allowed:
                        self.meal[m][int(i)] = True
            elif tt == "diet" and tag in self.diet:
                self.diet[tag][int(i)] = True
            elif tt == "cuisine":
                self.cuisine.setdefault(int(i), set()).update(t.strip().lower() for t in tag.split(";"))
        code = {"free": 0, "uncertain": 1, "contains": 2}
        self.allergen = np.ones((n, len(ALLERGEN_KEYS)), dtype=np.int8)   # unlabelled = uncertain
        apos = alg.recipe_id.map(self.pos)
        keep = apos.notna().to_numpy()
        vals = alg[ALLERGEN_KEYS].to_numpy()[keep]
        self.allergen[apos[keep].astype(int).to_numpy()] = np.vectorize(code.get)(vals).astype(np.int8)
        lpos = lines.recipe_id.map(self.pos)
        fpos = lines.food_id.map(foods.pos)
        ok = lpos.notna() & fpos.notna()
        self.ing = sparse.csr_matrix((np.ones(int(ok.sum()), np.float32),
                                      (lpos[ok].astype(int), fpos[ok].astype(int))), shape=(n, len(foods.ids)))
        self.n_ing = np.asarray(self.ing.sum(axis=1)).ravel()
        self.meat = np.asarray(self.ing[:, np.flatnonzero(foods.meat)].sum(axis=1)).ravel() > 0
        self.fish = np.asarray(self.ing[:, np.flatnonzero(foods.fish)].sum(axis=1)).ravel() > 0
        self.animal = np.asarray(self.ing[:, np.flatnonzero(foods.animal)].sum(axis=1)).ravel() > 0
        text_map = dict(zip(names.recipe_id, names.text))
        self.ingredient_text = [f"{t} | {text_map.get(r, '')}" for r, t in zip(self.ids, self.titles)]
        self.text = self._aligned(layout, RECIPE_INDEX_NAME, required=True)
        self.gat = self._aligned(layout, GAT_RECIPE_INDEX_NAME, required=False)
        self.valid = self.nut["energy_kcal"] > 50

    def _aligned(self, layout: HomeLayout, name: str, required: bool) -> np.ndarray | None:
        folder = layout.index_dir(name)
        if not (folder / "manifest.json").exists():
            if required:
                raise MissingInputError(f"{folder} is missing: materialize `{name}` with `make run`.")
            return None
        idx = EmbeddingIndex.load(folder)
        if idx.ids == self.ids:
            return idx.vectors               # already row-aligned: no copy
        out = np.zeros((len(self.ids), idx.vectors.shape[1]), dtype=np.float32)
        ipos = {r: j for j, r in enumerate(idx.ids)}
        rows = [(i, ipos[r]) for i, r in enumerate(self.ids) if r in ipos]
        if required and len(rows) < len(self.ids):
            raise MissingInputError(f"{folder} is stale: {len(self.ids) - len(rows)} recipes have no vector; "
                                    f"rematerialize `{name}` (or `make run`).")
        # GAT recipe vectors are absent only for recipes without a grounded ingredient: they score 0 there
        a = np.array(rows, dtype=np.int64)
        out[a[:, 0]] = idx.vectors[a[:, 1]]
        return out

    def allowed(self, cons: Constraints, target: MealTarget) -> np.ndarray:
        """Hard filters: every user allergen must be labelled *free* (uncertain is excluded) and every stated
        restriction holds."""
        ok = self.valid.copy()
        for a in cons.allergies:
            ok &= self.allergen[:, ALLERGEN_KEYS.index(a)] == 0
        r = cons.restrictions
        if "vegan" in r:
            ok &= ~self.animal
        if "vegetarian" in r:
            ok &= ~(self.meat | self.fish)
        if "pescatarian" in r:
            ok &= ~self.meat
        if "low_sodium" in r:
            ok &= self.nut["sodium_mg"] <= target.sodium_mg_max
        if "low_sugar" in r:
            ok &= self.nut["sugars_g"] <= target.sugars_g_max
        return ok

    def macro_ok(self, target: MealTarget) -> np.ndarray:
        e = self.nut["energy_kcal"]
        carb_pct = np.where(e > 0, 4 * self.nut["carb_g"] / np.maximum(e, 1e-9), 0)
        lo, hi = target.carb_pct_range
        return ((e >= 0.5 * target.energy_kcal) & (e <= 1.5 * target.energy_kcal) & (carb_pct >= lo) &
                (carb_pct <= hi) & (self.nut["sodium_mg"] <= target.sodium_mg_max))

    def compose(self, foods: FoodCatalog, food_rows: list[int], target: MealTarget, cons: Constraints,
                available: set[str] | None = None, k: int = 3, alpha: float = 0.5) -> dict:
        """Stage 4 with the five-tier relaxation cascade; returns recipes, the tier and what was relaxed."""
        hard = self.allowed(cons, target)
        meal = self.meal[target.meal]
        if not (hard & meal).any():
            meal = np.ones_like(meal)            # no tagged recipe passes the hard filters: any meal type
        base = hard & meal
        if not base.any():
            return {"recipes": [], "tier": None, "relaxed": [], "reason": "no recipe satisfies the hard constraints"}
        rows = np.array(food_rows, dtype=np.int64)
        q_text = foods.text[rows].mean(axis=0)
        q_text /= max(np.linalg.norm(q_text), 1e-9)
        q_gat = None
        if self.gat is not None and foods.gat is not None:
            q_gat = foods.gat[rows].mean(axis=0)
            q_gat /= max(np.linalg.norm(q_gat), 1e-9)
        pool = np.flatnonzero(base)
        s = hybrid_scores(q_text, self.text, q_gat, self.gat, alpha, pool=pool)
        # overlap counts ingredients of the same food family as a recommended food ("yogurt", "chicken");
        # the loosened overlap accepts any ingredient of a recommended food's category
        rec_mask = np.isin(foods.family, foods.family[rows]).astype(np.float32)
        ing = self.ing[pool]
        overlap = ing @ rec_mask
        same_cat = np.isin(foods.category_code, foods.category_code[rows]).astype(np.float32)
        loose_overlap = ing @ same_cat
        n_ing = np.maximum(self.n_ing[pool], 1)
        pantry = np.zeros(len(pool))
        missing = np.zeros(len(pool))
        if available:
            amask = foods.mask(available).astype(np.float32)
            have = ing @ amask
            pantry = have / n_ing
            missing = (self.n_ing[pool] - have) / n_ing
        mm = macro_match(self.nut["protein_g"][pool], self.nut["fat_g"][pool], self.nut["carb_g"][pool],
                         target.macro_fractions())
        liked = {CUISINES[x] for x in cons.likes if x in CUISINES}
        cuisine = np.array([W_CUISINE if liked & self.cuisine.get(int(i), set()) else 0.0 for i in pool]) if liked \
            else np.zeros(len(pool))
        energy_fit = np.clip(1.0 - np.abs(self.nut["energy_kcal"][pool] / max(target.energy_kcal, 1.0) - 1.0), 0.0, 1.0)
        score = (s + W_OVERLAP * overlap / max(len(rows), 1) + W_PANTRY * pantry - W_MISSING * missing + W_MACRO * mm
                 + W_ENERGY * energy_fit + cuisine)
        dislike_rx = _words_rx(cons.dislikes)
        no_dislike = np.array([not dislike_rx.search(self.ingredient_text[i]) for i in pool]) if dislike_rx \
            else np.ones(len(pool), bool)
        macro = self.macro_ok(target)[pool]
        tiers = [("strict", macro & (overlap > 0) & no_dislike, []),
                 ("drop_macros", (overlap > 0) & no_dislike, ["macros"]),
                 ("loosen_overlap", (loose_overlap > 0) & no_dislike, ["macros", "overlap loosened to food category"]),
                 ("drop_overlap", no_dislike, ["macros", "overlap"]),
                 ("drop_dislikes", np.ones(len(pool), bool), ["macros", "overlap", "dislikes"])]
        # the first tier that yields k recipes; when none does, the first tier with the most candidates (the
        # last tier holds every hard-compliant recipe, so the answer is empty only when none exists)
        counts = [int(m.sum()) for _, m, _ in tiers]
        pick = next((i for i, c in enumerate(counts) if c >= k), counts.index(max(counts)))
        name, mask, relaxed = tiers[pick]
        if counts[pick]:
            cand = np.flatnonzero(mask)
            best = cand[np.argsort(-score[cand])[:k]]
            return {"recipes": [self.recipe_dict(int(pool[j]), float(score[j]), float(s[j]), int(overlap[j]),
                                                 float(pantry[j]), bool(macro[j])) for j in best],
                    "tier": name, "tier_index": pick + 1, "relaxed": relaxed, "candidates": counts[pick],
                    "tier_counts": dict(zip(TIERS, counts))}
        raise AssertionError("the last tier admits every hard-compliant recipe")

    def recipe_dict(self, i: int, score: float, hybrid: float, overlap: int, pantry: float, macro_ok: bool) -> dict:
        return {"recipe_id": self.ids[i], "title": self.titles[i], "servings": int(self.servings[i]),
                "per_serving": {k: round(float(v[i]), 1) for k, v in self.nut.items()},
                "allergens": {a: ["free", "uncertain", "contains"][int(self.allergen[i, j])]
                              for j, a in enumerate(ALLERGEN_KEYS)},
                "score": round(score, 4), "hybrid": round(hybrid, 4), "overlap": overlap,
                "pantry_share": round(pantry, 3), "meets_macros": macro_ok}
