"""Persistent memories in one SQLite file under the project home (``memory.sqlite``).

* **Preference memory**, per user: profile, allergies, restrictions, likes and dislikes, intake history, and
  offered/chosen counts per food giving ``p = chosen / offered`` (0.5 when never offered).
* **Food-accessibility store**: items seen in the home (a robot's detections or typed by a user) with location
  and time, grounded to KB foods. Items belong to a *session* (an agent episode, :meth:`MemoryStore.start_session`)
  or to no session (typed by a user: ``nutri-atlas pantry add``, ``POST /food-access``). A session starts empty
  and sees only its own items; the items of every session are kept (``history``, ``sessions``), so what the
  robot saw in an episode can be queried later. Which session a call reads is its ``session`` argument, else the
  session made active in this thread by ``with store.scoped(session_id):`` (how the agent makes
  ``Assistant.recommend`` read the episode's food access), else the items of no session.

Every write is one ``BEGIN IMMEDIATE`` transaction and counters are incremented in SQL
(``offered = offered + 1``), so concurrent writers — threads or processes — lose no update. WAL journaling lets
readers proceed while one writer holds the lock; a busy database is waited on (``busy_timeout``) and the
transaction start retried until ``timeout_s``. A process killed mid-write leaves the file as of its last commit
(SQLite's journal rolls the torn transaction back). A connection is never used across ``fork``: a child process
opens its own (``evaluation.durability`` measures all three).

Over 250 lines because every store shares one SQLite file and one transaction helper; splitting them would duplicate that.
"""
from __future__ import annotations

import json
import os
import sqlite3
import threading
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterator

from runtime.allergens import normalize_allergies
from runtime.config import HomeLayout

MEMORY_DB = "memory.sqlite"
KINDS = ("allergy", "restriction", "like", "dislike")

SCHEMA = """
create table if not exists users (user_id text primary key, profile text not null default '{}',
                                  created_at text not null);
create table if not exists constraints (user_id text not null, kind text not null, value text not null,
                                        primary key (user_id, kind, value));
create table if not exists intake (id integer primary key autoincrement, user_id text not null, at text not null,
                                   day text not null, meal text, food_id text, name text, grams real,
                                   nutrients text not null default '{}');
create index if not exists intake_user_day on intake(user_id, day);
create table if not exists offers (user_id text not null, food_id text not null, offered integer not null default 0,
                                   chosen integer not null default 0, primary key (user_id, food_id));
create table if not exists pantry (item_id integer primary key autoincrement, name text not null, food_id text,
                                   food_name text, confidence real, location text, seen_at text not null,
                                   source text not null, present integer not null default 1);
create index if not exists pantry_present on pantry(present);
create table if not exists food_access_sessions (session_id text primary key, started_at text not null,
                                                 label text);
"""
# added after the first release: a pantry row's session (NULL: typed by a user, outside any agent session)
MIGRATIONS = [("pantry", "session", "alter table pantry add column session text")]
ALL_SESSIONS = "*"          # ``history(session=ALL_SESSIONS)``: every item of every session and of none
_ACTIVE = object()          # default ``session`` argument: the thread's active session (see ``scoped``)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


@dataclass
class UserPrefs:
    """One user's stored constraints and profile."""

    user_id: str
    profile: dict = field(default_factory=dict)
    allergies: set[str] = field(default_factory=set)
    restrictions: set[str] = field(default_factory=set)
    likes: set[str] = field(default_factory=set)
    dislikes: set[str] = field(default_factory=set)

    def to_dict(self) -> dict:
        return {"user_id": self.user_id, "profile": self.profile, "allergies": sorted(self.allergies),
                "restrictions": sorted(self.restrictions), "likes": sorted(self.likes),
                "dislikes": sorted(self.dislikes)}


