"""Convert a mention's amount to grams through the matched food's own household portions.

Order of preference (each result records its method):

1. mass written in the text ("95 g", "3 oz"): used as is;
2. a portion of the food whose measure names the same unit (and size, if one was said): "1 cup" = 244 g;
   volume units also convert between each other through any volume portion (1 cup = 16 tbsp = 8 fl oz);
3. for counts ("a medium apple", "2 eggs"): a portion with the size word, else the food's first count-like
   portion ("1 sandwich", "1 large");
4. unquantified mentions: FNDDS's "Quantity not specified" portion (its typical amount eaten), else a
   count-like portion, else the first portion;
5. fallbacks without a usable portion: volumes at a density by food category (``category_density``,
   e.g. oils 0.92, flours and baked goods 0.5, leafy vegetables 0.25 g/ml; 1 g/ml otherwise); containers at typical US sizes (can 355 ml,
   bottle 500 ml, glass/mug 240 ml, bowl 1.5 cups); anything else 100 g (``DEFAULT_GRAMS``).
"""
from __future__ import annotations

import re

from runtime.kb import Portion
from runtime.meal_parser import UNITS, Mention, singular

DEFAULT_GRAMS = 100.0
ML_PER = {name: factor for _, (kind, factor, name) in UNITS.items() if kind == "volume"}
CONTAINER_ML = {"can": 355.0, "bottle": 500.0, "glass": 240.0, "glasses": 240.0, "mug": 240.0, "bowl": 355.0,
                "carton": 240.0, "box": 200.0, "shot": 44.0, "pitcher": 1000.0, "carafe": 750.0}
UNIT_WORDS = {"cup": ["cup"], "tbsp": ["tbsp", "tablespoon"], "tsp": ["tsp", "teaspoon"], "fl oz": ["fl oz"],
              "ml": ["ml"], "l": ["liter", "litre"], "pint": ["pint"], "quart": ["quart"]}
_VOLUME_IN_MEASURE = [(u, w) for u, ws in UNIT_WORDS.items() for w in ws]
_WEIGHT_MEASURE = re.compile(r"^(?:oz|ounce|lb|pound|g|gram|grams|kg)\b", re.IGNORECASE)


# Approximate bulk densities (g/ml) by food category, for volume amounts of a food with no volume portion.
# Rounded from USDA household weights of typical members (e.g. 1 cup all-purpose flour = 125 g -> 0.53 g/ml;
# 1 cup vegetable oil = 218 g -> 0.92; 1 cup chopped raw spinach/kale ~ 30-67 g -> 0.25; 1 cup sugar = 200 g).
CATEGORY_DENSITY = [
    # airy snacks, by name as well (SR Legacy files them all under "Snacks"): 1 cup popped popcorn ~ 8-11 g,
    # potato or tortilla chips ~ 20-28 g, small pretzels ~ 45-60 g
    (r"popcorn", 0.04), (r"potato chips|tortilla chips|corn chips|\bchips\b|crisps|cheese puffs|onion rings|\bpuffs\b|twists|curls", 0.1),
    (r"pretzel", 0.22),
    (r"fats and oils|\boil\b", 0.92), (r"spices and herbs", 0.5), (r"cereal grains|pasta|rice|grain", 0.75),
    (r"baked products|bread|flour|crackers|cookies|cake", 0.5), (r"nut and seed|nuts|seeds", 0.6),
    (r"sweets|sugar|candy|syrup|honey", 0.85), (r"leafy|lettuce|greens|spinach|kale|herbs", 0.25),
    (r"vegetables", 0.6), (r"fruits", 0.65), (r"dairy|milk|yogurt|cream", 1.03), (r"cheese", 0.45),
    (r"beverages|juice|water|coffee|tea|soft drink|beer|wine|liquor", 1.0), (r"soups|sauces|gravies|broth", 1.05),
    (r"legumes|beans", 0.75), (r"breakfast cereals|cereal", 0.3),
]
_DENSITY_RE = [(re.compile(p, re.IGNORECASE), d) for p, d in CATEGORY_DENSITY]


def category_density(category: str, name: str = "") -> tuple[float, str]:
    """Density (g/ml) for a food's category (first match on category, then name), else 1.0 (water)."""
    for text in (category or "", name or ""):
        for rx, d in _DENSITY_RE:
            if rx.search(text):
                return d, f"{d:g} g/ml for '{rx.pattern.split('|')[0]}'"
    return 1.0, "1 g/ml (water)"


