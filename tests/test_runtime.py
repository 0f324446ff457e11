"""Runtime: the hybrid primitive, the four stages, gap analysis, cascade, memory, allergies, CLI and HTTP."""
from __future__ import annotations

import json
import multiprocessing as mp
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from runtime.allergens import ALIASES, food_allergen_status, line_allergens, normalize_allergies
from runtime.config import HomeLayout, MissingInputError
from runtime.memory import MemoryStore
from runtime.retrieval import hybrid_scores
from runtime.context import RequestContext
from runtime.filters import Constraints
from runtime.stages.foods import rank_foods, target_prose, target_queries
from runtime.stages.recipes import TIERS, macro_misses, rank_recipes
from runtime.stages.substitutes import find_substitutes
from runtime.targets import Profile, TargetAnswer, daily_energy, llm_meal_target, meal_target
from tests.runtime_fixture import write_runtime_home


@pytest.fixture(scope="session")
def runtime_home(tmp_path_factory, encoder):
    return write_runtime_home(tmp_path_factory.mktemp("runtime") / "home", encoder)


@pytest.fixture(scope="session")
def assistant(runtime_home, encoder):
    from runtime.assistant import Assistant

    return Assistant(layout=HomeLayout(runtime_home), encoder=encoder)


def _ctx(assistant, cons=None, available=(), emphasis=(), from_home=False) -> RequestContext:
    return RequestContext(assistant.foods, assistant.recipes, assistant.encoder, assistant.alpha, cons or Constraints(),
                          available=set(available), emphasis=list(emphasis), from_home=from_home)


# --------------------------------------------------------------------------- the primitive


def test_hybrid_primitive_matches_its_definition_on_every_path():
    rng = np.random.default_rng(0)
    xt, xg = rng.normal(size=(50, 8)), rng.normal(size=(50, 4))
    qt, qg = rng.normal(size=8), rng.normal(size=4)
    full = 0.3 * (xg @ qg) + 0.7 * (xt @ qt)
    assert np.allclose(hybrid_scores(qt, xt, qg, xg, alpha=0.3), full)
    assert np.allclose(hybrid_scores(qt, xt, qg, xg, alpha=0.0), xt @ qt)
    assert np.allclose(hybrid_scores(qt, xt, qg, xg, alpha=1.0), xg @ qg)
    small, large = np.array([3, 7, 1]), np.arange(0, 50, 2)        # gathered and score-then-select paths
    assert np.allclose(hybrid_scores(qt, xt, qg, xg, 0.3, pool=small), full[small])
    assert np.allclose(hybrid_scores(qt, xt, qg, xg, 0.3, pool=large), full[large])
    assert np.allclose(hybrid_scores(np.stack([qt, qt]), xt, np.stack([qg, qg]), xg, 0.3)[1], full)
    with pytest.raises(ValueError, match="alpha"):
        hybrid_scores(qt, xt, qg, xg, alpha=1.5)


# --------------------------------------------------------------------------- Stage 1 and gap analysis


def test_stage1_grounds_mentions_with_grams_sources_and_confidence(assistant):
    items = assistant.ground("a cup of milk and 120 g brown rice")
    assert [i["food_id"] for i in items] == ["sr:01077", "sr:20037"]
    assert items[1]["grams"] == 120 and items[1]["grams_method"]
    assert items[0]["grams"] == pytest.approx(244, rel=0.05)
    assert items[0]["source_ids"]["sr_ndb"] == "01077" and 0 < items[0]["confidence"] <= 1.01
    assert assistant.foods.mode == "hybrid"


