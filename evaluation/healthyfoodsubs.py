"""HealthyFoodSubs substitution benchmark, reproducing the authors' protocol (see the data's PROVENANCE.md).

Per split (seeded, 80/10/10 over the substitution pairs): the graph is rebuilt with the training pairs only,
the GATv2 is retrained, and every test query (a unique source food of a test pair) is ranked against the SR
vocabulary with the runtime's hybrid primitive. For each relevant substitute s the rank is taken inside
**s's** SR food group (the query itself excluded, other relevant items left in). Metrics per query:
AP, RR, hit@5, hit@10; aggregated as MAP, MRR, RR@5, RR@10 (the "recall rate" = hit rate).

Two relevant sets:
* ``faithful``: G(q) is q's full substitute set from the whole file, as in the authors' code, so substitutes
  whose pairs were training edges count too (a leak the published numbers include);
* ``leak_free``: G(q) minus every substitute whose pair (either direction) was a training edge; queries left
  with nothing relevant are dropped.

A pair and its reverse always fall in the same part of a split, so no test pair reaches training through the
reverse direction (the authors' directed split allows that; the faithful relevant set leaks far more anyway).
"""
from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from runtime.retrieval import hybrid_scores

PUBLISHED = {  # MAP / RR@5 / RR@10 in %, as cited by the Nutri-ATLAS paper
    "RDF2Vec": (15.4, 35.9, 43.8), "GraphSAGE": (27.4, 57.7, 69.3), "GAT": (34.5, 68.0, 75.7),
    "Nutri-ATLAS GATv2": (33.2, 73.5, 81.2), "Nutri-ATLAS Text": (18.6, 52.5, 68.0),
    "Nutri-ATLAS Hybrid": (37.9, 80.7, 90.1),
}
RANKERS = {"GAT": 1.0, "Text": 0.0, "Hybrid": 0.5}
ALPHAS = [round(a, 1) for a in np.linspace(0, 1, 11)]
METRICS = ("MAP", "MRR", "RR@5", "RR@10")


# --------------------------------------------------------------------------- metric code


def average_precision(ranks: list[int]) -> float:
    """AP over one query's relevant ranks: mean over r of |{r' <= r}| / r."""
    rs = np.sort(np.asarray(ranks, dtype=float))
    return float(np.mean(np.arange(1, len(rs) + 1) / rs)) if len(rs) else 0.0


def query_metrics(ranks: list[int]) -> dict[str, float]:
    """AP, RR, hit@5 and hit@10 of one query from the ranks of its relevant items."""
    best = min(ranks)
    return {"AP": average_precision(ranks), "RR": 1.0 / best, "hit@5": float(best <= 5), "hit@10": float(best <= 10)}


def category_ranks(scores: np.ndarray, query: int, relevant: list[int], category: np.ndarray) -> list[int]:
    """Rank of each relevant item among the vocabulary items in *its own* category, query excluded.

    rank = 1 + number of same-category items scored above it (other relevant items are not removed)."""
    out = []
    for s in relevant:
        pool = category == category[s]
        pool[query] = False
        out.append(1 + int(np.count_nonzero(scores[pool] > scores[s])))
    return out


def aggregate(per_query: list[dict[str, float]]) -> dict[str, float]:
    """MAP, MRR, RR@5, RR@10 (fractions) over queries."""
    if not per_query:
        return {m: float("nan") for m in METRICS} | {"queries": 0}
    df = pd.DataFrame(per_query)
    return {"MAP": float(df.AP.mean()), "MRR": float(df.RR.mean()), "RR@5": float(df["hit@5"].mean()),
            "RR@10": float(df["hit@10"].mean()), "queries": len(df)}


# --------------------------------------------------------------------------- protocol pieces


def load_categories(path: Path) -> dict[str, str]:
    """``sr:NNNNN`` -> SR food group code, from ``food_category.csv`` (NDB numbers left-padded to 5 digits)."""
    df = pd.read_csv(path, dtype=str)
    return dict(zip("sr:" + df.NDB_No.str.zfill(5), df.FdGrp_Cd))


