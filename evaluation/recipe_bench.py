"""Recipe-recommendation benchmark: PFoodReQ's protocol (Chen et al., WSDM 2021) replicated on our recipe corpus.

PFoodReQ's benchmark files cannot be obtained (``shared/data/pfoodreq/PROVENANCE.md``), so its generator is rebuilt
here over ``recipes.duckdb`` and the generated questions are answered by :class:`runtime.recipe_query.RecipeQA`
from the question text alone. A replica on another corpus, not a comparison with the paper's numbers.

**Generator** (:func:`generate_questions`, Dagster-free, deterministic given the build and the seed):

* tags: every ``recipe_tags`` tag (cuisines "Italy;USA" split) with at least ``min_tag_recipes`` recipes of usable
  nutrition (over 50 kcal a serving, as ``RecipeCatalog.valid``), named by ``tag_surface`` ("peanut free",
  "italy"); a tag named like a nutrient level ("low fat") is left out, the question would be ambiguous;
* per tag, ``samples_per_tag`` single-tag samples, and ``multi_samples_per_tag`` each for an AND pair (a partner
  sharing at least ``min_pair_recipes`` recipes, neither containing the other) and an OR pair. A sample draws 1–3
  ingredients (p = 0.85 / 0.10 / 0.05) from the foods used by at least ``min_ingredient_recipes`` of the primary
  tag's recipes, a persona (1–2 disliked, then 1–2 liked foods among the rest), one guideline of
  :data:`GUIDELINES` and, for the level queries, a nutrient level of :data:`runtime.recipe_query.LEVELS`;
* four query types per sample: contain, do not contain, contain + level, do not contain + level, each worded
  by one of :data:`TEMPLATES` and expanded with ", and have L1 or L2", ", and do not have D1, D2" and the
  guideline clause;
* gold = the recipes under the tag(s) meeting every condition (the raw query, all likes, no dislike, the
  guideline range), from grounded food ids; a question is kept only when its gold is non-empty and smaller than
  the raw query's answers (and, where set, at most ``max_answers``);
* two ways to name an ingredient (``surface``):

  - ``family`` (the default): a general word for a food family of the KB (:func:`family_concepts`: the name
    before the first comma, as ``runtime.catalog.family_key``, singular and plural forms merged: "onions",
    "cheese", "chicken", "mushrooms"). A recipe has the word when it uses ANY grounded food of the family, and
    does not have it when it uses none. The answerer maps the word to foods with its own retrieval
    (:class:`runtime.recipe_query.FoodSetRule`, chosen on the train and valid questions by
    :func:`choose_food_rule`), so no answerer replicates the gold rule;
  - ``phrase``: one grounded food, named by the most common (lower-cased) food phrase of the ingredient lines
    grounded to it ("garlic", "olive oil"), only where that phrase is plain words (no comma, digit or template
    word). The build grounded those lines text-only, so at α = 0 the answerer repeats the build's own matching
    and scores 1.0 by construction: this surface measures agreement with the build, not recommendation;
* 10 % of the tags are out-of-domain (all their questions go to test; a multi-tag question is out-of-domain when
  one of its tags is), the in-domain questions are split 60/20/20 into train/valid/test; seed 1234.

**Metrics** (exactly as PROVENANCE describes BAMnet's scoring): MAP@k with ``ml_metrics.apk`` semantics (divides by
min(|g|, k)), MAR@k with ``recmetrics`` semantics (divides by |g|), both on raw strings, k = 10 (also 1 and 3);
macro F1 over the full lists with SQuAD-style normalisation (lower case, articles → spaces, whitespace collapsed;
an empty prediction scores P = 1, R = 0, F1 = 0). Answers are recipe ids (titles repeat across sources).
All figures are fractions in 0–1; PFoodReQ reports percent.
"""
from __future__ import annotations

import json
import re
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy import sparse
from tqdm.auto import tqdm

from runtime.recipe_query import LEVELS, Guideline, level_ok, tag_masks

VALID_KCAL = 50.0        # recipes with usable nutrition (``RecipeCatalog.valid``: over 50 kcal a serving)
NUTRITION = ("energy_kcal", "protein_g", "carb_g", "fat_g", "sugars_g", "sat_fat_g")
# PFoodReQ's guideline directives (data_builder/src/config/data_config.py); our corpus has sugars per serving,
# so the sugar directives filter here (PFoodReQ's KG had no sugar field and never filtered by them)
GUIDELINES = [Guideline("calories", 800, 1500, unit="calories"), Guideline("calories", 100, 800, unit="calories"),
              Guideline("fat", 20, 35, percent=True, unit="%"),
              Guideline("saturated fat", 5, 20, percent=True, unit="%"),
              Guideline("saturated fat", 10, 35, percent=True, unit="%"), Guideline("carbohydrates", 5, 30, unit="g"),
              Guideline("carbohydrates", 0, 45, percent=True, unit="%"), Guideline("carbohydrates", 15, 50, unit="g"),
              Guideline("carbohydrates", 35, 65, percent=True, unit="%"),
              Guideline("carbohydrates", 10, 40, percent=True, unit="%"), Guideline("protein", 5, 30, unit="g"),
              Guideline("protein", 15, 40, unit="g"), Guideline("protein", 10, 25, percent=True, unit="%"),
              Guideline("protein", 5, 20, percent=True, unit="%"), Guideline("sugar", 5, 30, unit="g"),
              Guideline("sugar", 10, 35, unit="g")]