def test_gap_analysis_uses_eer_amdr_and_the_days_intake():
    p = Profile(age=40, sex="male", weight_kg=80, height_cm=180, activity="active")
    kcal, how = daily_energy(p)
    assert kcal == pytest.approx(662 - 9.53 * 40 + 1.25 * (15.91 * 80 + 539.6 * 1.8)) and "EER" in how
    t = meal_target(p, meal="lunch")
    assert t.energy_kcal == pytest.approx(0.35 * kcal / (0.25 + 0.35 + 0.30 + 0.10) * 1.0, rel=0.2)
    assert 0.45 <= 4 * t.carb_g / t.energy_kcal <= 0.65
    assert meal_target(Profile(condition="diabetes"), meal="lunch").carb_pct_range == (0.0, 0.26)
    big = meal_target(Profile(), {"energy_kcal": 1200, "protein_g": 20}, ["breakfast"], "lunch")
    small = meal_target(Profile(), {"energy_kcal": 300, "protein_g": 20}, ["breakfast"], "lunch")
    assert big.energy_kcal < small.energy_kcal and any("eaten today" in r for r in big.reasons)
    assert meal_target(Profile(condition="hypertension")).sodium_mg_max < meal_target(Profile()).sodium_mg_max
    with pytest.raises(ValueError, match="condition"):
        Profile(condition="flu")


class _FakeLLM:
    def __init__(self, text: str) -> None:
        self.text = text

    def chat(self, messages, schema=None, max_tokens=256, timeout_s=60.0):
        from runtime.llm import LLMCall

        return LLMCall(self.text, 10, 10, 0.01, 0.02, "stop")


def test_llm_target_is_validated_and_falls_back_on_invalid_output():
    good = TargetAnswer(energy_kcal=650, protein_g=35, fat_g=20, carb_g=80, reason="balanced lunch").model_dump_json()
    t = llm_meal_target(_FakeLLM(good), Profile(), {}, [], "lunch")
    assert t.source == "llm" and t.energy_kcal == 650
    bad = llm_meal_target(_FakeLLM('{"energy_kcal": "lots"}'), Profile(), {}, [], "lunch")
    assert bad.source == "deterministic" and "rejected" in bad.reasons[-1]
    too_carby = TargetAnswer(energy_kcal=600, protein_g=20, fat_g=10, carb_g=100, reason="x").model_dump_json()
    t2 = llm_meal_target(_FakeLLM(too_carby), Profile(condition="diabetes"), {}, [], "lunch")
    assert t2.source == "deterministic" and "low-carb" in t2.reasons[-1]


# --------------------------------------------------------------------------- Stages 2-4


def test_stage2_ranks_allowed_meal_foods_and_respects_allergy_and_diet(assistant):
    foods = assistant.foods
    t = meal_target(Profile(), meal="lunch")
    recs = rank_foods(_ctx(assistant), t, k=5)
    assert 3 <= len(recs) <= 5 and all(foods.meal_ok[foods.pos[r["food_id"]]] for r in recs)
    assert all({"hybrid", "macro_match", "preference"} <= set(r) for r in recs)
    veg = rank_foods(_ctx(assistant, Constraints(restrictions={"vegetarian"}, allergies={"peanuts"})), t, k=10)
    names = " ".join(r["name"] for r in veg).lower()
    assert "chicken" not in names and "salmon" not in names and "shrimp" not in names and "peanut" not in names
    # the graph side of the target query is a blend of nutrient-node embeddings
    _, q_gat = target_queries(_ctx(assistant), t)
    prose = target_prose(t, ["high-protein"], ["chicken"], {"vegan"})
    assert q_gat is not None and q_gat.shape == (64,)
    assert prose == "lunch food, high in protein, vegan, chicken" and not any(c.isdigit() for c in prose)


def test_stage3_substitutes_exclude_the_seed_and_use_the_pantry(assistant, tmp_path):
    foods = assistant.foods
    subs, scope = find_substitutes(_ctx(assistant), "sr:20037", k=5)
    assert scope == "all_foods" and "sr:20037" not in [s["food_id"] for s in subs] and len(subs) == 5
    avail = {"sr:20137", "sr:20421", "sr:11091"}
    subs2, scope2 = find_substitutes(_ctx(assistant, available=avail), "sr:20037", k=5)
    assert scope2 == "available_foods" and {s["food_id"] for s in subs2} <= avail