def _word_in(word: str, text: str) -> bool:
    return re.search(rf"\b{re.escape(word)}(?:e?s)?\b", text, re.IGNORECASE) is not None


def _units_in_measure(measure: str, words: list[str]) -> float:
    """How many of the unit a measure names inside its text ("serving 12 fl oz" → 12; "cup" → 1)."""
    for w in words:
        hit = re.search(rf"(\d+(?:\.\d+)?)\s*-?\s*{re.escape(w)}", measure, re.IGNORECASE)
        if hit and float(hit.group(1)) > 0:
            return float(hit.group(1))
    return 1.0


# A measure that opens with a length ("6 inch sub", SR's only such measure in bulk) states its amount as a size:
# "6 inch sub" = 184 g is one 6-inch sub, not six subs of 31 g.
_LENGTH_MEASURE = re.compile(r"^(?:-\s*)?(?:inch|in\.|\"|cm)(?:\s|$)", re.IGNORECASE)


def per_unit(p: Portion) -> float:
    if _LENGTH_MEASURE.match(p.measure.strip()):
        return p.gram_weight
    return p.gram_weight / (p.amount if p.amount and p.amount > 0 else 1.0)


def _serving(p: Portion) -> float:
    """One item of a food named without a unit ("a tamale") whose first portion is a mass ("4 oz" = 113 g): the
    portion as listed, the serving its source gives, not one ounce; any other measure: one of its unit."""
    return p.gram_weight if _WEIGHT_MEASURE.match(p.measure.strip()) else per_unit(p)


def _volume_portion(portions: list[Portion]) -> tuple[Portion, str] | None:
    for p in portions:
        for unit, word in _VOLUME_IN_MEASURE:
            if re.match(rf"^(?:\d+\s*)?{re.escape(word)}s?\b", p.measure, re.IGNORECASE) and "fl oz" not in p.measure.lower() or \
               (unit == "fl oz" and p.measure.lower().startswith("fl oz")):
                return p, unit
    return None


WHOLE_ITEM = re.compile(r"\b(?:cake|pie|loaf|package|pkg|container|recipe|batch|whole|entire|pizza|tray|box|bunch|head|bird|"
                        r"jar|bottle|can|carton|tub|bag|yield|quiche|casserole)\b", re.IGNORECASE)
UNIT_ALIASES = {"slice": ["slice", "piece"], "piece": ["piece", "slice"], "bar": ["bar", "piece"],
                "patty": ["patty", "burger"], "fillet": ["fillet", "piece"], "link": ["link", "sausage"],
                "strip": ["strip", "slice"], "wedge": ["wedge", "slice", "piece"], "square": ["square", "piece"]}


# a piece of a food, not the food ("1 slice" of an avocado, "1 wedge" of a melon, "1 cube" of cheese)
SUB_PIECE = re.compile(r"\b(?:slices?|wedges?|cubes?|balls?|chunks?|pieces?|strips?|spears?|sprigs?|leaf|leaves|"
                       r"segments?|sections?|florets?|cubic inch|surface inch|tbsp|tsp)\b", re.IGNORECASE)


_HEAD_END = re.compile(r"\s+(?:of|with|without|in|on|that|which|from|topped|filled|served|made)\b|,", re.IGNORECASE)


def head_noun(phrase: str) -> str:
    """The noun a mention counts: its last word before "of", "with", a comma … ("ear" of "ear of corn", "cake"
    of "rice cakes", "patty" of "sausage patty"), singular."""
    words = re.findall(r"[a-z]+", _HEAD_END.split(phrase.lower())[0])
    return singular(words[-1]) if words else ""


def _names_item(measure: str, head: str) -> bool:
    """The measure is one of what the mention counts ("1 cake" for "2 rice cakes", "1 regular ear" for "an ear
    of corn"), and one whole one, not a measure of several pieces ("10 Butterfinger BB's")."""
    return len(head) > 2 and any(w in (head, head + "s", head + "es")
                                 for w in re.findall(r"[a-z]+", measure.lower()))


