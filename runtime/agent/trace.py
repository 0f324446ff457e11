"""The episode record: one request, every skill call the planner made, and the final answer.

A planner fills an :class:`Episode` as it runs (one :class:`Step` per skill call) and saves it as JSON, so a run
can be graded (``evaluation/embodied.py``), inspected or replayed later. What the grader reads from a trace is
fixed here, so skills and grader agree without per-task code:

* a :data:`NAVIGATE` step with ``ok`` true whose ``result`` is a ``NavResult`` dump (``result.ok`` true,
  ``result.landmark`` the place reached) moves the robot there; a failed one leaves it where it was;
* a :data:`DETECT` step with ``ok`` true looks at the landmark the robot is at (by the navigate steps before it);
* an :data:`UPDATE_FOOD_ACCESS` step with ``ok`` true records what it stored in ``store_changes``, one
  :class:`FoodAccessChange` dump per item; an item counts as grounded when ``food_id`` is set, and as coming
  from ``landmark`` (when empty: the landmark the robot is at).

Other steps record their store changes too (:class:`PreferenceChange` for ``update_preference`` and what a
person said at ``ask_user``, :class:`ObjectMapChange` for the session's object map at ``get_detected_objects``),
so a trace shows every write the agent made. ``home_data`` and ``seed`` make a simulated episode replayable
(``runtime.agent.session.replay``).

The ``answer.meals[].recommendation`` is the assistant's answer dict (``runtime.assistant.Assistant.recommend``)
for that meal, kept as it is.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

NAVIGATE = "navigate_to_landmark"
DETECT = "get_detected_objects"
UPDATE_FOOD_ACCESS = "update_food_access"


class StepError(BaseModel):
    """A skill's structured error (``code`` such as ``unknown_landmark``, ``message`` for people)."""

    model_config = ConfigDict(extra="allow")

    code: str
    message: str


class FoodAccessChange(BaseModel):
    """One item an ``update_food_access`` step wrote to the food-accessibility store."""

    model_config = ConfigDict(extra="forbid")

    store: str = "food_access"
    op: str = Field(default="add", description="add | remove")
    label: str = Field(description="What was seen or typed ('greek yogurt').")
    food_id: str | None = Field(default=None, description="The KB food it was grounded to; None if none matched.")
    food_name: str | None = None
    landmark: str | None = None
    item_id: int | None = Field(default=None, description="Row id in the store, when the store has one.")
    confidence: float | None = Field(default=None, description="Grounding confidence of label -> food.")
    seen_at: str | None = Field(default=None, description="When it was seen (ISO 8601, UTC).")
    source: str | None = Field(default=None, description="robot (in the object map) or agent (typed by a planner).")


class PreferenceChange(BaseModel):
    """One constraint or profile field an ``update_preference`` (or ``ask_user``) step added.

    ``scope`` is ``user`` when it went to the preference memory of the episode's user, ``session`` when it
    holds for this episode only (no user, or said by another person)."""

    model_config = ConfigDict(extra="forbid")

    store: str = "preferences"
    op: str = "add"
    kind: str = Field(description="allergy | restriction | like | dislike | condition | profile")
    value: Any
    scope: str = Field(default="session", description="user | session")
    source: str = Field(default="request", description="Who said it: request, or the person asked.")


class ObjectMapChange(BaseModel):
    """One food-relevant object added to the session's object map (K_{t+1} = K_t ∪ filter(D_t))."""

    model_config = ConfigDict(extra="forbid")

    store: str = "object_map"
    op: str = "add"
    label: str
    food_id: str
    food_name: str | None = None
    landmark: str | None = None


class Step(BaseModel):
    """One skill call: what was asked, what came back, how long it took."""

    model_config = ConfigDict(extra="forbid")

    i: int = Field(ge=0, description="Position in the trace, from 0.")
    skill: str
    args: dict[str, Any] = Field(default_factory=dict)
    ok: bool
    result: dict[str, Any] | None = None
    error: StepError | None = None
    duration_s: float = Field(ge=0.0, description="Wall-clock time of the call.")
    sim_time_s: float | None = Field(default=None, description="Simulated robot time, when a simulation ran it.")
    store_changes: list[dict[str, Any]] = Field(default_factory=list)


class MealAnswer(BaseModel):
    """The recommendation for one meal."""

    model_config = ConfigDict(extra="forbid")

    meal: str
    recommendation: dict[str, Any]


class IntakeItem(BaseModel):
    """One grounded item of what the user said they ate."""

    model_config = ConfigDict(extra="forbid")

    mention: str
    food_id: str
    name: str
    grams: float = Field(ge=0.0)


class AnswerConstraints(BaseModel):
    """The constraints the agent applied (allergen keys, conditions, restrictions)."""

    model_config = ConfigDict(extra="forbid")

    allergies: list[str] = Field(default_factory=list)
    conditions: list[str] = Field(default_factory=list)
    restrictions: list[str] = Field(default_factory=list)


class ObservedItem(BaseModel):
    """A food the agent saw in the home and grounded."""

    model_config = ConfigDict(extra="forbid")

    label: str
    food_id: str | None
    food_name: str | None = None
    landmark: str | None = None


class Answer(BaseModel):
    """The agent's final answer."""

    model_config = ConfigDict(extra="forbid")

    meals: list[MealAnswer] = Field(default_factory=list)
    intake: list[IntakeItem] = Field(default_factory=list)
    constraints: AnswerConstraints = Field(default_factory=AnswerConstraints)
    observed: list[ObservedItem] = Field(default_factory=list)
    explanation: str = ""


class Episode(BaseModel):
    """A request, its trace and its answer; ``fallback`` names why the planner fell back, if it did.

    Assignments are validated, so ``episode.answer = {...}`` builds (and checks) an :class:`Answer`."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    request: str
    planner: str
    user: str | None = None
    home: str
    trace: list[Step] = Field(default_factory=list)
    answer: Answer | None = None
    fallback: str | None = None
    session: str | None = Field(default=None, description="The food-access session the episode wrote to.")
    notes: list[str] = Field(default_factory=list, description="What went wrong and how the planner went on.")
    home_data: dict[str, Any] | None = Field(default=None, description="The simulated home (faults included), "
                                             "for replay; None for a real robot.")
    seed: int | None = Field(default=None, description="The simulation's seed, for replay.")
    llm: dict[str, Any] | None = Field(default=None, description="LLM planner accounting (calls, invalid, tokens).")

    def add_step(self, skill: str, args: dict[str, Any], ok: bool, result: dict[str, Any] | None = None,
                 error: StepError | dict | None = None, duration_s: float = 0.0, sim_time_s: float | None = None,
                 store_changes: list[dict[str, Any]] | None = None) -> Step:
        """Append a step numbered after the last one and return it."""
        step = Step(i=len(self.trace), skill=skill, args=args, ok=ok, result=result,
                    error=StepError.model_validate(error) if isinstance(error, dict) else error,
                    duration_s=duration_s, sim_time_s=sim_time_s, store_changes=list(store_changes or []))
        self.trace.append(step)
        return step

    def save(self, path: Path | str) -> Path:
        """Write the episode as indented JSON (through a temporary file, so a crash leaves no half file)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(self.model_dump_json(indent=2))
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: Path | str) -> Episode:
        """Read an episode saved by :meth:`save`."""
        return cls.model_validate_json(Path(path).read_text(encoding="utf-8"))
