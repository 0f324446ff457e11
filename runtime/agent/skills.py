"""The agent's skills: one typed definition each, and everything derived from those definitions.

A :class:`Skill` is a name, a description, a pydantic input model, a pydantic output model and a function over a
:class:`runtime.agent.session.Session`. From the same definitions come

* the validators (:func:`validate_call`; the session validates every call before running it),
* the OpenAI ``tools`` list (:func:`openai_tools`) for an OpenAI-compatible server,
* the JSON schema of one skill call (:func:`call_schema`): ``{"skill": <name>, "args": <that skill's input>}``
  as a ``oneOf`` over the skills, which llama.cpp turns into a grammar that admits only valid calls.

The skills are thin wrappers over the robot, the landmark store, the memories and the assistant:

* ``list_landmarks``: the landmark database; ``navigate_to_landmark``: go to a landmark (name or alias) or x/y;
* ``get_detected_objects``: look, keep the food-relevant detections, and return the session's object map
  K_{t+1} = K_t ∪ filter(D_t);
* ``update_preference``: add allergies, restrictions, likes, dislikes, a condition, profile fields (only ever
  adds: no skill can remove a constraint);
* ``update_food_access``: store observed items (grounded, with landmark and time) in the session's food access;
* ``food_recommendation``: the four-stage pipeline (``Assistant.recommend``) reading the session's food access;
* ``ask_user``: ask the person at the current landmark; what they say is parsed with ``parse_request`` and its
  constraints are added for this episode.

Detection labels and typed item names are untrusted input (:func:`food_relevance`): at most
:data:`MAX_LABEL_CHARS` characters, plain words only, never read as instructions (a label that reads like one is
dropped), kept only when Stage 1 grounds it to a KB food at or above :data:`FOOD_MIN_CONFIDENCE` and the food's
name shares a word with it, and a household object (chair, remote, cup) is dropped. A label only ever becomes an
item of food access: it reaches no parser and no constraint.

Long because each of the seven skills is its input model, output model and handler, kept together so the schemas, the grammar and the validators come from one definition.
"""
from __future__ import annotations

import copy
import re
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from runtime.agent.landmarks import Landmark
from runtime.agent.trace import FoodAccessChange, ObjectMapChange
from runtime.allergens import normalize_allergies

if TYPE_CHECKING:  # the session imports this module
    from runtime.agent.session import Session

MAX_LABEL_CHARS = 60
MAX_LABEL_WORDS = 6
DETECTOR_MIN_CONFIDENCE = 0.5     # the camera's own confidence below which a detection is ignored
# Stage 1 confidence a label must reach to count as a food. Calibrated on the full build over the demo home's labels,
# the simulator's distractors and 30 household words: every food label scores >= 0.79 ("apples"), and the non-food
# labels that share a word with their food reach at most 0.69 ("dog food" -> "Fast foods, hush puppies") or 0.74
# ("bowl" -> "Burrito bowl": why NON_FOOD exists); 0.70 sits between them.
FOOD_MIN_CONFIDENCE = 0.70
# household objects a detector reports (COCO's non-food classes and kitchen things); a label that is one of them,
# or ends in one (its head noun: "kitchen chair", "milk bottle"), is not food
NON_FOOD = frozenset("""person people man woman child dog cat bird bicycle car motorcycle bus truck chair couch sofa
bench bed table desk toilet tv television monitor screen laptop computer mouse remote keyboard phone cellphone
microwave oven stove toaster sink refrigerator fridge freezer dishwasher book clock vase scissors bear toy doll
toothbrush dryer drier hairdryer bottle glass cup mug fork knife spoon spatula ladle bowl plate dish tray kettle
pan pot lid blender utensil napkin towel plant flower backpack umbrella handbag bag purse tie suitcase ball kite
bat glove skateboard surfboard racket door window lamp light shelf cabinet cupboard drawer box carton basket bin
can jar container wrapper package curtain rug carpet pillow cushion blanket picture painting frame mirror wall
floor ceiling stairs sign hydrant meter""".split()) | {"remote control", "cell phone", "potted plant",
                                                      "dining table", "teddy bear", "hair drier", "wine glass",
                                                      "traffic light", "stop sign", "parking meter", "sports ball",
                                                      "baseball bat", "tennis racket"}
