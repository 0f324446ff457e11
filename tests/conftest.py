"""Shared fixtures: the tiny text model (loaded once per session) and a miniature USDA data directory."""
from __future__ import annotations

import csv
import gzip
import os
from pathlib import Path

import tempfile

import pytest
from hypothesis import settings
from hypothesis.configuration import set_hypothesis_home_dir

os.environ.setdefault("HF_HUB_OFFLINE", "1")
# Tests write only under temporary folders: the project home is a fresh temporary folder (the home the
# command line would use stays reachable as NUTRI_ATLAS_BUILD_HOME for the slow full-build tests), so is
# Dagster's, and hypothesis keeps no example database in the repository.
os.environ.setdefault("NUTRI_ATLAS_BUILD_HOME", os.environ.get("NUTRI_ATLAS_HOME", ""))
os.environ["NUTRI_ATLAS_HOME"] = tempfile.mkdtemp(prefix="nutri-atlas-test-home-")
# a Dagster instance a test starts (the partitioned benchmark runs) writes its event log and telemetry here,
# not under the DAGSTER_HOME the Makefile exports (the repository's .nutri_atlas/dagster)
os.environ["DAGSTER_HOME"] = os.path.join(os.environ["NUTRI_ATLAS_HOME"], "dagster")
os.makedirs(os.environ["DAGSTER_HOME"], exist_ok=True)
set_hypothesis_home_dir(tempfile.mkdtemp(prefix="nutri-atlas-test-hypothesis-"))
settings.register_profile("nutri_atlas", database=None)
settings.load_profile("nutri_atlas")


@pytest.fixture(scope="session")
def encoder():
    from runtime.text_encoder import get_encoder

    return get_encoder()


def _write_sr(path: Path, rows: list[list[str]], text_cols: set[int]) -> None:
    """Write an SR ASCII table: ``^`` separated, text fields in ``~``, cp1252, CRLF, gzipped."""
    lines = []
    for r in rows:
        lines.append("^".join(f"~{v}~" if i in text_cols and v != "" else v for i, v in enumerate(r)))
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wb") as fh:
        fh.write(("\r\n".join(lines) + "\r\n").encode("cp1252"))


def _write_csv(path: Path, header: list[str], rows: list[list], gz: bool = True) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    opener = gzip.open if gz else open
    with opener(path, "wt", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, quoting=csv.QUOTE_ALL if gz else csv.QUOTE_MINIMAL)
        w.writerow(header)
        w.writerows(rows)


SR_FOODS = [  # ndb, group, name, kcal, protein, fat, carb, portions
    ("09040", "0900", "Bananas, raw", 89, 1.09, 0.33, 22.84, [("1", "medium (7\" to 7-7/8\" long)", "118")]),
    ("09003", "0900", "Apples, raw, with skin", 52, 0.26, 0.17, 13.81, [("1", "medium (3\" dia)", "182")]),
    ("01077", "0100", "Milk, whole, 3.25% milkfat, with added vitamin D", 61, 3.15, 3.25, 4.80, [("1", "cup", "244")]),
    ("11233", "1100", "Kale, raw", 49, 4.28, 0.93, 6.70, [("1", "cup 1\" pieces, loosely packed", "16")]),
]
NUTRIENTS = [("1008", "Energy", "KCAL", "208"), ("1003", "Protein", "G", "203"), ("1004", "Total lipid (fat)", "G", "204"),
             ("1005", "Carbohydrate, by difference", "G", "205"), ("1050", "Carbohydrate, by summation", "G", "205.2"),
             ("2048", "Energy (Atwater Specific Factors)", "KCAL", "958"), ("1018", "Alcohol, ethyl", "G", "221")]
NUT_ORDER = [("208", 3), ("203", 4), ("204", 5), ("205", 6)]


