"""Multi-task training of the GATv2 encoder (full batch, CPU or GPU): one ``train()`` step, one
``evaluate()``, and the loop :func:`train_gat`, in the shape of PyG's ``examples/hetero/hetero_link_pred.py``.

Loss: Smooth L1 on per-nutrient standardized ``log(1+amount)`` of training food→nutrient edges (a fresh
random ``supervision_per_epoch`` of them each epoch on a large graph; message passing is always full-graph),
plus 0.4 · BCE on edge existence against sampled non-edges (never a held-out validation or test negative), plus BCE on substitution edges against sampled negatives
(half from the substitute's own category, half uniform). Food→nutrient edges are split 85/7/8 (seeded);
validation and test edges are withheld from message passing.

Dagster-free: progress goes to tqdm and to an optional ``log(str)`` callable.
"""
from __future__ import annotations

import math
import os
import resource
import time
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np
import torch
import torch.nn.functional as F
from sklearn.metrics import roc_auc_score
from torch_geometric.data import HeteroData
from tqdm.auto import tqdm

from assets.graph.build import NODE_TYPES
from assets.graph.gat.dataset import TrainingSet, prepare, sample_non_edges
from assets.graph.gat.model import FoodGraphModel, GATConfig
from assets.progress import Log, eta


@dataclass
class TrainResult:
    """What a training run produced: the model, every node's embedding (per type), metrics and history."""

    model: FoodGraphModel
    embeddings: dict[str, np.ndarray]
    metrics: dict[str, float]
    history: list[dict[str, float]]
    config: dict


def _bce(pos: torch.Tensor, neg: torch.Tensor) -> torch.Tensor:
    return F.binary_cross_entropy_with_logits(torch.cat([pos, neg]),
                                              torch.cat([torch.ones_like(pos), torch.zeros_like(neg)]))


