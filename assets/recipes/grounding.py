"""Grounding of ingredient lines: each food phrase to a canonical food, each amount to grams.

Grounding and grams reuse the runtime's Stage 1 code (``runtime.stages.ground.Grounder`` and
``runtime.portions.grams_for``), so recipes and meals are matched the same way.

With a :class:`assets.build_cache.GroundingCache`, a phrase is matched once per context: the knowledge base
checksum, the checksum of the food text vectors, the encoder's identity, the grounder's settings and the
digest of the runtime code it runs (:func:`grounding_context`). A rebuild matches only new phrases.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from assets.build_cache import GroundingCache, code_version, digest
from assets.progress import Log, ProgressLog
from runtime.artifacts import matrix_checksum
from runtime.kb import kb_checksum
from runtime.meal_parser import Mention
from runtime.portions import grams_for

# The most frequent ingredient phrases of the corpus whose ranked match was another food, each to the knowledge
# base's plain raw ingredient (read from the 300 most frequent phrases of the whole-graph build and checked by
# hand; what the ranking gave before is in the comment). Phrases here skip the ranking; a name the knowledge
# base of this build lacks (the paper setting) leaves its phrase to the ranking.
INGREDIENT_NAMES = {
    **dict.fromkeys(["milk", "cold milk", "warm milk", "hot milk"], "Milk, whole"),          # "Milk, human"
    **dict.fromkeys(["egg", "eggs", "large eggs", "large egg"], "Eggs, Grade A, Large, egg whole"),  # "Egg, creamed"
    "flour": "Flour, wheat, all-purpose, enriched, unbleached",                                # "Flour, barley"
    **dict.fromkeys(["kosher salt", "coarse salt", "coarse kosher salt", "sea salt", "salt and pepper",
                     "salt and ground black pepper", "salt and freshly ground black pepper",
                     "kosher salt and ground black pepper", "kosher salt and freshly ground black pepper"],
                    "Salt, table"),                                        # "Salt pork, cooked", sweet red peppers
    **dict.fromkeys(["chicken broth", "chicken stock", "low-sodium chicken broth", "reduced-sodium chicken broth"],
                    "Soup, chicken broth, ready-to-serve"),    # "Chicken, canned, no broth", a Mexican soup stock
    **dict.fromkeys(["beef broth", "beef stock"], "Soup, beef broth or bouillon canned, ready-to-serve"),
    **dict.fromkeys(["red onion", "red onions"], "Onions, raw"),                             # "Onions, green, cooked"
    **dict.fromkeys(["scallions", "scallion"], "Onions, spring or scallions (includes tops and bulb), raw"),  # veal
    **dict.fromkeys(["fresh mint", "fresh mint leaves", "mint leaves", "mint"], "Spearmint, fresh"),  # "Mint julep"
    **dict.fromkeys(["nutmeg", "freshly grated nutmeg", "grated nutmeg"], "Spices, nutmeg, ground"),  # nutmeg butter
    "cinnamon": "Spices, cinnamon, ground",                                                    # "Sugar, cinnamon"
    "cream of tartar": "Leavening agents, cream of tartar",                                    # "Tartar sauce"
    "baking powder": "Leavening agents, baking powder, double-acting, sodium aluminum sulfate",  # the low-sodium one
    "zucchini": "Squash, summer, zucchini, includes skin, raw",                                # "Zucchini, pickled"
    "potatoes": "Potatoes, flesh and skin, raw",                                               # "Stewed potatoes"
    **dict.fromkeys(["mushrooms", "fresh mushrooms"], "Mushrooms, white, raw"),                # "Fried mushrooms"
    "sweet potatoes": "Sweet potato, raw, unprepared",                                         # "Sweet potato chips"
    "chicken": "Chicken, broilers or fryers, meat and skin, raw",                              # "Chicken, back"
    "black beans": "Beans, black, mature seeds, cooked, boiled, without salt",                 # "with meat"
    "kidney beans": "Beans, kidney, all types, mature seeds, cooked, boiled, without salt",    # "with meat"
    "apples": "Apples, raw, with skin",                                                        # "Apple, baked"
    "banana": "Bananas, raw",                                                                  # "Banana, baked"
    "strawberries": "Strawberries, raw",                                                       # canned
    "shrimp": "Crustaceans, shrimp, raw (not previously frozen)",                             # "Shrimp, fried"
    "cornmeal": "Cornmeal, degermed, enriched, yellow",                                        # "Cornmeal beverage"
    "green beans": "Beans, snap, green, raw",                                                  # "Fried green beans"
    "mozzarella cheese": "Cheese, mozzarella, whole milk",                    # "Cheese substitute, mozzarella"
    "walnuts": "Nuts, walnuts, english",                                                       # honey roasted
    "almonds": "Nuts, almonds",                                                                # salted
    "pecans": "Nuts, pecans",
    "garlic": "Garlic, raw",                                                                   # "Garlic, cooked"
    "celery": "Celery, raw",                                                                   # "Celery, cooked"
    "sour cream": "Cream, sour, cultured",                                                     # "Sour cream, light"
    "tomato": "Tomatoes, red, ripe, raw, year round average",                                  # "Tomato, roma"
    "eggplant": "Eggplant, raw",                                                  # "Eggplant, cooked, as ingredient"
    "quinoa": "Quinoa, uncooked",                                                              # "Quinoa, cooked"
    "fresh ginger": "Ginger root, raw",                                                        # "Tea, ginger"
    "red pepper flakes": "Spices, pepper, red or cayenne",                    # "Red pepper, cooked, as ingredient"
    "white wine vinegar": "Vinegar, distilled",                                                # "Vinegar, red wine"
}
GROUNDING_THRESHOLD = 0.55      # re-ranked text score above which a food line counts as grounded
GROUNDING_BATCH = 4096          # phrases per ranking call: the grounder's own batch, so results do not change
SIZES = ("small", "medium", "large", "extra large", "jumbo")


def ground_lines(lines: pd.DataFrame, grounder, progress: bool = True, log: Log | None = None,
                 cache: GroundingCache | None = None) -> pd.DataFrame:
    """Ground each food line's phrase (unique phrases encoded once) and convert its amount to grams.

    ``progress`` shows a tqdm bar; ``log`` (e.g. a Dagster ``context.log.info``) gets progress lines with the
    rate and the time left: every 10 % of the phrases, every 25 % of the lines. With ``cache``, only phrases
    it lacks in this grounder's context are matched."""
    food = lines.kind == "food"
    phrases = lines.loc[food, "food"].str.lower().str.strip()
    uniq = sorted(set(phrases))
    named = ingredient_rows(grounder.catalog)
    ranked = [p for p in uniq if p not in named]
    if cache is None:
        best_r, score_r = match_unique_phrases(ranked, grounder, progress, log)
    else:
        best_r, score_r = match_cached_phrases(ranked, grounder, cache, progress, log)
    found = dict(zip(ranked, zip(best_r, score_r))) | {p: (named[p], NAMED_SCORE) for p in uniq if p in named}
    best = np.array([found[p][0] for p in uniq], dtype=np.int64)
    score = np.array([found[p][1] for p in uniq], dtype=np.float32)
    idx = phrases.map({p: i for i, p in enumerate(uniq)}).to_numpy()
    out = _attach_matches(lines, food, best[idx], score[idx], grounder.catalog)
    out["grams"], out["grams_method"] = line_grams(out, grounder.catalog, log)
    return out


