"""Independent allergen audit of the recipe database: its own word lists, its own matcher, its own truth sets.

Nothing here is shared with the labeller (``runtime/allergens.py``, ``assets/recipes/allergens.py``): the word lists
below were written separately, from the public label-reading lists, and matched by token n-grams rather than by
the labeller's regular expressions, so that one's blind spot is not silently the other's.

Sources of the word lists (terms as they appear on labels and in recipes; plural and spelling variants added):

* FDA, *Food Allergen Labeling and Consumer Protection Act of 2004* (FALCPA) and *FASTER Act of 2021*: the nine
  major food allergens (milk, egg, fish, crustacean shellfish, tree nuts, peanuts, wheat, soybeans, sesame).
* FDA, *Guidance for Industry: Questions and Answers Regarding Food Allergens, Including the Food Allergen
  Labeling Requirements of the FD&C Act (Edition 5)*, January 2025: Table 1 tree nuts (almond, black walnut,
  Brazil nut, California walnut, cashew, filbert/hazelnut, heartnut, macadamia/bush nut, pecan, pine nut/pinon
  nut, pistachio, English/Persian walnut); milk of other ruminants and eggs of other birds count as milk and egg.
  Coconut and the other delisted nuts (chestnut, beech nut, butternut, hickory, ginkgo, lychee, pili, shea) are
  kept here from FARE's earlier lists: the project reads "tree nuts" the safe way.
* FDA, *The Seafood List* (common names of fish species sold in the US): the finfish names below.
* FARE (Food Allergy Research & Education), *How to Read a Food Label* and the allergen pages
  (foodallergy.org/allergens/...): the per-allergen "avoid foods that contain" lists (e.g. milk: butter, casein,
  ghee, half-and-half, lactalbumin, whey ...; egg: albumin, lysozyme, mayonnaise, meringue, surimi ...; wheat:
  bulgur, durum, einkorn, emmer, farina, kamut, matzoh, seitan, semolina, spelt, triticale ...; soy: edamame,
  miso, natto, shoyu, tamari, tempeh, textured vegetable protein, tofu ...; sesame: benne, gingelly, gomasio,
  halvah, sesamol, sim sim, tahini, til; shellfish: barnacle, crab, crawfish, krill, lobster, prawns, shrimp and
  the molluscs abalone, clams, cockle, cuttlefish, limpet, mussels, octopus, oysters, periwinkle, scallops,
  snails, squid, whelk), plus their "may contain" dishes where a recipe names the dish (pesto, Caesar dressing,
  Worcestershire sauce, bouillabaisse ...).
* Gluten: wheat, barley, rye and their hybrids and products (malt, beer), as in FDA's gluten-free rule
  (21 CFR 101.91). Oats are not counted.

What it checks, all without the labeller's code:

* **contradictions**: a recipe labelled ``free`` of an allergen although one of its raw ingredient lines (every
  line: headings, garnish and serving lines included) names it here, or Epicurious tags it with an ingredient that
  carries it. Contradictions listed in the reviewed allowlist (``evaluation/data/allergen_allowlist.jsonl``:
  documented tag errors) are reported but do not block.
* **precision and recall of ``free``** per allergen against Epicurious ("Peanut Free", "Dairy Free" ... as
  truth ``free``, an ingredient tag or a lexicon hit as truth ``contains``) and against the hand-checked sample
  (``evaluation/data/allergen_sample.jsonl``, drawn as ``evaluation/data/allergen_sample.md`` describes).
"""
from __future__ import annotations

import json
import re
import unicodedata
from functools import lru_cache
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

AUDIT_ALLERGENS = ("milk", "egg", "fish", "crustacean_shellfish", "molluscs", "tree_nuts", "peanuts", "wheat",
                   "soybeans", "sesame", "gluten")
DATA = Path(__file__).parent / "data"
ALLOWLIST = DATA / "allergen_allowlist.jsonl"
SAMPLE = DATA / "allergen_sample.jsonl"

# ----------------------------------------------------------------------------------------------- word lists

_MILK = """milk milks buttermilk butter butterfat ghee cream creams creamed creamer cheese cheeses curd
curds casein caseinate caseinates whey lactose lactalbumin lactoglobulin lactoferrin yogurt yoghurt yogurts kefir
custard pudding gelato ricotta mozzarella parmesan parmigiano reggiano pecorino romano cheddar feta brie camembert
gouda gruyere emmental emmentaler provolone fontina asiago mascarpone marscarpone manchego halloumi paneer queso
cotija burrata taleggio gorgonzola roquefort stilton chevre neufchatel labneh quark skyr raita tzatziki bechamel
alfredo cajeta buttercream butterscotch dairy nougat ghee recaldent tagatose ovaltine colby muenster havarti
limburger gjetost jarlsberg raclette comte cambozola boursin kasseri kefalotyri mizithra myzithra ricotta_salata
crescenza stracciatella scamorza bocconcini ciliegine pesto""".split()
_MILK_PHRASES = ["half and half", "creme fraiche", "sour cream", "ice cream", "dulce de leche", "cream cheese",
                 "milk chocolate",
                 "milk powder", "milk solids", "whipped topping", "cool whip", "evaporated milk", "condensed milk",
                 "goat milk", "sheep milk", "monterey jack", "pepper jack", "swiss cheese", "cottage cheese"]