# paraphrase templates in PFoodReQ's pattern (the tag right before "recipes"/"dishes", the list after its verb)
TEMPLATES = {
    "contain": ["What are {tag} recipes that contain {in_list}?", "Which {tag} dishes have ingredients {in_list}?",
                "What {tag} recipes can I cook with {in_list}?", "Suggest {tag} dishes that contain {in_list}?",
                "Recommend {tag} recipes which have ingredients {in_list}?",
                "Could you suggest {tag} dishes which consist of {in_list}?",
                "What {tag} dishes can I make with {in_list}?", "Which {tag} recipes use ingredients {in_list}?"],
    "not_contain": ["What are {tag} recipes that do not contain {in_list}?",
                    "Which {tag} dishes do not have ingredients {in_list}?",
                    "What {tag} recipes can I cook without {in_list}?",
                    "Suggest {tag} dishes that don't contain {in_list}?",
                    "Recommend {tag} recipes which do not have ingredients {in_list}?",
                    "Could you suggest {tag} dishes which don't consist of {in_list}?",
                    "What {tag} dishes can I make without {in_list}?",
                    "Which {tag} recipes do not use ingredients {in_list}?"],
    "contain_level": ["What are {limit} {nutrient} {tag} recipes that contain {in_list}?",
                      "Which {limit} {nutrient} {tag} dishes have ingredients {in_list}?",
                      "What {tag} recipes can I cook with {in_list} that are {limit} {nutrient}?",
                      "Suggest {limit} {nutrient} {tag} dishes that contain {in_list}?",
                      "Recommend {tag} recipes which have ingredients {in_list} and are {limit} {nutrient}?",
                      "Could you suggest {limit} {nutrient} {tag} dishes which consist of {in_list}?",
                      "What {limit} {nutrient} {tag} dishes can I make with {in_list}?",
                      "Which {tag} recipes use ingredients {in_list} and are {limit} {nutrient}?"],
    "not_contain_level": ["What are {limit} {nutrient} {tag} recipes that do not contain {in_list}?",
                          "Which {limit} {nutrient} {tag} dishes do not have ingredients {in_list}?",
                          "What {tag} recipes can I cook without {in_list} that are {limit} {nutrient}?",
                          "Suggest {limit} {nutrient} {tag} dishes that don't contain {in_list}?",
                          "Recommend {tag} recipes which do not have ingredients {in_list} and are {limit} {nutrient}?",
                          "Could you suggest {limit} {nutrient} {tag} dishes which don't consist of {in_list}?",
                          "What {limit} {nutrient} {tag} dishes can I make without {in_list}?",
                          "Which {tag} recipes do not use ingredients {in_list} and are {limit} {nutrient}?"]}
QUERY_TYPES = tuple(TEMPLATES)
# words that would make a food phrase ambiguous inside a question
_TEMPLATE_WORDS = re.compile(r"\b(?:and|or|with|without|not|no|are|ingredients?|recipes?|dishes|desired|range|"
                             r"calories|low|medium|high|contain|have|use|consist|of)\b")
_PLAIN_PHRASE = re.compile(r"^[a-z][a-z' -]{0,38}[a-z]$")
# a phrase of preparation or state words only ("dried", "fresh") names no food
_MODIFIERS = {"dried", "dry", "fresh", "frozen", "chopped", "minced", "ground", "large", "small", "whole", "sliced",
              "diced", "canned", "raw", "cooked", "optional", "divided", "plain", "extra", "fine", "coarse", "hot",
              "cold", "warm", "softened", "melted", "grated", "shredded", "crushed", "packed", "lean", "boneless",
              "skinless", "organic", "finely", "freshly", "to", "taste", "for", "garnish", "serving"}
# family words that name a kind of product or a category rather than an ingredient a person asks for
# (``family_concepts``): "Spices, cinnamon" and "Sauce, hoisin" are spices and sauces, not "spices" and "sauce"
NOT_INGREDIENT_FAMILIES = frozenset({
    "spices", "sauce", "soup", "oil", "syrups", "leavening agents", "tomato products", "puddings", "beverages",
    "alcoholic beverage", "carbonated beverage", "soft drink", "candies", "cereal", "crackers", "cookie",
    "salad dressing", "seasoning mix", "sweeteners", "gravy", "frostings", "pastry", "stew", "greens", "water",
    "pie", "cake", "pizza", "roll", "snacks", "fast foods", "restaurant", "babyfood", "infant formula"})
MAX_FAMILY_WORDS = 3
_POSSESSIVE = re.compile(r"'s\b")
SURFACES = ("family", "phrase")
# the food-set rules :func:`choose_food_rule` compares on the train and valid questions
MARGIN_GRID = tuple(round(0.01 * i, 2) for i in range(0, 31))
THRESHOLD_GRID = tuple(round(0.50 + 0.01 * i, 2) for i in range(0, 51))
# PFoodReQ's published numbers (percent), for the report's label only: a replica on another corpus is no comparison
PAPER = {"pfoodreq_paper": {"map": 78.8, "mar": 83.0, "f1": 77.5},
         "bamnet_as_cited": {"map": 62.7, "mar": 61.8, "f1": 63.7},
         "note": "PFoodReQ's figures (percent) are on its own FoodKG benchmark: this is a replica of its protocol on "
                 "another corpus, not a comparison. The BAMnet figures are as cited and unconfirmed (PROVENANCE.md)."}


# ------------------------------------------------------------------------------------------------ corpus

@dataclass
class Corpus:
    """What the generator reads: recipe rows, per-serving nutrition, tag masks, the recipe × ingredient matrix
    and a readable name per ingredient column (``None`` where it has none). ``kind`` "phrase": a column is one
    grounded food; "family" (:func:`family_corpus`): a column is a food family, ``members`` its food ids."""

    recipe_ids: list[str]
    nut: dict[str, np.ndarray]
    tags: dict[str, np.ndarray]
    ing: sparse.csc_matrix           # recipes × columns, 1 where a grounded line uses the food (any of the family)
    food_ids: list[str]
    surface: list[str | None]
    names: list[str] | None = None   # KB name of each food column ("phrase" only)
    kind: str = "phrase"
    members: list[list[str]] | None = None

    def has(self, cols) -> np.ndarray:
        """Per recipe, how many of the food columns ``cols`` it contains."""
        n = np.zeros(self.ing.shape[0], dtype=np.int32)
        for j in dict.fromkeys(int(c) for c in cols):
            n[self.ing.indices[self.ing.indptr[j]:self.ing.indptr[j + 1]]] += 1
        return n