def split_pairs(pairs: pd.DataFrame, seed: int, frac: tuple[float, float, float] = (0.8, 0.1, 0.1)
                ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Seeded random split; a pair and its reverse share one part."""
    key = pairs.apply(lambda r: "|".join(sorted((r["query"], r["substitute"]))), axis=1)
    groups = key.unique()
    perm = np.random.default_rng(seed).permutation(len(groups))
    n_tr, n_va = int(round(frac[0] * len(groups))), int(round(frac[1] * len(groups)))
    part = {groups[i]: (0 if j < n_tr else 1 if j < n_tr + n_va else 2) for j, i in enumerate(perm)}
    which = key.map(part)
    return tuple(pairs[which == k].reset_index(drop=True) for k in range(3))  # type: ignore[return-value]


def relevant_sets(pairs: pd.DataFrame) -> dict[str, set[str]]:
    """G(q) over the whole file."""
    return pairs.groupby("query").substitute.apply(set).to_dict()


def leak_free_sets(relevant: dict[str, set[str]], train: pd.DataFrame) -> dict[str, set[str]]:
    """G(q) without substitutes whose pair (either direction) was a training edge."""
    seen = set(zip(train["query"], train["substitute"])) | set(zip(train["substitute"], train["query"]))
    return {q: {s for s in g if (q, s) not in seen} for q, g in relevant.items()}


@dataclass
class Vocabulary:
    """The ranked universe: SR foods that have a category, a text vector and a GAT vector (row-aligned)."""

    ids: list[str]
    category: np.ndarray
    text: np.ndarray
    pos: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.pos = {f: i for i, f in enumerate(self.ids)}


def make_vocabulary(categories: dict[str, str], text_ids: list[str], text_vectors: np.ndarray) -> Vocabulary:
    """Restrict to foods with both a category and a text vector."""
    tpos = {f: i for i, f in enumerate(text_ids)}
    ids = sorted(f for f in categories if f in tpos)
    codes = {c: i for i, c in enumerate(sorted({categories[f] for f in ids}))}
    return Vocabulary(ids, np.array([codes[categories[f]] for f in ids]), text_vectors[[tpos[f] for f in ids]])


def evaluate_rankings(vocab: Vocabulary, gat: np.ndarray, queries: list[str], relevant: dict[str, set[str]],
                      alphas: list[float]) -> dict[float, dict[str, float]]:
    """Metrics per α for the given queries; scores come from :func:`runtime.retrieval.hybrid_scores`."""
    qs = [q for q in queries if q in vocab.pos and any(s in vocab.pos for s in relevant.get(q, ()))]
    rows = np.array([vocab.pos[q] for q in qs], dtype=np.int64)
    out = {}
    for a in alphas:
        scores = hybrid_scores(vocab.text[rows], vocab.text, gat[rows], gat, alpha=a) if len(rows) else None
        per_q = []
        for i, q in enumerate(qs):
            rel = [vocab.pos[s] for s in relevant[q] if s in vocab.pos]
            per_q.append(query_metrics(category_ranks(scores[i], vocab.pos[q], rel, vocab.category)))
        out[a] = aggregate(per_q)
    return out


# --------------------------------------------------------------------------- the harness


@dataclass
class SubsConfig:
    """Benchmark settings; every path is config so the harness runs unchanged on other rows."""

    pairs_path: str
    categories_path: str
    splits: int = 10
    seed: int = 0
    epochs: int = 90
    alphas: list[float] = field(default_factory=lambda: list(ALPHAS))


def file_checksum(*paths: Path) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()[:16]


def run_splits(cfg: SubsConfig, pairs: pd.DataFrame, vocab: Vocabulary,
               train_split: Callable[[pd.DataFrame, pd.DataFrame, int], tuple[np.ndarray, list[str], dict]],
               on_split: Callable[[int, dict], None] | None = None) -> dict:
    """Run every split: ``train_split(train_pairs, test_pairs, seed)`` returns (food GAT matrix, its food ids,
    training metrics) after rebuilding the graph and retraining without the test pairs."""
    from runtime.artifacts import l2_normalize

    relevant = relevant_sets(pairs)
    per_split = []
    for k in range(cfg.splits):
        seed = cfg.seed + k
        train, _val, test = split_pairs(pairs, seed)
        gat_mat, gat_ids, train_metrics = train_split(train, test, seed)
        gpos = {f: i for i, f in enumerate(gat_ids)}
        gat = l2_normalize(gat_mat[[gpos[f] for f in vocab.ids]])
        queries = sorted(test["query"].unique())
        faithful = evaluate_rankings(vocab, gat, queries, relevant, cfg.alphas)
        leak_free = evaluate_rankings(vocab, gat, queries, leak_free_sets(relevant, train), cfg.alphas)
        row = {"split": k, "seed": seed, "train_pairs": len(train), "test_pairs": len(test),
               "test_queries": len(queries), "training": train_metrics,
               "faithful": {str(a): m for a, m in faithful.items()},
               "leak_free": {str(a): m for a, m in leak_free.items()}}
        per_split.append(row)
        if on_split is not None:
            on_split(k, row)
    return summarize(cfg, per_split)


def summarize(cfg: SubsConfig, per_split: list[dict]) -> dict:
    """Mean ± std over splits per ranker and variant, the α sweep and the comparison table."""
    def stats(variant: str, alpha: float) -> dict:
        rows = [s[variant][str(alpha)] for s in per_split]
        out = {}
        for m in METRICS:
            v = np.array([r[m] for r in rows], dtype=float)
            out[m] = {"mean": float(np.nanmean(v)), "std": float(np.nanstd(v))}
        out["queries_mean"] = float(np.mean([r["queries"] for r in rows]))
        return out

    report = {"config": asdict(cfg), "splits_run": len(per_split), "per_split": per_split, "rankers": {},
              "alpha_sweep": {}}
    for variant in ("faithful", "leak_free"):
        report["rankers"][variant] = {name: stats(variant, a) for name, a in RANKERS.items()}
        report["alpha_sweep"][variant] = {str(a): stats(variant, a) for a in cfg.alphas}
    report["comparison_table"] = comparison_table(report)
    return report


def comparison_table(report: dict) -> str:
    """Markdown table: ours (faithful and leak-free) beside the published figures, MAP/RR@5/RR@10 in %."""
    lines = ["| model | MAP | RR@5 | RR@10 | source |", "|---|---|---|---|---|"]
    for name, (a, b, c) in PUBLISHED.items():
        lines.append(f"| {name} | {a:.1f} | {b:.1f} | {c:.1f} | published |")
    for variant in ("faithful", "leak_free"):
        for name, st in report["rankers"][variant].items():
            cells = " | ".join(f"{100 * st[m]['mean']:.1f} ± {100 * st[m]['std']:.1f}" for m in ("MAP", "RR@5", "RR@10"))
            lines.append(f"| ours {name} ({variant}) | {cells} | {report['splits_run']} splits |")
    return "\n".join(lines)


# what every merged report must share: the same rows, vocabulary, graph and knowledge base
SAME_BENCHMARK = ("pairs", "pairs_dropped", "vocabulary", "data_checksum", "text_model", "graph_spec", "kb_checksum")


def merge_reports(reports: list[dict]) -> dict:
    """One report from several runs over disjoint split seeds (split batches run one after another, or one
    report per split partition). Reports of another protocol (epochs, α grid, data, graph, knowledge base)
    are refused: their splits are not samples of the same benchmark."""
    if not reports:
        raise ValueError("no HealthyFoodSubs reports to merge")
    per_split = sorted((s for r in reports for s in r["per_split"]), key=lambda s: s["seed"])
    seeds = [s["seed"] for s in per_split]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"split seeds overlap across reports: {seeds}")
    base = reports[0]
    protocol = {k: v for k, v in base["config"].items() if k not in ("splits", "seed")}
    for r in reports[1:]:
        other = {k: v for k, v in r["config"].items() if k not in ("splits", "seed")}
        if other != protocol:
            diff = sorted(k for k in protocol.keys() | other.keys() if protocol.get(k) != other.get(k))
            raise ValueError(f"reports disagree on the protocol ({', '.join(diff)}); they are not the same benchmark")
    cfg = SubsConfig(**{**base["config"], "splits": len(per_split), "seed": min(seeds)})
    merged = summarize(cfg, per_split)
    for key in SAME_BENCHMARK:
        if any(r.get(key) != base.get(key) for r in reports):
            raise ValueError(f"reports disagree on {key}; they are not the same benchmark")
        if key in base:
            merged[key] = base[key]
    merged["seeds"] = seeds
    return merged
