"""Read a request once, clause by clause: what was eaten, what the person says about themselves, what they ask.

A request is split into clauses (sentences, then at a conjunction that starts a new statement, then at the
ask verb). Each clause is read by extractors in a fixed order, and every clause ends up in one of five kinds:

* **statement** about the person: allergies ("allergic to peanuts", "no shellfish for me, allergy", "lactose
  intolerant", "celiac"), conditions (diabetes, hypertension, obesity), diets (vegan, vegetarian, pescatarian,
  low sodium, low sugar), likes and dislikes;
* **negation**: a skipped meal or nothing eaten ("I skipped breakfast", "nothing yet today");
* **ask**: the meal or meals wanted, emphasis ("high-protein", "light"), numeric limits ("under 600 kcal",
  "less than 40 g carbs"), and "from what we have";
* **intake**: food mentions with quantities and the meal they belong to (lists split on "and", "with", commas,
  keeping dish names such as "mac and cheese" whole; informal names through :data:`ALIASES`);
* **filler** ("hi", "please", "hmm") is ignored, and anything else is reported as not understood.

The parse is deterministic. With an LLM configured, :func:`llm_parse_request` asks for the same structure
under a JSON schema, validates it, and falls back to this parse (saying why) on invalid output.
"""
from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from runtime.meal_parser import Mention, parse_meal
from runtime.targets import CONDITIONS, MEAL_ORDER, RESTRICTIONS, MealTarget

MAX_REQUEST_CHARS = 2000
MEAL_WORDS = {"breakfast": "breakfast", "brekkie": "breakfast", "brekky": "breakfast", "brunch": "lunch",
              "lunch": "lunch", "lunchtime": "lunch", "luncheon": "lunch", "midday meal": "lunch", "dinner": "dinner",
              "supper": "dinner", "dinnertime": "dinner", "evening meal": "dinner", "snack": "snack", "snacks": "snack",
              "dessert": "snack", "afternoon snack": "snack", "evening snack": "snack"}
TIME_MEALS = {"this morning": "breakfast", "in the morning": "breakfast", "at noon": "lunch", "at midday": "lunch",
              "last night": "dinner", "this evening": "dinner", "tonight": "dinner", "this afternoon": "snack"}
# other languages: the meal words are understood, the rest is reported as not understood
FOREIGN_MEALS = {"desayuno": "breakfast", "almuerzo": "lunch", "comida": "lunch", "cena": "dinner",
                 "merienda": "snack", "petit-déjeuner": "breakfast", "petit déjeuner": "breakfast",
                 "déjeuner": "lunch", "dîner": "dinner", "goûter": "snack", "frühstück": "breakfast",
                 "mittagessen": "lunch", "abendessen": "dinner", "abendbrot": "dinner", "colazione": "breakfast",
                 "pranzo": "lunch", "café da manhã": "breakfast", "almoço": "lunch", "jantar": "dinner",
                 "lanche": "snack", "spuntino": "snack"}
FOREIGN_WORDS = {
    "es": {"de", "la", "el", "y", "para", "que", "una", "un", "comí", "tomé", "desayuno", "almuerzo", "cena", "qué",
           "por", "con", "me", "puedes", "recomienda", "recomiendas", "sugiere", "soy", "alérgico", "alérgica", "y"},
    "fr": {"le", "la", "les", "et", "pour", "que", "un", "une", "j'ai", "mangé", "déjeuner", "dîner", "avec", "du",
           "des", "au", "je", "suis", "propose", "proposez", "quoi", "pour", "midi", "ce", "soir", "bu"},
    "de": {"ich", "und", "zum", "habe", "gegessen", "frühstück", "mittagessen", "abendessen", "was", "soll",
           "einen", "eine", "mit", "bin", "empfiehl", "empfehlen", "heute", "ein", "zu", "getrunken", "bitte"},
    "it": {"ho", "mangiato", "per", "colazione", "pranzo", "cena", "che", "una", "con", "il", "cosa", "mi",
           "consigli", "sono", "della", "di", "bevuto", "un"},
    "pt": {"eu", "comi", "da", "manhã", "almoço", "jantar", "para", "que", "uma", "com", "o", "sugira", "sou",
           "tomei", "no", "um", "recomende"},
}
LANGUAGE_NAMES = {"es": "Spanish", "fr": "French", "de": "German", "it": "Italian", "pt": "Portuguese"}
ENGLISH_WORDS = {"i", "had", "a", "an", "the", "and", "for", "what", "should", "suggest", "lunch", "dinner",
                 "breakfast", "snack", "with", "some", "of", "my", "me", "ate", "have", "to", "is", "am", "i'm",
                 "please", "recommend", "eat", "cup", "two", "can", "you", "today"}

