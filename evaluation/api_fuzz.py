"""Schemathesis over the HTTP API: every operation of ``nutri-atlas serve``'s OpenAPI schema, every phase
(examples, coverage, fuzzing, stateful over the schema's links), every default check.

The app is the product's (:func:`runtime.server.create_app`) over an :class:`runtime.assistant.Assistant`, called
in-process through ASGI; its preference memory is a temporary store, so hostile writes never reach a user's.
Two runs: the loopback server (no token) and the token server (requests carry the bearer token, and the
authentication checks send requests without it). The figures:

* ``server_errors_5xx``: responses with status ≥ 500 plus exceptions the app let escape (a 500 in production);
* ``schema_violations``: responses the schema does not describe (status code, content type, headers, body,
  ``Allow`` of a 405);
* ``input_mismatches``: the server refusing a schema-valid request or accepting a schema-invalid one;
* ``auth_failures``: a token route answering without the token;
* ``failures``: each distinct (operation, check, status) with one request that shows it.

``tests/test_api_security.py`` runs a short version; ``nutri-atlas bench api-fuzz`` the long one.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

SCHEMA_CHECKS = {"status_code_conformance", "content_type_conformance", "response_headers_conformance",
                 "response_schema_conformance", "allow_header_conformance"}
INPUT_CHECKS = {"positive_data_acceptance", "negative_data_rejection", "missing_required_header",
                "unsupported_method"}
AUTH_CHECKS = {"ignored_auth"}
PHASES = ("examples", "coverage", "fuzzing", "stateful")
TOKEN = "fuzz-token-0123456789abcdef"


def fixture_assistant(folder: Path):
    """An assistant over the tests' small fixture home (tests/runtime_fixture.py: 26 foods, 14 recipes), written
    into ``folder``; its memory is a store in the same folder."""
    import sys

    from runtime.assistant import Assistant
    from runtime.config import REPO_ROOT, HomeLayout, MissingInputError
    from runtime.text_encoder import get_encoder

    if not (REPO_ROOT / "tests" / "runtime_fixture.py").is_file():
        raise MissingInputError(f"The fixture home needs the repository checkout ({REPO_ROOT / 'tests'}); "
                                "pass --home with a built project home instead.")
    if str(REPO_ROOT) not in sys.path:
        sys.path.insert(0, str(REPO_ROOT))            # the command line runs outside the checkout's root
    from tests.runtime_fixture import write_runtime_home

    encoder = get_encoder()
    home = write_runtime_home(Path(folder) / "home", encoder, train_gat=False)
    return Assistant(layout=HomeLayout(home), encoder=encoder)


def _request_text(case) -> str:
    body = getattr(case, "body", None)
    body = "" if body is None or type(body).__name__ == "NotSet" else repr(body)
    return f"{case.method} {case.formatted_path} {body[:300]}".strip()


def fuzz_app(app, max_examples: int = 20, seed: int = 0, headers: dict | None = None,
             phases: tuple[str, ...] = PHASES, progress: bool = False) -> dict:
    """Run schemathesis against ``app`` (in-process ASGI); counts and the distinct failures."""
    import schemathesis
    from schemathesis.config import HealthCheck
    from schemathesis.engine import events, from_schema

    cfg = schemathesis.Config()
    cfg.update(seed=seed, max_failures=None, suppress_health_check=[HealthCheck.all])
    schema = schemathesis.openapi.from_asgi("/openapi.json", app, config=cfg)
    schema.config.generation.update(max_examples=max_examples, database="none")
    schema.config.phases.update(phases=list(phases))
    if headers:
        schema.config.update(headers=headers)
    counts = {"operations": float(len(list(schema.get_all_operations()))), "test_cases": 0.0, "requests": 0.0,
              "server_errors_5xx": 0.0, "schema_violations": 0.0, "input_mismatches": 0.0, "auth_failures": 0.0,
              "other_failures": 0.0, "engine_errors": 0.0}
    by_check: dict[str, int] = {}
    failures: dict[tuple, dict] = {}
    phase_cases: dict[str, int] = {}
    t0 = time.perf_counter()
    for ev in from_schema(schema).execute():
        if isinstance(ev, events.ScenarioFinished):
            rec = ev.recorder
            counts["test_cases"] += len(rec.cases)
            counts["requests"] += len(rec.interactions)
            phase_cases[str(ev.phase.value)] = phase_cases.get(str(ev.phase.value), 0) + len(rec.cases)
            for inter in rec.interactions.values():
                if inter.response is not None and inter.response.status_code >= 500:
                    counts["server_errors_5xx"] += 1
            for case_id, checks in rec.checks.items():
                for check in checks:
                    if check.status.name == "SUCCESS":
                        continue
                    by_check[check.name] = by_check.get(check.name, 0) + 1
                    kind = ("schema_violations" if check.name in SCHEMA_CHECKS else "input_mismatches"
                            if check.name in INPUT_CHECKS else "auth_failures" if check.name in AUTH_CHECKS
                            else "other_failures" if check.name != "not_a_server_error" else None)
                    if kind:
                        counts[kind] += 1
                    inter = rec.interactions.get(case_id)
                    status = inter.response.status_code if inter and inter.response else None
                    case = rec.cases[case_id].value if case_id in rec.cases else None
                    label = f"{case.method} {case.path}" if case is not None else rec.label
                    key = (label, check.name, status)
                    if key not in failures:
                        info = check.failure_info
                        failures[key] = {"operation": label, "check": check.name, "status": status,
                                         "phase": str(ev.phase.value),
                                         "message": str(getattr(info, "failure", "") or "")[:400],
                                         "request": _request_text(case) if case is not None else "",
                                         "response": (inter.response.content[:300].decode("utf-8", "replace")
                                                      if inter and inter.response else "")}
                    failures[key]["count"] = failures[key].get("count", 0) + 1
            if progress:
                print(f"  {ev.phase.value:<9} {rec.label:<34} {len(rec.cases):>5} cases  {ev.status.value}",
                      flush=True)
        elif isinstance(ev, (events.NonFatalError, events.FatalError)):
            counts["engine_errors"] += 1
            counts["server_errors_5xx"] += 1                  # an exception out of the app is a 500 in production
            key = (getattr(ev, "label", "engine"), "unhandled_exception", 500)
            failures.setdefault(key, {"operation": key[0], "check": "unhandled_exception", "status": 500,
                                      "phase": str(getattr(ev, "phase", "") or ""), "count": 0,
                                      "message": f"{type(ev.value).__name__}: {ev.value}"[:400] if hasattr(
                                          ev, "value") else str(ev)[:400], "request": "", "response": ""})
            failures[key]["count"] += 1
    counts["elapsed_s"] = round(time.perf_counter() - t0, 2)
    return {**counts, "by_check": dict(sorted(by_check.items())), "cases_by_phase": phase_cases,
            "failures": sorted(failures.values(), key=lambda f: (f["operation"], f["check"]))}


def schemathesis_part(assistant=None, max_examples: int = 200, seed: int = 0, progress: bool = True) -> dict:
    """The API fuzz figures: the loopback server and the token server, each over every operation and phase.

    ``assistant`` defaults to the tests' fixture home in a temporary folder; either way the preference memory
    is a fresh temporary store. Returns the summed counts, each run's counts, and every distinct failure."""
    from runtime.memory import MEMORY_DB, MemoryStore
    from runtime.server import create_app

    with tempfile.TemporaryDirectory(prefix="nutri-atlas-api-fuzz-") as tmp:
        home = "the tests' fixture home (tests/runtime_fixture.py)" if assistant is None else None
        if assistant is None:
            assistant = fixture_assistant(Path(tmp))
        home = home or str(assistant.layout.root)
        saved = assistant.memory
        runs = {}
        try:
            for name, token in (("loopback", None), ("token", TOKEN)):
                assistant.memory = MemoryStore(Path(tmp) / f"{name}-{MEMORY_DB}")
                if progress:
                    print(f"schemathesis: {name} server, {max_examples} examples per operation and phase", flush=True)
                runs[name] = fuzz_app(create_app(assistant, token=token), max_examples=max_examples, seed=seed,
                                      headers={"Authorization": f"Bearer {token}"} if token else None,
                                      progress=progress)
        finally:
            assistant.memory = saved
    keys = [k for k, v in runs["loopback"].items() if isinstance(v, float)]
    total = {k: float(sum(r[k] for r in runs.values())) for k in keys}
    total["operations"] = runs["loopback"]["operations"]
    return {**total, "runs": {n: {k: v for k, v in r.items() if k != "failures"} for n, r in runs.items()},
            "failures": [f | {"run": n} for n, r in runs.items() for f in r["failures"]],
            "config": {"max_examples": max_examples, "seed": seed, "phases": list(PHASES),
                       "home": home, "foods": len(assistant.foods.ids),
                       "recipes": len(assistant.recipes.ids), "schemathesis": _version()}}


def _version() -> str:
    import schemathesis

    return schemathesis.__version__
