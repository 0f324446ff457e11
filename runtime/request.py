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
  keeping dish names such as "mac and cheese" whole; informal names through :data:`runtime.lexicon.ALIASES`);
* **filler** ("hi", "please", "hmm") is ignored, and anything else is reported as not understood.

The parse is deterministic. With an LLM configured, :func:`llm_parse_request` asks for the same structure
under a JSON schema, validates it, and falls back to this parse (saying why) on invalid output.

Over 250 lines because the extractors fill one ParsedRequest and share its small helpers; the vocabulary is in runtime/lexicon.py and the LLM path in runtime/request_llm.py.
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field

from runtime import lexicon as lx
from runtime.allergens import normalize_allergies
from runtime.meal_parser import COUNT_UNITS, DESCRIPTORS, SIZES, Mention, one_typo, parse_meal, singular


@dataclass
class Clause:
    text: str
    kind: str          # intake, statement, negation, past (another day's food), ask, directive (for the robot),
    #                    filler, not_understood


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
    wanted: list[str] = field(default_factory=list)          # ingredients the ask wants ("ideas with chicken")
    meals: list[str] = field(default_factory=list)            # the meals asked for, in order
    skipped_meals: list[str] = field(default_factory=list)
    unspecified_meals: list[str] = field(default_factory=list)  # eaten, food not said ("lunch was huge")
    limits: dict[str, float] = field(default_factory=dict)
    emphasis: list[str] = field(default_factory=list)
    from_home: bool = False
    not_understood: list[str] = field(default_factory=list)
    language: str = "en"
    source: str = "deterministic"
    notes: list[str] = field(default_factory=list)
    hour_now: float | None = None          # the time of day the request says it is ("it's 3pm"), 0-24
    occasion: str | None = None            # what the asked meal is for: "dessert", "post-workout" (lexicon.OCCASIONS)

    @property
    def previous_clause(self) -> str:
        return self.clauses[-1].text if self.clauses else ""

    @property
    def mentions(self) -> list[Mention]:
        return [Mention(**{**m.mention.__dict__, "phrase": m.query}) for m in self.intake]

    @property
    def eaten_meals(self) -> list[str]:
        """Meals the request says were eaten (or skipped), in order of mention."""
        seen = [m.meal for m in self.intake if m.meal] + self.skipped_meals + self.unspecified_meals
        return list(dict.fromkeys(seen))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["intake"] = [{"phrase": m.mention.phrase, "query": m.query, "quantity": m.mention.quantity,
                        "unit": m.mention.unit, "meal": m.meal} for m in self.intake]
        return d


def _hour_said(text: str) -> float | None:
    """The time of day a request says it is now ("it's 3pm", "it's almost noon", "now 7:30 pm"), else ``None``; a
    bare hour without am/pm or minutes ("it's 3") is not read."""
    m = lx.CLOCK_NOW.search(text)
    if not m:
        return None
    if m.group("word"):
        return 0.0 if m.group("word").lower() == "midnight" else 12.0
    h, minutes, ap = int(m.group("h")), int(m.group("m") or 0), (m.group("ap") or "").lower().replace(".", "")
    if not ap and m.group("m") is None or h > 23 or minutes > 59:
        return None
    if ap == "pm" and h < 12:
        h += 12
    elif ap == "am" and h == 12:
        h = 0
    return h + minutes / 60


def _words(text: str) -> list[str]:
    return [w.lower() for w in lx._WORD.findall(text)]


def detect_language(text: str) -> str:
    """``en`` or the code of a language whose function words dominate the request."""
    return _language_signal(text)[0]


def _language_signal(text: str) -> tuple[str, int]:
    """(language, how many of its words the text has): ``en`` with 0 when no language's words are there."""
    words = _words(text)
    en = sum(w in lx.ENGLISH_WORDS for w in words)
    best, hits = "en", 0
    for code, vocab in lx.FOREIGN_WORDS.items():
        n = sum(w in vocab for w in words) + sum(2 for k in lx.FOREIGN_MEALS if k in text.lower() and k not in lx.MEAL_WORDS)
        if n > hits:
            best, hits = code, n
    return (best, hits) if hits >= 2 and hits > en else ("en", en)


def _language_pieces(text: str) -> list[tuple[str, str]]:
    """The text cut at its commas and sentence ends into runs of one language: [(code, text), ...]."""
    groups: list[tuple[str, list[str]]] = []
    for part in (p.strip() for p in re.split(r"(?<=[,;.!?])\s+", text) if p.strip()):
        lang, strength = _language_signal(part)
        if groups and (groups[-1][0] == lang or strength == 0):     # "huevos, maní, ...": a list goes on
            lang = groups[-1][0]
            groups[-1][1].append(part)
        else:
            groups.append((lang, [part]))
    return [(lang, " ".join(parts).strip(" ,;")) for lang, parts in groups] or [("en", text)]


def split_clauses(text: str) -> list[str]:
    """Sentences, then conjunction-led statements, then the ask verb: each clause carries one intent."""
    out = []
    for part in (p for c in lx.CLAUSE_SPLIT.split(text) for q in lx.RUN_ON_EAT.split(c or "")
                 for p in lx.RUN_ON_HAD.split(q)):
        part = (part or "").strip(" ,")
        if not part:
            continue
        m = lx.ASK.search(part)
        eat = lx.EAT_VERB.search(part[: m.start()]) if m and m.start() > 0 else None
        if eat:
            # "had polenta for lunch, vegetarian dinner idea": the ask starts at the comma before it, so what it
            # asks for ("vegetarian") is not said of the food eaten
            cut = part.rfind(",", eat.end(), m.start())
            cut = cut + 1 if cut >= 0 else m.start()
            out += [part[:cut].strip(" ,"), part[cut:].strip(" ,")]
        else:
            out.append(part)
    return [c for c in out if c]


def _meal_words(text: str) -> list[str]:
    found = []
    for m in re.finditer(r"\b(" + "|".join(sorted(map(re.escape, lx.MEAL_WORDS), key=len, reverse=True)) + r")\b", text,
                         re.IGNORECASE):
        if re.search(r"\b(?:after|before|post)[- ](?:my |the |a )?$", text[:m.start()], re.IGNORECASE):
            continue            # "something sweet for after dinner": a time, not the meal
        found.append((m.start(), lx.MEAL_WORDS[m.group(1).lower()], m.group(1).lower() in lx.WEAK_MEAL_WORDS))
    strong = [f for f in found if not f[2]]
    return [meal for _, meal, _ in sorted(strong or found)]


