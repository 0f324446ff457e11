"""Parsers for USDA food composition releases, read as USDA publishes them.

* SR28 ASCII release: ``^``-delimited, ``~``-quoted, latin-1/cp1252 text files (``FOOD_DES.txt`` …),
  plain or gzipped.
* FoodData Central CSV downloads of SR Legacy and Foundation Foods.
* FNDDS "At A Glance" tables (CSV conversions, or USDA's original xlsx workbooks).

Each parser returns a :class:`SourceRecords` with one row per source record, its nutrients per 100 g
(keyed by FDC nutrient id) and its household portions. No Dagster here: assets call these functions.
"""
from __future__ import annotations

import gzip
import io
import re
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from runtime.config import MissingInputError

# FDC nutrient ids used throughout the project.
ENERGY, PROTEIN, FAT, CARB, ALCOHOL = 1008, 1003, 1004, 1005, 1018
ATWATER_GENERAL, ATWATER_SPECIFIC = 2047, 2048
CARB_BY_SUMMATION = 1050

HOW_TO_GET = {
    "usda/sr28": "the SR28 ASCII release (sr28asc.zip) from USDA ARS, or `nutri-atlas data fetch`",
    "usda/sr_legacy": "FoodData Central 'SR Legacy' CSV download, or `nutri-atlas data fetch`",
    "usda/foundation": "FoodData Central 'Foundation Foods' CSV download, or `nutri-atlas data fetch`",
    "fndds": "the FNDDS 'At A Glance' tables from USDA ARS FSRG, or `nutri-atlas data fetch`",
}


@dataclass
class SourceRecords:
    """Parsed records of one source: ``records``, ``nutrients`` (per 100 g) and ``portions`` frames."""

    source: str
    records: pd.DataFrame
    nutrients: pd.DataFrame
    portions: pd.DataFrame
    notes: dict[str, int] = field(default_factory=dict)

    def save(self, folder: Path) -> None:
        """Write the three frames as parquet files (each atomically)."""
        from runtime.artifacts import atomic_path

        folder.mkdir(parents=True, exist_ok=True)
        for name in ("records", "nutrients", "portions"):
            with atomic_path(folder / f"{name}.parquet") as tmp:
                getattr(self, name).to_parquet(tmp, index=False)

    @classmethod
    def load(cls, source: str, folder: Path) -> "SourceRecords":
        """Read a staged source; names the asset to materialize when absent."""
        frames = {}
        for name in ("records", "nutrients", "portions"):
            p = folder / f"{name}.parquet"
            if not p.exists():
                raise MissingInputError(f"Staged file {p} is missing: materialize the `{source}_records` asset first.")
            frames[name] = pd.read_parquet(p)
        return cls(source, frames["records"], frames["nutrients"], frames["portions"])


def find_file(folder: Path, name: str, release: str) -> Path:
    """Find ``name`` (or ``name.gz``) in ``folder``; raise naming the file and how to obtain it."""
    for cand in (folder / name, folder / f"{name}.gz"):
        if cand.exists():
            return cand
    how = next((v for k, v in HOW_TO_GET.items() if release.startswith(k)), "the USDA release")
    raise MissingInputError(f"Missing input file {folder / name}(.gz): obtain {how} and place it in {folder}.")


def _open_text(path: Path, encoding: str) -> io.TextIOBase:
    raw = gzip.open(path, "rb") if path.suffix == ".gz" else open(path, "rb")
    return io.TextIOWrapper(raw, encoding=encoding, newline="")


def read_sr_ascii(path: Path, columns: list[str]) -> pd.DataFrame:
    """Read one SR ASCII table: fields split on ``^``, text qualified by ``~``, cp1252 text, CRLF lines.

    Every value stays text so leading zeros in NDB and nutrient numbers survive. A row with the wrong
    field count is an error naming the file and line (a truncated or corrupt download).
    """
    rows = []
    try:
        with _open_text(path, "cp1252") as fh:
            for lineno, line in enumerate(fh, 1):
                line = line.rstrip("\r\n")
                if not line:
                    continue
                fields = [f[1:-1] if len(f) >= 2 and f[0] == "~" and f[-1] == "~" else f for f in line.split("^")]
                if len(fields) != len(columns):
                    raise ValueError(f"{path}: line {lineno} has {len(fields)} fields, expected {len(columns)} "
                                     f"({', '.join(columns)}); the file looks corrupt, download it again.")
                rows.append(fields)
    except (OSError, EOFError, gzip.BadGzipFile) as exc:
        raise ValueError(f"{path} cannot be read ({exc}); the file looks corrupt, download it again.") from exc
    return pd.DataFrame(rows, columns=columns, dtype="string")