def readable(phrase: str | None) -> bool:
    """Whether a food phrase can name an ingredient in a question (plain words, no template word)."""
    return (bool(phrase) and bool(_PLAIN_PHRASE.match(phrase)) and not _TEMPLATE_WORDS.search(phrase)
            and not set(re.split(r"[ -]+", phrase)) <= _MODIFIERS)


def _singular(word: str) -> str:
    """The last word of a family without its plural ending ("tomatoes" → "tomato", "berries" → "berry")."""
    head, _, last = word.rpartition(" ")
    if last.endswith("ies"):
        last = last[:-3] + "y"
    elif last.endswith(("oes", "ches", "shes", "xes")):
        last = last[:-2]
    elif last.endswith("s") and not last.endswith("ss"):
        last = last[:-1]
    return f"{head} {last}".strip()


def family_word_ok(word: str, kb_names: list[str]) -> bool:
    """Whether a family can name an ingredient in a question: plain words (:func:`readable`), at most
    ``MAX_FAMILY_WORDS`` of them, no brand (an upper-case or possessive name before the comma: "PACE",
    "Campbell's") and not a product kind (:data:`NOT_INGREDIENT_FAMILIES`)."""
    from runtime.catalog import BRAND

    return (readable(word) and len(word.split()) <= MAX_FAMILY_WORDS and word not in NOT_INGREDIENT_FAMILIES
            and _singular(word) not in {_singular(w) for w in NOT_INGREDIENT_FAMILIES}
            and not any(BRAND.search(n.split(",")[0]) or _POSSESSIVE.search(n.split(",")[0]) for n in kb_names))


def family_concepts(corpus: Corpus) -> list[tuple[str | None, list[int]]]:
    """The family concepts over a phrase corpus's food columns: (word or ``None``, food columns), sorted by word.

    The family of a food is its KB name before the first comma (``runtime.catalog.family_key``); families that
    differ only by a plural ending ("egg" / "eggs") are one concept, named by the form whose foods the most
    recipes use. A concept whose word fails :func:`family_word_ok` keeps ``None``: it is never asked about."""
    from runtime.catalog import family_key

    if corpus.names is None:
        raise ValueError("the corpus has no KB food names; load it with load_corpus(recipe_db, kb_path)")
    forms: dict[str, dict[str, list[int]]] = {}
    for j, name in enumerate(corpus.names):
        fam = family_key(name)
        forms.setdefault(_singular(fam), {}).setdefault(fam, []).append(j)
    out = []
    for _, by_form in sorted(forms.items()):
        cols = sorted(j for js in by_form.values() for j in js)
        word = max(by_form, key=lambda f: (int((corpus.has(by_form[f]) > 0).sum()), f))
        ok = family_word_ok(word, [corpus.names[j] for j in cols])
        out.append((word if ok else None, cols))
    return out


def family_corpus(corpus: Corpus) -> Corpus:
    """The same recipes with one column per family concept (:func:`family_concepts`): 1 where the recipe uses
    any food of the family."""
    concepts = family_concepts(corpus)
    to_concept = np.zeros(len(corpus.food_ids), dtype=np.int64)
    for c, (_, cols) in enumerate(concepts):
        to_concept[cols] = c
    coo = corpus.ing.tocoo()
    fam = sparse.csc_matrix((np.ones(len(coo.row), np.int8), (coo.row, to_concept[coo.col])),
                            shape=(len(corpus.recipe_ids), len(concepts)))
    fam.sum_duplicates()
    fam.data[:] = 1                                  # a recipe using two foods of a family has the family once
    return Corpus(corpus.recipe_ids, corpus.nut, corpus.tags, fam,
                  [f"family:{w or corpus.food_ids[cols[0]]}" for w, cols in concepts], [w for w, _ in concepts],
                  kind="family", members=[[corpus.food_ids[j] for j in cols] for _, cols in concepts])


def load_corpus(recipe_db: Path, kb_path: Path | None = None) -> Corpus:
    """The generator's view of ``recipes.duckdb`` (recipes over ``VALID_KCAL`` a serving); with ``kb_path`` the KB
    name of every food too (needed by :func:`family_corpus`)."""
    import duckdb

    from runtime.recipe_catalog import open_recipe_db

    con = open_recipe_db(Path(recipe_db))
    rec = con.execute(f"""select recipe_id, {', '.join(f'coalesce({k}_per_serving, 0) as {k}' for k in NUTRITION)}
                          from recipe_nutrition where energy_kcal_per_serving > {VALID_KCAL}
                          order by recipe_id""").df()
    ids = rec.recipe_id.tolist()
    pos = {r: i for i, r in enumerate(ids)}
    lines = con.execute("""select distinct recipe_id, food_id from recipe_ingredient_lines
                           where grounded and food_id is not null""").df()
    names = con.execute("""select food_id, lower(trim(food)) as phrase, count(*) as n from recipe_ingredient_lines
                           where grounded and food_id is not null and food is not null
                           group by 1, 2 order by food_id, n desc, phrase""").df()
    food_ids = sorted(set(lines.food_id))
    fpos = {f: j for j, f in enumerate(food_ids)}
    first = names.drop_duplicates("food_id")
    top = dict(zip(first.food_id, first.phrase))
    surface = [top.get(f) if readable(top.get(f)) else None for f in food_ids]
    r = lines.recipe_id.map(pos)
    keep = r.notna().to_numpy()
    ing = sparse.csc_matrix((np.ones(int(keep.sum()), np.int8),
                             (r[keep].astype(int).to_numpy(), lines.food_id[keep].map(fpos).to_numpy())),
                            shape=(len(ids), len(food_ids)))
    names = None
    if kb_path is not None:
        with duckdb.connect(str(kb_path), read_only=True) as kb:
            by_id = dict(kb.execute("select food_id, name from foods").fetchall())
        names = [by_id.get(f) or f for f in food_ids]
    corpus = Corpus(ids, {k: rec[k].to_numpy(dtype=float) for k in NUTRITION}, tag_masks(con, ids), ing,
                    food_ids, surface, names=names)
    con.close()
    return corpus


