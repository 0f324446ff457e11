"""The knowledge base asset (dedup + atomic DuckDB build) and its blocking checks."""


from dagster import (AssetCheckResult, AssetExecutionContext, Config, MaterializeResult, MetadataValue, asset,
                     asset_check)
from pydantic import Field

from assets.ingest.usda import SourceRecords, nutrient_definitions
from assets.knowledge_base import checks
from assets.knowledge_base.build import build_knowledge_base
from assets.knowledge_base.dedup import PRIORITY, DedupConfig, deduplicate
from resources import ArtifactStore, DataSources, KnowledgeBaseDB, MlflowTracker, TextEncoderResource



class KnowledgeBaseConfig(Config):
    """Merge thresholds (see ``assets/knowledge_base/dedup.py``)."""

    foundation_text: float = Field(default=0.90, description="Name cosine needed to merge Foundation into SR.")
    foundation_nutrient: float = Field(default=0.80, description="Profile similarity needed for that merge.")
    cross_text: float = Field(default=0.95, description="Name cosine needed to merge FNDDS into SR/Foundation.")
    cross_nutrient: float = Field(default=0.90, description="Profile similarity needed for that merge.")


@asset(group_name="knowledge_base", code_version="1",
       deps=["sr28_records", "sr_legacy_records", "foundation_records", "fndds_records"],
       description="Canonical foods in DuckDB: foods, nutrients, food_nutrients, food_portions, food_categories, "
                   "source_records (crosswalk). Built in a temporary file and renamed after all checks pass.")
def knowledge_base(context: AssetExecutionContext, config: KnowledgeBaseConfig, data: DataSources,
                   store: ArtifactStore, kb: KnowledgeBaseDB, text_encoder: TextEncoderResource,
                   tracker: MlflowTracker) -> MaterializeResult:
    sources = {s: SourceRecords.load(s, store.staging_dir(s)) for s in ["sr28", "sr_legacy", *PRIORITY[1:]]}
    encoder = text_encoder.get()
    cfg = DedupConfig(foundation_text=config.foundation_text, foundation_nutrient=config.foundation_nutrient,
                      cross_text=config.cross_text, cross_nutrient=config.cross_nutrient)
    with tracker.run(context) as mlflow:
        result = deduplicate(sources, lambda names: encoder.encode(names), cfg)
        counts = result.counts()
        outcomes = build_knowledge_base(result, nutrient_definitions(data.root), kb.kb_path,
                                        info={"dedup_config": cfg.__dict__, "text_model": encoder.model_name,
                                              "data_dir": str(data.root)})
        figures = {f"{r.source}_{k}": int(getattr(r, k)) for r in counts.itertuples()
                   for k in ("records_in", "canonical", "merged", "rejected")}
        figures["canonical_foods"] = len(result.foods)
        share = next(o for o in outcomes if o.name == "energy_agreement").metadata["share_within_tolerance"]
        figures["energy_agreement_share"] = share
        mlflow.log_params(cfg.__dict__)
        mlflow.log_metrics(figures)
        mlflow.log_text(counts.to_csv(index=False), "dedup_counts.csv")
        run_id = tracker.active_run_id()
    return MaterializeResult(metadata={"dagster/row_count": len(result.foods), **figures, "mlflow_run_id": run_id,
                                       "dedup_counts": MetadataValue.md(counts.to_markdown(index=False)),
                                       "kb_path": str(kb.kb_path)})


def _result(outcome: checks.CheckOutcome) -> AssetCheckResult:
    return AssetCheckResult(passed=outcome.passed, metadata={k: MetadataValue.json(v) if isinstance(v, (dict, list))
                                                             else v for k, v in outcome.metadata.items()})


def _check(fn):
    def body(kb: KnowledgeBaseDB) -> AssetCheckResult:
        with kb.connect() as con:
            return _result(fn(con))
    body.__name__ = fn.__name__.removeprefix("check_")
    body.__doc__ = fn.__doc__ or f"Knowledge base check: {body.__name__}."
    return asset_check(asset=knowledge_base, blocking=True, name=body.__name__)(body)


kb_checks = [_check(fn) for fn in checks.ALL_CHECKS]


