"""Recipe benchmark (PFoodReQ's protocol on our corpus): metrics on hand-computed examples, generator invariants on
a synthetic recipe table, the question parser, and answering from text on the runtime fixture home."""
from __future__ import annotations

import argparse
import itertools
import json

import numpy as np
import pytest
from scipy import sparse

from evaluation.recipe_bench import (Corpus, GeneratorConfig, apk, ark, eligible_tags, generate_questions, mapk, mark,
                                     normalize_answer, prf1, read_questions, readable, summary, write_questions)
from runtime.recipe_query import LEVELS, NUTRIENT_KEY, Guideline, RecipeQueryError, parse_recipe_question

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


def test_cli_registers_bench_recipes():
    from evaluation.cli import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="cmd"))
    args = parser.parse_args(["bench", "recipes", "--alpha", "0", "--limit", "5", "--questions", "q.jsonl"])
    assert args.alpha == 0.0 and args.limit == 5 and args.questions == "q.jsonl" and args.seed == 1234