# Informal and plain names -> the text the food is grounded by (a plain name maps to the plain food).
ALIASES = {
    "toast": "bread, white, toasted", "toasts": "bread, white, toasted", "slice of toast": "bread, white, toasted",
    "white toast": "bread, white, toasted", "wheat toast": "bread, whole-wheat, toasted",
    "whole wheat toast": "bread, whole-wheat, toasted", "brown toast": "bread, whole-wheat, toasted",
    "milk": "milk, whole", "a glass of milk": "milk, whole", "oj": "orange juice", "o.j.": "orange juice",
    "coffee": "coffee, brewed", "a coffee": "coffee, brewed", "black coffee": "coffee, brewed", "cup of joe": "coffee, brewed",
    "joe": "coffee, brewed", "latte": "coffee, latte", "cafe latte": "coffee, latte", "flat white": "coffee, latte",
    "cappuccino": "coffee, cappuccino", "espresso": "coffee, espresso", "americano": "coffee, brewed",
    "cuppa": "tea, brewed", "tea": "tea, brewed", "cup of tea": "tea, brewed", "brew": "tea, brewed",
    "pb&j": "peanut butter and jelly sandwich", "pbj": "peanut butter and jelly sandwich",
    "pb and j": "peanut butter and jelly sandwich", "pb": "peanut butter", "mac n cheese": "macaroni and cheese",
    "mac and cheese": "macaroni and cheese", "mac & cheese": "macaroni and cheese", "spag bol": "spaghetti with meat sauce",
    "spaghetti bolognese": "spaghetti with meat sauce", "fries": "french fries", "chips and salsa": "tortilla chips",
    "egg": "egg, whole, cooked", "eggs": "egg, whole, cooked", "boiled egg": "egg, whole, hard-boiled",
    "boiled eggs": "egg, whole, hard-boiled", "hard boiled egg": "egg, whole, hard-boiled",
    "apple": "apples, raw, with skin", "apples": "apples, raw, with skin", "banana": "bananas, raw",
    "bananas": "bananas, raw", "orange": "oranges, raw", "oranges": "oranges, raw", "pear": "pears, raw",
    "yogurt": "yogurt, plain, whole milk", "yoghurt": "yogurt, plain, whole milk", "greek yogurt": "yogurt, greek, plain",
    "rice": "rice, white, cooked", "white rice": "rice, white, cooked", "brown rice": "rice, brown, cooked",
    "oatmeal": "oatmeal, cooked", "porridge": "oatmeal, cooked", "oats": "oatmeal, cooked",
    "chicken": "chicken breast, roasted", "salmon": "salmon, cooked", "grilled salmon": "salmon, cooked, dry heat",
    "bagel": "bagel, plain", "cereal": "cereal, ready-to-eat", "granola": "granola", "smoothie": "fruit smoothie",
    "a salad": "salad, green, mixed", "salad": "salad, green, mixed", "green salad": "salad, green, mixed",
    "soda": "soft drink, cola", "coke": "soft drink, cola", "pop": "soft drink, cola", "brekkie": "",
}
# dish names that contain a list word but are one food
COMPOUND_DISHES = re.compile(
    r"\b(?:mac(?:aroni)? (?:and|n|&) cheese|fish (?:and|&|n) chips|bread and butter|pb (?:and|&) j|peanut butter "
    r"(?:and|&) jelly|sweet and sour|surf and turf|franks and beans|biscuits and gravy|chicken and waffles|"
    r"spaghetti and meatballs|bangers and mash|cookies and cream|salt and (?:vinegar|pepper)|half and half|"
    r"ham and cheese|rice and beans|pork and beans|beans and rice|chips and salsa|(?:chicken|ham|tuna|egg|turkey|"
    r"cheese|peanut butter|bacon) (?:salad )?(?:sandwich|sub|wrap|melt|roll))\b", re.IGNORECASE)
DISH_NOUNS = r"(?:sandwich|sub|wrap|omelet|omelette|pizza|salad|soup|pie|toast|bagel|burrito|quesadilla|roll|casserole|stew|curry|bowl)"
LIST_SPLIT = re.compile(r"\s*(?:,|;|\band then\b|\band\b|\bwith\b|\bplus\b|&|\balong with\b|\bas well as\b)\s*",
                        re.IGNORECASE)

FILLER = re.compile(r"^(?:hi|hello|hey|hiya|yo|thanks|thank you|thx|please|pls|plz|ok|okay|hmm+|um+|uh+|so|well|"
                    r"help|help me|please help|what now|now what|anyway|good morning|good evening|oh|ah|lol|"
                    r"any ideas|ideas|thoughts|cheers|yes|no|sure|right|hm+|erm|quick question|question)"
                    r"(?:[\s,!.?]+(?:hi|hello|hey|thanks|please|ok|okay|hmm+|so|help|now|what now|well|anyway|there|"
                    r"assistant|me|guys))*[\s!.?,]*$", re.IGNORECASE)
EAT_VERB = re.compile(r"\b(?:had|have had|ate|eaten|eat|drank|drunk|drink|having|eating|drinking|grabbed|snacked on|"
                      r"consumed|finished|munched|breakfast was|lunch was|dinner was|snack was|i'm having|"
                      r"just had|got|devoured|nibbled on|tried)\b", re.IGNORECASE)
ASK = re.compile(r"\b(?:suggest|recommend|what (?:should|can|could|do|shall) (?:i|we) (?:eat|have|make|cook|get|do)|"
                 r"what(?:'s| is) (?:good|best|a good)|give me|ideas? for|any ideas|plan|what about|what for|"
                 r"what to (?:eat|have|make|cook)|help me (?:pick|choose|plan|with)|i(?:'d| would) like|i want|"
                 r"i need|can (?:you|i) (?:get|have)|could you|can you|how about|options for|thoughts on|"
                 r"what (?:now|next)|something (?:for|to|light|healthy|quick|with|high|low|filling)|make me|"
                 r"looking for|need (?:a|an|some)|want (?:a|an|some)|ideas|what should|what can|what could|"
                 r"what do you|tell me)\b", re.IGNORECASE)
