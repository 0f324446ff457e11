"""Stage 1 for a person's own words: the vocabulary-based terms that order the candidates of a mention.

A person names a food plainly ("hash browns", "cottage cheese", "steamed asparagus"); the knowledge base names
the same food with its variants ("Potato, hash brown, from school lunch", "Cheese, cottage, with gelatin
dessert", "Asparagus, raw"). The text encoder ranks such variants close together, so Stage 1 orders them by
what the person did and did not say:

- **spelling**: a word the knowledge base never uses, one letter from a word it does ("aple", "sandwhich",
  "brocoli", "yoghurt"), is read as that word (:meth:`FoodVocabulary.correct`);
- **reach**: the foods whose names contain every content word of the mention join the candidates, so the plain
  form is ranked even where the encoder's top-k missed it (:meth:`FoodVocabulary.containing`);
- **additions**: a name that adds a food the person did not say ("Pad Thai with chicken" for "pad thai",
  "Yogurt, Greek, with oats", "Beans and brown rice" for "brown rice") is a different food
  (:func:`unasked_additions`);
- **the name's own head**: a compound name whose head noun the person did not say ("Meatloaf sandwich" for
  "meatloaf", "Ramen bowl" for "instant ramen", "Asian stir fry vegetables" for "chicken stir fry") is a
  different food (:func:`name_head_missing`);
- **specificity**: of two names for the same food, the one that adds fewer unsaid words is the one meant;
  FNDDS's "NS as to …" and "NFS" segments say nothing and add nothing (:func:`extra_words`).
"""
from __future__ import annotations

import re
from collections import Counter

from runtime.meal_parser import SIZES, one_typo, singular

_WORD = re.compile(r"[a-zà-ÿ]+(?:-[a-zà-ÿ]+)?|\d+(?:\.\d+)?%")   # words, and fat shares ("2% milk")
# words that neither name a food nor change which food it is: they are not checked for additions and do not
# count as unsaid words
PLAIN_WORDS = {
    "of", "with", "and", "the", "a", "an", "in", "on", "from", "or", "to", "as", "for", "by", "at", "made", "style",
    "type", "fresh", "plain", "regular", "homemade", "home", "raw", "whole", "cooked", "all", "commercial",
    "varieties", "includes", "include", "including", "prepared", "ready-to-eat", "ready-to-serve", "nfs", "ns",
    "not", "no", "added", "eaten", "form", "further", "specified", "unspecified", "without", "salt", "skin",
    "edible", "portion", "only", "meat", "lean", "fat", "trimmed", "choice", "select", "grade", "fl", "oz",
    "commercially", "other", "flavor", "flavors", "flavored", "original", "mature", "ripe", "unsalted", "natural",
    "enriched", "unenriched", "solids", "liquids", "drained", "boiled", "inch", "piece", "pieces", "size",
    "ounce", "purchased", "bakery", "recipe", "item", "items",
}
# words that say how a food was cooked or kept: a mention's state is checked by Stage 1's state terms, not by
# containment ("steamed asparagus" reaches "Asparagus, NS as to form, cooked")
STATE_WORDS = {"cooked", "boiled", "fried", "baked", "roasted", "grilled", "steamed", "stewed", "sauteed", "sautéed",
               "broiled", "braised", "poached", "toasted", "scrambled", "raw", "fresh", "frozen", "canned", "warm",
               "chilled", "leftover", "leftovers", "homemade", "microwaved", "heated",
               "reheated", "pan-fried", "deep-fried", "air-fried", "mashed", "chopped", "sliced", "diced", "shredded"}
_SIZE_WORDS = {w for s in SIZES for w in s.split()}
_STOP = {"of", "with", "and", "the", "a", "an", "in", "on", "from", "my", "some", "for", "to", "or", "made", "style",
         "type", "plain", "regular", "own", "recipe", "just", "bit", "little", "lot", "lots", "side"}
# "with …" segments that say how a food was made, not what else is in it
_PREP_WITH = re.compile(r"\b(?:made|prepared|cooked|packed|fortified|fried|sauteed|baked|roasted|canned|frozen|"
                        r"sweetened|seasoned|thickened|enriched)\s+with\b|\bwith (?:or without|salt|added|skin|bone|"
                        r"peel|seeds|pulp|no |without|oil|butter|margarine|water|cooking spray|fat)\b")
