"""The recipe catalog, loaded once: per-serving nutrition, meal-type and cuisine tags, allergen labels, the
recipe × food ingredient matrix and the text / GAT vectors, plus the read-only database for full records.
"""
from __future__ import annotations

import re
from pathlib import Path

import duckdb
import numpy as np
from scipy import sparse

from runtime.artifacts import GAT_RECIPE_INDEX_NAME, RECIPE_INDEX_NAME, EmbeddingIndex, serving_path
from runtime.catalog import ALLERGEN_CODE, ALLERGEN_KEYS, FISH_ALLERGENS, MEAT_NAME, FoodCatalog, contains_any
from runtime.config import RECIPE_DB, HomeLayout, MissingInputError
from runtime.filters import Constraints, hard_filter, within_limits

# recipe meal-type tags each meal may draw from ("brunch" is breakfast food: cinnamon rolls are not lunch; a side
# dish, stewed cabbage or a sweet potato casserole, is not a snack)
MEAL_TAGS = {"breakfast": ("breakfast", "brunch"), "lunch": ("lunch", "dinner"),
             "dinner": ("dinner", "lunch"), "snack": ("snack", "appetizer")}
# recipes implausible for a main meal: desserts and sweet bakes are not lunch (they stay fine for a snack)
DESSERT_TAGS = ("dessert",)
DESSERT_TITLE = re.compile(r"\b(?:cakes?|cupcakes?|cookies?|brownies?|blondies?|fudge|candy|candies|truffles?|"
                           r"frosting|icing|cinnamon rolls?|sweet rolls?|pies?|tarts?|cobbler|crisp|crumble|pudding|"
                           r"custard|mousse|ice cream|sorbet|sherbet|gelato|cheesecake|muffins?|scones?|donuts?|"
                           r"doughnuts?|danish|pastr(?:y|ies)|macaroons?|meringues?|brittle|toffee|bars?|"
                           r"frappe|milkshake|shake|smoothie|punch|cocktail|martini|margarita|liqueur|sangria)\b",
                           re.IGNORECASE)
# a loaf or rolls baked to go with a meal, not a meal ("Italian Bread I", "Angie's Perfect Dinner Rolls"); sweet
# quick breads, French toast, bread puddings, stratas and sandwiches are dishes (for a snack a loaf is fine)
BREAD_LOAF = re.compile(r"\b(?:breads?|loaf|loaves|rolls|buns|baguettes?|focaccia|sourdough|challah|brioche|ciabatta|"
                        r"boule|bagels|breadsticks|flatbreads?|naan|rye)\s*(?:[IVX]+|\d+)?\s*(?:\([^)]*\))?$", re.IGNORECASE)
BREAD_DISH = re.compile(r"\b(?:french toast|pudding|strata|sandwich(?:es)?|casserole|salad|soup|stuffing|dressing|bowls?|"
                        r"pizzas?|eggs?|cinnamon|sweet|sticky|monkey|banana|zucchini|pumpkin|apple|blueberry|cranberry|"
                        r"cherry|date|nut|carrot|chocolate|orange|lemon|raisin|fruit|honey|cheese|quick|burgers?|"
                        r"hot dogs?|sloppy|fajitas?|wraps?|kebabs?|gyros?|bruschetta|crostini|with|tuna|salmon|meat|spring|pastry|"
                        r"lobster|crab|sushi|cabbage|ham|turkey|chicken|beef|pork|sausages?|bacon|on|in|steak|lettuce|summer|pickles?|"
                        r"stuffed|antipasto|strawberry|applesauce|apricot|coconut|almond|raspberry|peach|pear|mango|"
                        r"spiced?|hot cross|maple|gingerbread|caramel|filled|blintz)\b", re.IGNORECASE)
# food made for an infant ("First Baby Food: Peas"); a cake baked with jars of baby food is a dessert
FOR_INFANTS = re.compile(r"\bbaby food\b(?!\s+cake)|\bfor (?:the )?(?:baby|babies|infants?|toddlers?)\b", re.IGNORECASE)
# food made for pets ("Heavenly Health Dog Biscuits", "Doggie Treats II"); chili dogs and puppy chow are people's
FOR_PETS = re.compile(r"(?<!hot )(?<!corn )(?<!pretzel )(?<!hound )\b(?:dog|dogs|doggie|doggy|puppy|canine|pet|cat|kitty)(?:'s)?\s+(?:biscuits?|treats?|bones?|food|"
                      r"cookies?|donuts?|birthday|cake|bites)\b|\bdogg(?:ie|y)\b|\bfor (?:dogs|your dog|pets|cats)\b",
                      re.IGNORECASE)
