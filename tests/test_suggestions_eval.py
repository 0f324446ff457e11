"""The blind pairwise judgement harness: blinding, un-blinding and the shares it reports."""
from __future__ import annotations

import pytest

from evaluation.suggestions import pairs, score


def _answers(foods):
    return [{"id": f"q{i}", "text": f"request {i}", "meals": [{"meal": "lunch", "foods": f, "recipes": ["R"]}]}
            for i, f in enumerate(foods)]


def test_pairs_hide_the_version_and_score_unblinds_it():
    first, second = _answers([["a", "b"], ["c"]]), _answers([["x", "y"], ["z"]])
    items, key = pairs(first, second, seed=3)
    judged = []
    for it in items:        # a judge who likes every food of the second version and none of the first
        marks = {s: [int(f in {"x", "y", "z"}) for f in it[s][0]["foods"]] for s in "AB"}
        better = "A" if marks["A"] and all(marks["A"]) else "B"
        judged.append({"id": it["id"], "A": {"foods": marks["A"], "recipes": [1]},
                       "B": {"foods": marks["B"], "recipes": [0]}, "prefer": better})
    r = score(judged, key, first, second)
    assert r["versions"]["second"]["foods_sensible_share"] == 1.0
    assert r["versions"]["first"]["foods_sensible_share"] == 0.0
    assert r["preferred"] == {"first": 0, "second": 2, "tie": 0}
    assert r["foods_by_meal"]["second/lunch"] == {"sensible": 3, "judged": 3}


def test_a_judgement_that_misses_a_food_is_refused():
    first, second = _answers([["a", "b"]]), _answers([["x"]])
    items, key = pairs(first, second, seed=0)
    bad = [{"id": "q0", "A": {"foods": [1], "recipes": [1]}, "B": {"foods": [1], "recipes": [1]}, "prefer": "tie"}]
    with pytest.raises(ValueError):
        score(bad, key, first, second)