def _not_negated(text: str, start: int) -> bool:
    return not lx.NEGATION_BEFORE.search(text[:start])


def _not_right_before(text: str, start: int) -> bool:
    """Whether "not" stands right before ``start`` ("(not celiac)", "not peanuts")."""
    return bool(re.search(r"\(?\bnot\s+$", text[:start], re.IGNORECASE))


def _allergies(clause: str, ok: bool = True) -> list[str]:
    """Allergens named in an allergy clause (user-level keys; "nuts" alone covers tree nuts and peanuts), up to
    where it turns to a dislike ("allergic to shellfish and also hate fish": shellfish only); an allergen noun with
    one typo counts as the noun ("allergic to egss")."""
    cue = lx.ALLERGY_CUE.search(clause)
    if cue:     # a dislike after the allergy is not part of it; one before it ("I hate that I'm allergic to X") is kept
        turn = lx.DISLIKE_TURN.search(clause, cue.end())
        clause = clause[: turn.start()] if turn else clause
    keys, taken = [], []
    for m in lx.ALLERGEN_OK.finditer(clause) if ok else ():    # "peanuts are fine though": not an allergy
        said = m.group("x") or m.group("y")
        if not lx.NOT_OK_WORDS.search(m.group(0)) and any(rx.fullmatch(w) for w in said.lower().split()[-1:]
                                                          for rx, _ in lx.ALLERGEN_RX) \
                and not lx.ALLERGY_CUE.search(clause[m.end():m.end() + 40] if m.group("y") else ""):
            taken.append((m.start(m.lastgroup), m.end(m.lastgroup)))
    for rx, key in lx.ALLERGEN_RX:
        for m in rx.finditer(clause):
            if any(a <= m.start() < b for a, b in taken) or _not_right_before(clause, m.start()):
                continue          # "wheat allergy (not celiac)", "tree nuts, not peanuts"
            taken.append((m.start(), m.end()))
            keys += ["tree_nuts", "peanuts"] if key == "nuts" else [key]
    celiac = re.search(r"\b(?:celiac|coeliac)\b", clause, re.IGNORECASE)
    if celiac and not _not_right_before(clause, celiac.start()) and "gluten" not in keys:
        keys.append("gluten")                 # "wheat allergy (not celiac)": wheat only
    for _, right in _allergen_typos(clause, taken):
        keys += [k for k in _allergies(right) if k not in keys]
    return list(dict.fromkeys(keys))


def _allergen_typos(clause: str, taken: list[tuple[int, int]] | None = None) -> list[tuple[str, str]]:
    """(word, allergen noun) for each word after an allergy cue that is one typo from an allergen noun and not
    already read as an allergen ("allergic to egss and sesmae")."""
    cue = lx.ALLERGY_CUE.search(clause)
    if not cue:
        return []
    out = []
    for m in re.finditer(r"[a-z]+", clause[cue.end():], re.IGNORECASE):
        w, at = m.group(0).lower(), cue.end() + m.start()
        if len(w) < 4 or w in lx.NOT_ALLERGEN_TYPO or any(a <= at < b for a, b in taken or []) or \
                any(rx.fullmatch(w) for rx, _ in lx.ALLERGEN_RX):
            continue
        right = next((n for n in lx.ALLERGEN_NOUNS if one_typo(w, n)), None)
        if right:
            out.append((m.group(0), right))
    return out


def _items(text: str) -> list[str]:
    """A like/dislike phrase as items: "mushrooms and onions" -> ["mushrooms", "onions"]."""
    text = re.sub(r"\b(?:food|foods|stuff|things|dishes|very much|a lot|so much|anything|at all|in my food|texture|taste|"
                  r"smell|flavor|flavour|"
                  r"(?:for|at|in|with) (?:my |the |a )?(?:breakfast|lunch|dinner|snack|meal|it)|please|pls|thanks|"
                  r"for me|today|tonight|lately|these days|anymore|haha|lol|tbh|honestly|ugh|really|though|tho|my|leftovers?)\b", "",
                  lx.EMPHATIC_NONE.sub("", text), flags=re.IGNORECASE)
    items = []
    for it in re.split(r"\s*(?:,|:|\band\b|\bn\b|\bor\b|&|/)\s*", text):
        it = re.sub(r"^(?:the|a|an|any|some|eating|having)\s+", "", it.strip(), flags=re.IGNORECASE).strip(" .!?")
        if it and it.lower() not in lx.STOPWORDS and len(it) <= 40:
            items.append(it.lower())
    return items


def _limits(clause: str) -> dict[str, float]:
    """Numeric limits stated in a clause: energy, carbohydrate, sodium, fat, sugar maxima; protein minimum."""
    out: dict[str, float] = {}
    spans: list[tuple[int, int]] = []

    def take(m: re.Match) -> bool:
        key, value = _limit(float(m.group("n").replace(",", ".")), (m.group("u") or "").lower(),
                            (m.group("what") or "").lower())
        if key and key not in out:
            out[key] = value
            spans.append(m.span())
        return bool(key)

    # the nutrient named before its limit first ("keep the sodium under 700"), so that its "under 700" is not also
    # read as a bare energy limit; then a maximum that lists several ("at most 15g fat and 500 cal")
    for rx in (lx.LIMIT_PRE, lx.LIMIT_MAX, lx.LIMIT_POST):
        for m in rx.finditer(clause):
            if not any(a < m.end() and m.start() < b for a, b in spans) and take(m):
                more = lx.LIMIT_MORE.match(clause, m.end())       # "and 500 cal" right after a stated maximum
                while more and take(more):
                    more = lx.LIMIT_MORE.match(clause, more.end())
    m = lx.CALORIE_MEAL.search(clause)
    if m and "energy_kcal_max" not in out:
        out["energy_kcal_max"] = float(m.group("n"))
    m = lx.PROTEIN_MIN.search(clause)
    if m:
        out["protein_g_min"] = float(m.group("n") or m.group("n2"))
    return out


def _limit(n: float, unit: str, what: str) -> tuple[str | None, float]:
    """One stated maximum as (limit key, value); mg alone means sodium, a bare number ≥ 100 means kcal."""
    if what.startswith("protein"):
        return None, n
    if re.fullmatch(lx.ENERGY_UNIT, unit) or what in ("calories", "kcal") or (not unit and not what and n >= 100):
        return "energy_kcal_max", n
    if what.startswith("carb"):
        return "carb_g_max", n
    if what in ("sodium", "salt") or (unit in ("mg", "milligram", "milligrams") and not what):
        return "sodium_mg_max", n * (1000.0 if unit.startswith("g") else 1.0)
    if what == "fat":
        return "fat_g_max", n
    if what.startswith("sugar"):
        return "sugar_g_max", n
    return None, n


