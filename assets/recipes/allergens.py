"""Allergen labels per recipe (``contains`` / ``free`` / ``uncertain``) from more than one signal per line.

Each ingredient line is read three ways, and a recipe is ``free`` of an allergen only when every line is:

1. **the raw line**, every line of the recipe (headings, garnish, "for serving" and non-food lines included, and
   every alternative after "or"), against the lexicon of ``runtime.allergens`` (grown from the FDA and FARE
   label-reading lists) and its map of prepared foods ("spinach soufflé": egg, milk);
2. **the grounded food's own status** (``runtime.allergens.food_allergen_status``): its name and its USDA or
   FNDDS category ("Finfish and Shellfish Products", "Cereal Grains and Pasta", "Legumes and Legume Products",
   "Dairy and Egg Products", "Fish", "Processed soy products" ...), prepared and branded foods ``uncertain``;
3. **agreement between the two**: every content word of the raw line that the grounded food's name does not
   explain must be a word the knowledge base knows to be free of the allergen (it occurs in foods that are, by
   (2), mostly free of it) or a curated allergen-free food word. "4 grouper fillets" grounded to "Vegetarian
   fillets" leaves "grouper", a word of fish foods: the line is not ``free`` of fish whatever the grounding says.
   A word the knowledge base has never seen is not evidence of absence.

The label is ``contains`` when any signal finds the allergen, ``uncertain`` when any signal cannot vouch for its
absence (an ungrounded or unparsed line, a prepared food, an unexplained word), ``free`` only when all agree.
A wrong grounding can add ``contains`` or ``uncertain`` but can never make a line ``free``.
"""
from __future__ import annotations

import re
import unicodedata
from collections import Counter
from typing import Iterable

import pandas as pd

from runtime.allergens import ALLERGENS, composite_allergens, food_allergen_status, is_prepared, line_allergens

STATUS_RANK = {"free": 0, "uncertain": 1, "contains": 2}
NEUTRAL_SHARE = 0.8         # a word vouches for an allergen's absence unless 80 % of the KB foods it names carry it
# Non-food lines that name foods after a prefix ("Garnish: toasted pine nuts", "Accompaniment: rice")
SERVING_PREFIX = re.compile(r"^\s*(?:garnish(?:es)?|accompaniments?|to serve|for serving|serve with|serving "
                            r"suggestions?|topping|optional garnish)\s*[:\-–]\s*", re.IGNORECASE)
# Non-food lines that still carry an allergen a label must not ignore (cooking sprays: soy lecithin; butter flavor)
NON_FOOD_UNCERTAIN = [(re.compile(r"cooking spray|nonstick spray|baking spray", re.IGNORECASE), {"soybeans"}),
                      (re.compile(r"baking spray|spray with flour", re.IGNORECASE), {"wheat", "gluten"})]

