"""Graph assets: the food–nutrient–recipe–tag graph and the GATv2 encoder trained on it.

A trained GAT is kept in a content-addressed cache (``<home>/cache/gat/``) under the digest of everything the
training reads: every tensor and id list of the graph, the food categories, the training settings (threads
left out), the training code and the torch / torch-geometric versions. A graph rebuilt unchanged (a recipe
whose foods are unchanged) therefore re-exports the embeddings without retraining.
"""
import json
from typing import Optional

from dagster import AssetCheckResult, AssetExecutionContext, Config, MaterializeResult, MetadataValue, asset, asset_check
from pydantic import Field

from assets.build_cache import ResultCache, cache_dir, code_version, digest, library_versions
from assets.graph import build, gat
from resources import ArtifactStore, DataSources, KnowledgeBaseDB, MlflowTracker
from resources.compute import CpuShare
from runtime.artifacts import GRAPH_NAME, atomic_path
from runtime.config import RECIPE_DB

CODE_VERSION = code_version(__name__)             # changes with any code these assets run
TRAINING_CODE = "assets.graph.gat.training"       # the modules a trained model depends on

SUBS_FILE = "healthyfoodsubs/final_substitution_2023.csv"
# the build's GAT stops once ReduceLROnPlateau has cut the rate from 2e-3 to under 1e-4: on the whole graph that
# is near epoch 40, where validation has stopped improving (val AUC 0.824 at epoch 40, 0.827 at 90; val RMSE
# flat from epoch 15); the HealthyFoodSubs splits train their own GAT to the paper's 90 epochs
MIN_LR = 1e-4


class GraphConfig(Config):
    """What goes into the runtime graph."""

    max_recipes: Optional[int] = Field(default=None, description="Recipe nodes: None = every recipe with 3 or more "
                                                                 "grounded foods; a number = a deterministic sample.")
    min_nutrient_share: float = Field(default=0.10, description="Nutrient nodes: those carried by at least this "
                                                                "share of foods (plus the core set).")
    substitutions: str = Field(default=SUBS_FILE, description="Substitution pair file, relative to the data dir.")


class GATTrainConfig(Config):
    """GATv2 training settings (defaults are the paper's)."""

    epochs: int = Field(default=90, description="Training epochs (at most).")
    min_lr: Optional[float] = Field(default=MIN_LR, description="Stop once the plateau schedule has taken the "
                                                               "learning rate under this; null trains every "
                                                               "epoch.")
    encoder: str = Field(default="relational", description="'relational' (per-relation attention, sparse "
                                                           "aggregation) or 'typed' (stock PyG GATv2Conv).")
    seed: int = Field(default=0, description="Seed for the edge split, sampling and initialization.")
    device: Optional[str] = Field(default=None, description="'cpu' or 'cuda'; default cuda when available.")


def _graph_path(store: ArtifactStore):
    return store.layout.index_dir(GRAPH_NAME) / "graph.pt"


@asset(group_name="graph", code_version=CODE_VERSION, deps=["knowledge_base", "recipe_knowledge"],
       description="HeteroData graph: every KB food, every nutrient carried by 10 % of foods, every recipe with "
                   "three or more grounded foods and its tags, with food–nutrient (log amount), recipe–food, "
                   "recipe–tag and HealthyFoodSubs substitution edges.")
def food_graph(context: AssetExecutionContext, config: GraphConfig, data: DataSources, kb: KnowledgeBaseDB,
               store: ArtifactStore) -> MaterializeResult:
    import torch

    tables = build.read_graph_tables(kb.kb_path, store.layout.root / RECIPE_DB,
                                     build.GraphSpec(max_recipes=config.max_recipes,
                                                     min_nutrient_share=config.min_nutrient_share))
    pairs = build.load_substitution_pairs(data.root / config.substitutions, kb.kb_path)
    graph = build.build_graph(tables, pairs)
    edges = build.check_graph(graph, {"food": len(tables.foods)})
    path = _graph_path(store)
    with atomic_path(path) as tmp:
        torch.save({"graph": graph, "tables": tables}, tmp)
    counts = {nt: int(graph[nt].num_nodes) for nt in build.NODE_TYPES}
    return MaterializeResult(metadata={**{f"nodes_{k}": v for k, v in counts.items()},
                                       **{f"edges_{k}": v for k, v in edges.items()},
                                       "substitution_pairs": len(pairs), "path": str(path)})