# --------------------------------------------------------------------------------------------- generator

@dataclass
class GeneratorConfig:
    """How many questions, over which tags, with which seed."""

    seed: int = 1234
    min_tag_recipes: int = 100          # tags with at least this many recipes of usable nutrition
    samples_per_tag: int = 10           # kept single-tag samples per tag (each gives up to four questions)
    multi_samples_per_tag: int = 5      # kept AND samples and kept OR samples per tag
    max_attempts: int = 100             # draws per tag and variant before giving up on more samples
    min_ingredient_recipes: int = 2     # an ingredient is drawn from foods used by this many of the tag's recipes
    min_pair_recipes: int = 20          # an AND pair shares at least this many recipes
    ood_share: float = 0.10
    split: tuple[float, float, float] = (0.6, 0.2, 0.2)
    max_answers: int | None = None      # keep only questions with at most this many gold answers (None: any)


def _level_name(nutrient: str, level: str) -> str:
    return f"{level} {nutrient}"


def eligible_tags(corpus: Corpus, cfg: GeneratorConfig) -> list[str]:
    """Tags with enough recipes, minus those named like a nutrient level ("low fat")."""
    levels = {_level_name(n, lv) for n in LEVELS for lv in LEVELS[n]}
    return sorted(t for t, m in corpus.tags.items() if int(m.sum()) >= cfg.min_tag_recipes and t not in levels
                  and not re.search(r"\b(?:recipes|dishes|and|or)\b", t))


def _in_list(names: list[str]) -> str:
    return ", ".join(names)


def expand(origin: str, likes: list[str], dislikes: list[str], guideline: Guideline) -> str:
    """PFoodReQ's query expansion: ", and have L1 or L2", ", and do not have D1, D2", then the guideline."""
    q = origin.strip().rstrip("?")
    if likes:
        q += ", and have " + (", ".join(likes[:-1]) + " or " + likes[-1] if len(likes) > 1 else likes[0])
    if dislikes:
        q += ", and do not have " + ", ".join(dislikes)
    g = guideline
    if g.percent:
        q += f", and contain calories from {g.nutrient} with desired range {float(g.lower)} % to {float(g.upper)} %"
    else:
        q += f", and contain {g.nutrient} with desired range {float(g.lower)} {g.unit} to {float(g.upper)} {g.unit}"
    return q + "?"


def _word(template: str, tag: str, names: list[str], level: tuple[str, str] | None) -> str:
    text = template.format(tag=tag, in_list=_in_list(names), limit=level[1] if level else "",
                           nutrient=level[0] if level else "")
    return text.replace("ingredients", "ingredient") if len(names) == 1 else text


class _Generator:
    def __init__(self, corpus: Corpus, cfg: GeneratorConfig) -> None:
        self.c, self.cfg = corpus, cfg
        self.rng = np.random.default_rng(cfg.seed)
        self.levels = [(n, lv) for n in LEVELS for lv in LEVELS[n]]

    def pool(self, under: np.ndarray) -> np.ndarray:
        """Readable foods used by at least ``min_ingredient_recipes`` of the recipes ``under``."""
        uses = np.asarray(self.c.ing[np.flatnonzero(under)].sum(axis=0)).ravel()
        ok = (uses >= self.cfg.min_ingredient_recipes) & np.array([s is not None for s in self.c.surface])
        return np.flatnonzero(ok)

    def record(self, j: int) -> dict:
        """How a question record names ingredient column ``j``: its word and its food id, or (family) its family
        and every food id of it."""
        if self.c.members is None:
            return {"name": self.c.surface[j], "food_id": self.c.food_ids[j]}
        return {"name": self.c.surface[j], "family": self.c.surface[j], "food_ids": list(self.c.members[j])}

    def sample(self, tags: list[str], op: str, primary: np.ndarray, pool: np.ndarray) -> list[dict]:
        """One PFoodReQ sample: up to four questions sharing the ingredients, persona and guideline."""
        rng, c = self.rng, self.c
        templates = {t: TEMPLATES[t][int(rng.integers(len(TEMPLATES[t])))] for t in QUERY_TYPES}
        count = int(rng.choice([1, 2, 3], p=[0.85, 0.10, 0.05]))
        level_pos = self.levels[int(rng.integers(len(self.levels)))]
        level_neg = self.levels[int(rng.integers(len(self.levels)))]
        if count + 2 > len(pool):
            return []
        chosen = rng.choice(pool, count, replace=False)
        rest = np.setdiff1d(pool, chosen)
        dislikes = rng.choice(rest, int(rng.integers(1, 1 + min(2, len(rest)))), replace=False)
        rest = np.setdiff1d(rest, dislikes)
        likes = rng.choice(rest, int(rng.integers(1, 1 + min(2, len(rest)))), replace=False)
        guideline = GUIDELINES[int(rng.integers(len(GUIDELINES)))]
        masks = [c.tags[t] for t in tags]
        under = np.logical_or.reduce(masks) if op == "or" else np.logical_and.reduce(masks)
        has = c.has(chosen)
        origin = {"contain": under & (has == len(chosen)), "not_contain": under & (has == 0)}
        origin["contain_level"] = origin["contain"] & level_ok(c.nut, *level_pos)
        origin["not_contain_level"] = origin["not_contain"] & level_ok(c.nut, *level_neg)
        personal = (c.has(likes) == len(likes)) & (c.has(dislikes) == 0) & guideline.ok(c.nut)
        tag_text = f" {op} ".join(tags) if op != "none" else tags[0]
        name = lambda cols: [c.surface[int(j)] for j in cols]      # noqa: E731
        named = lambda cols: [self.record(int(j)) for j in cols]  # noqa: E731
        out = []
        for qt in QUERY_TYPES:
            gold = np.flatnonzero(origin[qt] & personal)
            n_origin = int(origin[qt].sum())
            if not 0 < len(gold) < n_origin or (self.cfg.max_answers and len(gold) > self.cfg.max_answers):
                continue
            level = level_pos if qt == "contain_level" else level_neg if qt == "not_contain_level" else None
            origin_text = _word(templates[qt], tag_text, name(chosen), level)
            out.append({
                "qType": "constraint", "surface": c.kind, "query_type": qt, "multi_tag_type": op, "tags": list(tags),
                "qOriginText": origin_text, "qText": expand(origin_text, name(likes), name(dislikes), guideline),
                "ingredients": named(chosen),
                "explicit_nutrition": ([{"nutrition": level[0], "level": level[1],
                                         "range": list(LEVELS[level[0]][level[1]])}] if level else []),
                "persona": {"ingredient_likes": named(likes), "ingredient_dislikes": named(dislikes)},
                "guideline": asdict(guideline), "origin_count": n_origin,
                "answers": [c.recipe_ids[i] for i in gold]})
        return out

    def samples(self, tags: list[str], op: str, wanted: int) -> list[dict]:
        primary = self.c.tags[tags[0]]
        pool = self.pool(primary)
        out, kept = [], 0
        for _ in range(self.cfg.max_attempts):
            if kept >= wanted:
                break
            qs = self.sample(tags, op, primary, pool)
            if qs:
                kept += 1
                out += qs
        return out