# Words that carry no food: units, amounts, preparation, equipment, grammar, where-to-buy notes. None of them
# may name an allergen (``tests/test_allergen_labels.py`` checks this against both lexicons).
STOP_WORDS = frozenset("""
a an the and or of for with without to in into on onto from at by as about plus more less than if each per such
very some any few several many couple inch inche cm mm x one two three four five six seven eight nine ten eleven
twelve half halves third quarter dozen total extra additional reserved reserve remaining leftover optional
divided needed desired preferred preferably recommended available found see note notes below above recipe recipes
follow following page brand brands store bought storebought homemade purchased prepared ready good quality best
your you our its it is are be will can may must should also then but not until when while use used using make
made makes making about approximately approx generous scant heaping level rounded packed firmly lightly loosely
well plus taste tasting garnish garnishing garnishes decoration decorating decorative serving serve servings
accompaniment accompaniments topping dusting sprinkling brushing drizzling greasing coating dredging frying rolling
cup teaspoon tablespoon tsp tbsp tbs tbl pinch dash drop sprig bunch quart pint gallon liter litre milliliter ml
ounce oz pound lb gram kg fluid fl qt pt envelope packet package pkg can jar bottle box bag carton container tub
tube sheet stick strip slice piece chunk cube wedge round ring length lengths head stalk ear clove leaf handful
jigger shot splash part parts portion portions size sized
chopped minced diced sliced divided melted softened beaten peeled grated shredded crushed drained rinsed thawed
cubed halved quartered trimmed cut finely thinly thickly coarsely roughly sifted toasted deveined seeded cored
julienned mashed squeezed juiced zested torn warmed cooled chilled separated cooked uncooked pitted stemmed
crumbled lengthwise crosswise diagonally diagonal horizontally vertically widthwise into room temperature
scrubbed washed cleaned dried patted picked shelled skinned skinless boneless bone cracked broken smashed
pounded flattened butterflied tied untied wrapped unwrapped defrosted frozen thawing refrigerated chilled cold
hot warm lukewarm boiling simmering steaming fresh freshly day old stale ripe ripened unripe firm soft hard
undrained reserving discarded discard remove removed trimmings intact attached loose tight tightly snipped
shaved shaving pureed blended whisked stirred shaken strained sieved rubbed brushed coated mixed combined
matchstick matchsticks julienne dice cubes pieces bits thick thin wide long short small medium large big jumbo
mini tiny baby whole halved
equipment special thermometer skewer skewers toothpick toothpicks twine string foil parchment paper plastic wrap
towel towels cheesecloth rack pan pans sheet skillet pot saucepan dish baking bowl mold molds ramekin ramekins
springform tin tins liner liners glove gloves knife peeler grater mandoline processor blender mixer
electric stand attachment paddle whisk spatula sieve strainer colander mortar pestle grinder microplane rasp
cutter cutters bag bags tip tips nozzle piping brush brushes ladle tongs lid cover heavy bottomed heatproof
flameproof ovenproof nonstick non stick deep shallow wooden metal glass glasses disposable cardboard basket plank
chips chip soaked
stem stems floret florets pure bite slivered mild pale unflavored superfine husked diameter strong spun
crystallized thai called left spicy tie bow through leafed spanish eyed sometime sometimes wear shucked tough
pickling belgian rubber twist scoop stone ground flaky dutch unseasoned segment segments real like pith color
excess crunchy core cores leaving live sectioned necessary log bonnet unthawed overnight slab slender clean
grained wax outer segmented according fire roasted membrane membranes sliver slivers joint loave thread threads
meaty stripped nbsp thoroughly shaped amount wiped premium dissolved percent direction directions butcher grind
cultivated crisply mexico lady favorite surface wheel amber out stiffly grill grilled infused little scraped
mill tidbit tidbits info labeled their concentrated tentacle tentacles kitchen curly fruity shape com backbone
before pony squeeze virgin seashell style type kind variety varieties assorted including other such colored
fashioned old
multicolored heirloom organic natural plain regular original classic traditional coarse coarsely cook cooking
minute minutes converted debearded ribbon ribbons inner away pit pits scored snapped usually unfiltered unpopped
market markets supermarket supermarkets grocery groceries specialty foods stores store shop shops online
mail order sources source asian latin italian mexican indian middle eastern natural health section aisle
international import imported kosher markets
""".split())