def test_stage4_cascade_order_and_tier_reporting(assistant):
    foods, recipes = assistant.foods, assistant.recipes
    chicken, rice = foods.pos["sr:05064"], foods.pos["sr:20037"]
    t = meal_target(Profile(daily_energy_kcal=1300), meal="lunch")     # 455 kcal: the strict window is ±20 %
    strict = rank_recipes(_ctx(assistant), [chicken, rice], t, k=1)
    assert strict["tier"] == "strict" and strict["relaxed"] == []
    assert all(r["meets_macros"] and r["overlap"] > 0 for r in strict["recipes"])
    # the chicken bowl (43 % carbohydrate) misses the balanced band; it leads once macros are dropped
    more = rank_recipes(_ctx(assistant), [chicken, rice], t, k=2)     # the strict recipe first, then the cascade fills
    assert more["tier"] in ("drop_macros", "loosen_overlap") and more["recipes"][0]["tier"] == "strict"
    assert more["recipes"][0]["recipe_id"] == strict["recipes"][0]["recipe_id"]
    assert more["recipes"][1]["recipe_id"] == "t/chicken-rice-bowl"
    tiny = meal_target(Profile(daily_energy_kcal=900), meal="snack")        # no recipe fits a 90 kcal snack
    r2 = rank_recipes(_ctx(assistant), [chicken], tiny, k=1)
    assert r2["tier"] == "drop_macros" and r2["relaxed"] == ["macros"]
    dislike_all = Constraints(dislikes={"chicken", "rice", "lentils", "beans", "quinoa", "spinach", "carrots",
                                        "avocados", "hummus", "pasta", "broccoli"})
    r3 = rank_recipes(_ctx(assistant, dislike_all), [chicken], t, k=1)
    assert r3["tier"] == "drop_dislikes" and r3["tier_index"] == len(TIERS)
    counts = list(r3["tier_counts"].values())
    assert counts[:4] == [0, 0, 0, 0] and counts[4] > 0


def test_a_relaxed_tier_relaxes_as_little_as_it_can(assistant):
    foods = assistant.foods
    chicken, rice = foods.pos["sr:05064"], foods.pos["sr:20037"]
    t = meal_target(Profile(daily_energy_kcal=1300), meal="lunch")
    ctx = _ctx(assistant)
    out = rank_recipes(ctx, [chicken, rice], t, k=8)
    misses = macro_misses(ctx, t)
    per_tier: dict[str, list[int]] = {}
    for rec in out["recipes"]:
        per_tier.setdefault(rec["tier"], []).append(int(misses[assistant.recipes.pos[rec["recipe_id"]]]))
    assert set(per_tier) - {"strict"}, per_tier                       # the cascade was reached
    assert all(m == 0 for m in per_tier.get("strict", []))
    assert all(v == sorted(v) for v in per_tier.values()), per_tier


def test_a_wanted_ingredient_keeps_the_dishes_that_have_it(assistant):
    foods, recipes = assistant.foods, assistant.recipes
    t = meal_target(Profile(daily_energy_kcal=2000), meal="lunch")
    rows = [foods.pos["sr:20037"]]                      # rice shown, carrots wanted (four lunches have them)
    has = lambda rid: "carrot" in recipes.ingredient_text[recipes.pos[rid]].lower()
    plain = [x["recipe_id"] for x in rank_recipes(_ctx(assistant), rows, t, k=3)["recipes"]]
    ctx = _ctx(assistant)
    ctx.wanted = ["carrots"]
    wanted = [x["recipe_id"] for x in rank_recipes(ctx, rows, t, k=3)["recipes"]]
    assert len(wanted) == 3 and all(has(r) for r in wanted)
    assert not all(has(r) for r in plain)               # without the ask, some of them had none


def test_one_recipe_per_title_in_an_answer(assistant):
    foods, recipes = assistant.foods, assistant.recipes
    chicken = foods.pos["sr:05064"]
    t = meal_target(Profile(daily_energy_kcal=2000), meal="lunch")
    first = rank_recipes(_ctx(assistant), [chicken], t, k=4)["recipes"]
    assert len(first) >= 2
    a, b = (recipes.pos[x["recipe_id"]] for x in first[:2])
    saved = recipes.titles[b]
    recipes.titles[b] = recipes.titles[a].upper() + "  "      # the same dish under the same name twice
    try:
        again = [x["recipe_id"] for x in rank_recipes(_ctx(assistant), [chicken], t, k=4)["recipes"]]
    finally:
        recipes.titles[b] = saved
    assert first[0]["recipe_id"] in again and first[1]["recipe_id"] not in again


