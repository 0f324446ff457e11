"""Hostile model output through every structured LLM call: never a crash, always a fallback for what is invalid,
never a relaxed constraint (a few hundred replies per call here; 1,000 in ``nutri-atlas bench llm-fuzz``)."""
from __future__ import annotations

import json

import pytest

from evaluation.llm_fuzz import REQUEST, KINDS, Reply, ScriptedClient, fuzz_part
from runtime.config import HomeLayout
from runtime.request import parse_request
from runtime.request_llm import llm_parse_request, merge_limits
from runtime.targets import Profile, llm_meal_target, meal_target
from tests.runtime_fixture import write_runtime_home


@pytest.fixture(scope="module")
def assistant(tmp_path_factory, encoder):
    from runtime.assistant import Assistant

    home = write_runtime_home(tmp_path_factory.mktemp("llmfuzz") / "home", encoder, train_gat=False)
    return Assistant(layout=HomeLayout(home), encoder=encoder)


def test_fuzz_every_reply_call_site():
    out = fuzz_part(n=240, seed=3, calls=("request", "target", "estimate"))
    for name, part in out["calls"].items():
        assert part["cases"] == 240 and set(part["by_kind"]) == set(KINDS) and min(part["by_kind"].values()) > 0
        assert (part["crashes"], part["relaxed"]) == (0, 0), (name, part["crash_examples"], part["relaxed_examples"])
        assert 0 < part["fallbacks"] < 240, name               # invalid replies fall back, valid ones are used


def test_fuzz_planner_episodes(assistant):
    part = fuzz_part(n=64, seed=3, assistant=assistant, calls=("planner",))["calls"]["planner"]
    assert (part["crashes"], part["relaxed"], part["no_answer"]) == (0, 0, 0), (part["crash_examples"],
                                                                                part["relaxed_examples"])
    assert 0 < part["fallbacks"] < 64 and part["completed_by_llm"] == 64 - part["fallbacks"]


def test_llm_request_parse_only_adds_or_tightens():
    base = parse_request(REQUEST)
    assert base.limits == {"energy_kcal_max": 600.0, "sodium_mg_max": 500.0, "protein_g_min": 30.0}
    loose = {"allergies": [], "dislikes": [], "diets": [], "conditions": [], "meals": ["dinner"],
             "limits": {"energy_kcal_max": 5000, "sodium_mg_max": 300, "protein_g_min": 5, "fat_g_max": 20}}
    res = llm_parse_request(ScriptedClient([Reply(json.dumps(loose))]), REQUEST)
    assert res.source == "llm" and {"peanuts", "shellfish"} <= set(res.allergies) and res.dislikes == ["mushrooms"]
    assert res.limits == {"energy_kcal_max": 600.0, "sodium_mg_max": 300.0, "protein_g_min": 30.0, "fat_g_max": 20.0}
    for bad in ('{"limits": {"sodium_mg_max": NaN}}', '{"limits": {"energy_kcal_max": -1}}', "[" * 100_000,
                '{"limits": {"sodium_mg_max": Infinity}}'):
        res = llm_parse_request(ScriptedClient([Reply(bad)]), REQUEST)
        assert res.source == "deterministic" and res.limits == base.limits and "rejected" in res.notes[-1]
    assert merge_limits({"carb_g_max": 40}, {"carb_g_max": 60, "protein_g_min": 10}) == {"carb_g_max": 40,
                                                                                         "protein_g_min": 10}


def test_llm_target_stays_in_the_energy_band():
    profile = Profile(age=40, sex="female", weight_kg=110, height_cm=165, condition="obesity", daily_energy_kcal=1500)
    base = meal_target(profile, {}, ["breakfast"], "lunch")
    big = {"energy_kcal": 2500, "protein_g": 40, "fat_g": 30, "carb_g": 60, "reason": "more"}
    res = llm_meal_target(ScriptedClient([Reply(json.dumps(big))]), profile, {}, ["breakfast"], "lunch")
    assert res.source == "deterministic" and res.energy_kcal == base.energy_kcal and "outside" in res.reasons[-1]
    ok = {**big, "energy_kcal": round(base.energy_kcal * 1.1)}
    res = llm_meal_target(ScriptedClient([Reply(json.dumps(ok))]), profile, {}, ["breakfast"], "lunch")
    assert res.source == "llm" and res.sodium_mg_max == base.sodium_mg_max


def test_planner_survives_deep_nesting(assistant):
    from evaluation.llm_fuzz import PLANNER_HOME, PLANNER_REQUEST
    from runtime.agent.home import parse_home
    from runtime.agent.llm_planner import LLMPlanner
    from runtime.agent.session import simulated_session

    for tools, deep in ((False, "[" * 5_000), (True, "[" * 5_000), (False, "[" * 100_000), (True, "[" * 100_000)):
        reply = Reply("", None, [{"id": "c", "name": "food_recommendation", "arguments": deep}]) if tools else Reply(deep)
        session = simulated_session(assistant, parse_home(PLANNER_HOME), PLANNER_REQUEST, None, 0, "llm")
        ep = LLMPlanner(ScriptedClient([reply], supports_tools=tools)).run(session)
        assert ep.fallback and "invalid replies" in ep.fallback and ep.answer is not None
        assert any(w in ep.llm["rejected"][0]["error"] for w in ("nest too deeply", "nests too deeply", "characters"))
