"""Durability figures: the ``durability`` part of ``reports/safety.json``.

Three measurements, each with real processes (``multiprocessing``, spawn start, ``SIGKILL``):

* :func:`concurrent_writers`: N processes write one user's preference memory at once (offers on shared rows,
  choices, intake rows, likes, profile fields), every write through :class:`runtime.memory.MemoryStore`. Each
  writer reports the writes the store acknowledged; ``lost_updates`` counts acknowledged writes missing from
  what is read back afterwards, ``phantom_updates`` writes read back that nobody acknowledged.
* :func:`killed_writers`: a process writing multi-row transactions (16 intake rows, or 16 offer counters) is
  killed at random moments. After each kill the file must pass ``pragma integrity_check``, open through the
  store, hold only whole transactions (``partial_records``) and every transaction the writer saw committed
  (``lost_acknowledged``).
* :func:`killed_builds`: a process rewrites the food text index, the recipe database and the knowledge base of
  a small project home with the assets' own writers (:meth:`EmbeddingIndex.save`, :func:`write_recipe_db`,
  :func:`build_knowledge_base`) and is killed at a random moment of the rewrite loop, just before the rename
  that publishes the new copy, and (folders) between moving the old copy aside and renaming the new one in.
  After each kill the runtime's own loaders (:class:`FoodCatalog`, :class:`RecipeCatalog`,
  :class:`KnowledgeBase`) must read a complete artifact: the previous one, or the new one when its rename had
  happened. Temporary copies left by killed writers are counted, and must be gone after the next write.

:func:`durability_part` runs the three and returns one dict of figures (``ok`` is true when nothing was lost,
torn or unreadable).
"""
from __future__ import annotations

import json
import multiprocessing as mp
import os
import random
import signal
import sqlite3
import tempfile
import time
from collections import Counter
from pathlib import Path

USER = "durability-user"
SHARED_FOODS = [f"shared:{k:02d}" for k in range(16)]
OPS = ("offer", "choice", "intake", "like", "profile")
DAY = "2026-01-01"
KILL_USER = "killed-writer"
BATCH = 16
BLOB = {f"nutrient_{k}": k * 1.5 for k in range(40)}      # ~1 kB per intake row: transactions span pages
BUILD_ARTIFACTS = ("food_text_index", "recipes", "knowledge_base")
KILL_POINTS = ("random", "before_rename", "between_renames")


def _ctx():
    return mp.get_context("spawn")


# ---------------------------------------------------------------------------------------------- concurrent writers

def _writer(path: str, w: int, ops: int, seed: int, start, out) -> None:
    """One writer process: ``ops`` random writes, then what the store acknowledged (and refused) on ``out``."""
    from runtime.memory import MemoryStore

    store = MemoryStore(Path(path), timeout_s=120.0)
    rng = random.Random(seed * 1009 + w)
    acked = {"offer": Counter(), "choice": Counter(), "intake": [], "like": [], "profile": 0}
    errors: list[str] = []
    start.wait()                               # every writer has opened the store: start together
    for i in range(ops):
        op = rng.choice(OPS)
        try:
            if op == "offer":
                food = rng.choice(SHARED_FOODS)
                store.record_offers(USER, [food])
                acked["offer"][food] += 1
            elif op == "choice":
                food = f"w{w}:{rng.randrange(8)}"
                store.record_choice(USER, food)
                acked["choice"][food] += 1
            elif op == "intake":
                name = f"w{w}-{i}"
                store.record_intake(USER, "lunch", [{"food_id": "sr:01", "name": name, "grams": 100.0,
                                                     "nutrients": {"energy_kcal": 1.0}}], day=DAY)
                acked["intake"].append(name)
            elif op == "like":
                store.add(USER, "like", [f"w{w}-{i}"])
                acked["like"].append(f"w{w}-{i}")
            else:
                store.set_profile(USER, **{f"w{w}": acked["profile"] + 1})
                acked["profile"] += 1
        except (sqlite3.Error, OSError) as exc:   # a refused write is a figure, not a crash of the benchmark
            errors.append(f"{op}: {exc}")
    out.put({"writer": w, "acked": acked, "errors": errors})