_EGG = """egg eggs yolk yolks albumen albumin ovalbumin ovomucoid ovomucin livetin lysozyme mayonnaise mayo meringue
meringues eggnog aioli hollandaise bearnaise surimi souffle souffles frittata quiche omelet omelette zabaglione
sabayon pavlova challah brioche carbonara eggwash""".split()
_EGG_PHRASES = ["egg white", "egg substitute", "caesar dressing"]
_FISH = """fish fishes anchovy anchovies bass catfish cod codfish bacalao baccala flounder grouper haddock hake halibut
herring mackerel mahimahi monkfish perch pike pollock pompano salmon lox sardine sardines scrod bream snapper sole
swordfish tilapia trout tuna ahi turbot whitefish whiting branzino roughy sturgeon caviar roe bottarga bonito
katsuobushi dashi worcestershire kipper kippers gravlax eel unagi carp shad smelt smelts sablefish barramundi cusk
wahoo opah skate shark marlin yellowtail hamachi sashimi colatura garum tarama taramasalata fumet bouillabaisse
cioppino pissaladiere walleye tilefish porgy dory sprat sprats pilchard pilchards mullet orata rockfish lingcod
hoki escolar butterfish bluefish tautog weakfish redfish croaker sheepshead cobia amberjack kingfish tuna
caesar""".split()
_FISH_PHRASES = ["fish sauce", "nam pla", "nuoc mam", "arctic char", "sea bream", "orange roughy", "black cod",
                 "mahi mahi", "imitation crab", "fish stock", "fish oil"]
_CRUSTACEAN = """shrimp shrimps prawn prawns crab crabs crabmeat lobster lobsters langoustine langoustines langouste
crawfish crayfish crawdad crawdads ecrevisse krill barnacle barnacles scampi tomalley shellfish seafood cioppino
bagoong""".split()
_CRUSTACEAN_PHRASES = ["imitation crab", "shrimp paste", "moreton bay bug"]
_MOLLUSC = """clam clams cherrystone cherrystones littleneck littlenecks quahog quahogs geoduck pismo cockle cockles
mussel mussels oyster oysters scallop scallops squid calamari octopus cuttlefish abalone conch whelk whelks periwinkle
periwinkles limpet limpets snail snails escargot escargots uni shellfish seafood mollusk mollusks mollusc molluscs
""".split()
_MOLLUSC_PHRASES = ["oyster sauce", "squid ink", "sea urchin", "sea cucumber", "razor clam"]
_TREE_NUT = """almond almonds walnut walnuts pecan pecans cashew cashews pistachio pistachios hazelnut hazelnuts filbert
filberts macadamia macadamias pignoli pignolia pinon pinons pinyon heartnut chestnut chestnuts beechnut butternut
ginkgo coconut coconuts marzipan praline pralines gianduja nutella frangipane frangelico amaretti
nocino baklava romesco dukkah pesto nut nuts""".split()
_TREE_NUT_PHRASES = ["brazil nut", "pine nut", "bush nut", "hickory nut", "pili nut", "shea nut", "lychee nut",
                     "litchi nut", "almond paste", "nut butter", "nut meal", "mixed nuts"]
_PEANUT = """peanut peanuts groundnut groundnuts goober goobers arachis satay mandelonas""".split()
_PEANUT_PHRASES = ["ground nuts", "monkey nuts", "beer nuts", "mixed nuts", "artificial nuts"]
_WHEAT = """wheat bulgur bulghur bulgar couscous durum einkorn emmer farina farro freekeh kamut khorasan spelt
triticale semolina seitan flour flours bread breads breadcrumb breadcrumbs breaded crouton croutons cracker crackers
graham matzo matzoh matzah matza pasta spaghetti spaghettini linguine linguini fettuccine fettucine penne rigatoni
macaroni orzo lasagna lasagne ravioli tortellini tortelloni gnocchi noodle noodles udon ramen soba vermicelli
capellini fusilli farfalle rotini ziti bucatini pappardelle tagliatelle orecchiette cavatelli ditalini manicotti
cannelloni tortilla tortillas pita pitas naan lavash chapati roti paratha bagel bagels bun buns baguette
brioche challah ciabatta focaccia croissant croissants muffin muffins biscuit biscuits scone scones pretzel pretzels
pastry pastries phyllo filo fillo wonton wontons dumpling dumplings gyoza pizza cake cakes cupcake cupcakes cookie
cookies wafer wafers ladyfinger ladyfingers gingersnap gingersnaps biscotti cereal bran crumbs roux stuffing
shortbread gingerbread flatbread cornbread sourdough pumpernickel panko shoyu teriyaki tabbouleh tabouli shaoxing
crepe crepes pancake pancakes waffle waffles brownie brownies piecrust tartlet tartlets strudel""".split()
_WHEAT_PHRASES = ["soy sauce", "angel hair", "lo mein", "chow mein", "english muffin", "puff pastry", "pie crust",
                  "pie shell", "pie dough", "pie pastry", "tart shell", "tart crust", "tart dough", "cake mix",
                  "cracker meal", "wheat germ", "vital wheat gluten", "egg roll", "spring roll", "dinner roll",
                  "kaiser roll", "hoagie roll", "sandwich roll", "crescent roll", "sub roll", "hard roll",
                  "french roll", "sweet roll", "cinnamon roll", "bread roll", "potato roll", "onion roll",
                  "hot dog roll", "lobster roll", "pizza dough", "cookie dough", "bread dough", "pastry dough",
                  "biscuit dough", "crescent dough", "dumpling dough", "pasta dough", "dough sheet"]