SR_TABLES = {
    "FOOD_DES.txt": ["NDB_No", "FdGrp_Cd", "Long_Desc", "Shrt_Desc", "ComName", "ManufacName", "Survey",
                     "Ref_desc", "Refuse", "SciName", "N_Factor", "Pro_Factor", "Fat_Factor", "CHO_Factor"],
    "FD_GROUP.txt": ["FdGrp_Cd", "FdGrp_Desc"],
    "NUT_DATA.txt": ["NDB_No", "Nutr_No", "Nutr_Val", "Num_Data_Pts", "Std_Error", "Src_Cd", "Deriv_Cd",
                     "Ref_NDB_No", "Add_Nutr_Mark", "Num_Studies", "Min", "Max", "DF", "Low_EB", "Up_EB",
                     "Stat_cmt", "AddMod_Date", "CC"],
    "NUTR_DEF.txt": ["Nutr_No", "Units", "Tagname", "NutrDesc", "Num_Dec", "SR_Order"],
    "WEIGHT.txt": ["NDB_No", "Seq", "Amount", "Msre_Desc", "Gm_Wgt", "Num_Data_Pts", "Std_Dev"],
}


def _num(s: pd.Series) -> pd.Series:
    return pd.to_numeric(s.replace("", pd.NA), errors="coerce")


def read_fdc_nutrient_table(folder: Path, release: str) -> pd.DataFrame:
    """FDC ``nutrient.csv``: id, name, unit_name, nutrient_nbr (the SR ``Nutr_No``)."""
    df = pd.read_csv(find_file(folder, "nutrient.csv", release), dtype=str, keep_default_na=False)
    return df


def fdc_nutrient_table(data_dir: Path) -> pd.DataFrame:
    """The FDC nutrient tables of SR Legacy and Foundation, merged (ids are shared; Foundation adds a few)."""
    usda = data_dir / "usda"
    return pd.concat([read_fdc_nutrient_table(usda / "sr_legacy", "usda/sr_legacy"),
                      read_fdc_nutrient_table(usda / "foundation", "usda/foundation")]).drop_duplicates("id")


def parse_sr28(folder: Path, nutrient_table: pd.DataFrame) -> SourceRecords:
    """Parse the SR28 ASCII release; nutrient numbers are mapped to FDC nutrient ids via ``nutrient_table``."""
    t = {name: read_sr_ascii(find_file(folder, name, "usda/sr28"), cols) for name, cols in SR_TABLES.items()}
    groups = dict(zip(t["FD_GROUP.txt"].FdGrp_Cd, t["FD_GROUP.txt"].FdGrp_Desc))
    fd = t["FOOD_DES.txt"]
    records = pd.DataFrame({
        "record_id": "sr28:" + fd.NDB_No,
        "source": "sr28",
        "source_key": fd.NDB_No,
        "name": fd.Long_Desc,
        "category": fd.FdGrp_Cd.map(groups).fillna(""),
        "sr_ndb": fd.NDB_No,
        "fdc_id": pd.NA,
        "fndds_code": pd.NA,
        "aliases": fd.ComName.fillna(""),
    })
    # Only whole numbers are SR ``Nutr_No`` values ("205"); "205.2" is an FDC-only variant.
    nbr_to_id = {}
    for r in nutrient_table.itertuples():
        nbr = str(r.nutrient_nbr).strip().removesuffix(".0")
        if nbr.isdigit():
            nbr_to_id[nbr.lstrip("0") or "0"] = int(r.id)
    nd = t["NUT_DATA.txt"]
    nid = nd.Nutr_No.str.lstrip("0").map(nbr_to_id)
    unmapped = int(nid.isna().sum())
    nutrients = pd.DataFrame({"record_id": "sr28:" + nd.NDB_No, "nutrient_id": nid, "amount": _num(nd.Nutr_Val)})
    nutrients = nutrients.dropna().astype({"nutrient_id": "int64", "amount": "float64"})
    w = t["WEIGHT.txt"]
    portions = pd.DataFrame({"record_id": "sr28:" + w.NDB_No, "seq": _num(w.Seq).astype("Int64"),
                             "amount": _num(w.Amount), "measure": w.Msre_Desc, "gram_weight": _num(w.Gm_Wgt)})
    return SourceRecords("sr28", records.astype({"fdc_id": "Int64"}), nutrients, portions,
                         notes={"records": len(records), "nutrient_rows": len(nutrients),
                                "unmapped_nutrient_rows": unmapped, "portion_rows": len(portions)})


