"""Export of a trained encoder as runtime artifacts: the model (``state_dict`` + config + metrics + history)
and the food, node and recipe embedding indexes, each written atomically."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch_geometric.data import HeteroData

from assets.graph.build import EDGE_TYPES, NODE_TYPES
from assets.graph.gat.training import TrainResult


def recipe_vectors(recipe_ids: list[str], graph_recipes: list[str], graph_emb: np.ndarray,
                   foods: list[str], food_emb: np.ndarray, recipe_food) -> tuple[list[str], np.ndarray, dict]:
    """GAT vectors for every recipe: its node embedding when it is in the graph, else the mean of its grounded
    ingredients' food embeddings (the space the graph recipes live in, since they are trained beside their
    ingredients). Recipes with neither are left out."""
    g_pos = {r: i for i, r in enumerate(graph_recipes)}
    f_pos = {f: i for i, f in enumerate(foods)}
    grouped = recipe_food.groupby("recipe_id").food_id.apply(list).to_dict()
    ids, rows, n_graph, n_mean = [], [], 0, 0
    for r in recipe_ids:
        if r in g_pos:
            rows.append(graph_emb[g_pos[r]])
            n_graph += 1
        else:
            idx = [f_pos[f] for f in grouped.get(r, []) if f in f_pos]
            if not idx:
                continue
            rows.append(food_emb[idx].mean(axis=0))
            n_mean += 1
        ids.append(r)
    mat = np.stack(rows) if rows else np.zeros((0, food_emb.shape[1]), np.float32)
    return ids, mat, {"from_graph_node": n_graph, "from_ingredient_mean": n_mean}


def export(result: TrainResult, data: HeteroData, tables, artifacts: Path, manifest: dict) -> dict[str, Path]:
    """Write the model (``state_dict`` + config + metrics) and the embedding indexes, each atomically."""
    from runtime.artifacts import (GAT_INDEX_NAME, GAT_MODEL_NAME, GAT_NODE_INDEX_NAME, GAT_RECIPE_INDEX_NAME,
                                   EmbeddingIndex, atomic_path, l2_normalize)

    artifacts = Path(artifacts)
    model_dir = artifacts / GAT_MODEL_NAME
    with atomic_path(model_dir) as tmp:
        tmp.mkdir()
        _write_model(result, data, tmp, manifest)
    emb = result.embeddings
    base = dict(model="gatv2", **manifest)
    EmbeddingIndex.build(list(data["food"].ids), emb["food"], kind="food", **base).save(artifacts / GAT_INDEX_NAME)
    node_ids = [f"{nt}:{i}" for nt in NODE_TYPES for i in data[nt].ids]
    EmbeddingIndex.build(node_ids, np.concatenate([emb[nt] for nt in NODE_TYPES]), kind="node",
                         **base).save(artifacts / GAT_NODE_INDEX_NAME)
    all_recipes = sorted(tables.all_recipe_food.recipe_id.unique().tolist())
    rids, rmat, counts = recipe_vectors(all_recipes, list(data["recipe"].ids), l2_normalize(emb["recipe"]),
                                        list(data["food"].ids), l2_normalize(emb["food"]), tables.all_recipe_food)
    EmbeddingIndex.build(rids, rmat, kind="recipe", **counts, **base).save(artifacts / GAT_RECIPE_INDEX_NAME)
    return {"model": model_dir, "food": artifacts / GAT_INDEX_NAME, "node": artifacts / GAT_NODE_INDEX_NAME,
            "recipe": artifacts / GAT_RECIPE_INDEX_NAME}


def _write_model(result: TrainResult, data: HeteroData, folder: Path, manifest: dict) -> None:
    """``state_dict.pt``, ``config.json`` (with node counts and edge types), ``metrics.json``, ``history.json``."""
    torch.save(result.model.state_dict(), folder / "state_dict.pt")
    shapes = {nt: int(data[nt].num_nodes) for nt in NODE_TYPES}
    (folder / "config.json").write_text(json.dumps({**result.config, "node_counts": shapes,
                                                    "edge_types": [list(e) for e in EDGE_TYPES], **manifest},
                                                   indent=2, default=str))
    (folder / "metrics.json").write_text(json.dumps(result.metrics, indent=2))
    (folder / "history.json").write_text(json.dumps(result.history))
