"""Wires the HealthyFoodSubs harness to the graph builder and the GATv2 trainer (Dagster-free)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from assets.graph import build, gat
from evaluation.healthyfoodsubs import SubsConfig, file_checksum, load_categories, make_vocabulary, run_splits
from runtime.artifacts import FOOD_INDEX_NAME, EmbeddingIndex, write_json
from runtime.config import HomeLayout
from runtime.config import RECIPE_DB

REPORT = "healthyfoodsubs.json"


def run_healthyfoodsubs(cfg: SubsConfig, layout: HomeLayout, spec: build.GraphSpec = build.GraphSpec(),
                        progress: bool = True, device: str | None = None,
                        on_split: Callable[[int, dict], None] | None = None) -> tuple[dict, Path]:
    """Every split: rebuild the graph from the training pairs, retrain, rank, score; write the report."""
    pairs = build.load_substitution_pairs(Path(cfg.pairs_path), layout.kb_path)
    categories = load_categories(Path(cfg.categories_path))
    text = EmbeddingIndex.load(layout.index_dir(FOOD_INDEX_NAME))
    vocab = make_vocabulary(categories, text.ids, text.vectors)
    tables = build.read_graph_tables(layout.kb_path, layout.root / RECIPE_DB, spec)
    food_cat = build.food_categories(layout.kb_path, tables.foods)

    def train_split(train, test, seed):
        graph = build.build_graph(tables, train)
        build.check_graph(graph, {"food": len(tables.foods)})
        if not build.test_pairs_absent(graph, test):
            raise AssertionError(f"split {seed}: a test pair is a training edge")
        result = gat.train_gat(graph, gat.GATConfig(epochs=cfg.epochs, seed=seed), food_category=food_cat,
                               progress=progress, device=device)
        if not gat.finite(result):
            raise FloatingPointError(f"split {seed}: non-finite GAT weights or embeddings")
        return result.embeddings["food"], tables.foods, result.metrics

    report = run_splits(cfg, pairs, vocab, train_split, on_split=on_split)
    report.update(pairs=len(pairs), pairs_dropped=pairs.attrs.get("dropped", 0), vocabulary=len(vocab.ids),
                  data_checksum=file_checksum(Path(cfg.pairs_path), Path(cfg.categories_path)),
                  text_model=text.manifest.get("model"), graph_spec={"nutrients": list(tables.nutrients),
                                                                     "max_recipes": spec.max_recipes})
    path = layout.reports / REPORT
    write_json(path, report)
    return report, path