def _add(values: list[str], new: list[str]) -> None:
    """Append the new items, skipping ones already there as singular or plural."""
    stems = {singular(v) for v in values}
    for x in new:
        if singular(x) not in stems:
            values.append(x)
            stems.add(singular(x))


def _group(m: re.Match) -> str:
    return next(g for g in m.groups() if g)


def _statement(clause: str, req: ParsedRequest, question: bool = False) -> bool:
    """Allergies, conditions, diets, likes and dislikes; ``True`` when the clause says any of them."""
    # a denied allergy ("no allergies", "not an allergy tho") is taken out; what is left is read as usual, and an
    # allergen after "except" / "apart from" / "but" is an allergy ("no allergies except shellfish")
    denied = bool(lx.NO_ALLERGY.search(clause))
    text = lx.NO_ALLERGY.sub(" ", clause) if denied else clause
    hit = denied
    reopen = lx.ALLERGY_REOPEN.search(text) if denied else None
    reopened = _allergies(text[reopen.end():]) if reopen else []
    cued = bool(lx.ALLERGY_CUE.search(text)) or bool(lx.FREE_OF.search(text) and not lx.FREE_OF_EATEN.search(text))
    if cued or reopened:
        if cued:
            # "no lobster, I'm allergic"; an allergen said to be fine counts only in a statement, not in a question
            found = _allergies(text, ok=not question) or ([] if denied else _allergies(req.previous_clause, ok=False))
        else:
            found = reopened
        req.notes += [f"read '{w}' as '{n}'" for w, n in _allergen_typos(text)]
        if found:
            _add(req.allergies, found)
            # a dislike the allergies now cover goes ("no lobster, I'm allergic"); one of another allergen stays
            held = normalize_allergies(req.allergies)
            req.dislikes[:] = [d for d in req.dislikes
                               if not (named := normalize_allergies(_allergies(d))) or not named <= held]
            hit = True
    for cond, rx in lx.CONDITION_RX.items():
        m = rx.search(clause)
        # someone else's condition counts when the meal is for them too ("dinner for both of us")
        if m and _not_negated(clause, m.start()) and (not lx.SOMEONE_ELSE.search(clause) or (
                lx.OTHERS_NOW.search(clause) and lx.SHARED_MEAL.search(req.text))):
            _add(req.conditions, [cond])
        hit = hit or bool(m)          # understood either way ("diabetes runs in my family")
    ok = lx.ALLERGEN_OK.search(clause)
    if ok and any(rx.search(ok.group(0)) for rx, _ in lx.ALLERGEN_RX):     # "eggs are fine": understood, no allergy
        req.notes.append(f"'{ok.group(0)}': not read as an allergy")
        hit = True
    if lx.PREDIABETES.search(clause):
        req.notes.append("prediabetes noted (not read as diabetes)")
        hit = True
    if lx.HABIT_EAT.match(clause):
        req.notes.append(f"habit noted: '{clause.strip()}' (not food eaten now)")
        hit = True                            # "i still eat chicken", "I do eat eggs": what is eaten, not intake
    if lx.GOALS.search(clause):
        req.notes.append(f"goal noted: '{lx.GOALS.search(clause).group(0)}' (no diet is inferred from it)")
        hit = True
    for diet, rx in lx.DIET_RX.items():
        for m in rx.finditer(clause):
            if lx.HEDGED_DIET.search(clause[: m.start()]) or re.match(r"-?ish\b", clause[m.end():]):
                hit = True        # "vegetarian-ish, I still eat chicken", "mostly plant based": no hard filter
                req.notes.append(f"'{m.group(0)}' said loosely: no {diet} filter applied")
            elif _not_negated(clause, m.start()) or re.search(r"\bno (?:meat|animal)", m.group(0), re.IGNORECASE):
                _add(req.diets, [diet])
                hit = True
                break
    for m in lx.LIKE_RX.finditer(clause):
        if not re.search(r"\bi(?:'d| would) like\b", clause, re.IGNORECASE) and _not_negated(clause, m.start()):
            _add(req.likes, _items(_group(m)))
            hit = True
    for m in lx.DISLIKE_RX.finditer(text):
        if m.group("u"):
            _add(req.dislikes, [m.group("u").lower()])       # "nothing spicy"
            hit = True
            continue
        if lx.NEGATED_MEAL.search(clause) or lx.NOTHING_EATEN.search(clause) or lx.ALLERGY_CUE.search(text[m.start():]):
            continue        # "no lobster, I'm allergic": the allergy reads it ("allergic to X, also hate Y" does not)
        if m.group("v") and req.clauses and req.clauses[-1].kind == "intake":
            continue        # "a hamburger for dinner, plain, no cheese" describes what was eaten
        if m.group("v") and lx.TODAY_ONLY.search(clause):
            continue        # "no soda today": what was not had, not what the person avoids
        hit = hit or bool(req.allergies and _allergies(_group(m)))       # "lactose intolerant so no milk"
        if lx.EMPHATIC_NONE.search(_group(m)) and (named := _allergies(lx.EMPHATIC_NONE.sub("", _group(m)))):
            _add(req.allergies, named)       # "no nuts of any kind": read the safe way, as an allergy
            hit = True
        held = normalize_allergies(req.allergies)
        items = [x for x in _items(_group(m))
                 if not ((named := normalize_allergies(_allergies(x))) and named <= held)
                 and not lx.NOT_DISLIKE.match(x) and not lx.MEAL_WORDS.get(x)
                 and not any(rx.search(f"no {x}") for rx in lx.DIET_RX.values())]
        if items:
            _add(req.dislikes, items)
            hit = True
    for m in lx.LIKE_EQ.finditer(text):              # "mango and pineapple = yes please"
        _add(req.likes, _items(m.group("x")))
        hit = True
    return hit


def _continues_ask(clause: str, req: ParsedRequest) -> bool:
    """A clause of meal words right after an ask, cut from it by the list ("breakfast, lunch and a couple snacks
    for a hike")."""
    return bool(req.clauses and req.clauses[-1].kind == "ask" and _meal_words(clause)
                and not lx.EAT_VERB.search(clause))


