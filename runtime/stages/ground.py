"""Stage 1, food mention → nutrition: ground each mention to a canonical food and convert it to grams.

Each mention phrase is encoded as a text query. Where GAT vectors are in the catalog, the text top-1 match's
GAT vector serves as the pseudo-anchor ``q_gat*`` and all foods are ranked by the hybrid primitive; without
them the ranking is the text cosine alone (``catalog.mode`` says which). The hybrid top-k is re-ranked by word
overlap, food-state consistency and food family; the amount is converted to grams through the matched food's
portions (``runtime/portions.py``) and the nutrients are summed.

Cuisine mode (``ground(..., cuisine=True)``, used for meal descriptions from any country): aliases of other
cuisines, the wet-state check, plain names to plain foods, and composite dishes decomposed into their standard
recipes' ingredients (``runtime/cuisine.py``); every item says whether it was grounded and, if not, why.

Over 250 lines because the re-ranking terms, the plain-name rule and the cuisine mode belong to Stage 1 and
nowhere else.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from runtime import lexicon as lx
from runtime.catalog import BRAND, NUTRIENTS, FoodCatalog
from runtime.config import HomeLayout
from runtime.cuisine import Dish, alias_phrase, match_dish
from runtime.meal_parser import Mention, one_typo, singular
from runtime.portions import grams_for, per_unit, weighed_as_said
from runtime.retrieval import hybrid_scores, top_k
from runtime.stages.person_terms import (FoodVocabulary, content_words, extra_words, name_head_missing,
                                         unasked_additions)
from runtime.text_encoder import TextEncoder, get_encoder

DEFAULT_ALPHA = 0.5   # the one default α of the hybrid primitive (the paper's setting)

# Food-state consistency between a mention and a candidate name (a re-ranking term over the hybrid top-k):
# a candidate in a preserved or dry state the mention does not name ("fresh peach" vs "Peach, dried"), or a raw
# or dry candidate for a mention that says it was cooked, is pushed down by STATE_PENALTY.
DRY_STATES = {"dried", "dry", "powder", "powdered", "dehydrated", "candied", "mix", "unprepared", "concentrate",
              "concentrated", "flour", "freeze-dried", "uncooked", "instant"}
COOKED = {"cooked", "boiled", "fried", "baked", "roasted", "grilled", "steamed", "stewed", "sauteed", "sautéed",
          "broiled", "braised", "poached", "toasted", "prepared", "reconstituted", "porridge", "scrambled",
          "mashed", "pureed", "puréed", "seared", "stir-fried", "charred", "blackened", "microwaved", "reheated"}
RAWISH = {"raw", "uncooked", "unprepared", "dry"}
# where a food was made, when the mention does not say so ("Broccoli, cooked, from restaurant" for "steamed
# broccoli"): a restaurant's version carries its added fat and salt, so it is pushed down too
SETTING_WORDS = {"restaurant", "restaurants"}
STATE_PENALTY = 0.08
LEXICAL_WEIGHT = 0.10
# A candidate whose family (the name before the first comma: "Pie" in "Pie, oatmeal") is absent from the
# mention is a different food that merely mentions it; pushed down by FAMILY_PENALTY × the absent share.
FAMILY_PENALTY = 0.08
# A drink or a cooked, water-holding dish ("maize porridge", "fruit punch", "boiled sorghum") cannot be a food
# that is over ``WET_MAX_CARB`` g carbohydrate per 100 g (a flour, a powder mix, a dry cereal, a candy); such a
# candidate is pushed down by WET_PENALTY (cuisine mode only). Words that say the food is dry switch it off.
WET_WORDS = {"porridge", "soup", "drink", "drinks", "beverage", "juice", "infusion", "brewed", "tea", "coffee",
             "punch", "boiled", "cooked", "stew", "stewed", "broth", "gruel", "steamed", "reconstituted", "water",
             "milk", "lemonade", "soda", "smoothie", "shake", "cocktail", "wine", "beer", "nectar", "prepared"}
DRY_WORDS = {"flour", "powder", "powdered", "dry", "dried", "raw", "uncooked", "mix", "meal", "flakes", "cereal",
             "bread", "crackers", "cookies", "biscuits", "cake", "chips", "roasted", "toasted", "fried", "baked",
             "bar", "bars", "granola"}
DRY_NAME_WORDS = {"raw", "dry", "uncooked", "unprepared", "mix", "powder", "dehydrated", "instant"}
# A person's own words only (``ground_plain``): the food a mention names is its last word ("blueberry scone" is a
# scone, "garlic naan" a naan); a candidate without it is pushed down by HEAD_PENALTY, and one whose name adds a
# qualifier the person did not say ("Cake, carrot, diet", "Whiskey and ginger ale") by QUALIFIER_PENALTY each.
HEAD_PENALTY = 0.08
QUALIFIER_PENALTY = 0.06
UNASKED_QUALIFIERS = {"diet", "juice", "sandwich", "sandwiches", "french", "whiskey", "honey", "tail", "substitute",
                      "imitation", "dietetic", "babyfood", "toddler", "fried", "candied", "chocolate", "light", "lite",
                      # baby foods, school lunches, an ingredient form, a meatless or reduced version: never what a
                      # person means by the plain name
                      "baby", "junior", "strained", "infant", "school", "cafeteria", "ingredient", "vegetarian",
                      "reduced", "lowfat", "nonfat", "low", "meatless",
                      # a preserved form the person did not say ("sliced strawberries" are not frozen and sweetened)
                      "frozen", "canned", "sweetened",
                      # the hyphenated forms the names also use ("Muffin, ..., low-fat")
                      "low-fat", "reduced-fat", "fat-free", "non-fat", "sugar-free", "low-sodium", "reduced-sodium"}
# the further person-mode terms (``runtime/stages/person_terms.py``): per added food the person did not name, a
# compound name whose own head noun they did not say, and per unsaid word of the name
ADDITION_PENALTY = 0.06
NAME_HEAD_PENALTY = 0.08
EXTRA_WORD_PENALTY = 0.01
# foods whose names contain every content word of the mention join the person-mode candidates (the best of them
# by score, up to this many), so the plain form is reached where the encoder's top-k missed it
CONTAINING_K = 20
ANCHOR_K = 5          # person mode: the pseudo-anchor is the best of these text matches the mention's state allows
PERSON_K = 20
WET_MAX_CARB = 45.0
WET_PENALTY = 0.15
# a food's name that is only its family and plain-state words ("Peaches, yellow, raw", "Egg, whole, raw, fresh")
PLAIN_NAME = re.compile(r"^[^,]+(?:,\s*(?:raw|nfs|plain|whole|regular|cooked|fresh|yellow|ripe|boiled|"
                        r"all commercial varieties|with skin|excluding [a-z ]+))*\s*$", re.IGNORECASE)
CUISINE_K = 30        # cuisine mode re-ranks a deeper top-k, so a cooked form ranked below its dry forms is reached
# A mention is reported as not grounded when its best food shares none of its content words, or when the best
# re-ranked score is under GROUNDED_MIN_SCORE for the retrieval mode (measured on dev, non-USA mentions: under
# 0.70 hybrid, 46 % miss by over 7.5 g carb against 16 % above 0.90; text-only scores run lower, and under 0.60
# 25 % miss against 9 % above 0.90).
GROUNDED_MIN_SCORE = {"hybrid": 0.70, "text-only": 0.60}
# an amount the match has no portion for is weighed by the portions of the nearest of the next BORROW_K
# candidates in the same USDA category, scored within BORROW_MARGIN of the match, that has one
# (``Grounder.grams_of``)
BORROW_K = 10
BORROW_MARGIN = 0.10
# where no such candidate has one either, the median of that unit over the KB's foods of the match's category,
# when at least this many foods have it
CATEGORY_UNIT_MIN = 3
# units whose portions in USDA's tables are as often a retail size (SR Legacy's "1 package (10 oz)", "1 bottle
# (2 liter)") or a restaurant's as what one person eats: the category median is not taken for them
NO_MEDIAN_UNITS = {"package", "packages", "bag", "bags", "box", "boxes", "jar", "jars", "can", "cans", "bottle",
                   "bottles", "serving", "servings", "order", "orders", "plate", "plates", "bowl", "bowls",
                   # and a unit that is one size for one food and another for the next in the same category: a
                   # stick of butter is 113 g, a cheese stick 28 g
                   "stick", "sticks"}
_STOP = {"of", "with", "and", "the", "a", "an", "in", "on", "from", "my", "some", "for", "to", "or", "made", "style",
         "type", "fresh", "plain", "regular", "homemade", "own", "recipe"}
_WORD = re.compile(r"[a-zà-ÿ]+(?:-[a-zà-ÿ]+)?")


UNSPECIFIED = re.compile(r",\s*(?:nfs|ns as to)\b", re.IGNORECASE)
_GENERIC_REST = re.compile(r"^[^,]+(?:,\s*(?:nfs|ns as to [^,]+|cooked|raw|plain|fresh|regular|excluding [^,]+|"
                           r"lean and fat eaten|all commercial varieties|all types|all varieties))+$", re.IGNORECASE)
# SR Legacy's way of naming a food's plain form: the plain word right after the family ("Bagels, plain, enriched,
# with calcium propionate (...)", "Oranges, raw, navels", "Milk, whole, 3.25% milkfat, with added vitamin D")
SR_PLAIN = re.compile(r"^[^,]+,\s*(?:raw|plain|whole|regular|cooked|boiled|fresh)\s*(?:,|$)", re.IGNORECASE)
# a state said before a plain name ("raw orange", "boiled egg"): the plain food in that state
PLAIN_STATES = {"raw", "fresh", "plain", "cooked", "boiled", "whole", "ripe"}


def _plainness(name: str) -> int:
    """0 for a name that is its head and FNDDS's unspecified forms ("Pork chop, NS as to cooking method, NS as to
    fat eaten"), 1 for a head with only plain-state words ("Apple, raw"), 2 for anything more specific."""
    if not _GENERIC_REST.match(name):
        return 2
    return 0 if re.search(r",\s*(?:nfs|ns as to|excluding)\b", name, re.IGNORECASE) else 1