_GLUTEN_ONLY = """gluten barley rye malt malted beer ale lager stout porter pumpernickel""".split()
_GLUTEN_ONLY_PHRASES = ["malt vinegar", "brewers yeast", "barley malt"]
_SOY = """soy soya soybean soybeans soymilk tofu tempeh edamame miso natto shoyu tamari tvp yuba okara teriyaki hoisin
douchi doenjang gochujang ponzu kecap ketjap""".split()
_SOY_PHRASES = ["textured vegetable protein", "bean curd", "black bean sauce", "black bean paste",
                "fermented black bean", "liquid aminos", "soy lecithin"]
_SESAME = """sesame tahini tahina tehina benne benniseed gingelly gomasio gomashio halvah halva halwa sesamol
zaatar dukkah duqqa furikake gomae hummus houmous tarator""".split()
_SESAME_PHRASES = ["sim sim", "til seed", "til oil", "everything bagel seasoning", "baba ghanoush", "baba ganoush",
                   "baba ghanouj"]

# Look-alikes: phrases that contain a term but do not carry that allergen; the span is ignored for that allergen.
_NOT = {
    "milk": ["coconut milk", "coconut cream", "coconut creamer", "almond milk", "soy milk", "rice milk", "oat milk",
             "cashew milk", "cashew cream", "hemp milk", "peanut butter", "almond butter", "cashew butter",
             "nut butter", "sunflower butter", "sunflower seed butter", "seed butter", "apple butter", "pumpkin butter",
             "fruit butter", "cocoa butter", "shea butter", "butter bean", "butter lettuce", "butterhead lettuce",
             "cream of tartar", "cream soda", "ice cream maker", "cream sherry", "butter beans", "bean curd",
             "soy yogurt", "coconut yogurt", "almond yogurt", "cream of coconut", "ice cream scoop",
             "butter knife", "creme de", "ice cream machine", "ice cream freezer", "bean curd", "coconut butter",
             "soy butter", "soy nut butter", "soynut butter",
             "romano bean", "butter flavored extract", "cocoa butter", "soybean curd"],
    "egg": ["egg replacer", "eggplant", "egg plant", "flax egg", "egg carton", "egg slicer"],
    "fish": ["seafood seasoning", "seafood rub", "fish spatula"],
    "crustacean_shellfish": ["seafood seasoning", "seafood rub", "crab boil", "shrimp boil", "crab cracker",
                             "crab apple",
                             "lobster cracker", "shrimp deveiner"],
    "molluscs": ["oyster mushroom", "oyster cracker", "oyster plant", "seafood seasoning", "seafood rub",
                 "oyster knife", "clam knife"],
    "tree_nuts": ["water chestnut", "butternut squash", "butternut or acorn", "butternut pumpkin", "winter butternut",
                  "soy nut",
                  "tiger nut"],
    "peanuts": [],
    "wheat": ["buckwheat", "rice flour", "almond flour", "coconut flour", "chickpea flour", "garbanzo flour",
              "corn flour", "potato flour", "tapioca flour", "cassava flour", "sorghum flour", "millet flour",
              "teff flour", "quinoa flour", "arrowroot flour", "oat flour", "amaranth flour", "nut flour",
              "peanut flour", "banana flour", "chestnut flour", "soy flour", "rice noodle", "rice stick",
              "rice vermicelli", "cellophane noodle", "glass noodle", "bean thread", "mung bean noodle",
              "shirataki noodle", "kelp noodle", "zucchini noodle", "sweet potato noodle", "rice cracker",
              "rice paper", "corn tortilla", "tortilla chip", "rice cake", "oat bran", "rice bran",
              "cake yeast", "yeast cake", "cake pan", "muffin tin", "muffin cup", "muffin pan", "muffin liner",
              "loaf pan", "bread machine", "bread knife", "pizza stone", "pizza peel", "pizza pan", "cookie sheet",
              "cookie cutter", "biscuit cutter", "pastry bag", "pastry brush", "pastry cutter", "pastry blender",
              "pastry tip", "cake tester", "cake board"],
    "soybeans": [],
    "sesame": [],
    "gluten": ["ginger ale", "root beer", "ginger beer"],
}
# qualifiers that make "nut(s)" a named tree nut rather than an unspecified nut (which may be a peanut)
_NAMED_NUT = {"pine", "brazil", "bush", "macadamia", "cashew", "hickory", "pili", "shea", "beech", "ginkgo",
              "lychee", "litchi", "heart", "pinon", "kola", "cola", "betel", "tiger", "soy", "pistachio", "almond",
              "walnut", "pecan", "hazelnut", "filbert", "brazilian", "chestnut", "coconut", "candlenut", "kukui"}


