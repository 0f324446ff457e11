"""One agent episode's state, the only place skills run, and trace replay.

A :class:`Session` ties together the robot, the landmark database, the assistant (its memories included), the
request and the person's id, and holds what the episode learns:

* the **object map** K (``objects``): food-relevant detections, accumulated across the session
  (K_{t+1} = K_t ∪ filter(D_t), keyed by label and landmark);
* the **food access** of the session: a session of the food-accessibility store
  (``MemoryStore.start_session``), which starts empty and is kept afterwards as history;
* the **constraints** added during the episode (``update_preference``, what a person said at ``ask_user``),
  on top of the preference memory and of what the request itself states; they only ever grow.

Planners call :meth:`Session.call` and nothing else: it validates the arguments, runs the skill, turns every
failure into a structured error in the trace (never an exception), and records the result, the duration, the
simulated time and the store changes. :meth:`Session.finish` builds the episode's final answer.
:func:`replay` re-runs a saved episode's skill calls against a fresh simulated home and compares the results.

Over 250 lines because the session is the one place that runs skills and records their store changes; the food filter it applies is kept beside it.
"""
from __future__ import annotations

import copy
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from pydantic import BaseModel

from runtime.agent.home import Home, parse_home
from runtime.agent.landmarks import Landmark, UnknownLandmark, landmark_key
from runtime.agent.skills import (
    FINAL_SKILL,
    InvalidCall,
    MapObject,
    MealSummary,
    Relevance,
    RecommendOut,
    SkillError,
    food_relevance,
    validate_args,
)
from runtime.agent.trace import (
    Answer,
    AnswerConstraints,
    Episode,
    FoodAccessChange,
    IntakeItem,
    MealAnswer,
    ObservedItem,
    PreferenceChange,
    Step,
)
from runtime.allergens import normalize_allergies


class LandmarkSource(Protocol):
    """What a session needs from a landmark database (``LandmarkStore`` or :class:`HomeLandmarks`)."""

    def list(self) -> list[Landmark]: ...

    def resolve(self, name: str) -> Landmark: ...


class HomeLandmarks:
    """A home file's landmarks as a read-only landmark source (benchmarks, replay, the HTTP API)."""

    def __init__(self, home: Home) -> None:
        self.home = home

    def list(self) -> list[Landmark]:
        return sorted(self.home.landmarks, key=lambda lm: lm.name)

    def resolve(self, name: str) -> Landmark:
        return self.home.landmark(name)


@dataclass
class Constraints:
    """What the episode added: allergen keys, restrictions, likes, dislikes, conditions (in order), profile."""

    allergies: set[str] = field(default_factory=set)
    restrictions: set[str] = field(default_factory=set)
    likes: set[str] = field(default_factory=set)
    dislikes: set[str] = field(default_factory=set)
    conditions: list[str] = field(default_factory=list)
    profile: dict[str, Any] = field(default_factory=dict)


def with_memory(assistant, memory):
    """The assistant reading and writing ``memory`` (a shallow copy: the loaded catalogs are shared)."""
    other = copy.copy(assistant)
    other.memory = memory
    return other