def _substitution_negatives(ts: TrainingSet, cfg: GATConfig,
                            rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """``cfg.sub_negatives`` negatives per substitution edge: uniform foods, the first half replaced by foods
    from the substitute's own category when categories are known."""
    k = cfg.sub_negatives
    a = ts.sub_a.repeat_interleave(k)
    b = torch.as_tensor(rng.integers(0, ts.n_food, size=len(a)), device=ts.device) + ts.f_off
    if ts.by_category:
        bs = (ts.sub_b.repeat_interleave(k) - ts.f_off).cpu().numpy()
        same = np.array([rng.choice(ts.by_category[int(ts.food_category[x])]) for x in bs[: len(bs) // 2]])
        b[: len(same)] = torch.as_tensor(same, device=ts.device) + ts.f_off
    return a, b


def train(model: FoodGraphModel, opt: torch.optim.Optimizer, ts: TrainingSet, cfg: GATConfig,
          rng: np.random.Generator) -> tuple[dict[str, float], np.ndarray]:
    """One full-batch step on the three losses; returns the loss values and the non-edges it sampled."""
    model.train()
    opt.zero_grad()
    z = model.encode(ts.graph)
    sup = ts.train_idx
    if cfg.supervision_per_epoch and len(sup) > cfg.supervision_per_epoch:
        sup = rng.choice(sup, cfg.supervision_per_epoch, replace=False)
    tr = ts.idx(sup)
    za, zb = z.index_select(0, ts.fn_src[tr]), z.index_select(0, ts.fn_dst[tr])
    l_amount = F.smooth_l1_loss(model.amount(za, zb), ts.target[tr])
    neg = sample_non_edges(ts.n_food, ts.n_nut, len(sup), ts.known, rng)
    pos_logit = model.exists(za, zb)
    neg_logit = model.exists(z.index_select(0, ts.idx(neg[0]) + ts.f_off), z.index_select(0, ts.idx(neg[1]) + ts.n_off))
    l_exist = _bce(pos_logit, neg_logit)
    if ts.sub_a.numel():
        na, nb = _substitution_negatives(ts, cfg, rng)
        l_sub = _bce(model.substitution_logit(z[ts.sub_a], z[ts.sub_b]), model.substitution_logit(z[na], z[nb]))
    else:
        l_sub = torch.zeros((), device=ts.device)
    loss = l_amount + cfg.existence_weight * l_exist + cfg.substitution_weight * l_sub
    loss.backward()
    opt.step()
    return {"loss": loss.item(), "loss_amount": l_amount.item(), "loss_existence": l_exist.item(),
            "loss_substitution": l_sub.item()}, neg


@torch.no_grad()
def embed(model: FoodGraphModel, ts: TrainingSet) -> torch.Tensor:
    """Every node's embedding, in evaluation mode (no dropout)."""
    model.eval()
    return model.encode(ts.graph)


@torch.no_grad()
def evaluate(model: FoodGraphModel, ts: TrainingSet, idx: np.ndarray, neg: np.ndarray) -> dict[str, float]:
    """Amount RMSE in ``log(1 + amount)`` units and existence AUC, on the food→nutrient edges ``idx``
    against the non-edges ``neg``."""
    z = embed(model, ts)
    return {"rmse": _rmse(model, ts, z, idx), "auc": _auc(model, ts, z, idx, neg)}


def _rmse(model: FoodGraphModel, ts: TrainingSet, z: torch.Tensor, idx: np.ndarray) -> float:
    it = ts.idx(idx)
    pred = model.amount(z[ts.fn_src[it]], z[ts.fn_dst[it]]).double()
    err = (pred - ts.target[it].double()) * ts.sd[ts.idx(ts.fn_nutrient[idx])]   # back to log(1 + amount) units
    return float(torch.sqrt((err ** 2).mean()))


def _auc(model: FoodGraphModel, ts: TrainingSet, z: torch.Tensor, pos_idx: np.ndarray, neg: np.ndarray) -> float:
    if len(pos_idx) == 0:
        return float("nan")
    pi = ts.idx(pos_idx)
    p = model.exists(z[ts.fn_src[pi]], z[ts.fn_dst[pi]])
    n = model.exists(z[ts.idx(neg[0]) + ts.f_off], z[ts.idx(neg[1]) + ts.n_off])
    y = np.r_[np.ones(len(p)), np.zeros(len(n))]
    return float(roc_auc_score(y, torch.cat([p, n]).cpu().numpy()))


def train_gat(data: HeteroData, cfg: GATConfig = GATConfig(), food_category: np.ndarray | None = None,
              on_epoch: Callable[[int, dict[str, float]], None] | None = None, progress: bool = True,
              device: str | None = None, log: Log | None = None, log_every: int = 5) -> TrainResult:
    """Train the encoder on ``data`` and return embeddings and metrics.

    ``food_category`` (int per food node) steers half of the substitution negatives into the substitute's own
    category, which is where the benchmark ranks. ``on_epoch`` receives the per-epoch metrics (MLflow logging);
    ``log`` receives a line every ``log_every`` epochs (and the last) with losses, val RMSE, elapsed and ETA.
    """
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    torch.set_num_threads(cfg.threads or os.cpu_count() or 1)
    dev = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    ts = prepare(data, cfg, food_category, rng, dev)
    model = FoodGraphModel(ts.graph.num_nodes, len(NODE_TYPES), ts.graph.edge_attr.shape[1], cfg).to(dev)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, mode="min", factor=cfg.plateau_factor,
                                                       patience=cfg.plateau_patience)
    history: list[dict[str, float]] = []
    t0 = time.perf_counter()
    bar = tqdm(range(cfg.epochs), desc="GATv2 epochs", disable=not progress)
    for epoch in bar:
        e0 = time.perf_counter()
        losses, neg = train(model, opt, ts, cfg, rng)
        val = evaluate(model, ts, ts.val_idx, ts.val_neg)
        sched.step(val["rmse"])
        row = {**losses, "val_rmse": val["rmse"], "val_existence_auc": val["auc"],
               "lr": opt.param_groups[0]["lr"], "epoch_s": time.perf_counter() - e0}
        history.append(row)
        bar.set_postfix(loss=f"{row['loss']:.3f}", val_rmse=f"{row['val_rmse']:.3f}")
        if on_epoch is not None:
            on_epoch(epoch, row)
        if log is not None and ((epoch + 1) % log_every == 0 or epoch + 1 == cfg.epochs):
            log(epoch_line(epoch, cfg.epochs, row, time.perf_counter() - t0))
        if not math.isfinite(row["loss"]):
            raise FloatingPointError(f"GAT loss became {row['loss']} at epoch {epoch}")
        if cfg.min_lr is not None and row["lr"] < cfg.min_lr:
            if log is not None:
                log(f"GATv2 stopped after epoch {epoch + 1}/{cfg.epochs}: the learning rate {row['lr']:.2g} is under "
                    f"min_lr {cfg.min_lr:.2g} (validation has stopped improving)")
                if (epoch + 1) % log_every:
                    log(epoch_line(epoch, cfg.epochs, row, time.perf_counter() - t0))
            break
    bar.close()
    total = time.perf_counter() - t0
    test = evaluate(model, ts, ts.test_idx, ts.test_neg)
    z = embed(model, ts).cpu().numpy().astype(np.float32)
    emb = {ntp: z[ts.graph.offsets[ntp]: ts.graph.offsets[ntp] + int(data[ntp].num_nodes)] for ntp in NODE_TYPES}
    return TrainResult(model.cpu(), emb, _final_metrics(ts, test, total, len(history)), history, asdict(cfg))


def epoch_line(epoch: int, epochs: int, row: dict[str, float], elapsed: float) -> str:
    """One run-log line for a finished epoch."""
    return (f"GATv2 epoch {epoch + 1}/{epochs}: loss {row['loss']:.4f} (amount {row['loss_amount']:.4f}, "
            f"existence {row['loss_existence']:.4f}, substitution {row['loss_substitution']:.4f}), "
            f"val RMSE {row['val_rmse']:.4f}, val AUC {row['val_existence_auc']:.3f}, lr {row['lr']:.2g}, "
            f"{eta(epoch + 1, epochs, elapsed)}")


def _final_metrics(ts: TrainingSet, test: dict[str, float], total: float, epochs: int) -> dict[str, float]:
    return {"test_rmse_log": test["rmse"], "test_existence_auc": test["auc"],
            "train_s": total, "epoch_s_mean": total / max(epochs, 1), "epochs_run": float(epochs),
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
            "nodes": ts.graph.num_nodes, "edges_message_passing": int(ts.edge_index.shape[1]),
            "nutrient_edges_train": len(ts.train_idx), "nutrient_edges_val": len(ts.val_idx),
            "nutrient_edges_test": len(ts.test_idx), "substitution_edges": int(ts.sub_a.numel())}


def finite(result: TrainResult) -> bool:
    """True when every weight and every embedding is finite (the blocking check after training)."""
    weights_ok = all(torch.isfinite(p).all() for p in result.model.state_dict().values())
    return bool(weights_ok and all(np.isfinite(e).all() for e in result.embeddings.values()))