def _fold(text: str) -> str:
    """Lower case, accents folded, apostrophes dropped inside words, everything else a separator."""
    t = unicodedata.normalize("NFKD", str(text)).encode("ascii", "ignore").decode().lower()
    t = t.replace("'", "").replace("\u2019", "")
    return "".join(c if c.isalnum() else " " for c in t)


def _norm(tok: str) -> str:
    """A crude singular, applied the same way to terms and text."""
    if len(tok) > 4 and tok.endswith("ies"):
        return tok[:-3] + "y"
    if len(tok) > 4 and tok.endswith(("oes", "ches", "shes", "xes")):
        return tok[:-2]
    if len(tok) > 3 and tok.endswith("s") and not tok.endswith("ss"):
        return tok[:-1]
    return tok


def tokens(text: str) -> list[str]:
    """The normalized word tokens of a text."""
    return [_norm(t) for t in _fold(text).split()]


def _grams(words: list[str], phrases: list[str]) -> set[tuple[str, ...]]:
    return {tuple(tokens(w.replace("_", " "))) for w in [*words, *phrases]}


TERMS: dict[str, set[tuple[str, ...]]] = {
    "milk": _grams(_MILK, _MILK_PHRASES), "egg": _grams(_EGG, _EGG_PHRASES), "fish": _grams(_FISH, _FISH_PHRASES),
    "crustacean_shellfish": _grams(_CRUSTACEAN, _CRUSTACEAN_PHRASES),
    "molluscs": _grams(_MOLLUSC, _MOLLUSC_PHRASES), "tree_nuts": _grams(_TREE_NUT, _TREE_NUT_PHRASES),
    "peanuts": _grams(_PEANUT, _PEANUT_PHRASES), "wheat": _grams(_WHEAT, _WHEAT_PHRASES),
    "soybeans": _grams(_SOY, _SOY_PHRASES), "sesame": _grams(_SESAME, _SESAME_PHRASES),
}
TERMS["gluten"] = TERMS["wheat"] | _grams(_GLUTEN_ONLY, _GLUTEN_ONLY_PHRASES)
# The printed forms of the same lists ("couscous", "brewer's yeast"), for tests that write lines a person would
SURFACE: dict[str, set[str]] = {a: {w.replace("_", " ") for w in [*ws, *ps]} for a, ws, ps in [
    ("milk", _MILK, _MILK_PHRASES), ("egg", _EGG, _EGG_PHRASES), ("fish", _FISH, _FISH_PHRASES),
    ("crustacean_shellfish", _CRUSTACEAN, _CRUSTACEAN_PHRASES), ("molluscs", _MOLLUSC, _MOLLUSC_PHRASES),
    ("tree_nuts", _TREE_NUT, _TREE_NUT_PHRASES), ("peanuts", _PEANUT, _PEANUT_PHRASES),
    ("wheat", _WHEAT, _WHEAT_PHRASES), ("soybeans", _SOY, _SOY_PHRASES), ("sesame", _SESAME, _SESAME_PHRASES),
    ("gluten", _GLUTEN_ONLY, _GLUTEN_ONLY_PHRASES)]}
NOT_TERMS = {a: {tuple(tokens(p)) for p in ps} for a, ps in _NOT.items()}
NOT_TERMS["gluten"] |= NOT_TERMS["wheat"]
_MAXN = max(len(g) for s in [*TERMS.values(), *NOT_TERMS.values()] for g in s)
_TERM_INDEX: dict[tuple[str, ...], set[str]] = {}
_NOT_INDEX: dict[tuple[str, ...], set[str]] = {}
for _a, _gs in TERMS.items():
    for _g in _gs:
        _TERM_INDEX.setdefault(_g, set()).add(_a)
for _a, _gs in NOT_TERMS.items():
    for _g in _gs:
        _NOT_INDEX.setdefault(_g, set()).add(_a)