class MemoryStore:
    """Preference memory and food-accessibility store over one SQLite file (thread- and process-safe)."""

    def __init__(self, path: Path | None = None, timeout_s: float = 30.0) -> None:
        self.path = Path(path) if path else HomeLayout.default().root / MEMORY_DB
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.timeout_s = timeout_s
        self._local = threading.local()
        con = self._con()
        self._retry(lambda: con.executescript(SCHEMA))
        for table, column, ddl in MIGRATIONS:
            if column not in {r[1] for r in con.execute(f"pragma table_info({table})")}:
                try:
                    con.execute(ddl)
                except sqlite3.OperationalError as exc:     # another process added it first
                    if "duplicate column" not in str(exc):
                        raise
        con.execute("create index if not exists pantry_session on pantry(session, present)")

    def _con(self) -> sqlite3.Connection:
        """This thread's connection (a new one in a forked child: SQLite connections must not cross ``fork``)."""
        con = getattr(self._local, "con", None)
        if con is None or self._local.pid != os.getpid():
            con = sqlite3.connect(self.path, timeout=self.timeout_s, isolation_level=None, check_same_thread=True)
            con.execute(f"pragma busy_timeout={int(self.timeout_s * 1000)}")
            self._retry(lambda: con.execute("pragma journal_mode=wal"))
            # WAL + NORMAL: a killed process loses nothing committed; only a power cut may lose the last commits
            con.execute("pragma synchronous=normal")
            self._local.con, self._local.pid = con, os.getpid()
        return con

    def _retry(self, step):
        """Run ``step`` until it gets past a busy or locked database, for at most ``timeout_s``."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            try:
                return step()
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) and "busy" not in str(exc) or time.monotonic() > deadline:
                    raise
                time.sleep(0.005)

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """One write transaction (``BEGIN IMMEDIATE`` takes the write lock up front; retried while busy)."""
        con = self._con()
        self._retry(lambda: con.execute("begin immediate"))
        try:
            yield con
            self._retry(lambda: con.execute("commit"))
        except BaseException:
            if con.in_transaction:
                con.execute("rollback")
            raise

    # ------------------------------------------------------------------ users and constraints

    def _ensure_user(self, con: sqlite3.Connection, user: str) -> None:
        if not user or len(user) > 128:
            raise ValueError("user id must be 1-128 characters")
        con.execute("insert or ignore into users(user_id, created_at) values (?, ?)", (user, _now()))

    def set_profile(self, user: str, **fields) -> dict:
        """Merge ``fields`` into the stored profile (``None`` values are ignored)."""
        with self._tx() as con:
            self._ensure_user(con, user)
            cur = json.loads(con.execute("select profile from users where user_id=?", (user,)).fetchone()[0])
            cur.update({k: v for k, v in fields.items() if v is not None})
            con.execute("update users set profile=? where user_id=?", (json.dumps(cur), user))
        return cur

    def add(self, user: str, kind: str, values) -> None:
        """Add allergies / restrictions / likes / dislikes (allergies are normalized and validated)."""
        if kind not in KINDS:
            raise ValueError(f"Unknown preference kind {kind!r}; use one of {KINDS}")
        vals = sorted(normalize_allergies(values)) if kind == "allergy" else \
            [str(v).strip().lower() for v in values if str(v).strip()]
        with self._tx() as con:
            self._ensure_user(con, user)
            con.executemany("insert or ignore into constraints values (?, ?, ?)", [(user, kind, v) for v in vals])

    def remove(self, user: str, kind: str, values) -> None:
        vals = sorted(normalize_allergies(values)) if kind == "allergy" else [str(v).strip().lower() for v in values]
        with self._tx() as con:
            con.executemany("delete from constraints where user_id=? and kind=? and value=?",
                            [(user, kind, v) for v in vals])

    def user(self, user: str) -> UserPrefs:
        con = self._con()
        row = con.execute("select profile from users where user_id=?", (user,)).fetchone()
        prefs = UserPrefs(user, json.loads(row[0]) if row else {})
        for kind, value in con.execute("select kind, value from constraints where user_id=?", (user,)):
            {"allergy": prefs.allergies, "restriction": prefs.restrictions, "like": prefs.likes,
             "dislike": prefs.dislikes}[kind].add(value)
        return prefs

    # ------------------------------------------------------------------ intake

    def record_intake(self, user: str, meal: str | None, items: list[dict], day: str | None = None) -> None:
        """Store grounded items (``food_id``, ``name``, ``grams``, ``nutrients``) eaten at ``meal``."""
        day = day or datetime.now(timezone.utc).date().isoformat()
        with self._tx() as con:
            self._ensure_user(con, user)
            con.executemany("insert into intake(user_id, at, day, meal, food_id, name, grams, nutrients) "
                            "values (?, ?, ?, ?, ?, ?, ?, ?)",
                            [(user, _now(), day, meal, it.get("food_id"), it.get("name"), it.get("grams"),
                              json.dumps(it.get("nutrients", {}))) for it in items])

    def intake_on(self, user: str, day: str | None = None) -> tuple[dict[str, float], list[str]]:
        """Summed nutrients and the meals recorded on ``day`` (default today, UTC)."""
        day = day or datetime.now(timezone.utc).date().isoformat()
        tot: dict[str, float] = {}
        meals: list[str] = []
        for meal, nut in self._con().execute("select meal, nutrients from intake where user_id=? and day=?", (user, day)):
            for k, v in json.loads(nut).items():
                tot[k] = tot.get(k, 0.0) + float(v)
            if meal and meal not in meals:
                meals.append(meal)
        return tot, meals

    # ------------------------------------------------------------------ offered / chosen

    def record_offers(self, user: str, food_ids: list[str]) -> None:
        with self._tx() as con:
            self._ensure_user(con, user)
            con.executemany("insert into offers(user_id, food_id, offered) values (?, ?, 1) on conflict(user_id, food_id) "
                            "do update set offered = offered + 1", [(user, f) for f in food_ids])

    def record_choice(self, user: str, food_id: str) -> None:
        """The user picked ``food_id`` (counted as offered too if it never was)."""
        with self._tx() as con:
            self._ensure_user(con, user)
            con.execute("insert into offers(user_id, food_id, offered, chosen) values (?, ?, 1, 1) "
                        "on conflict(user_id, food_id) do update set chosen = chosen + 1, "
                        "offered = max(offered, chosen + 1)", (user, food_id))

    def preferences(self, user: str) -> dict[str, float]:
        """``p = chosen / offered`` for every food offered to ``user`` (absent foods: 0.5, see ``preference``)."""
        return {f: c / o for f, o, c in self._con().execute(
            "select food_id, offered, chosen from offers where user_id=? and offered > 0", (user,))}

    def preference(self, user: str, food_ids: list[str]) -> dict[str, float]:
        """``p = chosen / offered`` per food, 0.5 when never offered."""
        known = self.preferences(user)
        return {f: known.get(f, 0.5) for f in food_ids}

    def counts(self, user: str, food_id: str) -> tuple[int, int]:
        row = self._con().execute("select offered, chosen from offers where user_id=? and food_id=?",
                                  (user, food_id)).fetchone()
        return (int(row[0]), int(row[1])) if row else (0, 0)

    # ------------------------------------------------------------------ food accessibility

    def start_session(self, label: str | None = None) -> str:
        """Open a new, empty food-access session and return its id (``label``: e.g. the home and user)."""
        session = uuid.uuid4().hex
        with self._tx() as con:
            con.execute("insert into food_access_sessions(session_id, started_at, label) values (?, ?, ?)",
                        (session, _now(), (label or "")[:200] or None))
        return session

    @contextmanager
    def scoped(self, session: str | None) -> Iterator[None]:
        """Within the block, calls in this thread that name no session read and write ``session``."""
        before = getattr(self._local, "session", None)
        self._local.session = session
        try:
            yield
        finally:
            self._local.session = before

    def _session(self, session) -> str | None:
        return getattr(self._local, "session", None) if session is _ACTIVE else session

    @staticmethod
    def _where_session(session: str | None) -> tuple[str, tuple]:
        return ("session is null", ()) if session is None else ("session = ?", (session,))

    def sessions(self) -> list[dict]:
        """Every food-access session, newest first, with how many items it stored and how many are present."""
        rows = self._con().execute(
            "select s.session_id, s.started_at, s.label, count(p.item_id), coalesce(sum(p.present), 0) "
            "from food_access_sessions s left join pantry p on p.session = s.session_id "
            "group by s.session_id order by s.started_at desc, s.rowid desc")
        return [{"session": sid, "started_at": at, "label": label, "items": int(n), "present": int(k)}
                for sid, at, label, n, k in rows]

    def observe(self, name: str, food_id: str | None, food_name: str | None = None, confidence: float | None = None,
                location: str | None = None, source: str = "user", session=_ACTIVE,
                seen_at: str | None = None) -> int:
        """Record an item seen in the home (in ``session``, default the active one); returns its item id."""
        if not name or len(name) > 200:
            raise ValueError("item name must be 1-200 characters")
        session = self._session(session)
        with self._tx() as con:
            cur = con.execute("insert into pantry(name, food_id, food_name, confidence, location, seen_at, source, "
                              "session) values (?, ?, ?, ?, ?, ?, ?, ?)",
                              (name, food_id, food_name, confidence, location, seen_at or _now(), source, session))
            return int(cur.lastrowid)

    def touch(self, item_id: int, seen_at: str | None = None) -> bool:
        """Mark a present item as seen again (now, or at ``seen_at``)."""
        with self._tx() as con:
            return con.execute("update pantry set seen_at=? where item_id=? and present=1",
                               (seen_at or _now(), item_id)).rowcount > 0

    def remove_item(self, item_id: int) -> bool:
        with self._tx() as con:
            return con.execute("update pantry set present=0 where item_id=? and present=1", (item_id,)).rowcount > 0

    _COLS = ["item_id", "name", "food_id", "food_name", "confidence", "location", "seen_at", "source"]

    def available(self, session=_ACTIVE) -> list[dict]:
        """Items currently present in ``session`` (default the active one, else the items of no session),
        newest first."""
        where, params = self._where_session(self._session(session))
        rows = self._con().execute(f"select {', '.join(self._COLS)} from pantry where present=1 and {where} "
                                   "order by seen_at desc, item_id desc", params)
        return [dict(zip(self._COLS, r)) for r in rows]

    def available_food_ids(self, session=_ACTIVE) -> set[str]:
        """Food ids present in ``session`` (default the active one, else the items of no session)."""
        where, params = self._where_session(self._session(session))
        return {r[0] for r in self._con().execute(
            f"select distinct food_id from pantry where present=1 and food_id is not null and {where}", params)}

    def history(self, session=_ACTIVE) -> list[dict]:
        """Every item of ``session`` ever stored, removed ones included (``present`` 0), oldest first;
        ``ALL_SESSIONS`` for all of them (each with its ``session``)."""
        session = self._session(session)
        cols = [*self._COLS, "present", "session"]
        if session == ALL_SESSIONS:
            where, params = "1 = 1", ()
        else:
            where, params = self._where_session(session)
        rows = self._con().execute(f"select {', '.join(cols)} from pantry where {where} order by item_id", params)
        return [dict(zip(cols, r)) for r in rows]
