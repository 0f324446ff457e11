"""Text embedding index assets."""

from dagster import AssetExecutionContext, MaterializeResult, asset

from assets.embeddings.food_index import build_food_text_index
from assets.embeddings.recipe_index import build_recipe_text_index
from runtime.kb import kb_checksum
from resources import ArtifactStore, KnowledgeBaseDB, TextEncoderResource
from runtime.artifacts import FOOD_INDEX_NAME


@asset(group_name="embeddings", code_version="1", deps=["knowledge_base"],
       description="L2-normalized text embeddings of every canonical food name, with ids and a manifest.")
def food_text_index(context: AssetExecutionContext, kb: KnowledgeBaseDB, store: ArtifactStore,
                    text_encoder: TextEncoderResource) -> MaterializeResult:
    index = build_food_text_index(kb.kb_path, text_encoder.get(), kb_checksum(kb.kb_path))
    folder = store.layout.index_dir(FOOD_INDEX_NAME)
    index.save(folder)
    return MaterializeResult(metadata={"dagster/row_count": index.manifest["rows"], "dim": index.manifest["dim"],
                                       "model": index.manifest["model"], "path": str(folder)})


@asset(group_name="embeddings", code_version="1", deps=["recipe_knowledge"],
       description="L2-normalized text embeddings of every recipe (title + grounded ingredient names).")
def recipe_text_index(context: AssetExecutionContext, store: ArtifactStore,
                      text_encoder: TextEncoderResource) -> MaterializeResult:
    from assets.recipes.definitions import RECIPE_DB
    from runtime.artifacts import RECIPE_INDEX_NAME

    index = build_recipe_text_index(store.layout.root / RECIPE_DB, text_encoder.get(), log=context.log.info)
    folder = store.layout.index_dir(RECIPE_INDEX_NAME)
    index.save(folder)
    return MaterializeResult(metadata={"dagster/row_count": index.manifest["rows"], "dim": index.manifest["dim"],
                                       "path": str(folder)})