@asset_check(asset=food_graph, blocking=True, description="No dangling edges; food and nutrient node counts equal "
                                                          "the knowledge base's.")
def food_graph_structure(kb: KnowledgeBaseDB, store: ArtifactStore) -> AssetCheckResult:
    import torch

    saved = torch.load(_graph_path(store), weights_only=False)
    graph = saved["graph"]
    with kb.connect() as con:
        n_food = con.execute("select count(*) from foods").fetchone()[0]
    try:
        build.check_graph(graph, {"food": n_food, "nutrient": len(saved["tables"].nutrients)})
    except build.GraphInvalid as exc:
        return AssetCheckResult(passed=False, metadata={"error": str(exc)})
    return AssetCheckResult(passed=True, metadata={"food_nodes": n_food})


@asset(group_name="graph", code_version=CODE_VERSION, deps=["food_graph"],
       description="Relation-aware GATv2 encoder (multi-task) and the 64-d embedding of every node, with id "
                   "manifests.")
def gat_embeddings(context: AssetExecutionContext, config: GATTrainConfig, kb: KnowledgeBaseDB,
                   store: ArtifactStore, tracker: MlflowTracker) -> MaterializeResult:
    import torch

    saved = torch.load(_graph_path(store), weights_only=False)
    graph, tables = saved["graph"], saved["tables"]
    cfg = gat.GATConfig(epochs=config.epochs, seed=config.seed, encoder=config.encoder, min_lr=config.min_lr)
    categories = build.food_categories(kb.kb_path, graph["food"].ids)
    key = training_key(graph, cfg, categories, config.device)
    trained = ResultCache(cache_dir(store.layout.root) / "gat")
    with tracker.run(context) as mlflow, CpuShare("gat_embeddings", context.log.info) as cpu:
        mlflow.log_params({k: str(v) for k, v in cfg.__dict__.items() if k != "threads"})
        mlflow.set_tag("training_key", key)
        result = trained.get(key)
        cache_hit = result is not None
        if cache_hit:
            context.log.info(f"GAT training cache hit ({key[:12]}): the graph, settings and code are those of a "
                             f"model trained before ({result.metrics['train_s']:.0f} s saved); exporting it")
            mlflow.set_tag("training", "cache hit")
        else:
            cfg.threads = cpu.threads
            result = gat.train_gat(graph, cfg, food_category=categories,
                                   on_epoch=lambda e, row: (mlflow.log_metrics(row, step=e), cpu.checkpoint()),
                                   progress=False, device=config.device, log=context.log.info)
            trained.put(key, result)
            mlflow.set_tag("training", "trained")
        mlflow.log_metrics({f"final_{k}": float(v) for k, v in result.metrics.items()})
        run_id = tracker.active_run_id()
        paths = gat.export(result, graph, tables, store.layout.artifacts, {"mlflow_run_id": run_id,
                                                                           "training_key": key})
        mlflow.log_artifact(str(paths["model"] / "config.json"))
        mlflow.log_artifact(str(paths["model"] / "metrics.json"))
    if not gat.finite(result):
        raise FloatingPointError("GAT weights or embeddings are not finite; nothing useful to export")
    m = result.metrics
    return MaterializeResult(metadata={**{k: float(v) for k, v in m.items()}, "mlflow_run_id": run_id,
                                       "model": str(paths["model"]),
                                       "summary": MetadataValue.md(
                                           f"| test AUC | test RMSE (log) | s/epoch | total s |\n|---|---|---|---|\n"
                                           f"| {m['test_existence_auc']:.3f} | {m['test_rmse_log']:.3f} | "
                                           f"{m['epoch_s_mean']:.1f} | {m['train_s']:.0f} |"),
                                       "training_cache": "hit" if cache_hit else "miss"})


