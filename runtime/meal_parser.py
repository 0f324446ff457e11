"""Parse a meal description into food mentions with amounts.

Handles metric amounts ("95 grams of roti canai", "a 71g orange", "a 60-gram drumstick"), household
measures ("a cup of milk", "two slices of toast", "a medium banana", "a 16.9 fl oz bottle of cola",
"half a sandwich"), plain counts ("2 eggs") and unquantified mentions ("with ketchup"), which carry no amount
and get a typical portion downstream.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

UNICODE_FRACTIONS = {"½": 0.5, "⅓": 1 / 3, "⅔": 2 / 3, "¼": 0.25, "¾": 0.75, "⅛": 0.125, "⅕": 0.2}
NUMBER_WORDS = {"a": 1, "an": 1, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7,
                "eight": 8, "nine": 9, "ten": 10, "twelve": 12, "half a": 0.5, "half an": 0.5, "half": 0.5,
                "a half": 0.5, "a couple of": 2, "a couple": 2, "a few": 3, "several": 3, "a quarter of": 0.25,
                "a dozen": 12, "a single": 1, "some": None}
# unit -> (kind, grams or millilitres per unit, canonical name)
UNITS = {
    "g": ("mass", 1.0, "g"), "gram": ("mass", 1.0, "g"), "grams": ("mass", 1.0, "g"), "gr": ("mass", 1.0, "g"),
    "kg": ("mass", 1000.0, "kg"), "kilogram": ("mass", 1000.0, "kg"), "kilograms": ("mass", 1000.0, "kg"),
    "mg": ("mass", 0.001, "mg"),
    "oz": ("mass", 28.3495, "oz"), "ounce": ("mass", 28.3495, "oz"), "ounces": ("mass", 28.3495, "oz"),
    "lb": ("mass", 453.592, "lb"), "lbs": ("mass", 453.592, "lb"), "pound": ("mass", 453.592, "lb"),
    "pounds": ("mass", 453.592, "lb"),
    "ml": ("volume", 1.0, "ml"), "milliliter": ("volume", 1.0, "ml"), "milliliters": ("volume", 1.0, "ml"),
    "millilitre": ("volume", 1.0, "ml"), "millilitres": ("volume", 1.0, "ml"),
    "l": ("volume", 1000.0, "l"), "liter": ("volume", 1000.0, "l"), "liters": ("volume", 1000.0, "l"),
    "litre": ("volume", 1000.0, "l"), "litres": ("volume", 1000.0, "l"),
    "fl oz": ("volume", 29.5735, "fl oz"), "fluid ounce": ("volume", 29.5735, "fl oz"),
    "fluid ounces": ("volume", 29.5735, "fl oz"), "fl. oz": ("volume", 29.5735, "fl oz"),
    "cup": ("volume", 236.588, "cup"), "cups": ("volume", 236.588, "cup"),
    "tablespoon": ("volume", 14.7868, "tbsp"), "tablespoons": ("volume", 14.7868, "tbsp"),
    "tbsp": ("volume", 14.7868, "tbsp"), "tbs": ("volume", 14.7868, "tbsp"),
    "teaspoon": ("volume", 4.92892, "tsp"), "teaspoons": ("volume", 4.92892, "tsp"), "tsp": ("volume", 4.92892, "tsp"),
    "pint": ("volume", 473.176, "pint"), "pints": ("volume", 473.176, "pint"),
    "quart": ("volume", 946.353, "quart"), "quarts": ("volume", 946.353, "quart"),
}
# count and container units: converted through the food's own portions
COUNT_UNITS = ["slice", "slices", "piece", "pieces", "can", "cans", "bottle", "bottles", "glass", "glasses",
               "bowl", "bowls", "mug", "mugs", "packet", "packets", "package", "packages", "bar", "bars",
               "serving", "servings", "scoop", "scoops", "handful", "handfuls", "stick", "sticks", "link", "links",
               "patty", "patties", "fillet", "fillets", "wedge", "wedges", "strip", "strips", "box", "boxes",
               "container", "containers", "carton", "cartons", "jar", "jars", "plate", "plates", "shot", "shots",
               "pat", "pats", "sprig", "sprigs", "clove", "cloves", "leaf", "leaves", "square", "squares",
               "pouch", "pouches", "order", "orders", "spoonful", "spoonfuls", "dollop", "drizzle", "pinch",
               "dash", "splash", "sprinkle", "cube", "cubes", "bag", "bags", "tub", "carafe", "pitcher", "drumstick",
               "bite", "bites", "sip", "sips", "tube", "tubes", "forkful", "forkfuls", "pot", "pots", "punnet", "tray", "stack", "stacks"]
SIZES = ["extra small", "extra large", "small", "medium", "large", "regular", "jumbo", "mini", "big", "thin",
         "thick", "individual", "snack-size", "fun size", "king size", "standard", "huge", "massive", "giant",
         "tall", "tiny", "little", "generous", "hefty", "venti", "grande"]

def singular(word: str) -> str:
    """A word's singular by its ending ("berries" -> "berry", "tomatoes" -> "tomato", "cakes" -> "cake"); the one
    stemmer the parsers, portions and Stage 1's re-ranking share."""
    w = word.lower().strip()
    return w[:-3] + "y" if w.endswith("ies") else w[:-2] if w.endswith(("oes", "ches", "shes")) else \
        w[:-1] if w.endswith("s") and not w.endswith("ss") else w