def write_sr28(folder: Path, foods=SR_FOODS) -> None:
    _write_sr(folder / "FOOD_DES.txt.gz", [[ndb, grp, name, name.upper()[:20], "", "", "", "", "0", "", "6.25", "", "", ""]
                                           for ndb, grp, name, *_ in foods], {0, 1, 2, 3, 4, 5, 6, 7, 9})
    _write_sr(folder / "FD_GROUP.txt.gz", [["0900", "Fruits and Fruit Juices"], ["0100", "Dairy and Egg Products"],
                                           ["1100", "Vegetables and Vegetable Products"]], {0, 1})
    nut = []
    for f in foods:
        for nbr, col in NUT_ORDER:
            nut.append([f[0], nbr, str(f[col]), "1", "", "1", "", "", "", "", "", "", "", "", "", "", "", ""])
    _write_sr(folder / "NUT_DATA.txt.gz", nut, {0, 1, 5, 6, 7, 8, 15})
    _write_sr(folder / "NUTR_DEF.txt.gz", [["203", "g", "PROCNT", "Protein", "2", "600"],
                                           ["204", "g", "FAT", "Total lipid (fat)", "2", "800"],
                                           ["205", "g", "CHOCDF", "Carbohydrate, by difference", "2", "1100"],
                                           ["208", "kcal", "ENERC_KCAL", "Energy", "0", "300"]], {0, 1, 2, 3, 4, 5})
    w = []
    for f in foods:
        for i, (amt, desc, g) in enumerate(f[7], 1):
            w.append([f[0], str(i), amt, desc, g, "", ""])
    _write_sr(folder / "WEIGHT.txt.gz", w, {0, 3})


def write_fdc_common(folder: Path) -> None:
    _write_csv(folder / "nutrient.csv.gz", ["id", "name", "unit_name", "nutrient_nbr", "rank"],
               [list(n) + ["1"] for n in NUTRIENTS])
    _write_csv(folder / "food_category.csv.gz", ["id", "code", "description"],
               [["9", "0900", "Fruits and Fruit Juices"], ["1", "0100", "Dairy and Egg Products"],
                ["16", "1600", "Legumes and Legume Products"], ["11", "1100", "Vegetables and Vegetable Products"]])
    _write_csv(folder / "measure_unit.csv.gz", ["id", "name"], [["1000", "cup"], ["9999", "undetermined"]])


