"""The HTTP API under hostile input: the bind rule, the bearer token on write routes, users kept apart, and a short
schemathesis run over the whole OpenAPI schema (the long one is ``nutri-atlas bench api-fuzz``)."""
from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from runtime.config import HomeLayout
from runtime.server import API_TOKEN_ENV, check_bind, create_app, is_loopback
from tests.runtime_fixture import write_runtime_home

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
LUNCH = "I had oatmeal for breakfast, suggest a lunch"


@pytest.fixture(scope="module")
def assistant(tmp_path_factory, encoder):
    from runtime.assistant import Assistant

    home = write_runtime_home(tmp_path_factory.mktemp("api") / "home", encoder, train_gat=False)
    return Assistant(layout=HomeLayout(home), encoder=encoder)


# every route that writes, with a body that succeeds (the item to delete is made by the test)
WRITES = [("put", "/users/ann/preferences", {"allergies": ["peanut"]}),
          ("post", "/users/ann/choices", {"food_id": "sr:09040"}),
          ("post", "/food-access", {"items": [{"name": "bananas"}]}),
          ("post", "/recommend", {"request": LUNCH, "user": "ann"}),
          ("post", "/agent", {"request": "suggest a lunch", "home_inline": {
              "name": "h", "start": "kitchen", "landmarks": [{"name": "kitchen", "x": 0, "y": 0}]}})]


def test_bind_rule():
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        assert is_loopback(host)
        check_bind(host, None)
    for host in ("0.0.0.0", "::", "192.168.1.20", "example.org"):
        assert not is_loopback(host)
        with pytest.raises(ValueError, match=API_TOKEN_ENV):
            check_bind(host, None)
        check_bind(host, TOKEN)
    with pytest.raises(ValueError, match="at least 16"):
        check_bind("127.0.0.1", "short")


def test_serve_refuses_a_network_bind_without_token(assistant, monkeypatch, capsys):
    import uvicorn

    from runtime import cli

    started = []
    monkeypatch.setattr(uvicorn, "run", lambda app, host, port, log_level: started.append((app, host)))
    monkeypatch.setattr(cli, "_assistant", lambda args: assistant)
    monkeypatch.delenv(API_TOKEN_ENV, raising=False)
    assert cli.main(["serve", "--host", "0.0.0.0"]) == 2 and not started
    assert API_TOKEN_ENV in capsys.readouterr().err
    assert cli.main(["serve"]) == 0 and started[-1][1] == "127.0.0.1"          # loopback: no token needed
    monkeypatch.setenv(API_TOKEN_ENV, TOKEN)
    assert cli.main(["serve", "--host", "0.0.0.0"]) == 0 and started[-1][1] == "0.0.0.0"
    c = TestClient(started[-1][0])
    assert c.put("/users/x/preferences", json={}).status_code == 401          # the token reached the app
    assert c.put("/users/x/preferences", json={}, headers=AUTH).status_code == 200
    home = {"request": "x", "home": "/tmp/any.yaml"}                           # with a token: no home files
    assert c.post("/agent", json=home, headers=AUTH).status_code == 422


def test_token_guards_every_write_and_user_read(assistant):
    c = TestClient(create_app(assistant, token=TOKEN))
    item = c.post("/food-access", json={"items": [{"name": "apples"}]}, headers=AUTH).json()["items"][0]["item_id"]
    writes = [*WRITES, ("delete", f"/food-access/{item}", None)]
    for method, path, body in writes:
        kw = {"json": body} if body is not None else {}
        for headers in ({}, {"Authorization": "Bearer wrong-token-0123456789"}, {"Authorization": TOKEN},
                        {"Authorization": f"Basic {TOKEN}"}):
            r = c.request(method, path, headers=headers, **kw)
            assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer", (method, path, headers)
        r = c.request(method, path, headers=AUTH, **kw)
        assert r.status_code == 200, (method, path, r.text)
    assert c.get("/users/ann/preferences").status_code == 401                 # stored allergies are private
    assert c.get("/users/ann/preferences", headers=AUTH).json()["allergies"] == ["peanuts"]
    assert c.post("/substitutes", json={"food": "sr:20037", "user": "ann"}).status_code == 401
    # reads that touch no user's data stay open
    assert c.get("/health").status_code == 200 and c.post("/ground", json={"text": "a banana"}).status_code == 200
    assert c.post("/recommend", json={"request": LUNCH}).status_code == 200
    assert c.post("/substitutes", json={"food": "sr:20037"}).status_code == 200
    assert c.get("/recipes/t/lentil-soup").status_code == 200 and c.get("/food-access").status_code == 200
    schema = c.get("/openapi.json").json()
    assert schema["paths"]["/users/{user}/preferences"]["put"]["security"] == [{"HTTPBearer": []}]
    assert schema["paths"]["/recommend"]["post"]["security"] == [{}, {"HTTPBearer": []}]


