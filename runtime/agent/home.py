"""The home file: a small YAML description of a home that a simulated robot (or a benchmark) runs in.

Exactly this schema is accepted; any other key is an error naming the key, where it sits and the file::

    name: demo-apartment
    start: living room                  # where the robot starts (a landmark name or alias)
    landmarks:
      - {name: kitchen, x: 4.0, y: 1.5, aliases: [galley]}
      - {name: living room, x: 0.0, y: 0.0}
    objects:                            # what the camera sees at a landmark; count defaults to 1
      kitchen: [{label: orange, count: 3}, {label: bread}, {label: chair}]
    people:                             # who is at a landmark and what they answer when asked
      living room: {name: guest, says: "I'm allergic to peanuts."}
    faults: {navigation_failure: 0.0, detection_miss: 0.0, false_detection: 0.0, confidence_noise: 0.0, seed: 0}

``objects``, ``people`` and ``faults`` may be left out. The landmark names used by ``start``, ``objects`` and
``people`` must be known (aliases are accepted and stored under the canonical name). Fault probabilities are
in [0, 1] and default to 0; ``seed`` (default 0) seeds every random draw of the simulation.
"""
from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from runtime.agent.landmarks import Landmark, UnknownLandmark, landmark_key, resolve_in


class HomeFileError(ValueError):
    """A home file that cannot be read or does not follow the schema; the message names the file and key."""


class SceneObject(BaseModel):
    """An object the camera sees at a landmark."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    label: str = Field(min_length=1)
    count: int = Field(default=1, ge=1)


class Person(BaseModel):
    """Someone at a landmark, and what they answer to any question."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    says: str


class Faults(BaseModel):
    """Fault injection for the simulation (probabilities per call, noise half-width, seed)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    navigation_failure: float = Field(default=0.0, ge=0.0, le=1.0)
    detection_miss: float = Field(default=0.0, ge=0.0, le=1.0)
    false_detection: float = Field(default=0.0, ge=0.0, le=1.0)
    confidence_noise: float = Field(default=0.0, ge=0.0, le=1.0)
    seed: int = Field(default=0, ge=0)


class Home(BaseModel):
    """A validated home: landmarks, objects and people by canonical landmark name, faults."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1)
    start: str
    landmarks: list[Landmark] = Field(min_length=1)
    objects: dict[str, list[SceneObject]] = Field(default_factory=dict)
    people: dict[str, Person] = Field(default_factory=dict)
    faults: Faults = Field(default_factory=Faults)

    @model_validator(mode="after")
    def _references_known(self) -> Home:
        seen: dict[str, str] = {}
        for lm in self.landmarks:
            for key in lm.keys():
                if key in seen:
                    raise ValueError(f"landmark {lm.name!r}: name or alias {key!r} is also used by {seen[key]!r}")
                seen[key] = lm.name
        known = [lm.name for lm in self.landmarks]

        def canonical(name: str, where: str) -> str:
            try:
                return resolve_in(self.landmarks, name).name
            except UnknownLandmark:
                raise ValueError(f"{where} refers to unknown landmark {name!r}; known: {', '.join(known)}") from None

        self.start = canonical(self.start, "start")
        objects: dict[str, list[SceneObject]] = {}
        for name, objs in self.objects.items():
            objects.setdefault(canonical(name, f"objects.{name}"), []).extend(objs)
        people: dict[str, Person] = {}
        for name, person in self.people.items():
            key = canonical(name, f"people.{name}")
            if key in people:
                raise ValueError(f"people: two entries for landmark {key!r} (one person per landmark)")
            people[key] = person
        self.objects = objects
        self.people = people
        return self

    def landmark(self, name: str) -> Landmark:
        """The landmark a name or alias names; ``UnknownLandmark`` (with the known names) otherwise."""
        return resolve_in(self.landmarks, name)

    def canonical(self, name: str) -> str:
        """The canonical name of a landmark name or alias, or the input's matching key when it is unknown."""
        try:
            return self.landmark(name).name
        except UnknownLandmark:
            return landmark_key(name)


def _where(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "top level"


def format_validation_error(err: ValidationError, path: Path | str) -> str:
    """One line per problem, naming the file, the key path and what is wrong."""
    lines = []
    for e in err.errors():
        loc = tuple(e["loc"])
        if e["type"] == "extra_forbidden":
            parent = _where(loc[:-1])
            lines.append(f"{path}: unknown key {loc[-1]!r} in {parent}")
        elif e["type"] == "missing":
            lines.append(f"{path}: missing key {loc[-1]!r} in {_where(loc[:-1])}")
        else:
            msg = e["msg"].removeprefix("Value error, ")
            lines.append(f"{path}: {msg}" if not loc else f"{path}: {_where(loc)}: {msg}")
    return "\n".join(lines)


def parse_home(data: object, source: Path | str = "<home>") -> Home:
    """Validate an already-parsed home mapping (``source`` names it in errors)."""
    if not isinstance(data, dict):
        raise HomeFileError(f"{source}: a home file must be a YAML mapping with keys name, start, landmarks, "
                            f"objects, people, faults (got {type(data).__name__}).")
    try:
        return Home.model_validate(data)
    except ValidationError as err:
        raise HomeFileError(format_validation_error(err, source)) from None


def load_home(path: Path | str) -> Home:
    """Read and validate a home YAML file; ``HomeFileError`` names the file and the offending key."""
    path = Path(path)
    if not path.is_file():
        raise HomeFileError(f"Home file {path} does not exist (see evaluation/embodied/homes/demo.yaml for one).")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise HomeFileError(f"{path}: not valid YAML: {err}") from None
    return parse_home(data, path)