@asset_check(asset=gat_embeddings, blocking=True, description="Every weight and every embedding is finite.")
def gat_finite(store: ArtifactStore) -> AssetCheckResult:
    import numpy as np
    import torch

    from runtime.artifacts import GAT_MODEL_NAME, GAT_NODE_INDEX_NAME, EmbeddingIndex

    state = torch.load(store.layout.index_dir(GAT_MODEL_NAME) / "state_dict.pt", weights_only=True)
    weights_ok = all(bool(torch.isfinite(v).all()) for v in state.values())
    emb = EmbeddingIndex.load(store.layout.index_dir(GAT_NODE_INDEX_NAME))
    emb_ok = bool(np.isfinite(emb.vectors).all())
    metrics = json.loads((store.layout.index_dir(GAT_MODEL_NAME) / "metrics.json").read_text())
    return AssetCheckResult(passed=weights_ok and emb_ok, metadata={"weights_finite": weights_ok,
                                                                   "embeddings_finite": emb_ok,
                                                                   "test_existence_auc": metrics["test_existence_auc"]})


def graph_digest(data) -> str:
    """SHA-256 of every id list, count and tensor of a ``HeteroData`` graph, store by store in a fixed order.

    Edges are hashed in a canonical order (sorted by source, target and attributes): the tables are read from
    DuckDB without an ORDER BY, so the same graph comes back with its edges in another order."""
    import hashlib

    import numpy as np
    import torch

    def update(h, t: torch.Tensor) -> None:
        t = t.detach().cpu().contiguous()
        h.update(f"{t.dtype}{tuple(t.shape)}".encode())
        h.update(t.numpy().tobytes())

    h = hashlib.sha256()
    for nt in sorted(data.node_types):
        store = data[nt]
        h.update(f"node {nt}".encode())
        for k in sorted(store.keys()):
            v = store[k]
            h.update(f"|{k}:".encode())
            update(h, v) if isinstance(v, torch.Tensor) else h.update(json.dumps(v, default=str).encode())
    for et in sorted(data.edge_types):
        store = data[et]
        h.update(f"edge {et}".encode())
        ei = store["edge_index"]
        per_edge = {k: store[k] for k in sorted(store.keys()) if k != "edge_index" and isinstance(store[k], torch.Tensor)
                    and store[k].dim() and store[k].shape[0] == ei.shape[1]}
        order = torch.zeros(0, dtype=torch.long)
        if ei.shape[1]:
            cols = [ei[0].numpy(), ei[1].numpy()] + [c for v in per_edge.values()
                                                     for c in v.reshape(ei.shape[1], -1).T.numpy()]
            order = torch.as_tensor(np.lexsort(cols[::-1]))
        update(h, ei[:, order])
        for k in sorted(store.keys()):
            if k == "edge_index":
                continue
            h.update(f"|{k}:".encode())
            v = store[k]
            if k in per_edge:
                update(h, v[order])
            elif isinstance(v, torch.Tensor):
                update(h, v)
            else:
                h.update(json.dumps(v, default=str).encode())
    return h.hexdigest()


def training_key(graph, cfg, food_category, device: Optional[str]) -> str:
    """The GAT training cache key: graph content, food categories, settings (not threads), code, libraries."""
    import numpy as np

    settings = {k: v for k, v in cfg.__dict__.items() if k != "threads"}
    cats = None if food_category is None else digest(np.asarray(food_category).tolist())
    libs = {k: v for k, v in library_versions().items() if k in ("python", "numpy", "torch", "torch_geometric",
                                                                  "scikit-learn")}
    return digest({"graph": graph_digest(graph), "categories": cats, "settings": settings, "device": device,
                   "code": code_version(TRAINING_CODE), "libraries": libs})


graph_checks = [food_graph_structure, gat_finite]