def one_typo(a: str, b: str, swaps: bool = True) -> bool:
    """``a`` and ``b`` differ by one letter missing, added or changed, or (with ``swaps``) two neighbours swapped;
    the request parser's cue words and allergen nouns, and Stage 1's head nouns (without swaps), share it."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
        return len(diff) == 1 or (swaps and len(diff) == 2 and diff[1] == diff[0] + 1
                                  and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])
    short, long_ = (a, b) if len(a) < len(b) else (b, a)
    i = next((k for k, (x, y) in enumerate(zip(short, long_)) if x != y), len(short))
    return short[i:] == long_[i + 1:]


_NUM = r"(?:\d+\s+\d+/\d+|\d+/\d+|\d+(?:\.\d+)?|[½⅓⅔¼¾⅛⅕]|\d+\s*[½⅓⅔¼¾⅛⅕])"
_WORDNUM = "|".join(sorted((re.escape(w) for w in NUMBER_WORDS), key=len, reverse=True))
_UNIT = "|".join(sorted((re.escape(u) for u in list(UNITS) + COUNT_UNITS), key=len, reverse=True))
_SIZE = "|".join(sorted((re.escape(s) for s in SIZES), key=len, reverse=True))
# words between a size and its unit that say what the package is for ("a small single serving bag", "a snack-sized
# tub", "a school-sized container"): the unit is the bag, tub or container
_PACKAGING = r"single[- ]serv(?:e|ing)|single|snack[- ]siz(?:e|ed)|snack size|school[- ]siz(?:e|ed)|kids?[- ]siz(?:e|ed)|" \
             r"child[- ]siz(?:e|ed)|lunch[- ]siz(?:e|ed)|two-bar|individual|fun[- ]size"
QUANTITY_RE = re.compile(
    rf"(?<![\w.%])(?:(?P<num>{_NUM})(?![\d.])(?!\s*-?\s*(?:%|percent|inch|inches|in\b|\"|year|years|minutes|x\b|calories?|kcal|cal\b|proof|th\b|st\b|nd\b|rd\b|day|days|hours?))"
    rf"(?:\s*(?:-|to|–)\s*(?P<num2>{_NUM}))?|(?<!\bfrom )(?<!\bat )(?<!\bin )(?:(?<!\bon )|(?=an?\s+(?:(?:{_SIZE})\s+)?(?:{_UNIT})\b))(?<!\blike )"
    rf"(?<!\bthan )(?<!\babout )(?P<word>{_WORDNUM})\b)"
    rf"(?:\s+(?P<inner>{_NUM})\s*-?\s*(?P<innerunit>{_UNIT})\b)?"
    rf"\s*-?\s*(?:(?P<size>{_SIZE})\s+)?(?:(?:{_PACKAGING})\s+(?=(?:{_UNIT})\b))?"
    rf"(?:(?P<unit>{_UNIT})\b(?![- ]?siz)\.?)?(?:\s+of\b)?",   # not "bite-size"
    re.IGNORECASE)
MEAL_CONTEXT = re.compile(
    r"\b(?:(?:for|as|at|during|with)\s+(?:my\s+|a\s+|an\s+|the\s+|today's\s+|this\s+)?(?:quick\s+|light\s+|late\s+|early\s+|mid-morning\s+|afternoon\s+|evening\s+|morning\s+|school\s+)?"
    r"(?:breakfast|brunch|lunch|dinner|supper|snack|dessert|meal|afternoon snack|evening snack|midday meal|lunchtime|dinnertime)"
    r"(?:\s+(?:today|tonight|this morning|this afternoon|this evening))?)\b"
    r"|\b(?:a|an|my|today's|this)\s+(?:\w+\s+)?(?:breakfast|brunch|lunch|dinner|supper|snack|meal)"
    r"\s+(?:consisting of|that consists of|which consists of|that consisted of|which consisted of|that includes|"
    r"that included|which includes|that comprised|including|of|with|made up of)\b"
    r"|\b(?:breakfast|brunch|lunch|dinner|supper|snack)\s*(?:today|tonight)?\s*(?:is|was|includes|included|consists of)\b",
    re.IGNORECASE)
LEAD_IN = re.compile(
    r"^\s*(?:and|also|then|plus|along with|paired with|together with|alongside|with|as well as|i|i'm|i’m|i am|i've|i’ve|"
    r"i have|i had|i ate|i drank|i'll|i will|having|eating|drinking|enjoying|got|had|ate|drank|have|am|"
    r"some|of|a side of|side of|on the side|to drink|to eat|for|it|there|is|are|was|'m|’m|'ve|’ve|just|"
    r"today|tonight|this morning|grabbed|grabbing|snacking on|munching on|sipping on|sipping|treating myself to|"
    r"went for|going for|consuming|consumed|including|includes|featuring|that|which|plate of|bowl of|cup of|"
    r"glass of|serving of|portion of)\b[\s,]*", re.IGNORECASE)
# one character or one word per step (no nested repetition: a run of spaces must not backtrack exponentially)
TRAIL = re.compile(r"(?:[\s,;:.!]|\b(?:and|with|plus|along|also|a|an|the|of|some|on the side|i|to drink|too|as well|"
                   r"had|have|having|drinking|eating|drank|ate|enjoying|from|that's about|that is about|about|my)\b)+$",
                   re.IGNORECASE)
SPLIT = re.compile(r"[,;!?]|\.(?!\d)|\band\s+(?:had|have|drank|ate|drinking|eating|having|enjoying|i)\b|\band\b(?=\s+(?:a|an|some|\d|one|two|three|half))|\bwith\b(?=\s+(?:a|an|some|\d|one|two|three|half)\b)"
                   r"|\balong with\b|\bpaired with\b|\bplus\b|\bas well as\b|\bI also\b|\btogether with\b|\balongside\b"
                   r"|\band (?:then )?(?:grabbed|poured|dipped|enjoyed|added|finished|topped|washed)\b",
                   re.IGNORECASE)


_MASS = r"\d+(?:\.\d+)?\s*-?\s*(?:g|grams?|gr|kg|oz|ounces?|ml|milliliters?|millilitres?|fl oz|lbs?|pounds?)\b"
# "a burrito that weighs 285g" / "milk (244 g)" -> "285g of burrito" / "244 g of milk"
POSTFIX_WEIGHT = re.compile(
    rf"(?:\b(?:a|an|one|the|my|some)\s+)?(?P<food>[^,.;:()]{{1,120}}?)\s*(?:,\s*)?(?:\(\s*(?:about\s+|around\s+|roughly\s+)?"
    rf"(?P<q1>{_MASS})\s*\)|\b(?:that|which)?\s*(?:weighs|weighing|weighed|weighs in at|weighing in at|totaling|"
    rf"totalling|amounting to|that's|that is|which is|at)\s+(?:about\s+|around\s+|roughly\s+|approximately\s+)?"
    rf"(?P<q2>{_MASS}))",
    re.IGNORECASE)


# "22.2g of fresh chicken wings (22.2g of chicken fresh meat, wing)": a bracketed restatement of the same food
RESTATED = re.compile(rf"\(\s*{_MASS}\s+of\s+[^()]*\)", re.IGNORECASE)
# clauses that carry no food ("to wash it down", "additionally", "for flavor")
NO_FOOD_CLAUSE = re.compile(r"\b(?:to wash it (?:all )?down|to go with (?:it|them)|topped it (?:all )?off(?: with)?|additionally|"
                            r"for flavou?r(?:ing)?|(?:i'm |i am )?starting (?:my|the) (?:day|morning|breakfast|lunch|dinner)(?: off)?|"
                            r"i went with|i went for|i made myself|i made|whether it's from[^,.]*)\b", re.IGNORECASE)


# "a cucumber salad with 227 grams of olive oil": a dish given no amount of its own, then more oil or dressing than
# any dish takes (OIL_AS_DISH_G), is that mass of the dish made with the oil ("227 grams of cucumber salad with olive
# oil"); less is the oil's own amount ("bread with 15 g of olive oil")
OIL_AS_DISH_G = 40.0
DISH_WITH_OIL_MASS = re.compile(
    rf"\b(?:an?\s+)?(?P<dish>(?:(?!(?:and|a|an|the|of|with|plus|or|some|had|have|ate)\s)[A-Za-z'-]+\s+){{0,3}}"
    rf"(?:salad|stew|soup|couscous|macaroni|pasta|rice|sauce|vegetables))"
    rf"\s+(?:made\s+|cooked\s+|dressed\s+)?with\s+(?P<q>{_MASS})\s+of\s+(?P<oil>(?:[a-z-]+\s+){{0,2}}(?:oil|dressing))\b",
    re.IGNORECASE)


def _dish_with_oil_mass(text: str) -> str:
    def move(m: re.Match) -> str:
        grams = re.match(r"\s*(\d+(?:\.\d+)?)", m.group("q"))
        if not grams or float(grams.group(1)) <= OIL_AS_DISH_G or not re.search(r"\bg(?:rams?)?\b|\dg\b", m.group("q")):
            return m.group(0)
        return f"{m.group('q')} of {m.group('dish')} with {m.group('oil')}"
    return DISH_WITH_OIL_MASS.sub(move, text)


_ARTICLE = re.compile(r"\b(?P<prev>[\w']+)\s+(?:a|an|the|my|some|one)\s+", re.IGNORECASE)
# words after which an article is inside the food's name ("hot dog on a white bun", "cone in a waffle cone")
_IN_NAME = {"on", "in", "with", "of", "from", "and", "or", "into", "onto", "inside", "over", "under", "topped",
            "filled", "for", "like", "as", "to", "at", "than", "plus"}


def _move_postfix_weights(t: str) -> str:
    """ "I enjoyed a burrito weighing 110 grams" -> "I enjoyed 110 grams of burrito": the weight goes before the
    food, which starts after the first article that follows a word of the sentence, not of the food's name
    ("I enjoyed" is not the food weighed; "a hot dog on a white bun" is one food)."""
    def moved(m: re.Match) -> str:
        food = m.group("food").strip()
        cut = next((a for a in _ARTICLE.finditer(food) if a.group("prev").lower() not in _IN_NAME), None)
        before, food = (food[:cut.end("prev")], food[cut.end():]) if cut else ("", food)
        return f"{before} {m.group('q1') or m.group('q2')} of {food.strip()}"
    return POSTFIX_WEIGHT.sub(moved, t)


# descriptor phrases that the splitter can cut loose from their food ("pizza with a thin crust")
NOT_FOODS = {"crust", "thin crust", "thick crust", "regular crust", "skin", "the skin", "its skin", "skin eaten",
             "the skin eaten", "topping", "toppings", "side", "drink", "meal", "food", "dish", "serving", "portion",
             "water added", "no added salt", "without added salt", "salt added", "extra meat", "breakfast", "lunch",
             "dinner", "supper", "brunch", "snack",
             # what holds or gathers the foods, cut loose from them ("a mix of 20 g ...", "a hearty bowl")
             "mix", "blend", "medley", "combination", "assortment", "variety", "plate", "bowl", "dinner plate",
             "breakfast plate", "lunch plate", "hearty bowl", "big bowl", "full plate"}


DESCRIPTORS = {"raw", "cooked", "boiled", "fresh", "fried", "baked", "roasted", "grilled", "steamed", "plain",
               "unsweetened", "sweetened", "salted", "unsalted", "dried", "frozen", "canned", "ripe", "whole",
               "sliced", "chopped", "diced", "mashed", "drained", "peeled", "skinless", "boneless", "lean",
               "low-fat", "nonfat", "fat-free", "reduced-fat", "homemade", "store-bought", "prepared", "heated",
               "toasted", "broiled", "sauteed", "sautéed", "stewed", "smoked", "organic", "bottled", "hot", "cold",
               "iced", "warm", "large", "small", "medium", "regular", "shredded", "grated", "ground", "minced",
               "black", "neat", "pan-fried", "pan", "deep-fried", "air-fried", "poached", "scrambled",
               "reheated", "microwaved", "frosted", "warmed", "leftover", "defrosted", "thawed", "nuked", "chilled"}


@dataclass
class Mention:
    """One food mention: the food phrase and its amount as written."""

    phrase: str
    quantity: float | None      # None: unquantified ("some rice", "with ketchup")
    unit: str | None            # canonical unit name (g, oz, cup, tbsp, slice, …) or None for a plain count
    unit_kind: str              # "mass", "volume", "count" or "none"
    size: str | None = None     # small / medium / large …
    grams_as_written: float | None = None   # set when the text gives the mass directly
    text: str = ""              # the span it came from

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _to_float(s: str) -> float:
    s = s.strip()
    total = 0.0
    for uc, val in UNICODE_FRACTIONS.items():
        if uc in s:
            total += val
            s = s.replace(uc, "").strip()
    for part in s.split():
        num, _, den = part.partition("/")
        total += float(num) / float(den) if den else float(num)
    return total


# "chives that were steamed", "rice that I boiled", "maize flour which I've boiled": the state the clause gives,
# before the food ("steamed chives"), as USDA's names and the encoder read it
RELATIVE_STATE = re.compile(r"^(?P<food>.+?)\s+(?:that|which)\s+(?:(?:i|i've|i have|i had|we|were|was|are|is|had|"
                            r"has|have|been|just|freshly)\s+)+(?P<state>[a-z]+ed)\b(?P<rest>.*)$", re.IGNORECASE)


def _state_first(p: str) -> str:
    m = RELATIVE_STATE.match(p)
    return f"{m.group('state')} {m.group('food')}{m.group('rest')}".strip() if m else p


def _clean_phrase(p: str) -> str:
    p = p.strip(" ,;:.!?\"'“”")
    prev = None
    while prev != p:
        prev = p
        p = LEAD_IN.sub("", p).strip()
        p = TRAIL.sub("", p).strip()
    p = re.sub(r"^(?:of|the)\s+", "", p, flags=re.IGNORECASE)
    return _state_first(p.strip(" ,;:.!?\"'“”"))


def _quantity(m: re.Match) -> tuple[float | None, str | None, str, str | None, float | None]:
    unit_raw = (m.group("unit") or "").lower().rstrip(".")
    size = (m.group("size") or "").lower() or None
    if m.group("num"):
        q = _to_float(m.group("num"))
        if m.group("num2"):
            q = (q + _to_float(m.group("num2"))) / 2
    else:
        q = NUMBER_WORDS[m.group("word").lower()]
    grams = None
    if m.group("inner"):                       # "a 16.9 fl oz bottle", "1 (16 ounce) package"
        inner_unit = m.group("innerunit").lower()
        if inner_unit in UNITS:
            kind, factor, name = UNITS[inner_unit]
            amount = (q or 1) * _to_float(m.group("inner")) * factor
            if kind == "mass":
                return q, name, "mass", size, amount
            return (q or 1) * _to_float(m.group("inner")), name, "volume", size, None
    if unit_raw in UNITS:
        kind, factor, name = UNITS[unit_raw]
        if kind == "mass" and q is not None:
            grams = q * factor
        return q, name, kind, size, grams
    if unit_raw:
        keep = unit_raw in ("glasses", "boxes", "patties", "leaves", "pouches") or unit_raw.endswith("ss")
        return q, unit_raw if keep else unit_raw.removesuffix("s"), "count", size, None
    return q, None, ("count" if q is not None else "none"), size, None


def parse_meal(text: str) -> list[Mention]:
    """Split ``text`` into food mentions; raises ``ValueError`` on empty input."""
    if not text or not text.strip():
        raise ValueError("Empty meal description.")
    t = _dish_with_oil_mass(text.replace("’", "'").replace("–", "-"))
    t = MEAL_CONTEXT.sub(" , ", t)
    t = NO_FOOD_CLAUSE.sub(" , ", RESTATED.sub(" ", t))
    mentions: list[Mention] = []
    for seg in SPLIT.split(t):
        seg = _move_postfix_weights(seg).strip()
        if not seg:
            continue
        found = [m for m in QUANTITY_RE.finditer(seg) if m.group(0).strip()]
        # keep quantities that are followed by food words; chain "a glass of 248 g of milk" to the last one
        spans = []
        for i, m in enumerate(found):
            end = found[i + 1].start() if i + 1 < len(found) else len(seg)
            phrase = _clean_phrase(seg[m.end():end])
            if m.group("word") and not (m.group("unit") or m.group("size") or m.group("inner")) and not phrase:
                continue
            spans.append((m, phrase, end))
        if not spans:
            phrase = _clean_phrase(seg)
            if phrase and re.search(r"[a-zA-Z]{3,}", phrase):
                mentions.append(Mention(phrase, None, None, "none", text=seg))
            continue
        pending: list[re.Match] = []
        for m, phrase, end in spans:
            if not phrase:
                pending.append(m)
                continue
            q, unit, kind, size, grams = _quantity(m)
            # "a glass of 248 g of milk": the measured amount wins, the container word is dropped
            if pending and kind != "mass":
                pq, punit, pkind, psize, pgrams = _quantity(pending[-1])
                if pkind == "mass":
                    q, unit, kind, size, grams = pq, punit, pkind, psize or size, pgrams
            pending.clear()
            mentions.append(Mention(phrase, q, unit, kind, size, grams, text=seg[m.start():end].strip()))
        if pending and mentions:
            # a trailing amount with no food after it ("milk, 240 ml") belongs to the previous mention
            last = mentions[-1]
            q, unit, kind, size, grams = _quantity(pending[-1])
            if last.quantity is None:
                last.quantity, last.unit, last.unit_kind, last.size, last.grams_as_written = q, unit, kind, size, grams
    mentions = [m for m in mentions if m.phrase and m.phrase.lower() not in NOT_FOODS]
    if any(m.unit_kind == "mass" for m in mentions):
        # "105 white sorghum flour" among gram amounts: a bare number of 50 or more is grams, not a count
        for m in mentions:
            if m.unit is None and m.unit_kind == "count" and m.quantity is not None and m.quantity >= 50:
                m.unit, m.unit_kind, m.grams_as_written = "g", "mass", m.quantity
    # "1014 g of bottled, unsweetened water": a one-word phrase with an amount, then an amount-less phrase
    merged: list[Mention] = []
    for m in mentions:
        prev = merged[-1] if merged else None
        # "200 g of bananas, raw": a trailing descriptor belongs to the previous food
        if prev is not None and m.quantity is None and all(w in DESCRIPTORS for w in m.phrase.lower().split()):
            prev.phrase = f"{prev.phrase}, {m.phrase}"
            continue
        if prev is not None and m.quantity is None and prev.quantity is not None and len(prev.phrase.split()) == 1 \
                and prev.phrase.lower().endswith(("ed", "en", "ful", "less", "y", "ish")):
            prev.phrase = f"{prev.phrase} {m.phrase}"
            continue
        merged.append(m)
    return merged
