"""Recipe benchmark (PFoodReQ's protocol on our corpus): metrics on hand-computed examples, generator invariants on
a synthetic recipe table (phrase and family surfaces), the question parser, and answering from text on the runtime
fixture home (one food a word, and food sets from the answerer's own retrieval)."""
from __future__ import annotations

import argparse
import itertools
import json

import numpy as np
import pytest
from scipy import sparse

from evaluation.recipe_bench import (Corpus, GeneratorConfig, apk, ark, choose_food_rule, eligible_tags, family_concepts,
                                     family_corpus, generate_questions, mapk, mark, normalize_answer, prf1,
                                     read_questions, readable, summary, write_questions)
from runtime.recipe_query import (LEVELS, NUTRIENT_KEY, FoodSetRule, Guideline, RecipeQueryError,
                                  parse_recipe_question)

# ------------------------------------------------------------------------------------------------ metrics


def test_apk_and_ark_hand_examples():
    # hits at ranks 1 and 3: (1/1 + 2/3) / 3
    assert apk(["a", "b", "c"], ["a", "x", "b"]) == pytest.approx((1 + 2 / 3) / 3)
    assert ark(["a", "b", "c"], ["a", "x", "b"]) == pytest.approx((1 + 2 / 3) / 3)
    # a repeated answer counts once: (1/1 + 2/3) / 2
    assert apk(["a", "b"], ["a", "a", "b"]) == pytest.approx((1 + 2 / 3) / 2)
    # 12 gold answers, the top 10 all right: AP divides by min(|g|, 10), AR by |g|
    gold = [f"r{i}" for i in range(12)]
    assert apk(gold, gold) == pytest.approx(1.0)
    assert ark(gold, gold) == pytest.approx(10 / 12)
    # k = 1: only the first answer counts
    assert apk(["a", "b"], ["b", "a"], k=1) == pytest.approx(1.0)
    assert ark(["a", "b"], ["b", "a"], k=1) == pytest.approx(0.5)
    # nothing right, no prediction, no gold
    assert apk(["a"], ["x", "y"]) == 0.0 and apk(["a"], []) == 0.0 and apk([], ["a"]) == 0.0
    assert mapk([["a"], ["a", "b"]], [["a"], ["b"]], k=10) == pytest.approx((1.0 + 0.5) / 2)
    assert mark([["a"], gold], [["a"], gold], k=10) == pytest.approx((1.0 + 10 / 12) / 2)


def test_f1_normalisation_and_empty_prediction():
    assert normalize_answer("The  Apple an Pie") == "apple pie"
    # "the pie" and "pie" are the same answer; P = 1/2, R = 1/2
    assert prf1(["The Pie", "b"], ["pie", "c"]) == pytest.approx((0.5, 0.5, 0.5))
    assert prf1(["a"], []) == (1.0, 0.0, 0.0)
    assert prf1(["a", "b"], ["a", "a"]) == pytest.approx((1.0, 0.5, 2 / 3))
    s = summary([["a"], ["a", "b"]], [["a"], []])
    assert s["f1"] == pytest.approx(0.5) and s["precision"] == pytest.approx(1.0) and s["recall"] == pytest.approx(0.5)
    assert s["map"] == pytest.approx(0.5) and s["map@1"] == pytest.approx(0.5) and s["n"] == 2


# ------------------------------------------------------------------------------------------------ generator

