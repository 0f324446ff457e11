"""Relation-aware GATv2 for CPU: one attention kernel per relation, scored narrow, aggregated sparse.

Each relation ``src -rel-> dst`` has its own GATv2 attention (``e_ij = aᵀ LeakyReLU(W_s x_j + W_d x_i +
W_e a_ij)``, softmax over the destination's incoming edges of that relation) and its own value projection; a
destination sums its relations' messages (PyG ``HeteroConv(aggr="sum")`` semantics). Two choices make the whole
graph (every recipe, ~3 M message edges) train in seconds per epoch on two cores:

* **narrow scoring.** The attention score is computed at ``att_dim`` features per head (default 8) instead of
  the value width (64), so the only per-edge tensors are ``[E, heads, att_dim]``; the nonlinearity still sits
  before ``a`` (GATv2's dynamic attention), only the scoring space is smaller than the value space, as with
  separate query/key and value widths in a transformer.
* **sparse aggregation.** ``Σ_j α_ij V x_j`` is one sparse-dense matmul per relation (heads stacked block-
  diagonally), so ``[E, heads, dim]`` messages are never materialized; autograd gives the gradient of ``α`` as a
  sampled product on the same sparsity.

The stock path (``GATv2Encoder`` in ``model.py``: PyG ``GATv2Conv`` over the typed homogeneous graph) is kept as
the baseline; ``nutri-atlas bench gat-speed`` times both on the same graph.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn
from torch_geometric.utils import softmax


@dataclass
class Relation:
    """One relation's edges in local (per-type) ids, sorted by (destination, source), with the block-diagonal
    sparse layout for ``heads`` stacked heads precomputed."""

    kind: int                  # the relation's position in ``EDGE_TYPES`` (which parameters it uses)
    src_type: int
    dst_type: int
    src: torch.Tensor          # [E] local source ids
    dst: torch.Tensor          # [E] local destination ids
    attr: torch.Tensor         # [E, edge_dim]
    n_src: int
    n_dst: int
    _blocks: dict = field(default_factory=dict, repr=False)

    def blocks(self, heads: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """COO indices of the ``[heads·n_dst, heads·n_src]`` block-diagonal matrix (head-major, coalesced), the
        indices of its transpose (coalesced) and the permutation that takes values to the transpose's order;
        computed once per head count."""
        if heads not in self._blocks:
            h = torch.arange(heads, device=self.src.device).repeat_interleave(self.src.numel())
            rows = h * self.n_dst + self.dst.repeat(heads)
            cols = h * self.n_src + self.src.repeat(heads)
            perm = torch.argsort(cols * (heads * self.n_dst) + rows)
            self._blocks[heads] = (torch.stack([rows, cols]), torch.stack([cols[perm], rows[perm]]), perm)
        return self._blocks[heads]


class _BlockSpMM(torch.autograd.Function):
    """``out[d, h] = Σ_{e: dst_e = d} α[e, h] · v[src_e, h]`` as one sparse-dense matmul, with a backward that
    never forms a dense ``[n_dst, n_src]`` gradient (``torch.sparse.mm``'s does): ``∂v`` is the transposed
    sparse matmul, ``∂α`` a sampled dot product computed in edge chunks."""

    CHUNK = 1 << 18

    @staticmethod
    def forward(ctx, alpha: torch.Tensor, v: torch.Tensor, rel: "Relation") -> torch.Tensor:
        H, D = alpha.shape[1], v.shape[-1]
        idx = rel.blocks(H)[0]
        vals = alpha.t().reshape(-1)
        mat = torch.sparse_coo_tensor(idx, vals, (H * rel.n_dst, H * rel.n_src), is_coalesced=True,
                                      check_invariants=False)
        out = torch.sparse.mm(mat, v.transpose(0, 1).reshape(H * rel.n_src, D))
        ctx.save_for_backward(vals, v)
        ctx.rel = rel
        return out.view(H, rel.n_dst, D).transpose(0, 1)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):
        vals, v = ctx.saved_tensors
        rel = ctx.rel
        H, D = v.shape[1], v.shape[2]
        E = rel.src.numel()
        _, idx_t, perm = rel.blocks(H)
        go = grad_out.transpose(0, 1).reshape(H * rel.n_dst, D)
        grad_out = grad_out.contiguous()
        grad_v = grad_alpha = None
        if ctx.needs_input_grad[1]:
            mat_t = torch.sparse_coo_tensor(idx_t, vals[perm], (H * rel.n_src, H * rel.n_dst), is_coalesced=True,
                                            check_invariants=False)
            grad_v = torch.sparse.mm(mat_t, go).view(H, rel.n_src, D).transpose(0, 1)
        if ctx.needs_input_grad[0]:
            grad_alpha = torch.empty(E, H, dtype=v.dtype, device=v.device)
            for a in range(0, E, _BlockSpMM.CHUNK):
                b = min(E, a + _BlockSpMM.CHUNK)
                grad_alpha[a:b] = (grad_out.index_select(0, rel.dst[a:b]) * v.index_select(0, rel.src[a:b])).sum(-1)
        return grad_alpha, grad_v, None


@dataclass
class RelationalGraph:
    """The graph as the relational encoder reads it: node-type slices of the global id space and relations."""

    type_sizes: list[int]
    relations: list[Relation]


def relational_graph(type_sizes: list[int], offsets: list[int], relation_types: list[tuple[int, int]],
                     edge_index: torch.Tensor, edge_attr: torch.Tensor, edge_type: torch.Tensor) -> RelationalGraph:
    """Split a typed homogeneous graph (global ids, one edge-type id per edge; ``relation_types[k]`` = the
    (source type, destination type) of edge type ``k``) into per-relation lists sorted by (destination,
    source). Relations without edges are left out."""
    rels = []
    for k, (st, dt) in enumerate(relation_types):
        sel = edge_type == k
        if not bool(sel.any()):
            continue
        ei = edge_index[:, sel]
        src, dst = ei[0] - offsets[st], ei[1] - offsets[dt]
        order = torch.argsort(dst * type_sizes[st] + src)
        rels.append(Relation(k, st, dt, src[order].contiguous(), dst[order].contiguous(),
                             edge_attr[sel][order].contiguous(), type_sizes[st], type_sizes[dt]))
    return RelationalGraph(list(type_sizes), rels)


class RelationalGATv2Conv(nn.Module):
    """One relation-aware GATv2 layer: per relation, narrow-scored attention and a sparse-aggregated value."""

    def __init__(self, in_dim: int, out_dim: int, heads: int, n_relations: int, edge_dim: int, att_dim: int = 8,
                 concat: bool = True, negative_slope: float = 0.2) -> None:
        super().__init__()
        self.heads, self.out_dim, self.att_dim, self.concat = heads, out_dim, att_dim, concat
        self.negative_slope = negative_slope
        self.att_src = nn.ModuleList(nn.Linear(in_dim, heads * att_dim) for _ in range(n_relations))
        self.att_dst = nn.ModuleList(nn.Linear(in_dim, heads * att_dim, bias=False) for _ in range(n_relations))
        self.att_edge = nn.ModuleList(nn.Linear(edge_dim, heads * att_dim, bias=False) for _ in range(n_relations))
        self.att = nn.Parameter(torch.empty(n_relations, heads, att_dim))
        self.value = nn.ModuleList(nn.Linear(in_dim, heads * out_dim, bias=False) for _ in range(n_relations))
        self.bias = nn.Parameter(torch.zeros(heads * out_dim if concat else out_dim))
        nn.init.xavier_uniform_(self.att)

    def forward(self, xs: list[torch.Tensor], graph: RelationalGraph) -> list[torch.Tensor]:
        """``xs``: one ``[n_t, in_dim]`` tensor per node type; returns one per node type (zeros where a type
        receives no relation)."""
        H, D, A = self.heads, self.out_dim, self.att_dim
        outs: list[torch.Tensor | None] = [None] * len(xs)
        for rel in graph.relations:
            k = rel.kind
            xs_, xd = xs[rel.src_type], xs[rel.dst_type]
            # index_select, not t[idx]: its backward is index_add_, far faster on CPU than index_put_'s sort
            e = (self.att_src[k](xs_).view(-1, H, A).index_select(0, rel.src)
                 + self.att_dst[k](xd).view(-1, H, A).index_select(0, rel.dst)
                 + self.att_edge[k](rel.attr).view(-1, H, A))
            logit = (F.leaky_relu(e, self.negative_slope) * self.att[k]).sum(-1)          # [E, H]
            alpha = softmax(logit, rel.dst, num_nodes=rel.n_dst)                          # per destination
            msg = _BlockSpMM.apply(alpha, self.value[k](xs_).view(-1, H, D), rel)         # [n_dst, H, D]
            outs[rel.dst_type] = msg if outs[rel.dst_type] is None else outs[rel.dst_type] + msg
        res = []
        for t, x in enumerate(xs):
            m = outs[t] if outs[t] is not None else x.new_zeros(x.shape[0], H, D)
            m = m.reshape(x.shape[0], H * D) if self.concat else m.mean(1)
            res.append(m + self.bias)
        return res


class RelationalGATv2Encoder(nn.Module):
    """The paper's two-layer shape (4 heads × 64 concatenated, then one head back to 64; ELU, dropout, residual,
    LayerNorm) with relation-aware layers; returns the ``[num_nodes, dim]`` matrix in global id order."""

    def __init__(self, num_nodes: int, num_node_types: int, n_relations: int, edge_dim: int, dim: int = 64,
                 heads: int = 4, dropout: float = 0.2, att_dim: int = 8) -> None:
        super().__init__()
        self.node_emb = nn.Embedding(num_nodes, dim)
        self.type_emb = nn.Embedding(num_node_types, dim)
        self.conv1 = RelationalGATv2Conv(dim, dim, heads, n_relations, edge_dim, att_dim, concat=True)
        self.res1 = nn.Linear(dim, heads * dim)
        self.norm1 = nn.LayerNorm(heads * dim)
        self.conv2 = RelationalGATv2Conv(heads * dim, dim, 1, n_relations, edge_dim, att_dim, concat=False)
        self.res2 = nn.Linear(heads * dim, dim)
        self.norm2 = nn.LayerNorm(dim)
        self.dropout = dropout
        nn.init.normal_(self.node_emb.weight, std=0.1)
        nn.init.normal_(self.type_emb.weight, std=0.1)

    def forward(self, node_type: torch.Tensor, graph: RelationalGraph) -> torch.Tensor:
        x = self.node_emb.weight + self.type_emb(node_type)
        xs = list(torch.split(x, graph.type_sizes))
        h = [F.dropout(F.elu(o), self.dropout, self.training) for o in self.conv1(xs, graph)]
        h = [self.norm1(o + self.res1(xi)) for o, xi in zip(h, xs)]
        h2 = [F.dropout(F.elu(o), self.dropout, self.training) for o in self.conv2(h, graph)]
        return torch.cat([self.norm2(o + self.res2(hi)) for o, hi in zip(h2, h)])
