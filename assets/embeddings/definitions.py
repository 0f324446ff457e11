"""Text embedding index assets.

Both indexes go through the text encoder's content-addressed vector cache (``<home>/cache/text_vectors.sqlite``,
keyed by the encoder's identity, the truncation length and the exact text): a rebuild embeds only texts that
are new or changed. Each holds a :class:`resources.compute.CpuShare` while encoding, so an index built beside
the GAT shares the cores instead of oversubscribing them.
"""

from dagster import AssetExecutionContext, Config, MaterializeResult, asset
from pydantic import Field

from assets.build_cache import code_version
from assets.embeddings.food_index import build_food_text_index
from assets.embeddings.recipe_index import RECIPE_MAX_TOKENS, RECIPE_TEXT, RECIPE_TEXTS, build_recipe_text_index
from resources import ArtifactStore, KnowledgeBaseDB, TextEncoderResource
from resources.compute import CpuShare
from runtime.artifacts import FOOD_INDEX_NAME, RECIPE_INDEX_NAME
from runtime.config import RECIPE_DB
from runtime.kb import kb_checksum


CODE_VERSION = code_version(__name__)     # changes with any code these assets run


class RecipeIndexConfig(Config):
    """What text of a recipe is embedded, and how much of it."""

    text: str = Field(default=RECIPE_TEXT, description=f"One of {', '.join(RECIPE_TEXTS)} "
                                                       "(see assets/embeddings/recipe_index.py).")
    max_tokens: int = Field(default=RECIPE_MAX_TOKENS, description="Truncation length in tokens.")


def _cache_metadata(manifest: dict) -> dict:
    return {"encoded": manifest["encoded"], "from_cache": manifest["cached"]}


@asset(group_name="embeddings", code_version=CODE_VERSION, deps=["knowledge_base"],
       description="L2-normalized text embeddings of every canonical food name, with ids and a manifest.")
def food_text_index(context: AssetExecutionContext, kb: KnowledgeBaseDB, store: ArtifactStore,
                    text_encoder: TextEncoderResource) -> MaterializeResult:
    with CpuShare("food_text_index", context.log.info) as cpu:
        index = build_food_text_index(kb.kb_path, text_encoder.get(), kb_checksum(kb.kb_path),
                                      cache=text_encoder.vector_cache(store.layout.root), progress=False,
                                      on_batch=cpu.checkpoint)
    folder = store.layout.index_dir(FOOD_INDEX_NAME)
    index.save(folder)
    context.log.info(f"food text index: {index.manifest['encoded']:,} names encoded, "
                     f"{index.manifest['cached']:,} from the vector cache")
    return MaterializeResult(metadata={"dagster/row_count": index.manifest["rows"], "dim": index.manifest["dim"],
                                       "model": index.manifest["model"], "path": str(folder),
                                       **_cache_metadata(index.manifest)})


@asset(group_name="embeddings", code_version=CODE_VERSION,
       deps=["recipe_knowledge"],
       description="L2-normalized text embeddings of every recipe (by default its title and its five "
                   "heaviest grounded foods; see assets/embeddings/recipe_index.py).")
def recipe_text_index(context: AssetExecutionContext, config: RecipeIndexConfig, store: ArtifactStore,
                      text_encoder: TextEncoderResource) -> MaterializeResult:
    with CpuShare("recipe_text_index", context.log.info) as cpu:
        index = build_recipe_text_index(store.layout.root / RECIPE_DB, text_encoder.get(), progress=False,
                                        log=context.log.info, cache=text_encoder.vector_cache(store.layout.root),
                                        max_tokens=config.max_tokens, text=config.text, on_batch=cpu.checkpoint)
    folder = store.layout.index_dir(RECIPE_INDEX_NAME)
    index.save(folder)
    context.log.info(f"recipe text index: {index.manifest['encoded']:,} recipes encoded, "
                     f"{index.manifest['cached']:,} from the vector cache")
    return MaterializeResult(metadata={"dagster/row_count": index.manifest["rows"], "dim": index.manifest["dim"],
                                       "path": str(folder), "text": index.manifest["text"],
                                       "max_tokens": config.max_tokens, **_cache_metadata(index.manifest)})
