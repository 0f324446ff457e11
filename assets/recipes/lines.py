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
_NUM = r"(?:\d+\s*[½⅓⅔¼¾⅛⅕]|[½⅓⅔¼¾⅛⅕]|\d+\s+\d+/\d+|\d+/\d+|\d+(?:\.\d+)?)"
_ALL_UNITS = {**{u: UNITS[u][2] for u in UNITS}, **{u: u.rstrip("s") if u.endswith("s") and u[:-1] in COUNT_UNITS else u
                                                    for u in COUNT_UNITS}, **EXTRA_UNITS}
_UNIT_RE = "|".join(sorted((re.escape(u) for u in _ALL_UNITS), key=len, reverse=True))
LINE_RE = re.compile(
    rf"^\s*(?:(?P<num>{_NUM})(?:\s*(?:-|–|to|or)\s*(?P<num2>{_NUM}))?|(?P<word>a|an|one|two|three|four|six|twelve|a few|a couple))"
    rf"\s*(?:\(\s*(?P<pnum>{_NUM})\s*-?\s*(?P<punit>{_UNIT_RE})\.?\s*\)\s*)?"
    rf"(?:(?P<size>{'|'.join(SIZES)})\s+)?(?:(?P<unit>{_UNIT_RE})\b\.?\s+(?:of\s+)?)?(?P<rest>.*)$",
    re.IGNORECASE)
WORDS = {"a": 1, "an": 1, "one": 1, "two": 2, "three": 3, "four": 4, "six": 6, "twelve": 12, "a few": 3, "a couple": 2}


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