NEGATED_MEAL = re.compile(r"\b(?:skipped|skip|missed|didn't have|did not have|didn't eat|did not eat|haven't had|"
                          r"have not had|no|without|forgot|never had)\s+(?:my\s+|any\s+|a\s+|the\s+)?"
                          r"(breakfast|brekkie|lunch|dinner|supper|snack|brunch)\b", re.IGNORECASE)
NOTHING_EATEN = re.compile(r"\b(?:(?:didn't|did not|haven't|have not|havent|didnt)\s+(?:eat(?:en)?|had)\s+"
                           r"(?:anything|a thing|yet|today)|nothing\s+(?:yet|today|so far|at all|since)|(?:i've|i have)?"
                           r"\s*eaten nothing|ate nothing|had nothing|not eaten (?:yet|today)|empty stomach|"
                           r"haven't eaten|have not eaten|nothing)\b", re.IGNORECASE)
NOT_HUNGRY = re.compile(r"\bnot (?:hungry|in the mood) for\b|\bno (?:dessert|sweets) (?:for me|tonight|today)\b",
                        re.IGNORECASE)

# allergies
ALLERGY_CUE = re.compile(r"\ballerg(?:ic|y|ies)\b|\bintoleran(?:t|ce)\b|\bceliac\b|\bcoeliac\b|\banaphyla|"
                         r"\bcan(?:'t|not| not) (?:have|eat|tolerate)\b|\bsensitive to\b|\bsensitivity\b",
                         re.IGNORECASE)
ALLERGEN_WORDS = [   # (pattern, user-level key); longer phrases first
    (r"tree[- ]?nuts?|almonds?|walnuts?|cashews?|pecans?|pistachios?|hazelnuts?|macadamias?|brazil nuts?", "tree_nuts"),
    (r"peanuts?|peanut butter|groundnuts?", "peanuts"),
    (r"shellfish|seafood", "shellfish"),
    (r"crustaceans?|shrimps?|prawns?|crabs?|lobsters?|crayfish|crawfish", "crustacean_shellfish"),
    (r"nuts?", "nuts"),
    (r"dairy|milk|lactose|cheese|casein|whey", "milk"),
    (r"eggs?", "egg"),
    (r"fish|salmon|tuna|cod", "fish"),
    (r"wheat", "wheat"),
    (r"gluten|celiac|coeliac", "gluten"),
    (r"soy|soya|soybeans?|tofu", "soybeans"),
    (r"sesame|tahini", "sesame"),
]
ALLERGEN_RX = [(re.compile(rf"\b(?:{p})\b", re.IGNORECASE), k) for p, k in ALLERGEN_WORDS]
CONDITION_RX = {"diabetes": re.compile(r"\bdiabet(?:es|ic)\b|\bprediabet|\bblood sugar\b|\bt2d\b", re.IGNORECASE),
                "hypertension": re.compile(r"\bhypertensi(?:on|ve)\b|\bhigh blood pressure\b|\bhigh bp\b|"
                                           r"\bblood pressure is high\b", re.IGNORECASE),
                "obesity": re.compile(r"\bobes(?:e|ity)\b", re.IGNORECASE)}
DIET_RX = {"vegan": re.compile(r"\bvegan\b|\bplant[- ]based\b", re.IGNORECASE),
           "vegetarian": re.compile(r"\bvegetarian\b|\bveggie\b(?!\s+(?:burger|wrap|pizza|sandwich|omelet|stir))|"
                                    r"\bno meat\b|\bdon'?t eat meat\b|\bmeat-free\b|\bmeatless\b", re.IGNORECASE),
           "pescatarian": re.compile(r"\bpesc[ae]tarian\b", re.IGNORECASE),
           "low_sodium": re.compile(r"\blow[- ](?:sodium|salt)\b|\bless (?:salt|sodium)\b|\b(?:cut|cutting|reduce|"
                                    r"reducing|watch|watching|limit|limiting|avoid|avoiding) (?:back on |down on )?"
                                    r"(?:my )?(?:salt|sodium)\b|\bsalt[- ]free\b|\bno salt\b", re.IGNORECASE),
           "low_sugar": re.compile(r"\blow[- ]sugar\b|\bless sugar\b|\bsugar[- ]free\b|\bno (?:added )?sugar\b|"
                                   r"\b(?:cut|cutting|reduce|reducing|watch|watching|limit|limiting|avoid|avoiding|"
                                   r"quit|quitting) (?:back on |down on )?(?:my )?sugar\b", re.IGNORECASE)}
NEGATION_BEFORE = re.compile(r"\b(?:not|no|don't|dont|do not|isn't|am not|i'm not|never|without)\s+(?:\w+\s+){0,2}$",
                             re.IGNORECASE)
LIKE_RX = re.compile(r"\bi (?:really |do |also |just )?(?:love|like|enjoy|adore|prefer|fancy|dig)\s+(?P<x>[^.,;!?]+)|"
                     r"\bi(?:'m| am) (?:a (?:big |huge )?fan of|into|crazy about)\s+(?P<y>[^.,;!?]+)", re.IGNORECASE)