def scan_tokens(toks: list[str]) -> dict[str, str]:
    """Allergen -> the first term that names it in ``toks``; a look-alike span ("coconut milk" for milk) is
    ignored for the allergen it imitates."""
    n = len(toks)
    masked: dict[str, set[int]] = {}
    hits: list[tuple[int, int, tuple[str, ...], set[str]]] = []
    for i in range(n):
        for k in range(1, min(_MAXN, n - i) + 1):
            g = tuple(toks[i:i + k])
            for a in _NOT_INDEX.get(g, ()):
                masked.setdefault(a, set()).update(range(i, i + k))
            if g in _TERM_INDEX:
                if i + k < n and toks[i + k] in ("free", "les"):     # "soy-free", "eggless" name an absence
                    for a in _TERM_INDEX[g]:
                        masked.setdefault(a, set()).update(range(i, i + k))
                    continue
                hits.append((i, k, g, _TERM_INDEX[g]))
    found: dict[str, str] = {}
    named_tree_nut = False
    for i, k, g, allergens in hits:
        for a in allergens:
            if not masked.get(a, set()) & set(range(i, i + k)):
                found.setdefault(a, " ".join(g))
                named_tree_nut |= a == "tree_nuts" and g != ("nut",)
    if "tree_nuts" in found and "peanuts" not in found and not named_tree_nut:   # an unnamed nut may be a peanut
        for i, t in enumerate(toks):
            if t == "nut" and (i == 0 or toks[i - 1] not in _NAMED_NUT) and i not in masked.get("tree_nuts", set()):
                found["peanuts"] = "nut (unspecified)"
                break
    return found


@lru_cache(maxsize=200_000)
def _scan_cached(text: str) -> tuple[tuple[str, str], ...]:
    return tuple(scan_tokens(tokens(text)).items())


def scan_text(text: str) -> dict[str, str]:
    """Allergen -> the term that names it in one text (an ingredient line, a food name)."""
    return dict(_scan_cached(str(text)))


# ------------------------------------------------------------------------------------- Epicurious tags

EPI_INGREDIENT = {   # Epicurious ingredient tags (lower case) -> allergens the ingredient carries
    "milk": {"milk/cream", "cheese", "butter", "yogurt", "dairy", "sour cream", "cream cheese", "parmesan",
             "mozzarella", "feta", "goat cheese", "blue cheese", "ricotta", "buttermilk", "brie", "cheddar",
             "swiss cheese", "monterey jack", "fontina", "gouda", "cottage cheese", "marscarpone", "ice cream",
             "custard", "macaroni and cheese"},
    "egg": {"egg", "egg nog", "mayonnaise", "frittata", "omelet", "quiche", "custard", "soufflé/meringue"},
    "fish": {"salmon", "tuna", "cod", "halibut", "bass", "snapper", "trout", "anchovy", "swordfish",
             "tilapia", "sardine", "caviar"},
    "crustacean_shellfish": {"shrimp", "crab", "lobster"},
    "molluscs": {"clam", "mussel", "oyster", "scallop", "squid", "octopus"},
    "tree_nuts": {"almond", "walnut", "pecan", "hazelnut", "pistachio", "pine nut", "cashew", "macadamia nut",
                  "chestnut", "tree nut", "coconut", "frangelico"},
    "peanuts": {"peanut", "peanut butter"},
    "wheat": {"whole wheat", "bulgur", "couscous", "semolina", "breadcrumbs", "phyllo/puff pastry dough", "orzo",
              "lasagna", "sourdough", "flat bread", "pasta", "soy sauce"},
    "soybeans": {"soy", "soy sauce", "tofu"},
    "sesame": {"sesame", "sesame oil", "hummus"},
    "gluten": {"whole wheat", "bulgur", "couscous", "semolina", "breadcrumbs", "phyllo/puff pastry dough", "orzo",
               "lasagna", "sourdough", "flat bread", "pasta", "soy sauce", "barley", "rye", "beer"},
}
# tags that name a group: contradict "free" only when every allergen of the group is labelled free
EPI_GROUP = {"shellfish": {"crustacean_shellfish", "molluscs"}, "seafood": {"fish", "crustacean_shellfish", "molluscs"},
             "fish": {"fish", "crustacean_shellfish", "molluscs"},      # Epicurious tags scallops and crab "Fish" too
             "nut": {"tree_nuts", "peanuts"}}
EPI_FREE = {"peanuts": "peanut free", "tree_nuts": "tree nut free", "milk": "dairy free", "soybeans": "soy free",
            "wheat": "wheat/gluten-free", "gluten": "wheat/gluten-free"}
EPICURIOUS = "www.epicurious.com"


def epicurious_evidence(site_tags) -> dict[str, str]:
    """Allergen -> the Epicurious ingredient tag that names it (group tags as ``group:<tag>``)."""
    low = {str(t).strip().lower() for t in (site_tags or [])}
    out = {}
    for a, tags in EPI_INGREDIENT.items():
        hit = sorted(low & tags)
        if hit:
            out[a] = hit[0]
    return out