TAGS = ["alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "sigma"]


def synthetic_corpus(n_recipes: int = 240, n_foods: int = 40, seed: int = 0) -> Corpus:
    rng = np.random.default_rng(seed)
    ing = (rng.random((n_recipes, n_foods)) < 0.18).astype(np.int8)
    syll = ["ba", "ko", "mi", "tu", "ra", "ne", "lo", "si"]
    names = [f"{a}{b} root" for a, b in itertools.product(syll, syll)][:n_foods]
    energy = rng.uniform(60, 1600, n_recipes)
    nut = {"energy_kcal": energy, "protein_g": rng.uniform(0, 60, n_recipes), "carb_g": rng.uniform(0, 120, n_recipes),
           "fat_g": rng.uniform(0, 60, n_recipes), "sugars_g": rng.uniform(0, 50, n_recipes),
           "sat_fat_g": rng.uniform(0, 20, n_recipes)}
    tags = {t: rng.random(n_recipes) < 0.35 for t in TAGS}
    return Corpus([f"r{i:03d}" for i in range(n_recipes)], nut, tags, sparse.csc_matrix(ing),
                  [f"f:{j}" for j in range(n_foods)], names)


CFG = GeneratorConfig(min_tag_recipes=20, samples_per_tag=4, multi_samples_per_tag=2, min_pair_recipes=5)


@pytest.fixture(scope="module")
def generated():
    corpus = synthetic_corpus()
    return corpus, generate_questions(corpus, CFG)


def _satisfies(corpus: Corpus, q: dict, i: int) -> bool:
    """Every condition of question ``q`` for recipe row ``i``, checked with plain Python from its structured fields."""
    foods = {corpus.food_ids[j] for j in np.flatnonzero(corpus.ing.getrow(i).toarray().ravel())}
    in_tags = [bool(corpus.tags[t][i]) for t in q["tags"]]
    if not (any(in_tags) if q["multi_tag_type"] == "or" else all(in_tags)):
        return False
    wanted = {x["food_id"] for x in q["ingredients"]}
    if q["query_type"].startswith("not_"):
        if wanted & foods:
            return False
    elif not wanted <= foods:
        return False
    for lv in q["explicit_nutrition"]:
        v = corpus.nut[NUTRIENT_KEY[lv["nutrition"]]][i]
        if not lv["range"][0] <= v <= lv["range"][1]:
            return False
    if not {x["food_id"] for x in q["persona"]["ingredient_likes"]} <= foods:
        return False
    if {x["food_id"] for x in q["persona"]["ingredient_dislikes"]} & foods:
        return False
    g = q["guideline"]
    v = corpus.nut[NUTRIENT_KEY[g["nutrient"]]][i]
    if g["percent"]:
        v = 100 * {"fat": 9, "saturated fat": 9}.get(g["nutrient"], 4) * v / corpus.nut["energy_kcal"][i]
    return g["lower"] <= v <= g["upper"]


def test_gold_is_exactly_the_recipes_meeting_every_condition(generated):
    corpus, qs = generated
    assert len(qs) > 40
    assert {q["query_type"] for q in qs} >= {"contain", "not_contain"}
    assert {q["multi_tag_type"] for q in qs} == {"none", "and", "or"}
    for q in qs[:80]:
        expect = [corpus.recipe_ids[i] for i in range(len(corpus.recipe_ids)) if _satisfies(corpus, q, i)]
        assert q["answers"] == expect


def test_personalisation_strictly_shrinks_the_answer_set(generated):
    _, qs = generated
    assert all(0 < len(q["answers"]) < q["origin_count"] for q in qs)
    for q in qs:
        likes = {x["food_id"] for x in q["persona"]["ingredient_likes"]}
        dislikes = {x["food_id"] for x in q["persona"]["ingredient_dislikes"]}
        asked = {x["food_id"] for x in q["ingredients"]}
        assert 1 <= len(likes) <= 2 and 1 <= len(dislikes) <= 2 and 1 <= len(asked) <= 3
        assert not (likes & dislikes) and not (asked & (likes | dislikes))


def test_out_of_domain_tags_only_in_test_and_split_shares(generated):
    _, qs = generated
    ood = set(qs[0]["ood_tags"])
    assert len(ood) == round(0.1 * len(TAGS))
    for q in qs:
        held_out = bool(set(q["tags"]) & ood)
        assert (q["domainType"] == "out-of-domain") == held_out
        if held_out:
            assert q["split"] == "test"
    ind = [q for q in qs if q["domainType"] == "in-domain"]
    share = {s: sum(q["split"] == s for q in ind) / len(ind) for s in ("train", "valid", "test")}
    assert share["train"] == pytest.approx(0.6, abs=0.02) and share["valid"] == pytest.approx(0.2, abs=0.02)
    assert len({q["qId"] for q in qs}) == len(qs)


def test_generator_is_deterministic_under_the_seed(generated, tmp_path):
    corpus, qs = generated
    again = generate_questions(corpus, CFG)
    assert json.dumps(again, sort_keys=True) == json.dumps(qs, sort_keys=True)
    other = generate_questions(corpus, GeneratorConfig(**{**CFG.__dict__, "seed": 7}))
    assert json.dumps(other, sort_keys=True) != json.dumps(qs, sort_keys=True)
    path = tmp_path / "q.jsonl"
    write_questions(path, qs)
    assert read_questions(path) == json.loads(json.dumps(qs))


def test_tags_named_like_a_nutrient_level_are_left_out():
    corpus = synthetic_corpus()
    corpus.tags["low fat"] = corpus.tags["alpha"].copy()
    corpus.tags["low carb"] = corpus.tags["beta"].copy()
    names = eligible_tags(corpus, CFG)
    assert "low fat" not in names and "low carb" in names
    assert readable("olive oil") and not readable("dried") and not readable("salt and pepper")
    assert not readable("2 eggs") and not readable("milk, whole")


# ------------------------------------------------------------------------------------------------ family surface

# KB names of the synthetic foods: five families of several foods, one plural pair, a brand and a product kind
FAMILY_NAMES = (["Kofu, raw", "Kofu, cooked", "Kofus, dried"] + [f"Zanbe, form {i}" for i in range(6)]
                + [f"Rumela, cut {i}" for i in range(5)] + ["ACME, snack bar", "Spices, zanbe seed"]
                + [f"Tilvo, part {i}" for i in range(8)] + [f"Morsel, kind {i}" for i in range(6)]
                + [f"Pakoberry, sort {i}" for i in range(10)])


def family_synthetic() -> Corpus:
    corpus = synthetic_corpus(n_foods=len(FAMILY_NAMES), seed=3)
    corpus.names = list(FAMILY_NAMES)
    return corpus


def test_family_concepts_merge_plurals_and_skip_brands_and_product_kinds():
    concepts = dict((w, cols) for w, cols in family_concepts(family_synthetic()) if w is not None)
    assert set(concepts) == {"kofu", "zanbe", "rumela", "tilvo", "morsel", "pakoberry"}
    assert concepts["kofu"] == [0, 1, 2]                       # "Kofu" and "Kofus" are one family
    skipped = [cols for w, cols in family_concepts(family_synthetic()) if w is None]
    assert sorted(c for cols in skipped for c in cols) == [14, 15]   # ACME (a brand) and Spices (a product kind)


def _family_has(phrase: Corpus, food_ids: list[str], i: int) -> bool:
    """Whether recipe row ``i`` uses any of ``food_ids``, read from the phrase corpus (one column a food)."""
    cols = [phrase.food_ids.index(f) for f in food_ids]
    return bool(phrase.ing[i, cols].toarray().any())


def test_family_gold_is_any_food_of_the_family_recomputed_from_the_foods():
    phrase = family_synthetic()
    qs = generate_questions(family_corpus(phrase), CFG)
    assert len(qs) > 20 and {q["surface"] for q in qs} == {"family"}
    members = {w: [phrase.food_ids[j] for j in cols] for w, cols in family_concepts(phrase)}
    for q in qs[:60]:
        named = q["ingredients"] + q["persona"]["ingredient_likes"] + q["persona"]["ingredient_dislikes"]
        assert all(x["name"] == x["family"] and x["food_ids"] == members[x["name"]] for x in named)
        assert len({x["name"] for x in named}) == len(named)        # asked, liked and disliked families differ
        expect = []
        for i in range(len(phrase.recipe_ids)):
            tags = [bool(phrase.tags[t][i]) for t in q["tags"]]
            ok = any(tags) if q["multi_tag_type"] == "or" else all(tags)
            asked = [_family_has(phrase, x["food_ids"], i) for x in q["ingredients"]]
            ok &= not any(asked) if q["query_type"].startswith("not_") else all(asked)
            for lv in q["explicit_nutrition"]:
                ok &= lv["range"][0] <= phrase.nut[NUTRIENT_KEY[lv["nutrition"]]][i] <= lv["range"][1]
            ok &= all(_family_has(phrase, x["food_ids"], i) for x in q["persona"]["ingredient_likes"])
            ok &= not any(_family_has(phrase, x["food_ids"], i) for x in q["persona"]["ingredient_dislikes"])
            ok &= bool(Guideline(**q["guideline"]).ok({k: v[i:i + 1] for k, v in phrase.nut.items()})[0])
            if ok:
                expect.append(phrase.recipe_ids[i])
        assert q["answers"] == expect, q["qText"]
        assert 0 < len(q["answers"]) < q["origin_count"]


def test_phrase_surface_is_unchanged_and_labelled():
    corpus = synthetic_corpus()
    qs = generate_questions(corpus, CFG)
    assert {q["surface"] for q in qs} == {"phrase"}
    assert all("food_id" in x and "food_ids" not in x for q in qs for x in q["ingredients"])


# ------------------------------------------------------------------------------------------------ parser


def test_every_generated_question_parses_back_to_its_fields(generated):
    _, qs = generated
    vocab = TAGS + ["low carb"]
    for q in qs:
        p = parse_recipe_question(q["qText"], vocab)
        assert p.tags == q["tags"] and p.tag_op == q["multi_tag_type"], q["qText"]
        assert p.ingredients == [x["name"] for x in q["ingredients"]], q["qText"]
        assert p.negated == q["query_type"].startswith("not_"), q["qText"]
        lv = q["explicit_nutrition"]
        assert p.level == ((lv[0]["nutrition"], lv[0]["level"]) if lv else None), q["qText"]
        assert p.likes == [x["name"] for x in q["persona"]["ingredient_likes"]]
        assert p.dislikes == [x["name"] for x in q["persona"]["ingredient_dislikes"]]
        g = q["guideline"]
        assert (p.guideline.nutrient, p.guideline.lower, p.guideline.upper, p.guideline.percent) == \
            (g["nutrient"], g["lower"], g["upper"], g["percent"])


def test_parser_on_written_questions():
    vocab = ["italy", "low carb", "dinner", "peanut free", "south east asia"]
    p = parse_recipe_question("What are low protein italy recipes that don't consist of ingredients garlic, olive "
                              "oil, and have basil or pine nuts, and do not have butter, cream, and contain calories "
                              "from saturated fat with desired range 10.0 % to 35.0 %?", vocab)
    assert p.tags == ["italy"] and p.tag_op == "none" and p.negated and p.level == ("protein", "low")
    assert p.ingredients == ["garlic", "olive oil"] and p.likes == ["basil", "pine nuts"]
    assert p.dislikes == ["butter", "cream"]
    assert p.guideline == Guideline("saturated fat", 10.0, 35.0, percent=True, unit="%")
    p = parse_recipe_question("Which low carb or south east asia recipes use ingredient shrimp and are high fat, "
                              "and have lime, and contain calories with desired range 100.0 calories to 800.0 "
                              "calories?", vocab)
    assert p.tags == ["low carb", "south east asia"] and p.tag_op == "or" and not p.negated
    assert p.level == ("fat", "high") and p.ingredients == ["shrimp"] and p.likes == ["lime"]
    assert p.guideline == Guideline("calories", 100.0, 800.0, unit="calories")
    p = parse_recipe_question("What dinner and peanut free dishes can I make without tofu?", vocab)
    assert p.tags == ["dinner", "peanut free"] and p.tag_op == "and" and p.negated and p.ingredients == ["tofu"]
    assert p.guideline is None and p.likes == [] and LEVELS["protein"]["low"] == (0.0, 15.33)
    with pytest.raises(RecipeQueryError, match="no known tag"):
        parse_recipe_question("What are korea recipes that contain rice?", vocab)
    with pytest.raises(RecipeQueryError, match="unrecognised clause"):
        parse_recipe_question("What are italy recipes that contain rice, and taste nice?", vocab)
    with pytest.raises(RecipeQueryError, match="no 'recipes'"):
        parse_recipe_question("Tell me something about italy", vocab)


# ------------------------------------------------------------------------------------------------ answering


def test_answers_from_text_on_the_fixture_home(tmp_path, encoder):
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout
    from runtime.recipe_query import RecipeQA
    from tests.runtime_fixture import write_runtime_home

    home = write_runtime_home(tmp_path / "home", encoder, train_gat=False)
    assistant = Assistant(layout=HomeLayout(home), encoder=encoder)
    qa = RecipeQA.from_assistant(assistant, margin=None)
    ans = qa.answer("What are lunch recipes that contain carrots, and have spinach, and do not have peanut butter, "
                    "and contain calories with desired range 0.0 calories to 5000.0 calories?")
    assert ans["error"] is None and ans["parsed"]["tags"] == ["lunch"]
    assert ans["grounded"]["carrots"] == "sr:11124" and ans["grounded"]["spinach"] == "sr:11457"
    assert sorted(ans["recipes"]) == ["t/avocado-salad", "t/hummus-plate"]      # lunch, carrots and spinach
    ans = qa.answer("What are lunch recipes that do not contain carrots?")
    lunch = qa.tags["lunch"] & assistant.recipes.valid
    carrot = qa.ing[:, assistant.foods.pos["sr:11124"]].toarray().ravel() > 0
    expect = {assistant.recipes.ids[i] for i in np.flatnonzero(lunch & ~carrot)}
    assert set(ans["recipes"]) == expect and len(expect) >= 2
    assert ans["scores"] == sorted(ans["scores"], reverse=True)
    failed = qa.answer("What is the weather in Paris?")
    assert failed["recipes"] == [] and failed["error"]


def test_family_answers_come_from_the_answerers_own_retrieval(tmp_path, encoder):
    """The answerer reads the question text only: a family question file with the family fields removed is
    answered the same, and its food sets come from Stage 1's ranking under the rule."""
    import inspect

    import runtime.recipe_query as rq
    from runtime.assistant import Assistant
    from runtime.config import HomeLayout
    from runtime.recipe_query import RecipeQA
    from tests.runtime_fixture import write_runtime_home

    source = inspect.getsource(rq)
    assert "evaluation" not in source and "family_key" not in source and ".family" not in source
    home = write_runtime_home(tmp_path / "home", encoder, train_gat=False)
    assistant = Assistant(layout=HomeLayout(home), encoder=encoder)
    qa = RecipeQA.from_assistant(assistant, margin=None, food_rule=FoodSetRule("margin", 0.3, k=20))
    record = {"qId": "constraint-qas-test-0", "surface": "family", "split": "test", "query_type": "not_contain",
              "multi_tag_type": "none", "tags": ["lunch"],
              "qText": "What are lunch recipes that do not contain carrots, and have spinach?",
              "ingredients": [{"name": "carrots", "family": "carrots", "food_ids": ["sr:11124"]}],
              "persona": {"ingredient_likes": [{"name": "spinach", "family": "spinach", "food_ids": ["sr:11457"]}],
                          "ingredient_dislikes": []}, "answers": ["t/nothing"]}
    stripped = {k: v for k, v in record.items() if k not in ("ingredients", "persona")}
    write_questions(tmp_path / "q.jsonl", [stripped])
    q = read_questions(tmp_path / "q.jsonl")[0]
    ans = qa.answer(q["qText"])
    assert ans["error"] is None and ans == qa.answer(record["qText"])
    rows, scores = qa.ranked(["carrots"], 20)["carrots"]
    expect_rows = [int(j) for j in rows[: FoodSetRule("margin", 0.3).count(scores)] if qa.used[j]]
    assert ans["grounded"]["carrots"] == [assistant.foods.ids[j] for j in expect_rows]
    assert "sr:11124" in ans["grounded"]["carrots"]
    has = lambda ids: qa._has([assistant.foods.pos[f] for f in ids]) > 0     # noqa: E731
    ok = qa.tags["lunch"] & assistant.recipes.valid & ~has(ans["grounded"]["carrots"]) & has(ans["grounded"]["spinach"])
    assert set(ans["recipes"]) == {assistant.recipes.ids[i] for i in np.flatnonzero(ok)}
    # one food a word (the phrase surface) is the rule-free answerer
    qa.food_rule = None
    assert qa.answer(record["qText"])["grounded"]["carrots"] == "sr:11124"
    # the rule is chosen on train/valid records; a record without food_ids cannot be used
    picked = choose_food_rule(qa, [dict(record, split="train")], k=20)
    assert picked["rule"].kind in ("margin", "threshold") and 0.0 <= picked["recipe_set_f1"] <= 1.0
    tried = picked["curve"]["margin"] + picked["curve"]["threshold"]
    assert len(tried) > 40 and picked["recipe_set_f1"] == pytest.approx(max(f for _, f, _ in tried), abs=1e-4)
    with pytest.raises(ValueError, match="food_ids"):
        choose_food_rule(qa, [dict(record, ingredients=[{"name": "carrots", "food_id": "sr:11124"}])], k=20)


def test_cli_registers_bench_recipes():
    from evaluation.cli import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="cmd"))
    args = parser.parse_args(["bench", "recipes", "--alpha", "0", "--limit", "5", "--questions", "q.jsonl"])
    assert args.alpha == 0.0 and args.limit == 5 and args.questions == "q.jsonl" and args.seed == 1234
    assert args.surface == "family" and args.food_margin is None
    args = parser.parse_args(["bench", "recipes", "--surface", "phrase", "--food-margin", "0.05"])
    assert args.surface == "phrase" and args.food_margin == 0.05