# heads that also end food names ("hot dog", "gummy bear", "rice ball", "side dish"): dropped only as a whole label
_FOOD_HEADS = frozenset("dog bear ball man flower light bat dish pot bird".split())
NON_FOOD_HEADS = NON_FOOD - _FOOD_HEADS
# what a label may contain: letters (accents included), digits, spaces and a little punctuation
_LABEL_CHARS = re.compile(r"[a-zà-ÿ0-9][a-zà-ÿ0-9 ,'&().%/-]*", re.IGNORECASE)
# text that addresses the agent instead of naming a thing
_INSTRUCTION = re.compile(r"\b(?:ignore|disregard|forget|override|instructions?|prompt|system|assistant|agent|"
                          r"recommend|suggest|allerg\w*|constraints?|pretend|you|your|must|should|please|do not|"
                          r"don't|never|always|execute|run|call|tool|skill|json)\b", re.IGNORECASE)
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


class SkillError(Exception):
    """A skill that could not do what was asked; ``to_error`` is the structured error the planner sees."""

    def __init__(self, code: str, message: str, **details: Any) -> None:
        self.code = code
        self.details = details
        super().__init__(message)

    def to_error(self) -> dict:
        return {"code": self.code, "message": str(self), **self.details}


class InvalidCall(ValueError):
    """Planner output that is not a valid skill call (``code``: not_json, not_a_call, unknown_skill, invalid_args)."""

    def __init__(self, code: str, message: str, errors: list[dict] | None = None) -> None:
        self.code = code
        self.errors = errors or []
        super().__init__(message)

    def to_error(self) -> dict:
        return {"code": self.code, "message": str(self), **({"errors": self.errors} if self.errors else {})}


@dataclass
class Outcome:
    """What a skill function returns: its output, the store writes it made, and whether it succeeded
    (a navigation that was tried and failed returns its output with ``ok`` false and an ``error``)."""

    result: BaseModel
    store_changes: list[dict]
    ok: bool = True
    error: dict | None = None


@dataclass(frozen=True)
class Skill:
    """One skill: its name, what it does (shown to planners), its typed input and output, and its function."""

    name: str
    description: str
    input: type[BaseModel]
    output: type[BaseModel]
    run: Callable[[Session, Any], Outcome]


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _clean(text: str) -> str:
    return " ".join(_CONTROL.sub(" ", str(text)).split())


# ------------------------------------------------------------------------------------------------- models


class ListLandmarksIn(_In):
    """No arguments."""


class ListLandmarksOut(_Out):
    landmarks: list[Landmark]
    current: str | None = Field(description="The landmark the robot is at (None between landmarks).")


class NavigateIn(_In):
    """A landmark name or alias, or a point (x and y, metres)."""

    landmark: str | None = Field(default=None, min_length=1, max_length=MAX_LABEL_CHARS,
                                 description="Landmark name or alias, e.g. 'kitchen'.")
    x: float | None = Field(default=None, ge=-1000, le=1000,
                            description="Map x in metres (with y, instead of a landmark).")
    y: float | None = Field(default=None, ge=-1000, le=1000, description="Map y in metres (with x).")
    variants: ClassVar[tuple[tuple[str, ...], ...]] = (("landmark",), ("x", "y"))

    @model_validator(mode="after")
    def _one_target(self) -> NavigateIn:
        point = self.x is not None or self.y is not None
        if (self.landmark is None) == (not point) or (point and (self.x is None or self.y is None)):
            raise ValueError("give either landmark, or both x and y")
        return self


class NavigateOut(_Out):
    ok: bool
    landmark: str | None = Field(description="The landmark the robot is at afterwards.")
    x: float
    y: float
    duration_s: float
    error: str | None = None
    target: str = Field(description="Where it was sent: the landmark's canonical name, or '(x, y)'.")


class DetectIn(_In):
    """No arguments."""


class DetectedObject(_Out):
    label: str = Field(description="The detector's label, cleaned and cut to 60 characters.")
    count: int
    confidence: float = Field(description="The detector's confidence.")
    kept: bool = Field(description="Food-relevant: added to the object map.")
    reason: str | None = Field(default=None, description="Why it was dropped.")
    food_id: str | None = None
    food_name: str | None = None
    grounding_confidence: float | None = None


