"""The food graph, the GATv2 trainer and the HealthyFoodSubs metric code, on tiny synthetic data."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from assets.graph import build, gat
from evaluation import healthyfoodsubs as hfs


def tiny_tables(n_food: int = 40, n_nut: int = 5, n_recipe: int = 12, seed: int = 0) -> build.GraphTables:
    rng = np.random.default_rng(seed)
    foods = [f"sr:{i:05d}" for i in range(n_food)]
    nutrients = list(range(1000, 1000 + n_nut))
    fn = [(f, n, float(rng.gamma(2.0, 5.0) * (1 + (i % 3)))) for i, f in enumerate(foods) for n in nutrients
          if rng.random() < 0.8]
    recipes = [f"r{i}" for i in range(n_recipe)]
    rf = pd.DataFrame([(r, foods[j]) for r in recipes for j in rng.choice(n_food, 4, replace=False)],
                      columns=["recipe_id", "food_id"])
    rt = pd.DataFrame([(r, f"meal_type:{'lunch' if i % 2 else 'dinner'}") for i, r in enumerate(recipes)],
                      columns=["recipe_id", "tag"])
    return build.GraphTables(foods=foods, nutrients=nutrients, recipes=recipes, tags=sorted(rt.tag.unique()),
                             food_nutrient=pd.DataFrame(fn, columns=["food_id", "nutrient_id", "amount"]),
                             recipe_food=rf, recipe_tag=rt, all_recipe_food=rf, spec=build.GraphSpec())


def tiny_pairs(foods: list[str]) -> pd.DataFrame:
    rows = [(foods[i], foods[i + 1]) for i in range(0, 30, 2)] + [(foods[i + 1], foods[i]) for i in range(0, 10, 2)]
    return pd.DataFrame(rows, columns=["query", "substitute"])


def test_graph_has_every_edge_type_with_reverse_and_no_dangling_edges():
    t = tiny_tables()
    g = build.build_graph(t, tiny_pairs(t.foods))
    counts = build.check_graph(g, {"food": 40, "nutrient": 5, "recipe": 12, "tag": 2})
    assert counts["food_contains_nutrient"] == len(t.food_nutrient) == counts["nutrient_rev_contains_food"]
    assert counts["food_substitutes_food"] == 20
    attr = g["food", "contains", "nutrient"].edge_attr.view(-1).numpy()
    assert np.allclose(attr, np.log1p(t.food_nutrient.amount.to_numpy()), atol=1e-6)
    with pytest.raises(build.GraphInvalid, match="food nodes"):
        build.check_graph(g, {"food": 41})
    bad = tiny_tables()
    bad.recipe_food.loc[0, "food_id"] = "sr:99999"
    with pytest.raises(build.GraphInvalid, match="dangling"):
        build.build_graph(bad)


def test_tiny_graph_trains_and_its_loss_falls():
    t = tiny_tables()
    g = build.build_graph(t, tiny_pairs(t.foods))
    res = gat.train_gat(g, gat.GATConfig(epochs=40, seed=1, threads=1), progress=False, device="cpu")
    first = np.mean([h["loss"] for h in res.history[:3]])
    last = np.mean([h["loss"] for h in res.history[-3:]])
    assert last < 0.7 * first
    assert gat.finite(res)
    assert res.embeddings["food"].shape == (40, 64) and res.embeddings["nutrient"].shape == (5, 64)
    z = res.embeddings["food"] / np.linalg.norm(res.embeddings["food"], axis=1, keepdims=True)
    pos = np.mean([z[2 * i] @ z[2 * i + 1] for i in range(15)])
    assert pos > np.mean(z @ z.T)     # trained substitution pairs end up closer than average


def block_tables(n_food: int = 60, n_nut: int = 6, seed: int = 0) -> build.GraphTables:
    """A learnable graph: even foods carry the first half of the nutrients, odd foods the second, and every
    amount is food scale × nutrient scale, so a withheld edge is predictable from the food's other edges."""
    t = tiny_tables(n_food=n_food, n_nut=n_nut, seed=seed)
    rng = np.random.default_rng(seed)
    food_scale, nutrient_scale = np.exp(rng.normal(0, 1, n_food)), np.exp(rng.normal(0, 1, n_nut))
    half = n_nut // 2
    rows = [(f, t.nutrients[j], float(10 * food_scale[i] * nutrient_scale[j])) for i, f in enumerate(t.foods)
            for j in (range(half) if i % 2 == 0 else range(half, n_nut))]
    t.food_nutrient = pd.DataFrame(rows, columns=["food_id", "nutrient_id", "amount"])
    return t


def test_gat_generalizes_to_withheld_edges_of_a_learnable_graph():
    t = block_tables()
    g = build.build_graph(t)
    log_amount = np.log1p(t.food_nutrient.amount)
    mean_rmse = float(np.sqrt((log_amount - log_amount.groupby(t.food_nutrient.nutrient_id).transform("mean"))
                              .pow(2).mean()))       # predicting each nutrient's mean amount
    lines = []
    res = gat.train_gat(g, gat.GATConfig(epochs=60, seed=0, threads=1), progress=False, device="cpu",
                        log=lines.append)
    assert res.metrics["test_rmse_log"] < 0.5 * mean_rmse
    assert len(lines) == 12 and lines[-1].startswith("GATv2 epoch 60/60: loss ") and "val RMSE" in lines[-1]
    assert all("elapsed" in line and "ETA" in line for line in lines)
    # weighted towards existence, held-out edges rank above non-edges (same group vs. the other group)
    res = gat.train_gat(g, gat.GATConfig(epochs=60, seed=0, threads=1, existence_weight=2.0), progress=False,
                        device="cpu")
    assert res.metrics["test_existence_auc"] > 0.9


