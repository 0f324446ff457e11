"""Named places of a home, persisted so that a user's edits outlive a run.

A landmark is a name, a position on the home's map (metres) and optional aliases ("galley" for the kitchen).
The planner resolves whatever the user or the model typed with :meth:`LandmarkStore.resolve`: matching
ignores case, spaces, hyphens and underscores ("Living  room", "living_room" and "LivingRoom" are one key),
and a miss raises :class:`UnknownLandmark`, which carries the known names so the planner can show or retry
them instead of failing on a bare string.

The store is one sqlite file (``<NUTRI_ATLAS_HOME>/landmarks.sqlite`` by convention; the path is an argument,
nothing is read from the environment here). Every write runs in one ``BEGIN IMMEDIATE`` transaction, so a
name or alias that collides with another landmark's leaves the store unchanged.
"""
from __future__ import annotations

import json
import re
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import BaseModel, ConfigDict, Field, field_validator

if TYPE_CHECKING:  # home.py imports this module; the type is only needed for hints
    from runtime.agent.home import Home

LANDMARKS_DB = "landmarks.sqlite"
_SEPARATORS = re.compile(r"[\s_\-]+")


def landmark_key(name: str) -> str:
    """The matching key of a landmark name or alias: lower case, without spaces, hyphens or underscores."""
    return _SEPARATORS.sub("", str(name)).lower()


class Landmark(BaseModel):
    """A named place on the home's map (coordinates in metres, the map's frame)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1, description="Canonical name, as shown to the user.")
    x: float
    y: float
    aliases: list[str] = Field(default_factory=list, description="Other names that resolve to this landmark.")

    @field_validator("name")
    @classmethod
    def _name_has_letters(cls, v: str) -> str:
        v = " ".join(v.split())
        if not landmark_key(v):
            raise ValueError("a landmark name needs at least one letter or digit")
        return v

    @field_validator("aliases")
    @classmethod
    def _clean_aliases(cls, v: list[str]) -> list[str]:
        out = [" ".join(a.split()) for a in v]
        if any(not landmark_key(a) for a in out):
            raise ValueError("an alias needs at least one letter or digit")
        return out

    def keys(self) -> list[str]:
        """The matching keys of the name and every alias."""
        return list(dict.fromkeys(landmark_key(n) for n in [self.name, *self.aliases]))


class UnknownLandmark(LookupError):
    """A name that no landmark or alias matches; ``known`` lists the canonical names to choose from."""

    code = "unknown_landmark"

    def __init__(self, name: str, known: list[str]) -> None:
        self.name = name
        self.known = sorted(known)
        shown = ", ".join(self.known) or "none (add one first)"
        super().__init__(f"Unknown landmark {name!r}; known landmarks: {shown}.")

    def to_error(self) -> dict:
        """The structured error a skill puts in its trace step (``code``, ``message``, ``known``)."""
        return {"code": self.code, "message": str(self), "known": self.known}


def resolve_in(landmarks: list[Landmark], name: str) -> Landmark:
    """Resolve a name or alias against a list of landmarks (the matching rule of :func:`landmark_key`)."""
    key = landmark_key(name)
    for lm in landmarks:
        if key in lm.keys():
            return lm
    raise UnknownLandmark(name, [lm.name for lm in landmarks])


class LandmarkStore:
    """Landmarks in a sqlite file: list, add, remove and resolve by name or alias."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._write() as con:
            con.execute("create table if not exists landmarks(name text primary key, x real not null, "
                        "y real not null, aliases text not null)")
            con.execute("create table if not exists landmark_keys(key text primary key, name text not null)")

    @classmethod
    def from_home(cls, home: Home, path: Path | str, reset: bool = False) -> LandmarkStore:
        """A store seeded with the home's landmarks when it is empty (or always, with ``reset``).

        Seeding only an empty store keeps the user's additions and removals across runs; ``reset`` replaces
        whatever the file held by the home's landmarks."""
        store = cls(path)
        with store._write() as con:
            if reset:
                con.execute("delete from landmarks")
                con.execute("delete from landmark_keys")
            if con.execute("select count(*) from landmarks").fetchone()[0] == 0:
                for lm in home.landmarks:
                    store._insert(con, lm)
        return store

    # ------------------------------------------------------------------ sqlite plumbing

    def _connect(self) -> sqlite3.Connection:
        con = sqlite3.connect(self.path, timeout=10.0, isolation_level=None)
        return con

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One write transaction: committed on success, rolled back on any exception."""
        con = self._connect()
        try:
            con.execute("begin immediate")
            try:
                yield con
            except BaseException:
                con.execute("rollback")
                raise
            con.execute("commit")
        finally:
            con.close()

    @staticmethod
    def _insert(con: sqlite3.Connection, lm: Landmark) -> None:
        for key in lm.keys():
            row = con.execute("select name from landmark_keys where key = ?", (key,)).fetchone()
            if row is not None:
                raise ValueError(f"Landmark {lm.name!r}: the name or alias matching {key!r} already belongs to "
                                 f"{row[0]!r}; remove that landmark first or choose another name.")
            con.execute("insert into landmark_keys(key, name) values (?, ?)", (key, lm.name))
        con.execute("insert into landmarks(name, x, y, aliases) values (?, ?, ?, ?)",
                    (lm.name, lm.x, lm.y, json.dumps(lm.aliases)))

    # ------------------------------------------------------------------ public API

    def list(self) -> list[Landmark]:
        """Every landmark, sorted by name."""
        con = self._connect()
        try:
            rows = con.execute("select name, x, y, aliases from landmarks order by name").fetchall()
        finally:
            con.close()
        return [Landmark(name=n, x=x, y=y, aliases=json.loads(a)) for n, x, y, a in rows]

    def add(self, name: str, x: float, y: float, aliases: list[str] | None = None) -> Landmark:
        """Add a landmark; ``ValueError`` when its name or an alias matches another landmark's."""
        lm = Landmark(name=name, x=x, y=y, aliases=list(aliases or []))
        with self._write() as con:
            self._insert(con, lm)
        return lm

    def remove(self, name: str) -> Landmark:
        """Remove the landmark a name or alias resolves to and return it; ``UnknownLandmark`` if none does."""
        lm = self.resolve(name)
        with self._write() as con:
            if con.execute("delete from landmarks where name = ?", (lm.name,)).rowcount == 0:
                raise UnknownLandmark(name, [n for (n,) in con.execute("select name from landmarks")])
            con.execute("delete from landmark_keys where name = ?", (lm.name,))
        return lm

    def resolve(self, name: str) -> Landmark:
        """The landmark a name or alias names (case/space-insensitive); ``UnknownLandmark`` otherwise."""
        con = self._connect()
        try:
            row = con.execute("select l.name, l.x, l.y, l.aliases from landmark_keys k join landmarks l "
                              "on l.name = k.name where k.key = ?", (landmark_key(name),)).fetchone()
            if row is None:
                raise UnknownLandmark(name, [n for (n,) in con.execute("select name from landmarks")])
        finally:
            con.close()
        return Landmark(name=row[0], x=row[1], y=row[2], aliases=json.loads(row[3]))