def state_penalty(phrase: str, name: str) -> float:
    """How inconsistent the food state of candidate ``name`` is with the mention ``phrase`` (0, 1 or 2 units)."""
    pw = set(_WORD.findall(phrase.lower()))
    nw = set(_WORD.findall(name.lower()))
    units = 0.0
    if (nw & DRY_STATES) - pw and not (pw & DRY_STATES):
        units += 1.0
    if pw & COOKED and nw & RAWISH and not pw & RAWISH:
        units += 1.0
    if nw & SETTING_WORDS and not pw & (SETTING_WORDS | {"takeout", "take-out", "diner", "ordered", "chain"}):
        units += 1.0
    return units


NOT_BRANDS = {"NFS", "NS", "USDA", "FDA", "TM", "II", "III"}    # capitals in USDA names that are not a brand


def brand_penalty(phrase: str, name: str) -> float:
    """1 when candidate ``name`` is a branded product (KELLOGG'S, McDONALD'S) whose brand the mention does not
    name: "McDONALD'S, Bacon Ranch Salad with Grilled Chicken" for "a big salad w grilled chicken"."""
    brands = [b.group(0) for b in BRAND.finditer(name) if b.group(0).upper() not in NOT_BRANDS]
    if not brands:
        return 0.0
    said = {w.rstrip("s") for w in _WORD.findall(phrase.lower().replace("'", ""))}
    named = {w.rstrip("s") for b in brands for w in _WORD.findall(b.lower().replace("'", "")) if len(w) > 2}
    return 0.0 if said & named else 1.0


# where a mention that names a dish goes on to say what is in it ("kale salad with chickpeas", "smoothie made w
# soy milk"): its head noun is the dish's, before these words
_INGREDIENTS_FOLLOW = re.compile(r"\s(?:made\s+)?(?:with|w/?)\s|\s(?:made|topped|filled|stuffed)\s", re.IGNORECASE)


def head_missing(phrase: str, name: str) -> float:
    """1 when the mention's head noun (its last content word, before any "with ..." that lists what the dish
    holds; singular, or one letter off) is not in ``name``."""
    words = [singular(w) for w in _WORD.findall(_INGREDIENTS_FOLLOW.split(phrase.lower())[0]) if w not in _STOP]
    if not words:
        return 0.0
    head = words[-1]
    nw = {singular(w) for w in _WORD.findall(name.lower())}
    # "toast" is in "toasted", "sandwhich" one letter from "sandwich"
    return 0.0 if any(w.startswith(head) or (len(head) > 4 and one_typo(head, w, swaps=False)) for w in nw) else 1.0


# a fat level the mention states ("2% milk", "skim", "low-fat yogurt") allows the reduced-fat names
FAT_LEVEL = re.compile(r"\d\s*%|\b(?:skim|skimmed|semi-skimmed|nonfat|non-fat|fat[- ]free|low[- ]?fat|lowfat|light|lite|"
                       r"reduced|lean)\b", re.IGNORECASE)