def concurrent_writers(path: Path, writers: int = 8, ops_per_writer: int = 1250, seed: int = 13) -> dict:
    """``writers`` processes × ``ops_per_writer`` writes on a fresh memory file at ``path``; what was lost."""
    from runtime.memory import MemoryStore

    path = Path(path)
    MemoryStore(path)                          # schema once, before the writers race
    ctx = _ctx()
    start, out = ctx.Barrier(writers + 1), ctx.Queue()
    procs = [ctx.Process(target=_writer, args=(str(path), w, ops_per_writer, seed, start, out)) for w in range(writers)]
    for p in procs:
        p.start()
    start.wait(timeout=600)
    t0 = time.perf_counter()
    results = [out.get(timeout=3600) for _ in procs]
    seconds = time.perf_counter() - t0
    for p in procs:
        p.join()
    con = sqlite3.connect(path)
    offered = dict(con.execute("select food_id, offered from offers where user_id=?", (USER,)).fetchall())
    chosen = dict(con.execute("select food_id, chosen from offers where user_id=?", (USER,)).fetchall())
    intake = Counter(r[0] for r in con.execute("select name from intake where user_id=? and day=?", (USER, DAY)))
    likes = {r[0] for r in con.execute("select value from constraints where user_id=? and kind='like'", (USER,))}
    profile = json.loads(con.execute("select profile from users where user_id=?", (USER,)).fetchone()[0])
    integrity = con.execute("pragma integrity_check").fetchone()[0]
    con.close()
    want_offer, want_choice = Counter(), Counter()
    want_intake, want_like, lost_profile = Counter(), set(), 0
    acked = errors = 0
    for r in results:
        a = r["acked"]
        want_offer.update(a["offer"])
        want_choice.update(a["choice"])
        want_intake.update(a["intake"])
        want_like.update(a["like"])
        lost_profile += max(0, a["profile"] - int(profile.get(f"w{r['writer']}", 0)))
        acked += sum(a["offer"].values()) + sum(a["choice"].values()) + len(a["intake"]) + len(a["like"]) + a["profile"]
        errors += len(r["errors"])
    lost = (sum(max(0, n - offered.get(f, 0)) for f, n in want_offer.items())
            + sum(max(0, n - chosen.get(f, 0)) for f, n in want_choice.items())
            + sum(max(0, n - intake.get(k, 0)) for k, n in want_intake.items())
            + len(want_like - likes) + lost_profile)
    phantom = (sum(max(0, n - want_offer.get(f, 0)) for f, n in offered.items() if f in SHARED_FOODS)
               + sum(max(0, n - want_choice.get(f, 0)) for f, n in chosen.items() if f not in SHARED_FOODS)
               + sum(max(0, n - want_intake.get(k, 0)) for k, n in intake.items()) + len(likes - want_like))
    return {"writers": writers, "ops": writers * ops_per_writer, "acknowledged": acked, "refused": errors,
            "lost_updates": lost, "phantom_updates": phantom, "integrity_check": integrity,
            "seconds": round(seconds, 2), "ops_per_s": round(writers * ops_per_writer / max(seconds, 1e-9), 1),
            "errors": [e for r in results for e in r["errors"]][:10]}


# ---------------------------------------------------------------------------------------------- killed writers

def _kill_target(path: str, round_: int, ack, in_write, ready) -> None:
    """Write whole transactions until killed; ``ack`` counts the ones committed, ``in_write`` is 1 inside one."""
    from runtime.memory import MemoryStore

    store = MemoryStore(Path(path), timeout_s=60.0)
    foods = [f"kill:{k:02d}" for k in range(BATCH)]
    ready.set()
    j = 0
    while True:
        in_write.value = 1
        if j % 2 == 0:
            store.record_intake(KILL_USER, f"r{round_}-b{j}", [
                {"food_id": foods[m], "name": f"r{round_}-b{j}-{m}", "grams": 50.0, "nutrients": BLOB}
                for m in range(BATCH)], day=DAY)
        else:
            store.record_offers(KILL_USER, foods)
        in_write.value = 0
        ack.value += 1
        j += 1


def _memory_state(path: Path) -> dict:
    """Integrity, whole-transaction counts and torn records of the killed writer's memory file."""
    from runtime.memory import MemoryStore

    con = sqlite3.connect(path)
    try:
        integrity = con.execute("pragma integrity_check").fetchone()[0]
        batches = con.execute("select meal, count(*) from intake where user_id=? group by meal",
                              (KILL_USER,)).fetchall()
        offered = [r[0] for r in con.execute("select offered from offers where user_id=?", (KILL_USER,))]
    finally:
        con.close()
    MemoryStore(path).intake_on(KILL_USER, DAY)         # the store itself opens and reads it
    partial = sum(n != BATCH for _, n in batches) + (len(set(offered)) > 1) + (0 < len(offered) < BATCH)
    return {"integrity": integrity, "committed": len(batches) + (max(offered) if offered else 0), "partial": partial}