def test_a_high_fiber_ask_counts_fiber_in_recipes_and_foods(assistant):
    from runtime.stages.foods import HIGH_FIBER_G
    t = meal_target(Profile(daily_energy_kcal=2000), meal="lunch")
    ctx = _ctx(assistant)
    plain = macro_misses(ctx, t)
    ctx.emphasis = ["high-fiber"]
    fiber = macro_misses(ctx, t)
    low = assistant.recipes.nut["fiber_g"] < HIGH_FIBER_G
    assert (fiber[low] == plain[low] + 1).all() and (fiber[~low] == plain[~low]).all()
    ans = assistant.recommend("what should I have for lunch to get more fiber?", record=False)
    c = assistant.foods.col
    top = [assistant.foods.pos[f["food_id"]] for f in ans["foods"][:3]]
    per_serving = assistant.foods.per100[top, c["fiber_g"]] * assistant.foods.serving_grams[top] / 100
    base = assistant.recommend("what should I have for lunch?", record=False)
    base_top = [assistant.foods.pos[f["food_id"]] for f in base["foods"][:3]]
    base_fiber = assistant.foods.per100[base_top, c["fiber_g"]] * assistant.foods.serving_grams[base_top] / 100
    assert "high-fiber" in ans["parsed"]["emphasis"] and per_serving.mean() >= base_fiber.mean()


def test_diet_words_of_names_that_do_not_say_meat_or_dairy():
    from runtime.catalog import ANIMAL_NAME, MEAT_NAME, NOT_MEAT_NAME
    for meat in ["Sirloin Steaks with Potatoes", "T.G.I. FRIDAY'S, classic sirloin steak (10 oz)", "2 bratwursts",
                 "Fast foods, hamburger; single, regular patty"]:
        assert MEAT_NAME.search(meat), meat
    for not_meat in ["4 hamburger buns", "hot dog buns", "2 ribs celery"]:
        assert not MEAT_NAME.search(not_meat), not_meat
    assert NOT_MEAT_NAME.search("Rolls, hamburger or hotdog, plain")
    assert ANIMAL_NAME.search("Mayonnaise, regular") and ANIMAL_NAME.search("Ghee") and not ANIMAL_NAME.search("Olive oil")


def test_stage4_never_relaxes_allergies_and_excludes_uncertain_labels(assistant):
    foods, recipes = assistant.foods, assistant.recipes
    t = meal_target(Profile(), meal="lunch")
    rows = [foods.pos["sr:16015"], foods.pos["sr:20137"]]      # the foods of the "uncertain" grain bowl
    free = rank_recipes(_ctx(assistant), rows, t, k=10)
    assert "t/mystery-bowl" in [r["recipe_id"] for r in free["recipes"]]
    for allergen in ("peanuts", "sesame", "tree_nuts"):
        out = rank_recipes(_ctx(assistant, Constraints(allergies={allergen},
                                                           dislikes={"beans", "quinoa", "lentil", "chicken"})), rows, t, k=20)
        ids = [r["recipe_id"] for r in out["recipes"]]
        assert "t/mystery-bowl" not in ids and all(r["allergens"][allergen] == "free" for r in out["recipes"])


def test_recommend_end_to_end_answer_shape(assistant):
    ans = assistant.recommend("I had oatmeal and an apple for breakfast, suggest a lunch", allergies=["peanut"],
                              record=False)
    assert [i["meal"] for i in ans["parsed"]["intake"]] == ["breakfast", "breakfast"] and ans["parsed"]["meals"] == ["lunch"]
    assert {i["food_id"] for i in ans["intake"]["items"]} >= {"sr:09003"}
    assert ans["intake"]["totals"]["energy_kcal"] > 50 and ans["target"]["meal"] == "lunch"
    assert ans["foods"] and ans["recipes"] and ans["tier"] in TIERS and ans["explanation"]
    assert all(r["allergens"]["peanuts"] == "free" for r in ans["recipes"])
    assert "per_serving" in ans["recipes"][0] and ans["substitutes"]["items"]
    json.dumps(ans)
    snack = assistant.recommend("suggest a high-protein snack I can grab from the kitchen", record=False)
    assert snack["parsed"]["from_home"] and "high-protein" in snack["parsed"]["emphasis"]
    assert snack["target"]["meal"] == "snack"