def _read_fdc_csv(folder: Path, name: str, release: str) -> pd.DataFrame:
    return pd.read_csv(find_file(folder, name, release), dtype=str, keep_default_na=False)


def _fdc_portions(folder: Path, release: str, fdc_ids: set[str]) -> pd.DataFrame:
    fp = _read_fdc_csv(folder, "food_portion.csv", release)
    fp = fp[fp.fdc_id.isin(fdc_ids)]
    units = _read_fdc_csv(folder, "measure_unit.csv", release)
    unit_name = dict(zip(units.id, units.name))
    def measure(r) -> str:
        unit = unit_name.get(r.measure_unit_id, "")
        unit = "" if unit in ("undetermined", "") else unit
        parts = [p for p in (unit, r.portion_description, r.modifier) if p and p.strip()]
        return " ".join(parts).strip()
    return pd.DataFrame({
        "record_id": f"{release.split('/')[-1]}:" + fp.fdc_id,
        "seq": _num(fp.seq_num).astype("Int64"),
        "amount": _num(fp.amount),
        "measure": [measure(r) for r in fp.itertuples()],
        "gram_weight": _num(fp.gram_weight),
    })


def parse_sr_legacy(folder: Path) -> SourceRecords:
    """FDC SR Legacy: food, crosswalk to NDB numbers, categories and portions.

    The nutrient amounts of this release are not taken from FDC: SR28 is authoritative for these foods
    (the FDC ``food_nutrient.csv`` is not part of the available data), so every SR Legacy record is
    merged into its SR28 food by NDB number and carries no nutrient rows of its own.
    """
    rel = "usda/sr_legacy"
    food = _read_fdc_csv(folder, "food.csv", rel)
    xwalk = _read_fdc_csv(folder, "sr_legacy_food.csv", rel)
    cats = _read_fdc_csv(folder, "food_category.csv", rel)
    cat_name = dict(zip(cats.id, cats.description))
    food = food.merge(xwalk, on="fdc_id", how="left")
    ndb = food.NDB_number.str.zfill(5)
    records = pd.DataFrame({
        "record_id": "sr_legacy:" + food.fdc_id, "source": "sr_legacy", "source_key": food.fdc_id,
        "name": food.description, "category": food.food_category_id.map(cat_name).fillna(""),
        "sr_ndb": ndb, "fdc_id": pd.to_numeric(food.fdc_id).astype("Int64"), "fndds_code": pd.NA, "aliases": "",
    })
    portions = _fdc_portions(folder, rel, set(food.fdc_id))
    nutrients = pd.DataFrame({c: pd.Series(dtype=t) for c, t in
                              (("record_id", "string"), ("nutrient_id", "int64"), ("amount", "float64"))})
    return SourceRecords("sr_legacy", records, nutrients, portions,
                         notes={"records": len(records), "portion_rows": len(portions)})