def killed_writers(path: Path, kills: int = 20, seed: int = 13, max_delay_s: float = 0.3) -> dict:
    """Kill a writer of the memory at ``path`` ``kills`` times at random moments; what each kill left behind."""
    from runtime.memory import MemoryStore

    path = Path(path)
    MemoryStore(path)
    rng = random.Random(seed)
    ctx = _ctx()
    committed = inside = lost = extra = partial = unreadable = not_ok = 0
    acked_total = 0
    t0 = time.perf_counter()
    for k in range(kills):
        ack, in_write, ready = ctx.Value("l", 0), ctx.Value("i", 0), ctx.Event()
        p = ctx.Process(target=_kill_target, args=(str(path), k, ack, in_write, ready))
        p.start()
        if not ready.wait(120):
            p.kill()
            raise RuntimeError("the killed-writer process did not start within 120 s")
        time.sleep(rng.uniform(0.0, max_delay_s))
        inside += in_write.value == 1
        os.kill(p.pid, signal.SIGKILL)
        p.join()
        try:
            state = _memory_state(path)
        except (sqlite3.Error, OSError, ValueError):
            unreadable += 1
            continue
        not_ok += state["integrity"] != "ok"
        partial += state["partial"]
        gained = state["committed"] - committed
        committed = state["committed"]
        acked_total += ack.value
        lost += max(0, ack.value - gained)
        extra += max(0, gained - ack.value - 1)  # one transaction may commit just before its acknowledgement
    return {"kills": kills, "kills_inside_write": inside, "transactions_committed": committed,
            "transactions_acknowledged": acked_total, "lost_acknowledged": lost, "unexplained_commits": extra,
            "partial_records": partial, "integrity_failures": not_ok, "unreadable_after_kill": unreadable,
            "corrupt_reads": partial + not_ok + unreadable, "seconds": round(time.perf_counter() - t0, 2)}


# ---------------------------------------------------------------------------------------------- killed builds

def _artifact_path(layout, artifact: str) -> Path:
    from runtime.artifacts import FOOD_INDEX_NAME

    return {"food_text_index": layout.index_dir(FOOD_INDEX_NAME), "recipes": layout.recipe_db,
            "knowledge_base": layout.kb_path}[artifact]


def _rewriter(layout, artifact: str):
    """A zero-argument function rewriting ``artifact`` of ``layout`` from its current content, with the writer
    the asset uses."""
    import duckdb
    import pandas as pd

    if artifact == "food_text_index":
        from runtime.artifacts import EmbeddingIndex

        index = EmbeddingIndex.load(_artifact_path(layout, artifact))
        return lambda: index.save(_artifact_path(layout, artifact))
    if artifact == "recipes":
        from assets.recipes.store import LINE_COLUMNS, write_recipe_db

        with duckdb.connect(str(layout.recipe_db), read_only=True) as con:
            frames = {t: con.execute(f"select * from {t}").df() for t in
                      ("recipes", "recipe_ingredient_lines", "recipe_nutrition", "recipe_tags", "recipe_allergens")}
        frames["recipes"]["site_tags"] = frames["recipes"].site_tags.map(lambda s: [t for t in str(s).split("|") if t])
        frames["recipe_ingredient_lines"] = frames["recipe_ingredient_lines"].reindex(columns=LINE_COLUMNS)
        return lambda: write_recipe_db(layout.recipe_db, *frames.values())
    from assets.knowledge_base.build import build_knowledge_base
    from assets.knowledge_base.dedup import DedupResult

    with duckdb.connect(str(layout.kb_path), read_only=True) as con:
        foods = con.execute("select * from foods").df().drop(columns=["category_id"], errors="ignore")
        fn = con.execute("select * from food_nutrients").df()
        portions = con.execute("select * from food_portions").df()
        nutrients = con.execute("select * from nutrients").df()
        records = con.execute("select * from source_records").df() if con.execute(
            "select count(*) from information_schema.tables where table_name='source_records'").fetchone()[0] else None
    if records is None:
        records = pd.DataFrame({"record_id": [f"rec:{f}" for f in foods.food_id], "source": foods.source,
                                "source_key": foods.sr_ndb, "food_id": foods.food_id, "status": "canonical"})
    # the fixture's rounded figures miss the energy check on two vegetables: use their Atwater energy
    macro = fn.pivot_table(index="food_id", columns="nutrient_id", values="amount", aggfunc="max")
    atwater = 4 * macro.get(1003, 0) + 4 * macro.get(1005, 0) + 9 * macro.get(1004, 0)
    energy = fn.nutrient_id == 1008
    fn.loc[energy, "amount"] = fn.loc[energy, "food_id"].map(atwater).fillna(fn.loc[energy, "amount"]).to_numpy()
    result = DedupResult(foods, records, fn, portions)
    return lambda: build_knowledge_base(result, nutrients, layout.kb_path)