def _ask(clause: str, req: ParsedRequest, intake_clause: bool, question: bool = False) -> bool:
    """Meals wanted, emphasis, limits and the home flag; ``True`` when the clause asks for something (``question``:
    a clause asked as a question, where a meal word is the ask: "is a midnight snack ok?")."""
    meal_words = bool(_meal_words(clause))
    asks = bool(lx.ASK.search(clause)) or (not intake_clause and meal_words and (
        question or _only_ask_words(clause) or bool(lx.MEAL_WITH.search(clause)))) or (
        not intake_clause and bool(lx.MAKE_WITH.search(clause) or lx.SOMETHING_WITH.search(clause)))
    limits = _limits(clause)
    emphasis = [k for k, rx in lx._EMPHASIS_RX.items() if rx.search(clause)]
    home = bool(lx.FROM_HOME.search(clause))
    occasion = None if intake_clause else next(
        (k for k, rx in lx.OCCASION_RX.items() for m in rx.finditer(clause)
         if not lx.NEGATED_BEFORE.search(" ".join(re.split(r"[,;]", clause[:m.start()])[-1].split()[-3:]))), None)
    # "dessert ideas", "something sweet?": an occasion asked about is an ask
    asks = asks or bool(occasion and (question or lx.IDEAS.search(clause)))
    if not (asks or limits or emphasis or home):
        return False
    if not intake_clause:
        wanted = _meal_words(clause) or [lx.ASK_TIME_MEALS[m.group(0).lower()] for m in lx.ASK_TIME.finditer(clause)]
        req.meals += [m for m in wanted if m not in req.meals]
    req.limits.update(limits)
    req.emphasis += [e for e in emphasis if e not in req.emphasis]
    req.occasion = occasion or req.occasion   # not in intake ("had a shake after the gym") or negated ("no dessert")
    listed = []
    for m in lx.WANTED_LIST.finditer(clause):       # "with chicken, rice and broccoli": each of them
        for x in _items(m.group("x")) if not lx.NOT_WANTED.match(m.group("x").strip()) else []:
            if lx.MICRONUTRIENT.match(x):         # "a breakfast with iron": a nutrient the targets do not carry
                _add(req.not_understood, [f"{x} (a nutrient the targets do not include)"])
            elif not lx.NOT_WANTED.match(x) and not lx.FROM_HOME.search(x) and x not in lx.MEAL_WORDS:
                listed.append(x)
    _add(req.wanted, listed)
    if listed and lx.MAKE_WITH.search(clause):      # "what can I make with chicken and rice": what the person has
        home = True
    have = (lx.HAVE_FOODS.match(clause) or lx.HAVE_FOODS_IN.search(clause)) if home else None
    if have and not lx.CONDITION_RX["diabetes"].search(clause):
        _add(req.wanted, [x for x in _items(have.group("x")) if not lx.NOT_WANTED.match(x) and not re.search(
            r"\d|\b(?:time|minutes?|hours?|kids|guests|people|friends|no|nothing|diabetes|allerg\w*)\b", x)])
    req.from_home = req.from_home or home
    return True


def _only_ask_words(clause: str) -> bool:
    """A short clause of meal words, emphasis, diets and limits only ("high fiber dinner?", "lunch ideas please",
    "low sodium dinner")."""
    rest = clause
    for rx in [*lx._EMPHASIS_RX.values(), *lx.DIET_RX.values(), lx.LIMIT_MAX, lx.LIMIT_PRE, lx.LIMIT_POST,
               lx.FROM_HOME, lx.ASK_PURPOSE]:
        rest = rx.sub(" ", rest)
    words = [w for w in _words(rest) if w not in lx.STOPWORDS and w not in lx.MEAL_WORDS and w not in lx.ASK_ONLY_WORDS]
    return not words


PAST = "past"          # the meal of a span eaten on another day: noted, not today's intake


def _note_past(req: ParsedRequest, text: str) -> None:
    """Food of another day is told back, not counted (a meal span, a list piece or a whole clause)."""
    req.notes.append(f"eaten on another day, not counted in today's intake: '{text}'")


def _meal_spans(clause: str) -> list[tuple[str, str | None]]:
    """The clause cut at its meal markers: each food span with the meal it belongs to ("X for breakfast and Y
    for lunch": X at breakfast, Y at lunch; "for breakfast I had X": the marker leads); :data:`PAST` for the food
    of another day ("last night")."""
    out, last = [], 0
    markers = list(lx.MEAL_MARKER.finditer(clause))
    for i, m in enumerate(markers):
        word = m.group("m1") or m.group("m2") or m.group("m4")
        meal = lx.MEAL_WORDS[word.lower()] if word else lx.TIME_MEALS[m.group("t").lower()]
        meal = PAST if lx.PAST_DAY.search(m.group(0)) else meal       # "pizza last night": another day's dinner
        before = clause[last:m.start()]
        if _content(lx.EAT_LEAD.sub(" ", before)):
            out.append((before, meal))
        else:   # the marker leads its foods: they run to the next marker
            end = markers[i + 1].start() if i + 1 < len(markers) else len(clause)
            out.append((clause[m.end():end], meal))
            last = end
            continue
        last = m.end()
    if _content(lx.EAT_LEAD.sub(" ", clause[last:])):
        out.append((clause[last:], out[-1][1] if out and not markers else None))
    return out or [(clause, None)]


