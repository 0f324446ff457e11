"""Durability: concurrent writers lose nothing, a killed writer leaves whole transactions, a killed build leaves
the previous artifacts serving (small sizes; the full figures are ``nutri-atlas bench safety``'s)."""
from __future__ import annotations

import multiprocessing as mp
import os
from pathlib import Path

import numpy as np
import pytest

from evaluation import durability
from runtime.artifacts import EmbeddingIndex, atomic_path, serving_path, sweep_orphans
from runtime.memory import MemoryStore


def test_concurrent_writers_lose_no_update(tmp_path):
    r = durability.concurrent_writers(tmp_path / "memory.sqlite", writers=4, ops_per_writer=500, seed=1)
    assert r["ops"] == 2000
    assert r["acknowledged"] == 2000 and r["refused"] == 0
    assert r["lost_updates"] == 0 and r["phantom_updates"] == 0
    assert r["integrity_check"] == "ok"


def test_killed_writer_leaves_whole_transactions(tmp_path):
    r = durability.killed_writers(tmp_path / "memory.sqlite", kills=5, seed=2, max_delay_s=0.2)
    assert r["kills"] == 5 and r["transactions_committed"] > 0
    assert r["lost_acknowledged"] == 0 and r["unexplained_commits"] == 0
    assert r["corrupt_reads"] == 0 and r["partial_records"] == 0


@pytest.fixture()
def small_home(tmp_path, encoder):
    return durability.fixture_home(tmp_path / "home", encoder)


def test_killed_build_leaves_previous_artifacts_serving(small_home):
    r = durability.killed_builds(small_home, kills_per_point=1, seed=3, max_delay_s=0.2)
    assert r["kills"] == 7                  # index: 3 kill points; recipe and knowledge-base files: 2
    assert r["load_failures"] == 0
    for name, fig in r["artifacts"].items():
        assert fig["runtime_loads"] == fig["kills"], name
        assert fig["previous_served"] >= 1, name          # the "before rename" kill leaves the old copy
        assert fig["orphans_after_next_write"] == 0, name
        assert fig["runtime_loads_after_next_write"] == 1, name


def _index(n: int, value: float) -> EmbeddingIndex:
    return EmbeddingIndex.build([f"id{i}" for i in range(n)], np.full((n, 4), value, np.float32), kind="test")


def test_index_readable_between_the_two_renames(tmp_path):
    """The state a writer killed after moving the old folder aside leaves: the loader reads the old folder."""
    folder = tmp_path / "artifacts" / "idx"
    _index(3, 1.0).save(folder)
    folder.rename(folder.with_name(".idx.previous"))      # what the first rename of a swap does
    assert serving_path(folder).name == ".idx.previous"
    assert EmbeddingIndex.load(folder).ids == ["id0", "id1", "id2"]
    _index(5, 2.0).save(folder)                            # the next write completes the swap
    assert EmbeddingIndex.load(folder).ids == [f"id{i}" for i in range(5)]
    assert not folder.with_name(".idx.previous").exists()


def test_failed_folder_write_keeps_previous(tmp_path):
    folder = tmp_path / "idx"
    _index(3, 1.0).save(folder)
    with pytest.raises(RuntimeError):
        with atomic_path(folder) as tmp:
            tmp.mkdir()
            (tmp / "embeddings.npy").write_bytes(b"half")
            raise RuntimeError("killed")
    assert EmbeddingIndex.load(folder).ids == ["id0", "id1", "id2"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["idx"]


def test_sweep_removes_only_dead_writers_copies(tmp_path):
    final = tmp_path / "kb.duckdb"
    dead = mp.get_context("spawn").Process(target=os.getpid)
    dead.start()
    dead.join()
    stale = tmp_path / f".kb.duckdb.{dead.pid}.abc.duckdb.tmp"
    live = tmp_path / f".kb.duckdb.{os.getppid()}.def.duckdb.tmp"
    for p in (stale, live, Path(f"{stale}.wal")):
        p.write_text("x")
    removed = sweep_orphans(final)
    assert sorted(p.name for p in removed) == sorted([stale.name, f"{stale.name}.wal"])
    assert live.exists()


def _forked_child(store: MemoryStore, n: int) -> None:
    for _ in range(n):
        store.record_offers("forked", ["sr:01"])


def test_store_opened_before_fork_reconnects_in_the_child(tmp_path):
    store = MemoryStore(tmp_path / "memory.sqlite")
    store.record_offers("forked", ["sr:01"])               # the parent's connection exists before the fork
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_forked_child, args=(store, 50)) for _ in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    assert all(p.exitcode == 0 for p in procs)
    assert store.counts("forked", "sr:01") == (151, 0)