DISLIKE_RX = re.compile(r"\bi (?:really |just |also )?(?:hate|dislike|detest|loathe|can't stand|cannot stand|don't like|"
                        r"do not like|don't want|do not want|don't eat|do not eat|won't eat|avoid)\s+(?P<x>[^.,;!?]+)|"
                        r"\bi(?:'m| am) not (?:a (?:big )?fan of|into)\s+(?P<y>[^.,;!?]+)|"
                        r"\b(?:no|without|hold the|skip the|nothing with|not too much)\s+(?P<z>[a-z][a-z ]{1,30}?)"
                        r"(?:\s+(?:please|pls|plz|for me|thanks|in it))?\s*$", re.IGNORECASE)
ENERGY_UNIT = r"(?:k?cals?|kilocalories|calories|cal)"
LIMIT_MAX = re.compile(rf"(?:under|below|less than|fewer than|at most|no more than|max(?:imum)?|up to|not more than|"
                       rf"within|<|≤|tops|lower than|not over)\s*(?P<n>\d+(?:[.,]\d+)?)\s*(?P<u>{ENERGY_UNIT}|g|grams?|"
                       rf"mg|milligrams?)?\s*(?:of\s+)?(?P<what>carbs?|carbohydrates?|sodium|salt|fat|sugars?|protein)?",
                       re.IGNORECASE)
LIMIT_POST = re.compile(rf"(?P<n>\d+(?:[.,]\d+)?)\s*(?P<u>{ENERGY_UNIT}|g|grams?|mg)\s*(?:of\s+)?(?P<what>carbs?|"
                        rf"carbohydrates?|sodium|salt|fat|sugars?|protein)?\s*(?:or less|max(?:imum)?|tops|or under|"
                        rf"or fewer|at most)\b", re.IGNORECASE)
CALORIE_MEAL = re.compile(rf"\b(?P<n>\d{{3,4}})[- ]?{ENERGY_UNIT}\s+(?:lunch|dinner|breakfast|snack|meal)", re.IGNORECASE)
PROTEIN_MIN = re.compile(r"(?:at least|over|more than|minimum(?: of)?|min|no less than|>)\s*(?P<n>\d+(?:\.\d+)?)\s*"
                         r"(?:g|grams?)\s*(?:of\s+)?protein", re.IGNORECASE)
EMPHASIS = {"high-protein": r"high[- ]protein|protein[- ]rich|protein[- ]packed|more protein|lots of protein|"
                            r"high in protein|plenty of protein|protein[- ]heavy",
            "low-carb": r"low[- ]carb|fewer carbs|less carbs|keto|low in carbs|low[- ]carbohydrate",
            "high-fiber": r"high[- ]fib(?:er|re)|fib(?:er|re)[- ]rich|more fib(?:er|re)|lots of fib(?:er|re)|high in fib(?:er|re)",
            "low-fat": r"low[- ]fat|less fat|lean\b|low in fat",
            "light": r"\blight\b|low[- ]cal(?:orie)?|something small|not too heavy|small (?:lunch|dinner|meal)"}
_EMPHASIS_RX = {k: re.compile(v, re.IGNORECASE) for k, v in EMPHASIS.items()}
FROM_HOME = re.compile(r"\b(?:kitchen|fridge|refrigerator|pantry|cupboard|freezer|at home|in the house|grab|"
                       r"what (?:we|i)(?:'ve| have| got)|(?:we|i) have (?:here|at home|in)|we've got|on hand|in stock|"
                       r"available|availability|make here|cook here|here at home|from home|what's (?:here|there|around))\b",
                       re.IGNORECASE)
STOPWORDS = {"a", "an", "the", "and", "or", "of", "for", "to", "with", "i", "me", "my", "we", "our", "is", "am", "are",
             "was", "it", "some", "this", "that", "today", "now", "just", "also", "so", "then", "please", "thanks",
             "you", "can", "could", "would", "should", "what", "in", "on", "at", "but", "too", "really", "very",
             "be", "do", "did", "have", "had", "has", "i'm", "im", "i've", "ive", "oh", "well", "yeah", "ok", "okay",
             "hmm", "um", "hi", "hey", "hello", "as", "by", "up", "any", "all", "earlier", "later", "again", "still"}
_WORD = re.compile(r"[a-zà-ÿ']+", re.IGNORECASE)
CLAUSE_SPLIT = re.compile(
    r"(?<!\d)[.!?;]+(?!\d)|\n+|"
    r"(?:,\s*|\s+)(?:and|but|so|also|plus|then)\s+(?=(?:i|i'm|im|i've|ive|i'd|i am|my|we|we're|can you|could you|"
    r"please|what|suggest|recommend|give|plan|any|how about|help|tell|no\b|not\b|nothing|skipped|allergic|i have)\b)|"
    r",\s*(?=(?:i|i'm|im|i've|i'd|i am|my|we|can you|could you|please|what|suggest|recommend|give|plan|any|how about|"
    r"help|tell|allergic|no|not|skipped|also)\b)", re.IGNORECASE)


@dataclass
class Clause:
    text: str
    kind: str          # intake, statement, negation, ask, filler, not_understood


