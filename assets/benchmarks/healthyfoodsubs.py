"""Wires the HealthyFoodSubs harness to the graph builder and the GATv2 trainer (Dagster-free).

Two ways to run the protocol: :func:`run_healthyfoodsubs` runs every split in one process (one report), and
:func:`run_healthyfoodsubs_split` runs one split seed and writes its own report under
``reports/healthyfoodsubs_splits/`` (the partitioned asset, one run per split); :func:`merge_split_reports`
merges those into ``reports/healthyfoodsubs.json``, the same file and keys the one-process run writes.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from assets.graph import build, gat
from evaluation.healthyfoodsubs import (SubsConfig, Vocabulary, file_checksum, load_categories, make_vocabulary,
                                        merge_reports, run_splits)
from runtime.artifacts import FOOD_INDEX_NAME, EmbeddingIndex, write_json
from runtime.config import RECIPE_DB, HomeLayout
from runtime.kb import kb_checksum

REPORT = "healthyfoodsubs.json"
SPLIT_DIR = "healthyfoodsubs_splits"

EpochHook = Callable[[int, dict], None]


def split_report_path(layout: HomeLayout, seed: int, report_dir: str | Path | None = None) -> Path:
    """Where the report of split seed ``seed`` goes: ``<report_dir>/seed_<seed>.json``, by default under
    ``reports/healthyfoodsubs_splits/``."""
    return (Path(report_dir) if report_dir else layout.reports / SPLIT_DIR) / f"seed_{seed}.json"


@dataclass
class Prepared:
    """What every split shares: the pairs, the ranked vocabulary and the graph tables (read once)."""

    pairs: object
    vocab: Vocabulary
    tables: build.GraphTables
    food_cat: object
    text_model: str | None
    kb_checksum: str


def prepare(cfg: SubsConfig, layout: HomeLayout, spec: build.GraphSpec = build.GraphSpec()) -> Prepared:
    """Read the pairs (as KB ids), the SR categories, the text index and the graph tables."""
    pairs = build.load_substitution_pairs(Path(cfg.pairs_path), layout.kb_path)
    categories = load_categories(Path(cfg.categories_path))
    text = EmbeddingIndex.load(layout.index_dir(FOOD_INDEX_NAME))
    vocab = make_vocabulary(categories, text.ids, text.vectors)
    tables = build.read_graph_tables(layout.kb_path, layout.root / RECIPE_DB, spec)
    food_cat = build.food_categories(layout.kb_path, tables.foods)
    return Prepared(pairs, vocab, tables, food_cat, text.manifest.get("model"), kb_checksum(layout.kb_path))


def _trainer(cfg: SubsConfig, prep: Prepared, progress: bool, device: str | None, threads: int | None,
             on_epoch: EpochHook | None):
    def train_split(train, test, seed):
        graph = build.build_graph(prep.tables, train)
        build.check_graph(graph, {"food": len(prep.tables.foods)})
        if not build.test_pairs_absent(graph, test):
            raise AssertionError(f"split {seed}: a test pair is a training edge")
        result = gat.train_gat(graph, gat.GATConfig(epochs=cfg.epochs, seed=seed, threads=threads),
                               food_category=prep.food_cat, on_epoch=on_epoch, progress=progress, device=device)
        if not gat.finite(result):
            raise FloatingPointError(f"split {seed}: non-finite GAT weights or embeddings")
        return result.embeddings["food"], prep.tables.foods, result.metrics

    return train_split


def _finish(report: dict, cfg: SubsConfig, prep: Prepared, spec: build.GraphSpec) -> dict:
    report.update(pairs=len(prep.pairs), pairs_dropped=prep.pairs.attrs.get("dropped", 0),
                  vocabulary=len(prep.vocab.ids),
                  data_checksum=file_checksum(Path(cfg.pairs_path), Path(cfg.categories_path)),
                  text_model=prep.text_model, kb_checksum=prep.kb_checksum,
                  graph_spec={"nutrients": list(prep.tables.nutrients), "max_recipes": spec.max_recipes})
    return report


def run_healthyfoodsubs(cfg: SubsConfig, layout: HomeLayout, spec: build.GraphSpec = build.GraphSpec(),
                        progress: bool = True, device: str | None = None,
                        on_split: Callable[[int, dict], None] | None = None) -> tuple[dict, Path]:
    """Every split in this process: rebuild the graph from the training pairs, retrain, rank, score; write
    ``reports/healthyfoodsubs.json``."""
    prep = prepare(cfg, layout, spec)
    report = _finish(run_splits(cfg, prep.pairs, prep.vocab, _trainer(cfg, prep, progress, device, None, None),
                                on_split=on_split), cfg, prep, spec)
    path = layout.reports / REPORT
    write_json(path, report)
    return report, path


def run_healthyfoodsubs_split(cfg: SubsConfig, seed: int, layout: HomeLayout,
                              spec: build.GraphSpec = build.GraphSpec(), progress: bool = True,
                              device: str | None = None, threads: int | None = None,
                              on_epoch: EpochHook | None = None,
                              report_dir: str | Path | None = None) -> tuple[dict, Path]:
    """One split (seed ``seed``): its own report, mergeable with the others by :func:`merge_split_reports`.

    ``threads`` is torch's thread count for the training (default: every core) and ``on_epoch`` runs after
    each epoch (a :class:`resources.compute.CpuShare` checkpoint when splits train side by side)."""
    one = replace(cfg, splits=1, seed=seed)
    prep = prepare(one, layout, spec)
    report = _finish(run_splits(one, prep.pairs, prep.vocab, _trainer(one, prep, progress, device, threads, on_epoch)),
                     one, prep, spec)
    path = split_report_path(layout, seed, report_dir)
    write_json(path, report)
    return report, path


def merge_split_reports(layout: HomeLayout, seeds: list[int],
                        report_dir: str | Path | None = None) -> tuple[dict, Path]:
    """Merge the per-split reports of ``seeds`` into ``reports/healthyfoodsubs.json``.

    Fails naming the seeds whose report is missing, and refuses reports made on another knowledge base than
    the current one (a split computed before a rebuild is stale: re-run its partition)."""
    missing = [s for s in seeds if not split_report_path(layout, s, report_dir).exists()]
    if missing:
        folder = split_report_path(layout, missing[0], report_dir).parent
        raise FileNotFoundError(f"no HealthyFoodSubs report for split seed(s) {missing} under {folder}; materialize "
                                f"those partitions of healthyfoodsubs_split first (e.g. --partition {missing[0]}).")
    reports = [json.loads(split_report_path(layout, s, report_dir).read_text()) for s in seeds]
    current = kb_checksum(layout.kb_path)
    stale = [s for s, r in zip(seeds, reports) if r.get("kb_checksum") != current]
    if stale:
        raise ValueError(f"HealthyFoodSubs split seed(s) {stale} were computed on another knowledge base than "
                         f"{layout.kb_path} (checksum {current}); re-run those partitions of healthyfoodsubs_split.")
    merged = merge_reports(reports)
    path = layout.reports / REPORT
    write_json(path, merged)
    return merged, path
