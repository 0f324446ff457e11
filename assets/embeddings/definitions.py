"""Text embedding index assets."""

from dagster import AssetExecutionContext, MaterializeResult, asset

from assets.embeddings.food_index import build_food_text_index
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


RECIPE_MAX_TOKENS = 48   # title and the first ingredients; longer inputs cost time and add little


@asset(group_name="embeddings", code_version="1", deps=["recipe_knowledge"],
       description="L2-normalized text embeddings of every recipe (title + grounded ingredient names).")
def recipe_text_index(context: AssetExecutionContext, store: ArtifactStore,
                      text_encoder: TextEncoderResource) -> MaterializeResult:
    import duckdb

    from assets.recipes.definitions import RECIPE_DB
    from runtime.artifacts import RECIPE_INDEX_NAME, EmbeddingIndex

    with duckdb.connect(str(store.layout.root / RECIPE_DB), read_only=True) as con:
        rows = con.execute("""select r.recipe_id, r.title || ': ' || coalesce(string_agg(distinct l.food, ', '), '')
            from recipes r left join recipe_ingredient_lines l on l.recipe_id = r.recipe_id and l.grounded
            group by r.recipe_id, r.title order by r.recipe_id""").fetchall()
    encoder = text_encoder.get()
    vecs = encoder.encode([r[1] for r in rows], progress=True, max_tokens=RECIPE_MAX_TOKENS)
    index = EmbeddingIndex.build([r[0] for r in rows], vecs, model=encoder.model_name, text="title + ingredients",
                                 max_tokens=RECIPE_MAX_TOKENS)
    folder = store.layout.index_dir(RECIPE_INDEX_NAME)
    index.save(folder)
    return MaterializeResult(metadata={"dagster/row_count": index.manifest["rows"], "dim": index.manifest["dim"],
                                       "path": str(folder)})