@dataclass
class IntakeMention:
    """A food mention as parsed, the text it is grounded by (an alias may replace it) and its meal."""

    mention: Mention
    query: str
    meal: str | None


@dataclass
class ParsedRequest:
    """The request as the stages read it."""

    text: str
    clauses: list[Clause] = field(default_factory=list)
    intake: list[IntakeMention] = field(default_factory=list)
    allergies: list[str] = field(default_factory=list)        # user-level keys (shellfish, nuts, peanuts, …)
    conditions: list[str] = field(default_factory=list)
    diets: list[str] = field(default_factory=list)
    likes: list[str] = field(default_factory=list)
    dislikes: list[str] = field(default_factory=list)
    meals: list[str] = field(default_factory=list)            # the meals asked for, in order
    skipped_meals: list[str] = field(default_factory=list)
    limits: dict[str, float] = field(default_factory=dict)
    emphasis: list[str] = field(default_factory=list)
    from_home: bool = False
    not_understood: list[str] = field(default_factory=list)
    language: str = "en"
    source: str = "deterministic"
    notes: list[str] = field(default_factory=list)

    @property
    def mentions(self) -> list[Mention]:
        return [Mention(**{**m.mention.__dict__, "phrase": m.query}) for m in self.intake]

    @property
    def eaten_meals(self) -> list[str]:
        """Meals the request says were eaten (or skipped), in order of mention."""
        seen = [m.meal for m in self.intake if m.meal] + self.skipped_meals
        return list(dict.fromkeys(seen))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["intake"] = [{"phrase": m.mention.phrase, "query": m.query, "quantity": m.mention.quantity,
                        "unit": m.mention.unit, "meal": m.meal} for m in self.intake]
        return d


def _words(text: str) -> list[str]:
    return [w.lower() for w in _WORD.findall(text)]


def detect_language(text: str) -> str:
    """``en`` or the code of a language whose function words dominate the request."""
    words = _words(text)
    en = sum(w in ENGLISH_WORDS for w in words)
    best, hits = "en", 0
    for code, vocab in FOREIGN_WORDS.items():
        n = sum(w in vocab for w in words) + sum(2 for k in FOREIGN_MEALS if k in text.lower() and k not in MEAL_WORDS)
        if n > hits:
            best, hits = code, n
    return best if hits >= 2 and hits > en else "en"


def split_clauses(text: str) -> list[str]:
    """Sentences, then conjunction-led statements, then the ask verb: each clause carries one intent."""
    out = []
    for part in CLAUSE_SPLIT.split(text):
        part = (part or "").strip(" ,")
        if not part:
            continue
        m = ASK.search(part)
        if m and m.start() > 0 and EAT_VERB.search(part[: m.start()]):
            out += [part[: m.start()].strip(" ,"), part[m.start():].strip(" ,")]
        else:
            out.append(part)
    return [c for c in out if c]


def _meal_words(text: str) -> list[str]:
    found = []
    for m in re.finditer(r"\b(" + "|".join(sorted(map(re.escape, MEAL_WORDS), key=len, reverse=True)) + r")\b", text,
                         re.IGNORECASE):
        found.append((m.start(), MEAL_WORDS[m.group(1).lower()]))
    return [meal for _, meal in sorted(found)]


def _not_negated(text: str, start: int) -> bool:
    return not NEGATION_BEFORE.search(text[:start])


def _allergies(clause: str) -> list[str]:
    """Allergens named in an allergy clause (user-level keys; "nuts" alone covers tree nuts and peanuts)."""
    keys, taken = [], []
    for rx, key in ALLERGEN_RX:
        for m in rx.finditer(clause):
            if any(a <= m.start() < b for a, b in taken):
                continue
            taken.append((m.start(), m.end()))
            keys += ["tree_nuts", "peanuts"] if key == "nuts" else [key]
    if re.search(r"\bceliac|coeliac\b", clause, re.IGNORECASE) and "gluten" not in keys:
        keys.append("gluten")
    return list(dict.fromkeys(keys))


def _items(text: str) -> list[str]:
    """A like/dislike phrase as items: "mushrooms and onions" -> ["mushrooms", "onions"]."""
    text = re.sub(r"\b(?:food|foods|stuff|things|dishes|very much|a lot|so much|anything|at all|in my food)\b", "",
                  text, flags=re.IGNORECASE)
    items = []
    for it in re.split(r"\s*(?:,|\band\b|\bor\b|&|/)\s*", text):
        it = re.sub(r"^(?:the|a|an|any|some|eating|having)\s+", "", it.strip(), flags=re.IGNORECASE).strip(" .!?")
        if it and it.lower() not in STOPWORDS and len(it) <= 40:
            items.append(it.lower())
    return items