def generate_questions(corpus: Corpus, cfg: GeneratorConfig | None = None, progress: bool = False) -> list[dict]:
    """PFoodReQ-style questions over ``corpus`` with ``qId``, ``domainType`` and ``split`` set (module docstring)."""
    cfg = cfg or GeneratorConfig()
    gen = _Generator(corpus, cfg)
    tags = eligible_tags(corpus, cfg)
    if len(tags) < 2:
        raise ValueError(f"only {len(tags)} tags have {cfg.min_tag_recipes} recipes or more; lower min_tag_recipes")
    ood = set(gen.rng.permutation(tags)[: max(1, round(cfg.ood_share * len(tags)))].tolist())
    sizes = {t: corpus.tags[t] for t in tags}
    questions: list[dict] = []
    for t in tqdm(tags, desc="generating", disable=not progress):
        questions += gen.samples([t], "none", cfg.samples_per_tag)
        pairs = [u for u in tags if u != t and (both := int((sizes[t] & sizes[u]).sum())) >= cfg.min_pair_recipes
                 and both < min(int(sizes[t].sum()), int(sizes[u].sum()))]
        if pairs and cfg.multi_samples_per_tag:
            questions += gen.samples([t, pairs[int(gen.rng.integers(len(pairs)))]], "and", cfg.multi_samples_per_tag)
        others = [u for u in tags if u != t]
        if cfg.multi_samples_per_tag:
            questions += gen.samples([t, others[int(gen.rng.integers(len(others)))]], "or", cfg.multi_samples_per_tag)
    return assign_splits(questions, ood, cfg, gen.rng)


def assign_splits(questions: list[dict], ood: set[str], cfg: GeneratorConfig, rng: np.random.Generator) -> list[dict]:
    """Out-of-domain (any tag held out) → test; in-domain shuffled 60/20/20; ids per split after a shuffle."""
    ind = [q for q in questions if not set(q["tags"]) & ood]
    out_dom = [q for q in questions if set(q["tags"]) & ood]
    ind = [ind[i] for i in rng.permutation(len(ind))]
    n_train, n_valid = int(cfg.split[0] * len(ind)), int(cfg.split[1] * len(ind))
    parts = {"train": ind[:n_train], "valid": ind[n_train:n_train + n_valid], "test": ind[n_train + n_valid:]}
    for q in ind:
        q["domainType"] = "in-domain"
    for q in out_dom:
        q["domainType"] = "out-of-domain"
    parts["test"] = parts["test"] + out_dom
    ordered = []
    for split, qs in parts.items():
        qs = [qs[i] for i in rng.permutation(len(qs))]
        width = len(str(len(qs))) + 1
        for i, q in enumerate(qs):
            q["split"], q["qId"] = split, f"constraint-qas-{split}-{i:0{width}d}"
        ordered += qs
    for q in ordered:
        q["ood_tags"] = sorted(ood)
    return ordered


def write_questions(path: Path, questions: list[dict]) -> None:
    """The question set as JSON lines (written to a temporary name, then renamed)."""
    from runtime.artifacts import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text("".join(json.dumps(q, sort_keys=True) + "\n" for q in questions), encoding="utf-8")