# Food words the knowledge base lacks that name no major allergen (varieties, chiles, herbs); curated from the
# most frequent unknown words of the corpus. Words that carry an allergen belong in ``runtime.allergens`` instead.
SAFE_FOOD_WORDS = frozenset("""
arborio carnaroli basmati jasmine calrose cremini crimini porcini chanterelle chanterelles morel morels shiitake
enoki maitake portobello portabella portobellos yukon fingerling russet kabocha delicata acorn habanero
serrano jalapeno jalapenos chipotle chipotles ancho guajillo arbol pasilla poblano anaheim fresno aleppo
pimenton espelette piment gochugaru sichuan szechuan kaffir makrut galangal lemongrass asafoetida achiote annatto
sumac harissa garam masala ras hanout herbes provence fines pancetta guanciale prosciutto coppa bresaola
lardons lardon mirin sake marsala calvados armagnac cognac grappa kirsch
framboise cassis pernod campari angostura bitters vermouth tequila mezcal vodka rum gin bourbon whiskey whisky
scotch brandy port sherry madeira limoncello cointreau triple sec chambord grand marnier nori kombu wakame
hijiki dulse heirloom beefsteak roma plum cherry grape san marzano marzano vine hothouse persian kirby english
cubanelle shishito padron mesclun frisee mache lacinato tuscan dinosaur broccolini rapini romanesco escarole
radicchio endive treviso castelvetrano kalamata nicoise picholine manzanilla cornichon cornichons caperberries
pepperoncini peppadew meyer key calamansi yuzu kumquat blood cara navel valencia satsuma clementine honeycrisp
granny smith gala fuji braeburn mcintosh bosc anjou bartlett comice bing rainier medjool deglet calimyrna
mission black turtle cannellini borlotti flageolet haricot vert verts gigante nopales tomatillo tomatillos jicama
chayote plantain yuca taro malanga jerusalem sunchoke sunchokes celeriac kohlrabi rutabaga salsify daikon
lotus burdock gobo fiddlehead fiddleheads ramps scapes scape verjus demerara turbinado muscovado piloncillo
panela jaggery agave sorghum treacle golden blackstrap unsulfured maldon fleur sel gray grey himalayan
pink smoked applewood mesquite hickory cherrywood juniper allspice cardamom fenugreek nigella ajwain amchur
epazote culantro shiso perilla lovage chervil sorrel savory marjoram tarragon verbena lavender chamomile hibiscus
rooibos matcha sencha genmaicha darjeeling assam earl oolong espresso kahlua zest dijon peppercorn
peppercorns coloring confectioner confectioners jelly frond fronds vidalia gingerroot husk husks rabe kiwi kiwis
citron maui dal dhal clover chick xanthan schnapps pekoe madras bella seltzer
""".split())

_WORD = re.compile(r"[a-z]+")


def _fold(text: str) -> str:
    return unicodedata.normalize("NFKD", str(text or "")).encode("ascii", "ignore").decode().lower()


def _stem(w: str) -> str:
    if len(w) > 4 and w.endswith("ies"):
        return w[:-3] + "y"
    if len(w) > 4 and w.endswith(("ches", "shes", "sses", "xes", "oes")):
        return w[:-2]
    if len(w) > 3 and w.endswith("s") and not w.endswith(("ss", "us")):
        return w[:-1]
    return w


def words(text: str) -> set[str]:
    """Content words of a text (folded, singular), without stop words and one- or two-letter tokens."""
    return {_stem(w) for w in _WORD.findall(_fold(text)) if len(w) > 2} - _STOP


_STOP = frozenset(_stem(w) for w in STOP_WORDS)
_SAFE = frozenset(_stem(w) for w in SAFE_FOOD_WORDS)


def neutral_vocabulary(names: Iterable[str], categories: Iterable[str]) -> dict[str, frozenset[str]]:
    """Per allergen, the words of knowledge-base food names that are evidence of its absence: words that name at
    least one single (not prepared) food free of it and whose single foods, by
    :func:`runtime.allergens.food_allergen_status`, carry it less than ``NEUTRAL_SHARE`` of the time. Prepared
    foods say nothing about a word ("PREGO ... Garlic Italian Sauce" is no evidence about garlic), so a word only
    they use vouches for nothing."""
    free: dict[str, Counter[str]] = {a: Counter() for a in ALLERGENS}
    contains: dict[str, Counter[str]] = {a: Counter() for a in ALLERGENS}
    for name, cat in zip(names, categories):
        if is_prepared(name, name, cat or ""):
            continue
        ws = words(name)
        for a, s in food_allergen_status(name, cat or "").items():
            if s == "free":
                free[a].update(ws)
            elif s == "contains":
                contains[a].update(ws)
    return {a: frozenset(w for w, n in free[a].items() if contains[a][w] / (n + contains[a][w]) < NEUTRAL_SHARE)
            | _SAFE for a in ALLERGENS}


