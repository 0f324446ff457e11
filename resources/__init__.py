"""Dagster resources: data sources, artifact store, knowledge base, text encoder, MLflow tracker."""
from resources.core import ArtifactStore, DataSources, KnowledgeBaseDB, TextEncoderResource
from resources.tracking import MlflowTracker

__all__ = ["ArtifactStore", "DataSources", "KnowledgeBaseDB", "TextEncoderResource", "MlflowTracker"]
