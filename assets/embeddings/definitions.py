"""Text embedding index assets."""

from dagster import AssetExecutionContext, MaterializeResult, asset

from assets.embeddings.food_index import FOOD_INDEX_NAME, build_food_text_index
from assets.knowledge_base.definitions import kb_checksum
from resources import ArtifactStore, KnowledgeBaseDB, TextEncoderResource


@asset(group_name="embeddings", code_version="1", deps=["knowledge_base"],
       description="L2-normalized text embeddings of every canonical food name, with ids and a manifest.")
def food_text_index(context: AssetExecutionContext, kb: KnowledgeBaseDB, store: ArtifactStore,
                    text_encoder: TextEncoderResource) -> MaterializeResult:
    index = build_food_text_index(kb.kb_path, text_encoder.get(), kb_checksum(kb.kb_path))
    folder = store.layout.index_dir(FOOD_INDEX_NAME)
    index.save(folder)
    return MaterializeResult(metadata={"dagster/row_count": index.manifest["rows"], "dim": index.manifest["dim"],
                                       "model": index.manifest["model"], "path": str(folder)})