def write_mini_data_dir(root: Path) -> Path:
    """A miniature data directory with the same layout and formats as ../shared/data."""
    write_sr28(root / "usda" / "sr28" / "raw_ascii")
    leg = root / "usda" / "sr_legacy"
    write_fdc_common(leg)
    _write_csv(leg / "food.csv.gz", ["fdc_id", "data_type", "description", "food_category_id", "publication_date"],
               [["173944", "sr_legacy_food", "Bananas, raw", "9", "2019-04-01"],
                ["171688", "sr_legacy_food", "Apples, raw, with skin", "9", "2019-04-01"],
                ["999001", "sr_legacy_food", "Ghee, clarified butter", "1", "2019-04-01"]])
    _write_csv(leg / "sr_legacy_food.csv.gz", ["fdc_id", "NDB_number"],
               [["173944", "9040"], ["171688", "9003"], ["999001", "1323"]])
    _write_csv(leg / "food_portion.csv.gz", ["id", "fdc_id", "seq_num", "amount", "measure_unit_id", "portion_description",
                                             "modifier", "gram_weight", "data_points", "footnote", "min_year_acquired"],
               [["1", "173944", "1", "1", "9999", "", "medium (7\" to 7-7/8\" long)", "118", "", "", ""]])
    fdn = root / "usda" / "foundation"
    write_fdc_common(fdn)
    _write_csv(fdn / "foundation_food.csv.gz", ["fdc_id", "NDB_number", "footnote"],
               [["323505", "11233", ""], ["321358", "16158", ""], ["555555", "99999", ""]])
    _write_csv(fdn / "food.csv.gz", ["fdc_id", "data_type", "description", "food_category_id", "publication_date"],
               [["323505", "foundation_food", "Kale, raw", "11", "2019-04-01"],
                ["321358", "foundation_food", "Hummus, commercial", "16", "2019-04-01"],
                ["555555", "foundation_food", "Lab sample without energy", "16", "2019-04-01"],
                ["777777", "sub_sample_food", "HUMMUS, SABRA CLASSIC", "16", "2019-04-01"]])
    fn = [["1", "323505", "2048", "48"], ["2", "323505", "1003", "4.30"], ["3", "323505", "1004", "0.92"],
          ["4", "323505", "1005", "7.00"],
          ["5", "321358", "1008", "229"], ["6", "321358", "1003", "7.35"], ["7", "321358", "1004", "17.1"],
          ["8", "321358", "1050", "14.9"],
          ["9", "555555", "1003", "3.0"], ["10", "777777", "1008", "200"]]
    _write_csv(fdn / "food_nutrient.csv.gz", ["id", "fdc_id", "nutrient_id", "amount", "data_points", "derivation_id",
                                              "min", "max", "median", "footnote", "min_year_acquired"],
               [r + ["1", "1", "", "", "", "", ""] for r in fn])
    _write_csv(fdn / "food_portion.csv.gz", ["id", "fdc_id", "seq_num", "amount", "measure_unit_id", "portion_description",
                                             "modifier", "gram_weight", "data_points", "footnote", "min_year_acquired"],
               [["1", "321358", "1", "2.0", "1001", "", "", "33.9", "1", "", ""],
                ["2", "323505", "1", "1.0", "1000", "", "chopped", "21", "1", "", ""]])
    cols = [("Energy (kcal)", "208", "1008"), ("Protein (g)", "203", "1003"), ("Carbohydrate (g)", "205", "1005"),
            ("Total Fat (g)", "204", "1004"), ("Alcohol (g)", "221", "1018")]
    _write_csv(root / "fndds" / "nutrient_columns.csv",
               ["column_position", "column_name", "fndds_nutrient_name", "fndds_unit", "sr_nutrient_number",
                "fdc_nutrient_id", "fdc_nutrient_name", "fdc_unit_name"],
               [[i + 5, c, c, "g", sr, fdc, c, "G"] for i, (c, sr, fdc) in enumerate(cols)], gz=False)
    releases = {
        "fndds_2017_2018": [("63107010", "Banana, raw", 89, 1.09, 22.84, 0.33), ("58106230", "Pizza, cheese, from restaurant", 266, 11.4, 33.3, 9.7)],
        "fndds_2021_2023": [("63107010", "Banana, raw", 97, 0.74, 22.71, 0.28), ("58106230", "Pizza, cheese, from restaurant", 270, 11.2, 33.9, 9.9),
                            ("91108000", "Sugar substitute, nothing else", 400, 0.0, 100.0, 0.0)],
    }
    for rel, foods in releases.items():
        d = root / "fndds" / rel
        _write_csv(d / "foods_and_beverages.csv.gz", ["Food code", "Main food description", "Additional food description",
                                                      "WWEIA Category number", "WWEIA Category description"],
                   [[c, n, "", "6002", "Fruit"] for c, n, *_ in foods], gz=True)
        _write_csv(d / "nutrient_values.csv.gz", ["Food code", "Main food description", "WWEIA Category number",
                                                  "WWEIA Category description"] + [c for c, *_ in cols],
                   [[c, n, "6002", "Fruit", e, p, cb, f, 0] for c, n, e, p, cb, f in foods])
        _write_csv(d / "portions_and_weights.csv.gz", ["Food code", "Main food description", "WWEIA Category number",
                                                       "WWEIA Category description", "Seq num", "Portion description",
                                                       "Portion weight (g)"],
                   [[c, n, "6002", "Fruit", "1", "1 banana" if "Banana" in n else "1 slice", 126 if "Banana" in n else 107]
                    for c, n, *_ in foods])
    write_mini_recipes(root)
    return root


@pytest.fixture()
def mini_data(tmp_path) -> Path:
    return write_mini_data_dir(tmp_path / "data")


