"""The GATv2 encoder of the food graph: ``model`` (config, encoder, heads, typed graph), ``dataset`` (edge split,
standardized targets, sampled non-edges), ``training`` (the ``train()`` step, ``evaluate()`` and the
:func:`train_gat` loop) and ``artifacts`` (export for the runtime).

The names below are the package's public API (``from assets.graph import gat``; ``gat.train_gat(...)``).
"""
from assets.graph.gat.artifacts import export, recipe_vectors
from assets.graph.gat.model import FoodGraphModel, GATConfig, GATv2Encoder, TypedGraph, typed_graph
from assets.graph.gat.training import TrainResult, evaluate, finite, train, train_gat

__all__ = ["GATConfig", "GATv2Encoder", "FoodGraphModel", "TypedGraph", "typed_graph", "TrainResult", "train",
           "evaluate", "train_gat", "finite", "recipe_vectors", "export"]
