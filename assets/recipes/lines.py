"""Ingredient-line parser: quantity, unit, food phrase and preparation notes, as printed in recipes.

Handles integers, decimals, fractions, mixed numbers, unicode fractions, ranges ("2 to 3", "2-3"), package
sizes ("1 (16 ounce) package"), "a pinch"/"to taste"; units of volume, weight, count and containers with their
abbreviations and plurals. Headings ("For the sauce:") and non-food lines ("cooking spray", "water") are
labelled as such instead of being forced onto a food.
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass

from runtime.meal_parser import COUNT_UNITS, SIZES, UNICODE_FRACTIONS, UNITS, _to_float

EXTRA_UNITS = {"c": "cup", "c.": "cup", "t": "tsp", "tbl": "tbsp", "tbsps": "tbsp", "tsps": "tsp", "qt": "quart",
               "pt": "pint", "gal": "gallon", "gallon": "gallon", "gallons": "gallon", "oz.": "oz", "lb.": "lb",
               "pkg": "package", "pkgs": "package", "envelope": "envelope", "envelopes": "envelope",
               "head": "head", "heads": "head", "bunch": "bunch", "bunches": "bunch", "ear": "ear", "ears": "ear",
               "stalk": "stalk", "stalks": "stalk", "sheet": "sheet", "sheets": "sheet", "loaf": "loaf",
               "loaves": "loaf", "fillet": "fillet", "dash": "dash", "dashes": "dash", "pinch": "pinch",
               "pinches": "pinch", "drop": "drop", "drops": "drop", "sprig": "sprig", "sprigs": "sprig"}
GALLON_ML = 3785.41
TINY_UNITS_G = {"pinch": 0.36, "dash": 0.6, "drop": 0.05}      # a pinch of salt ~0.36 g (1/16 tsp)
PREP_WORDS = ("chopped", "minced", "diced", "sliced", "divided", "to taste", "melted", "softened", "beaten",
              "peeled", "grated", "shredded", "crushed", "drained", "rinsed", "thawed", "cubed", "halved",
              "quartered", "trimmed", "cut into", "at room temperature", "room temperature", "finely", "thinly",
              "coarsely", "roughly", "or more", "or to taste", "as needed", "optional", "for garnish",
              "for serving", "packed", "lightly", "firmly", "sifted", "toasted", "deveined", "seeded", "cored",
              "julienned", "mashed", "squeezed", "juiced", "zested", "torn", "warmed", "cooled", "chilled",
              "separated", "cooked", "uncooked", "well", "pitted", "stemmed", "crumbled")
NON_FOOD = re.compile(r"^(?:cooking spray|nonstick cooking spray|non-stick cooking spray|vegetable cooking spray|"
                      r"ice|ice cubes?|crushed ice|water|cold water|hot water|warm water|boiling water|ice water|"
                      r"toothpicks?|skewers?|wooden skewers?|parchment paper|aluminum foil|kitchen twine|"
                      r"cheesecloth|paper towels?|special equipment.*|equipment.*|garnish.*)$", re.IGNORECASE)
HEADING = re.compile(r"^(?:for (?:the )?[\w\s,&'-]+:?|[A-Z][\w\s,&'-]{0,40}:|[\w\s]+ ingredients:?|-+|#.*)$", re.IGNORECASE)
_NUM = r"(?:\d+\s*[½⅓⅔¼¾⅛⅕]|[½⅓⅔¼¾⅛⅕]|\d+\s+\d+/\d+|\d+/\d+|\d+(?:\.\d+)?|\.\d+)"
_ALL_UNITS = {**{u: UNITS[u][2] for u in UNITS}, **{u: u.rstrip("s") if u.endswith("s") and u[:-1] in COUNT_UNITS else u
                                                    for u in COUNT_UNITS}, **EXTRA_UNITS}
_UNIT_RE = "|".join(sorted((re.escape(u) for u in _ALL_UNITS), key=len, reverse=True))
LINE_RE = re.compile(
    rf"^\s*(?:(?P<num>{_NUM})(?:\s*(?:-|–|to|or)\s*(?P<num2>{_NUM}))?|(?P<word>(?:a few|a couple|an|a|one|two|three|four|six|twelve)\b))"
    rf"\s*(?:\(\s*(?P<pnum>{_NUM})\s*-?\s*(?P<punit>{_UNIT_RE})\.?\s*\)\s*)?"
    rf"(?:(?P<size>{'|'.join(SIZES)})\s+)?(?:(?P<unit>{_UNIT_RE})\b\.?\s+(?:of\s+)?)?(?P<rest>.*)$",
    re.IGNORECASE)
WORDS = {"a": 1, "an": 1, "one": 1, "two": 2, "three": 3, "four": 4, "six": 6, "twelve": 12, "a few": 3, "a couple": 2}


# grams per mass unit: the meal parser's own units, and "kilo(s)"
_MASS_FACTOR = {u: factor for u, (kind, factor, _) in UNITS.items() if kind == "mass"} | {"kilo": 1000.0, "kilos": 1000.0}
_QTY = r"(?:\d+\s+\d+/\d+|\d+/\d+|\d*\.\d+|\d+|[½⅓⅔¼¾⅛])"
# a mass anywhere in the line: "(about 8 ounces each)", "5- to 6-pound", "(2 to 3 pound)", ", 2 1/2 to 3 lb."
STATED_MASS = re.compile(
    rf"(?<![\w/.])(?P<a>{_QTY})(?:\s*-?\s*(?:-|–|to|or)\s*(?P<b>{_QTY}))?\s*-?\s*"
    r"(?P<u>kilograms?|kilos?|kg|grams?|g|ounces?|oz|pounds?|lbs?)\.?(?!\w)"
    r"(?P<tail>\s*(?:each|apiece|total|in all|altogether)\b)?", re.IGNORECASE)
_FLUID_OZ = re.compile(r"\bfl(?:uid)?\.?\s*(?:oz|ounces?)\b", re.IGNORECASE)
_NOT_THIS_FOOD = re.compile(r"\b(?:from|of an?|plus|makes|yields?)\s+(?:an?\s+|about\s+|one\s+)*$", re.IGNORECASE)
_PER_ITEM_LEAD = re.compile(rf"^\s*(?:{_NUM}|a|an|one|two|three|four|six|twelve)\s*(?:x\s*|\(\s*(?:about\s+)?)?$",
                            re.IGNORECASE)
_CONTAINER = re.compile(r"^(?:cans?|packages?|pkgs?|box(?:es)?|jars?|bags?|bottles?|containers?|cartons?|tubs?|"
                        r"envelopes?|packets?|blocks?|bars?|pieces?|bunch(?:es)?|heads?|logs?|wheels?)\s+(?:of\s+)?",
                        re.IGNORECASE)
_METRIC_TWIN = re.compile(r"^(?:cups?|ounces?|oz|pounds?|lbs?|tablespoons?|tbsp|teaspoons?|tsp)?\s*/\s*\d+(?:\.\d+)?"
                          r"\s*(?:g|ml|kg|l)\b\.?\s*", re.IGNORECASE)
_LEAD = re.compile(r"^(?:(?:about|approximately|roughly|around|scant|generous)\s+(?=[\d½⅓⅔¼¾⅛]|a\b|an\b|one\b)|"
                   r"accompaniments?\s*:\s*|to serve\s*:\s*|serving suggestions?\s*:\s*)", re.IGNORECASE)
MAX_LINE_GRAMS = 15_000.0       # a stated mass above this (a 33-pound turkey) is read as a typo, not used


def _mass_number(s: str) -> float:
    """A quantity of :data:`STATED_MASS`; "31/2" (a lost space) reads as 3 1/2."""
    s = re.sub(r"^(\d)(\d)/(\d)$", lambda m: f"{m[1]} {m[2]}/{m[3]}" if int(m[2]) < int(m[3]) else m[0], s.strip())
    return _num(s)


def _without_sizes(food: str) -> str:
    """The food phrase without the sizes a line prints before it: "15-ounce can cannellini" -> "cannellini",
    "ounces/400 g spaghetti" -> "spaghetti", "6- to 8-ounce filet mignon steaks" -> "filet mignon steaks"."""
    t = re.sub(r"^x\s*", "", _METRIC_TWIN.sub("", food), flags=re.IGNORECASE)     # "4 x 6oz duck breasts"
    m = STATED_MASS.match(t) or re.match(r"-?\s*(?:kilograms?|kg|grams?|ounces?|oz|pounds?|lbs?)\.?(?=\s)", t, re.I)
    if m:                                     # "1 1/2-pound flank steak": the count's parse left "-pound"
        t = _CONTAINER.sub("", t[m.end():].lstrip(" -"))
    t = " ".join(STATED_MASS.sub(" ", t).split())
    return t.strip(" ,.;:-") or food


def stated_mass(line: str, quantity: float | None) -> float | None:
    """Grams of the food that a line states beside its count or volume, or None.

    "1 (2 to 3 pound) whole chicken", "1 5-to 6-pound leg of lamb", "4 x 6oz duck breasts" and "4 chicken breast
    halves (about 8 ounces each)" give a mass per item, times the count; "3 medium eggplants (2 pounds total)",
    "12 large figs (about 1 1/2 pounds)" and "1 beef tenderloin, 2 1/2 to 3 lb." the whole line's mass. A
    leading "1 1/4-ounce envelope" is one quarter-ounce envelope, a leading "1 1/2-pound steak" one steak of a
    pound and a half. Masses of something else ("(from a 15-ounce package)", "from about 3 1/2 lb carrots") and
    fluid ounces are not the food's mass."""
    text = _FLUID_OZ.sub(" ", line)
    for m in STATED_MASS.finditer(text):
        pre = text[:m.start()]
        if _NOT_THIS_FOOD.search(pre):
            continue
        factor = _MASS_FACTOR[m["u"].lower()]
        a, count = m["a"], 1.0
        whole, _, frac = a.partition(" ")
        if not pre.strip() and frac and "/" in frac and factor < 100 and not m["b"]:
            count, a = float(whole), frac     # a leading "1 1/4-ounce envelope": one 1/4 oz envelope
        size = _mass_number(a) if not m["b"] else (_mass_number(a) + _mass_number(m["b"])) / 2
        if not pre.strip():                   # the line opens with the size: "1 1/2-pound flank steak"
            grams = count * size * factor
        else:
            tail = (m["tail"] or "").strip().lower()
            sized = re.search(r"-\s*$", text[:m.start("u")]) is not None and "(" not in pre   # "5 long 10-ounce yams"
            per_item = tail in ("each", "apiece") or (not tail and (sized or _PER_ITEM_LEAD.match(pre) is not None))
            grams = size * factor * ((quantity or 1.0) if per_item else 1.0)
        return grams if 0 < grams <= MAX_LINE_GRAMS else None
    return None