FAT_QUALIFIERS = {"reduced", "lowfat", "nonfat", "low", "light", "lite", "low-fat", "reduced-fat", "fat-free", "non-fat"}


def unasked_qualifiers(phrase: str, name: str) -> float:
    """How many of :data:`UNASKED_QUALIFIERS` the candidate's name has and the mention does not."""
    pw = set(_WORD.findall(phrase.lower()))
    if FAT_LEVEL.search(phrase):
        pw |= FAT_QUALIFIERS
    return float(len((set(_WORD.findall(name.lower())) & UNASKED_QUALIFIERS) - pw))


def family_mismatch(phrase: str, name: str) -> float:
    """Share of the candidate's family words (before its first comma) that the mention does not contain."""
    fam = {singular(w) for w in _WORD.findall(name.split(",")[0].lower()) if w not in _STOP}
    if not fam:
        return 0.0
    pw = {singular(w) for w in _WORD.findall(phrase.lower())}
    return len(fam - pw) / len(fam)


def wet_conflict(phrase: str, name: str, carb_per_100g: float) -> float:
    """1 when candidate ``name`` is a dry, carbohydrate-dense food (over ``WET_MAX_CARB`` g per 100 g) that the
    mention does not call dry, and either the mention names a drink or a cooked dish or the candidate's name
    says it is raw, dry or a mix (grains and pulses are eaten cooked unless the meal says otherwise)."""
    if carb_per_100g <= WET_MAX_CARB:
        return 0.0
    pw = set(_WORD.findall(phrase.lower()))
    if pw & DRY_WORDS:
        return 0.0
    if pw & WET_WORDS:
        return 1.0
    return 1.0 if set(_WORD.findall(name.lower())) & DRY_NAME_WORDS else 0.0


WEIGHED_MEAL_METHOD = "0 g: no amount in a meal that weighs its foods"
DRESSED_NAME = re.compile(r"\b(?:oil|dressing|vinaigrette|mayonnaise|fat added|fried)\b", re.IGNORECASE)
DRESSED_METHOD = "0 g: the food it was named with already has its oil or dressing"


def fold_dressing(items: list["GroundedItem"]) -> None:
    """A food named with its oil ("cucumber salad with olive oil") whose own match already has one ("Cucumber
    salad, made with Italian dressing") takes the oil's grams itself, so the oil is not counted twice (in place)."""
    if len(items) != 2 or not DRESSED_NAME.search(_LEFT_OUT.sub(" ", items[0].name)) or items[0].grams <= 0:
        return
    base, oil = items
    factor = (base.grams + oil.grams) / base.grams
    base.nutrients = {k: v * factor for k, v in base.nutrients.items()}
    base.grams += oil.grams
    oil.grams, oil.grams_method = 0.0, DRESSED_METHOD
    oil.nutrients = {k: 0.0 for k in oil.nutrients}


def unweighed_echo(item: "GroundedItem") -> bool:
    """In a meal that gives its foods in grams, a mention without grams that has no amount at all or grounds to
    nothing ("a touch of sweetness", "I forgot to mention") is an echo or a figure of speech, not a food eaten."""
    m = item.mention
    return m.grams_as_written is None and item.part_of is None and (m.quantity is None or not item.grounded)


SANDWICH_OVERLAP = 0.5
# a sandwich whose best food adds this many words the mention did not say ("Sausage, egg and cheese breakfast
# biscuit" for "sausage on a biscuit": 3) is not that sandwich: it is decomposed into its bread and filling. Set
# on dev: at 2, FNDDS's "Cheeseburger, on white bun, 1 small patty" for "cheeseburger on a white bun" came apart
SANDWICH_EXTRA = 3


FAMILY = "family: "


def _family(name: str) -> str:
    """A food's family: the first word of its name, singular ("Yogurt, plain, whole milk" and "Yogurt tube": yogurt)."""
    words = _WORD.findall(name.lower())
    return singular(words[0]) if words else ""


def names_dish(name: str, dish: Dish, phrase: str = "") -> bool:
    """Whether a food's name names the dish itself (all content words of the dish's name are in it); for a
    sandwich, also at least ``SANDWICH_OVERLAP`` of the mention's words, since "sandwich" alone is in an ice-cream
    sandwich as much as in the hot dog sandwich the mention names."""
    words = {singular(w) for w in _WORD.findall(dish.name.lower()) if w not in _STOP}
    nw = {singular(w) for w in _WORD.findall(name.lower())}
    if dish.name == "sandwich" and phrase and lexical_overlap(phrase, name) < SANDWICH_OVERLAP:
        return False
    return words <= nw


# what is put on or in a food, named first in USDA's names ("Salad dressing, bacon and tomato", "Spices, fenugreek
# seed", "Sauce, pasta"): never what a meal's item means unless the mention says it
CONDIMENT_FAMILIES = re.compile(r"^(?:salad dressings?|dressings?|sauces?|gravy|gravies|spices|seasonings?|toppings?|"
                                r"syrups?|dips?|marinades?|condiments?)\s*(?:,|$)", re.IGNORECASE)


def condiment_unsaid(phrase: str, name: str) -> float:
    """1 when ``name`` is a condiment or seasoning (:data:`CONDIMENT_FAMILIES`) whose family word the mention does
    not say ("tomato salad" is not "Salad dressing, bacon and tomato"; cuisine mode)."""
    m = CONDIMENT_FAMILIES.match(name)
    if not m:
        return 0.0
    fam = {singular(w) for w in _WORD.findall(m.group(0).lower())}
    said = {singular(w) for w in _WORD.findall(phrase.lower())}
    return 0.0 if fam & (said - {"salad"}) else 1.0        # "salad" alone does not name a salad dressing


def person_order_penalty(phrase: str, name: str, carb_per_100g: float) -> float:
    """How far a person's own words push candidate ``name`` down the order: head noun, unsaid qualifiers, foods
    and words the name adds, and a dry food for a cooked one ("wild rice" is eaten cooked)."""
    return (HEAD_PENALTY * head_missing(phrase, name) + QUALIFIER_PENALTY * unasked_qualifiers(phrase, name)
            + ADDITION_PENALTY * unasked_additions(phrase, name) + NAME_HEAD_PENALTY * name_head_missing(phrase, name)
            + EXTRA_WORD_PENALTY * extra_words(phrase, name) + WET_PENALTY * wet_conflict(phrase, name, carb_per_100g))