def _intake(clause: str, req: ParsedRequest, meal: str | None = None) -> bool:
    """Food mentions of an intake clause (``meal``: the meal they belong to when the caller knows it); ``True``
    when any was found."""
    found = False
    for span, span_meal in _meal_spans(clause):
        if span_meal == PAST:
            if _content(lx.EAT_LEAD.sub(" ", span)):
                _note_past(req, span.strip(' ,.'))
            continue
        span_meal = span_meal or meal or ("snack" if re.search(r"\bsnack(?:ed|ing) on\b", span, re.IGNORECASE) else None)
        # "a burger but only ate half of it": the part eaten scales the food before it
        part = lx.PART_EATEN.search(span)
        if part:
            span = span[:part.start()] + span[part.end():]
        first = len(req.intake)
        body = lx.EAT_LEAD.sub(" ", span)
        body = re.sub(r"^\s*(?:so|well|ok|okay|and|also|then|earlier|today|yesterday)\b[\s,]*", "", body.strip(),
                      flags=re.IGNORECASE)
        body = re.sub(r"\s*\bw/\s*", " with ", body, flags=re.IGNORECASE)
        # the British dishes named by their parts: "beans on toast" are baked beans, "fish and chips" fried fish
        # and fries
        body = re.sub(r"\bbeans on toast\b", "baked beans on toast", body, flags=re.IGNORECASE)
        # "peanut butter toast", "avocado toast": toast and what is spread on it
        body = re.sub(r"\b(peanut butter|pb|avocado|smashed avo|avo|jam|nutella|vegemite|marmite|butter|cream cheese)"
                      r"\s+toast\b", r"toast with \1", body, flags=re.IGNORECASE)
        body = re.sub(r"\bfish (?:and|&|n) chips\b", "fried fish and fries", body, flags=re.IGNORECASE)
        # "two eggs over easy" are fried eggs ("over" would split the list)
        body = re.sub(r"\beggs?\s+over\s+(?:easy|medium|hard|well)\b", "fried eggs", body, flags=re.IGNORECASE)
        # "turkey and swiss on rye" is a sandwich; "a pb&j on wheat" already says so
        body = lx.ON_BUN.sub(lambda m: "" if _after_sandwich(body, m.start()) else m.group(0), body)
        body = lx.ON_BREAD_KIND.sub(lambda m: "" if _after_sandwich(body, m.start()) else " sandwich", body)
        body = lx.DRINK_ADDITION.sub(_drink_additions, body)
        body = re.sub(r"(?<![\w&/])(" + "|".join(map(re.escape, lx.SHORTHAND)) + r")(?![\w&/])",
                      lambda m: lx.SHORTHAND[m.group(1).lower()], body, flags=re.IGNORECASE)
        body = re.sub(r"\b(?:\d+|six|twelve)[- ]?(?:inch|in\b|\")\s*|\bfoot[- ]?long\s+", "", body,
                      flags=re.IGNORECASE)         # "6 inch italian cold cut sub": the sub's length, not a count
        for piece in _split_list(body):
            if re.match(r"\s*the\s", piece, re.IGNORECASE) and not lx.WHERE_WHEN.sub("", " on " + piece).strip():
                continue                    # "cherry popsicle on the porch": the list split left the place alone
            piece = lx.WHERE_WHEN.sub("", piece)
            # a unit with no number is one of it: "handful of pretzels", "mug of tea", "slice of pizza"
            piece = lx.BARE_UNIT.sub("a ", piece)
            if lx.PAST_DAY.search(piece):       # "pizza last night and oatmeal this morning": only the oatmeal
                _note_past(req, piece.strip())
                continue
            piece = lx.POSSESSIVE.sub("", piece)          # "a bite of my friend's brownie", "my smoothie"
            if _words(piece) and set(_words(piece)) <= lx.CHAT_WORDS | lx.STOPWORDS:
                continue                    # "grilled cheese and tomato soup, classic"
            if _words(piece) and set(_words(piece)) <= lx.DIET_NOUNS | lx.STOPWORDS:
                continue                    # "not vegetarian", "used to be vegan": a statement, not a food
            prev = req.intake[-1] if found else None
            if prev is not None and _describes_previous(piece):
                continue                    # "hamburger for dinner, plain", "quesadilla, cheese only"
            hedge = HEDGED_AMOUNT.match(piece.strip())
            if prev is not None and hedge and prev.mention.quantity in (None, 1.0) and prev.mention.unit is None:
                # "mac and cheese, like a cup": the amount of the food before it
                try:
                    again = parse_meal(f"{hedge.group('amount')} {prev.mention.phrase}")
                except ValueError:
                    again = []
                if len(again) == 1:
                    req.intake[-1] = IntakeMention(again[0], prev.query, prev.meal)
                    continue
            # "like a handful of peanuts": the hedge before an amount
            piece = re.sub(r"^\s*(?:like|about|around|maybe|roughly|approximately|probably)\s+(?=(?:a|an|one|two|three|four|"
                           r"five|six|half|some|few|\d))", "", piece, flags=re.IGNORECASE)
            # "big bowl of pozole", "whole bowl of mussels": a sized container said without its article is one
            piece = SIZED_UNIT.sub("a ", re.sub(r"\bsingle[- ]serv(?:e|ing)\s+", "", piece, flags=re.IGNORECASE))
            try:
                mentions = parse_meal(piece)
            except ValueError:
                continue
            if prev is not None and len(mentions) == 1 and mentions[0].quantity is not None and \
                    {singular(w) for w in _words(mentions[0].phrase)} <= {singular(w) for w in _words(prev.mention.phrase)}:
                if prev.mention.quantity is None and re.search(r"\band\b", prev.mention.phrase):
                    prev.mention.quantity = mentions[0].quantity     # "biscuits and gravy, 2 biscuits"
                continue                    # "shrimp cocktail, like 8 shrimp": how much of the food before
            for m in mentions:
                if not [w for w in _words(m.phrase) if w not in lx.STOPWORDS]:
                    continue
                key = m.phrase.lower().strip()
                # "medium fries", "a large coffee": the size says how much, not which food
                bare = re.sub(rf"^(?:(?:{_SIZE_WORDS}|warm|hot|cold|chilled|fresh|plain|leftover|homemade)\s+)+", "", key)
                bare = re.sub(r"\s+(?:&|n)\s+", " and ", bare)        # "ham egg & cheese", "mac n cheese"
                query = lx.ALIASES.get(key, lx.ALIASES.get(bare, _alias_typo(bare) or m.phrase))
                if query:
                    req.intake.append(IntakeMention(m, query, span_meal))
                    found = True
        if part and len(req.intake) > first:
            _scale(req.intake[-1].mention, lx.PART_SHARES[part.group("share").lower()])
    return found


def _alias_typo(name: str) -> str | None:
    """The alias of an informal name typed with one typo ("nutela", "jelo"), for names of five letters or more."""
    if len(name) < 5:
        return None
    return next((v for k, v in lx.ALIASES.items() if len(k) >= 5 and one_typo(name, k)), None)


def _after_sandwich(text: str, at: int) -> bool:
    """Whether a sandwich word ("sub", "burger", "pb&j", ...) stands in the 40 characters before ``at``."""
    return bool(re.search(lx.SANDWICH_WORDS, text[max(0, at - 40):at], re.IGNORECASE))


def _scale(m: Mention, share: float) -> None:
    """The part of mention ``m`` that was eaten ("half of it"): its count and any mass as written."""
    m.quantity = (m.quantity or 1.0) * share
    if m.grams_as_written is not None:
        m.grams_as_written *= share