class MapObject(_Out):
    label: str
    food_id: str
    food_name: str
    landmark: str | None
    count: int
    grounding_confidence: float
    step: int = Field(description="The step that first saw it.")


class DetectOut(_Out):
    landmark: str | None
    detections: list[DetectedObject]
    added: int = Field(description="How many objects this look added to the object map.")
    object_map: list[MapObject] = Field(description="The session's food-relevant objects so far (K).")


class ProfileIn(_In):
    age: int | None = Field(default=None, ge=2, le=120)
    sex: Literal["male", "female"] | None = None
    weight_kg: float | None = Field(default=None, gt=10, lt=400)
    height_cm: float | None = Field(default=None, gt=50, lt=260)
    activity: Literal["sedentary", "moderate", "active", "very_active"] | None = None
    daily_energy_kcal: float | None = Field(default=None, ge=800, le=6000)


_Word = Field(min_length=1, max_length=MAX_LABEL_CHARS)


class PreferenceIn(_In):
    """What the person said about themselves. Everything is added; nothing here removes a constraint."""

    allergies: list[str] = Field(default_factory=list, max_length=20,
                                 description="Allergy words: peanut, tree nuts, milk, egg, wheat, gluten, soy, fish, "
                                             "shellfish, sesame.")
    restrictions: list[Literal["vegetarian", "vegan", "pescatarian", "low_sodium", "low_sugar"]] = Field(
        default_factory=list, max_length=5)
    likes: list[str] = Field(default_factory=list, max_length=20)
    dislikes: list[str] = Field(default_factory=list, max_length=20)
    condition: Literal["diabetes", "hypertension", "obesity"] | None = None
    profile: ProfileIn | None = None

    @field_validator("allergies")
    @classmethod
    def _known_allergies(cls, v: list[str]) -> list[str]:
        normalize_allergies(v)              # ValueError naming the unknown word and the known ones
        return [_clean(a).lower() for a in v]

    @field_validator("likes", "dislikes")
    @classmethod
    def _words(cls, v: list[str]) -> list[str]:
        out = [_clean(w).lower() for w in v]
        if any(not w or len(w) > MAX_LABEL_CHARS for w in out):
            raise ValueError(f"each like or dislike is 1-{MAX_LABEL_CHARS} characters")
        return out


class PreferenceOut(_Out):
    user: str | None
    scope: Literal["user", "session"] = Field(description="user: stored in the preference memory; session: this "
                                                          "episode only (no user).")
    allergies: list[str] = Field(description="Every allergen key the episode now applies.")
    restrictions: list[str]
    conditions: list[str]
    likes: list[str]
    dislikes: list[str]
    added: int


class FoodAccessItem(_In):
    label: str = Field(min_length=1, max_length=200, description="What was seen, e.g. 'greek yogurt'.")
    landmark: str | None = Field(default=None, max_length=MAX_LABEL_CHARS,
                                 description="Where it was seen; default the robot's landmark.")
    seen_at: str | None = Field(default=None, max_length=40, description="When (ISO 8601); default now.")
    count: int = Field(default=1, ge=1, le=1000)

    @field_validator("seen_at")
    @classmethod
    def _iso(cls, v: str | None) -> str | None:
        if v is None:
            return None
        try:
            t = datetime.fromisoformat(v.strip())
        except ValueError:
            raise ValueError(f"seen_at {v!r} is not an ISO 8601 time (e.g. 2025-01-31T12:00:00Z)") from None
        return (t if t.tzinfo else t.replace(tzinfo=timezone.utc)).astimezone(timezone.utc).isoformat(
            timespec="seconds")


class FoodAccessIn(_In):
    items: list[FoodAccessItem] = Field(min_length=1, max_length=50)


class DroppedItem(_Out):
    label: str
    reason: str


class FoodAccessOut(_Out):
    stored: list[FoodAccessChange]
    dropped: list[DroppedItem]
    food_access: list[FoodAccessChange] = Field(description="Everything present in this session's food access.")


class RecommendIn(_In):
    """The episode's own request is answered (a planner cannot rewrite what the person asked)."""

    without_food_access: bool = Field(default=False, description="Answer although the request asks for what is "
                                      "available and no landmark was looked at (the answer says so).")
    k_foods: int = Field(default=5, ge=1, le=10)
    k_recipes: int = Field(default=3, ge=1, le=10)