def _countlike(portions: list[Portion], phrase: str = "") -> list[Portion]:
    """Single-item portions ("1 sandwich", "1 medium", "1 fruit"): whole-dish and container measures last; before
    them, unsized or medium ones before small, large and extreme sizes; among those, a measure that names what the
    mention counts first and pieces of the food ("1 slice" of an avocado) after."""
    out = []
    for p in portions:
        m = p.measure.lower()
        if "quantity not specified" in m or _WEIGHT_MEASURE.match(m) or _volume_portion([p]):
            continue
        out.append(p)
    head = head_noun(phrase)

    def whole(p: Portion) -> bool:     # "1 medium pizza (11-12" diameter)" is the dish; "1 cake" of rice cakes is not
        return bool(WHOLE_ITEM.search(p.measure)) and (not _names_item(p.measure, head) or
                                                        bool(re.search(r"\d|\"|diameter|\bdia\b|whole|entire",
                                                                       p.measure, re.IGNORECASE)))
    return sorted(out, key=lambda p: (whole(p), _size_rank(p.measure) >= 2,
                                      p.amount > 1 or not _names_item(p.measure, head),
                                      bool(SUB_PIECE.search(p.measure)), _size_rank(p.measure)))


SOFT_DRINK = re.compile(r"^(?:beverages,\s*)?(?:soft drink|carbonated|cola\b|soda\b)", re.IGNORECASE)
# a smoothie or a ready-to-drink protein shake said without a unit: 12 fl oz (FNDDS's "Quantity not specified" for its
# smoothies weighs 324 g), not a chain's 32 oz "medium" or a 17 fl oz "bottle or box"
SMOOTHIE = re.compile(r"\bsmoothie|^nutritional drink or shake", re.IGNORECASE)
SMOOTHIE_ML = 355.0
UNSPECIFIED = re.compile(r"\bNFS\b")      # FNDDS's "not further specified" in a portion's measure
HANDFUL_UNITS = {"handful", "handfuls"}
# a mouthful, whatever the food: a bite or a forkful about 15 g, a sip about 15 ml
MOUTHFUL_G = {"bite": 15.0, "bites": 15.0, "forkful": 15.0, "forkfuls": 15.0, "sip": 15.0, "sips": 15.0}
# a hot drink's own name (its family, before the first comma): "Coffee, brewed", "Tea, hot, leaf, black"; not
# "Cream, ... (coffee cream)" or "Coffee creamer"
HOT_DRINK = re.compile(r"^(?:beverages,\s*)?(?:coffee|tea|chai|cocoa|hot chocolate)\b(?![^,]*\b(?:creamer|cream|whitener|"
                       r"liqueur|cake|substitute))(?!.*\b(?:latte|mocha|cappuccino|frappuccino|espresso|macchiato|cortado|ristretto|iced|"
                       r"powder|instant|dry|"
                       r"ready to drink|bottled)\b)", re.IGNORECASE)


def _drink_serving(name: str) -> tuple[float, str] | None:
    """The millilitres of one drink named without a unit, by what it is: a cup of a hot drink, a can of a soft
    drink; ``None`` for anything else."""
    if HOT_DRINK.search(name):
        return ML_PER["cup"], "1 cup"
    if SOFT_DRINK.search(name):
        return CONTAINER_ML["can"], f"can = {CONTAINER_ML['can']:g} ml"
    if SMOOTHIE.search(name):     # "a smoothie", "a protein shake": 12 fl oz
        return SMOOTHIE_ML, f"smoothie = {SMOOTHIE_ML:g} ml"
    return None


def _handful(portions: list[Portion], category: str, name: str) -> float:
    """Grams in a handful: an ounce of nuts, seeds or dried fruit and snacks; half a cup of anything else that
    has a volume portion (berries, grapes, cereal); else 40 g."""
    if re.search(r"\b(?:nuts?|seeds?|almonds?|cashews?|peanuts?|pecans?|walnuts?|pistachios?|raisins?|dried|chips|"
                 r"pretzels?|crackers?|trail mix|popcorn)\b|nut and seed|snacks", f"{category} {name}", re.IGNORECASE):
        return 28.35
    vp = _volume_portion(portions)
    if vp:
        p, unit = vp
        return 0.5 * ML_PER["cup"] / ML_PER[unit] * per_unit(p)
    return 40.0


def _size_rank(measure: str) -> int:
    """Order of preference when a count names no size: a medium or regular item, then an unsized one, then small
    or large, then the extremes ("1 extra small" is not what "a banana" means)."""
    m = measure.lower()
    if re.search(r"\b(?:extra|jumbo|mini|miniature|bite|snack[- ]size|fun[- ]size|king|cracker[- ]size|crust not|baby)\b", m):
        return 3
    if re.search(r"\b(?:medium|regular|standard|average)\b", m):
        return 0
    if re.search(r"\b(?:small|large|big|thin|thick)\b", m):
        return 2
    return 1


