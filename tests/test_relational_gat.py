"""The relation-aware GATv2 layer against a dense reference written here from the formula (no shared code):
same outputs and same gradients, relation by relation, including empty relations and isolated nodes."""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from assets.graph import build, gat
from assets.graph.gat.relational import RelationalGATv2Conv, relational_graph


def toy_graph(seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    sizes = [7, 3, 5]                                # three node types
    offsets = [0, 7, 10]
    rel_types = [(0, 1), (1, 0), (2, 0), (0, 2), (0, 0)]   # the last relation gets no edges
    eis, kinds = [], []
    for k, (s, d) in enumerate(rel_types[:-1]):
        m = 12
        src = torch.randint(0, sizes[s], (m,), generator=g) + offsets[s]
        dst = torch.randint(0, sizes[d], (m,), generator=g) + offsets[d]
        pairs = torch.unique(torch.stack([src, dst]), dim=1)
        eis.append(pairs)
        kinds.append(torch.full((pairs.shape[1],), k))
    ei = torch.cat(eis, 1)
    kind = torch.cat(kinds)
    perm = torch.randperm(ei.shape[1], generator=g)   # edges arrive in any order
    ei, kind = ei[:, perm], kind[perm]
    attr = torch.rand(ei.shape[1], 1, generator=g)
    return sizes, offsets, rel_types, ei, attr, kind


def reference(conv: RelationalGATv2Conv, xs, sizes, offsets, rel_types, ei, attr, kind):
    """Per relation: logits a·LeakyReLU(Ws x_j + Wd x_i + We a_ij), softmax over each destination's incoming
    edges of that relation, then Σ α V x_j edge by edge; relations summed per destination type."""
    H, D = conv.heads, conv.out_dim
    out = [torch.zeros(n, H, D, dtype=xs[0].dtype) for n in sizes]
    for k, (st, dt) in enumerate(rel_types):
        sel = (kind == k).nonzero().view(-1)
        if sel.numel() == 0:
            continue
        src = ei[0, sel] - offsets[st]
        dst = ei[1, sel] - offsets[dt]
        z = (conv.att_src[k](xs[st]).view(-1, H, conv.att_dim)[src] + conv.att_dst[k](xs[dt]).view(-1, H, conv.att_dim)[dst]
             + conv.att_edge[k](attr[sel]).view(-1, H, conv.att_dim))
        logit = (F.leaky_relu(z, 0.2) * conv.att[k]).sum(-1)
        v = conv.value[k](xs[st]).view(-1, H, D)
        for i in torch.unique(dst).tolist():
            m = dst == i
            a = torch.softmax(logit[m], dim=0)                       # [deg, H]
            out[dt][i] = out[dt][i] + (a[:, :, None] * v[src[m]]).sum(0)
    flat = [o.reshape(o.shape[0], H * D) if conv.concat else o.mean(1) for o in out]
    return [f + conv.bias for f in flat]


def test_relational_layer_matches_the_dense_formula_in_values_and_gradients():
    torch.manual_seed(0)
    sizes, offsets, rel_types, ei, attr, kind = toy_graph()
    graph = relational_graph(sizes, offsets, rel_types, ei, attr, kind)
    assert [r.kind for r in graph.relations] == [0, 1, 2, 3]                  # the empty relation is left out
    for heads, concat in ((3, True), (1, False)):
        conv = RelationalGATv2Conv(4, 5, heads, len(rel_types), 1, att_dim=2, concat=concat).double()
        xs = [torch.randn(n, 4, dtype=torch.float64, requires_grad=True) for n in sizes]
        g32 = relational_graph(sizes, offsets, rel_types, ei, attr.double(), kind)
        got = conv(xs, g32)
        want = reference(conv, xs, sizes, offsets, rel_types, ei, attr.double(), kind)
        for a, b in zip(got, want):
            assert torch.allclose(a, b, rtol=0, atol=1e-12)
        w = [torch.randn_like(a) for a in got]
        params = xs + list(conv.parameters())
        grads_got = torch.autograd.grad(sum((a * b).sum() for a, b in zip(got, w)), params, allow_unused=True)
        want = reference(conv, xs, sizes, offsets, rel_types, ei, attr.double(), kind)
        grads_want = torch.autograd.grad(sum((a * b).sum() for a, b in zip(want, w)), params, allow_unused=True)
        for p, a, b in zip(params, grads_got, grads_want):
            a = torch.zeros_like(p) if a is None else a
            b = torch.zeros_like(p) if b is None else b
            assert torch.allclose(a, b, rtol=0, atol=1e-12)


def test_both_encoders_train_on_the_same_graph_and_the_relational_one_keeps_relations_apart():
    from tests.test_graph import tiny_pairs, tiny_tables

    t = tiny_tables()
    g = build.build_graph(t, tiny_pairs(t.foods))
    for enc in ("relational", "typed"):
        res = gat.train_gat(g, gat.GATConfig(epochs=6, encoder=enc), progress=False)
        assert res.history[-1]["loss"] < res.history[0]["loss"]
        assert gat.finite(res)
        assert res.embeddings["food"].shape == (40, 64)
    model = gat.train_gat(g, gat.GATConfig(epochs=1), progress=False).model
    n_rel = len(build.EDGE_TYPES)
    assert model.encoder.conv1.att.shape[0] == n_rel and len(model.encoder.conv1.value) == n_rel


def test_held_out_negatives_are_never_training_negatives():
    from assets.graph.gat.dataset import prepare, sample_non_edges
    from tests.test_graph import tiny_pairs, tiny_tables

    t = tiny_tables()
    g = build.build_graph(t, tiny_pairs(t.foods))
    rng = np.random.default_rng(0)
    ts = prepare(g, gat.GATConfig(), None, rng, torch.device("cpu"))
    held = set((ts.val_neg[0] * ts.n_nut + ts.val_neg[1]).tolist()) | set((ts.test_neg[0] * ts.n_nut + ts.test_neg[1]).tolist())
    assert len(held) == ts.val_neg.shape[1] + ts.test_neg.shape[1]           # drawn without repeats
    ei = g["food", "contains", "nutrient"].edge_index.numpy()
    assert not held & set((ei[0] * ts.n_nut + ei[1]).tolist())               # they are non-edges
    for _ in range(20):
        neg = sample_non_edges(ts.n_food, ts.n_nut, 200, ts.known, rng)
        assert not held & set((neg[0] * ts.n_nut + neg[1]).tolist())
