"""A small project home for runtime tests: ~25 foods, 14 recipes, text indexes and a briefly trained GAT.

Nutrient values are rounded, fixture-only figures in the range of the USDA entries they are named after.
"""
from __future__ import annotations

from pathlib import Path

import duckdb
import pandas as pd

# food_id, name, category, kcal, protein, fat, carb, sugars, fiber, sodium, portion (measure, grams)
FOODS = [
    ("sr:05064", "Chicken, broilers or fryers, breast, meat only, cooked, roasted", "Poultry Products", 165, 31, 3.6, 0, 0, 0, 74, ("breast", 172)),
    ("sr:15237", "Fish, salmon, Atlantic, farmed, cooked, dry heat", "Finfish and Shellfish Products", 206, 22, 12, 0, 0, 0, 61, ("fillet", 178)),
    ("sr:15150", "Crustaceans, shrimp, cooked", "Finfish and Shellfish Products", 99, 24, 0.3, 0.2, 0, 0, 111, ("cup", 145)),
    ("sr:16127", "Tofu, firm, prepared with calcium sulfate", "Legumes and Legume Products", 144, 17, 9, 3, 0.6, 2, 14, ("cup", 252)),
    ("sr:16070", "Lentils, mature seeds, cooked, boiled, without salt", "Legumes and Legume Products", 116, 9, 0.4, 20, 1.8, 8, 2, ("cup", 198)),
    ("sr:16015", "Beans, black, mature seeds, cooked, boiled, without salt", "Legumes and Legume Products", 132, 8.9, 0.5, 24, 0.3, 8.7, 1, ("cup", 172)),
    ("sr:20037", "Rice, brown, long-grain, cooked", "Cereal Grains and Pasta", 123, 2.7, 1, 26, 0.2, 1.6, 4, ("cup", 202)),
    ("sr:20137", "Quinoa, cooked", "Cereal Grains and Pasta", 120, 4.4, 1.9, 21, 0.9, 2.8, 7, ("cup", 185)),
    ("sr:20421", "Pasta, cooked, enriched, without added salt", "Cereal Grains and Pasta", 158, 5.8, 0.9, 31, 0.6, 1.8, 1, ("cup", 140)),
    ("sr:11091", "Broccoli, cooked, boiled, drained, without salt", "Vegetables and Vegetable Products", 35, 2.4, 0.4, 7, 1.4, 3.3, 41, ("cup", 156)),
    ("sr:11457", "Spinach, raw", "Vegetables and Vegetable Products", 23, 2.9, 0.4, 3.6, 0.4, 2.2, 79, ("cup", 30)),
    ("sr:11124", "Carrots, raw", "Vegetables and Vegetable Products", 41, 0.9, 0.2, 9.6, 4.7, 2.8, 69, ("medium", 61)),
    ("sr:11508", "Sweet potato, cooked, baked in skin, flesh, without salt", "Vegetables and Vegetable Products", 90, 2, 0.2, 21, 6.5, 3.3, 36, ("medium", 114)),
    ("sr:09003", "Apples, raw, with skin", "Fruits and Fruit Juices", 52, 0.3, 0.2, 14, 10, 2.4, 1, ("medium", 182)),
    ("sr:09040", "Bananas, raw", "Fruits and Fruit Juices", 89, 1.1, 0.3, 23, 12, 2.6, 1, ("medium", 118)),
    ("sr:09037", "Avocados, raw, all commercial varieties", "Fruits and Fruit Juices", 160, 2, 15, 8.5, 0.7, 6.7, 7, ("fruit", 201)),
    ("sr:08121", "Cereals, oats, regular and quick, not fortified, dry", "Breakfast Cereals", 379, 13, 6.5, 68, 1, 10, 6, ("cup", 81)),
    ("sr:08123", "Oatmeal, cooked with water, without salt", "Breakfast Cereals", 71, 2.5, 1.5, 12, 0.3, 1.7, 4, ("cup", 234)),
    ("sr:01256", "Yogurt, Greek, plain, nonfat", "Dairy and Egg Products", 59, 10, 0.4, 3.6, 3.2, 0, 36, ("container", 170)),
    ("sr:01077", "Milk, whole, 3.25% milkfat, with added vitamin D", "Dairy and Egg Products", 61, 3.2, 3.3, 4.8, 5, 0, 43, ("cup", 244)),
    ("sr:01009", "Cheese, cheddar", "Dairy and Egg Products", 403, 23, 33, 3.1, 0.5, 0, 653, ("slice", 28)),
    ("sr:01129", "Egg, whole, cooked, hard-boiled", "Dairy and Egg Products", 155, 13, 11, 1.1, 1.1, 0, 124, ("large", 50)),
    ("sr:16098", "Peanut butter, smooth style, with salt", "Legumes and Legume Products", 588, 25, 50, 20, 9, 6, 459, ("tbsp", 16)),
    ("sr:12061", "Nuts, almonds", "Nut and Seed Products", 579, 21, 50, 22, 4.4, 12.5, 1, ("cup", 143)),
    ("sr:18075", "Bread, whole-wheat, commercially prepared", "Baked Products", 252, 12, 3.5, 43, 4.4, 6, 450, ("slice", 32)),
    ("sr:16158", "Hummus, commercial", "Legumes and Legume Products", 166, 7.9, 9.6, 14, 0.3, 6, 379, ("tbsp", 15)),
]
NUTRIENTS = [(1008, "Energy", "KCAL"), (1003, "Protein", "G"), (1004, "Total lipid (fat)", "G"),
             (1005, "Carbohydrate, by difference", "G"), (2000, "Sugars, Total", "G"),
             (1079, "Fiber, total dietary", "G"), (1093, "Sodium, Na", "MG")]