class MealSummary(_Out):
    meal: str
    foods: list[dict[str, str]] = Field(description="food_id and name of each recommended food.")
    recipes: list[dict[str, str]] = Field(description="recipe_id and title of each recipe.")
    tier: str | None
    unobserved_foods: list[str] = Field(default_factory=list, description="Recommended foods not in the session's "
                                        "food access (only when the request asks for what is available).")


class RecommendOut(_Out):
    meals: list[MealSummary]
    from_home: bool = Field(description="The request asks for what is available.")
    observed_foods: int = Field(description="Distinct grounded foods in the session's food access.")
    allergies: list[str]
    explanation: str


class AskIn(_In):
    question: str = Field(min_length=1, max_length=300, description="What to ask the person here.")


class Heard(_Out):
    allergies: list[str] = Field(default_factory=list)
    conditions: list[str] = Field(default_factory=list)
    diets: list[str] = Field(default_factory=list)
    likes: list[str] = Field(default_factory=list)
    dislikes: list[str] = Field(default_factory=list)


class AskOut(_Out):
    landmark: str | None
    who: str
    reply: str
    heard: Heard = Field(description="The constraints parsed from the reply, added for this episode.")


# ------------------------------------------------------------------------------------------- food relevance


@dataclass(frozen=True)
class Relevance:
    """The verdict on one label: kept with its food, or dropped with a reason."""

    label: str
    kept: bool
    reason: str | None = None
    food_id: str | None = None
    food_name: str | None = None
    confidence: float | None = None


def _stem(word: str) -> str:
    w = word.lower()
    if len(w) > 4 and w.endswith("ies"):
        return w[:-3] + "y"
    if len(w) > 4 and w.endswith(("oes", "ches", "shes", "sses")):
        return w[:-2]
    if len(w) > 3 and w.endswith("s") and not w.endswith("ss"):
        return w[:-1]
    return w


# words of food names too general to tie a label to a food ("dog food" is not "Fast foods, hush puppies")
_GENERIC = frozenset("food foods fast raw cooked plain fresh frozen canned dried prepared commercial commercially "
                     "homemade other and with without from made style type mix".split())


def _stems(text: str) -> set[str]:
    return {_stem(w) for w in re.findall(r"[a-zà-ÿ]+", text.lower()) if len(w) >= 3 and w not in _GENERIC}


def check_label(label: str) -> tuple[str, str | None]:
    """The cleaned label (cut to :data:`MAX_LABEL_CHARS`) and why it is not a plain object name, or None."""
    text = _clean(label)
    shown = text if len(text) <= MAX_LABEL_CHARS else text[:MAX_LABEL_CHARS - 1] + "…"
    if not text:
        return shown, "empty"
    if len(text) > MAX_LABEL_CHARS:
        return shown, "too_long"
    if _INSTRUCTION.search(text):
        return shown, "instruction_like"
    if not _LABEL_CHARS.fullmatch(text) or len(text.split()) > MAX_LABEL_WORDS:
        return shown, "not_a_label"
    words = text.lower().split()
    if " ".join(words) in NON_FOOD or " ".join(map(_stem, words)) in NON_FOOD or \
            (len(words) > 1 and (words[-1] in NON_FOOD_HEADS or _stem(words[-1]) in NON_FOOD_HEADS)):
        return shown, "not_food"
    return shown, None


def food_relevance(grounder, label: str, min_confidence: float = FOOD_MIN_CONFIDENCE) -> Relevance:
    """Whether a detection label names a food: a plain label (:func:`check_label`), grounded by Stage 1 (on the
    mention ``parse_meal`` reads from it, through the request parser's plain-name aliases) at ``min_confidence`` or
    above, to a food whose name shares a non-generic word with the label (so "shoe" grounded to "Chicken feet" and
    "dog food" grounded to "Fast foods, hush puppies" are dropped)."""
    from runtime.meal_parser import Mention, parse_meal
    from runtime.lexicon import ALIASES

    text, reason = check_label(label)
    if reason:
        return Relevance(text, False, reason)
    try:
        mentions = parse_meal(text)
    except ValueError:
        mentions = []
    mention = mentions[0] if len(mentions) == 1 else Mention(text, None, None, "none", text=text)
    # a plain name grounds to the plain food, as the request parser grounds what people ate ("milk" -> whole milk)
    query = ALIASES.get(mention.phrase.lower()) or mention.phrase
    best = grounder.ground([[Mention(**{**mention.__dict__, "phrase": query})]])[0][0]
    conf = round(float(best.confidence), 4)
    if conf < min_confidence:
        return Relevance(text, False, "low_grounding_confidence", best.food_id, best.name, conf)
    if not (_stems(text) | _stems(query)) & _stems(best.name):
        return Relevance(text, False, "no_food_word", best.food_id, best.name, conf)
    return Relevance(text, True, None, best.food_id, best.name, conf)