# --------------------------------------------------------------------------- allergies as a property


REQUESTS = ["I had oatmeal and an apple for breakfast, suggest a lunch", "suggest a dinner", "suggest a breakfast",
            "suggest a high-protein snack I can grab from the kitchen", "I had two eggs and toast, suggest a lunch",
            "recommend a low-carb dinner", "I had a banana for breakfast, suggest a light lunch"]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(allergies=st.lists(st.sampled_from(sorted(ALIASES)), min_size=1, max_size=3), request=st.sampled_from(REQUESTS),
       restriction=st.sampled_from([[], ["vegetarian"], ["low_sodium"], ["vegan"]]),
       condition=st.sampled_from(["none", "diabetes", "hypertension", "obesity"]))
def test_no_allergen_in_any_answer(assistant, allergies, request, restriction, condition):
    ans = assistant.recommend(request, allergies=allergies, restrictions=restriction,
                              profile=Profile(condition=condition), record=False)
    keys = normalize_allergies(allergies)
    text = dict(zip(assistant.recipes.ids, assistant.recipes.ingredient_text))
    for f in ans["foods"] + ans["substitutes"]["items"]:
        status = food_allergen_status(f["name"], f["category"])
        assert all(status[a] == "free" for a in keys), (f["name"], keys)
    for r in ans["recipes"]:
        assert all(r["allergens"][a] == "free" for a in keys), (r["title"], keys)
        assert not (line_allergens(text[r["recipe_id"]]) & keys), (r["title"], keys)


def test_unknown_allergy_is_an_error_not_ignored(assistant):
    with pytest.raises(ValueError, match="Unknown allergy"):
        assistant.recommend("suggest a lunch", allergies=["kryptonite"], record=False)


# --------------------------------------------------------------------------- memory


def test_preference_memory_p_is_chosen_over_offered(tmp_path):
    mem = MemoryStore(tmp_path / "m.sqlite")
    assert mem.preference("bob", ["sr:1"]) == {"sr:1": 0.5}
    for _ in range(4):
        mem.record_offers("bob", ["sr:1", "sr:2"])
    mem.record_choice("bob", "sr:1")
    p = mem.preference("bob", ["sr:1", "sr:2", "sr:3"])
    assert p == {"sr:1": 0.25, "sr:2": 0.0, "sr:3": 0.5}
    mem.add("bob", "allergy", ["Peanuts", "shellfish"])
    mem.add("bob", "dislike", ["Kale"])
    u = mem.user("bob")
    assert u.allergies == {"peanuts", "crustacean_shellfish", "molluscs"} and u.dislikes == {"kale"}   # shellfish: both
    with pytest.raises(ValueError):
        mem.add("bob", "allergy", ["moonrock"])
    mem.record_intake("bob", "breakfast", [{"food_id": "sr:1", "name": "x", "grams": 100, "nutrients": {"energy_kcal": 300}}])
    tot, meals = mem.intake_on("bob")
    assert tot["energy_kcal"] == 300 and meals == ["breakfast"]


def test_preferences_rerank_stage2(assistant, tmp_path):
    t = meal_target(Profile(), meal="lunch")
    base = rank_foods(_ctx(assistant), t, k=3)
    loser = base[0]["food_id"]
    cons = Constraints(preference={loser: 0.0})
    after = rank_foods(_ctx(assistant, cons), t, k=3)
    assert after[0]["food_id"] != loser or after[0]["score"] < base[0]["score"]