# recipe_id, title, meal tag, servings, [(food_id, grams)], allergen overrides {allergen: status}
RECIPES = [
    ("t/chicken-rice-bowl", "Chicken Rice Bowl", "lunch", 2, [("sr:05064", 240), ("sr:20037", 300), ("sr:11091", 150)], {}),
    ("t/salmon-quinoa", "Salmon Quinoa Plate", "dinner", 2, [("sr:15237", 300), ("sr:20137", 280), ("sr:11457", 60)], {"fish": "contains"}),
    ("t/peanut-noodles", "Peanut Noodles", "lunch", 2, [("sr:20421", 300), ("sr:16098", 64), ("sr:11124", 60)], {"peanuts": "contains", "wheat": "contains", "gluten": "contains"}),
    ("t/lentil-soup", "Lentil Carrot Soup", "lunch", 3, [("sr:16070", 500), ("sr:11124", 150)], {}),
    ("t/tofu-stir-fry", "Tofu Broccoli Stir Fry", "dinner", 2, [("sr:16127", 300), ("sr:11091", 200), ("sr:20037", 300)], {"soybeans": "contains"}),
    ("t/yogurt-parfait", "Yogurt Parfait", "breakfast", 1, [("sr:01256", 170), ("sr:09040", 118), ("sr:12061", 20)], {"milk": "contains", "tree_nuts": "contains"}),
    ("t/bean-bowl", "Black Bean Sweet Potato Bowl", "lunch", 2, [("sr:16015", 340), ("sr:11508", 228), ("sr:09037", 100)], {}),
    ("t/mystery-bowl", "House Grain Bowl", "lunch", 2, [("sr:20137", 300), ("sr:16015", 200)], {"peanuts": "uncertain", "tree_nuts": "uncertain", "sesame": "uncertain"}),
    ("t/shrimp-pasta", "Shrimp Pasta", "dinner", 2, [("sr:15150", 290), ("sr:20421", 280)], {"crustacean_shellfish": "contains", "wheat": "contains", "gluten": "contains"}),
    ("t/egg-toast", "Egg Toast", "breakfast", 1, [("sr:01129", 100), ("sr:18075", 64)], {"egg": "contains", "wheat": "contains", "gluten": "contains"}),
    ("t/hummus-plate", "Hummus Veggie Plate", "lunch", 2, [("sr:16158", 120), ("sr:11124", 120), ("sr:11457", 60)], {"sesame": "contains"}),
    ("t/cheesy-broccoli", "Cheesy Broccoli Bake", "dinner", 2, [("sr:11091", 300), ("sr:01009", 120)], {"milk": "contains"}),
    ("t/oat-banana", "Banana Oat Porridge", "breakfast", 1, [("sr:08123", 234), ("sr:09040", 118), ("sr:01077", 120)], {"milk": "contains"}),
    ("t/avocado-salad", "Avocado Spinach Salad", "lunch", 1, [("sr:09037", 150), ("sr:11457", 60), ("sr:11124", 61)], {}),
]
ALLERGENS = ["milk", "egg", "fish", "crustacean_shellfish", "tree_nuts", "peanuts", "wheat", "soybeans", "sesame", "gluten"]