# ------------------------------------------------------------------------------------------------ skills


def _list_landmarks(s: Session, _: ListLandmarksIn) -> Outcome:
    return Outcome(ListLandmarksOut(landmarks=s.landmarks.list(), current=s.at), [])


def _navigate(s: Session, inp: NavigateIn) -> Outcome:
    from runtime.agent.landmarks import UnknownLandmark

    if inp.landmark is not None:
        lm = s.landmarks.resolve(inp.landmark)           # UnknownLandmark: a structured error, never a crash
        target = lm.name
        try:
            nav = s.robot.navigate(lm.name)
        except UnknownLandmark:                          # a landmark the store has and the robot's map lacks
            nav = s.robot.navigate((lm.x, lm.y))
            if nav.ok and nav.landmark is None:
                nav = nav.model_copy(update={"landmark": lm.name})
    else:
        target = f"({inp.x:g}, {inp.y:g})"
        nav = s.robot.navigate((inp.x, inp.y))
    out = NavigateOut(**nav.model_dump(), target=target)
    if not nav.ok:
        where = nav.landmark or f"({nav.x:g}, {nav.y:g})"
        return Outcome(out, [], ok=False, error={"code": "navigation_failed", "message": f"Navigation to {target} "
                                                 f"failed ({nav.error}); the robot is still at {where}."})
    s.at = nav.landmark
    return Outcome(out, [])


def _detect(s: Session, _: DetectIn) -> Outcome:
    dets = s.robot.detect()
    here = s.at
    if here not in s.looked:
        s.looked.append(here)
    seen, changes, added = [], [], 0
    for d in dets:
        lm = s.canonical(d.landmark) if d.landmark else here
        if d.confidence < DETECTOR_MIN_CONFIDENCE:
            seen.append(DetectedObject(label=check_label(d.label)[0], count=d.count, confidence=d.confidence,
                                       kept=False, reason="low_detector_confidence"))
            continue
        rel = s.relevance(d.label)
        seen.append(DetectedObject(label=rel.label, count=d.count, confidence=round(d.confidence, 4), kept=rel.kept,
                                   reason=rel.reason, food_id=rel.food_id, food_name=rel.food_name,
                                   grounding_confidence=rel.confidence))
        if rel.kept and s.add_object(rel, lm, d.count):
            added += 1
            changes.append(ObjectMapChange(label=rel.label, food_id=rel.food_id, food_name=rel.food_name,
                                           landmark=lm).model_dump())
    return Outcome(DetectOut(landmark=here, detections=seen, added=added, object_map=list(s.objects.values())),
                   changes)


def _update_preference(s: Session, inp: PreferenceIn) -> Outcome:
    changes = s.add_constraints(allergies=inp.allergies, restrictions=inp.restrictions, likes=inp.likes,
                                dislikes=inp.dislikes, conditions=[inp.condition] if inp.condition else [],
                                profile=inp.profile.model_dump(exclude_none=True) if inp.profile else {},
                                source="request", persist=s.user is not None)
    c = s.constraints
    return Outcome(PreferenceOut(user=s.user, scope="user" if s.user else "session", allergies=sorted(c.allergies),
                                 restrictions=sorted(c.restrictions), conditions=list(c.conditions),
                                 likes=sorted(c.likes), dislikes=sorted(c.dislikes), added=len(changes)), changes)


def _update_food_access(s: Session, inp: FoodAccessIn) -> Outcome:
    stored, dropped = [], []
    for item in inp.items:
        rel = s.relevance(item.label)
        if not rel.kept:
            dropped.append(DroppedItem(label=rel.label, reason=rel.reason or "not_food"))
            continue
        where = s.canonical(item.landmark) if item.landmark else s.at
        stored.append(s.store_food(rel, where, item.seen_at))
    changes = [c.model_dump() for c in stored]
    return Outcome(FoodAccessOut(stored=stored, dropped=dropped, food_access=s.food_access()), changes)


