"""The GATv2 encoder and its multi-task training (full batch, CPU or GPU).

Architecture (as the paper specifies): node input = learned node embedding + node-type embedding; layer 1 is
GATv2 with edge-feature attention, 4 heads of width 64, concatenated; layer 2 is one head back to 64. After
each convolution: ELU, dropout 0.2, a width-matched residual projection of the layer input, LayerNorm.

The heterogeneous graph is run as one typed homogeneous graph: every edge carries ``[log(1+amount),
one-hot(edge type)]`` as its attention feature, so one GATv2 kernel covers all relations (faster on CPU than a
per-relation ``to_hetero`` copy and the same attention-with-edge-features model).

Loss: Smooth L1 on per-nutrient standardized ``log(1+amount)`` of training food→nutrient edges, plus 0.4 · BCE
on edge existence against sampled non-edges, plus BCE on substitution edges against sampled negatives
(half from the substitute's own category, half uniform). Food→nutrient edges are split 85/7/8 (seeded);
validation and test edges are withheld from message passing.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import resource
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
import torch.nn.functional as F
from sklearn.metrics import roc_auc_score
from torch import nn
from torch_geometric.data import HeteroData
from torch_geometric.nn import GATv2Conv
from tqdm.auto import tqdm

from assets.graph.build import EDGE_TYPES, NODE_TYPES


@dataclass
class GATConfig:
    """Training hyper-parameters (defaults are the paper's)."""

    dim: int = 64
    heads: int = 4
    dropout: float = 0.2
    epochs: int = 90
    lr: float = 2e-3
    weight_decay: float = 1e-4
    plateau_factor: float = 0.6
    plateau_patience: int = 4
    existence_weight: float = 0.4
    substitution_weight: float = 1.0
    sub_negatives: int = 5
    split: tuple[float, float, float] = (0.85, 0.07, 0.08)
    seed: int = 0
    threads: int | None = None


class GATv2Encoder(nn.Module):
    """Two GATv2 layers over a typed homogeneous graph; returns one ``dim``-wide vector per node."""

    def __init__(self, num_nodes: int, num_node_types: int, edge_dim: int, dim: int = 64, heads: int = 4,
                 dropout: float = 0.2) -> None:
        super().__init__()
        self.node_emb = nn.Embedding(num_nodes, dim)
        self.type_emb = nn.Embedding(num_node_types, dim)
        self.conv1 = GATv2Conv(dim, dim, heads=heads, concat=True, edge_dim=edge_dim)
        self.res1 = nn.Linear(dim, heads * dim)
        self.norm1 = nn.LayerNorm(heads * dim)
        self.conv2 = GATv2Conv(heads * dim, dim, heads=1, concat=False, edge_dim=edge_dim)
        self.res2 = nn.Linear(heads * dim, dim)
        self.norm2 = nn.LayerNorm(dim)
        self.dropout = dropout
        nn.init.normal_(self.node_emb.weight, std=0.1)
        nn.init.normal_(self.type_emb.weight, std=0.1)

    def forward(self, node_type: torch.Tensor, edge_index: torch.Tensor, edge_attr: torch.Tensor) -> torch.Tensor:
        x = self.node_emb.weight + self.type_emb(node_type)
        h = F.dropout(F.elu(self.conv1(x, edge_index, edge_attr)), self.dropout, self.training)
        h = self.norm1(h + self.res1(x))
        h2 = F.dropout(F.elu(self.conv2(h, edge_index, edge_attr)), self.dropout, self.training)
        return self.norm2(h2 + self.res2(h))


class PairHead(nn.Module):
    """MLP on ``[z_a, z_b, z_a * z_b]`` -> one logit or value per pair."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(3 * dim, dim), nn.ReLU(), nn.Linear(dim, 1))

    def forward(self, za: torch.Tensor, zb: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([za, zb, za * zb], dim=-1)).squeeze(-1)


class FoodGraphModel(nn.Module):
    """Encoder plus the three task heads (amount, existence, substitution)."""

    def __init__(self, num_nodes: int, num_node_types: int, edge_dim: int, cfg: GATConfig) -> None:
        super().__init__()
        self.encoder = GATv2Encoder(num_nodes, num_node_types, edge_dim, cfg.dim, cfg.heads, cfg.dropout)
        self.amount = PairHead(cfg.dim)
        self.exists = PairHead(cfg.dim)
        self.sub_scale = nn.Parameter(torch.tensor(5.0))
        self.sub_bias = nn.Parameter(torch.tensor(-2.0))

    def substitution_logit(self, za: torch.Tensor, zb: torch.Tensor) -> torch.Tensor:
        # cosine, so that the trained objective and the benchmark's cosine ranking agree
        return self.sub_scale * F.cosine_similarity(za, zb, dim=-1) + self.sub_bias


@dataclass
class TypedGraph:
    """The homogeneous view: global node ids are per-type offsets; edges carry [log amount, one-hot type]."""

    offsets: dict[str, int]
    node_type: torch.Tensor
    edge_index: torch.Tensor
    edge_attr: torch.Tensor
    num_nodes: int


def typed_graph(data: HeteroData, drop_nutrient_edges: np.ndarray | None = None) -> TypedGraph:
    """Flatten ``data``; ``drop_nutrient_edges`` (bool mask over food→nutrient edges) withholds edges (and
    their reverses) from message passing."""
    offsets, start = {}, 0
    types = []
    for i, nt in enumerate(NODE_TYPES):
        offsets[nt] = start
        n = int(data[nt].num_nodes)
        types.append(torch.full((n,), i, dtype=torch.long))
        start += n
    eis, eas = [], []
    for k, et in enumerate(EDGE_TYPES):
        src, _, dst = et
        ei = data[et].edge_index
        ea = data[et].edge_attr.view(-1)
        if drop_nutrient_edges is not None and et[1] in ("contains", "rev_contains"):
            keep = torch.as_tensor(~drop_nutrient_edges)
            ei, ea = ei[:, keep], ea[keep]
        shifted = torch.stack([ei[0] + offsets[src], ei[1] + offsets[dst]])
        onehot = torch.zeros(ei.shape[1], len(EDGE_TYPES))
        onehot[:, k] = 1.0
        eis.append(shifted)
        eas.append(torch.cat([ea.view(-1, 1), onehot], dim=1))
    return TypedGraph(offsets, torch.cat(types), torch.cat(eis, dim=1), torch.cat(eas), start)


@dataclass
class TrainResult:
    """What a training run produced: the model, every node's embedding (per type), metrics and history."""

    model: FoodGraphModel
    embeddings: dict[str, np.ndarray]
    metrics: dict[str, float]
    history: list[dict[str, float]]
    config: dict


def _split_edges(n: int, frac: tuple[float, float, float], rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    perm = rng.permutation(n)
    n_tr = int(round(frac[0] * n))
    n_va = int(round(frac[1] * n))
    return perm[:n_tr], perm[n_tr:n_tr + n_va], perm[n_tr + n_va:]


def _sample_non_edges(n_food: int, n_nut: int, k: int, known: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``k`` (food, nutrient) pairs that are not edges (``known`` = sorted keys food·n_nut+nutrient), as (2, k)."""
    out, got = [], 0
    if k == 0 or len(known) >= n_food * n_nut:
        return np.zeros((2, 0), dtype=np.int64)
    while got < k:
        f = rng.integers(0, n_food, size=2 * k)
        n = rng.integers(0, n_nut, size=2 * k)
        ok = ~np.isin(f * n_nut + n, known, assume_unique=False)
        out.append(np.stack([f[ok], n[ok]], axis=1))
        got += int(ok.sum())
    return np.concatenate(out)[:k].T


def train_gat(data: HeteroData, cfg: GATConfig = GATConfig(), food_category: np.ndarray | None = None,
              on_epoch: Callable[[int, dict[str, float]], None] | None = None, progress: bool = True,
              device: str | None = None) -> TrainResult:
    """Train the encoder on ``data`` and return embeddings and metrics.

    ``food_category`` (int per food node) steers half of the substitution negatives into the substitute's own
    category, which is where the benchmark ranks. ``on_epoch`` receives the per-epoch metrics (MLflow logging).
    """
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    torch.set_num_threads(cfg.threads or os.cpu_count() or 1)
    dev = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    fn_ei = data["food", "contains", "nutrient"].edge_index.numpy()
    fn_attr = data["food", "contains", "nutrient"].edge_attr.view(-1).numpy()
    n_food, n_nut = int(data["food"].num_nodes), int(data["nutrient"].num_nodes)
    tr, va, te = _split_edges(fn_ei.shape[1], cfg.split, rng)
    withheld = np.zeros(fn_ei.shape[1], dtype=bool)
    withheld[va] = True
    withheld[te] = True
    g = typed_graph(data, drop_nutrient_edges=withheld)
    # per-nutrient standardization of the log amounts, from training edges only
    mu = np.zeros(n_nut)
    sd = np.ones(n_nut)
    for j in range(n_nut):
        v = fn_attr[tr][fn_ei[1, tr] == j]
        if len(v) > 1:
            mu[j], sd[j] = float(v.mean()), float(max(v.std(), 1e-3))
    known = np.unique(fn_ei[0].astype(np.int64) * n_nut + fn_ei[1])
    test_neg = _sample_non_edges(n_food, n_nut, len(te), known, np.random.default_rng(cfg.seed + 1))

    model = FoodGraphModel(g.num_nodes, len(NODE_TYPES), g.edge_attr.shape[1], cfg).to(dev)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, mode="min", factor=cfg.plateau_factor,
                                                       patience=cfg.plateau_patience)
    nt, ei, ea = g.node_type.to(dev), g.edge_index.to(dev), g.edge_attr.to(dev)
    f_off, n_off = g.offsets["food"], g.offsets["nutrient"]
    t = lambda a: torch.as_tensor(a, dtype=torch.long, device=dev)  # noqa: E731
    fn_src, fn_dst = t(fn_ei[0]) + f_off, t(fn_ei[1]) + n_off
    target = torch.as_tensor((fn_attr - mu[fn_ei[1]]) / sd[fn_ei[1]], dtype=torch.float32, device=dev)
    sub = data["food", "substitutes", "food"].edge_index
    sub_a, sub_b = sub[0].to(dev) + f_off, sub[1].to(dev) + f_off
    by_cat: dict[int, np.ndarray] = {}
    if food_category is not None:
        for c in np.unique(food_category):
            by_cat[int(c)] = np.flatnonzero(food_category == c)
    sd_t = torch.as_tensor(sd, device=dev)

    def rmse(z: torch.Tensor, idx: np.ndarray) -> float:
        it = t(idx)
        pred = model.amount(z[fn_src[it]], z[fn_dst[it]]).double()
        err = (pred - target[it].double()) * sd_t[t(fn_ei[1, idx])]   # back to log(1 + amount) units
        return float(torch.sqrt((err ** 2).mean()))

    def sub_negatives() -> tuple[torch.Tensor, torch.Tensor]:
        k = cfg.sub_negatives
        a = sub_a.repeat_interleave(k)
        b = torch.as_tensor(rng.integers(0, n_food, size=len(a)), device=dev) + f_off
        if by_cat:
            bs = (sub_b.repeat_interleave(k) - f_off).cpu().numpy()
            same = np.array([rng.choice(by_cat[int(food_category[x])]) for x in bs[: len(bs) // 2]])
            b[: len(same)] = torch.as_tensor(same, device=dev) + f_off
        return a, b

    history: list[dict[str, float]] = []
    t0 = time.perf_counter()
    bar = tqdm(range(cfg.epochs), desc="GATv2 epochs", disable=not progress)
    for epoch in bar:
        e0 = time.perf_counter()
        model.train()
        opt.zero_grad()
        z = model.encoder(nt, ei, ea)
        tr_t = t(tr)
        l_amount = F.smooth_l1_loss(model.amount(z[fn_src[tr_t]], z[fn_dst[tr_t]]), target[tr_t])
        neg = _sample_non_edges(n_food, n_nut, len(tr), known, rng)
        pos_logit = model.exists(z[fn_src[tr_t]], z[fn_dst[tr_t]])
        neg_logit = model.exists(z[t(neg[0]) + f_off], z[t(neg[1]) + n_off])
        l_exist = F.binary_cross_entropy_with_logits(torch.cat([pos_logit, neg_logit]),
                                                     torch.cat([torch.ones_like(pos_logit), torch.zeros_like(neg_logit)]))
        if sub_a.numel():
            na, nb = sub_negatives()
            sp = model.substitution_logit(z[sub_a], z[sub_b])
            sn = model.substitution_logit(z[na], z[nb])
            l_sub = F.binary_cross_entropy_with_logits(torch.cat([sp, sn]),
                                                       torch.cat([torch.ones_like(sp), torch.zeros_like(sn)]))
        else:
            l_sub = torch.zeros((), device=dev)
        loss = l_amount + cfg.existence_weight * l_exist + cfg.substitution_weight * l_sub
        loss.backward()
        opt.step()
        model.eval()
        with torch.no_grad():
            z = model.encoder(nt, ei, ea)
            val_rmse = rmse(z, va)
            val_auc = _auc(model, z, fn_src, fn_dst, va, neg[:, : len(va)], f_off, n_off, t)
        sched.step(val_rmse)
        row = {"loss": loss.item(), "loss_amount": l_amount.item(), "loss_existence": l_exist.item(),
               "loss_substitution": l_sub.item(), "val_rmse": val_rmse, "val_existence_auc": val_auc,
               "lr": opt.param_groups[0]["lr"], "epoch_s": time.perf_counter() - e0}
        history.append(row)
        bar.set_postfix(loss=f"{row['loss']:.3f}", val_rmse=f"{val_rmse:.3f}")
        if on_epoch is not None:
            on_epoch(epoch, row)
        if not math.isfinite(row["loss"]):
            raise FloatingPointError(f"GAT loss became {row['loss']} at epoch {epoch}")
    total = time.perf_counter() - t0
    model.eval()
    with torch.no_grad():
        z = model.encoder(nt, ei, ea)
        metrics = {"test_rmse_log": rmse(z, te),
                   "test_existence_auc": _auc(model, z, fn_src, fn_dst, te, test_neg, f_off, n_off, t),
                   "train_s": total, "epoch_s_mean": total / max(cfg.epochs, 1),
                   "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
                   "nodes": g.num_nodes, "edges_message_passing": int(ei.shape[1]),
                   "nutrient_edges_train": len(tr), "nutrient_edges_val": len(va), "nutrient_edges_test": len(te),
                   "substitution_edges": int(sub_a.numel())}
        zc = z.cpu().numpy().astype(np.float32)
    emb = {ntp: zc[g.offsets[ntp]: g.offsets[ntp] + int(data[ntp].num_nodes)] for ntp in NODE_TYPES}
    return TrainResult(model.cpu(), emb, metrics, history, asdict(cfg))


def _auc(model, z, fn_src, fn_dst, pos_idx, neg, f_off, n_off, t) -> float:
    if len(pos_idx) == 0:
        return float("nan")
    pi = t(pos_idx)
    p = model.exists(z[fn_src[pi]], z[fn_dst[pi]])
    n = model.exists(z[t(neg[0]) + f_off], z[t(neg[1]) + n_off])
    y = np.r_[np.ones(len(p)), np.zeros(len(n))]
    return float(roc_auc_score(y, torch.cat([p, n]).cpu().numpy()))


def finite(result: TrainResult) -> bool:
    """True when every weight and every embedding is finite (the blocking check after training)."""
    weights_ok = all(torch.isfinite(p).all() for p in result.model.state_dict().values())
    return bool(weights_ok and all(np.isfinite(e).all() for e in result.embeddings.values()))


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
        torch.save(result.model.state_dict(), tmp / "state_dict.pt")
        shapes = {nt: int(data[nt].num_nodes) for nt in NODE_TYPES}
        (tmp / "config.json").write_text(json.dumps({**result.config, "node_counts": shapes,
                                                     "edge_types": [list(e) for e in EDGE_TYPES], **manifest},
                                                    indent=2, default=str))
        (tmp / "metrics.json").write_text(json.dumps(result.metrics, indent=2))
        (tmp / "history.json").write_text(json.dumps(result.history))
        if model_dir.exists():
            shutil.rmtree(model_dir)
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