PACKAGE_UNITS = {"bag", "bags", "packet", "packets", "package", "packages", "pouch", "pouches", "box", "boxes", "tub",
                 "container", "containers"}
PACKAGE_G = 50.0
# a drink's single-serving packages: a juice container or cup is 4.2 fl oz (125 ml), a drink pouch 6 fl oz
DRINK_PACKAGE_ML = {"container": 125.0, "containers": 125.0, "pouch": 177.0, "pouches": 177.0}
DRINK = re.compile(r"\b(?:beverages?|juices?|drinks?|nectar|lemonade|punch|soda|milk)\b", re.IGNORECASE)
NOT_DRINK = re.compile(r"\b(?:yogh?urts?|cheese|ice creams?|puddings?|desserts?|frozen|cereal|bars?|mix|powder|"
                       r"syrup|sauce|applesauce|drained|solids|pack)\b",
                       re.IGNORECASE)
# a bag of chips, popcorn or pretzels a person eats is a single-serving bag (the 1-, 2- and 3-oz bags sold as one
# serving; FNDDS's survey portions use the same sizes), not SR Legacy's 6- or 7-oz retail bag
SNACK_BAG_G = {"small": 28.0, "medium": 57.0, "large": 85.0}
AIRY_DENSITY = 0.25          # at or under this bulk density (g/ml) a food is an airy snack


def _snack_bag(m: Mention, category: str, name: str, per_bag: float | None) -> tuple[float, str] | None:
    """Grams of one single-serving bag of an airy snack, where the food's own bag portion is a retail bag."""
    if m.unit not in ("bag", "bags") or category_density(category, name)[0] > AIRY_DENSITY:
        return None
    if per_bag is not None and per_bag <= SNACK_BAG_G["large"]:
        return None
    g = SNACK_BAG_G.get(m.size or "medium", SNACK_BAG_G["medium"])
    return (m.quantity or 1.0) * g, f"{m.size or 'medium'} single-serving bag = {g:g} g"


# grams_for's methods that weigh by no portion of the food: the default, a generic package, a density, or the
# food's first portion whatever it is
FALLBACK_METHOD = re.compile(r"^(?:default |first portion |volume at |[a-z]+ = [\d.]+ (?:g \(a snack package|ml at ))")


def weighed_as_said(m: Mention, method: str) -> bool:
    """Whether ``method`` (from :func:`grams_for`) weighed mention ``m`` by a portion of the food for what was
    said: not a fallback, and for a count with a unit ("a tube of yogurt", "an ear of corn") a portion that names
    the unit (or its alias), not merely the food's first count-like one."""
    if FALLBACK_METHOD.match(method):
        return False
    if m.unit_kind == "count" and m.unit and m.unit not in MOUTHFUL_G and m.unit not in HANDFUL_UNITS:
        low = method.lower()
        return any(_word_in(w, low) for w in UNIT_ALIASES.get(m.unit, [m.unit]))
    return True