def read_questions(path: Path) -> list[dict]:
    """A question file written by :func:`write_questions` (or any JSON lines with ``qText`` and ``answers``)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"Question file {path} not found: write one with `nutri-atlas bench recipes "
                                "--data-out PATH` or drop --questions to generate the set.")
    out = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    bad = [i for i, q in enumerate(out) if "qText" not in q or "answers" not in q]
    if bad:
        raise ValueError(f"{path}: lines {bad[:5]} lack 'qText' or 'answers'.")
    return out


# ------------------------------------------------------------------------------------------------ metrics

def _cumulative_precision(gold: list, pred: list, k: int) -> float:
    seen, hits, score = set(), 0, 0.0
    gold_set = set(gold)
    for i, p in enumerate(pred[:k]):
        if p in gold_set and p not in seen:
            hits += 1
            score += hits / (i + 1.0)
        seen.add(p)
    return score


def apk(gold: list, pred: list, k: int = 10) -> float:
    """``ml_metrics.apk``: the cumulative precision over the top ``k`` divided by min(|gold|, k); 0 without gold."""
    return _cumulative_precision(gold, pred, k) / min(len(gold), k) if gold else 0.0


def ark(gold: list, pred: list, k: int = 10) -> float:
    """``recmetrics._ark``: the same sum divided by |gold| (so it equals :func:`apk` when |gold| ≤ k)."""
    return _cumulative_precision(gold, pred, k) / len(gold) if gold else 0.0


def mapk(golds: list[list], preds: list[list], k: int = 10) -> float:
    return float(np.mean([apk(g, p, k) for g, p in zip(golds, preds)])) if golds else 0.0


def mark(golds: list[list], preds: list[list], k: int = 10) -> float:
    return float(np.mean([ark(g, p, k) for g, p in zip(golds, preds)])) if golds else 0.0


def normalize_answer(s: str) -> str:
    """Lower case, the articles a/an/the replaced by spaces, whitespace collapsed (BAMnet's ``calc_avg_f1``)."""
    return " ".join(re.sub(r"\b(a|an|the)\b", " ", str(s).lower()).split())


def prf1(gold: list, pred: list) -> tuple[float, float, float]:
    """Precision, recall and F1 of one question over the full lists (normalised strings); an empty prediction is
    (P = 1, R = 0, F1 = 0)."""
    g = {normalize_answer(x) for x in gold}
    p = [normalize_answer(x) for x in dict.fromkeys(pred)]
    if not p:
        return 1.0, 0.0, 0.0
    precision = sum(x in g for x in p) / len(p)
    recall = len(g & set(p)) / len(g) if g else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return precision, recall, f1


def summary(golds: list[list], preds: list[list]) -> dict[str, float]:
    """MAP@1/3/10, MAR@1/3/10 and macro P, R, F1 (fractions in 0–1) over the questions."""
    if not golds:
        return {"n": 0}
    p, r, f = np.array([prf1(g, x) for g, x in zip(golds, preds)]).T
    out = {"n": len(golds), "map": mapk(golds, preds, 10), "mar": mark(golds, preds, 10), "f1": float(f.mean()),
           "precision": float(p.mean()), "recall": float(r.mean())}
    for k in (1, 3):
        out[f"map@{k}"] = mapk(golds, preds, k)
        out[f"mar@{k}"] = mark(golds, preds, k)
    return out


# ------------------------------------------------------------------------------------------------ harness

def diagnose(q: dict, ans: dict) -> str:
    """Why an answer differs from the gold, read after answering from the question's structured fields."""
    if ans["error"]:
        return "parse_failed"
    if set(ans["recipes"]) == set(q["answers"]):
        return "exact"
    p = ans["parsed"]
    if sorted(p["tags"]) != sorted(q["tags"]) or p["tag_op"] != q["multi_tag_type"]:
        return "tag_misread"
    want = q["ingredients"] + q["persona"]["ingredient_likes"] + q["persona"]["ingredient_dislikes"]
    if "food_ids" in want[0]:
        if any(set(ans["grounded"].get(x["name"]) or []) != set(x["food_ids"]) for x in want):
            return "ingredient_food_set_differs"
    elif any(ans["grounded"].get(x["name"]) != x["food_id"] for x in want):
        return "ingredient_grounded_elsewhere"
    level = q["explicit_nutrition"][0] if q["explicit_nutrition"] else None
    if (p["negated"] != q["query_type"].startswith("not_")
            or (tuple(p["level"]) if p["level"] else None) != ((level["nutrition"], level["level"]) if level else None)
            or (p["guideline"] or {}).get("nutrient") != q["guideline"]["nutrient"]):
        return "constraint_misread"
    if set(ans["recipes"]) < set(q["answers"]):
        return "cut_by_margin"
    return "other"


def gat_metadata(layout) -> dict:
    """The GAT recipe index's manifest fields that say which GAT made it (``None`` without one)."""
    from runtime.artifacts import GAT_RECIPE_INDEX_NAME, serving_path

    path = serving_path(layout.index_dir(GAT_RECIPE_INDEX_NAME)) / "manifest.json"
    if not path.exists():
        return {"present": False}
    m = json.loads(path.read_text(encoding="utf-8"))
    keep = ("from_graph_node", "from_ingredient_mean", "training_key", "model", "rows", "dim", "checksum",
            "mlflow_run_id")
    return {"present": True, "path": str(path.parent), **{k: m.get(k) for k in keep}}


def evaluate(qa, questions: list[dict], progress: bool = True) -> dict:
    """Answer every question from its text, score it and group the scores by domain and by kind."""
    rows = []
    for q in tqdm(questions, desc="recipe questions", disable=not progress):
        ans = qa.answer(q["qText"])
        p, r, f = prf1(q["answers"], ans["recipes"])
        rows.append({"qId": q.get("qId"), "domainType": q.get("domainType", "unknown"),
                     "query_type": q.get("query_type"), "multi_tag_type": q.get("multi_tag_type"),
                     "gold": q["answers"], "pred": ans["recipes"], "error": ans["error"],
                     "diagnosis": (diagnose(q, ans) if q.get("ingredients")
                                   else "parse_failed" if ans["error"] else "n/a"),
                     "f1": f, "n_gold": len(q["answers"]), "n_pred": len(ans["recipes"])})
    groups = {"overall": rows}
    for key in ("domainType", "query_type", "multi_tag_type"):
        for v in sorted({str(x[key]) for x in rows}):
            groups[f"{key}={v}"] = [x for x in rows if str(x[key]) == v]
    table = {name: summary([x["gold"] for x in rs], [x["pred"] for x in rs]) for name, rs in groups.items()}
    parsed = [x["error"] is None for x in rows]
    breakdown: dict[str, int] = {}
    for x in rows:
        breakdown[x["diagnosis"]] = breakdown.get(x["diagnosis"], 0) + 1
    errors = [{"qId": x["qId"], "error": x["error"]} for x in rows if x["error"]][:20]
    return {"table": table, "parse_success_rate": float(np.mean(parsed)) if parsed else 0.0,
            "error_breakdown": dict(sorted(breakdown.items())), "parse_errors": errors,
            "gold_sizes": {"median": float(np.median([x["n_gold"] for x in rows])) if rows else 0.0,
                           "max": max((x["n_gold"] for x in rows), default=0),
                           "one_answer": sum(x["n_gold"] == 1 for x in rows)},
            "rows": rows}


def choose_food_rule(qa, questions: list[dict], k: int = 200) -> dict:
    """The :class:`~runtime.recipe_query.FoodSetRule` that best reproduces, on ``questions`` (the train and valid
    split: never test), which recipes have each family word.

    For every ingredient, like and dislike of those questions, the answerer's ranking of the word (Stage 1 top
    ``k``) gives a food set per rule of :data:`MARGIN_GRID` and :data:`THRESHOLD_GRID`; its score is the F1 of
    the recipes using any food of that set against the recipes using any food of the word's family (the
    question record's ``food_ids``). The rule with the best mean over the occurrences wins (ties: the first of
    the margins, then the thresholds from high to low). Returns the rule and the whole curve."""
    from runtime.recipe_query import FoodSetRule

    weight: dict[str, int] = {}
    gold_ids: dict[str, list[str]] = {}
    for q in questions:
        for x in q["ingredients"] + q["persona"]["ingredient_likes"] + q["persona"]["ingredient_dislikes"]:
            if "food_ids" not in x:
                raise ValueError(f"question {q.get('qId')} names {x['name']!r} without its family's food_ids: "
                                 "choosing a food-set rule needs family-surface train/valid questions; pass "
                                 "--food-margin or --food-threshold instead")
            weight[x["name"]] = weight.get(x["name"], 0) + 1
            gold_ids[x["name"]] = x["food_ids"]
    if not weight:
        raise ValueError("no train or valid questions to choose a food-set rule on; pass --food-margin or "
                         "--food-threshold")
    words = sorted(weight)
    ranked = qa.ranked(words, k)
    valid = qa.recipes.valid
    # F1 of every prefix of each word's ranking (both rules keep a prefix of the best-first list)
    f1_prefix = np.zeros((len(words), k))
    for w_i, w in enumerate(words):
        gold = (qa._has([qa.foods.pos[f] for f in gold_ids[w] if f in qa.foods.pos]) > 0) & valid
        n_gold = int(gold.sum())
        pred = np.zeros(len(valid), bool)
        tp = n_pred = 0
        for depth, j in enumerate(ranked[w][0]):
            rs = qa.ing.indices[qa.ing.indptr[j]:qa.ing.indptr[j + 1]]
            new = rs[~pred[rs] & valid[rs]]
            pred[new] = True
            n_pred += len(new)
            tp += int(gold[new].sum())
            f1_prefix[w_i, depth] = 2 * tp / (n_pred + n_gold) if n_pred + n_gold else 0.0
    wts = np.array([weight[w] for w in words], dtype=float)
    tried = []                                       # (kind, value, mean F1, mean foods a word)
    for kind, grid in (("margin", MARGIN_GRID), ("threshold", THRESHOLD_GRID[::-1])):
        for v in grid:
            rule = FoodSetRule(kind, v, k)
            depth = np.array([rule.count(ranked[w][1]) for w in words])
            f1 = f1_prefix[np.arange(len(words)), depth - 1]
            tried.append((kind, v, float(np.average(f1, weights=wts)), float(np.average(depth, weights=wts))))
    kind, value, f1, foods = max(tried, key=lambda t: t[2])      # max keeps the first of equal scores
    curve = {name: [[v, round(f, 4), round(n, 2)] for kd, v, f, n in tried if kd == name]
             for name in ("margin", "threshold")}
    return {"rule": FoodSetRule(kind, value, k), "recipe_set_f1": f1, "mean_foods": foods, "words": len(words),
            "occurrences": int(wts.sum()), "best_only_recipe_set_f1": tried[0][2],
            "curve": {"columns": ["value", "recipe_set_f1", "mean_foods"], **curve}}


@dataclass
class BenchConfig:
    """One run: which home, α, margin, which questions (generated or read) and how many to answer."""

    alpha: float | None = None                 # None: the runtime's default α
    margin: float | None = None                # None: runtime.recipe_query.DEFAULT_MARGIN
    split: str = "test"
    limit: int | None = None
    questions_path: str | None = None          # read these questions instead of generating
    data_out: str | None = None                # write the generated questions here (default <home>/reports/…)
    surface: str = "family"                    # "family" (general words) or "phrase" (one grounded food each)
    food_margin: float | None = None           # family surface: a fixed food-set rule instead of choosing one
    food_threshold: float | None = None
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)