def _limits(clause: str) -> dict[str, float]:
    """Numeric limits stated in a clause: energy, carbohydrate, sodium, fat, sugar maxima; protein minimum."""
    out: dict[str, float] = {}
    for m in list(LIMIT_MAX.finditer(clause)) + list(LIMIT_POST.finditer(clause)):
        n = float(m.group("n").replace(",", "."))
        unit, what = (m.group("u") or "").lower(), (m.group("what") or "").lower()
        if what.startswith("protein"):
            continue
        if re.fullmatch(ENERGY_UNIT, unit) or (not unit and not what and n >= 100):
            out["energy_kcal_max"] = n
        elif what.startswith("carb"):
            out["carb_g_max"] = n
        elif what in ("sodium", "salt"):
            out["sodium_mg_max"] = n * (1000.0 if unit.startswith("g") else 1.0)
        elif what == "fat":
            out["fat_g_max"] = n
        elif what.startswith("sugar"):
            out["sugar_g_max"] = n
    m = CALORIE_MEAL.search(clause)
    if m and "energy_kcal_max" not in out:
        out["energy_kcal_max"] = float(m.group("n"))
    m = PROTEIN_MIN.search(clause)
    if m:
        out["protein_g_min"] = float(m.group("n"))
    return out


def _statement(clause: str, req: ParsedRequest) -> bool:
    """Allergies, conditions, diets, likes and dislikes; ``True`` when the clause was a statement."""
    hit = False
    if ALLERGY_CUE.search(clause):
        found = _allergies(clause)
        if found:
            req.allergies += [a for a in found if a not in req.allergies]
            hit = True
    for cond, rx in CONDITION_RX.items():
        m = rx.search(clause)
        if m and _not_negated(clause, m.start()):
            req.conditions += [cond] if cond not in req.conditions else []
            hit = True
    for diet, rx in DIET_RX.items():
        m = rx.search(clause)
        if m and _not_negated(clause, m.start()) or (m and diet == "vegetarian" and "meat" in m.group(0).lower()):
            req.diets += [diet] if diet not in req.diets else []
            hit = True
    if hit:
        return True
    m = LIKE_RX.search(clause)
    if m and not re.search(r"\bi(?:'d| would) like\b", clause, re.IGNORECASE):
        req.likes += [x for x in _items(m.group("x") or m.group("y")) if x not in req.likes]
        return True
    m = DISLIKE_RX.search(clause)
    if m and not NEGATED_MEAL.search(clause) and not NOTHING_EATEN.search(clause):
        items = _items(m.group("x") or m.group("y") or m.group("z"))
        items = [x for x in items if x not in MEAL_WORDS and not ALLERGEN_WORDS_ONLY.fullmatch(x)]
        if items:
            req.dislikes += [x for x in items if x not in req.dislikes]
            return True
    return False


ALLERGEN_WORDS_ONLY = re.compile(r"allerg\w*", re.IGNORECASE)


def _ask(clause: str, req: ParsedRequest, intake_clause: bool) -> bool:
    """Meals wanted, emphasis, limits and the home flag; ``True`` when the clause asks for something."""
    asks = bool(ASK.search(clause)) or (not intake_clause and bool(_meal_words(clause)) and "?" in req.text)
    limits = _limits(clause)
    emphasis = [k for k, rx in _EMPHASIS_RX.items() if rx.search(clause)]
    home = bool(FROM_HOME.search(clause))
    if not (asks or limits or emphasis or home):
        return False
    if not intake_clause:
        req.meals += [m for m in _meal_words(clause) if m not in req.meals]
    req.limits.update(limits)
    req.emphasis += [e for e in emphasis if e not in req.emphasis]
    req.from_home = req.from_home or home
    return True


_MEAL_ALT = "|".join(sorted(map(re.escape, MEAL_WORDS), key=len, reverse=True))
MEAL_MARKER = re.compile(rf"\b(?:(?:for|at|during|as|with|from)\s+(?:my\s+|a\s+|an\s+|the\s+|today's\s+)?"
                         rf"(?:late\s+|early\s+|quick\s+)?(?P<m1>{_MEAL_ALT})|(?P<m2>{_MEAL_ALT})\s+(?:was|is|were|today)|"
                         rf"(?P<t>{'|'.join(map(re.escape, TIME_MEALS))}))\b", re.IGNORECASE)
EAT_LEAD = re.compile(r"\b(?:i|we)(?:'ve|'d| have| had)?\s+(?:just\s+|already\s+|only\s+)?(?:had|ate|eaten|drank|drunk|"
                      r"grabbed|snacked on|consumed|finished|munched on|devoured|tried|got)\b|"
                      r"\b(?:had|ate|eaten|drank|having|eating|drinking)\b", re.IGNORECASE)


def _meal_spans(clause: str) -> list[tuple[str, str | None]]:
    """The clause cut at its meal markers: each food span with the meal it belongs to ("X for breakfast and Y
    for lunch": X at breakfast, Y at lunch; "for breakfast I had X": the marker leads)."""
    out, last = [], 0
    markers = list(MEAL_MARKER.finditer(clause))
    for i, m in enumerate(markers):
        meal = MEAL_WORDS[(m.group("m1") or m.group("m2")).lower()] if (m.group("m1") or m.group("m2")) \
            else TIME_MEALS[m.group("t").lower()]
        before = clause[last:m.start()]
        if _content(EAT_LEAD.sub(" ", before)):
            out.append((before, meal))
        else:   # the marker leads its foods: they run to the next marker
            end = markers[i + 1].start() if i + 1 < len(markers) else len(clause)
            out.append((clause[m.end():end], meal))
            last = end
            continue
        last = m.end()
    if _content(EAT_LEAD.sub(" ", clause[last:])):
        out.append((clause[last:], out[-1][1] if out and not markers else None))
    return out or [(clause, None)]