def test_leak_guard_no_test_pair_is_a_training_edge():
    t = tiny_tables()
    pairs = tiny_pairs(t.foods)
    for seed in range(5):
        train, val, test = hfs.split_pairs(pairs, seed)
        assert len(train) + len(val) + len(test) == len(pairs)
        g = build.build_graph(t, train)
        assert build.test_pairs_absent(g, test)
        fwd = set(zip(train["query"], train["substitute"]))
        assert not any((q, s) in fwd or (s, q) in fwd for q, s in zip(test["query"], test["substitute"]))
    g_all = build.build_graph(t, pairs)
    assert not build.test_pairs_absent(g_all, test)   # the guard does fire when a test pair is an edge


def test_metrics_on_hand_computed_rankings():
    assert hfs.average_precision([1, 3]) == pytest.approx((1 / 1 + 2 / 3) / 2)
    assert hfs.average_precision([2]) == pytest.approx(0.5)
    m = hfs.query_metrics([7, 4, 12])
    assert m["RR"] == pytest.approx(0.25) and m["hit@5"] == 1.0 and m["hit@10"] == 1.0
    assert m["AP"] == pytest.approx((1 / 4 + 2 / 7 + 3 / 12) / 3)
    agg = hfs.aggregate([hfs.query_metrics([1]), hfs.query_metrics([6, 20])])
    assert agg["MAP"] == pytest.approx((1 + (1 / 6 + 2 / 20) / 2) / 2)
    assert agg["RR@5"] == 0.5 and agg["RR@10"] == 1.0 and agg["MRR"] == pytest.approx((1 + 1 / 6) / 2)


def test_category_rank_pools_by_the_substitutes_category_and_excludes_the_query():
    scores = np.array([0.99, 0.9, 0.8, 0.7, 0.6, 0.5])
    category = np.array([0, 0, 1, 0, 1, 1])
    # query 0 (category 0); relevant 4 (category 1): items of category 1 above it: 2 -> rank 2
    # relevant 3 (category 0): items of category 0 above it, query excluded: 1 -> rank 2
    assert hfs.category_ranks(scores, 0, [4, 3], category) == [2, 2]
    # other relevant items are not removed: relevant 2 and 4 both in category 1
    assert hfs.category_ranks(scores, 0, [2, 4], category) == [1, 2]


def test_leak_free_set_drops_training_substitutes_in_either_direction():
    rel = {"a": {"b", "c", "d"}}
    train = pd.DataFrame({"query": ["a", "d"], "substitute": ["b", "a"]})
    assert hfs.leak_free_sets(rel, train) == {"a": {"c"}}


def test_rankers_use_the_hybrid_primitive_end_to_end():
    rng = np.random.default_rng(0)
    ids = [f"sr:{i:05d}" for i in range(30)]
    text = rng.normal(size=(30, 8)).astype(np.float32)
    text /= np.linalg.norm(text, axis=1, keepdims=True)
    vocab = hfs.Vocabulary(ids, np.array([i % 3 for i in range(30)]), text)
    gat_vec = text.copy()
    gat_vec[3] = gat_vec[0]                     # graph says 3 is a perfect substitute of 0
    res = hfs.evaluate_rankings(vocab, gat_vec, [ids[0]], {ids[0]: {ids[3]}}, [0.0, 1.0])
    assert res[1.0]["MAP"] == 1.0 and res[1.0]["RR@5"] == 1.0
    assert res[0.0]["queries"] == 1


def test_reports_over_disjoint_seeds_merge_into_one_summary():
    cfg = hfs.SubsConfig(pairs_path="p", categories_path="c", splits=1, alphas=[0.0, 0.5, 1.0])

    def split(seed, v):
        m = {"MAP": v, "MRR": v, "RR@5": v, "RR@10": v, "queries": 10}
        return {"seed": seed, "faithful": {str(a): m for a in cfg.alphas}, "leak_free": {str(a): m for a in cfg.alphas}}

    a = hfs.summarize(cfg, [split(0, 0.2)]) | {"pairs": 5}
    b = hfs.summarize(hfs.SubsConfig(**{**cfg.__dict__, "seed": 1}), [split(1, 0.4)]) | {"pairs": 5}
    m = hfs.merge_reports([a, b])
    assert m["splits_run"] == 2 and m["rankers"]["faithful"]["Hybrid"]["MAP"]["mean"] == pytest.approx(0.3)
    with pytest.raises(ValueError, match="overlap"):
        hfs.merge_reports([a, a])


def test_training_stops_once_the_schedule_takes_the_rate_under_min_lr():
    t = tiny_tables()
    g = build.build_graph(t, tiny_pairs(t.foods))
    lines: list[str] = []
    cfg = gat.GATConfig(epochs=200, seed=1, threads=1, plateau_patience=0, plateau_factor=0.5, min_lr=2e-3 * 0.5 ** 3)
    res = gat.train_gat(g, cfg, progress=False, device="cpu", log=lines.append)
    assert len(res.history) < 200 and res.metrics["epochs_run"] == len(res.history)
    assert res.history[-1]["lr"] < cfg.min_lr <= res.history[-2]["lr"]
    assert any("stopped after epoch" in x for x in lines) and gat.finite(res)
