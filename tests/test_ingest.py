"""Parsers of the USDA release formats, on miniature files written by the fixtures."""
from __future__ import annotations

import gzip

import pandas as pd
import pytest

from assets.ingest import usda
from runtime.config import MissingInputError


def _nt(data):
    return usda.read_fdc_nutrient_table(data / "usda" / "sr_legacy", "usda/sr_legacy")


def test_sr_ascii_quoting_and_leading_zeros(mini_data):
    recs = usda.parse_sr28(data_dir := mini_data / "usda" / "sr28" / "raw_ascii", _nt(mini_data))
    assert data_dir.exists()
    banana = recs.records.set_index("source_key").loc["09040"]
    assert banana["name"] == "Bananas, raw" and banana["category"] == "Fruits and Fruit Juices"
    n = recs.nutrients[recs.nutrients.record_id == "sr28:09040"].set_index("nutrient_id").amount
    assert n[1008] == 89 and n[1003] == pytest.approx(1.09) and n[1005] == pytest.approx(22.84)
    # "205.2" (carbohydrate by summation) must not hijack SR nutrient 205
    assert 1050 not in set(recs.nutrients.nutrient_id)
    p = recs.portions[recs.portions.record_id == "sr28:09040"].iloc[0]
    assert p.gram_weight == 118 and p.measure.startswith("medium")


def test_sr_ascii_cp1252_text(tmp_path):
    path = tmp_path / "NUTR_DEF.txt"
    path.write_bytes("~418~^~\xb5g~^~VITB12~^~Vitamin B-12~^~2~^~7300~\r\n".encode("latin-1"))
    df = usda.read_sr_ascii(path, usda.SR_TABLES["NUTR_DEF.txt"])
    assert df.iloc[0].Units == "µg" and df.iloc[0].Nutr_No == "418"


def test_sr_ascii_corrupt_row_names_file_and_line(tmp_path):
    path = tmp_path / "FD_GROUP.txt.gz"
    with gzip.open(path, "wb") as fh:
        fh.write(b"~0100~^~Dairy~\r\n~0200~\r\n")
    with pytest.raises(ValueError, match=r"FD_GROUP.txt.gz: line 2 has 1 fields"):
        usda.read_sr_ascii(path, usda.SR_TABLES["FD_GROUP.txt"])


def test_truncated_gzip_is_reported(tmp_path):
    path = tmp_path / "FD_GROUP.txt.gz"
    data = gzip.compress(b"~0100~^~Dairy~\r\n" * 1000)
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="corrupt"):
        usda.read_sr_ascii(path, usda.SR_TABLES["FD_GROUP.txt"])


def test_missing_file_names_it(mini_data):
    (mini_data / "usda" / "sr28" / "raw_ascii" / "WEIGHT.txt.gz").unlink()
    with pytest.raises(MissingInputError, match=r"WEIGHT.txt.*SR28 ASCII release"):
        usda.parse_sr28(mini_data / "usda" / "sr28" / "raw_ascii", _nt(mini_data))


def test_foundation_keeps_only_current_foods_and_fills_energy(mini_data):
    recs = usda.parse_foundation(mini_data / "usda" / "foundation")
    assert set(recs.records.source_key) == {"323505", "321358", "555555"}   # no sub-sample rows
    n = recs.nutrients.pivot_table(index="record_id", columns="nutrient_id", values="amount")
    assert n.loc["foundation:323505", 1008] == 48          # from Atwater specific (2048)
    assert n.loc["foundation:321358", 1005] == pytest.approx(14.9)   # from carbohydrate by summation
    assert recs.notes["energy_from_atwater"] == 1 and recs.notes["carb_from_summation"] == 1
    por = recs.portions.set_index("record_id")
    assert por.loc["foundation:323505", "measure"] == "cup chopped"


def test_sr_legacy_crosswalk_pads_ndb(mini_data):
    recs = usda.parse_sr_legacy(mini_data / "usda" / "sr_legacy")
    assert recs.records.set_index("source_key").loc["173944", "sr_ndb"] == "09040"
    assert recs.nutrients.empty


def test_fndds_release(mini_data):
    d = mini_data / "fndds"
    recs = usda.parse_fndds(d / "fndds_2017_2018", d / "nutrient_columns.csv", "2017_2018")
    assert recs.records.fndds_code.tolist() == ["63107010", "58106230"]
    p = recs.portions.iloc[0]
    assert (p.amount, p.measure, p.gram_weight) == (1.0, "banana", 126)


@pytest.mark.parametrize("desc,expected", [("1 cup, mashed", (1.0, "cup, mashed")), ("1/2 cup", (0.5, "cup")),
                                           ("1 1/2 slices", (1.5, "slices")),
                                           ("Quantity not specified", (1.0, "Quantity not specified"))])
def test_split_leading_quantity(desc, expected):
    assert usda.split_leading_quantity(desc) == expected


def test_fndds_reads_usda_xlsx_when_no_csv(tmp_path):
    d = tmp_path / "fndds_2017_2018"
    d.mkdir()
    df = pd.DataFrame({"Food code": ["11111000"], "Main food description": ["Milk, whole"],
                       "Additional food description": [""], "WWEIA Category number": [1002],
                       "WWEIA Category description": ["Milk, whole"]})
    # USDA workbooks carry a title row and line breaks in header names.
    with pd.ExcelWriter(d / "2017-2018 FNDDS At A Glance - Foods and Beverages.xlsx") as xl:
        pd.DataFrame([["FNDDS Foods and Beverages"]]).to_excel(xl, header=False, index=False, startrow=0)
        df.rename(columns={"WWEIA Category number": "WWEIA Category\nnumber"}).to_excel(xl, index=False, startrow=1)
    out = usda.read_fndds_table(d, "foods_and_beverages")
    assert out["Food code"].tolist() == ["11111000"] and "WWEIA Category number" in out.columns