def _hammer(path: str, user: str, n_threads: int, n: int) -> None:
    mem = MemoryStore(path)

    def work():
        for _ in range(n):
            mem.record_offers(user, ["sr:x"])
            mem.record_choice(user, "sr:y")

    threads = [threading.Thread(target=work) for _ in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def test_concurrent_writers_lose_no_update(tmp_path):
    path = str(tmp_path / "c.sqlite")
    MemoryStore(path)
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_hammer, args=(path, "u", 6, 25)) for _ in range(2)]
    for p in procs:
        p.start()
    _hammer(path, "u", 4, 25)
    for p in procs:
        p.join(timeout=120)
        assert p.exitcode == 0
    mem = MemoryStore(path)
    assert mem.counts("u", "sr:x") == (2 * 6 * 25 + 4 * 25, 0)
    assert mem.counts("u", "sr:y")[1] == 2 * 6 * 25 + 4 * 25


def test_food_access_store_grounds_and_removes(assistant):
    item = assistant.observe("greek yogurt", location="fridge", source="robot")
    assert item["food_id"] == "sr:01256" and item["location"] == "fridge"
    assert "sr:01256" in assistant.memory.available_food_ids()
    assert assistant.memory.remove_item(item["item_id"]) and not assistant.memory.remove_item(item["item_id"])
    assert "sr:01256" not in assistant.memory.available_food_ids()


def test_missing_artifact_names_what_to_materialize(tmp_path, encoder):
    from runtime.assistant import Assistant

    home = write_runtime_home(tmp_path / "h", encoder, train_gat=False)
    import shutil

    shutil.rmtree(home / "artifacts" / "recipe_text_index")
    with pytest.raises(MissingInputError, match="recipe_text_index"):
        Assistant(layout=HomeLayout(home), encoder=encoder)


# --------------------------------------------------------------------------- interfaces


def test_http_api_and_its_error_paths(assistant):
    from fastapi.testclient import TestClient

    from runtime.server import MAX_BODY_BYTES, create_app

    c = TestClient(create_app(assistant))
    assert c.get("/health").json()["retrieval"] == "hybrid"
    r = c.post("/recommend", json={"request": "I had oatmeal for breakfast, suggest a lunch", "user": "carol",
                                   "allergies": ["peanut"]})
    assert r.status_code == 200 and r.json()["recipes"]
    assert c.post("/recommend", json={"request": ""}).status_code == 422
    bad = c.post("/recommend", json={"request": "suggest a lunch", "allergies": ["kryptonite"]})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][:2] == ["body", "allergies"]   # a closed list
    assert c.post("/recommend", json={"request": "x", "surprise": 1}).status_code == 422
    assert c.post("/recommend", content=b"{" + b" " * (MAX_BODY_BYTES + 10) + b"}",
                  headers={"content-type": "application/json"}).status_code == 413
    assert c.post("/ground", json={"text": "a banana"}).json()["items"][0]["food_id"] == "sr:09040"
    subs = c.post("/substitutes", json={"food": "sr:20037", "k": 3}).json()
    assert len(subs["substitutes"]) == 3
    assert c.post("/substitutes", json={"food": "sr:99999"}).status_code == 404
    assert c.get("/recipes/t/lentil-soup").json()["title"] == "Lentil Carrot Soup"
    assert c.get("/recipes/no/such").status_code == 404
    p = c.put("/users/carol/preferences", json={"allergies": ["gluten"], "dislikes": ["kale"]}).json()
    assert p["allergies"] == ["gluten"] and c.get("/users/carol/preferences").json()["dislikes"] == ["kale"]
    assert c.put("/users/carol/preferences", json={"allergies": ["moonrock"]}).status_code == 422
    ch = c.post("/users/carol/choices", json={"food_id": r.json()["foods"][0]["food_id"]}).json()
    assert ch["offered"] >= 1 and 0 < ch["p"] <= 1
    assert c.post("/users/carol/choices", json={"food_id": "sr:nope"}).status_code == 404
    added = c.post("/food-access", json={"items": [{"name": "bananas", "location": "counter"}]}).json()["items"][0]
    assert added["food_id"] == "sr:09040" and any(i["item_id"] == added["item_id"] for i in c.get("/food-access").json()["items"])
    assert c.delete(f"/food-access/{added['item_id']}").status_code == 200
    assert c.delete(f"/food-access/{added['item_id']}").status_code == 404
    assert "/recommend" in c.get("/openapi.json").json()["paths"]