_ADDITION = re.compile(r"(?:^|\s)(?:with|and|&)\s+(?P<what>[^,()]+)")
# what a person calls a kind of sandwich ("a footlong turkey sub" is a "Turkey submarine sandwich")
HEAD_SYNONYMS = {"sandwich": {"sub", "hoagie", "hero", "melt", "panini", "club", "blt", "sandwhich", "sammie",
                              "sarnie", "butty"}}
# compound family names: the food is the part before these ("Pad Thai with chicken" -> "Pad Thai")
_FAMILY_CUT = re.compile(r"\s+(?:with|on|in|or|and|from|&)\s+|\s*[(/]")
_NS_SEGMENT = re.compile(r"^\s*(?:ns as to|nfs\b|not further specified|not specified|includes|excluding)")


def content_words(text: str) -> list[str]:
    """The singular content words of a phrase or a name (stop words dropped)."""
    return [singular(w) for w in _WORD.findall(text.lower()) if w not in _STOP]


def _said(word: str, said: set[str]) -> bool:
    """Whether ``word`` (singular) is among the mention's words, as a prefix either way ("toast" / "toasted",
    "meat" / "meatloaf") or one letter off."""
    return any(word.startswith(s) or s.startswith(word) or (len(word) > 4 and one_typo(word, s, swaps=False))
               for s in said if len(s) > 2 or any(c.isdigit() for c in s))


def unasked_additions(phrase: str, name: str) -> float:
    """How many "with X" / "and X" / "on X" parts of ``name`` add a food the mention does not name ("Yogurt,
    Greek, with oats" for "greek yogurt", "Nutella sandwich on wheat bread" for "nutella"); the parts that say how
    a food was made ("made with oil", "with salt") are not additions."""
    said = set(content_words(phrase))
    n = 0
    for seg in name.lower().split(","):
        if _PREP_WITH.search(seg):
            continue
        for m in _ADDITION.finditer(seg):
            words = [w for w in content_words(m.group("what")) if w not in PLAIN_WORDS]
            if words and not any(_said(w, said) for w in words):
                n += 1
    return float(n)


def name_head_missing(phrase: str, name: str) -> float:
    """1 when ``name``'s family is a compound ("Meatloaf sandwich", "Ramen bowl with chicken") that holds some of
    the mention's words but not its own head noun, its last word before any "with"/"on"/"or". A family with none
    of the mention's words is the name's category ("Soft drink, ginger ale"), and one that opens with a mention
    of two or more words names that dish by its short name ("grilled cheese" for "Grilled cheese sandwich")."""
    family = _FAMILY_CUT.split(name.split(",")[0].lower())[0]
    words = [w for w in content_words(family) if w not in PLAIN_WORDS]
    if len(words) < 2:
        return 0.0
    said_list = content_words(phrase)
    said = set(said_list)
    if not any(_said(w, said) for w in words):
        return 0.0
    if len(said_list) >= 2 and content_words(family)[:len(said_list)] == said_list:
        return 0.0
    return 0.0 if _said(words[-1], said) or said & HEAD_SYNONYMS.get(words[-1], set()) else 1.0


def extra_words(phrase: str, name: str) -> float:
    """How many content words ``name`` adds that the mention does not say (FNDDS's unspecified segments, "NS as
    to form", "NFS", and plain words such as "raw" or "cooked" add none)."""
    said = set(content_words(phrase))
    segs = name.lower().split(",")
    # a first segment that holds none of the mention's words is the name's category ("Soft drink, ginger ale",
    # "Potato, hash brown"), not an unsaid word
    if len(segs) > 1 and not any(_said(w, said) for w in content_words(segs[0])):
        segs = segs[1:]
    n = 0
    for seg in segs:
        if _NS_SEGMENT.match(seg):
            continue
        n += sum(1 for w in content_words(seg) if w not in PLAIN_WORDS and not _said(w, said))
    return float(n)