def parse_foundation(folder: Path) -> SourceRecords:
    """FDC Foundation Foods: only the current foods listed in ``foundation_food.csv``.

    ``food.csv`` also holds tens of thousands of lab sample, sub-sample and market-acquisition rows that
    are not foods; they are left out. Energy (1008) is often absent; it is then taken from the Atwater
    specific factors (2048), else the general factors (2047); carbohydrate by difference (1005), when absent,
    from carbohydrate by summation (1050). Both substitutions are counted in ``notes``.
    """
    rel = "usda/foundation"
    ff = _read_fdc_csv(folder, "foundation_food.csv", rel)
    food = _read_fdc_csv(folder, "food.csv", rel)
    cats = _read_fdc_csv(folder, "food_category.csv", rel)
    cat_name = dict(zip(cats.id, cats.description))
    food = ff[["fdc_id", "NDB_number"]].merge(food, on="fdc_id", how="left")
    records = pd.DataFrame({
        "record_id": "foundation:" + food.fdc_id, "source": "foundation", "source_key": food.fdc_id,
        "name": food.description, "category": food.food_category_id.map(cat_name).fillna(""),
        "sr_ndb": food.NDB_number.where(food.NDB_number.str.len() <= 5).str.zfill(5),
        "fdc_id": pd.to_numeric(food.fdc_id).astype("Int64"), "fndds_code": pd.NA, "aliases": "",
    })
    fn = pd.read_csv(find_file(folder, "food_nutrient.csv", rel), usecols=["fdc_id", "nutrient_id", "amount"],
                     dtype={"fdc_id": str, "nutrient_id": "int64", "amount": "float64"})
    fn = fn[fn.fdc_id.isin(set(food.fdc_id))].dropna(subset=["amount"])
    fn = fn.groupby(["fdc_id", "nutrient_id"], as_index=False).amount.mean()
    has_energy = set(fn.loc[fn.nutrient_id == ENERGY, "fdc_id"])
    filled = []
    for alt in (ATWATER_SPECIFIC, ATWATER_GENERAL):
        cand = fn[(fn.nutrient_id == alt) & ~fn.fdc_id.isin(has_energy)].copy()
        cand["nutrient_id"] = ENERGY
        filled.append(cand)
        has_energy |= set(cand.fdc_id)
    n_filled = sum(len(c) for c in filled)
    has_carb = set(fn.loc[fn.nutrient_id == CARB, "fdc_id"])
    carb = fn[(fn.nutrient_id == CARB_BY_SUMMATION) & ~fn.fdc_id.isin(has_carb)].copy()
    carb["nutrient_id"] = CARB
    fn = pd.concat([fn, *filled, carb], ignore_index=True)
    nutrients = pd.DataFrame({"record_id": "foundation:" + fn.fdc_id, "nutrient_id": fn.nutrient_id,
                              "amount": fn.amount})
    portions = _fdc_portions(folder, rel, set(food.fdc_id))
    return SourceRecords("foundation", records, nutrients, portions,
                         notes={"records": len(records), "energy_from_atwater": n_filled, "carb_from_summation": len(carb),
                                "raw_food_rows": int(len(_read_fdc_csv(folder, "food.csv", rel)))})


_LEADING_QTY = re.compile(r"^\s*(\d+\s+\d+/\d+|\d+/\d+|\d+(?:\.\d+)?)\s+(.*)$")


def split_leading_quantity(desc: str) -> tuple[float, str]:
    """Split an FNDDS portion description into (amount, measure): "1 cup, mashed" -> (1.0, "cup, mashed").

    Descriptions without a leading number ("Quantity not specified") keep amount 1.
    """
    m = _LEADING_QTY.match(desc)
    if not m:
        return 1.0, desc.strip()
    qty = 0.0
    for part in m.group(1).split():
        num, _, den = part.partition("/")
        qty += float(num) / float(den) if den else float(num)
    return qty, m.group(2).strip()


FNDDS_TABLES = {
    "foods_and_beverages": "Foods_and_Beverages",
    "nutrient_values": "FNDDS_Nutrient_Values",
    "portions_and_weights": "Portions_and_Weights",
}


def read_fndds_table(release_dir: Path, table: str) -> pd.DataFrame:
    """Read an FNDDS At A Glance table: the CSV conversion if present, else USDA's xlsx workbook.

    The workbooks carry a title row above the header and line breaks inside header names; both are
    normalized so the two formats yield the same columns.
    """
    for cand in (release_dir / f"{table}.csv", release_dir / f"{table}.csv.gz"):
        if cand.exists():
            return pd.read_csv(cand, dtype={"Food code": str}, keep_default_na=False, na_values=[""])
    year_dir = release_dir.parent / "raw_xlsx" / release_dir.name.replace("fndds_", "").replace("_", "-")
    want = FNDDS_TABLES[table].lower()
    xlsx = [p for d in (release_dir, year_dir) if d.is_dir() for p in sorted(d.glob("*.xlsx"))
            if want in p.name.replace(" ", "_").lower()]
    if xlsx:
        df = pd.read_excel(xlsx[0], header=1, dtype={"Food code": str})
        df.columns = [" ".join(str(c).split()) for c in df.columns]
        return df
    raise MissingInputError(f"Missing input file {release_dir / (table + '.csv.gz')}: obtain {HOW_TO_GET['fndds']} "
                            f"and place it in {release_dir}.")


