"""What the agent needs from a robot, and a simulated one that runs a home file.

:class:`Robot` is the whole interface the skills use: where am I, go there, what do I see, ask whoever is
here. Two implementations exist: :class:`SimulatedHome` below (benchmarks, tests, demos) and
``runtime.agent.bridge.ZmqRobot`` (a real robot behind a ZeroMQ endpoint). Both also offer ``landmarks()``.

The simulation keeps a simulated clock (``now_s``) instead of sleeping: a navigation takes
``distance / speed_m_s`` seconds of simulated time. Faults come from the home file's ``faults``:

* ``navigation_failure``: probability that a navigation fails; the robot stays where it was, the attempt still
  costs its travel time, and the result carries ``ok=False`` and ``error="navigation failed"``;
* ``detection_miss``: probability that each object at the landmark is missing from one ``detect()``;
* ``false_detection``: probability that one ``detect()`` adds an object that is not there, drawn from
  :data:`DISTRACTORS` (food and non-food alike);
* ``confidence_noise``: half-width of the uniform noise around the 0.9 detection confidence (clipped to 0..1).

All draws come from one ``numpy`` Generator seeded by ``faults.seed`` (or the ``seed`` argument), and every
call draws the same number of values whatever the probabilities, so a run is reproducible.
"""
from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from runtime.agent.home import Home
from runtime.agent.landmarks import Landmark

DETECTION_CONFIDENCE = 0.9
AT_LANDMARK_M = 0.3  # a position this close to a landmark counts as being at it
NAVIGATION_FAILED = "navigation failed"
# Objects a detector may hallucinate: household things and foods, so a false detection can mislead the planner.
DISTRACTORS = ("remote control", "cup", "banana", "book", "potted plant", "apple", "bottle", "cookie",
               "laptop", "bowl", "sandwich", "pizza")


class NavResult(BaseModel):
    """The outcome of one navigation: where the robot is afterwards and how long it took."""

    model_config = ConfigDict(extra="forbid")

    ok: bool
    landmark: str | None = Field(description="Landmark the robot is at afterwards (None between landmarks).")
    x: float
    y: float
    duration_s: float = Field(ge=0.0, description="Time the attempt took (simulated time in a simulation).")
    error: str | None = None


class Detection(BaseModel):
    """One object class seen by the camera."""

    model_config = ConfigDict(extra="forbid")

    label: str
    count: int = Field(default=1, ge=1)
    confidence: float = Field(ge=0.0, le=1.0)
    landmark: str | None = None


class Reply(BaseModel):
    """What a person answered."""

    model_config = ConfigDict(extra="forbid")

    who: str
    text: str


@runtime_checkable
class Robot(Protocol):
    """The robot as the skills see it. Landmark names are resolved case/space-insensitively, aliases included;
    an unknown name raises ``runtime.agent.landmarks.UnknownLandmark``."""

    def position(self) -> tuple[float, float]:
        """The robot's (x, y) on the home's map, in metres."""
        ...

    def current_landmark(self) -> str | None:
        """The landmark the robot is at, or None between landmarks."""
        ...

    def navigate(self, target: str | tuple[float, float]) -> NavResult:
        """Go to a landmark (name or alias) or to (x, y). A failed move is ``ok=False``, not an exception."""
        ...

    def detect(self) -> list[Detection]:
        """The objects the camera sees here (empty between landmarks)."""
        ...

    def ask(self, question: str) -> Reply | None:
        """Ask whoever is here; None when no one is."""
        ...


class SimulatedHome:
    """A robot in a home file: simulated clock, seeded faults, no sleeping."""

    def __init__(self, home: Home, seed: int | None = None, speed_m_s: float = 0.5) -> None:
        if speed_m_s <= 0:
            raise ValueError(f"speed_m_s must be positive (got {speed_m_s}).")
        self.home = home
        self.speed_m_s = speed_m_s
        self.seed = home.faults.seed if seed is None else seed
        self.rng = np.random.default_rng(self.seed)
        start = home.landmark(home.start)
        self._x, self._y = start.x, start.y
        self._landmark: str | None = start.name
        self.now_s = 0.0

    def landmarks(self) -> list[Landmark]:
        """The home's landmarks."""
        return list(self.home.landmarks)

    def position(self) -> tuple[float, float]:
        """The robot's (x, y)."""
        return (self._x, self._y)

    def current_landmark(self) -> str | None:
        """The landmark the robot is at, or None."""
        return self._landmark

    def _landmark_at(self, x: float, y: float) -> str | None:
        best = min(self.home.landmarks, key=lambda lm: math.hypot(lm.x - x, lm.y - y))
        return best.name if math.hypot(best.x - x, best.y - y) <= AT_LANDMARK_M else None

    def navigate(self, target: str | tuple[float, float]) -> NavResult:
        """Move to a landmark or a point; fails with probability ``faults.navigation_failure``."""
        if isinstance(target, str):
            lm = self.home.landmark(target)
            tx, ty, tname = lm.x, lm.y, lm.name
        else:
            tx, ty = (float(v) for v in target)
            tname = self._landmark_at(tx, ty)
        duration = math.hypot(tx - self._x, ty - self._y) / self.speed_m_s
        failed = self.rng.random() < self.home.faults.navigation_failure
        self.now_s += duration
        if failed:
            return NavResult(ok=False, landmark=self._landmark, x=self._x, y=self._y, duration_s=duration,
                             error=NAVIGATION_FAILED)
        self._x, self._y, self._landmark = tx, ty, tname
        return NavResult(ok=True, landmark=tname, x=tx, y=ty, duration_s=duration)

    def _confidence(self) -> float:
        noise = self.home.faults.confidence_noise
        return float(np.clip(DETECTION_CONFIDENCE + self.rng.uniform(-noise, noise), 0.0, 1.0))

    def detect(self) -> list[Detection]:
        """The landmark's objects, each missed with ``detection_miss``, plus a false one with ``false_detection``."""
        if self._landmark is None:
            return []
        f = self.home.faults
        out = []
        for obj in self.home.objects.get(self._landmark, []):
            missed = self.rng.random() < f.detection_miss
            conf = self._confidence()
            if not missed:
                out.append(Detection(label=obj.label, count=obj.count, confidence=conf, landmark=self._landmark))
        spurious = self.rng.random() < f.false_detection
        label = DISTRACTORS[int(self.rng.integers(len(DISTRACTORS)))]
        conf = self._confidence()
        if spurious:
            out.append(Detection(label=label, count=1, confidence=conf, landmark=self._landmark))
        return out

    def ask(self, question: str) -> Reply | None:
        """The ``says`` of the person at the current landmark; None if no one is here."""
        person = self.home.people.get(self._landmark) if self._landmark else None
        return Reply(who=person.name, text=person.says) if person else None