@dataclass
class ParsedLine:
    """One ingredient line, parsed."""

    raw: str
    kind: str                      # food | heading | non_food | unparsed
    quantity: float | None = None
    unit: str | None = None        # canonical unit name
    unit_kind: str = "none"        # mass | volume | count | none
    food: str = ""
    prep: str = ""
    grams_as_written: float | None = None   # mass units, and package sizes in mass units
    ml_as_written: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def _num(s: str) -> float:
    s = s.strip()
    for uc in UNICODE_FRACTIONS:
        if uc in s and s != uc:
            s = s.replace(uc, f" {uc}")
    return _to_float(s)


def split_prep(text: str) -> tuple[str, str]:
    """Separate the food phrase from preparation notes ("onion, finely chopped" -> "onion", "finely chopped")."""
    t = re.sub(r"\([^)]*\)", " ", text)
    t = re.sub(r"[®™*]", "", t)
    head, _, tail = t.partition(",")
    prep = [tail.strip()] if tail.strip() else []
    words = head.split()
    kept = []
    for w in words:
        if w.lower().strip(".;") in PREP_WORDS or w.lower().endswith("ly") and len(w) > 4:
            prep.append(w)
        else:
            kept.append(w)
    food = " ".join(kept)
    food = re.split(r"\s+(?:or|and/or)\s+(?=\d)", food)[0]          # "8 oz shrimp or 8 oz chicken"
    food = re.sub(r"\s+(?:to taste|as needed|for garnish|for serving|or more|plus more.*)$", "", food, flags=re.I)
    return food.strip(" .;:-"), ", ".join(p for p in prep if p)