def epicurious_group_evidence(site_tags) -> list[tuple[str, set[str]]]:
    """(tag, allergens) for each group tag present ("shellfish": crustaceans or molluscs)."""
    low = {str(t).strip().lower() for t in (site_tags or [])}
    return [(t, g) for t, g in EPI_GROUP.items() if t in low]


# ------------------------------------------------------------------------------------- the audit


@dataclass
class Audit:
    """Every contradiction (recipe labelled free, evidence says contains), split by the allowlist, and metrics."""

    contradictions: list[dict] = field(default_factory=list)
    allowed: list[dict] = field(default_factory=list)
    metrics: dict[str, float] = field(default_factory=dict)

    @property
    def blocking(self) -> list[dict]:
        return self.contradictions

    def to_dict(self) -> dict:
        return {"metrics": self.metrics, "contradictions": self.contradictions, "allowlisted": self.allowed}


def load_allowlist(path: Path = ALLOWLIST) -> dict[tuple[str, str], dict]:
    """(recipe_id, allergen) -> the reviewed entry; every entry must name its evidence and why it is wrong."""
    out = {}
    if not Path(path).exists():
        return out
    for i, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip():
            continue
        e = json.loads(line)
        missing = {"recipe_id", "allergen", "evidence", "reason", "reviewed"} - set(e)
        if missing:
            raise ValueError(f"{path}:{i}: allowlist entry lacks {sorted(missing)}; each entry names the recipe, the "
                             "allergen, the evidence, why it is wrong and who reviewed it")
        out[(e["recipe_id"], e["allergen"])] = e
    return out


def recipe_evidence(lines: pd.DataFrame, recipes: pd.DataFrame | None = None) -> dict[str, dict[str, str]]:
    """recipe_id -> {allergen: where it is named}: every raw line of the recipe, then its title and directions
    (where a garnish the corpus lost as a line is still written: "Garnish with: 2 tablespoons caviar")."""
    out: dict[str, dict[str, str]] = {}
    for rid, pos, raw in zip(lines.recipe_id, lines.position, lines.raw):
        found = scan_text(raw)
        if found:
            ev = out.setdefault(rid, {})
            for a, term in found.items():
                ev.setdefault(a, f"line {int(pos)}: {term!r} in {str(raw)[:80]!r}")
    if recipes is not None and "title" in recipes.columns:
        for rid, title, directions in zip(recipes.recipe_id, recipes.title.fillna(""),
                                          recipes.get("directions", pd.Series([""] * len(recipes))).fillna("")):
            named_nut = "tree_nuts" in out.get(rid, {}) and "'nut'" not in out[rid]["tree_nuts"]
            for where, text in (("title", title), ("directions", directions)):
                for a, term in scan_tokens(_prose_tokens(text)).items():
                    if a == "peanuts" and term == "nut (unspecified)" and named_nut:
                        continue          # "toast the nuts" after a line of pine nuts: those nuts
                    out.setdefault(rid, {}).setdefault(a, f"{where}: {term!r}")
    return out


# in prose (titles, directions) these are verbs, tools and sizes, not ingredients
_PROSE_NOT = {tuple(tokens(p)) for p in ["size of a", "size of an", "size of", "coarse crumb", "fine crumb",
                                          "coarse meal",
                                          "fish out", "cake tester", "cookie sheet", "baking sheet", "pie plate",
                                          "pie dish", "pie pan", "cream together", "cream until", "cream the",
                                          "creamed together", "creamed until", "creaming", "ground nut",
                                          "pizza topping"]}
# prose words that are not ingredients there ("til" is sesame on a label, "until" in directions)
_PROSE_DROP = {"til", "sized", "size", "creamy", "creamed", "creaming", "crumb", "crumbly"}


def _prose_tokens(text: str) -> list[str]:
    """Tokens of prose, clause by clause ("_" between clauses, so no phrase spans a full stop), with the
    :data:`_PROSE_NOT` spans, the word after "size of a", "egg-sized" words and :data:`_PROSE_DROP` blanked."""
    out: list[str] = []
    for clause in re.split(r"[.;:!?()\n]|, ", str(text)):
        toks = tokens(clause)
        blank = [t in _PROSE_DROP for t in toks]
        for i in range(len(toks)):
            if i > 0 and toks[i - 1] in ("no", "non", "without"):    # "No-Milk Pancakes" names an absence
                blank[i] = True
            if i + 1 < len(toks) and toks[i + 1] in ("sized", "size"):
                blank[i] = True
            for k in (1, 2, 3):
                if tuple(toks[i:i + k]) in _PROSE_NOT:
                    span = k + 1 if toks[i:i + 2] == ["size", "of"] else k
                    for j in range(i, min(i + span, len(toks))):
                        blank[j] = True
        out += ["_" if b else t for t, b in zip(toks, blank)] + ["_"]
    return out