# a name that leaves out what a food normally has ("Meatballs, meatless", "Pizza, no cheese"): not what a mention
# means unless it says so ("veggie", "meat-free" and the like say meatless)
MEATLESS_NAME = {"meatless", "vegetarian", "vegan"}
LEFT_OUT_PENALTY = 0.15     # as large as the wet-state one: the encoder scores "Meatballs, meatless" 0.13 over a meat one
MEATLESS_SAID = re.compile(r"\b(?:meatless|vegetarian|vegan|veggie|meat[- ]free|plant[- ]based|(?:no|without)(?: any)? meat|"
                           r"soy|tofu|seitan|tempeh|bean|lentil)", re.IGNORECASE)
ALCOHOLIC_NAME = re.compile(r"(?<!non)(?<!non-)\balcoholic\b")
ALCOHOL_SAID = re.compile(r"\b(?:alcoholic|alcohol|spiked|wine|beer|rum|vodka|gin|whiskey|whisky|brandy|liqueur|"
                          r"tequila|cocktail|sangria|champagne|cider|punch with)\b", re.IGNORECASE)
# what a name or a mention says is left out: the word after "no" or "without" ("no added fat": fat), or before "-free"
_LEFT_OUT = re.compile(r"\b(?:no|without)\s+(?:any\s+|added\s+)?([a-z]+)|\b([a-z]+)[- ]free\b", re.IGNORECASE)


# the organs and other parts of an animal sold as foods of their own ("Beef liver, fried", "Beef, cow head",
# "Pork skin, boiled", "Pork, pig's feet"): not what a mention that names the meat plainly means ("fried beef",
# "boiled pig meat"); and a dish of beans "with meat" is not boiled beans
VARIETY_MEAT = re.compile(r"\b(?:liver|livers|heart|hearts|tongue|kidney(?!\s+beans?)|kidneys|tripe|gizzards?|"
                          r"chitterlings|brains?|giblets|head|feet|foot|hocks?|ears?|tail|oxtail|sweetbreads?|lungs?|"
                          r"spleen|blood|intestines?|stomach|cracklings?|rinds?)\b|\bskin(?= only\b)|"
                          r"^(?:pork|chicken|turkey) (skin)\b|\bseparable (fat)\b", re.IGNORECASE)
# a part counts only in an animal's food (not "Jew's ear", a fungus), or as the name's own family ("Tongue")
ANIMAL = re.compile(r"\b(?:beef|pork|pig'?s?|chicken|turkey|lamb|veal|goat|mutton|duck|goose|calf|cow|ox|sheep|hog|"
                    r"game|venison|poultry)\b", re.IGNORECASE)
# the mention's words that name the same part, or any part
PART_SAID = {"feet": {"trotter", "foot", "feet", "hock"}, "foot": {"trotter", "foot", "feet"},
             "hock": {"hock", "trotter", "knuckle"}, "skin": {"skin", "rind", "crackling", "chicharron"},
             "rind": {"skin", "rind", "crackling", "chicharron"}, "tripe": {"tripe", "stomach"}}
ANY_PART_SAID = re.compile(r"\b(?:offal|organs?|variety meats?|innards|slaughter(?:ing)?|by-?products?|entrails)\b",
                           re.IGNORECASE)
BEANS_WITH_MEAT = re.compile(r"\bbeans?\b.*\bwith meat\b", re.IGNORECASE)
MEAT_SAID = re.compile(r"\b(?:meat|beef|pork|chicken|lamb|mutton|goat|turkey|sausage|ham|bacon|chorizo|fish)\b",
                       re.IGNORECASE)


# a food boiled, steamed or stewed is not its fried, coated or breaded form ("boiled carp" had been "Carp,
# coated, fried")
MOIST_COOKED = {"boiled", "steamed", "stewed", "poached", "simmered", "braised"}
FRIED_NAME = {"fried", "coated", "breaded", "battered", "floured"}
FRIED_SAID = FRIED_NAME | {"stir-fried", "deep-fried", "pan-fried", "fry"}


def fried_unsaid(phrase: str, name: str) -> float:
    """1 when the mention says the food was cooked in water or steam and names no frying, and ``name`` is a fried,
    coated or breaded form; else 0."""
    pw = set(_WORD.findall(phrase.lower()))
    if not pw & MOIST_COOKED or pw & FRIED_SAID:
        return 0.0
    return float(bool(set(_WORD.findall(name.lower())) & FRIED_NAME))


def part_unsaid(phrase: str, name: str) -> float:
    """1 when ``name`` is an organ or other part of an animal the mention does not name ("Beef liver, fried" for
    "fried beef"), or beans "with meat" where the mention names no meat ("Black beans with meat" for "cooked black
    beans"); else 0."""
    if BEANS_WITH_MEAT.search(name) and not MEAT_SAID.search(phrase):
        return 1.0
    if ANY_PART_SAID.search(phrase):
        return 0.0
    said = {singular(w) for w in _WORD.findall(phrase.lower())}
    animal = bool(ANIMAL.search(name))
    family = singular(name.split(",")[0].strip().lower())
    for m in VARIETY_MEAT.finditer(name):
        part = singular(next((g for g in m.groups() if g), m.group(0)).lower())
        if (animal or family == part) and not (PART_SAID.get(part, {part}) & said):
            return 1.0
    return 0.0


def _left_out(text: str) -> set[str]:
    return {singular((a or b).lower()) for a, b in _LEFT_OUT.findall(text)}


def left_out_unsaid(phrase: str, name: str) -> float:
    """1 when the candidate is a meatless version of a food the mention does not call meatless, an alcoholic one
    of a drink it does not call so, the cooking liquid of a food it names, or a name that leaves out ("no
    cheese", "without meat") something the mention names and does not leave out itself; else 0."""
    low = name.lower()
    if set(_WORD.findall(low)) & MEATLESS_NAME and not MEATLESS_SAID.search(phrase):
        return 1.0
    if ALCOHOLIC_NAME.search(low) and not ALCOHOL_SAID.search(phrase):
        return 1.0
    if "liquid from" in low and not re.search(r"\b(?:liquid|broth|water|juice)\b", phrase, re.IGNORECASE):
        return 1.0
    phrase_out, name_out = _left_out(phrase), _left_out(low)
    said = {singular(w) for w in _WORD.findall(phrase.lower())} - phrase_out
    if name_out & said:
        return 1.0
    # and the other way: the mention leaves out what the name adds ("black tea without sugar" is not "Tea, …,
    # pre-sweetened with sugar"; "okra without added salt" is not "Okra, …, with salt")
    return float(any(re.search(rf"\b(?:with|sweetened with)\s+(?:added\s+)?{re.escape(w)}s?\b", low)
                     for w in phrase_out - name_out))