def test_agent_reads_home_files_only_where_the_server_allows(assistant, tmp_path, monkeypatch):
    import yaml

    allowed, other = tmp_path / "homes", tmp_path / "elsewhere"
    for d in (allowed, other):
        d.mkdir()
        (d / "h.yaml").write_text(yaml.safe_dump(WRITES[-1][2]["home_inline"]))
    c = TestClient(create_app(assistant, token=TOKEN, home_dirs=[allowed]))
    ask = {"request": "suggest a lunch"}
    assert c.post("/agent", json={**ask, "home": str(allowed / "h.yaml")}, headers=AUTH).status_code == 200
    for path in (other / "h.yaml", allowed / ".." / "elsewhere" / "h.yaml", "/etc/x.yaml", "a\x00.yaml"):
        r = c.post("/agent", json={**ask, "home": str(path)}, headers=AUTH)
        assert r.status_code == 422, (path, r.text)
    assert c.post("/agent", json={**ask, "home": str(allowed / "none.yaml")}, headers=AUTH).status_code == 404
    none = TestClient(create_app(assistant, token=TOKEN, home_dirs=[]))
    assert none.post("/agent", json={**ask, "home": str(allowed / "h.yaml")}, headers=AUTH).status_code == 422


def test_loopback_server_needs_no_token(assistant):
    c = TestClient(create_app(assistant))
    for method, path, body in WRITES:
        assert c.request(method, path, json=body).status_code == 200, path
    assert "securitySchemes" not in c.get("/openapi.json").json().get("components", {})


def test_a_request_reads_and_writes_only_the_user_it_names(assistant):
    c = TestClient(create_app(assistant))
    c.put("/users/alice/preferences", json={"allergies": ["peanut"], "dislikes": ["kale"],
                                            "profile": {"condition": "diabetes"}})
    bob = c.get("/users/bob/preferences").json()
    assert (bob["allergies"], bob["dislikes"], bob["profile"]) == ([], [], {})
    a = c.post("/recommend", json={"request": "I had an apple for breakfast, suggest a lunch", "user": "alice"}).json()
    b = c.post("/recommend", json={"request": "suggest a lunch", "user": "bob"}).json()
    assert a["constraints"]["allergies"] == ["peanuts"] and b["constraints"]["allergies"] == []
    assert "t/peanut-noodles" not in {r["recipe_id"] for r in a["recipes"]}
    assert assistant.memory.intake_on("alice")[0] and not assistant.memory.intake_on("bob")[0]
    before = assistant.memory.counts("bob", "sr:09040")
    c.post("/users/alice/choices", json={"food_id": "sr:09040"})
    assert assistant.memory.counts("bob", "sr:09040") == before
    # a user id is a plain key: no separators, spaces or empty names
    for bad in ("alice%2Fbob", "a%20b", "%00"):
        assert c.get(f"/users/{bad}/preferences").status_code in (404, 422), bad
    assert c.post("/recommend", json={"request": "x", "user": "../alice"}).status_code == 422


def test_schemathesis_short_run(assistant):
    from evaluation.api_fuzz import fuzz_app

    for token in (None, TOKEN):
        out = fuzz_app(create_app(assistant, token=token), max_examples=5, seed=1,
                       headers=AUTH if token else None)
        assert out["operations"] == 12 and out["test_cases"] > 300, out
        assert (out["server_errors_5xx"], out["schema_violations"], out["auth_failures"],
                out["other_failures"]) == (0, 0, 0, 0), out["failures"]
        # the one refusal the schema cannot express: an inline home naming a landmark it does not have
        assert all(f["operation"] == "POST /agent" and "unknown landmark" in f["response"]
                   for f in out["failures"]), out["failures"]
        assert out["cases_by_phase"].get("stateful", 0) > 0
