"""Where the NutriBench LLM estimator's time goes, against llama.cpp's own speed for the same file, in one run.

One process, one GGUF loaded once, the same seeded meals and the prompts the estimator builds for them
(``runtime.estimators.meal_prompt`` over Stage 1's hybrid grounding), measured with llama.cpp's own counters
(``llama_perf_context``: prompt-evaluation and decode time and tokens) beside wall-clock time:

* ``raw``: llama.cpp itself, llama-bench style: a prompt of the estimator's mean length evaluated in one batch
  (prompt tokens/s) and single-token decodes without any sampler (generation tokens/s);
* ``library``: the estimator's path before this profile, llama-cpp-python's ``create_chat_completion`` under the
  JSON-schema grammar (``LlamaCppClient(decode="library")``);
* ``library_no_grammar`` and ``library_minimal_prompt``: the same without the grammar, and with the meal alone
  (no references) under the grammar: what the grammar and the prompt's length cost;
* ``fast``: the client's own decode loop (``decode="fast"``), grammar checked on the greedy token first;
* ``fast_1_thread``: the same with one thread instead of every core.

The paths run interleaved meal by meal (each call from an empty KV cache, so each evaluates its whole prompt), and
llama.cpp's own speed is measured before and after them (the report keeps both and their mean).

Each path's per-call time is split into prompt evaluation, decode, and the rest (sampling, grammar, template,
tokenizing, Python), and the report gives ratios against ``raw`` and ``library``.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np


def _perf(llm) -> tuple[float, float, int, int]:
    """Prompt-evaluation and decode seconds and tokens since the last reset (after the queued work finishes:
    llama.cpp books a decode's time when it synchronizes)."""
    import llama_cpp

    llama_cpp.llama_synchronize(llm.ctx)
    p = llama_cpp.llama_perf_context(llm.ctx)
    return p.t_p_eval_ms / 1000.0, p.t_eval_ms / 1000.0, int(p.n_p_eval), int(p.n_eval)


def raw_speed(llm, n_prompt: int, n_gen: int = 64, reps: int = 3) -> dict[str, float]:
    """llama.cpp's own prompt and generation speed for ``llm``'s file, llama-bench style: pp ``n_prompt`` (one
    batch of random tokens) then tg ``n_gen`` single-token decodes after it (at the estimator's depth), greedy on
    the raw logits, no sampler, no grammar; the mean of ``reps`` repetitions after one warm-up."""
    import llama_cpp

    rng = np.random.default_rng(0)
    vocab = llm.n_vocab()
    pp, tg = [], []
    for rep in range(reps + 1):
        tokens = [int(t) for t in rng.integers(100, vocab - 1, size=n_prompt)]
        llm.reset()
        llama_cpp.llama_perf_context_reset(llm.ctx)
        llm.eval(tokens)
        p_s, _, n_p, _ = _perf(llm)
        llama_cpp.llama_perf_context_reset(llm.ctx)      # generation after the prompt (llama-bench's depth)
        for _ in range(n_gen):
            logits = np.ctypeslib.as_array(llama_cpp.llama_get_logits_ith(llm.ctx, -1), shape=(vocab,))
            llm.eval([int(np.argmax(logits))])
        _, e_s, _, n_e = _perf(llm)
        if rep > 0:
            pp.append(n_p / p_s)
            tg.append(n_e / e_s)
    llm.reset()
    return {"prompt_tokens": n_prompt, "gen_tokens": n_gen, "reps": reps,
            "prompt_tokens_per_s": float(np.mean(pp)), "prompt_tokens_per_s_sd": float(np.std(pp)),
            "gen_tokens_per_s": float(np.mean(tg)), "gen_tokens_per_s_sd": float(np.std(tg))}


def path_stats(calls: list, texts_ref: list[str] | None = None) -> dict[str, Any]:
    """Per-call time split (prompt evaluation, decode, the rest), token rates and latency over ``calls``."""
    total = np.array([c.total_s for c in calls])
    p_s = np.array([c.prompt_eval_s or 0.0 for c in calls])
    g_s = np.array([c.gen_s or 0.0 for c in calls])
    p_n = np.array([c.prompt_eval_tokens or 0 for c in calls])
    g_n = np.array([c.gen_tokens or 0 for c in calls])
    comp = np.array([c.completion_tokens for c in calls])
    ttft = np.array([c.ttft_s for c in calls if c.ttft_s is not None] or [np.nan])
    out = {"calls": len(calls), "errors": sum(c.error is not None for c in calls),
           "latency_p50_s": float(np.percentile(total, 50)), "latency_p95_s": float(np.percentile(total, 95)),
           "latency_mean_s": float(total.mean()), "ttft_p50_s": float(np.nanpercentile(ttft, 50)),
           "prompt_tokens_mean": float(np.mean([c.prompt_tokens for c in calls])),
           "prompt_tokens_evaluated_mean": float(p_n.mean()), "completion_tokens_mean": float(comp.mean()),
           "prompt_eval_s_mean": float(p_s.mean()), "decode_s_mean": float(g_s.mean()),
           "other_s_mean": float((total - p_s - g_s).mean()),
           "prompt_tokens_per_s": float(p_n.sum() / p_s.sum()) if p_s.sum() > 0 else float("nan"),
           "decode_tokens_per_s": float(g_n.sum() / g_s.sum()) if g_s.sum() > 0 else float("nan"),
           "generated_tokens_per_s_end_to_end": float(comp.sum() / total.sum()),
           "generation_tokens_per_s": float(sum(c.completion_tokens - 1 for c in calls if c.ttft_s is not None)
                                            / sum(c.total_s - c.ttft_s for c in calls if c.ttft_s is not None))}
    if texts_ref is not None:
        out["same_answer_as_library"] = float(np.mean([c.text == t for c, t in zip(calls, texts_ref)]))
    return out


def profile_llm_path(model_path: Path, grounder, meals: list[str], max_tokens: int = 96, n_ctx: int = 4096,
                     progress: bool = True) -> dict[str, Any]:
    """Every path of the module docstring over ``meals``, on one loaded copy of ``model_path``."""
    import llama_cpp
    from tqdm.auto import tqdm

    from runtime.estimators import ANSWER_SCHEMA, ground_meals, meal_prompt
    from runtime.llm import LlamaCppClient

    import os

    load_before = os.getloadavg()
    t0 = time.perf_counter()
    client = LlamaCppClient(model_path, n_ctx=n_ctx, decode="library")
    load_s = time.perf_counter() - t0
    llm = client._llm
    grounded = ground_meals(grounder, meals)
    prompts = [meal_prompt(m, items) for m, items in zip(meals, grounded)]
    minimal = [meal_prompt(m, []) for m in meals]
    lengths = [len(llm.tokenize(client._formatter(messages=p).prompt.encode(), add_bos=False, special=True))
               for p in prompts]
    report: dict[str, Any] = {"model": str(model_path), "model_file": Path(model_path).name, "meals": len(meals),
                              "max_tokens": max_tokens, "n_ctx": n_ctx, "n_threads": client.n_threads,
                              "load_s": load_s, "prompt_tokens": {"mean": float(np.mean(lengths)),
                                                                  "max": int(max(lengths)), "min": int(min(lengths))}}
    n_prompt = int(round(np.mean(lengths)))
    raw_start = raw_speed(llm, n_prompt=n_prompt)
    runs = [("library", "library", prompts, ANSWER_SCHEMA, None),
            ("library_no_grammar", "library", prompts, None, None),
            ("library_minimal_prompt", "library", minimal, ANSWER_SCHEMA, None),
            ("fast", "fast", prompts, ANSWER_SCHEMA, None),
            ("fast_1_thread", "fast", prompts, ANSWER_SCHEMA, 1)]
    calls: dict[str, list] = {label: [] for label, *_ in runs}

    def call(decode: str, msgs: list[dict], schema: dict | None, threads: int | None):
        client.decode = decode
        n = threads or client.n_threads
        llama_cpp.llama_set_n_threads(llm.ctx, n, n)
        llm.reset()                      # every call evaluates its whole prompt: no path inherits another's cache
        return client.chat(msgs, schema=schema, max_tokens=max_tokens)

    for label, decode, msgs, schema, threads in runs:        # warm-up, not counted
        call(decode, msgs[0], schema, threads)
    # the paths interleaved meal by meal, so a change in the machine's load falls on all of them alike
    for i in tqdm(range(len(meals)), desc="paths", disable=not progress, unit="meal"):
        for label, decode, msgs, schema, threads in runs:
            calls[label].append(call(decode, msgs[i], schema, threads))
    ref = [c.text for c in calls["library"]]
    paths = {label: path_stats(calls[label], None if label.startswith("library") else ref) for label, *_ in runs}
    raw_end = raw_speed(llm, n_prompt=n_prompt)
    report["raw"] = {"prompt_tokens": n_prompt, "gen_tokens": raw_start["gen_tokens"],
                     "prompt_tokens_per_s": (raw_start["prompt_tokens_per_s"] + raw_end["prompt_tokens_per_s"]) / 2,
                     "gen_tokens_per_s": (raw_start["gen_tokens_per_s"] + raw_end["gen_tokens_per_s"]) / 2,
                     "before_paths": raw_start, "after_paths": raw_end}
    llama_cpp.llama_set_n_threads(llm.ctx, client.n_threads, client.n_threads)
    report["paths"] = paths
    report["load_average"] = {"before": list(load_before), "after": list(os.getloadavg())}
    raw = report["raw"]
    report["ratios"] = {
        "library_latency_p50_over_fast": paths["library"]["latency_p50_s"] / paths["fast"]["latency_p50_s"],
        "library_latency_mean_over_fast": paths["library"]["latency_mean_s"] / paths["fast"]["latency_mean_s"],
        "fast_generation_over_library": paths["fast"]["generation_tokens_per_s"]
        / paths["library"]["generation_tokens_per_s"],
        "library_generation_over_raw_tg": paths["library"]["generation_tokens_per_s"] / raw["gen_tokens_per_s"],
        "fast_generation_over_raw_tg": paths["fast"]["generation_tokens_per_s"] / raw["gen_tokens_per_s"],
        "fast_decode_over_raw_tg": paths["fast"]["decode_tokens_per_s"] / raw["gen_tokens_per_s"],
        "fast_prompt_over_raw_pp": paths["fast"]["prompt_tokens_per_s"] / raw["prompt_tokens_per_s"],
        "library_no_grammar_latency_over_library": paths["library_no_grammar"]["latency_mean_s"]
        / paths["library"]["latency_mean_s"],
        "minimal_prompt_latency_over_library": paths["library_minimal_prompt"]["latency_mean_s"]
        / paths["library"]["latency_mean_s"],
        "fast_1_thread_latency_over_fast": paths["fast_1_thread"]["latency_mean_s"] / paths["fast"]["latency_mean_s"],
        "load_s_over_fast_latency_mean": load_s / paths["fast"]["latency_mean_s"],
    }
    del client
    return report