# an alcoholic drink is not a meal or a snack to suggest ("Tolstoi Stoli Bloody Mary" is tagged appetizer): a recipe
# tagged drink whose title or lines name a spirit, wine or beer, or a title that names a cocktail (cooking with
# wine, "coq au vin", is not a drink)
ALCOHOL = re.compile(r"\b(?:vodka|rum|tequila|gin|whiske?y|bourbon|brandy|cognac|liqueurs?|schnapps|vermouth|"
                     r"champagne|prosecco|beer|lager|stout|wines?|sake|mezcal|absinthe|kahl[uú]a|amaretto|cointreau|"
                     r"triple sec|grand marnier|bitters|curacao|cura[cç]ao|limoncello|ouzo|sambuca|port|sherry|pisco|"
                     r"cacha[cç]a|soju|grappa|aquavit|cr[eè]me de (?:menthe|cacao|cassis))\b",
                     re.IGNORECASE)
COCKTAIL_TITLE = re.compile(r"\b(?:cocktails?|martinis?|margaritas?|mojitos?|daiquiris?|sangria|bloody mary|"
                            r"cosmopolitan|mimosas?|bellinis?|manhattan|old fashioned|negroni|spritz|punch|toddy|"
                            r"highball|(?:whiske?y|pisco|amaretto|bourbon|midori) sours?|fizz|shots?|shooters?|juleps?|grog)\b",
                            re.IGNORECASE)


def is_alcoholic_drink(title: str, lines: str, drink_tag: bool) -> bool:
    """A drink (by tag, or a cocktail by its title) whose title or lines name a spirit, wine or beer."""
    return (drink_tag or bool(COCKTAIL_TITLE.search(title))) and bool(ALCOHOL.search(f"{title} | {lines}"))


# recipes that are a component, not something served as a meal or snack (sauces, dressings, rubs, stocks …)
NOT_A_DISH = re.compile(r"\b(?:sauce|dressing|vinaigrette|marinade|rub|glaze|gravy|stock|broth|seasoning|spice mix|"
                        r"spice blend|syrup|frosting|icing|salsa|relish|chutney|jam|jelly|compound butter|pesto|aioli|"
                        r"mayonnaise|croutons|bread crumbs|simple syrup|brine|pickling|extract|dough|pie crust|"
                        r"pastry crust|sprinkles|whipped cream|coulis|compote|puree|purée|paste|condiment)\b",
                        re.IGNORECASE)
FAMILY_SHARE = 0.8       # a food inherits this share of its family's recipe popularity
PRIOR_SMOOTHING = 5.0    # pseudo-recipes pulling a food's meal shares toward the corpus-wide shares
PER_SERVING = ("energy_kcal", "protein_g", "fat_g", "carb_g", "sodium_mg", "sugars_g", "fiber_g")


def open_recipe_db(path: Path | None = None) -> duckdb.DuckDBPyConnection:
    """A read-only connection to ``recipes.duckdb``; names what to materialize when it is absent."""
    path = Path(path) if path else HomeLayout.default().recipe_db
    if not path.exists():
        raise MissingInputError(f"Recipe database {path} not found: materialize it with `make run` "
                                "(or `dagster asset materialize -m pipelines.definitions --select recipe_knowledge`).")
    return duckdb.connect(str(path), read_only=True)


def show_recipe(con: duckdb.DuckDBPyConnection, recipe_id: str) -> dict:
    """Everything known about one recipe; ``KeyError`` naming the id when absent (thread-safe: each call uses
    its own cursor on the shared read-only connection)."""
    con = con.cursor()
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



def family_popularity(family: np.ndarray, popularity: np.ndarray) -> np.ndarray:
    """A food's popularity, or ``FAMILY_SHARE`` of its family's best: recipes name "chicken breast", which
    grounds to the raw entry, so the cooked chicken a person is served would otherwise count as unused."""
    best = np.zeros(int(family.max()) + 1 if len(family) else 0)
    np.maximum.at(best, family, popularity)
    return np.maximum(popularity, FAMILY_SHARE * best[family])