BY_CONSTRUCTION = ("equals the build's own matching by construction: the build grounded the recipe lines "
                   "text-only and the question names each food by the phrase grounded to it")


def run_recipe_bench(cfg: BenchConfig, layout=None, progress: bool = True) -> tuple[dict, Path]:
    """Generate (or read) the questions, answer the chosen split from text, write ``reports/recipe_bench.json``.

    On the family surface the answerer's food-set rule is ``food_margin`` / ``food_threshold`` when given, else
    :func:`choose_food_rule` on the train and valid questions."""
    from runtime.artifacts import write_json
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout
    from runtime.recipe_query import DEFAULT_MARGIN, FoodSetRule, RecipeQA
    from runtime.stages.ground import DEFAULT_ALPHA

    if cfg.surface not in SURFACES:
        raise ValueError(f"surface must be one of {SURFACES}, got {cfg.surface!r}")
    layout = layout or HomeLayout.default()
    alpha = DEFAULT_ALPHA if cfg.alpha is None else cfg.alpha
    margin = DEFAULT_MARGIN if cfg.margin is None else cfg.margin
    t0 = time.perf_counter()
    if cfg.questions_path:
        questions, source = read_questions(Path(cfg.questions_path)), str(cfg.questions_path)
        found = {q.get("surface") for q in questions} - {None}
        if found and found != {cfg.surface}:
            raise ValueError(f"{source} holds {sorted(found)}-surface questions; pass --surface {min(found)}")
    else:
        corpus = load_corpus(layout.recipe_db, layout.kb_path if cfg.surface == "family" else None)
        if cfg.surface == "family":
            corpus = family_corpus(corpus)
        questions = generate_questions(corpus, cfg.generator, progress=progress)
        out_q = (Path(cfg.data_out) if cfg.data_out
                 else layout.reports / f"recipe_bench_questions_{cfg.surface}.jsonl")
        write_questions(out_q, questions)
        source = str(out_q)
    t_gen = time.perf_counter() - t0
    counts = {s: sum(q.get("split") == s for q in questions) for s in ("train", "valid", "test")}
    chosen = [q for q in questions if q.get("split", cfg.split) == cfg.split][: cfg.limit]
    t1 = time.perf_counter()
    assistant = Assistant(layout=layout, alpha=alpha)
    qa = RecipeQA.from_assistant(assistant, margin)
    t_load = time.perf_counter() - t1
    t_rule = time.perf_counter()
    food_rule = None
    if cfg.surface == "family":
        if cfg.food_margin is not None or cfg.food_threshold is not None:
            fixed = ("margin", cfg.food_margin) if cfg.food_margin is not None else ("threshold", cfg.food_threshold)
            qa.food_rule = FoodSetRule(*fixed)
            food_rule = {"rule": qa.food_rule.to_dict(), "chosen_on": "given (--food-margin / --food-threshold)"}
        else:
            tuning = [q for q in questions if q.get("split") in ("train", "valid")]
            picked = choose_food_rule(qa, tuning)
            qa.food_rule = picked.pop("rule")
            food_rule = {"rule": qa.food_rule.to_dict(), "chosen_on": "train+valid",
                         "questions": len(tuning), **picked}
    t_rule = time.perf_counter() - t_rule
    t2 = time.perf_counter()
    result = evaluate(qa, chosen, progress=progress)
    t_answer = time.perf_counter() - t2
    table = result.pop("table")
    rows = result.pop("rows")
    overall = table["overall"]
    note = BY_CONSTRUCTION if cfg.surface == "phrase" and alpha == 0 else None
    report = {
        **{k: overall.get(k) for k in ("map", "mar", "f1", "map@1", "map@3", "mar@1", "mar@3", "precision", "recall")},
        "scale": "fraction (0-1); PFoodReQ reports percent",
        "surface": cfg.surface, "note": note,
        "n_questions": len(chosen), "domains": {k.split("=", 1)[1]: v for k, v in table.items()
                                                if k.startswith("domainType=")},
        "by_query_type": {k.split("=", 1)[1]: v for k, v in table.items() if k.startswith("query_type=")},
        "by_multi_tag_type": {k.split("=", 1)[1]: v for k, v in table.items() if k.startswith("multi_tag_type=")},
        **result,
        "config": {"home": str(layout.root), "surface": cfg.surface, "alpha": alpha, "margin": margin,
                   "split": cfg.split, "limit": cfg.limit, "food_set_rule": food_rule,
                   "questions": source, "question_counts": counts,
                   "ood_tags": questions[0].get("ood_tags") if questions else [],
                   "generator": asdict(cfg.generator) if not cfg.questions_path else None,
                   "retrieval": assistant.foods.mode, "gat_recipe_index": gat_metadata(layout),
                   "text_model": assistant.foods.model},
        "reference": PAPER,
        "seconds": {"generate": round(t_gen, 1), "load": round(t_load, 1), "food_rule": round(t_rule, 1),
                    "answer": round(t_answer, 1), "per_question_ms": round(1000 * t_answer / max(len(chosen), 1), 1)},
        "examples": [{k: r[k] for k in ("qId", "domainType", "diagnosis", "n_gold", "n_pred", "f1")}
                     for r in rows[:10]]}
    out = layout.reports / "recipe_bench.json"
    write_json(out, report)
    return report, out