def cuisine_order_penalty(phrase: str, name: str, carb_per_100g: float) -> float:
    """How far a meal description's mention pushes candidate ``name`` down the order: a condiment it does not
    name, a food the name adds ("boiled rice" is not rice with milk), and a version that leaves out what the
    mention has ("meatballs" are not "Meatballs, meatless") or the other way, and an animal's part the mention
    does not name ("fried beef" is not beef liver), and a fried form of a boiled food."""
    return (NAME_HEAD_PENALTY * condiment_unsaid(phrase, name) + ADDITION_PENALTY * unasked_additions(phrase, name)
            + LEFT_OUT_PENALTY * (left_out_unsaid(phrase, name) + part_unsaid(phrase, name))
            + STATE_PENALTY * fried_unsaid(phrase, name))


def grounding_verdict(query: str, name: str, score: float, kb_setting: str,
                      min_score: float = GROUNDED_MIN_SCORE["hybrid"]) -> tuple[bool, str]:
    """Whether a mention counts as grounded to its best food, and if not, why (the per-row reason a report shows)."""
    if lexical_overlap(query, name) == 0.0 and any(w not in _STOP for w in _WORD.findall(query.lower())):
        return False, (f"no food of the {kb_setting} KB shares a word with '{query}'; nearest is '{name}' "
                       f"(score {score:.2f})")
    if score < min_score:
        return False, f"best food '{name}' scores {score:.2f} < {min_score:.2f}"
    return True, ""


def lexical_overlap(phrase: str, name: str) -> float:
    """Share of the mention's content words found in the candidate name (plural-insensitive)."""
    pw = {singular(w) for w in _WORD.findall(phrase.lower()) if w not in _STOP}
    if not pw:
        return 0.0
    nw = {singular(w) for w in _WORD.findall(name.lower())}
    return len(pw & nw) / len(pw)


@dataclass
class Candidate:
    food_id: str
    name: str
    source: str
    score: float
    per_100g: dict[str, float]
    portions: list[dict]


@dataclass
class GroundedItem:
    """A mention matched to a food, with grams and the nutrients it contributes."""

    mention: Mention
    food_id: str
    name: str
    source: str
    source_ids: dict
    grams: float
    grams_method: str
    confidence: float
    nutrients: dict[str, float]
    candidates: list[Candidate] = field(default_factory=list)
    meal: str | None = None            # the meal it was eaten at, when the request says or implies it
    grounded: bool = True              # False: the best food is only a guess (``reason`` says why)
    reason: str = ""
    part_of: str | None = None         # the dish this ingredient was decomposed from ("ugali"), if any
    named: bool = False                # a person's words: the food's name has every content word of the mention

    def to_dict(self) -> dict:
        return {"mention": self.mention.to_dict(), "food_id": self.food_id, "name": self.name, "source": self.source,
                "source_ids": self.source_ids, "grams": round(self.grams, 1), "grams_method": self.grams_method,
                "confidence": round(self.confidence, 4),
                "nutrients": {k: round(v, 2) for k, v in self.nutrients.items()}}


