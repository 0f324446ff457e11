"""The LLM client on the tiny bundled model (grammar-constrained JSON), the OpenAI-compatible client against a
loopback stub, and malformed answers counted as −1."""
from __future__ import annotations

import http.server
import json
import threading

import pytest

from evaluation.nutribench import run_benchmark
from runtime.config import HomeLayout
from runtime.estimators import ANSWER_SCHEMA, DeterministicEstimator, LLMEstimator, parse_answer
from runtime.stages.ground import Grounder
from runtime.llm import LLMCall, OpenAICompatClient, make_client

MEALS = ["For breakfast, I had 120 g of bananas and a cup of whole milk.",
         "I ate a medium banana.", "For lunch, 200 grams of pizza, cheese, from restaurant."]


@pytest.fixture(scope="module")
def grounder(mini_home, encoder):
    return Grounder.load(HomeLayout(mini_home), encoder=encoder)


@pytest.fixture(scope="module")
def tiny():
    return make_client("tiny")      # llama-cpp-python is installed with the `llm` extra (make install)


def _frame(meals):
    import pandas as pd
    return pd.DataFrame({"meal_description": meals, "carb": [30.0] * len(meals), "protein": [5.0] * len(meals),
                         "fat": [5.0] * len(meals), "energy": [200.0] * len(meals), "country": ["USA"] * len(meals),
                         "serving_type": ["metric"] * len(meals)})


def test_tiny_model_answers_valid_json_every_time(grounder, tiny):
    est = LLMEstimator(grounder, tiny, max_tokens=96)
    out = est(MEALS)
    assert all(o is not None for o in out), [c["text"] for c in est.calls]
    for c in est.calls:
        assert c["valid"] and c["prompt_tokens"] > 50 and c["completion_tokens"] > 0
        assert c["ttft_s"] is not None and c["total_s"] >= c["ttft_s"]
    stats = est.call_stats()
    assert stats["llm_valid_share"] == 1.0 and stats["llm_tokens_per_s"] > 0


class Garbage:
    name = "garbage"

    def __init__(self, replies):
        self.replies = iter(replies)

    def chat(self, messages, schema=None, max_tokens=256, timeout_s=60.0):
        text, err = next(self.replies)
        return LLMCall(text, 10, 5, 0.01, 0.02, "stop" if err is None else "length", err)


def test_malformed_answers_count_as_minus_one(grounder):
    client = Garbage([("not json at all", None), ('{"carb_g": 10, "protein_g": 1, "fat_g": 1}', None),
                      ('{"carb_g": 12, "protein_g": 1, "fat_g": 1, "energy_kcal": 80}', "truncated (max_tokens reached)")])
    pred, m = run_benchmark(_frame(MEALS), LLMEstimator(grounder, client), batch_size=3, progress=False)
    assert pred.pred_carb.tolist() == [-1.0, -1.0, -1.0]
    assert m["all/carb_answer_rate"] == 0.0


def test_parse_answer_rejects_negative_and_extra_keys():
    assert parse_answer('{"carb_g": -3, "protein_g": 1, "fat_g": 1, "energy_kcal": 5}') is None
    assert parse_answer('{"carb_g": 3, "protein_g": 1, "fat_g": 1, "energy_kcal": 5, "x": 1}') is None
    assert parse_answer('{"carb_g": 3, "protein_g": 1, "fat_g": 1, "energy_kcal": 5}')["carb_g"] == 3.0


def test_deterministic_estimator_on_mini_kb(grounder):
    out = DeterministicEstimator(grounder)(["I had 200 g of bananas, raw"])
    assert out[0]["carb_g"] == pytest.approx(2 * 22.84, rel=0.01) or out[0]["carb_g"] == pytest.approx(2 * 22.71, rel=0.01)


class StubHandler(http.server.BaseHTTPRequestHandler):
    requests: list = []

    def log_message(self, *a):
        pass

    def do_POST(self):
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        StubHandler.requests.append(body)
        if body.get("model") == "broken":
            self.send_response(500)
            self.end_headers()
            self.wfile.write(b"boom")
            return
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.end_headers()
        for piece in ['{"carb_g": 10,', ' "protein_g": 2, "fat_g": 1,', ' "energy_kcal": 60}']:
            chunk = {"choices": [{"delta": {"content": piece}, "finish_reason": None}]}
            self.wfile.write(f"data: {json.dumps(chunk)}\n\n".encode())
        self.wfile.write(f"data: {json.dumps({'choices': [{'delta': {}, 'finish_reason': 'stop'}], 'usage': {'prompt_tokens': 42, 'completion_tokens': 3}})}\n\n".encode())
        self.wfile.write(b"data: [DONE]\n\n")


@pytest.fixture()
def stub_server():
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), StubHandler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/v1"
    httpd.shutdown()


def test_openai_compatible_client(stub_server):
    client = make_client(stub_server + "#qwen")
    assert isinstance(client, OpenAICompatClient)
    call = client.chat([{"role": "user", "content": "hi"}], schema=ANSWER_SCHEMA, max_tokens=50)
    assert call.ok and parse_answer(call.text) == {"carb_g": 10, "protein_g": 2, "fat_g": 1, "energy_kcal": 60}
    assert (call.prompt_tokens, call.completion_tokens) == (42, 3)
    sent = StubHandler.requests[-1]
    assert sent["model"] == "qwen" and sent["response_format"]["json_schema"]["schema"] == ANSWER_SCHEMA
    bad = OpenAICompatClient(stub_server, model="broken").chat([{"role": "user", "content": "hi"}])
    assert not bad.ok and "HTTP 500" in bad.error