NAMED_SCORE = 1.0       # the confidence of a phrase of INGREDIENT_NAMES: an exact name, above every threshold


def ingredient_rows(catalog) -> dict[str, int]:
    """Rows of :data:`INGREDIENT_NAMES` in ``catalog`` (the first food of that exact name); a name the catalog
    lacks is left out, so its phrase is ranked as any other."""
    first: dict[str, int] = {}
    for i, n in enumerate(catalog.names):
        first.setdefault(n, i)
    return {p: first[n] for p, n in INGREDIENT_NAMES.items() if n in first}


def match_unique_phrases(phrases: list[str], grounder, progress: bool = True,
                         log: Log | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Best food row and its re-ranked score for each phrase, one grounder batch at a time."""
    best = np.zeros(len(phrases), dtype=np.int64)
    score = np.zeros(len(phrases), dtype=np.float32)
    report = ProgressLog(len(phrases), "grounding phrases", log, unit="phrases")
    for start in tqdm(range(0, len(phrases), GROUNDING_BATCH), desc="grounding", disable=not progress):
        chunk = phrases[start:start + GROUNDING_BATCH]
        best[start:start + len(chunk)], score[start:start + len(chunk)] = grounder.match_phrases(
            chunk, batch=GROUNDING_BATCH)
        report.advance(len(chunk))
    return best, score


def grounding_context(grounder) -> str:
    """Digest of everything a phrase's match depends on besides the phrase itself."""
    cat = grounder.catalog
    return digest({"kb": kb_checksum(cat.layout.kb_path), "food_text": matrix_checksum(cat.text),
                   "gat": matrix_checksum(cat.gat) if cat.gat is not None else None,
                   "encoder": grounder.encoder.identity, "query_prefix": grounder.encoder.query_prefix,
                   "alpha": grounder.alpha, "kb_setting": grounder.kb_setting, "batch": GROUNDING_BATCH,
                   "code": code_version(type(grounder).__module__)})


def match_cached_phrases(phrases: list[str], grounder, cache: GroundingCache, progress: bool = True,
                         log: Log | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`match_unique_phrases` for the phrases ``cache`` lacks; the rest read from it (by food id)."""
    context = grounding_context(grounder)
    pos = {f: i for i, f in enumerate(grounder.catalog.ids)}
    known = {p: (pos[f], s) for p, (f, s) in cache.get_many(context, phrases).items() if f in pos}
    todo = [p for p in phrases if p not in known]
    if log is not None:
        log(f"grounding phrases: {len(known):,} of {len(phrases):,} from the grounding cache, {len(todo):,} to match")
    if todo:
        best, score = match_unique_phrases(todo, grounder, progress, log)
        cache.put_many(context, [(p, grounder.catalog.ids[int(b)], float(s)) for p, b, s in zip(todo, best, score)])
        known.update({p: (int(b), float(s)) for p, b, s in zip(todo, best, score)})
    best = np.array([known[p][0] for p in phrases], dtype=np.int64)
    score = np.array([known[p][1] for p in phrases], dtype=np.float32)
    return best, score


def _attach_matches(lines: pd.DataFrame, food: pd.Series, best: np.ndarray, score: np.ndarray,
                    catalog) -> pd.DataFrame:
    """The matched food (row, id, name, category), its confidence and the grounded flag on every line."""
    out = lines.copy()
    out["food_row"] = -1
    out.loc[food, "food_row"] = best
    out["confidence"] = np.nan
    out.loc[food, "confidence"] = score
    out["food_id"] = None
    out.loc[food, "food_id"] = [catalog.ids[i] for i in best]
    out["food_name"] = None
    out.loc[food, "food_name"] = [catalog.names[i] for i in best]
    out["food_category"] = None
    out.loc[food, "food_category"] = [catalog.categories[i] for i in best]
    out["grounded"] = food & (out.confidence >= GROUNDING_THRESHOLD)
    return out


def line_grams(lines: pd.DataFrame, catalog, log: Log | None = None) -> tuple[list[float], list[str]]:
    """Grams of every line and how they were obtained; a grounded line without an amount is a 0 g trace."""
    grams, methods = [], []
    report = ProgressLog(len(lines), "grams of ingredient lines", log, every=0.25, unit="lines")
    for r in lines.itertuples(index=False):
        report.advance()
        if not r.grounded:
            g = r.grams_as_written if r.kind == "food" and _present(r.grams_as_written) else np.nan
            grams.append(g)
            methods.append("mass as written (not grounded)" if not pd.isna(g) else "")
            continue
        m = _mention(r)
        if m.quantity is None and m.grams_as_written is None:
            grams.append(0.0)          # "salt to taste": no amount, counted as a trace
            methods.append("unquantified (trace, 0 g)")
            continue
        row = int(r.food_row)
        g, how = grams_for(m, catalog.portions.get(row, []), catalog.categories[row], catalog.names[row])
        grams.append(g)
        methods.append(how)
    return grams, methods


def _present(v) -> bool:
    return v is not None and not pd.isna(v)


def _mention(r) -> Mention:
    """The parsed line as the Stage 1 mention ``grams_for`` expects."""
    if _present(r.grams_as_written):
        return Mention(r.food, r.quantity, "g", "mass", grams_as_written=float(r.grams_as_written))
    if _present(r.ml_as_written):
        return Mention(r.food, float(r.ml_as_written), "ml", "volume")
    q = float(r.quantity) if _present(r.quantity) else None
    unit = r.unit if isinstance(r.unit, str) else None
    size = unit if unit in SIZES else None
    if size:
        unit = None
    kind = "count" if q is not None else "none"
    return Mention(r.food, q, unit, kind, size=size)