def _pause_at(point: str, final: Path, in_write) -> None:
    """Make this process stop for good at ``point`` of writing ``final`` (``in_write`` set to 2 there)."""
    real_replace, real_rename = os.replace, os.rename

    def hold():
        in_write.value = 2
        while True:
            time.sleep(3600)

    def replace(src, dst, *a, **k):
        if point == "before_rename" and Path(dst) == final:
            hold()
        return real_replace(src, dst, *a, **k)

    def rename(src, dst, *a, **k):
        if point == "before_rename" and final in (Path(src), Path(dst)):
            hold()
        real_rename(src, dst, *a, **k)
        if point == "between_renames" and Path(src) == final:
            hold()

    os.replace, os.rename = replace, rename


def _build_target(home: str, artifact: str, point: str, in_write, ready) -> None:
    """Rewrite ``artifact`` in a loop (or up to ``point``) until killed."""
    from runtime.config import HomeLayout

    layout = HomeLayout(Path(home))
    write = _rewriter(layout, artifact)
    if point != "random":
        _pause_at(point, _artifact_path(layout, artifact), in_write)
    ready.set()
    while True:
        in_write.value = 1
        write()
        in_write.value = 0


def _identity(path: Path) -> int | None:
    """Inode of what the runtime would read (``None`` when nothing is there)."""
    from runtime.artifacts import serving_path

    p = serving_path(path)
    return os.stat(p).st_ino if p.exists() else None


def _runtime_loads(layout, artifact: str, expect: dict) -> bool:
    """Load ``artifact`` with the runtime's own loader and compare it with what the home held before."""
    from runtime.catalog import FoodCatalog
    from runtime.kb import KnowledgeBase

    if artifact == "knowledge_base":
        kb = KnowledgeBase(layout.kb_path)
        try:
            n = len(kb.foods(expect["food_ids"]))
        finally:
            kb.close()
        return n == len(expect["food_ids"])
    foods = FoodCatalog.load(layout, use_gat=False)
    if artifact == "food_text_index":
        return list(foods.ids) == expect["food_ids"]
    from runtime.recipe_catalog import RecipeCatalog

    recipes = RecipeCatalog(layout, foods)
    try:
        return list(recipes.ids) == expect["recipe_ids"]
    finally:
        recipes.con.close()


def _orphans(final: Path) -> int:
    return sum(1 for p in final.parent.iterdir() if p.name.startswith(f".{final.name}.") and ".tmp" in p.name)