class Grounder:
    """Stage 1 over a loaded :class:`FoodCatalog`: ranks mention phrases and grounds mentions to grams."""

    def __init__(self, catalog: FoodCatalog, encoder: TextEncoder, alpha: float = DEFAULT_ALPHA,
                 kb_setting: str = "full") -> None:
        self.catalog = catalog
        self.encoder = encoder
        self.alpha = alpha
        self.kb_setting = kb_setting
        self.pool = catalog.kb_pool(kb_setting)
        self.portions = catalog.kb_portions(kb_setting)

    @classmethod
    def load(cls, layout: HomeLayout | None = None, encoder: TextEncoder | None = None, alpha: float = DEFAULT_ALPHA,
             kb_setting: str = "full", use_gat: bool = True) -> "Grounder":
        """Load the catalog and the index's own text encoder (for pipelines and benchmarks)."""
        catalog = FoodCatalog.load(layout, use_gat=use_gat)
        return cls(catalog, encoder or get_encoder(catalog.model), alpha, kb_setting)

    @property
    def mode(self) -> str:
        return self.catalog.mode

    @property
    def vocabulary(self) -> FoodVocabulary:
        """The words of the pool's food names (spelling correction, containment lookup), built on first use."""
        if not hasattr(self, "_vocab"):
            rows = range(len(self.catalog.names)) if self.pool is None else self.pool.tolist()
            self._vocab = FoodVocabulary(self.catalog.names, list(rows),
                                         keep=lx.STOPWORDS | lx.CHAT_WORDS | lx.ENGLISH_WORDS)
        return self._vocab

    def rank(self, q_text: np.ndarray, k: int = 10, extra: list[set[int]] | None = None,
             phrases: list[str] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Top-k food rows for a batch of text queries (pseudo-anchored hybrid when GAT vectors exist); with
        ``extra`` (catalog rows per query), the best ``CONTAINING_K`` of those rows not already in the top-k
        are appended to it, each with its own hybrid score. With ``phrases`` (a person's words), the anchor is
        the best of the text top ``ANCHOR_K`` whose food state the mention does not contradict ("steamed
        asparagus" is anchored on a cooked asparagus, not on the raw one the text ranks first)."""
        cat = self.catalog
        text = hybrid_scores(q_text, cat.text, pool=self.pool)
        if cat.gat is not None:
            anchor = top_k(text, 1)[:, 0]
            if phrases is not None:
                near = top_k(text, ANCHOR_K)
                for j, p in enumerate(phrases):
                    rows_j = near[j] if self.pool is None else self.pool[near[j]]
                    ok = [c for c, r in zip(near[j], rows_j) if state_penalty(p, cat.names[r]) == 0]
                    anchor[j] = ok[0] if ok else anchor[j]
            pool_rows = anchor if self.pool is None else self.pool[anchor]
            text = hybrid_scores(q_text, cat.text, cat.gat[pool_rows], cat.gat, self.alpha, pool=self.pool)
        if extra is None:
            idx = top_k(text, k)
        else:
            idx = top_k(text, k + CONTAINING_K)
            pos = None if self.pool is None else {int(r): j for j, r in enumerate(self.pool)}
            for j, rows_j in enumerate(extra):
                have = set(idx[j, :k].tolist())
                cols = [c for c in ((r if pos is None else pos.get(r)) for r in rows_j) if c is not None and c not in have]
                best = sorted(cols, key=lambda c: -text[j, c])[:CONTAINING_K]
                # the tail keeps the encoder's own next rows after the appended ones, each row once
                added = set(best)
                rest = [c for c in idx[j, k:].tolist() if c not in added]
                idx[j, k:] = (best + rest)[:CONTAINING_K]
        scores = np.take_along_axis(text, idx, axis=1)
        rows = idx if self.pool is None else self.pool[idx]
        return rows, scores

    def cuisine_query(self, phrase: str) -> str:
        """A meal description's mention in USDA's words; with the paper KB, in SR Legacy's too."""
        return alias_phrase(phrase, sr_words=self.kb_setting == "paper")

    def rerank(self, phrases: list[str], rows: np.ndarray, scores: np.ndarray,
               wet_check: bool = False, person: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Re-score the hybrid top-k: plus ``LEXICAL_WEIGHT`` × word overlap, minus ``STATE_PENALTY`` per food-state
        conflict and ``FAMILY_PENALTY`` × family mismatch; with ``wet_check`` (meal descriptions from any country),
        ``WET_PENALTY`` for a dry, carbohydrate-dense food named for a drink or a cooked dish, and without it (a
        person's own words, recipe lines) ``STATE_PENALTY`` for a brand the mention does not name. Survey meal
        descriptions name fast-food and packaged foods as eaten, and on NutriBench's dev rows the brand penalty
        lost 22 rows for 10 won (carbohydrate), so it is off there. In cuisine mode (``wet_check``) a condiment the
        mention does not name and a food the candidate adds ("Rice, cooked, with milk" for "boiled rice") order
        the candidates without changing their scores, as the person-mode checks do; re-sort each row."""
        names = self.catalog.names
        carb = self.catalog.per100[:, self.catalog.col["carb_g"]]

        def table(term) -> np.ndarray:
            return np.array([[term(p, names[i], carb[i]) for i in r] for p, r in zip(phrases, rows)])

        adj = scores + table(lambda p, n, c: LEXICAL_WEIGHT * lexical_overlap(p, n)
                             - STATE_PENALTY * state_penalty(p, n) - FAMILY_PENALTY * family_mismatch(p, n)
                             - (WET_PENALTY * wet_conflict(p, n, c) if wet_check
                                else STATE_PENALTY * brand_penalty(p, n)))
        # a person's words (and, fewer of them, a meal description's) have checks that order the candidates but
        # leave their scores, which the food-ness gate reads, as they were
        pen = table(person_order_penalty) if person else table(cuisine_order_penalty) if wet_check \
            else np.zeros_like(adj)
        order = np.argsort(-(adj - pen), axis=1, kind="stable")
        return np.take_along_axis(rows, order, axis=1), np.take_along_axis(adj, order, axis=1)

    def rank_phrases(self, phrases: list[str], k: int = 10, cuisine: bool = False,
                     person: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Encode ``phrases`` as queries, rank (hybrid primitive) and re-rank. With ``cuisine``, the words of other
        cuisines are first put in USDA's words (``runtime/cuisine.py``) and the wet-state check is on; with
        ``person`` (a person's own words) the head-noun and unasked-qualifier checks are on."""
        if cuisine:
            phrases = [self.cuisine_query(p) for p in phrases]
        extra = None
        if person:
            # a person's words: misspellings read as the knowledge base's words, and the foods that contain every
            # word of the mention reached even where the encoder's top-k missed them
            phrases = [self.vocabulary.correct(p) for p in phrases]
            extra = [self.vocabulary.containing(p, partial=True) for p in phrases]
            k = max(k, PERSON_K)
        q = self.encoder.encode(phrases, query=True)
        return self.rerank(phrases, *self.rank(q, k, extra, phrases if person else None), wet_check=cuisine,
                           person=person)

    def candidates_for(self, rows: np.ndarray, scores: np.ndarray, min_score: float = 0.60) -> list[Candidate]:
        cat = self.catalog
        out = []
        for i, s in zip(rows, scores):
            if s < min_score and out:
                break
            out.append(Candidate(cat.ids[i], cat.names[i], str(cat.sources[i]), float(s), cat.per_100g(i),
                                 [p.__dict__ for p in self.portions.get(int(i), [])[:6]]))
        return out

    def grams_of(self, m: Mention, row_ids: np.ndarray, row_scores: np.ndarray) -> tuple[float, str]:
        """Grams of mention ``m`` as the best food ``row_ids[0]``. Where that food has no portion for what was said
        (only a fallback: a default, a generic package, a density, its first portion, or for "a tube of" a portion
        that is not a tube): the portion of the nearest candidate of the same USDA category that has one ("a
        packet of ketchup" weighed as SR Legacy's catsup packet when the restaurant ketchup it grounded to has no
        portions; "an ear of corn" as a raw ear when frozen kernels were the match), else the unit's median over
        the category's or the family's foods (:meth:`category_unit_grams`). The nutrients stay the best food's."""
        cat = self.catalog
        best = int(row_ids[0])
        grams, method = grams_for(m, self.portions.get(best, []), cat.categories[best], cat.names[best])
        if m.grams_as_written is not None or weighed_as_said(m, method):
            return grams, method
        for r, s in zip(row_ids[1:BORROW_K + 1], row_scores[1:BORROW_K + 1]):
            r = int(r)
            if s < row_scores[0] - BORROW_MARGIN or cat.categories[r] != cat.categories[best] \
                    or not self.portions.get(r):
                continue
            g, how = grams_for(m, self.portions[r], cat.categories[r], cat.names[r])
            if weighed_as_said(m, how):
                return g, f"{how} of '{cat.names[r]}' (the match has none)"
        if m.unit_kind != "count" or not m.unit or m.unit in NO_MEDIAN_UNITS:
            return grams, method
        # the category's foods, else (SR Legacy's and FNDDS's categories differ) those of the food's family
        family = _family(cat.names[best])
        for group, label in ((cat.categories[best], f"'{cat.categories[best]}' foods"),
                             (FAMILY + family, f"'{family}' foods")):
            typical = self.category_unit_grams(group, m.unit, m.size)
            if typical is not None:
                g, n = typical
                return (m.quantity or 1.0) * g, (f"{m.unit} = {g:.0f} g (median '{m.unit}' portion of {n} {label}; "
                                                 f"the match has none)")
        return grams, method

    def category_unit_grams(self, category: str, unit: str, size: str | None = None) -> tuple[float, int] | None:
        """The median grams of one ``unit`` ("packet", "tube", "container") over the portions that name it among this
        KB's foods in ``category`` (or, given as ``FAMILY`` + a family, of that family: :func:`_family`), of that
        ``size`` where at least ``CATEGORY_UNIT_MIN`` are, and how many foods that is; ``None`` under
        ``CATEGORY_UNIT_MIN`` foods. Read from the KB setting's own portions (no FNDDS portion reaches the paper
        KB)."""
        if not hasattr(self, "_unit_grams"):
            self._unit_grams: dict[tuple[str, str], list[tuple[str, float]]] = {}
            for r, ps in self.portions.items():
                seen = set()
                for p in ps:
                    for w in _WORD.findall(p.measure.lower()):
                        w = singular(w)
                        if (w, p.measure) in seen or not p.gram_weight:
                            continue
                        seen.add((w, p.measure))
                        per = (p.measure.lower(), per_unit(p))
                        for group in (self.catalog.categories[r], FAMILY + _family(self.catalog.names[r])):
                            self._unit_grams.setdefault((group, w), []).append(per)
        rows = self._unit_grams.get((category, singular(unit)), [])
        if size:
            sized = [x for x in rows if size in x[0]]
            rows = sized if len(sized) >= CATEGORY_UNIT_MIN else rows
        if len(rows) < CATEGORY_UNIT_MIN:
            return None
        return float(np.median([g for _, g in rows])), len(rows)

    def _item(self, m: Mention, row_ids: np.ndarray, row_scores: np.ndarray, min_candidate_score: float,
              query: str, part_of: str | None = None) -> GroundedItem:
        cat = self.catalog
        best = int(row_ids[0])
        grams, method = self.grams_of(m, row_ids, row_scores)
        nutrients = {kk: float(v) * grams / 100.0 for kk, v in zip(cat.nutrient_keys, cat.per100[best])}
        ok, reason = grounding_verdict(query, cat.names[best], float(row_scores[0]), self.kb_setting,
                                       GROUNDED_MIN_SCORE[cat.mode])
        return GroundedItem(m, cat.ids[best], cat.names[best], str(cat.sources[best]), cat.source_ids[best], grams,
                            method, float(row_scores[0]), nutrients,
                            self.candidates_for(row_ids, row_scores, min_candidate_score),
                            grounded=ok, reason=reason, part_of=part_of)

    def ground(self, mentions_per_meal: list[list[Mention]], k: int = 10, min_candidate_score: float = 0.60,
               cuisine: bool = False, person: bool = False) -> list[list[GroundedItem]]:
        """Ground every mention of every meal (batched encoder calls).

        With ``cuisine`` (meal descriptions from any country): aliases and the wet-state check in the ranking, and
        a composite dish (``runtime/cuisine.py``) whose best food does not name it is replaced by its standard
        recipe's ingredients, each grounded on its own (``GroundedItem.part_of`` names the dish); a meal may then
        have more items than mentions. Without it, one item per mention, in order."""
        flat = [m for ms in mentions_per_meal for m in ms]
        if not flat:
            return [[] for _ in mentions_per_meal]
        queries = [self.cuisine_query(m.phrase) if cuisine else m.phrase for m in flat]
        k = max(k, CUISINE_K) if cuisine else k
        rows, scores = self.rank_phrases([m.phrase for m in flat], k, cuisine=cuisine, person=person)
        if cuisine:
            self._plain_first(queries, rows, scores)
        per_mention: list[list[GroundedItem]] = []
        parts: list[tuple[int, Mention, str, str]] = []    # (mention index, ingredient mention, query, dish)
        oil_dishes: list[int] = []                         # mentions split into a food and its oil or dressing
        for j, m in enumerate(flat):
            dish = match_dish(m.phrase) if cuisine else None
            dish = None if dish is not None and dish.weighed_only and m.grams_as_written is None else dish
            top = self.catalog.names[int(rows[j, 0])]
            if dish is not None and (dish.always or not names_dish(top, dish, queries[j])
                                     and (lexical_overlap(queries[j], top) < 1.0 or dish.name == "sandwich"
                                          and extra_words(queries[j], top) >= SANDWICH_EXTRA)):
                if m.grams_as_written is not None:
                    grams = m.grams_as_written
                elif m.unit_kind == "volume":
                    grams = grams_for(m, [], "", "")[0]          # porridges and drinks at 1 g/ml
                else:
                    grams = dish.typical_g * (m.quantity or 1.0)
                for phrase, share in dish.parts:
                    parts.append((j, Mention(phrase, grams * share, "g", "mass", None, grams * share, m.text),
                                  phrase, dish.name))
                if dish.weighed_only:
                    oil_dishes.append(j)
                per_mention.append([])
                continue
            per_mention.append([self._item(m, rows[j], scores[j], min_candidate_score, queries[j])])
        if parts:
            prow, pscore = self.rank_phrases([q for _, _, q, _ in parts], k, cuisine=True)
            self._plain_first([self.cuisine_query(q) for _, _, q, _ in parts], prow, pscore)
            for (j, pm, q, dname), r, sc in zip(parts, prow, pscore):
                per_mention[j].append(self._item(pm, r, sc, min_candidate_score, q, part_of=dname))
            for j in oil_dishes:
                fold_dressing(per_mention[j])
        out, pos = [], 0
        for ms in mentions_per_meal:
            items = [it for its in per_mention[pos: pos + len(ms)] for it in its]
            if cuisine and any(m.grams_as_written is not None for m in ms):
                for it in items:
                    if unweighed_echo(it):
                        it.grams, it.grams_method = 0.0, WEIGHED_MEAL_METHOD
                        it.nutrients = {kk: 0.0 for kk in it.nutrients}
            out.append(items)
            pos += len(ms)
        return out

    def _plain_first(self, queries: list[str], rows: np.ndarray, scores: np.ndarray) -> None:
        """Cuisine mode: a plain name goes first to its plain food ("peach" → "Peaches, yellow, raw", not peach
        pie; "jelly" in a sandwich → "Jellies"), as for a person's own words in ``ground_plain`` (in place)."""
        names = self.catalog.names
        for j, q in enumerate(queries):
            r = self.plain_row(q)
            if r is not None and (PLAIN_NAME.match(names[r]) or SR_PLAIN.match(names[r])) and int(rows[j, 0]) != r:
                rows[j] = np.concatenate([[r], rows[j][rows[j] != r]])[: rows.shape[1]]
                scores[j] = np.concatenate([[max(float(scores[j, 0]), 1.0)], scores[j][:-1]])

    def plain_row(self, phrase: str) -> int | None:
        """The plain food a plain name means: an exact KB name ("Bread, white, toasted"), else the food whose
        name is the word itself, or the word and then raw / NFS / plain / whole ("toast" → toast, not French
        toast; "peach" → "Peaches, yellow, raw", not peach nectar); ``None`` when there is none."""
        if not hasattr(self, "_by_name"):
            self._by_name, self._by_head = {}, {}
            allowed = None if self.pool is None else set(self.pool.tolist())
            for i, n in enumerate(self.catalog.names):
                if allowed is not None and i not in allowed:
                    continue
                self._by_name.setdefault(n.lower(), i)
                self._by_head.setdefault(n.split(",")[0].strip().lower(), []).append(i)
        p = " ".join(phrase.lower().split())
        if p in self._by_name:
            return self._by_name[p]
        if len(p.split()) > 3 or "," in p:
            return None
        state = None
        if len(p.split()) > 1 and p.split()[0] in PLAIN_STATES:
            state, p = p.split()[0], p.split(" ", 1)[1]
        forms = {p, p + "s", p + "es", p[:-1] if p.endswith("s") else p, p[:-2] if p.endswith("es") else p,
                 p[:-1] + "ies" if p.endswith("y") else p}
        rows = [i for f in forms for i in self._by_head.get(f, [])]
        if not rows:
            return None
        names = self.catalog.names
        plain = [i for i in rows if re.search(r"^[^,]+(?:,\s*(?:raw|nfs|plain|whole|regular|brewed|cooked|"
                                              r"yellow|fresh|ns as to [^,]+))?(?:,|$)", names[i], re.IGNORECASE)
                 and not re.search(r"baby|infant|toddler|dehydrated|dried|powder|canned|frozen|juice|nectar",
                                   names[i], re.IGNORECASE)]
        if state is not None:
            plain = [i for i in plain if re.search(rf"\b{state}\b", names[i], re.IGNORECASE)]
        # FNDDS's own unspecified form ("Green beans, NS as to form, cooked"; "Pork chop, NS as to cooking
        # method") is what a plain name means when the knowledge base has one; else a name in SR Legacy's plain
        # form ("Bagels, plain, ...", not "Bagels, egg"), else the shortest plain name
        return min(plain, key=lambda i: (_plainness(names[i]), not SR_PLAIN.match(names[i]), len(names[i]),
                                         names[i])) if plain else None

    def unspecified_row(self, phrase: str, fallback: int) -> int:
        """The shortest name holding every word of ``phrase`` that is FNDDS's unspecified form ("Cheese, cottage,
        NFS") and adds no word, qualifier, food or compound head the phrase does not say; else ``fallback``."""
        names = self.catalog.names
        head = (content_words(phrase) or [""])[-1]
        rows = [r for r in self.vocabulary.containing(phrase) if UNSPECIFIED.search(names[r])
                and head in content_words(names[r].split(",")[0])      # the same food: "Cheese, cottage", not "Soup, cream of"
                and not extra_words(phrase, names[r]) and not unasked_qualifiers(phrase, names[r])
                and not unasked_additions(phrase, names[r]) and not name_head_missing(phrase, names[r])]
        return min(rows, key=lambda r: (len(names[r]), names[r])) if rows else fallback

    def ground_plain(self, mentions: list[Mention]) -> list[GroundedItem]:
        """Stage 1 for a person's own words: plain names go to their plain food (``plain_row``), the rest
        through the ranking; the same grams and nutrients either way."""
        fixed = [self.vocabulary.correct(m.phrase) for m in mentions]     # spelling read once per mention
        rows = [self.plain_row(f) for f in fixed]
        # a plain form that adds a qualifier or a food the person did not say ("Ranch dip, light") is left to
        # the ranking
        carb = self.catalog.per100[:, self.catalog.col["carb_g"]]
        rows = [None if r is not None and (unasked_qualifiers(m.phrase, self.catalog.names[r])
                                           or unasked_additions(m.phrase, self.catalog.names[r])
                                           or wet_conflict(m.phrase, self.catalog.names[r], carb[r])) else r
                for m, r in zip(mentions, rows)]     # "wild rice" is not "Wild rice, raw"
        # a specific form of the family ("Cottage cheese, farmer's") gives way to FNDDS's unspecified form of the
        # same food under another family ("Cheese, cottage, NFS"), when the knowledge base has one
        rows = [self.unspecified_row(f, r)
                if r is not None and _plainness(self.catalog.names[r]) == 2
                and self.catalog.names[r].lower() != " ".join(m.phrase.lower().split()) else r
                for m, f, r in zip(mentions, fixed, rows)]
        ranked = iter(self.ground([[m for m, r in zip(mentions, rows) if r is None]], person=True)[0])
        cat = self.catalog
        out = []
        for m, f, r in zip(mentions, fixed, rows):
            if r is None:
                it = next(ranked)
                it.named = self.vocabulary.names_all(f, it.name)
                out.append(it)
                continue
            grams, method = self.grams_of(m, np.array([r]), np.array([1.0]))
            nutrients = {kk: float(v) * grams / 100.0 for kk, v in zip(cat.nutrient_keys, cat.per100[r])}
            out.append(GroundedItem(m, cat.ids[r], cat.names[r], str(cat.sources[r]), cat.source_ids[r], grams, method,
                                    1.0, nutrients))
        return out

    def match_phrases(self, phrases: list[str], k: int = 10, batch: int = 4096,
                      progress: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Best food row and its (re-ranked) score for each phrase; batched for large inputs."""
        from tqdm.auto import tqdm

        best = np.zeros(len(phrases), dtype=np.int64)
        score = np.zeros(len(phrases), dtype=np.float32)
        for start in tqdm(range(0, len(phrases), batch), desc="grounding", disable=not progress):
            chunk = phrases[start:start + batch]
            rows, scores = self.rank_phrases(chunk, k)
            best[start:start + len(chunk)] = rows[:, 0]
            score[start:start + len(chunk)] = scores[:, 0]
        return best, score

    def search(self, query: str, k: int = 5) -> list[tuple[int, float]]:
        """Plain text search of the food index (``nutri-atlas foods search``): rows and cosines, best first."""
        if not query.strip():
            raise ValueError("Empty food query: give a food name, e.g. 'bananas, raw'.")
        if k < 1:
            raise ValueError(f"k must be at least 1, got {k}.")
        scores = hybrid_scores(self.encoder.encode([query], query=True)[0], self.catalog.text)
        return [(int(i), float(scores[i])) for i in top_k(scores, k)]


def totals(items: list[GroundedItem]) -> dict[str, float]:
    """Sum the nutrients of grounded items."""
    keys = items[0].nutrients.keys() if items else NUTRIENTS.keys()
    return {k: float(sum(it.nutrients.get(k, 0.0) for it in items)) for k in keys}