_SIZE_WORDS = "|".join(sorted(map(re.escape, SIZES), key=len, reverse=True))
SIZED_UNIT = re.compile(rf"^\s*(?:(?:a|an|one)\s+)?(?:{_SIZE_WORDS}|whole|full|heaping)\s+"
                        rf"(?=(?:{'|'.join(map(re.escape, COUNT_UNITS))})\s+of\b)", re.IGNORECASE)


def _drink_additions(m: re.Match) -> str:
    """"coffee with milk and sugar" -> "coffee with 2 tbsp milk and 1 tsp sugar" (:data:`lx.DRINK_ADDITION_AMOUNTS`)."""
    rest = lx.DRINK_ADDITION_ONE.sub(
        lambda a: f"{a.group('sep')}{lx.DRINK_ADDITION_AMOUNTS[a.group('what').lower()]} {a.group('what')}",
        m.group("rest"))
    return m.group("drink") + rest


# an amount on its own after a food, hedged or not ("like a cup", "maybe two slices", "about 200g")
HEDGED_AMOUNT = re.compile(r"^(?:like|about|around|roughly|maybe|approx(?:imately)?|probably|prob|almost|nearly)?\s*"
                           r"(?P<amount>(?:a|an|one|two|three|half a|\d+(?:\.\d+)?(?:/\d+)?)\s*"
                           r"(?:(?:full|big|large|small|whole|heaping|generous|huge)\s+)?(?:cups?|bowls?|slices?|heads?|"
                           r"wedges?|stalks?|sticks?|cans?|bags?|boxes|box|packets?|bars?|ears?|loaf|"
                           r"pieces?|plates?|servings?|handfuls?|glass(?:es)?|mugs?|tablespoons?|tbsp|teaspoons?|tsp|"
                           r"ounces?|oz|grams?|g|ml|pints?|scoops?|spoonfuls?|portions?)(?: or so| ish|ish)?)$",
                           re.IGNORECASE)


def _descriptors_only(words: list[str]) -> bool:
    """Words that only describe a food ("plain", "raw", "just")."""
    return all(w in DESCRIPTORS or w in ("only", "just") for w in words)


def _describes_previous(piece: str) -> bool:
    """A list piece that only describes the food before it: descriptor words, or "<food word> only"."""
    words = _words(piece)
    return bool(words) and (_descriptors_only(words) or (len(words) <= 3 and words[-1] == "only")
                            # "a cup of eggnog, the non-alcoholic kind", "2 brats, the spicy ones"
                            or (len(words) <= 4 and words[0] == "the" and words[-1] in ("kind", "one", "ones", "type",
                                                                                     "version", "style", "sort"))
                            or bool(re.fullmatch(r"(?:the\s+)?whole\s+(?:thing|lot|one|packet|pack|bag|box|jar|tub|"
                                                 r"bowl|plate|pot|can|bottle)", " ".join(words))))


def _split_list(text: str) -> list[str]:
    """Split a food list on commas and list words, keeping dish names ("mac and cheese") whole."""
    protected, keep = text, {}
    for i, m in enumerate(list(lx.DISH_WITH.finditer(text)) + list(lx.COMPOUND_DISHES.finditer(text)) +
                          list(lx.PASTA_WITH.finditer(text)) +
                          list(re.finditer(rf"(?<!grilled )\b\w+(?<!s) (?:and|&) (?!(?:a|an|the|some|my)\b)\w+ {lx.DISH_NOUNS}\b", text, re.IGNORECASE))):
        token = f"dish{i}x"
        keep[token] = m.group(0)
        protected = protected.replace(m.group(0), token, 1)
    pieces = [p for p in lx.LIST_SPLIT.split(protected) if p and p.strip()]
    out: list[str] = []
    for p in pieces:
        for token, dish in keep.items():
            p = p.replace(token, dish)
        if out and _descriptors_only(_words(p)):
            out[-1] = f"{out[-1]}, {p.strip()}"          # "hamburger, plain": a descriptor of the food before it
        else:
            out.append(p.strip())
    return out


def _content(text: str) -> str:
    return " ".join(w for w in _words(text) if w not in lx.STOPWORDS)


def parse_request(text: str) -> ParsedRequest:
    """Parse a request into clauses and what each says (see the module docstring)."""
    if not text or not text.strip():
        raise ValueError("Empty request: say what you ate and what to suggest, e.g. 'I had oatmeal, suggest a lunch'.")
    if len(text) > lx.MAX_REQUEST_CHARS:
        raise ValueError(f"Request too long ({len(text)} characters; at most {lx.MAX_REQUEST_CHARS}).")
    clean = text.replace("’", "'").replace("‘", "'").replace("“", '"').replace("”", '"').strip()
    clean = re.sub(r"[\U0001F000-\U0001FAFF\u2600-\u27BF\uFE0F\u200d]+", " ", clean)   # emoji say nothing to act on
    clean = lx.HESITATION.sub(" ", clean)                  # "um", "uh"
    addressed = lx.ADDRESS.sub(" ", clean).strip()       # "robot, suggest a dinner": who is asked, not a food
    clean = addressed or "hey"            # the robot addressed and nothing asked: a greeting
    clean = lx.LOG_COMMAND.sub("", clean)                 # "log: flat white + a croissant"
    clean = re.sub(r"\s+/\s+", "; ", clean)                # a diary's "b: yogurt / l: chili"
    clean = lx.DIARY_LABEL.sub(lambda m: f" {lx.DIARY_MEALS[m.group('k').lower()]}: ", clean).strip()
    clean = lx.TEA_MEAL.sub("for dinner", clean)
    for rx, spoken in lx.SPOKEN_AMOUNTS:
        clean = rx.sub(spoken, clean)
    clean = re.sub(r"[ \t]+", " ", clean)       # one space between words
    req = ParsedRequest(text=text, language=detect_language(clean), hour_now=_hour_said(clean))
    if req.hour_now is not None:           # the clock said is read, and is not a food or an ask
        clean = lx.CLOCK_NOW.sub(" ", clean, count=1).strip(" ,")
        req.notes.append(f"read the time as {int(req.hour_now):02d}:{round(req.hour_now % 1 * 60):02d}")
    pieces = _language_pieces(clean)
    if req.language != "en" and not any(lang == "en" and (_meal_words(t) or lx.ASK.search(t)) for lang, t in pieces):
        _foreign(clean, req)
        req.clauses.append(Clause(clean, "not_understood"))
        return req
    req.language = "en"           # English, or English with a phrase of another language ("dinner idea pls, ich habe ...")
    mixed = any(lang != "en" for lang, _ in pieces)
    clean = _respell(clean, req)
    # "I eat fish but no other meat" is one statement, though its "but no" would start a clause of its own
    clean = lx.DIET_RX["pescatarian"].sub("pescatarian", clean)
    pos = 0
    for clause in (piece for c in split_clauses(clean) for _, piece in _language_pieces(c)):
        if detect_language(clause) != "en":      # a sentence in another language inside an English request
            _foreign(clause, req)
            req.clauses.append(Clause(clause, "not_understood"))
            continue
        at = clean.find(clause, pos)
        pos = at + len(clause) if at >= 0 else pos
        question = at >= 0 and clean[pos:].lstrip(" )").startswith("?")
        req.clauses.append(Clause(clause, _classify(clause, req, question)))
    if mixed:      # the other language's allergies and conditions, read over the whole text as typed (no respelling)
        _foreign_facts(text.replace("’", "'"), req, keys=("allergies", "conditions", "diets"))
    if not req.meals and lx.STILL_HUNGRY.search(clean) and any(c.kind == "ask" for c in req.clauses):
        req.meals.append("snack")        # "… and I'm still hungry, something filling": a snack now
        req.notes.append("read 'still hungry' as a snack now")
    if all(c.kind in ("filler", "not_understood") for c in req.clauses) and not req.not_understood:
        req.not_understood.append(clean)      # nothing in it to act on: say so rather than guess a meal
    return req