def parse_line(raw: str) -> ParsedLine:
    """Parse one printed ingredient line."""
    line = " ".join(str(raw).replace("\u2009", " ").split())
    line = _LEAD.sub("", line) or line        # "About 2 tablespoons olive oil", "Accompaniment: lime wedges"
    if not line:
        return ParsedLine(raw, "unparsed")
    if HEADING.match(line) and not re.match(rf"^{_NUM}", line):
        return ParsedLine(raw, "heading")
    m = LINE_RE.match(line)
    if m and (m.group("num") or m.group("word")) and m.group("rest").strip():
        q = _num(m.group("num")) if m.group("num") else WORDS[m.group("word").lower()]
        if m.group("num2"):
            q = (q + _num(m.group("num2"))) / 2
        food, prep = split_prep(m.group("rest"))
        unit_raw = (m.group("unit") or "").lower().rstrip(".")
        unit = _ALL_UNITS.get(unit_raw) if unit_raw else None
        p = ParsedLine(raw, "food", q, unit, "count" if unit or q else "none", food, prep)
        if m.group("punit"):                                  # "1 (16 ounce) package"
            pu = m.group("punit").lower().rstrip(".")
            if pu in UNITS:
                kind, factor, name = UNITS[pu]
                amount = q * _num(m.group("pnum")) * factor
                if kind == "mass":
                    p.grams_as_written = amount
                    p.unit_kind = "mass"
                else:
                    p.ml_as_written = amount
                    p.unit_kind = "volume"
        elif unit_raw in UNITS:
            kind, factor, name = UNITS[unit_raw]
            p.unit_kind = kind
            if kind == "mass":
                p.grams_as_written = q * factor
            else:
                p.ml_as_written = q * factor
        elif unit == "gallon":
            p.unit_kind, p.ml_as_written = "volume", q * GALLON_ML
        elif unit in TINY_UNITS_G:
            p.unit_kind, p.grams_as_written = "mass", q * TINY_UNITS_G[unit]
        elif m.group("size") and not unit:
            p.unit = m.group("size").lower()
        if p.grams_as_written is None:        # a mass stated beside the count or volume is the cook's own
            g = stated_mass(line, q)
            if g is not None:
                p.grams_as_written, p.unit_kind = g, "mass"
        twin = _METRIC_TWIN.match(food)          # "1/2 cup/120 ml apple cider": the metric amount is printed too
        if twin and p.grams_as_written is None and p.ml_as_written is None:
            amount, unit_m = re.search(r"(\d+(?:\.\d+)?)\s*(g|ml|kg|l)\b", twin.group(0), re.I).groups()
            factor = {"g": 1.0, "kg": 1000.0, "ml": 1.0, "l": 1000.0}[unit_m.lower()]
            if unit_m.lower() in ("g", "kg"):
                p.grams_as_written, p.unit_kind = float(amount) * factor, "mass"
            else:
                p.ml_as_written, p.unit_kind = float(amount) * factor, "volume"
        p.food = food = _without_sizes(food)
        if NON_FOOD.match(food):
            p.kind = "non_food"
        return p if p.food else ParsedLine(raw, "unparsed")
    food, prep = split_prep(line)
    if NON_FOOD.match(food):
        return ParsedLine(raw, "non_food", food=food, prep=prep)
    if re.search(r"\bto taste\b|\bas needed\b|\bfor (?:garnish|serving|dusting|frying|greasing)\b|\boptional\b|^pinch", line, re.I) \
            or re.search(r"[a-z]{3,}", food, re.I):
        # unquantified food ("salt to taste", "fresh parsley for garnish"): a food with no amount
        return ParsedLine(raw, "food", None, None, "none", food, prep)
    return ParsedLine(raw, "unparsed")