class LineLabeller:
    """Labels one line at a time; caches food statuses and repeated lines (the corpus repeats "1 teaspoon salt")."""

    def __init__(self, vocabulary: dict[str, frozenset[str]]) -> None:
        self.vocab = vocabulary
        self._food: dict[tuple[str, str], dict[str, str]] = {}
        self._cache: dict[tuple, dict[str, str]] = {}
        self._words: dict[str, set[str]] = {}

    def food_status(self, name: str, category: str) -> dict[str, str]:
        key = (name, category)
        if key not in self._food:
            self._food[key] = food_allergen_status(name, category)
        return self._food[key]

    def label(self, raw: str, kind: str, grounded: bool, food_name: str, food_category: str) -> dict[str, str]:
        """Per allergen ``contains`` / ``uncertain`` / ``free`` for one line."""
        key = (raw, kind, grounded, food_name, food_category)
        if key not in self._cache:
            self._cache[key] = self._label(raw or "", kind, grounded, food_name or "", food_category or "")
        return self._cache[key]

    def _label(self, raw: str, kind: str, grounded: bool, name: str, category: str) -> dict[str, str]:
        contains = line_allergens(raw) | composite_allergens(raw)          # signal 1: every line's raw text
        uncertain: set[str] = set()
        if kind == "heading":
            pass                                                          # "For the peanut sauce:" counts above
        elif kind == "non_food":
            m = SERVING_PREFIX.match(raw)
            if m:                                                         # a food after all, never grounded
                uncertain |= self._unexplained(raw[m.end():], set())
                uncertain |= set(ALLERGENS) if is_prepared(raw, "", "") else set()
            for rx, allergens in NON_FOOD_UNCERTAIN:
                if rx.search(raw):
                    uncertain |= allergens
        elif kind != "food" or not grounded:
            uncertain = set(ALLERGENS)                                    # unparsed or ungrounded: cannot vouch
        else:
            status = self.food_status(name, category)                     # signal 2: the grounded food itself
            contains |= {a for a, s in status.items() if s == "contains"}
            uncertain |= {a for a, s in status.items() if s == "uncertain"}
            if is_prepared(raw, name, category):
                uncertain = set(ALLERGENS)
            uncertain |= self._unexplained(raw, words(name))              # signal 3: do the two agree?
        return {a: "contains" if a in contains else "uncertain" if a in uncertain else "free" for a in ALLERGENS}

    def _named(self, w: str) -> set[str]:
        """The allergens a word names by the lexicon ("mascarpone": milk). Such a word is a known food: it vouches
        for the absence of the others, its own being ``contains`` through signal 1."""
        if w not in self._words:
            self._words[w] = line_allergens(w) | composite_allergens(w)
        return self._words[w]

    def _unexplained(self, text: str, explained: set[str]) -> set[str]:
        """Allergens for which some word of ``text`` is neither explained by the food's name nor known free."""
        out: set[str] = set()
        left = [w for w in words(text) - explained if not self._named(w)]
        if left:                      # words inside a lexicon match ("creme fraiche") are accounted for by signal 1
            left = [w for w in left if w not in _matched_words(text)]
        for w in left:
            out |= {a for a in ALLERGENS if w not in self.vocab[a]}
            if len(out) == len(ALLERGENS):
                break
        return out


# In a title or the directions, what names an absence or is a verb, a tool or a size, not an ingredient
NOT_IN_TEXT = re.compile(r"\b[\w'-]+[- ]free\b|\b(?:no|without|non)[- ](?:dairy|eggs?|nuts?|gluten|wheat|soy)\b|"
                         r"\beggless\b|\broll(?:ed|ing|s)?\b(?= (?:out|up|into|in|the|it|each|dough|to|until|them|"
                         r"balls?|over|around|a|an|back|gently|lightly|tightly|log|cylinder|on|onto|with|mixture|and|"
                         r"firmly|loosely|between|thin|flat|evenly))|\brolling\b|\bcrumbs?\b(?! (?:crust|topping))|"
                         r"\bcrumbly\b|"
                         r"\bsize of (?:a |an )?\w+\b|\b\w+[- ]size[d]?\b(?! of)|\bfish (?:out|it out|them out)\b|"
                         r"\bcake tester\b|\b(?:cookie|baking) sheets?\b|\bpie (?:plate|dish|pan)s?\b|"
                         r"\bcream(?:ed|ing)? (?:together|until|the)\b", re.IGNORECASE)


