"""Ingest assets: each parses one USDA release into staged parquet (records, nutrients, portions)."""

from dagster import AssetExecutionContext, MaterializeResult, MetadataValue, asset

from assets.ingest import usda
from resources import ArtifactStore, DataSources


def _stage(records: usda.SourceRecords, store: ArtifactStore, name: str) -> MaterializeResult:
    records.save(store.staging_dir(name))
    preview = records.records[["record_id", "name", "category"]].head(5).to_markdown(index=False)
    return MaterializeResult(metadata={"dagster/row_count": len(records.records),
                                       "nutrient_rows": len(records.nutrients),
                                       "portion_rows": len(records.portions),
                                       **{f"note_{k}": v for k, v in records.notes.items()},
                                       "preview": MetadataValue.md(preview)})


@asset(group_name="ingest", description="SR28 ASCII release, parsed (authoritative SR amounts).")
def sr28_records(context: AssetExecutionContext, data: DataSources, store: ArtifactStore) -> MaterializeResult:
    return _stage(usda.parse_sr28(data.root / "usda" / "sr28" / "raw_ascii", usda.fdc_nutrient_table(data.root)), store, "sr28")


@asset(group_name="ingest", description="FoodData Central SR Legacy foods, portions and the NDB crosswalk.")
def sr_legacy_records(context: AssetExecutionContext, data: DataSources, store: ArtifactStore) -> MaterializeResult:
    return _stage(usda.parse_sr_legacy(data.root / "usda" / "sr_legacy"), store, "sr_legacy")


@asset(group_name="ingest", description="FoodData Central Foundation Foods (current foods only).")
def foundation_records(context: AssetExecutionContext, data: DataSources, store: ArtifactStore) -> MaterializeResult:
    return _stage(usda.parse_foundation(data.root / "usda" / "foundation"), store, "foundation")


@asset(group_name="ingest", description="FNDDS At A Glance tables, 2017-2018 and 2021-2023 releases.")
def fndds_records(context: AssetExecutionContext, data: DataSources, store: ArtifactStore) -> MaterializeResult:
    ncols = data.root / "fndds" / "nutrient_columns.csv"
    meta = {}
    for release in ("2017_2018", "2021_2023"):
        recs = usda.parse_fndds(data.root / "fndds" / f"fndds_{release}", ncols, release)
        recs.save(store.staging_dir(f"fndds_{release}"))
        meta[f"records_{release}"] = len(recs.records)
        meta[f"portion_rows_{release}"] = len(recs.portions)
    return MaterializeResult(metadata={"dagster/row_count": sum(v for k, v in meta.items() if k.startswith("records")),
                                       **meta})