def summary_markdown(report: dict) -> str:
    """The headline table (percent, as PFoodReQ prints it) for the CLI and Dagster metadata."""
    lines = ["| rows | n | MAP@10 | MAR@10 | F1 | MAP@1 | MAP@3 |", "|---|---|---|---|---|---|---|"]
    rows = {"overall": {k: report[k] for k in ("map", "mar", "f1", "map@1", "map@3")} | {"n": report["n_questions"]},
            **report["domains"]}
    for name, m in rows.items():
        if m.get("n"):
            lines.append(f"| {name} | {m['n']} | " + " | ".join(f"{100 * m[k]:.1f}" for k in
                                                               ("map", "mar", "f1", "map@1", "map@3")) + " |")
    c = report["config"]
    g = c["gat_recipe_index"]
    if report.get("note"):
        lines[2] = lines[2].replace("| overall |", f"| overall ({report['note'].split(':')[0]}) |", 1)
    rule = (c.get("food_set_rule") or {}).get("rule")
    lines.append(f"\nsurface {c.get('surface', 'phrase')}" + (f", food set: {rule['kind']} {rule['value']} over the "
                 f"top {rule['k']} (chosen on {c['food_set_rule']['chosen_on']})" if rule else ", one food a word"))
    lines.append(f"α = {c['alpha']}, home {c['home']}, GAT {g.get('model')} (from_graph_node "
                 f"{g.get('from_graph_node')}, from_ingredient_mean {g.get('from_ingredient_mean')}, training_key "
                 f"{str(g.get('training_key'))[:12]}); parse success {100 * report['parse_success_rate']:.1f} %")
    lines.append(PAPER["note"])
    return "\n".join(lines)