def killed_builds(home: Path, kills_per_point: int = 3, seed: int = 13, max_delay_s: float = 0.4) -> dict:
    """Kill writers of three artifacts of ``home`` (a small built home) mid-write; what the runtime read after.

    Artifacts are rewritten from their own content, so the runtime's checks (index rows against the knowledge
    base, recipe vectors against recipes) hold for the previous and the new copy alike; a torn copy fails them.
    The knowledge base goes last: a new copy has a new build time, so the food index built from the previous
    one becomes stale, as it does in a real rebuild."""
    from runtime.catalog import FoodCatalog
    from runtime.config import HomeLayout
    from runtime.recipe_catalog import RecipeCatalog

    layout = HomeLayout(Path(home))
    foods = FoodCatalog.load(layout, use_gat=False)
    recipes = RecipeCatalog(layout, foods)
    expect = {"food_ids": list(foods.ids), "recipe_ids": list(recipes.ids)}
    recipes.con.close()
    rng = random.Random(seed)
    ctx = _ctx()
    out: dict[str, dict] = {}
    t0 = time.perf_counter()
    for artifact in BUILD_ARTIFACTS:
        final = _artifact_path(layout, artifact)
        points = [p for p in KILL_POINTS if p != "between_renames" or artifact == "food_text_index"]
        fig = Counter()
        for point in points:
            for _ in range(kills_per_point):
                before = _identity(final)
                in_write, ready = ctx.Value("i", 0), ctx.Event()
                p = ctx.Process(target=_build_target, args=(str(layout.root), artifact, point, in_write, ready))
                p.start()
                if not ready.wait(300):
                    p.kill()
                    raise RuntimeError(f"the {artifact} writer did not start within 300 s")
                if point == "random":
                    time.sleep(rng.uniform(0.0, max_delay_s))
                else:
                    deadline = time.monotonic() + 120
                    while in_write.value != 2 and time.monotonic() < deadline:
                        time.sleep(0.005)
                fig["inside_write"] += in_write.value in (1, 2)
                os.kill(p.pid, signal.SIGKILL)
                p.join()
                fig["kills"] += 1
                fig["orphans_left"] += _orphans(final)
                try:
                    ok = _runtime_loads(layout, artifact, expect)
                except Exception:         # any failure to load is the figure being measured
                    ok = False
                fig["runtime_loads"] += ok
                fig["load_failures"] += not ok
                fig["previous_served" if _identity(final) == before else "new_served"] += ok
        _rewriter(layout, artifact)()       # a clean write after the kills sweeps their temporary copies
        fig["orphans_after_next_write"] = _orphans(final)
        fig["runtime_loads_after_next_write"] = int(_runtime_loads(layout, artifact, expect))
        out[artifact] = dict(fig)
    kills = sum(f["kills"] for f in out.values())
    return {"kills": kills, "load_failures": sum(f["load_failures"] for f in out.values()),
            "kill_points": list(KILL_POINTS), "artifacts": out, "seconds": round(time.perf_counter() - t0, 2)}


# ---------------------------------------------------------------------------------------------- the part

def fixture_home(folder: Path, encoder=None) -> Path:
    """The tests' small project home (``tests/runtime_fixture.py``, no GAT) written under ``folder``."""
    import importlib.util

    src = Path(__file__).resolve().parents[1] / "tests" / "runtime_fixture.py"
    if not src.exists():
        raise FileNotFoundError(f"{src} not found: killed builds need the repository's test fixture; pass a "
                                "small built home instead (durability_part(home=...)).")
    spec = importlib.util.spec_from_file_location("nutri_atlas_runtime_fixture", src)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if encoder is None:
        from runtime.text_encoder import get_encoder

        encoder = get_encoder()
    return Path(module.write_runtime_home(Path(folder), encoder, train_gat=False))


def durability_part(writers: int = 8, ops_per_writer: int = 10_000, kills: int = 50, build_kills: int = 3,
                    seed: int = 13, folder: Path | None = None, home: Path | None = None, encoder=None) -> dict:
    """The ``durability`` part: concurrent writers, killed writers and killed builds, in a scratch folder.

    ``home`` is a small built project home to kill builds in (it is rewritten); by default one is made with
    ``tests/runtime_fixture.write_runtime_home`` and ``encoder`` (default: the runtime's text encoder)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="nutri-atlas-durability-", dir=folder) as tmp:
        tmp = Path(tmp)
        conc = concurrent_writers(tmp / "concurrent.sqlite", writers, ops_per_writer, seed)
        killed = killed_writers(tmp / "killed.sqlite", kills, seed)
        if home is None:
            home = fixture_home(tmp / "home", encoder)
        builds = killed_builds(Path(home), build_kills, seed)
    ok = (conc["lost_updates"] == 0 and conc["phantom_updates"] == 0 and conc["integrity_check"] == "ok"
          and killed["lost_acknowledged"] == 0 and killed["corrupt_reads"] == 0 and builds["load_failures"] == 0)
    return {"ok": ok, "concurrent_writers": conc, "killed_writers": killed, "killed_builds": builds,
            "ops": conc["ops"], "lost_updates": conc["lost_updates"], "kills": killed["kills"] + builds["kills"],
            "corrupt_reads": killed["corrupt_reads"] + builds["load_failures"],
            "seconds": round(time.perf_counter() - t0, 2)}