class RecipeCatalog:
    """Recipes as row-aligned arrays over the recipe database (row ``i`` is ``ids[i]``)."""

    def __init__(self, layout: HomeLayout, foods: FoodCatalog) -> None:
        self.con = open_recipe_db(layout.recipe_db)
        con = self.con.cursor()
        rec = con.execute(f"""select r.recipe_id, r.title, n.servings,
                                     {', '.join(f'n.{k}_per_serving' for k in PER_SERVING)}
                              from recipes r join recipe_nutrition n using (recipe_id) order by r.recipe_id""").df()
        tags = con.execute("select recipe_id, tag_type, tag from recipe_tags").df()
        have = {r[0] for r in con.execute("select column_name from information_schema.columns "
                                          "where table_name = 'recipe_allergens'").fetchall()}
        # an allergen the database predates (labelled by an older build) reads as uncertain until rebuilt
        alg = con.execute(f"select recipe_id, {', '.join(a for a in ALLERGEN_KEYS if a in have)} from recipe_allergens").df()
        lines = con.execute("""select distinct recipe_id, food_id from recipe_ingredient_lines
                               where grounded and food_id is not null""").df()
        names = con.execute("""select recipe_id, string_agg(coalesce(food_name, food, raw), ' | ') as text,
                                      string_agg(raw, ' | ') as raw_text
                               from recipe_ingredient_lines where kind not in ('heading') group by 1""").df()
        self.ids = rec.recipe_id.tolist()
        self.pos = {r: i for i, r in enumerate(self.ids)}
        self.titles = rec.title.fillna("").tolist()
        self.servings = rec.servings.fillna(1).to_numpy()
        self.nut = {k: rec[f"{k}_per_serving"].fillna(0).to_numpy(dtype=float) for k in PER_SERVING}
        self._read_tags(tags)
        self._read_allergens(alg)
        self._read_ingredients(lines, foods)
        text_map = dict(zip(names.recipe_id, names.text))
        self.ingredient_text = [f"{t} | {text_map.get(r, '')}" for r, t in zip(self.ids, self.titles)]
        # meat named in the title or a printed line, whatever it was grounded to ("1 can cream of chicken soup"
        # grounded to the mushroom soup is still not vegetarian; "vegetarian bacon" counts too: the safe side);
        # fish, shellfish and molluscs by the recipe's allergen labels, which read every line
        raw = dict(zip(names.recipe_id, names.raw_text.fillna("")))
        self.meat |= np.array([bool(MEAT_NAME.search(f"{t} | {raw.get(r, '')}")) for r, t in zip(self.ids, self.titles)])
        self.fish |= contains_any(self.allergen, FISH_ALLERGENS)
        # not vegan: any animal food grounded, meat or fish, or a milk or egg label ("Mayonnaise, regular": egg)
        self.animal |= self.meat | self.fish | contains_any(self.allergen, ("milk", "egg"))
        self.text = self._aligned(layout, RECIPE_INDEX_NAME, required=True)
        self.gat = self._aligned(layout, GAT_RECIPE_INDEX_NAME, required=False)
        self.valid = self.nut["energy_kcal"] > 50
        self.dessert = np.array([bool(DESSERT_TITLE.search(t)) for t in self.titles])
        self.bread_loaf = np.array([bool(BREAD_LOAF.search(t)) and not BREAD_DISH.search(t) for t in self.titles])
        self.not_a_dish = np.array([bool(NOT_A_DISH.search(t) or FOR_INFANTS.search(t) or FOR_PETS.search(t))
                                    for t in self.titles])
        for tag in DESSERT_TAGS:
            self.dessert |= self.meal_tag.get(tag, np.zeros(len(self.ids), bool))
        drink = self.meal_tag.get("drink", np.zeros(len(self.ids), bool))
        self.alcoholic_drink = np.array([is_alcoholic_drink(t, raw.get(r, ""), bool(d))
                                         for d, t, r in zip(drink, self.titles, self.ids)])
        self.not_a_dish |= self.alcoholic_drink

    def _read_tags(self, tags) -> None:
        n = len(self.ids)
        self.meal = {m: np.zeros(n, bool) for m in MEAL_TAGS}
        self.meal_tag: dict[str, np.ndarray] = {}            # every meal_type tag as its own mask
        self.diet = {d: np.zeros(n, bool) for d in ("vegetarian", "vegan", "pescatarian")}
        self.cuisine: dict[int, set[str]] = {}
        for (i, tt, tag) in zip(tags.recipe_id.map(self.pos), tags.tag_type, tags.tag):
            if np.isnan(i):
                continue
            if tt == "meal_type":
                self.meal_tag.setdefault(tag, np.zeros(n, bool))[int(i)] = True
                for m, allowed in MEAL_TAGS.items():
                    if tag in allowed:
                        self.meal[m][int(i)] = True
            elif tt == "diet" and tag in self.diet:
                self.diet[tag][int(i)] = True
            elif tt == "cuisine":
                self.cuisine.setdefault(int(i), set()).update(t.strip().lower() for t in tag.split(";"))

    def _read_allergens(self, alg) -> None:
        self.allergen = np.ones((len(self.ids), len(ALLERGEN_KEYS)), dtype=np.int8)   # unlabelled = uncertain
        apos = alg.recipe_id.map(self.pos)
        keep = apos.notna().to_numpy()
        cols = [j for j, a in enumerate(ALLERGEN_KEYS) if a in alg.columns]
        vals = alg[[ALLERGEN_KEYS[j] for j in cols]].to_numpy()[keep]
        rows = apos[keep].astype(int).to_numpy()
        self.allergen[np.ix_(rows, cols)] = np.vectorize(ALLERGEN_CODE.get)(vals).astype(np.int8)

    def _read_ingredients(self, lines, foods: FoodCatalog) -> None:
        lpos = lines.recipe_id.map(self.pos)
        fpos = lines.food_id.map(foods.pos)
        ok = lpos.notna() & fpos.notna()
        self.ing = sparse.csr_matrix((np.ones(int(ok.sum()), np.float32),
                                      (lpos[ok].astype(int), fpos[ok].astype(int))), shape=(len(self.ids), len(foods.ids)))
        self.n_ing = np.asarray(self.ing.sum(axis=1)).ravel()
        self.meat = np.asarray(self.ing[:, np.flatnonzero(foods.meat)].sum(axis=1)).ravel() > 0
        self.fish = np.asarray(self.ing[:, np.flatnonzero(foods.fish)].sum(axis=1)).ravel() > 0
        self.animal = np.asarray(self.ing[:, np.flatnonzero(foods.animal)].sum(axis=1)).ravel() > 0
        self._food_priors(foods.family)

    def _food_priors(self, family: np.ndarray) -> None:
        """What the corpus says about each food: ``food_popularity`` (log recipes using it, 0..1),
        ``food_meal_popularity[meal]`` (log recipes of that meal using it, 0..1), both at least ``FAMILY_SHARE`` of
        the food's family's best (:func:`family_popularity`), and ``food_meal_lift[meal]`` (how much more often than
        average its recipes carry that meal's tags)."""
        uses = np.asarray(self.ing.sum(axis=0)).ravel()
        self.food_popularity = family_popularity(family, np.log1p(uses) / np.log1p(max(float(uses.max()), 1.0)))
        tagged = np.zeros(len(self.ids), bool)
        for m in MEAL_TAGS:
            tagged |= self.meal[m]
        n_tagged = np.asarray(self.ing[np.flatnonzero(tagged)].sum(axis=0)).ravel()
        self.food_meal_lift, self.food_meal_popularity = {}, {}
        for m in MEAL_TAGS:
            base = max(self.meal[m].sum() / max(tagged.sum(), 1), 1e-3)
            n_meal = np.asarray(self.ing[np.flatnonzero(self.meal[m])].sum(axis=0)).ravel()
            self.food_meal_popularity[m] = family_popularity(
                family, np.log1p(n_meal) / np.log1p(max(float(n_meal.max()), 1.0)))
            share = (n_meal + PRIOR_SMOOTHING * base) / (n_tagged + PRIOR_SMOOTHING)
            self.food_meal_lift[m] = np.log(share / base)

    def _aligned(self, layout: HomeLayout, name: str, required: bool) -> np.ndarray | None:
        folder = serving_path(layout.index_dir(name))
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

    # ------------------------------------------------------------------ filters and records

    def allowed(self, cons: Constraints, sodium_mg_max: float, sugars_g_max: float) -> np.ndarray:
        """Recipes with usable nutrition that pass the hard filter (per-serving sodium and sugar limits) and the
        stated numeric limits."""
        return self.valid & within_limits(self.nut, cons.limits) & hard_filter(
            self.allergen, self.meat, self.fish, self.animal, self.nut["sodium_mg"], self.nut["sugars_g"], cons,
            sodium_mg_max, sugars_g_max)

    def ingredients(self, i: int, foods: FoodCatalog) -> list[dict]:
        """The grounded ingredient foods of recipe row ``i``."""
        return [{"food_id": foods.ids[j], "name": foods.names[j]} for j in self.ing[i].indices]

    def show(self, recipe_id: str) -> dict:
        return show_recipe(self.con, recipe_id)