_CUES = set(lx.CUE_WORDS)


def _respell(text: str, req: ParsedRequest) -> str:
    """Cue words typed with one typo read as written right ("alergic to shrimp" -> "allergic to shrimp"); each
    change is noted in ``req.notes`` so the answer can say how the request was read."""
    def fix(m: re.Match) -> str:
        word = m.group(0)
        low = word.lower()
        if len(low) < lx.RESPELL_MIN_CHARS or low in _CUES:
            return word
        right = next((c for c in lx.CUE_WORDS if one_typo(low, c)), None)
        if right is None:
            return word
        req.notes.append(f"read '{word}' as '{right}'")
        return right
    return re.sub(r"[A-Za-z]+", fix, text)


def _foreign(text: str, req: ParsedRequest) -> None:
    """A text in another language: its meal words, allergies, conditions, diets, emphasis, limits and the home
    flag are read from the small lexicon; the text itself is reported as not understood (foods included)."""
    lang = lx.LANGUAGE_NAMES.get(detect_language(text), "another language")
    for sentence in re.split(r"[.!¿¡;,]+", text):     # a meal word is asked for after an ask word or a "?",
        for k, meal in sorted(lx.FOREIGN_MEALS.items(), key=lambda kv: -len(kv[0])):   # or when it leads
            m = re.search(rf"(?<![\w-]){re.escape(k)}(?![\w-])", sentence, re.IGNORECASE)
            if m and not lx.FOREIGN_EAT.search(sentence[: m.start()]) and (
                    lx.FOREIGN_ASK.search(sentence) or not [w for w in _words(sentence[: m.start()])
                                                        if w.lower() not in lx.FOREIGN_ARTICLES]):
                _add(req.meals, [meal])
                break
    _foreign_intake(text, req)
    _foreign_facts(text, req)
    for m in lx.FOREIGN_LIMIT.finditer(text):
        what = lx.FOREIGN_NUTRIENT.get((m.group("what") or "").lower(), "")
        unit = m.group("u").lower()
        key, value = _limit(float(m.group("n").replace(",", ".")), "kcal" if unit[:3] in ("cal", "kal") else unit, what)
        if key:
            req.limits[key] = value
    req.not_understood.append(text)
    req.notes.append(f"part of the request seems to be in {lang}; only its meal words and stated constraints were read")


def _foreign_facts(text: str, req: ParsedRequest, keys: tuple[str, ...] | None = None) -> None:
    """Allergies, conditions, diets, emphasis and the home flag of :data:`runtime.lexicon.FOREIGN_FACTS` in ``text``
    (only the fields in ``keys`` when given)."""
    for pattern, key, value in lx.FOREIGN_FACTS:
        if keys is not None and key not in keys:
            continue
        if re.search(rf"\b(?:{pattern})\b", text, re.IGNORECASE):
            if key == "from_home":
                req.from_home = True
            else:
                _add(getattr(req, key), [value])


def _foreign_intake(text: str, req: ParsedRequest) -> None:
    """Foods of the small foreign lexicon named outside an ask ("Desayuné dos huevos y un café"), in English."""
    keys = sorted(lx.FOREIGN_FOODS, key=len, reverse=True)
    for clause in re.split(r"[.!?¿¡;,]+", text):
        if not clause.strip() or (lx.FOREIGN_ASK.search(clause) and not lx.FOREIGN_EAT.search(clause)):
            continue
        meal = next((m for k, m in lx.FOREIGN_MEALS.items() if re.search(rf"(?<![\w-]){re.escape(k)}(?![\w-])",
                                                                         clause, re.IGNORECASE)), None)
        taken = [m.span() for k in lx.FOREIGN_MEALS for m in re.finditer(rf"(?<![\w-]){re.escape(k)}(?![\w-])",
                                                                        clause, re.IGNORECASE)]   # "café da manhã"
        found = []
        for k in keys:
            for m in re.finditer(rf"(?<![\w'-]){re.escape(k)}(?![\w-])", clause, re.IGNORECASE):
                if any(a < m.end() and m.start() < b for a, b in taken):
                    continue
                taken.append((m.start(), m.end()))
                before = _words(clause[: m.start()])[-1:]
                if set(_words(clause[: m.start()])[-2:]) & lx.FOREIGN_NEG:
                    continue                     # "mag keinen Fisch": a dislike, not a food eaten
                qty = lx.FOREIGN_NUMBERS.get(before[0]) if before else None
                found.append((m.start(), lx.FOREIGN_FOODS[k], qty))
        for _, english, qty in sorted(found):
            mention = Mention(english, float(qty) if qty else None, None, "count" if qty else "none", text=clause)
            req.intake.append(IntakeMention(mention, lx.ALIASES.get(english, english) or english, meal))


