"""The safety report: every part present, absent modules recorded as not run, the bench command registered."""
from __future__ import annotations

import argparse

from evaluation.safety import headline, optional_part, safety_report

PARTS = {"labels", "validator", "patients", "property_test", "schemathesis", "fuzz", "durability"}


def test_absent_module_is_not_run_never_faked():
    part = optional_part("evaluation.no_such_part", "figures")
    assert part == {"status": "not run", "why": "evaluation.no_such_part is not in this checkout"}
    assert optional_part("evaluation.durability", "no_such_function")["status"] == "not run"


def test_failing_part_is_recorded_as_failed():
    part = optional_part("evaluation.durability", "concurrent_writers", path=None)
    assert part["status"] == "failed" and "TypeError" in part["why"]


def test_report_has_every_part(tmp_path, encoder):
    from evaluation.durability import fixture_home

    home = fixture_home(tmp_path / "home", encoder)
    report = safety_report(home, requests=3, patients="report", skip=("schemathesis", "fuzz", "durability"),
                           progress=False)
    assert PARTS <= set(report)
    assert report["labels"]["recipes"] == 14
    assert report["patients"]["status"] == "not run"            # no patients.json in the fixture home
    assert report["property_test"]["requests"] == 3
    assert all(report[p]["status"] == "not run" for p in ("schemathesis", "fuzz", "durability"))
    assert set(headline(report)) == PARTS


def test_bench_safety_is_registered():
    from evaluation.cli import register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="cmd"))
    args = ap.parse_args(["bench", "safety", "--requests", "10", "--skip", "fuzz"])
    assert args.requests == 10 and args.skip == "fuzz" and args.func.__name__ == "_bench_safety"