@pytest.fixture(scope="session")
def mini_home(tmp_path_factory, encoder):
    """A project home materialized once from the miniature data (knowledge base + food text index)."""
    from dagster import materialize

    from assets.knowledge_base.definitions import kb_checks
    from pipelines.definitions import build_assets
    from resources import ArtifactStore, DataSources, KnowledgeBaseDB, MlflowTracker, TextEncoderResource

    root = tmp_path_factory.mktemp("mini")
    data = write_mini_data_dir(root / "data")
    home = root / "home"
    old = os.environ.get("NUTRI_ATLAS_HOME")
    os.environ["NUTRI_ATLAS_HOME"] = str(home)
    try:
        res = materialize([*build_assets, *kb_checks], resources={
            "data": DataSources(data_dir=str(data)), "store": ArtifactStore(home=str(home)),
            "kb": KnowledgeBaseDB(path=str(home / "kb.duckdb")), "text_encoder": TextEncoderResource(),
            "tracker": MlflowTracker(tracking_uri=f"sqlite:///{home / 'mlflow.db'}")})
    finally:
        if old is None:
            os.environ.pop("NUTRI_ATLAS_HOME", None)
        else:
            os.environ["NUTRI_ATLAS_HOME"] = old
    assert res.success
    return home


MINI_RECIPES = [
    ("b/banana-milk-shake", "Banana Milk Shake", "www.epicurious.com", ["2 medium bananas", "1 cup whole milk"],
     ["Blend. Serves 2."], ["Drink", "Peanut Free", "Tree Nut Free", "Soy Free", "Wheat/Gluten-Free"]),
    ("a/apple-snack", "Apple Snack", "www.epicurious.com", ["2 apples, raw, with skin, sliced", "salt to taste"],
     ["Slice the apples."], ["Snack", "Peanut Free", "Dairy Free", "Tree Nut Free", "Soy Free", "Wheat/Gluten-Free"]),
    ("k/kale-salad", "Kale Salad", "allrecipes.com", ["For the salad:", "12 cups kale, raw, chopped", "cooking spray",
                                                      "1 (3 ounce) package mystery zorblax crunchies"], ["Toss."], []),
    ("b/banana-bowl", "Banana Bowl", "allrecipes.com", ["3 bananas", "1/2 cup whole milk", "2 tablespoons peanut butter"],
     ["Mix. Makes 3 servings."], []),
]
for i in range(8):
    MINI_RECIPES.append((f"x/milk-drink-{i}", f"Milk Drink {i}", "www.epicurious.com", [f"{i + 1} cups whole milk"],
                         ["Pour."], ["Drink"] if i % 2 else ["Breakfast"]))


def write_mini_recipes(root: Path) -> None:
    d = root / "recipes"
    d.mkdir(parents=True, exist_ok=True)
    import json as _json
    with gzip.open(d / "dpapathanasiou_recipes.jsonl.gz", "wt") as fh:
        for rid, title, src, ings, dirs, tags in MINI_RECIPES:
            fh.write(_json.dumps({"id": rid, "title": title, "source": src, "url": f"http://x/{rid}",
                                  "language": "en-US", "ingredients": ings, "directions": dirs, "tags": tags}) + "\n")
    _write_csv(d / "culinarydb_cuisine_join.csv.gz", ["id", "title", "source", "culinarydb_recipe_ids", "culinarydb_names",
                                                      "cuisine_regions", "n_regions", "vegetarian_flag"],
               [["k/kale-salad", "Kale Salad", "allrecipes.com", "1", "kale salad", "USA", "1", ""]])
    _write_csv(d / "epicurious_nutrition_join.csv.gz", ["id", "title", "epi_r_row", "epi_r_title", "match", "n_candidates",
                                                        "tag_jaccard", "rating", "calories", "protein_g", "fat_g", "sodium_mg"],
               [["b/banana-milk-shake", "Banana Milk Shake", "1", "banana milk shake", "unique", "1", "1", "4",
                 "190", "5", "4.5", "60"],
                ["a/apple-snack", "Apple Snack", "2", "apple snack", "unique", "1", "1", "4", "95", "0.5", "0.3", "2"]] +
               [[f"x/milk-drink-{i}", f"Milk Drink {i}", str(3 + i), "m", "unique", "1", "1", "4", str(150 * (i + 1)),
                 str(8 * (i + 1)), str(8 * (i + 1)), "100"] for i in range(8)])