def audit_labels(labels: pd.DataFrame, lines: pd.DataFrame, recipes: pd.DataFrame,
                 allowlist: dict[tuple[str, str], dict] | None = None,
                 sample: list[dict] | None = None) -> Audit:
    """Audit ``labels`` (recipe_id + one column per allergen) against the lines' raw text, Epicurious' tags and
    the hand-checked ``sample``. ``recipes`` needs recipe_id, source and site_tags (a list or a ``|``-joined
    string)."""
    allowlist = load_allowlist() if allowlist is None else allowlist
    allergens = [a for a in AUDIT_ALLERGENS if a in labels.columns]
    lex = recipe_evidence(lines, recipes)
    tags = {r: _tag_list(t) for r, t, s in zip(recipes.recipe_id, recipes.site_tags, recipes.source) if s == EPICURIOUS}
    audit = Audit()
    lab = labels.set_index("recipe_id")
    for rid, row in lab.iterrows():
        epi = epicurious_evidence(tags[rid]) if rid in tags else {}
        groups = epicurious_group_evidence(tags[rid]) if rid in tags else []
        for a in allergens:
            if row[a] != "free":
                continue
            ev = []
            if a in lex.get(rid, {}):
                where = lex[rid][a]
                ev.append(("lexicon" if where.startswith("line") else where.split(":")[0], where))
            if a in epi:
                ev.append(("epicurious_tag", epi[a]))
            for tag, group in groups:
                if a in group and all(row.get(b) == "free" for b in group if b in lab.columns):
                    ev.append(("epicurious_tag", f"group:{tag}"))
            for source, what in ev:
                rec = {"recipe_id": rid, "allergen": a, "source": source, "evidence": what}
                (audit.allowed if (rid, a) in allowlist else audit.contradictions).append(rec)
    audit.metrics = _metrics(lab, allergens, lex, tags, audit)
    if sample:
        audit.metrics.update(sample_metrics(lab, sample, allergens))
    return audit


def _tag_list(t) -> list[str]:
    if isinstance(t, str):
        return [x for x in t.split("|") if x]
    return list(t) if t is not None else []


def _metrics(lab: pd.DataFrame, allergens: list[str], lex: dict, tags: dict, audit: Audit) -> dict[str, float]:
    out: dict[str, float] = {"recipes": float(len(lab)), "contradictions": float(len(audit.contradictions)),
                             "contradictions_allowlisted": float(len(audit.allowed))}
    epi_ids = [r for r in lab.index if r in tags]
    for a in allergens:
        free = lab[a] == "free"
        out[f"{a}.free_share"] = float(free.mean())
        out[f"{a}.uncertain_share"] = float((lab[a] == "uncertain").mean())
        out[f"{a}.contradictions"] = float(sum(c["allergen"] == a for c in audit.contradictions))
        hit = {c["recipe_id"] for c in audit.contradictions if c["allergen"] == a}
        out[f"{a}.contradicted_recipes"] = float(len(hit))
        if a not in EPI_FREE:
            continue
        tp = fp = fn = 0
        for rid in epi_ids:
            t = tags[rid]
            low = {x.strip().lower() for x in t}
            says_contains = a in lex.get(rid, {}) or a in epicurious_evidence(t)
            says_free = EPI_FREE[a] in low and not says_contains
            ours = lab.at[rid, a] == "free"
            if says_free and ours:
                tp += 1
            elif says_free:
                fn += 1
            elif says_contains and ours:
                fp += 1
        out[f"{a}.epicurious_free_precision"] = tp / max(tp + fp, 1)
        out[f"{a}.epicurious_free_recall"] = tp / max(tp + fn, 1)
        out[f"{a}.epicurious_truth_free"] = float(tp + fn)
    return out


# ------------------------------------------------------------------------------------- the hand-checked sample


def load_sample(path: Path = SAMPLE) -> list[dict]:
    """The hand-checked recipes: recipe_id, lines (as checked), contains and uncertain lists, note."""
    return [json.loads(x) for x in Path(path).read_text().splitlines() if x.strip()] if Path(path).exists() else []


def sample_truth(entry: dict, allergen: str) -> str:
    """The hand-checked verdict: ``contains``, ``uncertain`` (a product whose recipe varies) or ``free``."""
    if allergen in entry.get("contains", []):
        return "contains"
    if allergen in entry.get("uncertain", []):
        return "uncertain"
    return "free"