def _intake(clause: str, req: ParsedRequest) -> bool:
    """Food mentions of an intake clause; ``True`` when any was found."""
    found = False
    for span, meal in _meal_spans(clause):
        body = EAT_LEAD.sub(" ", span)
        body = re.sub(r"^\s*(?:so|well|ok|okay|and|also|then|earlier|today|yesterday)\b[\s,]*", "", body.strip(),
                      flags=re.IGNORECASE)
        for piece in _split_list(body):
            try:
                mentions = parse_meal(piece)
            except ValueError:
                continue
            for m in mentions:
                if not [w for w in _words(m.phrase) if w not in STOPWORDS]:
                    continue
                query = ALIASES.get(m.phrase.lower().strip(), m.phrase)
                if query:
                    req.intake.append(IntakeMention(m, query, meal))
                    found = True
    return found


def _split_list(text: str) -> list[str]:
    """Split a food list on commas and list words, keeping dish names ("mac and cheese") whole."""
    protected, keep = text, {}
    for i, m in enumerate(list(COMPOUND_DISHES.finditer(text)) +
                          list(re.finditer(rf"\b\w+ (?:and|&) \w+ {DISH_NOUNS}\b", text, re.IGNORECASE))):
        token = f"dish{i}x"
        keep[token] = m.group(0)
        protected = protected.replace(m.group(0), token, 1)
    pieces = [p for p in LIST_SPLIT.split(protected) if p and p.strip()]
    out = []
    for p in pieces:
        for token, dish in keep.items():
            p = p.replace(token, dish)
        out.append(p.strip())
    return out


def _content(text: str) -> str:
    return " ".join(w for w in _words(text) if w not in STOPWORDS)


def parse_request(text: str) -> ParsedRequest:
    """Parse a request into clauses and what each says (see the module docstring)."""
    if not text or not text.strip():
        raise ValueError("Empty request: say what you ate and what to suggest, e.g. 'I had oatmeal, suggest a lunch'.")
    if len(text) > MAX_REQUEST_CHARS:
        raise ValueError(f"Request too long ({len(text)} characters; at most {MAX_REQUEST_CHARS}).")
    clean = text.replace("’", "'").replace("‘", "'").replace("“", '"').replace("”", '"').strip()
    req = ParsedRequest(text=text, language=detect_language(clean))
    if req.language != "en":
        meals = [meal for k, meal in FOREIGN_MEALS.items() if re.search(rf"\b{re.escape(k)}\b", clean, re.IGNORECASE)]
        req.meals = list(dict.fromkeys(meals))[-1:]     # the last meal named is usually the one asked for
        req.not_understood.append(clean)
        req.notes.append(f"the request seems to be in {LANGUAGE_NAMES[req.language]}; only English is understood "
                         "(meal words aside)")
        req.clauses.append(Clause(clean, "not_understood"))
        return req
    for clause in split_clauses(clean):
        req.clauses.append(Clause(clause, _classify(clause, req)))
    return req


def _classify(clause: str, req: ParsedRequest) -> str:
    """Read one clause into ``req``; returns the clause's kind."""
    if FILLER.match(clause) or not _content(clause):
        return "filler"
    if _statement(clause, req):
        return "statement"
    skipped = [MEAL_WORDS[m.group(1).lower()] for m in NEGATED_MEAL.finditer(clause)]
    if skipped or NOTHING_EATEN.search(clause) or NOT_HUNGRY.search(clause):
        req.skipped_meals += [m for m in skipped if m not in req.skipped_meals]
        if ASK.search(clause):
            _ask(clause[ASK.search(clause).start():], req, intake_clause=False)
        return "negation"
    intake_clause = bool(EAT_VERB.search(clause)) and not ASK.search(clause)
    if _ask(clause, req, intake_clause):
        return "ask"
    if intake_clause or not req.clauses:
        if _intake(clause, req):
            return "intake"
    req.not_understood.append(clause)
    return "not_understood"


def adjust_for_emphasis(target: MealTarget, emphasis: list[str]) -> MealTarget:
    """Requested emphasis moves the target (documented multipliers; the diet's carbohydrate band stays)."""
    if "high-protein" in emphasis:
        target.protein_g *= 1.5
        target.reasons.append("high-protein request: protein target × 1.5")
    if "low-carb" in emphasis and target.diet != "low_carb":
        target.carb_g *= 0.6
        target.reasons.append("low-carb request: carbohydrate target × 0.6")
    if "high-fiber" in emphasis:
        target.fiber_g *= 1.5
        target.reasons.append("high-fiber request: fibre target × 1.5")
    if "low-fat" in emphasis:
        target.fat_g *= 0.6
        target.reasons.append("low-fat request: fat target × 0.6")
    if "light" in emphasis:
        target.energy_kcal *= 0.75
        target.reasons.append("light request: energy target × 0.75")
    return target