class Session:
    """One episode: robot, landmarks, assistant and request, the object map, the food access and the trace."""

    def __init__(self, assistant, robot, landmarks: LandmarkSource, request: str, user: str | None = None,
                 planner: str = "deterministic", home: Home | None = None, memory=None) -> None:
        from runtime.request import parse_request

        self.assistant = assistant if memory is None else with_memory(assistant, memory)
        self.memory = self.assistant.memory
        self.robot = robot
        self.landmarks = landmarks
        self.request = request
        self.user = user
        self.stated = parse_request(request)          # the planner's reading; the assistant parses it itself too
        self.objects: dict[tuple[str, str | None], MapObject] = {}
        self.constraints = Constraints()
        self.looked: list[str | None] = []             # landmarks looked at, in order
        self.at: str | None = robot.current_landmark()
        self.answer_dict: dict | None = None
        self._relevance: dict[str, Relevance] = {}
        seed = getattr(robot, "seed", None)
        home_name = home.name if home is not None else getattr(robot, "endpoint", "robot")
        self.id = self.memory.start_session(label=f"{home_name} / {user or 'anonymous'}")
        self.episode = Episode(request=request, planner=planner, user=user, home=home_name, session=self.id,
                               home_data=home.model_dump(mode="json") if home is not None else None,
                               seed=seed if home is not None else None)

    # ------------------------------------------------------------------ the one entry point of planners

    def call(self, name: str, args: Any = None) -> Step:
        """Validate and run one skill call and record it; failures are structured errors in the step."""
        t0 = time.perf_counter()
        raw = args if args is not None else {}
        recorded = raw if isinstance(raw, dict) else {"_not_an_object": repr(raw)[:200]}
        result, error, ok, changes = None, None, False, []
        try:
            skill, inp = validate_args(name, raw)
            out = skill.run(self, inp)
            result, changes, ok, error = out.result.model_dump(mode="json"), out.store_changes, out.ok, out.error
        except InvalidCall as err:
            error = err.to_error()
        except UnknownLandmark as err:
            error = err.to_error()
        except SkillError as err:
            error = err.to_error()
        except ValueError as err:                   # e.g. an allergy word the assistant does not know
            error = {"code": "invalid_args", "message": str(err).splitlines()[0][:300]}
        except (RuntimeError, OSError, LookupError) as err:    # the robot bridge (RobotError, RobotUnavailable) …
            code = getattr(err, "code", None)
            error = {"code": f"robot_{code}" if code else "skill_failed",
                     "message": f"{name} failed: {str(err)[:300]}"}
        sim = getattr(self.robot, "now_s", None)
        return self.episode.add_step(name if isinstance(name, str) else str(name)[:60], recorded, ok, result, error,
                                     duration_s=time.perf_counter() - t0,
                                     sim_time_s=float(sim) if sim is not None else None, store_changes=changes)

    def note(self, text: str) -> None:
        """A remark for the answer's explanation and the episode's notes (what failed, how it went on)."""
        self.episode.notes.append(text)

    # ------------------------------------------------------------------ helpers the skills use

    def canonical(self, name: str) -> str:
        """A landmark's canonical name, or the cleaned name itself when no landmark matches."""
        try:
            return self.landmarks.resolve(name).name
        except UnknownLandmark:
            return " ".join(str(name).split())[:60]

    def relevance(self, label: str) -> Relevance:
        """:func:`runtime.agent.skills.food_relevance` of a label, computed once per label per session."""
        key = " ".join(str(label).lower().split())[:400]
        if key not in self._relevance:
            self._relevance[key] = food_relevance(self.assistant.grounder, label)
        return self._relevance[key]

    def add_object(self, rel: Relevance, landmark: str | None, count: int) -> bool:
        """K ∪ {object}: True when the object is new to the map (a repeat keeps the larger count)."""
        key = (rel.label.lower(), landmark)
        if key in self.objects:
            old = self.objects[key]
            self.objects[key] = old.model_copy(update={"count": max(old.count, count)})
            return False
        self.objects[key] = MapObject(label=rel.label, food_id=rel.food_id, food_name=rel.food_name, landmark=landmark,
                                      count=count, grounding_confidence=rel.confidence, step=len(self.episode.trace))
        return True

    def add_constraints(self, allergies, restrictions, likes, dislikes, conditions, profile, source: str,
                        persist: bool) -> list[dict]:
        """Add constraints to the episode (and, with ``persist``, to the user's preference memory); returns the
        store changes of what was new. Nothing is ever removed."""
        c, changes = self.constraints, []
        scope = "user" if persist and self.user else "session"
        keys = sorted(normalize_allergies(allergies))
        kinds = (("allergy", keys, c.allergies), ("restriction", list(restrictions), c.restrictions),
                 ("like", list(likes), c.likes), ("dislike", list(dislikes), c.dislikes))
        for kind, values, have in kinds:
            new = [v for v in dict.fromkeys(values) if v not in have]
            have.update(new)
            changes += [PreferenceChange(kind=kind, value=v, scope=scope, source=source).model_dump() for v in new]
            if new and scope == "user":
                self.memory.add(self.user, kind, new)
        for cond in conditions:
            if cond not in c.conditions:
                c.conditions.append(cond)
                changes.append(PreferenceChange(kind="condition", value=cond, scope=scope, source=source).model_dump())
        if scope == "user" and conditions:
            self.memory.set_profile(self.user, condition=c.conditions[0])
        for k, v in profile.items():
            if c.profile.get(k) != v:
                c.profile[k] = v
                changes.append(PreferenceChange(kind="profile", value={k: v}, scope=scope, source=source).model_dump())
        if scope == "user" and profile:
            self.memory.set_profile(self.user, **profile)
        return changes

    def store_food(self, rel: Relevance, landmark: str | None, seen_at: str | None) -> FoodAccessChange:
        """Store a kept item in the session's food access (an item already present there is marked seen)."""
        source = "robot" if (rel.label.lower(), landmark) in self.objects else "agent"
        for row in self.memory.available(session=self.id):
            if row["name"].lower() == rel.label.lower() and row["location"] == landmark:
                self.memory.touch(row["item_id"], seen_at)
                return FoodAccessChange(op="seen", label=rel.label, food_id=rel.food_id, food_name=rel.food_name,
                                        landmark=landmark, item_id=row["item_id"], confidence=rel.confidence,
                                        seen_at=seen_at, source=source)
        item = self.memory.observe(rel.label, rel.food_id, rel.food_name, rel.confidence, landmark, source,
                                   session=self.id, seen_at=seen_at)
        row = next(r for r in self.memory.available(session=self.id) if r["item_id"] == item)
        return FoodAccessChange(label=rel.label, food_id=rel.food_id, food_name=rel.food_name, landmark=landmark,
                                item_id=item, confidence=rel.confidence, seen_at=row["seen_at"], source=source)

    def food_access(self) -> list[FoodAccessChange]:
        """What the session's food access holds now, oldest first."""
        rows = sorted(self.memory.available(session=self.id), key=lambda r: r["item_id"])
        return [FoodAccessChange(op="present", label=r["name"], food_id=r["food_id"], food_name=r["food_name"],
                                 landmark=r["location"], item_id=r["item_id"], confidence=r["confidence"],
                                 seen_at=r["seen_at"], source=r["source"]) for r in rows]

    def _profile(self):
        """The profile for the gap analysis when the episode added a condition or profile fields, else None
        (the assistant then reads the stored one)."""
        from runtime.targets import Profile

        c = self.constraints
        if not c.conditions and not c.profile:
            return None
        stored = self.memory.user(self.user).profile if self.user else {}
        fields = {k: v for k, v in {**stored, **c.profile}.items() if k in Profile.__dataclass_fields__}
        if c.conditions:
            fields["condition"] = c.conditions[0]
        if "hypertension" in c.conditions:
            fields["restrictions"] = sorted(set(fields.get("restrictions") or []) | {"low_sodium"})
        return Profile(**fields)

    def recommend(self, without_food_access: bool, k_foods: int, k_recipes: int) -> RecommendOut:
        """The four stages on the episode's request over this session's food access (``food_recommendation``)."""
        from_home = self.stated.from_home
        if from_home and not self.looked and not without_food_access:
            raise SkillError("food_access_unknown", "The request asks for what is available, but nothing has been "
                             "looked at: navigate_to_landmark to the kitchen and get_detected_objects first (or set "
                             "without_food_access when no landmark can be reached).")
        c = self.constraints           # the request's own statements the assistant reads from its text
        restrictions = c.restrictions | ({"low_sodium"} if "hypertension" in c.conditions else set())
        with self.memory.scoped(self.id):
            ans = self.assistant.recommend(self.request, user=self.user, allergies=sorted(c.allergies),
                                           restrictions=sorted(restrictions), dislikes=sorted(c.dislikes),
                                           likes=sorted(c.likes), profile=self._profile(), k_foods=k_foods,
                                           k_recipes=k_recipes)
        ans["constraints"]["conditions"] = sorted(set(ans["constraints"]["conditions"]) | set(c.conditions))
        self.answer_dict = ans
        observed = self.memory.available_food_ids(session=self.id)
        meals = []
        for m in ans["meals"]:
            unseen = [f["name"] for f in m["foods"] if f["food_id"] not in observed] if from_home else []
            meals.append(MealSummary(meal=m["meal"], foods=[{"food_id": f["food_id"], "name": f["name"]}
                                                            for f in m["foods"]],
                                     recipes=[{"recipe_id": r["recipe_id"], "title": r["title"]} for r in m["recipes"]],
                                     tier=m.get("tier"), unobserved_foods=unseen))
        return RecommendOut(meals=meals, from_home=from_home, observed_foods=len(observed),
                            allergies=ans["constraints"]["allergies"], explanation=ans["explanation"])

    # ------------------------------------------------------------------ the answer

    def _summary(self) -> str:
        parts = []
        by_place: dict[str, list[str]] = {}
        for item in self.food_access():
            by_place.setdefault(item.landmark or "here", []).append(item.label)
        looked = [lm for lm in self.looked if lm]
        for lm in looked:
            found = by_place.get(lm)
            parts.append(f"In the {lm} I found {', '.join(found)}." if found else f"In the {lm} I found no food.")
        parts += self.episode.notes
        if self.answer_dict is not None and self.stated.from_home:
            unseen = sorted({n for m in self.episode.trace if m.skill == FINAL_SKILL and m.ok
                             for meal in m.result["meals"] for n in meal["unobserved_foods"]})
            if unseen:
                parts.append("Not among the foods I saw: " + ", ".join(unseen[:5]) + ".")
        return " ".join(parts)

    def finish(self) -> Episode:
        """Fill the episode's answer from the last recommendation (or say there is none) and return it."""
        ans = self.answer_dict
        observed = [ObservedItem(label=i.label, food_id=i.food_id, food_name=i.food_name, landmark=i.landmark)
                    for i in self.food_access()]
        summary = self._summary()
        if ans is None:
            why = next((f"{s.skill}: {s.error.message}" for s in reversed(self.episode.trace)
                        if s.skill == FINAL_SKILL and s.error), "no food_recommendation was made")
            self.episode.answer = Answer(observed=observed, explanation=f"{summary} No recommendation ({why}).".strip())
            return self.episode
        cons = ans["constraints"]
        self.episode.answer = Answer(
            meals=[MealAnswer(meal=m["meal"], recommendation=m) for m in ans["meals"]],
            intake=[IntakeItem(mention=it["mention"]["phrase"], food_id=it["food_id"], name=it["name"],
                               grams=it["grams"]) for it in ans["intake"]["items"]],
            constraints=AnswerConstraints(allergies=cons["allergies"], conditions=cons["conditions"],
                                          restrictions=cons["restrictions"]),
            observed=observed, explanation=f"{summary} {ans['explanation']}".strip())
        return self.episode