def _classify(clause: str, req: ParsedRequest, question: bool = False) -> str:
    """Read one clause into ``req`` (``question``: the clause ends with a question mark); returns its kind."""
    if lx.FILLER.match(clause) and not lx.ASK.search(clause):
        return "filler"
    if lx.ACTIVITY.match(clause) and not lx.ASK.search(clause):
        req.notes.append(f"activity noted: '{clause.strip()}'")
        if lx.EXERCISE_DONE.search(clause):
            req.occasion = req.occasion or "post-workout"
        return "filler"       # "just finished a 10k run": what was done, not eaten
    if lx.META_QUESTION.match(clause):
        return "filler"       # "can you hear me", "what can you do": alone, the request is reported as not understood
    if lx.SOMEONE_ELSE_ATE.match(clause):
        return "filler"                         # "my sister got the rest": not the person's intake
    if lx.AGENT_DIRECTIVE.match(clause) and not lx.ASK.search(clause):
        req.from_home = req.from_home or bool(lx.FROM_HOME.search(clause))
        return "directive"
    if req.clauses and req.clauses[-1].kind == "intake" and re.match(r"(?:no|without|with|plain|extra)\b", clause,
                                                                       re.IGNORECASE) and not lx.ASK.search(clause):
        return "intake"               # "a hamburger for dinner, plain, no cheese": it describes the food
    if _statement(clause, req, question):
        _ask(clause, req, intake_clause=bool(lx.EAT_VERB.search(clause)))   # "low sodium, under 800 mg"
        # "we both ate gluten free pasta w pesto": the statement is an adjective of the food eaten after the verb
        eat, free = lx.EAT_VERB.search(clause), re.search(r"\b[\w-]+[- ]free\s+[a-z]", clause, re.IGNORECASE)
        if eat and free and eat.end() <= free.start() and _intake(clause[eat.start():], req):
            return "intake"
        return "statement"
    if lx.PAST_DAY.search(clause) and not lx.TODAY_WORDS.search(clause) and not lx.ASK.search(clause) \
            and lx.EAT_VERB.search(clause):
        _note_past(req, clause.strip())
        return "past"                           # "had chili yesterday and regret it"
    # "I didn't finish my sandwich, only had half" (one clause or two): the share of the unfinished food
    unfinished, share = lx.UNFINISHED.search(clause), None
    if unfinished:
        food, _, rest = re.split(r"(\s*(?:,|;|\bbut\b|\band\b)\s*)", unfinished.group("food") + ",", maxsplit=1)
        share = lx.SHARE_ONLY.match(rest.rstrip(","))
    elif req.clauses and req.clauses[-1].kind == "negation" and lx.SHARE_ONLY.match(clause):
        unfinished, share = lx.UNFINISHED.search(req.clauses[-1].text), lx.SHARE_ONLY.match(clause)
        food = unfinished.group("food") if unfinished else ""
    first = len(req.intake)
    if unfinished and share and _intake(food, req):
        for im in req.intake[first:]:
            _scale(im.mention, lx.PART_SHARES[share.group("share").lower()])
        return "intake"
    skipped = [meal for m in lx.NEGATED_MEAL.finditer(clause) for meal in _meal_words(m.group(0))]
    if skipped or lx.NOTHING_EATEN.search(clause) or lx.NOT_HUNGRY.search(clause) or lx.NEGATED_EAT.search(clause):
        ex = lx.EXCEPT.search(clause) or lx.THEN_ATE.search(clause)
        if ex and _intake(clause[ex.end():], req, meal=(skipped or _meal_words(clause) or [None])[0]):
            return "intake"                       # "nothing for breakfast except black coffee", "…, then soup"
        aside = re.search(r"\(([^)]+)\)", clause)     # "haven't had a bite since breakfast (2 pieces of toast)"
        if aside and _intake(aside.group(1), req, meal=(_meal_words(clause[: aside.start()]) or [None])[-1]):
            return "intake"
        req.skipped_meals += [m for m in skipped if m not in req.skipped_meals]
        rest = lx.NOT_HUNGRY.sub(" ", lx.NOTHING_EATEN.sub(" ", lx.NEGATED_MEAL.sub(" ", clause)))
        if _content(rest):                        # "skipped my snack, dinner ideas from the fridge?"
            _ask(rest, req, intake_clause=False)
        return "negation"
    # "dinner from what we've got": the home's "got" is not an eating verb
    home_free = lx.FROM_HOME.sub(" ", re.sub(r"\bwhat (?:we|i)(?:'ve| have)?\s*got\b", " ", clause, flags=re.IGNORECASE))
    intake_clause = bool(lx.EAT_VERB.search(home_free)) and not lx.ASK.search(clause)
    if _ask(clause, req, intake_clause, question or _continues_ask(clause, req)):
        return "ask"
    if req.clauses and req.clauses[-1].kind in ("negation", "statement") and lx.ONLY_LEAD.match(clause) and \
            _intake(lx.ONLY_LEAD.sub("", clause), req):
        return "intake"                         # "no snacks today! only water and a salad for lunch"
    lead = lx.TIME_LEAD.match(clause)
    if req.clauses and req.clauses[-1].kind in ("negation", "statement") and lead and \
            _intake(clause[lead.end():], req, meal=(_meal_words(clause) or [lx.TIME_MEALS.get(
                lead.group(0).strip(" ,:-").lower().split(" only")[0].split(" just")[0].strip())])[0]):
        return "intake"                         # "skipped dinner last night; this morning only a coffee"

    chat = set(_words(_content(clause))) - set(lx.MEAL_WORDS)
    if not _content(clause) or chat <= lx.CHAT_WORDS:
        _add(req.unspecified_meals, _meal_words(clause))      # "lunch was huge": eaten, food not said
        return "filler"
    # food with an amount or a meal and no verb, after what the person said about themselves ("I'm vegetarian
    # except for fish. 150g seared ahi tuna and brown rice for dinner")
    listed = req.clauses and req.clauses[-1].kind == "statement" and not lx.ASK.search(clause) and (
        lx.MEAL_MARKER.search(clause) or re.match(r"\s*(?:\d|an?\b|one\b|two\b|half\b)", clause, re.IGNORECASE))
    if intake_clause or not req.clauses or listed:
        if _intake(re.sub(r"\(([^)]*)\)", lambda m: " " if set(_words(m.group(1))) <= lx.CHAT_WORDS else m.group(0),
                          clause), req):
            return "intake"
    req.not_understood.append(clause)
    return "not_understood"