def write_runtime_home(home: Path, encoder, train_gat: bool = True) -> Path:
    """Write kb.duckdb, recipes.duckdb, both text indexes and (optionally) GAT artifacts under ``home``."""
    from assets.embeddings.food_index import build_food_text_index
    from runtime.artifacts import FOOD_INDEX_NAME, RECIPE_INDEX_NAME, EmbeddingIndex
    from runtime.config import HomeLayout
    from runtime.kb import kb_checksum

    layout = HomeLayout(Path(home))
    layout.artifacts.mkdir(parents=True, exist_ok=True)
    foods = pd.DataFrame([{"food_id": f[0], "name": f[1], "category": f[2], "source": "sr28", "sr_ndb": f[0][3:],
                           "fdc_id": None, "fndds_code": None, "aliases": "", "n_records": 1, "category_id": None}
                          for f in FOODS])
    fn = pd.DataFrame([(f[0], nid, float(v)) for f in FOODS for (nid, _, _), v in zip(NUTRIENTS, f[3:10])],
                      columns=["food_id", "nutrient_id", "amount"])
    portions = pd.DataFrame([{"food_id": f[0], "seq": 1, "amount": 1.0, "measure": f[10][0],
                              "gram_weight": float(f[10][1]), "source": "sr28"} for f in FOODS])
    nutrients = pd.DataFrame([{"nutrient_id": n, "name": name, "unit": u, "sr_nutr_no": None} for n, name, u in NUTRIENTS])
    with duckdb.connect(str(layout.kb_path)) as con:
        for name, df in (("foods", foods), ("food_nutrients", fn), ("food_portions", portions), ("nutrients", nutrients)):
            con.register("df", df)
            con.execute(f"create or replace table {name} as select * from df")
            con.unregister("df")
        con.execute("create or replace table build_info as select 'built_at' as key, 'fixture' as value")
    per100 = {f[0]: dict(zip(("energy_kcal", "protein_g", "fat_g", "carb_g", "sugars_g", "fiber_g", "sodium_mg"), f[3:10]))
              for f in FOODS}
    names = {f[0]: f[1] for f in FOODS}
    rec, lines, nut, tags, alg = [], [], [], [], []
    for rid, title, meal, servings, ings, allergens in RECIPES:
        rec.append({"recipe_id": rid, "title": title, "source": "fixture", "url": "", "directions": "", "site_tags": ""})
        tot = {k: 0.0 for k in ("energy_kcal", "protein_g", "fat_g", "carb_g", "sugars_g", "fiber_g", "sodium_mg")}
        for pos, (fid, grams) in enumerate(ings):
            lines.append({"recipe_id": rid, "position": pos, "raw": f"{grams} g {names[fid]}", "kind": "food",
                          "food": names[fid].split(",")[0].lower(), "food_id": fid, "food_name": names[fid],
                          "grounded": True, "grams": float(grams), "quantity": float(grams), "unit": "g", "prep": None,
                          "confidence": 0.9, "grams_method": "mass as written"})
            for k in tot:
                tot[k] += per100[fid][k] * grams / 100
        nut.append({"recipe_id": rid, "servings": servings, **{f"{k}_per_serving": v / servings for k, v in tot.items()},
                    "sat_fat_g_per_serving": 0.0})
        tags.append({"recipe_id": rid, "tag_type": "meal_type", "tag": meal, "origin": "site"})
        alg.append({"recipe_id": rid, **{a: allergens.get(a, "free") for a in ALLERGENS}})
    with duckdb.connect(str(layout.root / "recipes.duckdb")) as con:
        for name, df in (("recipes", pd.DataFrame(rec)), ("recipe_ingredient_lines", pd.DataFrame(lines)),
                         ("recipe_nutrition", pd.DataFrame(nut)), ("recipe_tags", pd.DataFrame(tags)),
                         ("recipe_allergens", pd.DataFrame(alg))):
            con.register("df", df)
            con.execute(f"create or replace table {name} as select * from df")
            con.unregister("df")
    build_food_text_index(layout.kb_path, encoder, kb_checksum(layout.kb_path)).save(layout.index_dir(FOOD_INDEX_NAME))
    ids = sorted(r[0] for r in RECIPES)
    titles = {r[0]: r[1] + ": " + ", ".join(names[f].split(",")[0] for f, _ in r[4]) for r in RECIPES}
    EmbeddingIndex.build(ids, encoder.encode([titles[i] for i in ids]), model=encoder.model_name).save(
        layout.index_dir(RECIPE_INDEX_NAME))
    if train_gat:
        from assets.graph import build, gat

        spec = build.GraphSpec(nutrients=tuple(n for n, _, _ in NUTRIENTS), max_recipes=None, min_grounded=1)
        tables = build.read_graph_tables(layout.kb_path, layout.root / "recipes.duckdb", spec)
        graph = build.build_graph(tables)
        res = gat.train_gat(graph, gat.GATConfig(epochs=5, threads=1), progress=False, device="cpu")
        gat.export(res, graph, tables, layout.artifacts, {"fixture": True})
    return layout.root
