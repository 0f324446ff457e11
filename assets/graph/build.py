"""The heterogeneous food–nutrient–recipe–tag graph (torch-geometric ``HeteroData``).

Node types: ``food`` (every canonical KB food), ``nutrient`` (the configured nutrient set, all present in the
KB), ``recipe`` (a deterministic sample of the recipe database, see :class:`GraphSpec`) and ``tag`` (the recipe
tags of those recipes). Edge types, each with its reverse:

* ``food -contains-> nutrient``, edge attribute ``log(1 + amount per 100 g)``; only amounts > 0 are edges, so a
  missing or zero amount is a non-edge the existence head learns to tell apart;
* ``recipe -uses-> food`` (ingredient containment, from grounded ingredient lines);
* ``recipe -tagged-> tag``;
* ``food -substitutes-> food`` from HealthyFoodSubs, **only the pairs handed in** (the training part of the
  split being evaluated; every pair for the runtime graph). A test pair is never an edge.

Every node type keeps its ids (``data[nt].ids``), so embeddings map back to KB food ids, nutrient ids and
recipe ids without Dagster.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import torch
from torch_geometric.data import HeteroData

from runtime.config import MissingInputError

# Macros, energy and the micronutrients the gap analysis and Stage 2 talk about (FDC nutrient ids).
DEFAULT_NUTRIENTS = [1008, 1003, 1004, 1005, 1079, 2000, 1051, 1093, 1092, 1087, 1089, 1090, 1258, 1253,
                     1162, 1106, 1178, 1177]

EDGE_TYPES = [("food", "contains", "nutrient"), ("nutrient", "rev_contains", "food"),
              ("recipe", "uses", "food"), ("food", "rev_uses", "recipe"),
              ("recipe", "tagged", "tag"), ("tag", "rev_tagged", "recipe"),
              ("food", "substitutes", "food"), ("food", "rev_substitutes", "food")]
NODE_TYPES = ["food", "nutrient", "recipe", "tag"]
SUB_URI = "http://idea.rpi.edu/heals/kb/usda#"


class GraphInvalid(ValueError):
    """The graph failed a structural check (dangling edge, node count mismatch)."""


@dataclass(frozen=True)
class GraphSpec:
    """What goes into the graph.

    * nutrients: ``nutrients`` when given, else every KB nutrient that at least ``min_nutrient_share`` of the
      foods carry with an amount > 0 (10 %: 93 nutrients on the full KB), always with ``DEFAULT_NUTRIENTS``;
    * recipes: every recipe with at least ``min_grounded`` distinct grounded ingredient foods, or a deterministic
      sample of ``max_recipes`` of them (recipes outside a sample get ingredient-mean vectors at export time,
      see ``assets.graph.gat.recipe_vectors``).
    """

    nutrients: tuple[int, ...] | None = None
    max_recipes: int | None = None
    min_grounded: int = 3
    min_nutrient_share: float = 0.10
    sample_seed: str = "nutri-atlas"
    extra: dict = field(default_factory=dict)


SAMPLE_SPEC = GraphSpec(nutrients=tuple(DEFAULT_NUTRIENTS), max_recipes=6000)   # the graph before the whole one


# --------------------------------------------------------------------------- substitution pairs


def load_substitution_pairs(path: Path, kb_path: Path) -> pd.DataFrame:
    """HealthyFoodSubs pairs as KB food ids: columns ``query, substitute`` (SR NDB -> ``sr:NNNNN``).

    Accepts the 2023 (``;``) and 2022 (``,``) files. Pairs whose foods are not in the KB are dropped (their
    count is in ``attrs['dropped']``).
    """
    path = Path(path)
    if not path.exists():
        raise MissingInputError(f"HealthyFoodSubs pair file {path} is missing (expected under the data directory's "
                                "healthyfoodsubs/; set the benchmark's data_path).")
    sep = ";" if path.read_text(encoding="utf-8").splitlines()[0].count(";") >= 3 else ","
    raw = pd.read_csv(path, sep=sep, dtype=str)
    q = raw.iloc[:, 0].str.replace(SUB_URI, "", regex=False).str.zfill(5)
    s = raw.iloc[:, 2].str.replace(SUB_URI, "", regex=False).str.zfill(5)
    pairs = pd.DataFrame({"query": "sr:" + q, "substitute": "sr:" + s}).drop_duplicates()
    with duckdb.connect(str(kb_path), read_only=True) as con:
        known = set(con.execute("select food_id from foods").df().food_id)
    keep = pairs["query"].isin(known) & pairs["substitute"].isin(known) & (pairs["query"] != pairs["substitute"])
    out = pairs[keep].reset_index(drop=True)
    out.attrs["dropped"] = int((~keep).sum())
    return out


# --------------------------------------------------------------------------- graph tables


@dataclass
class GraphTables:
    """The plain tables a graph is made of (read once, reused for every split)."""

    foods: list[str]
    nutrients: list[int]
    recipes: list[str]
    tags: list[str]
    food_nutrient: pd.DataFrame      # food_id, nutrient_id, amount
    recipe_food: pd.DataFrame        # recipe_id, food_id
    recipe_tag: pd.DataFrame         # recipe_id, tag
    all_recipe_food: pd.DataFrame    # for ingredient-mean vectors of recipes outside the sample
    spec: GraphSpec


def _sample_key(recipe_id: str, seed: str) -> str:
    return hashlib.md5(f"{seed}:{recipe_id}".encode()).hexdigest()


def read_graph_tables(kb_path: Path, recipe_db: Path | None, spec: GraphSpec = GraphSpec()) -> GraphTables:
    """Read foods, nutrients and (when the recipe database exists) recipes and tags."""
    with duckdb.connect(str(kb_path), read_only=True) as con:
        foods = con.execute("select food_id from foods order by food_id").df().food_id.tolist()
        have = set(con.execute("select nutrient_id from nutrients").df().nutrient_id.astype(int))
        nutrients = list(spec.nutrients) if spec.nutrients is not None else carried_nutrients(con, spec)
        missing = [n for n in nutrients if n not in have]
        if missing:
            raise GraphInvalid(f"nutrients {missing} are not in the knowledge base {kb_path}")
        nlist = ",".join(str(n) for n in nutrients)
        fn = con.execute(f"""select food_id, nutrient_id, amount from food_nutrients
                             where nutrient_id in ({nlist}) and amount > 0""").df()
    recipes: list[str] = []
    rf = pd.DataFrame(columns=["recipe_id", "food_id"])
    rt = pd.DataFrame(columns=["recipe_id", "tag"])
    all_rf = rf
    if recipe_db is not None and Path(recipe_db).exists():
        with duckdb.connect(str(recipe_db), read_only=True) as con:
            all_rf = con.execute("""select distinct recipe_id, food_id from recipe_ingredient_lines
                                    where grounded and food_id is not null""").df()
            tags = con.execute("select distinct recipe_id, tag_type || ':' || tag as tag from recipe_tags").df()
        counts = all_rf.groupby("recipe_id").size()
        eligible = sorted(counts[counts >= spec.min_grounded].index, key=lambda r: _sample_key(r, spec.sample_seed))
        recipes = sorted(eligible[: spec.max_recipes] if spec.max_recipes is not None else eligible)
        chosen = set(recipes)
        rf = all_rf[all_rf.recipe_id.isin(chosen)].reset_index(drop=True)
        rt = tags[tags.recipe_id.isin(chosen)].reset_index(drop=True)
    return GraphTables(foods=foods, nutrients=nutrients, recipes=recipes,
                       tags=sorted(rt.tag.unique().tolist()), food_nutrient=fn, recipe_food=rf, recipe_tag=rt,
                       all_recipe_food=all_rf, spec=spec)


def carried_nutrients(con, spec: GraphSpec) -> list[int]:
    """The ``DEFAULT_NUTRIENTS`` any food carries, plus every nutrient carried (amount > 0) by at least
    ``spec.min_nutrient_share`` of the foods, in id order after the defaults."""
    n_food = con.execute("select count(*) from foods").fetchone()[0]
    rows = con.execute("""select nutrient_id from food_nutrients where amount > 0 group by nutrient_id
                          having count(distinct food_id) >= ? order by nutrient_id""",
                       [spec.min_nutrient_share * n_food]).fetchall()
    carried = con.execute("select distinct nutrient_id from food_nutrients where amount > 0").df().nutrient_id
    core = [n for n in DEFAULT_NUTRIENTS if n in set(carried.astype(int))]     # a small KB may lack some
    return core + [int(r[0]) for r in rows if int(r[0]) not in DEFAULT_NUTRIENTS]


def _index(ids: list, values: pd.Series, what: str) -> np.ndarray:
    pos = {v: i for i, v in enumerate(ids)}
    out = values.map(pos)
    if out.isna().any():
        bad = values[out.isna()].iloc[0]
        raise GraphInvalid(f"dangling {what} edge: {bad!r} is not a node")
    return out.to_numpy(dtype=np.int64)


def build_graph(tables: GraphTables, substitution_pairs: pd.DataFrame | None = None) -> HeteroData:
    """Assemble the ``HeteroData`` (all edges; the trainer splits food–nutrient edges itself)."""
    data = HeteroData()
    for nt, ids in (("food", tables.foods), ("nutrient", tables.nutrients), ("recipe", tables.recipes),
                    ("tag", tables.tags)):
        data[nt].num_nodes = len(ids)
        data[nt].ids = list(ids)

    def put(src: str, rel: str, dst: str, s: np.ndarray, d: np.ndarray, attr: np.ndarray | None = None) -> None:
        ei = torch.as_tensor(np.stack([s, d]) if len(s) else np.zeros((2, 0)), dtype=torch.long)
        a = torch.as_tensor(attr if attr is not None else np.zeros(len(s)), dtype=torch.float32).view(-1, 1)
        data[src, rel, dst].edge_index = ei
        data[src, rel, dst].edge_attr = a
        data[dst, f"rev_{rel}", src].edge_index = ei.flip(0)
        data[dst, f"rev_{rel}", src].edge_attr = a.clone()

    fn = tables.food_nutrient
    put("food", "contains", "nutrient", _index(tables.foods, fn.food_id, "food–nutrient"),
        _index(tables.nutrients, fn.nutrient_id.astype(int), "food–nutrient"), np.log1p(fn.amount.to_numpy()))
    rf = tables.recipe_food
    put("recipe", "uses", "food", _index(tables.recipes, rf.recipe_id, "recipe–food"),
        _index(tables.foods, rf.food_id, "recipe–food"))
    rt = tables.recipe_tag
    put("recipe", "tagged", "tag", _index(tables.recipes, rt.recipe_id, "recipe–tag"),
        _index(tables.tags, rt.tag, "recipe–tag"))
    sp = substitution_pairs if substitution_pairs is not None else pd.DataFrame(columns=["query", "substitute"])
    put("food", "substitutes", "food", _index(tables.foods, sp["query"], "substitution"),
        _index(tables.foods, sp["substitute"], "substitution"))
    return data


def check_graph(data: HeteroData, expected_counts: dict[str, int]) -> dict[str, int]:
    """Raise :class:`GraphInvalid` on a dangling edge or a node count that differs from its source table."""
    for nt, n in expected_counts.items():
        if data[nt].num_nodes != n:
            raise GraphInvalid(f"{nt} nodes: graph has {data[nt].num_nodes}, source has {n}")
    for et in data.edge_types:
        ei = data[et].edge_index
        if ei.numel() == 0:
            continue
        src, _, dst = et
        if int(ei[0].min()) < 0 or int(ei[0].max()) >= data[src].num_nodes or \
                int(ei[1].min()) < 0 or int(ei[1].max()) >= data[dst].num_nodes:
            raise GraphInvalid(f"dangling edge in {et}")
    return {"_".join(et): int(data[et].edge_index.shape[1]) for et in data.edge_types}


def test_pairs_absent(data: HeteroData, test_pairs: pd.DataFrame) -> bool:
    """True when no test pair (in either direction) is a substitution edge of ``data``: the leak guard."""
    ids = {f: i for i, f in enumerate(data["food"].ids)}
    ei = data["food", "substitutes", "food"].edge_index
    edges = set(zip(ei[0].tolist(), ei[1].tolist()))
    for q, s in zip(test_pairs["query"], test_pairs["substitute"]):
        a, b = ids[q], ids[s]
        if (a, b) in edges or (b, a) in edges:
            return False
    return True


def food_categories(kb_path: Path, food_ids: list[str]) -> np.ndarray:
    """An int code per food (its KB category; SR foods carry their SR food group), aligned to ``food_ids``."""
    with duckdb.connect(str(kb_path), read_only=True) as con:
        cats = dict(con.execute("select food_id, coalesce(category, '') from foods").fetchall())
    codes: dict[str, int] = {}
    return np.array([codes.setdefault(cats.get(f, ""), len(codes)) for f in food_ids], dtype=np.int64)