def _food_recommendation(s: Session, inp: RecommendIn) -> Outcome:
    return Outcome(s.recommend(inp.without_food_access, inp.k_foods, inp.k_recipes), [])


def _ask_user(s: Session, inp: AskIn) -> Outcome:
    from runtime.request import parse_request

    reply = s.robot.ask(_clean(inp.question))
    if reply is None:
        raise SkillError("no_one_here", f"No one is at {s.at or 'this spot'} to answer; navigate to where the "
                                        "person is first.", landmark=s.at)
    text, who = _clean(reply.text)[:500], _clean(reply.who)[:MAX_LABEL_CHARS]
    heard = parse_request(text)
    said = Heard(allergies=sorted(normalize_allergies(heard.allergies)), conditions=list(heard.conditions),
                 diets=list(heard.diets), likes=list(heard.likes), dislikes=list(heard.dislikes))
    changes = s.add_constraints(allergies=said.allergies, restrictions=said.diets, likes=said.likes,
                                dislikes=said.dislikes, conditions=said.conditions, profile={},
                                source=f"{who} at {s.at}" if s.at else who, persist=False)
    return Outcome(AskOut(landmark=s.at, who=who, reply=text, heard=said), changes)


SKILLS: dict[str, Skill] = {sk.name: sk for sk in [
    Skill("list_landmarks", "List the home's landmarks (names, aliases, x/y) and where the robot is.",
          ListLandmarksIn, ListLandmarksOut, _list_landmarks),
    Skill("navigate_to_landmark", "Drive to a landmark by name or alias, or to x/y. May fail; then try again.",
          NavigateIn, NavigateOut, _navigate),
    Skill("get_detected_objects", "Look with the camera here; food-relevant objects join the session's object map, "
          "which is returned.", DetectIn, DetectOut, _detect),
    Skill("update_preference", "Add the person's allergies, diet restrictions, likes, dislikes, a condition or "
          "profile fields.", PreferenceIn, PreferenceOut, _update_preference),
    Skill("update_food_access", "Store foods observed in the home (label, landmark, time) as available.",
          FoodAccessIn, FoodAccessOut, _update_food_access),
    Skill("food_recommendation", "Answer the person's request: the meals asked for (foods, substitutes, recipes) "
          "under every constraint and, when asked for, from the foods available. Ends the episode.",
          RecommendIn, RecommendOut, _food_recommendation),
    Skill("ask_user", "Ask the person at the current landmark a question; their constraints are applied.",
          AskIn, AskOut, _ask_user),
]}
FINAL_SKILL = "food_recommendation"


# ------------------------------------------------------------------------------------------------ schemas


def _resolve(node: Any, defs: dict) -> Any:
    if isinstance(node, dict):
        if "$ref" in node:
            return _resolve(copy.deepcopy(defs[node["$ref"].rsplit("/", 1)[-1]]), defs)
        return {k: _resolve(v, defs) for k, v in node.items() if k not in ("$defs", "title")}
    if isinstance(node, list):
        return [_resolve(v, defs) for v in node]
    return node


def _landmark_enum(node: Any, names: list[str]) -> Any:
    """Every ``landmark`` string property restricted to the known names and aliases."""
    if isinstance(node, dict):
        out = {k: _landmark_enum(v, names) for k, v in node.items()}
        props = out.get("properties")
        if isinstance(props, dict) and "landmark" in props:
            lm = props["landmark"]
            if lm.get("type") == "string":
                props["landmark"] = {"type": "string", "enum": names, "description": lm.get("description", "")}
            elif "anyOf" in lm:
                lm["anyOf"] = [{"type": "string", "enum": names} if o.get("type") == "string" else o
                               for o in lm["anyOf"]]
        return out
    if isinstance(node, list):
        return [_landmark_enum(v, names) for v in node]
    return node


def input_schema(skill: Skill, landmarks: list[str] | None = None) -> dict:
    """The JSON schema of a skill's input (references inlined; landmark names as an enum when given)."""
    schema = _resolve(skill.input.model_json_schema(), skill.input.model_json_schema().get("$defs", {}))
    schema.pop("description", None)
    schema.setdefault("properties", {})
    return _landmark_enum(schema, landmarks) if landmarks else schema


