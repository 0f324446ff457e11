"""The GATv2 encoder, its task heads and the typed homogeneous view of the graph it runs on.

Architecture (as the paper specifies): node input = learned node embedding + node-type embedding; layer 1 is
GATv2 with edge-feature attention, 4 heads of width 64, concatenated; layer 2 is one head back to 64. After
each convolution: ELU, dropout 0.2, a width-matched residual projection of the layer input, LayerNorm.

Two encoders share that shape. ``relational`` (the default, ``relational.py``): per-relation GATv2 attention
with sparse aggregation, fast enough on CPU for the whole graph. ``typed`` (the stock baseline): the
heterogeneous graph run as one typed homogeneous graph, every edge carrying ``[log(1+amount), one-hot(edge
type)]`` as its attention feature, so one PyG ``GATv2Conv`` kernel covers all relations.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch_geometric.data import HeteroData
from torch_geometric.nn import GATv2Conv

from assets.graph.build import EDGE_TYPES, NODE_TYPES
from assets.graph.gat.relational import RelationalGATv2Encoder, RelationalGraph, relational_graph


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
    # training stops once the plateau schedule has taken the learning rate under this (``None``: all ``epochs``,
    # as the HealthyFoodSubs splits train); the build's gat_embeddings sets 1e-4 (assets/graph/definitions.py)
    min_lr: float | None = None
    existence_weight: float = 0.4
    substitution_weight: float = 1.0
    sub_negatives: int = 5
    supervision_per_epoch: int | None = 200_000   # food→nutrient edges in each epoch's amount/existence loss
    split: tuple[float, float, float] = (0.85, 0.07, 0.08)
    seed: int = 0
    threads: int | None = None
    encoder: str = "relational"   # "relational" (per-relation attention, sparse aggregation) or "typed" (stock
    att_dim: int = 8              # PyG GATv2Conv, one kernel, edge type one-hot); scoring width per head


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
        if cfg.encoder == "typed":
            self.encoder = GATv2Encoder(num_nodes, num_node_types, edge_dim, cfg.dim, cfg.heads, cfg.dropout)
        elif cfg.encoder == "relational":
            self.encoder = RelationalGATv2Encoder(num_nodes, num_node_types, len(EDGE_TYPES), 1, cfg.dim, cfg.heads,
                                                  cfg.dropout, cfg.att_dim)
        else:
            raise ValueError(f"unknown GAT encoder {cfg.encoder!r}: 'relational' or 'typed'")
        self.kind = cfg.encoder
        self.amount = PairHead(cfg.dim)
        self.exists = PairHead(cfg.dim)
        self.sub_scale = nn.Parameter(torch.tensor(5.0))
        self.sub_bias = nn.Parameter(torch.tensor(-2.0))

    def encode(self, g: "TypedGraph") -> torch.Tensor:
        """Every node's vector (global id order) on the graph ``g``."""
        if self.kind == "typed":
            return self.encoder(g.node_type, g.edge_index, g.edge_attr)
        return self.encoder(g.node_type, g.relational())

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
    edge_type: torch.Tensor | None = None      # EDGE_TYPES position of every edge
    type_sizes: list[int] | None = None
    _relational: RelationalGraph | None = None

    def to(self, device: torch.device) -> "TypedGraph":
        return TypedGraph(self.offsets, self.node_type.to(device), self.edge_index.to(device),
                          self.edge_attr.to(device), self.num_nodes, self.edge_type.to(device), self.type_sizes)

    def relational(self) -> RelationalGraph:
        """The per-relation view (built once): edges by relation, sorted, with the log amount as attribute."""
        if self._relational is None:
            types = [(NODE_TYPES.index(s), NODE_TYPES.index(d)) for s, _, d in EDGE_TYPES]
            self._relational = relational_graph(self.type_sizes, [self.offsets[t] for t in NODE_TYPES], types,
                                                self.edge_index, self.edge_attr[:, :1], self.edge_type)
        return self._relational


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
    eis, eas, kinds = [], [], []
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
        kinds.append(torch.full((ei.shape[1],), k, dtype=torch.long))
    return TypedGraph(offsets, torch.cat(types), torch.cat(eis, dim=1), torch.cat(eas), start, torch.cat(kinds),
                      [int(data[nt].num_nodes) for nt in NODE_TYPES])