def grams_for(m: Mention, portions: list[Portion], category: str = "", name: str = "") -> tuple[float, str]:
    """Grams for mention ``m`` given the matched food's portions (and its category and name, used for the
    density fallback), with the method used."""
    q = m.quantity if m.quantity is not None else 1.0
    if m.grams_as_written is not None:
        return m.grams_as_written, "mass as written"
    size = m.size
    if m.unit_kind == "volume":
        ml = q * ML_PER[m.unit]
        for p in portions:
            if any(_word_in(w, p.measure) for w in UNIT_WORDS.get(m.unit, [m.unit])) and \
                    (m.unit == "fl oz" or "fl oz" not in p.measure.lower()):
                # "1 serving child 12 fl oz" weighs 12 fl oz, not one
                return q * per_unit(p) / _units_in_measure(p.measure, UNIT_WORDS.get(m.unit, [m.unit])), \
                    f"portion '{p.amount:g} {p.measure}'"
        vp = _volume_portion(portions)
        if vp:
            p, unit = vp
            return ml / ML_PER[unit] * per_unit(p), f"via portion '{p.amount:g} {p.measure}'"
        d, how = category_density(category, name)
        return ml * d, f"volume at {how} (no volume portion)"
    if m.unit in MOUTHFUL_G:
        return q * MOUTHFUL_G[m.unit], f"{m.unit} = {MOUTHFUL_G[m.unit]:g} g"
    if m.unit in HANDFUL_UNITS:
        g = _handful(portions, category, name)
        return q * g, f"handful ({g:.0f} g)"
    drink = (m.unit_kind == "count" and m.unit is None and not size and _volume_portion(portions)
             and _drink_serving(name or ""))
    if drink:   # "a coffee" is a cup and "a diet coke" a can, not a café's or a fast-food chain's medium
        (p, unit), (ml, how) = _volume_portion(portions), drink
        return q * ml / ML_PER[unit] * per_unit(p), f"{how} via '{p.measure}'"
    if m.unit_kind == "count" and m.unit:
        cands = []
        for word in UNIT_ALIASES.get(m.unit, [m.unit]):
            cands = [p for p in portions if _word_in(word, p.measure)
                     # SR Legacy's "1 can or bottle (16 fl oz)" is a bottle's size; a can is the container's 12 fl oz
                     and not (m.unit in ("can", "cans") and _word_in("bottle", p.measure))]
            if cands:
                break
        if size:
            sized = [p for p in cands if size in p.measure.lower()]
            cands = sized or cands
        # "slice, regular" before "slice, snack-size"; with no size said, FNDDS's own unspecified piece ("piece,
        # NFS": 119 g of a restaurant pizza) before the piece of a named size ("piece, medium pizza": 86 g)
        cands = sorted(cands, key=lambda p: (bool(size) or not UNSPECIFIED.search(p.measure), _size_rank(p.measure)))
        bag = _snack_bag(m, category, name, per_unit(cands[0]) if cands else None)
        if bag is not None:
            return bag
        if cands:
            return q * per_unit(cands[0]), f"portion '{cands[0].amount:g} {cands[0].measure}'"
        if m.unit in CONTAINER_ML:
            vp = _volume_portion(portions)
            if vp:
                p, unit = vp
                return q * CONTAINER_ML[m.unit] / ML_PER[unit] * per_unit(p), \
                    f"{m.unit} = {CONTAINER_ML[m.unit]:g} ml via '{p.measure}'"
            d, how = category_density(category, name)
            return q * CONTAINER_ML[m.unit] * d, f"{m.unit} = {CONTAINER_ML[m.unit]:g} ml at {how}"
        if m.unit in DRINK_PACKAGE_ML and (DRINK.search(name) or category == "Beverages") \
                and not NOT_DRINK.search(name):
            ml = DRINK_PACKAGE_ML[m.unit]
            vp = _volume_portion(portions)
            if vp:
                p, unit = vp
                return q * ml / ML_PER[unit] * per_unit(p), f"{m.unit} of a drink = {ml:g} ml via '{p.measure}'"
            d, how = category_density(category, name)
            return q * ml * d, f"{m.unit} of a drink = {ml:g} ml at {how}"
        if m.unit in PACKAGE_UNITS:
            # "a bag of peanuts" is a package, not one peanut: FNDDS's unspecified portion, else a snack package
            qns = [p for p in portions if "quantity not specified" in p.measure.lower()]
            if qns:
                return q * per_unit(qns[0]), f"{m.unit} as FNDDS 'Quantity not specified'"
            return q * PACKAGE_G, f"{m.unit} = {PACKAGE_G:g} g (a snack package; no portion for it)"
    if m.unit_kind in ("count", "none") or (m.unit_kind == "count" and m.unit):
        count = _countlike(portions, m.phrase)
        if size:
            sized = [p for p in portions if size in p.measure.lower()]
            if sized:
                return q * per_unit(sized[0]), f"portion '{sized[0].amount:g} {sized[0].measure}'"
        if m.unit_kind == "none" or m.quantity is None:
            qns = [p for p in portions if "quantity not specified" in p.measure.lower()]
            if qns:
                return per_unit(qns[0]), "typical portion (FNDDS 'Quantity not specified')"
        if count:
            return q * per_unit(count[0]), f"portion '{count[0].amount:g} {count[0].measure}'"
        qns = [p for p in portions if "quantity not specified" in p.measure.lower()]
        if qns:
            return q * per_unit(qns[0]), "typical portion (FNDDS 'Quantity not specified')"
        if portions:
            per = _serving(portions[0]) if not m.unit and m.quantity in (None, 1.0) else per_unit(portions[0])
            return q * per, f"first portion '{portions[0].amount:g} {portions[0].measure}'"
    return q * DEFAULT_GRAMS, f"default {DEFAULT_GRAMS:g} g (no portion)"