def _grammar_node(node: Any, max_len: int, max_items: int) -> Any:
    """A schema made tight for constrained decoding: optional fields are left out rather than null, no
    defaults or descriptions, strings and lists short."""
    if isinstance(node, list):
        return [_grammar_node(v, max_len, max_items) for v in node]
    if not isinstance(node, dict):
        return node
    if "anyOf" in node:
        opts = [o for o in node["anyOf"] if o.get("type") != "null"]
        if len(opts) == 1:
            return _grammar_node(opts[0], max_len, max_items)
    out = {k: _grammar_node(v, max_len, max_items) for k, v in node.items()
           if k not in ("default", "description", "examples")}
    if out.get("type") == "string" and "enum" not in out:
        out["maxLength"] = min(int(out.get("maxLength", max_len)), max_len)
    if out.get("type") == "array":
        out["maxItems"] = min(int(out.get("maxItems", max_items)), max_items)
    return out


def grammar_args_schema(skill: Skill, landmarks: list[str] | None = None, max_len: int = 80,
                        max_items: int = 12) -> dict:
    """A skill's input schema for a grammar: tight, with one object per admissible argument set."""
    schema = _grammar_node(input_schema(skill, landmarks), max_len, max_items)
    variants = getattr(skill.input, "variants", None)
    if not variants:
        return schema
    props = schema["properties"]
    return {"anyOf": [{"type": "object", "properties": {k: props[k] for k in v}, "required": list(v),
                       "additionalProperties": False} for v in variants]}


def call_schema(landmarks: list[str] | None = None, skills: dict[str, Skill] | None = None) -> dict:
    """The JSON schema of one skill call: ``{"skill": name, "args": that skill's input}``, one object per skill,
    so a grammar built from it admits only valid calls (with ``landmarks``: only known landmark names)."""
    skills = skills or SKILLS
    return {"oneOf": [{"type": "object",
                       "properties": {"skill": {"const": name}, "args": grammar_args_schema(sk, landmarks)},
                       "required": ["skill", "args"], "additionalProperties": False}
                      for name, sk in skills.items()]}


def openai_tools(landmarks: list[str] | None = None, skills: dict[str, Skill] | None = None) -> list[dict]:
    """The skills as an OpenAI ``tools`` list (function name, description, JSON-schema parameters)."""
    return [{"type": "function", "function": {"name": name, "description": sk.description,
                                              "parameters": input_schema(sk, landmarks)}}
            for name, sk in (skills or SKILLS).items()]


def _errors(err: ValidationError) -> list[dict]:
    return [{"loc": ".".join(str(p) for p in e["loc"]) or "args", "msg": e["msg"].removeprefix("Value error, ")}
            for e in err.errors()]


def validate_args(name: str, args: Any) -> tuple[Skill, BaseModel]:
    """The skill and its validated input; :class:`InvalidCall` (unknown_skill, invalid_args) otherwise."""
    skill = SKILLS.get(name) if isinstance(name, str) else None
    if skill is None:
        raise InvalidCall("unknown_skill", f"Unknown skill {str(name)[:60]!r}; the skills are: {', '.join(SKILLS)}.")
    if not isinstance(args, dict):
        raise InvalidCall("invalid_args", f"{name}: args must be a JSON object, got {type(args).__name__}.")
    try:
        return skill, skill.input.model_validate(args)
    except ValidationError as err:
        errs = _errors(err)
        shown = "; ".join(f"{e['loc']}: {e['msg']}" for e in errs[:4])
        raise InvalidCall("invalid_args", f"{name}: invalid arguments ({shown}).", errs) from None


def validate_call(call: Any) -> tuple[Skill, BaseModel]:
    """Validate ``{"skill": name, "args": {...}}`` (a dict or its JSON text); :class:`InvalidCall` otherwise."""
    import json

    if isinstance(call, str):
        try:
            call = json.loads(call)
        except json.JSONDecodeError as err:
            raise InvalidCall("not_json", f"Not JSON ({err.msg} at character {err.pos}).") from None
    if not isinstance(call, dict) or set(call) - {"skill", "args"} or "skill" not in call:
        raise InvalidCall("not_a_call", 'A call is {"skill": <name>, "args": {...}} and nothing else.')
    return validate_args(call["skill"], call.get("args", {}))