class FoodVocabulary:
    """The words of the knowledge base's food names: spelling correction and word-containment lookup."""

    def __init__(self, names: list[str], rows: list[int], keep: set[str] = frozenset()) -> None:
        self.keep = keep          # words never corrected (the parser's own English words)
        self.freq: Counter[str] = Counter()
        self.postings: dict[str, set[int]] = {}
        self.bigrams: Counter[str] = Counter()
        for r in rows:
            name = names[r].lower()
            # what a name says its food lacks is not in it ("Chicken, canned, no broth")
            said = re.sub(r"\b(?:no|without|not|excluding|except)\s+[^,]*", " ", name)
            words = {singular(w) for w in _WORD.findall(said)}
            self.freq.update(words)
            for w in words:
                self.postings.setdefault(w, set()).add(r)
            ws = [singular(w) for w in _WORD.findall(name)]
            self.bigrams.update(f"{a} {b}" for a, b in zip(ws, ws[1:]))
        self._by_len: dict[int, list[str]] = {}
        for w in self.freq:
            self._by_len.setdefault(len(w), []).append(w)

    def known(self, word: str) -> bool:
        return singular(word) in self.freq

    def split_compound(self, word: str) -> str:
        """``word`` as two words where the knowledge base writes it so more often ("meatloaf" -> "meat loaf",
        "hotdog" -> "hot dog"); else ``word``."""
        w = word.lower()
        if len(w) < 6 or not w.isalpha():
            return word
        best = max(((self.bigrams[f"{w[:i]} {singular(w[i:])}"], i) for i in range(3, len(w) - 2)), default=(0, 0))
        return f"{w[:best[1]]} {w[best[1]:]}" if best[0] > self.freq[singular(w)] else word

    def correct_word(self, word: str) -> str:
        """``word`` itself when the knowledge base uses it (or it is short), else the most frequent name word one
        letter from it, or two neighbouring letters swapped ("aple" -> "apple", "pickel" -> "pickle")."""
        w = word.lower()
        if len(w) < 4 or not w.isalpha() or self.known(w) or w in self.keep:
            return word
        # a typo seldom changes a word's first letter ("train" is not "grain", "like" not "pike")
        near = [v for x in {w, singular(w)} for n in (len(x) - 1, len(x), len(x) + 1) for v in self._by_len.get(n, ())
                if v[0] == x[0] and one_typo(x, v, swaps=True)]
        if not near:
            return word
        return max(near, key=lambda v: (self.freq[v], v))

    def correct(self, phrase: str) -> str:
        """``phrase`` with each misspelt word read as the knowledge-base word it is one letter from. The mention's
        head (its last word) is always corrected; another word only where the corrected phrase still names a
        food of the knowledge base, so "like half" does not become "pike half"."""
        words = _WORD.findall(phrase.lower())
        if not words:
            return phrase
        fixed = phrase.lower()
        for i, w in enumerate(words):
            c = self.correct_word(w)
            c = self.split_compound(c) if c == w else c
            if c == w:
                continue
            trial = re.sub(rf"\b{re.escape(w)}\b", c, fixed, count=1)
            if i == len(words) - 1 or self.containing(trial):
                fixed = trial
        return phrase if fixed == phrase.lower() else fixed

    def containing(self, phrase: str, partial: bool = False) -> set[int]:
        """Rows whose names contain every content word of ``phrase`` (singular; size words left out; state words
        too where no name has them all, so "steamed asparagus" reaches every asparagus); empty when the phrase has
        none. With ``partial``, where no name has them all, the rows that have all but one word besides the
        head, for a mention of three words or more ("beer-battered fish" reaches "fish, hand battered")."""
        words = []
        for w in content_words(phrase):
            if w in _SIZE_WORDS or w.endswith("-free"):      # "nut-free" says what the food lacks
                continue
            # a hyphenated word the names never use is read as its parts ("beer-battered")
            words += [singular(x) for x in w.split("-") if len(x) > 2] if "-" in w and w not in self.freq else [w]
        if not words:
            return set()
        for ws in (words, [w for w in words if w not in STATE_WORDS]):
            if ws:
                out = self._all_of(ws)
                if out:
                    return out
        if not partial or len(words) < 3:
            return set()
        out: set[int] = set()
        for i in range(len(words) - 1):
            out |= self._all_of(words[:i] + words[i + 1:])
        return out

    def _all_of(self, words: list[str]) -> set[int]:
        return set.intersection(*sorted((self.postings.get(w, set()) for w in words), key=len))

    def names_all(self, phrase: str, name: str) -> bool:
        """Whether ``name`` contains every content word of ``phrase`` (none of them one of ``keep``, the
        parser's own English words): a mention so named is a food, whatever its score."""
        words = [w for w in content_words(phrase) if w not in _SIZE_WORDS]
        if not words or any(w in self.keep for w in words):
            return False
        have = {singular(w) for w in _WORD.findall(name.lower())}
        # the head must open a part of the name, where USDA names a food ("Bread, chapati or roti"), not sit
        # inside a description ("all flavors except macadamia", "kernels on cob", "Double Stack")
        opens = {singular(w) for seg in re.split(r",|\bor\b|\band\b|\(", name.lower())
                 for w in _WORD.findall(seg)[:1]}
        return all(w in have for w in words) and words[-1] in opens
