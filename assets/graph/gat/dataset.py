"""What one training run trains on: the seeded 85/7/8 split of the food→nutrient edges (validation and test
edges withheld from message passing), targets standardized per nutrient on the training edges, non-edges
(validation and test negatives drawn once and held out: training never samples them), and the substitution
edges with the categories their negatives are drawn from."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch_geometric.data import HeteroData

from assets.graph.gat.model import GATConfig, TypedGraph, typed_graph


@dataclass
class TrainingSet:
    """One run's inputs on the training device: the message-passing graph, the food→nutrient edges (global
    endpoints, standardized targets, the seeded split, known keys, test non-edges) and the substitution edges."""

    graph: TypedGraph
    device: torch.device
    node_type: torch.Tensor
    edge_index: torch.Tensor
    edge_attr: torch.Tensor
    fn_src: torch.Tensor
    fn_dst: torch.Tensor
    fn_nutrient: np.ndarray          # nutrient index of each food→nutrient edge
    target: torch.Tensor             # standardized log amount of each food→nutrient edge
    sd: torch.Tensor                 # per-nutrient standard deviation (float64), back to log units
    train_idx: np.ndarray
    val_idx: np.ndarray
    test_idx: np.ndarray
    known: np.ndarray                # sorted keys of every edge and every held-out non-edge: training never
    val_neg: np.ndarray              # samples a validation or test negative (held out like the positives)
    test_neg: np.ndarray
    sub_a: torch.Tensor
    sub_b: torch.Tensor
    food_category: np.ndarray | None
    by_category: dict[int, np.ndarray]
    n_food: int
    n_nut: int

    @property
    def f_off(self) -> int:
        return self.graph.offsets["food"]

    @property
    def n_off(self) -> int:
        return self.graph.offsets["nutrient"]

    def idx(self, a) -> torch.Tensor:
        """Indices as a long tensor on the training device."""
        return torch.as_tensor(a, dtype=torch.long, device=self.device)


def _split_edges(n: int, frac: tuple[float, float, float], rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    perm = rng.permutation(n)
    n_tr = int(round(frac[0] * n))
    n_va = int(round(frac[1] * n))
    return perm[:n_tr], perm[n_tr:n_tr + n_va], perm[n_tr + n_va:]


def sample_non_edges(n_food: int, n_nut: int, k: int, known: np.ndarray, rng: np.random.Generator,
                     unique: bool = False) -> np.ndarray:
    """``k`` (food, nutrient) pairs whose key food·n_nut+nutrient is not in ``known`` (sorted), as (2, k);
    ``unique``: no pair twice (the held-out validation and test negatives)."""
    if k == 0 or len(known) >= n_food * n_nut:
        return np.zeros((2, 0), dtype=np.int64)
    if unique and n_food * n_nut - len(known) < k:
        raise ValueError(f"only {n_food * n_nut - len(known)} non-edges for {k} held-out negatives")
    keys = np.zeros(0, dtype=np.int64)
    while len(keys) < k:
        cand = rng.integers(0, n_food, size=2 * k) * n_nut + rng.integers(0, n_nut, size=2 * k)
        cand = cand[~np.isin(cand, known)]
        if unique:
            cand = np.setdiff1d(np.unique(cand), keys)
            cand = rng.permutation(cand)
        keys = np.concatenate([keys, cand])
    keys = keys[:k]
    return np.stack([keys // n_nut, keys % n_nut])


def _standardization(amounts: np.ndarray, nutrient: np.ndarray, n_nut: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-nutrient mean and standard deviation of the (training) log amounts."""
    mu = np.zeros(n_nut)
    sd = np.ones(n_nut)
    for j in range(n_nut):
        v = amounts[nutrient == j]
        if len(v) > 1:
            mu[j], sd[j] = float(v.mean()), float(max(v.std(), 1e-3))
    return mu, sd


def prepare(data: HeteroData, cfg: GATConfig, food_category: np.ndarray | None, rng: np.random.Generator,
            device: torch.device) -> TrainingSet:
    """Split the food→nutrient edges, withhold validation and test edges from message passing, standardize
    the targets on the training edges and move everything to ``device``."""
    fn_ei = data["food", "contains", "nutrient"].edge_index.numpy()
    fn_attr = data["food", "contains", "nutrient"].edge_attr.view(-1).numpy()
    n_food, n_nut = int(data["food"].num_nodes), int(data["nutrient"].num_nodes)
    tr, va, te = _split_edges(fn_ei.shape[1], cfg.split, rng)
    withheld = np.zeros(fn_ei.shape[1], dtype=bool)
    withheld[va] = True
    withheld[te] = True
    g = typed_graph(data, drop_nutrient_edges=withheld).to(device)
    mu, sd = _standardization(fn_attr[tr], fn_ei[1, tr], n_nut)
    edges = np.unique(fn_ei[0].astype(np.int64) * n_nut + fn_ei[1])
    # as many held-out negatives as held-out positives, or half the non-edges when a tiny graph has fewer
    n_held = min(len(va) + len(te), (n_food * n_nut - len(edges)) // 2)
    held = sample_non_edges(n_food, n_nut, n_held, edges, np.random.default_rng(cfg.seed + 1), unique=True)
    n_val = int(round(n_held * len(va) / max(len(va) + len(te), 1)))
    val_neg, test_neg = held[:, :n_val], held[:, n_val:]
    known = np.union1d(edges, held[0].astype(np.int64) * n_nut + held[1])
    t = lambda a: torch.as_tensor(a, dtype=torch.long, device=device)  # noqa: E731
    f_off, n_off = g.offsets["food"], g.offsets["nutrient"]
    sub = data["food", "substitutes", "food"].edge_index
    by_category: dict[int, np.ndarray] = {}
    if food_category is not None:
        for c in np.unique(food_category):
            by_category[int(c)] = np.flatnonzero(food_category == c)
    return TrainingSet(
        graph=g, device=device, node_type=g.node_type, edge_index=g.edge_index,
        edge_attr=g.edge_attr, fn_src=t(fn_ei[0]) + f_off, fn_dst=t(fn_ei[1]) + n_off,
        fn_nutrient=fn_ei[1],
        target=torch.as_tensor((fn_attr - mu[fn_ei[1]]) / sd[fn_ei[1]], dtype=torch.float32, device=device),
        sd=torch.as_tensor(sd, device=device), train_idx=tr, val_idx=va, test_idx=te, known=known, val_neg=val_neg,
        test_neg=test_neg,
        sub_a=sub[0].to(device) + f_off, sub_b=sub[1].to(device) + f_off, food_category=food_category,
        by_category=by_category, n_food=n_food, n_nut=n_nut)