def test_cli_recommend_json(runtime_home, monkeypatch, capsys):
    from runtime.cli import main

    monkeypatch.setenv("NUTRI_ATLAS_HOME", str(runtime_home))
    assert main(["recommend", "I had oatmeal and an apple for breakfast, suggest a lunch", "--user", "alice",
                 "--allergy", "peanut", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["user"] == "alice" and out["constraints"]["allergies"] == ["peanuts"] and out["recipes"]
    assert main(["recommend", "suggest a lunch", "--allergy", "kryptonite"]) == 2


def test_stale_artifacts_are_refused_with_what_to_rebuild(tmp_path, encoder):
    import duckdb

    from runtime.assistant import Assistant

    home = write_runtime_home(tmp_path / "s", encoder, train_gat=True)
    # GAT vectors for fewer foods than the food index holds: stale
    import json as _json

    from runtime.artifacts import EmbeddingIndex

    gat_dir = home / "artifacts" / "gat_food_embeddings"
    g = EmbeddingIndex.load(gat_dir)
    EmbeddingIndex.build(g.ids[1:], g.vectors[1:], **g.manifest).save(gat_dir)
    with pytest.raises(MissingInputError, match="gat_embeddings"):
        Assistant(layout=HomeLayout(home), encoder=encoder)
    # a knowledge base rebuilt after the text index: stale index
    with duckdb.connect(str(home / "kb.duckdb")) as con:
        con.execute("update build_info set value = 'rebuilt' where key = 'built_at'")
    with pytest.raises(MissingInputError, match="food_text_index"):
        Assistant(layout=HomeLayout(home), encoder=encoder)
    assert _json.loads((home / "artifacts" / "food_text_index" / "manifest.json").read_text())["kb_checksum"]


def test_query_cache_returns_the_same_vectors_as_fresh_encoding(encoder):
    from runtime.text_encoder import TextEncoder

    fresh = TextEncoder(query_cache=0).encode(["a cup of milk", "rice"], query=True)
    enc = TextEncoder(query_cache=2)
    first = enc.encode(["a cup of milk", "rice"], query=True)
    again = enc.encode(["rice", "a cup of milk", "rice"], query=True)
    assert np.allclose(first, fresh, atol=1e-5) and np.allclose(again[[1, 0]], fresh, atol=1e-5)
    assert enc.cache_stats["hits"] == 3 and enc.cache_stats["misses"] == 2
    enc.encode(["bread"], query=True)
    assert len(enc._cache) == 2                       # bounded


def test_anchor_foods_keep_the_strict_tier_and_shown_foods_lead_it(assistant):
    """The draw among near-tie foods must not push a meal out of the strict tier: recipes using a food the
    plain ranking would have shown (``anchor_rows``) qualify too, after the ones using a food shown."""
    foods = assistant.foods
    chicken, rice = foods.pos["sr:05064"], foods.pos["sr:20037"]
    t = meal_target(Profile(daily_energy_kcal=1300), meal="lunch")
    assert rank_recipes(_ctx(assistant), [chicken, rice], t, k=1)["tier"] == "strict"
    drawn = [r for r in range(len(foods.ids)) if rank_recipes(_ctx(assistant), [r], t, k=1)["tier"] != "strict"]
    assert drawn                                       # foods alone with no strict recipe exist in the fixture
    for r in drawn:
        assert rank_recipes(_ctx(assistant), [r], t, k=1, anchor_rows=[chicken, rice])["tier"] == "strict"
    both = rank_recipes(_ctx(assistant), [chicken, rice], t, k=3, anchor_rows=drawn)
    shown = [rec["overlap"] > 0 for rec in both["recipes"] if rec["tier"] == "strict"]
    assert shown == sorted(shown, reverse=True)       # recipes using a shown food before anchor-only ones