def text_allergens(title: str, directions: str, only: set[str] | None = None) -> set[str]:
    """Allergens a recipe's title or directions name (signal 4: "Garnish with caviar" in the directions, a line
    the corpus lost); absences ("Dairy-Free"), verbs ("roll out") and sizes ("the size of a walnut") removed.
    ``only``: the allergens still in question (the others are already settled by the lines)."""
    t = NOT_IN_TEXT.sub(" ", str(title or ""))
    d = NOT_IN_TEXT.sub(" ", str(directions or ""))
    found = line_allergens(t, only) | composite_allergens(t) | line_allergens(d, only)
    for rx, allergens in NON_FOOD_UNCERTAIN:                # "spray the pan with cooking spray": soy lecithin
        if rx.search(d):
            found |= allergens
    return found if only is None else found & set(only)


def _matched_words(text: str) -> set[str]:
    """The content words inside any span the lexicon of ``runtime.allergens`` matches in ``text``."""
    out: set[str] = set()
    for rx in _LEXICON:
        for m in rx.finditer(text):
            out |= words(m.group(0))
    return out


_LEXICON = [re.compile(p, re.IGNORECASE) for p in ALLERGENS.values()]


def recipe_allergens(lines: pd.DataFrame, foods=None, recipes: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per recipe and allergen: ``contains``, ``free`` or ``uncertain`` (the most severe over its lines).

    ``foods`` is the food catalog (``names``, ``categories``) whose words make the vocabulary of signal 3; without
    it the grounded foods of ``lines`` are used. ``recipes`` (recipe_id, title, directions) adds signal 4: an
    allergen the title or directions name but no line does makes the label ``uncertain``."""
    cat = lines.food_category if "food_category" in lines.columns else pd.Series([""] * len(lines), index=lines.index)
    if foods is not None:
        vocab = neutral_vocabulary(foods.names, foods.categories)
    else:
        g = pd.DataFrame({"name": lines.food_name, "category": cat})[lines.grounded.astype(bool)].drop_duplicates()
        vocab = neutral_vocabulary(g.name.fillna(""), g.category.fillna(""))
    lab = LineLabeller(vocab)
    per_line = [lab.label(r, k, bool(gr), n if isinstance(n, str) else "", c if isinstance(c, str) else "")
                for r, k, gr, n, c in zip(lines.raw, lines.kind, lines.grounded, lines.food_name, cat)]
    codes = pd.DataFrame([{a: STATUS_RANK[s[a]] for a in ALLERGENS} for s in per_line])
    codes["recipe_id"] = lines.recipe_id.to_numpy()
    worst = codes.groupby("recipe_id", sort=False).max()
    if recipes is not None:
        text = recipes.set_index("recipe_id").reindex(worst.index)
        free = worst == STATUS_RANK["free"]
        for rid, title, directions, row in zip(worst.index, text.title.fillna(""), text.directions.fillna(""),
                                               free.to_numpy()):
            open_ = {a for a, f in zip(ALLERGENS, row) if f}
            for a in text_allergens(title, directions, open_) if open_ else ():
                worst.at[rid, a] = STATUS_RANK["uncertain"]
    names = {v: k for k, v in STATUS_RANK.items()}
    return worst.apply(lambda col: col.map(names)).reset_index()[["recipe_id", *ALLERGENS]]


def allergen_validation(allergens: pd.DataFrame, recipes: pd.DataFrame, lines: pd.DataFrame | None = None) -> dict:
    """The independent audit's headline figures for the build report (``evaluation.allergen_audit``, which shares
    no code with this labeller): contradictions per allergen and precision / recall of ``free``."""
    from evaluation.allergen_audit import audit_labels, load_allowlist, load_sample

    if lines is None:
        return {}
    audit = audit_labels(allergens, lines[["recipe_id", "position", "raw"]], recipes, load_allowlist(), load_sample())
    return {f"allergen_{k}": float(v) for k, v in audit.metrics.items()}