def parse_fndds(release_dir: Path, nutrient_columns: Path, release: str) -> SourceRecords:
    """Parse one FNDDS release (foods, the 65 nutrients per 100 g, portions)."""
    src = f"fndds_{release}"
    foods = read_fndds_table(release_dir, "foods_and_beverages")
    values = read_fndds_table(release_dir, "nutrient_values")
    portions = read_fndds_table(release_dir, "portions_and_weights")
    if not nutrient_columns.exists():
        raise MissingInputError(f"Missing input file {nutrient_columns}: it maps FNDDS nutrient columns to FDC "
                                "nutrient ids (see fndds/PROVENANCE.md).")
    ncols = pd.read_csv(nutrient_columns)
    code = foods["Food code"].astype(str)
    records = pd.DataFrame({
        "record_id": f"{src}:" + code, "source": src, "source_key": code,
        "name": foods["Main food description"].astype(str),
        "category": foods["WWEIA Category description"].fillna("").astype(str),
        "sr_ndb": pd.NA, "fdc_id": pd.NA, "fndds_code": code,
        "aliases": foods.get("Additional food description", pd.Series("", index=foods.index)).astype(object).fillna("").astype(str),
    }).astype({"fdc_id": "Int64"})
    missing = [c for c in ncols.column_name if c not in values.columns]
    if missing:
        raise ValueError(f"{release_dir}: nutrient table lacks columns {missing[:5]}…; is this an FNDDS At A Glance file?")
    long = values.melt(id_vars=["Food code"], value_vars=list(ncols.column_name), var_name="column_name",
                       value_name="amount")
    long = long.merge(ncols[["column_name", "fdc_nutrient_id"]], on="column_name")
    nutrients = pd.DataFrame({"record_id": f"{src}:" + long["Food code"].astype(str),
                              "nutrient_id": long.fdc_nutrient_id.astype("int64"),
                              "amount": pd.to_numeric(long.amount, errors="coerce")}).dropna()
    # 2017-18 has brand subcodes; keep the generic portion set (Subcode 0/empty) and brand rows alike,
    # since each is a real household measure of the food.
    amounts, measures = zip(*(split_leading_quantity(d) for d in portions["Portion description"].astype(str)))
    por = pd.DataFrame({"record_id": f"{src}:" + portions["Food code"].astype(str),
                        "seq": pd.to_numeric(portions["Seq num"], errors="coerce").astype("Int64"),
                        "amount": list(amounts), "measure": list(measures),
                        "gram_weight": pd.to_numeric(portions["Portion weight (g)"], errors="coerce")})
    por = por[por.gram_weight > 0]
    return SourceRecords(src, records, nutrients, por,
                         notes={"records": len(records), "nutrient_rows": len(nutrients), "portion_rows": len(por)})


def parse_all(data_dir: Path) -> dict[str, SourceRecords]:
    """Parse every source from the data directory layout described in each folder's PROVENANCE.md."""
    usda = data_dir / "usda"
    nt = fdc_nutrient_table(data_dir)
    ncols = data_dir / "fndds" / "nutrient_columns.csv"
    return {
        "sr28": parse_sr28(usda / "sr28" / "raw_ascii", nt),
        "sr_legacy": parse_sr_legacy(usda / "sr_legacy"),
        "foundation": parse_foundation(usda / "foundation"),
        "fndds_2017_2018": parse_fndds(data_dir / "fndds" / "fndds_2017_2018", ncols, "2017_2018"),
        "fndds_2021_2023": parse_fndds(data_dir / "fndds" / "fndds_2021_2023", ncols, "2021_2023"),
    }


def nutrient_definitions(data_dir: Path) -> pd.DataFrame:
    """The FDC nutrient table (id, name, unit, SR number) used as the knowledge base's ``nutrients``."""
    nt = fdc_nutrient_table(data_dir)
    return pd.DataFrame({"nutrient_id": nt.id.astype("int64"), "name": nt.name, "unit": nt.unit_name.str.lower(),
                         "sr_nutr_no": nt.nutrient_nbr.str.split(".").str[0]})