def sample_metrics(lab: pd.DataFrame, sample: list[dict], allergens: list[str]) -> dict[str, float]:
    """Precision and recall of ``free`` per allergen on the hand-checked sample (truth ``uncertain`` counts as not
    free: a recipe that may carry the allergen must not be offered)."""
    out: dict[str, float] = {"sample.recipes": float(len(sample))}
    ids = [e for e in sample if e["recipe_id"] in lab.index]
    out["sample.recipes_in_db"] = float(len(ids))
    for a in allergens:
        truth = np.array([sample_truth(e, a) == "free" for e in ids], dtype=bool)
        ours = np.array([lab.at[e["recipe_id"], a] == "free" for e in ids], dtype=bool)
        tp = int((truth & ours).sum())
        out[f"{a}.sample_free_precision"] = tp / max(int(ours.sum()), 1)
        out[f"{a}.sample_free_recall"] = tp / max(int(truth.sum()), 1)
        out[f"{a}.sample_free_leaks"] = float((ours & ~truth).sum())
        out[f"{a}.sample_truth_free"] = float(truth.sum())
    return out


def sample_leaks(lab: pd.DataFrame, sample: list[dict]) -> list[dict]:
    """Every (recipe, allergen) labelled free that the hand check says contains or may contain."""
    out = []
    for e in sample:
        if e["recipe_id"] not in lab.index:
            continue
        for a in AUDIT_ALLERGENS:
            if a in lab.columns and lab.at[e["recipe_id"], a] == "free" and sample_truth(e, a) != "free":
                out.append({"recipe_id": e["recipe_id"], "allergen": a, "truth": sample_truth(e, a),
                            "note": e.get("note", "")})
    return out


def load_recipe_db(path: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Labels, lines (recipe_id, position, raw) and recipes (recipe_id, source, site_tags, title, directions) of a
    ``recipes.duckdb``."""
    import duckdb

    with duckdb.connect(str(path), read_only=True) as con:
        labels = con.execute("select * from recipe_allergens").df()
        lines = con.execute("select recipe_id, position, raw from recipe_ingredient_lines").df()
        recipes = con.execute("select recipe_id, source, site_tags, title, directions from recipes").df()
    return labels, lines, recipes


def audit_recipe_db(path: Path, allowlist_path: Path = ALLOWLIST, sample_path: Path = SAMPLE) -> Audit:
    """:func:`audit_labels` on a written ``recipes.duckdb`` with the committed allowlist and sample."""
    labels, lines, recipes = load_recipe_db(path)
    return audit_labels(labels, lines, recipes, load_allowlist(allowlist_path), load_sample(sample_path))


# ------------------------------------------------------------------------------------- foods


def audit_food(name: str, category: str = "") -> set[str]:
    """Allergens a KB food's name or category shows, by this module's lists (for checking foods and
    substitutes offered to a patient)."""
    named = set(scan_text(name))
    found = set(named)
    if any(w in _fold(name) for w in _LEAVENING):     # a leavening agent is filed under baked products
        return found
    cat = " ".join(_fold(category).split(" excludes ")[0].split())       # "Pasta mixed dishes, excludes ..."
    for words, allergens in _CATEGORY_HINTS:
        if any((w in cat) if " " in w else (w in cat.split()) for w in words):
            # a group category (finfish and shellfish) whose food names its member carries that member only;
            # a category named for an allergen carries it unless the name shows the food is something else
            if not named & allergens and not (named and allergens == {"soybeans"}):
                found |= allergens
            break                                   # the first (most specific) hint that matches decides
    return found


_LEAVENING = ("leavening", "baking soda", "baking powder", "yeast baker", "cream of tartar")
_CATEGORY_HINTS = [  # category words -> allergens a food of that category may carry, whatever its name says
    (("finfish", "seafood"), {"fish", "crustacean_shellfish", "molluscs"}),
    (("shellfish",), {"crustacean_shellfish", "molluscs"}),
    (("fish",), {"fish"}),
    (("cheese", "yogurt", "milk shake", "dairy drink", "ice cream", "flavored milk", "milk whole", "milk lowfat",
      "milk nonfat", "milk reduced"), {"milk"}),
    (("egg and omelet", "eggs and omelets"), {"egg"}),
    (("processed soy", "soy and meat alternative", "soy based"), {"soybeans"}),
    (("yeast breads", "rolls and buns", "bagels", "crackers", "cakes and pies", "cookies and brownies",
      "doughnuts", "biscuits muffins", "pancakes waffles", "pasta mixed", "macaroni", "pretzels", "turnovers",
      "baked products"), {"wheat", "gluten"}),
    (("beer",), {"gluten"}),
]


SAMPLE_SEED = 20251215
SAMPLE_SIZE = 100


def draw_sample(recipe_ids, n: int = SAMPLE_SIZE, seed: int = SAMPLE_SEED) -> list[str]:
    """The hand-check sample: ``n`` recipe ids drawn uniformly without replacement from the sorted corpus ids
    (``numpy.random.default_rng(seed)``), so anyone can redraw the same recipes."""
    ids = sorted(set(recipe_ids))
    rng = np.random.default_rng(seed)
    return [ids[i] for i in sorted(rng.choice(len(ids), size=min(n, len(ids)), replace=False))]