def simulated_session(assistant, home: Home, request: str, user: str | None = None, seed: int | None = None,
                      planner: str = "deterministic", memory=None) -> Session:
    """A session in a simulated home (its landmarks from the home file)."""
    from runtime.agent.robot import SimulatedHome

    return Session(assistant, SimulatedHome(home, seed=seed), HomeLandmarks(home), request, user, planner, home,
                   memory)


# ------------------------------------------------------------------------------------------------- replay

# fields that differ between two runs of the same calls (wall time, row ids, clocks)
VOLATILE = {"item_id", "seen_at", "timing_ms", "duration_wall_s"}


def _stable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _stable(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [_stable(v) for v in value]
    if isinstance(value, float):
        return round(value, 4)
    return value


class ReplayStep(BaseModel):
    """One replayed call: did the result (and the store changes) come out the same?"""

    i: int
    skill: str
    match: bool
    detail: str = ""


class ReplayReport(BaseModel):
    steps: list[ReplayStep]
    matched: int
    total: int

    @property
    def ok(self) -> bool:
        return self.matched == self.total


def replay(episode: Episode, assistant, home: Home | None = None, memory=None) -> ReplayReport:
    """Re-run the recorded skill calls, in order, against a fresh simulated home (the episode's own home and
    seed unless ``home`` is given) and compare each result and its store changes with the recorded ones
    (row ids and clock times aside). The calls write to a fresh temporary memory unless ``memory`` is given, so
    the user's stores are untouched and the day's intake is the same as when the episode ran."""
    from runtime.memory import MemoryStore

    if home is None:
        if episode.home_data is None:
            raise ValueError("This episode ran on a real robot (no home_data); pass the home to replay it against.")
        home = parse_home(episode.home_data, f"episode {episode.session or episode.home}")
    with tempfile.TemporaryDirectory(prefix="nutri-atlas-replay-") as tmp:
        mem = memory or MemoryStore(Path(tmp) / "memory.sqlite")
        s = simulated_session(assistant, home, episode.request, episode.user, episode.seed, episode.planner, mem)
        steps = []
        for old in episode.trace:
            new = s.call(old.skill, old.args)
            a = _stable({"ok": old.ok, "result": old.result, "error": old.error.model_dump() if old.error else None,
                         "store_changes": old.store_changes})
            b = _stable({"ok": new.ok, "result": new.result, "error": new.error.model_dump() if new.error else None,
                         "store_changes": new.store_changes})
            diff = [k for k in a if a[k] != b[k]]
            steps.append(ReplayStep(i=old.i, skill=old.skill, match=not diff,
                                    detail="" if not diff else f"differs in {', '.join(diff)}"))
    return ReplayReport(steps=steps, matched=sum(st.match for st in steps), total=len(steps))


def landmark_names(landmarks: list[Landmark]) -> list[str]:
    """Every name and alias, for a grammar's enum (unique by matching key, canonical names first)."""
    out, seen = [], set()
    for lm in landmarks:
        for n in [lm.name, *lm.aliases]:
            if landmark_key(n) not in seen:
                seen.add(landmark_key(n))
                out.append(n)
    return out


__all__ = ["Constraints", "HomeLandmarks", "LandmarkSource", "ReplayReport", "ReplayStep", "Session", "landmark_names",
           "replay", "simulated_session", "with_memory"]