def apply_limits(target: MealTarget, limits: dict[str, float]) -> MealTarget:
    """Stated numeric limits cap the target (and Stage 4 enforces them as hard filters)."""
    if "energy_kcal_max" in limits and target.energy_kcal > limits["energy_kcal_max"]:
        target.energy_kcal = limits["energy_kcal_max"] * 0.9
        target.reasons.append(f"stated limit: under {limits['energy_kcal_max']:.0f} kcal")
    if "carb_g_max" in limits and target.carb_g > limits["carb_g_max"]:
        target.carb_g = limits["carb_g_max"] * 0.9
        target.reasons.append(f"stated limit: under {limits['carb_g_max']:.0f} g carbohydrate")
    if "sodium_mg_max" in limits:
        target.sodium_mg_max = min(target.sodium_mg_max, limits["sodium_mg_max"])
        target.reasons.append(f"stated limit: at most {limits['sodium_mg_max']:.0f} mg sodium")
    if "fat_g_max" in limits and target.fat_g > limits["fat_g_max"]:
        target.fat_g = limits["fat_g_max"] * 0.9
    if "sugar_g_max" in limits:
        target.sugars_g_max = min(target.sugars_g_max, limits["sugar_g_max"])
    if "protein_g_min" in limits and target.protein_g < limits["protein_g_min"]:
        target.protein_g = limits["protein_g_min"] * 1.1
        target.reasons.append(f"stated minimum: {limits['protein_g_min']:.0f} g protein")
    return target


# --------------------------------------------------------------------------- the same structure from an LLM


class LLMIntake(BaseModel):
    model_config = ConfigDict(extra="forbid")
    phrase: str = Field(min_length=1, max_length=80)
    quantity: float | None = Field(None, ge=0, le=5000)
    unit: str | None = Field(None, max_length=20)
    meal: str | None = Field(None, pattern="^(breakfast|lunch|dinner|snack)$")


class LLMRequest(BaseModel):
    """The JSON an LLM must return for a request (validated, then checked against the vocabularies)."""

    model_config = ConfigDict(extra="forbid")
    intake: list[LLMIntake] = Field(default_factory=list, max_length=20)
    allergies: list[str] = Field(default_factory=list, max_length=10)
    conditions: list[str] = Field(default_factory=list, max_length=3)
    diets: list[str] = Field(default_factory=list, max_length=5)
    likes: list[str] = Field(default_factory=list, max_length=10)
    dislikes: list[str] = Field(default_factory=list, max_length=10)
    meals: list[str] = Field(default_factory=list, max_length=4)
    limits: dict[str, float] = Field(default_factory=dict)
    emphasis: list[str] = Field(default_factory=list, max_length=5)
    from_home: bool = False
    not_understood: list[str] = Field(default_factory=list, max_length=10)


USER_ALLERGENS = {"milk", "egg", "fish", "crustacean_shellfish", "shellfish", "tree_nuts", "peanuts", "wheat",
                  "soybeans", "sesame", "gluten"}
LIMIT_KEYS = {"energy_kcal_max", "carb_g_max", "protein_g_min", "sodium_mg_max", "fat_g_max", "sugar_g_max"}


def _check_llm(ans: LLMRequest) -> None:
    bad = ([a for a in ans.allergies if a not in USER_ALLERGENS] + [c for c in ans.conditions if c not in CONDITIONS]
           + [d for d in ans.diets if d not in RESTRICTIONS] + [m for m in ans.meals if m not in MEAL_ORDER]
           + [k for k in ans.limits if k not in LIMIT_KEYS] + [e for e in ans.emphasis if e not in EMPHASIS])
    if bad:
        raise ValueError(f"values outside the vocabularies: {bad[:5]}")


def llm_parse_request(client, text: str, max_tokens: int = 400) -> ParsedRequest:
    """The request parsed by an LLM under :class:`LLMRequest`'s schema; invalid output falls back to
    :func:`parse_request` and the parse's notes say why. Allergies and conditions found by the deterministic
    parse are always kept (an LLM can add a constraint, never drop one)."""
    base = parse_request(text)
    msg = [{"role": "system", "content": "Extract from the user's message, as JSON: intake (foods eaten with "
                                         "quantity, unit and meal), allergies, conditions, diets, likes, dislikes, "
                                         "meals asked for, numeric limits, emphasis, from_home, not_understood."},
           {"role": "user", "content": text}]
    call = client.chat(msg, schema=LLMRequest.model_json_schema(), max_tokens=max_tokens)
    try:
        if not call.ok:
            raise ValueError(call.error or "no answer")
        ans = LLMRequest.model_validate_json(call.text.strip())
        _check_llm(ans)
    except (ValidationError, ValueError, json.JSONDecodeError) as exc:
        base.notes.append(f"LLM parse rejected ({str(exc).splitlines()[0][:120]}); deterministic parse used")
        return base
    intake = [IntakeMention(Mention(i.phrase, i.quantity, i.unit, "count" if i.quantity is not None else "none"),
                            ALIASES.get(i.phrase.lower(), i.phrase) or i.phrase, i.meal) for i in ans.intake]
    return ParsedRequest(text=text, clauses=base.clauses, intake=intake,
                         allergies=list(dict.fromkeys(base.allergies + ans.allergies)),
                         conditions=list(dict.fromkeys(base.conditions + ans.conditions)),
                         diets=list(dict.fromkeys(base.diets + ans.diets)), likes=ans.likes, dislikes=ans.dislikes,
                         meals=ans.meals, skipped_meals=base.skipped_meals, limits=ans.limits, emphasis=ans.emphasis,
                         from_home=ans.from_home, not_understood=ans.not_understood, language=base.language,
                         source="llm")
