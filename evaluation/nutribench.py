"""NutriBench harness and metrics: any estimator over any CSV with NutriBench's columns.

Metric conventions follow the official NutriBench code for carbohydrate (see
``../shared/data/nutribench/PROVENANCE.md``): a prediction is correct when ``|pred − gt| < tolerance``
(strict), an abstention or an invalid answer is the prediction −1 and stays in every average, MAE is over
all rows, and the answer rate is the share of rows whose prediction is not −1. The same convention is used
for protein and fat (7.5 g) and energy (50 kcal); the stricter third-party bands (protein 2 g, fat 2.5 g)
are reported beside them.

Every report also carries what the knowledge base shares with the ground truth (:data:`DISCLOSURE`), the split's
label ("dev (tuned)" for the development split the rules were written from), USA and other countries side by
side, and an error breakdown (:func:`error_breakdown`) that puts every row in one kind: correct, parse miss,
grounding miss, portion miss or nutrient-value disagreement, with the 20 worst rows of each kind.

Over 250 lines because metrics, the error breakdown and the report they share are one harness.
"""
from __future__ import annotations

import hashlib
import json
import re
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

REQUIRED = ["meal_description", "carb", "fat", "energy", "protein", "country", "serving_type"]
TARGETS = {"carb": "carb_g", "protein": "protein_g", "fat": "fat_g", "energy": "energy_kcal"}
TOLERANCES = {"carb": 7.5, "protein": 7.5, "fat": 7.5, "energy": 50.0}
STRICT_BANDS = {"protein": 2.0, "fat": 2.5}
ABSTAIN = -1.0

Estimator = Callable[[list[str]], list[dict | None]]

DISCLOSURE = {
    "full": ("The USA rows' ground truth (WWEIA meals) was computed from FNDDS 2017-2018, and the full knowledge base "
             "contains those very FNDDS 2017-2018 foods, nutrient values and portion weights (and FNDDS 2021-2023). "
             "On USA rows the full KB can therefore look up the ground truth's own food and portion: its USA figures "
             "measure parsing and retrieval against the labeller's database, not estimation from an independent "
             "one. The other countries' rows were labelled from FAO/WHO GIFT national food tables, which neither KB "
             "contains."),
    "paper": ("The paper knowledge base is SR Legacy + Foundation only: no FNDDS food and no FNDDS portion (the FNDDS "
              "portions deduplication merged onto SR or Foundation foods are dropped too). The USA rows' ground truth "
              "comes from FNDDS 2017-2018, much of which was itself built from SR values, so the two are related but "
              "not shared. Its retrieval is text-only by default: the GAT vectors of the hybrid retrieval were "
              "trained on the full food graph, where FNDDS foods are nodes."),
}
DEV_FILE = "nutribench_v2_dev"
MASS_IN_TEXT = re.compile(r"(?<![\w.])\d+(?:\.\d+)?\s*-?\s*(?:g|grams?|gr)\b", re.IGNORECASE)
FALLBACK_GRAMS = ("default", "no volume portion", " ml at ", "first portion")
ERROR_KINDS = ["correct", "parse_miss", "grounding_miss", "portion_miss", "value_disagreement"]


# Retrieval per KB setting when not given: the paper KB ranks by text alone (the GAT vectors were trained on a
# graph with FNDDS foods in it, so using them would bring FNDDS back); the full KB uses the product's hybrid.
DEFAULT_RETRIEVAL = {"paper": "text", "full": "hybrid"}


def report_stem(estimator: str, kb: str, retrieval: str) -> str:
    """``nutribench_<estimator>_<kb>``, with ``_<retrieval>`` when it is not the KB setting's default."""
    return f"nutribench_{estimator}_{kb}" + ("" if retrieval == DEFAULT_RETRIEVAL.get(kb) else f"_{retrieval}")


def split_label(data_path: Path) -> str:
    """"dev (tuned)" for the development split (the parser's rules and tests quote its rows), else the file's
    name: the harness cannot know whether other rows were seen, so it does not call them held out."""
    name = Path(data_path).name
    return "dev (tuned)" if name.startswith(DEV_FILE) else f"{name} (not the dev split)"


def load_nutribench(path: Path, limit: int | None = None) -> pd.DataFrame:
    """Read a NutriBench CSV (plain or gzipped); names missing columns."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"NutriBench file {path} not found; pass --data with a CSV in NutriBench's columns.")
    df = pd.read_csv(path)
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise ValueError(f"{path} lacks NutriBench columns {missing}; expected {REQUIRED}.")
    return df.head(limit) if limit else df


def file_checksum(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def accuracy_metrics(pred: np.ndarray, gt: np.ndarray, tol: float) -> dict[str, float]:
    """Acc (strict ``<``, −1 kept), MAE over all rows, answer rate."""
    pred = np.asarray(pred, dtype=float)
    gt = np.asarray(gt, dtype=float)
    if len(pred) == 0:
        return {"acc": float("nan"), "mae": float("nan"), "answer_rate": float("nan"), "n": 0}
    err = np.abs(pred - gt)
    return {"acc": float(np.mean(err < tol)), "mae": float(np.mean(err)),
            "answer_rate": float(np.mean(pred != ABSTAIN)), "n": int(len(pred))}


def score(df: pd.DataFrame) -> dict[str, float]:
    """Flat metric dict over ``df`` (which holds gt columns and ``pred_<nutrient>`` columns), with splits."""
    out: dict[str, float] = {}
    groups = {"all": df, "metric": df[df.serving_type == "metric"], "natural": df[df.serving_type == "natural"],
              "usa": df[df.country == "USA"], "non_usa": df[df.country != "USA"]}
    for gname, g in groups.items():
        for nut, tol in TOLERANCES.items():
            m = accuracy_metrics(g[f"pred_{nut}"].to_numpy(), g[nut].to_numpy(), tol)
            prefix = f"{gname}/{nut}"
            out[f"{prefix}_acc"] = m["acc"]
            out[f"{prefix}_mae"] = m["mae"]
            out[f"{prefix}_answer_rate"] = m["answer_rate"]
        for nut, tol in STRICT_BANDS.items():
            out[f"{gname}/{nut}_acc_strict_{tol:g}"] = accuracy_metrics(
                g[f"pred_{nut}"].to_numpy(), g[nut].to_numpy(), tol)["acc"]
        out[f"{gname}/rows"] = float(len(g))
    return out


def run_benchmark(df: pd.DataFrame, estimator: Estimator, batch_size: int = 64,
                  progress: bool = True) -> tuple[pd.DataFrame, dict[str, float]]:
    """Run ``estimator`` over ``df`` in batches; returns per-row predictions and the metric dict.

    The estimator returns, per meal, a dict with ``carb_g, protein_g, fat_g, energy_kcal`` (and optionally
    ``items``) or ``None`` for an abstention / invalid answer, which is scored as −1.
    """
    from tqdm.auto import tqdm

    preds: list[dict | None] = []
    texts = df.meal_description.astype(str).tolist()
    t0 = time.perf_counter()
    for start in tqdm(range(0, len(texts), batch_size), desc="nutribench", disable=not progress,
                      unit_scale=batch_size, unit="meal"):
        preds.extend(estimator(texts[start:start + batch_size]))
    wall = time.perf_counter() - t0
    out = df.copy()
    for nut, key in TARGETS.items():
        out[f"pred_{nut}"] = [float(p[key]) if p is not None and p.get(key) is not None else ABSTAIN for p in preds]
    out["items"] = [p.get("items", "") if p is not None else "" for p in preds]
    out["trace"] = [p.get("trace", []) if p is not None else [] for p in preds]
    out["not_grounded"] = ["; ".join(f"{t['phrase']}: {t['reason']}" for t in tr if not t.get("grounded", True))
                           for tr in out.trace]
    for nut in ("carb", "energy"):
        out[f"error_kind_{nut}"] = [error_kind(r, nut) for r in out.itertuples(index=False)]
    metrics = score(out)
    metrics["wall_s"] = wall
    metrics["meals_per_s"] = len(texts) / wall if wall > 0 else float("nan")
    return out, metrics


def error_kind(row, nutrient: str = "carb") -> str:
    """One kind per row, from the estimator's trace (works on any CSV, no item-level truth needed):

    * ``correct``: within the tolerance;
    * ``parse_miss``: nothing was parsed (abstention), or the text writes more gram amounts than were read;
    * ``grounding_miss``: a mention is not grounded (its best food shares no word with it, or scores low);
    * ``portion_miss``: a mention's grams are a fallback (no matching portion: 100 g default, a density, a
      container size, the food's first portion);
    * ``value_disagreement``: parsed, grounded and portioned, and still off: the KB's values for those foods
      differ from the ground truth's (or a grounded food is the wrong one)."""
    pred, gt = getattr(row, f"pred_{nutrient}"), getattr(row, nutrient)
    if abs(pred - gt) < TOLERANCES[nutrient]:
        return "correct"
    trace = row.trace or []
    if not trace:
        return "parse_miss"
    from runtime.meal_parser import RESTATED

    written = len(MASS_IN_TEXT.findall(RESTATED.sub(" ", str(row.meal_description))))
    read = len({(t.get("part_of") or t["phrase"], t["grams"] if not t.get("part_of") else 0) for t in trace
                if t["grams_method"] == "mass as written"})
    if read < written:
        return "parse_miss"
    if any(not t.get("grounded", True) for t in trace):
        return "grounding_miss"
    if any(f in t["grams_method"] for t in trace for f in FALLBACK_GRAMS):
        return "portion_miss"
    return "value_disagreement"


def error_breakdown(pred: pd.DataFrame, n: int = 20) -> dict:
    """Counts and shares of each error kind over all rows (all, USA, other countries; carb and energy), and the
    ``n`` worst rows of each kind by carbohydrate error, with their items and not-grounded reasons."""
    groups = {"all": pred, "usa": pred[pred.country == "USA"], "other": pred[pred.country != "USA"]}
    counts = {}
    for nut in ("carb", "energy"):
        for gname, g in groups.items():
            vc = g[f"error_kind_{nut}"].value_counts()
            counts[f"{gname}/{nut}"] = {k: {"rows": int(vc.get(k, 0)),
                                            "share": float(vc.get(k, 0) / len(g)) if len(g) else float("nan")}
                                        for k in ERROR_KINDS}
    err = (pred.pred_carb - pred.carb).abs()
    worst = {}
    for kind in ERROR_KINDS[1:]:
        sub = pred.assign(abs_err=err)[pred.error_kind_carb == kind].sort_values("abs_err", ascending=False).head(n)
        worst[kind] = sub[["id", "country", "serving_type", "meal_description", "carb", "pred_carb", "abs_err",
                           "items", "not_grounded"]].to_dict(orient="records") if "id" in sub else \
            sub[["country", "serving_type", "meal_description", "carb", "pred_carb", "abs_err", "items",
                 "not_grounded"]].to_dict(orient="records")
    ng = pred.trace.map(lambda tr: sum(not t.get("grounded", True) for t in tr))
    return {"counts": counts, "worst_20_by_kind": worst,
            "mentions": int(pred.trace.map(len).sum()), "mentions_not_grounded": int(ng.sum()),
            "rows_with_a_mention_not_grounded": int((ng > 0).sum()),
            "mentions_from_dish_decomposition": int(pred.trace.map(lambda tr: sum(bool(t.get("part_of")) for t in tr)).sum())}


def breakdown_table(breakdown: dict, nutrient: str = "carb") -> str:
    """The error breakdown as a Markdown table: rows per kind, USA and other countries side by side."""
    c = breakdown["counts"]
    rows = [f"| {nutrient} error kind | all | USA | other countries |", "|---|---|---|---|"]
    for k in ERROR_KINDS:
        rows.append(f"| {k} | " + " | ".join(f"{c[f'{g}/{nutrient}'][k]['rows']} ({100 * c[f'{g}/{nutrient}'][k]['share']:.1f} %)"
                                          for g in ("all", "usa", "other")) + " |")
    return "\n".join(rows)


def worst_meals(pred: pd.DataFrame, n: int = 20, nutrient: str = "carb") -> pd.DataFrame:
    """The ``n`` rows with the largest absolute error on ``nutrient``."""
    err = (pred[f"pred_{nutrient}"] - pred[nutrient]).abs()
    cols = ["meal_description", nutrient, f"pred_{nutrient}", "items"]
    return pred.assign(abs_err=err).sort_values("abs_err", ascending=False).head(n)[cols + ["abs_err"]]


def write_report(pred: pd.DataFrame, metrics: dict[str, float], config: dict, data_path: Path,
                 reports_dir: Path, estimator: str, kb: str, retrieval: str | None = None) -> dict[str, Path]:
    """Write ``nutribench_<estimator>_<kb>.json`` (metrics, split label, disclosure, USA vs other countries, error
    breakdown, config, data checksum), the per-row predictions (CSV) and the 20 worst meals (Markdown) under
    ``reports_dir``; every file atomically."""
    from runtime.artifacts import atomic_path, write_json

    reports_dir.mkdir(parents=True, exist_ok=True)
    stem = report_stem(estimator, kb, retrieval or DEFAULT_RETRIEVAL.get(kb, "hybrid"))
    paths = {"report": reports_dir / f"{stem}.json", "predictions": reports_dir / f"{stem}_predictions.csv",
             "worst": reports_dir / f"{stem}_worst20.md"}
    worst = worst_meals(pred)
    breakdown = error_breakdown(pred)
    label = split_label(data_path)
    write_json(paths["report"], {"split": label, "kb": kb, "disclosure": DISCLOSURE.get(kb, ""),
                                 "usa_vs_other": usa_vs_other(metrics), "table": summary_table(metrics),
                                 "error_breakdown_table": {n: breakdown_table(breakdown, n) for n in ("carb", "energy")},
                                 "metrics": metrics, "error_breakdown": breakdown, "config": config,
                                 "data_path": str(data_path), "data_sha256": file_checksum(data_path),
                                 "rows": int(len(pred)), "wall_s": metrics.get("wall_s"),
                                 "meals_per_s": metrics.get("meals_per_s"),
                                 "worst_20_carb": worst.to_dict(orient="records")})
    with atomic_path(paths["predictions"]) as tmp:
        pred.assign(trace=pred.trace.map(json.dumps)).to_csv(tmp, index=False)
    with atomic_path(paths["worst"]) as tmp:
        tmp.write_text(f"Split: {label}; KB: {kb}\n\n" + worst.to_markdown(index=False))
    return paths


def small_copy(report: dict, n_worst: int = 5, max_items: int = 400) -> dict:
    """A report small enough to commit: everything but the per-row lists, which keep their ``n_worst`` worst rows
    of each error kind (items cut to ``max_items`` characters); the full report stays under the home's reports."""
    out = {k: v for k, v in report.items() if k not in ("worst_20_carb", "error_breakdown")}
    eb = dict(report["error_breakdown"])
    eb["worst_by_kind"] = {k: [{**r, "items": str(r.get("items", ""))[:max_items]} for r in rows[:n_worst]]
                           for k, rows in eb.pop("worst_20_by_kind").items()}
    out["error_breakdown"] = eb
    out["note"] = (f"Small copy: {n_worst} worst rows of each error kind; the full report (20 of each, the 20 worst "
                   "meals, per-row predictions) is written under the project home's reports/.")
    return out


def usa_vs_other(metrics: dict[str, float]) -> dict[str, dict[str, float]]:
    """Accuracy per nutrient for USA rows and for the other countries' rows, side by side."""
    return {g: {"rows": metrics.get(f"{k}/rows", 0.0),
                **{n: metrics.get(f"{k}/{n}_acc", float("nan")) for n in ("carb", "protein", "fat", "energy")}}
            for g, k in (("usa", "usa"), ("other", "non_usa"))}


def summary_table(metrics: dict[str, float]) -> str:
    """Accuracy by split as a Markdown table (carb/protein/fat at their tolerances, energy at 50 kcal)."""
    rows = ["| split | rows | carb | protein | fat | energy | protein ±2 g | fat ±2.5 g |", "|---|---|---|---|---|---|---|---|"]
    labels = {"non_usa": "other countries"}
    for g in ("all", "metric", "natural", "usa", "non_usa"):
        if metrics.get(f"{g}/rows", 0) == 0:
            continue
        rows.append(f"| {labels.get(g, g)} | {int(metrics[f'{g}/rows'])} | " + " | ".join(
            f"{100 * metrics[f'{g}/{n}_acc']:.1f} %" for n in ("carb", "protein", "fat", "energy"))
            + f" | {100 * metrics[f'{g}/protein_acc_strict_2']:.1f} % | {100 * metrics[f'{g}/fat_acc_strict_2.5']:.1f} % |")
    return "\n".join(rows)


BATCH_SIZE = {"deterministic": 64, "llm": 8}     # meals per estimator call


def resolve_retrieval(kb: str, retrieval: str | None) -> str:
    """``retrieval`` or the KB setting's default (:data:`DEFAULT_RETRIEVAL`); names an unknown one."""
    retrieval = retrieval or DEFAULT_RETRIEVAL.get(kb, "hybrid")
    if retrieval not in ("hybrid", "text"):
        raise ValueError(f"Unknown retrieval {retrieval!r}; use 'hybrid' or 'text'.")
    return retrieval


def make_estimator(layout, estimator: str, kb: str, llm: str, retrieval: str):
    """The Stage 1 grounder for the KB setting and the estimator over it: (grounder, estimator)."""
    from runtime.estimators import DeterministicEstimator, LLMEstimator
    from runtime.stages.ground import Grounder

    if estimator not in ("deterministic", "llm"):
        raise ValueError(f"Unknown estimator {estimator!r}; use 'deterministic' or 'llm'.")
    grounder = Grounder.load(layout, kb_setting=kb, use_gat=retrieval == "hybrid")
    if estimator == "deterministic":
        return grounder, DeterministicEstimator(grounder)
    from runtime.llm import make_client

    return grounder, LLMEstimator(grounder, make_client(llm))


def bench_config(estimator: str, kb: str, retrieval: str, limit: int | None, data_path: Path, grounder, est) -> dict:
    """The report's ``config``: the command that reproduces it and the settings it ran with."""
    command = f"nutri-atlas bench nutribench --kb {kb}" + (f" --estimator {estimator}" if estimator != "deterministic"
                                                           else "") \
        + (f" --retrieval {retrieval}" if retrieval != DEFAULT_RETRIEVAL.get(kb) else "") \
        + ("" if Path(data_path).name.startswith(DEV_FILE) else f" --data {data_path}") \
        + (f" --limit {limit}" if limit else "")
    return {"command": command, "estimator": estimator, "kb": kb, "retrieval": grounder.mode, "limit": limit,
            "llm": getattr(est, "client", None) and est.client.name, "alpha": grounder.alpha}


def _write_all(pred: pd.DataFrame, metrics: dict, config: dict, data_path: Path, layout, estimator: str, kb: str,
               retrieval: str, calls: list[dict] | None) -> dict[str, Path]:
    paths = write_report(pred, metrics, config, Path(data_path), layout.reports, estimator, kb, retrieval)
    if calls is not None:
        from runtime.artifacts import write_json

        paths["calls"] = layout.reports / f"{report_stem(estimator, kb, retrieval)}_calls.json"
        write_json(paths["calls"], calls)
    return paths


def run_nutribench(data_path: Path, estimator: str = "deterministic", kb: str = "full", limit: int | None = None,
                   llm: str = "tiny", layout=None, progress: bool = True,
                   retrieval: str | None = None,
                   batch_size: int | None = None) -> tuple[pd.DataFrame, dict, dict, dict]:
    """Build the estimator, run it over ``data_path`` and write the reports.

    ``retrieval``: "hybrid" (text + GAT, the product's Stage 1) or "text"; default per KB setting
    (:data:`DEFAULT_RETRIEVAL`). Returns (predictions, metrics, config, report paths). Shared by the CLI and the
    benchmark assets.
    """
    from runtime.config import HomeLayout

    layout = layout or HomeLayout.default()
    df = load_nutribench(data_path, limit)
    retrieval = resolve_retrieval(kb, retrieval)
    grounder, est = make_estimator(layout, estimator, kb, llm, retrieval)
    pred, metrics = run_benchmark(df, est, batch_size=batch_size or BATCH_SIZE[estimator], progress=progress)
    config = bench_config(estimator, kb, retrieval, limit, data_path, grounder, est)
    if estimator == "llm":
        metrics.update(est.call_stats())
    paths = _write_all(pred, metrics, config, data_path, layout, estimator, kb, retrieval,
                       est.calls if estimator == "llm" else None)
    return pred, metrics, config, paths


# --------------------------------------------------------------------------- shards (one partition each)


SHARD_DIR = "nutribench_shards"


def shard_bounds(n_rows: int, shards: int, align: int = 1) -> list[tuple[int, int]]:
    """Contiguous row ranges ``[start, end)`` for ``shards`` shards, cut at multiples of ``align`` (the batch
    size), so every shard sees exactly the batches the unsharded run does; later shards may be empty."""
    if shards < 1 or align < 1:
        raise ValueError(f"shards ({shards}) and align ({align}) must be at least 1")
    blocks = -(-n_rows // align)
    per, extra = divmod(blocks, shards)
    out, b = [], 0
    for k in range(shards):
        nb = per + (1 if k < extra else 0)
        out.append((min(b * align, n_rows), min((b + nb) * align, n_rows)))
        b += nb
    return out


def shard_paths(layout, estimator: str, kb: str, retrieval: str, shard: int, shards: int) -> dict[str, Path]:
    """Predictions (parquet) and summary (JSON) of one shard, under ``reports/nutribench_shards/<stem>/``."""
    folder = layout.reports / SHARD_DIR / report_stem(estimator, kb, retrieval)
    return {"predictions": folder / f"shard_{shard}_of_{shards}.parquet",
            "summary": folder / f"shard_{shard}_of_{shards}.json"}


def run_nutribench_shard(data_path: Path, shard: int, shards: int, estimator: str = "deterministic",
                         kb: str = "full", limit: int | None = None, llm: str = "tiny", layout=None,
                         progress: bool = True, retrieval: str | None = None,
                         batch_size: int | None = None) -> tuple[dict, dict[str, Path]]:
    """Run the estimator over shard ``shard`` of ``shards`` (rows of :func:`shard_bounds`) and write its
    predictions and summary; :func:`merge_nutribench_shards` turns every shard into the usual reports.
    Returns (summary, paths)."""
    from runtime.artifacts import atomic_path, write_json
    from runtime.config import HomeLayout
    from runtime.kb import kb_checksum

    if not 0 <= shard < shards:
        raise ValueError(f"shard {shard} is not one of 0..{shards - 1}")
    layout = layout or HomeLayout.default()
    df = load_nutribench(data_path, limit)
    retrieval = resolve_retrieval(kb, retrieval)
    batch = batch_size or BATCH_SIZE[estimator]
    start, end = shard_bounds(len(df), shards, batch)[shard]
    grounder, est = make_estimator(layout, estimator, kb, llm, retrieval)
    pred, metrics = run_benchmark(df.iloc[start:end], est, batch_size=batch, progress=progress)
    config = bench_config(estimator, kb, retrieval, limit, data_path, grounder, est)
    summary = {"shard": shard, "shards": shards, "start": start, "end": end, "rows_total": int(len(df)),
               "limit": limit, "retrieval": retrieval,
               "batch_size": batch, "config": config, "data_path": str(data_path),
               "data_sha256": file_checksum(data_path), "kb_checksum": kb_checksum(layout.kb_path),
               "wall_s": metrics["wall_s"], "metrics": metrics,
               "calls": est.calls if estimator == "llm" else None}
    paths = shard_paths(layout, estimator, kb, retrieval, shard, shards)
    paths["summary"].parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(paths["predictions"]) as tmp:
        pred.assign(trace=pred.trace.map(json.dumps)).to_parquet(tmp, index=False)
    write_json(paths["summary"], summary)
    return summary, paths


def merge_nutribench_shards(data_path: Path, shards: int, estimator: str = "deterministic", kb: str = "full",
                            limit: int | None = None, llm: str = "tiny", layout=None,
                            retrieval: str | None = None) -> tuple[pd.DataFrame, dict, dict, dict]:
    """Every shard's predictions, in row order, scored as one run and written as the unsharded run writes them
    (same report names and keys; the metrics are those of the unsharded run, the timings the shards' sum).

    Refuses shards that are missing, of another data file, knowledge base or setting, or that do not tile the
    rows. Returns (predictions, metrics, config, report paths) like :func:`run_nutribench`."""
    from runtime.config import HomeLayout
    from runtime.kb import kb_checksum

    layout = layout or HomeLayout.default()
    retrieval = resolve_retrieval(kb, retrieval)
    paths = [shard_paths(layout, estimator, kb, retrieval, k, shards) for k in range(shards)]
    missing = [k for k, p in enumerate(paths) if not (p["summary"].exists() and p["predictions"].exists())]
    if missing:
        raise FileNotFoundError(f"NutriBench shard(s) {missing} of {shards} are missing under "
                                f"{paths[0]['summary'].parent}; materialize those partitions first.")
    summaries = [json.loads(p["summary"].read_text()) for p in paths]
    want = {"data_sha256": file_checksum(data_path), "kb_checksum": kb_checksum(layout.kb_path)}
    for k, s in enumerate(summaries):
        for key, value in want.items():
            if s[key] != value:
                raise ValueError(f"NutriBench shard {k} was run on another {key.split('_')[0]} ({s[key]} != {value});"
                                 " re-run that partition.")
        if (s["limit"], s["retrieval"], s["shards"]) != (limit, retrieval, shards):
            raise ValueError(f"NutriBench shard {k} was run with limit {s['limit']}, retrieval {s['retrieval']}, "
                             f"{s['shards']} shards; the merge asks for limit {limit}, retrieval {retrieval}, "
                             f"{shards} shards.")
    configs = {json.dumps(s["config"], sort_keys=True) for s in summaries}
    if len(configs) > 1:
        raise ValueError(f"NutriBench shards disagree on their settings: {sorted(configs)}")
    ends = [0] + [s["end"] for s in summaries]
    if [s["start"] for s in summaries] != ends[:-1] or ends[-1] != summaries[0]["rows_total"]:
        raise ValueError(f"NutriBench shards do not tile the {summaries[0]['rows_total']} rows: "
                         f"{[(s['start'], s['end']) for s in summaries]}")
    frames = [pd.read_parquet(p["predictions"]) for p, s in zip(paths, summaries) if s["end"] > s["start"]]
    pred = pd.concat(frames, ignore_index=True)
    pred["trace"] = pred.trace.map(json.loads)
    metrics = score(pred)
    metrics["wall_s"] = float(sum(s["wall_s"] for s in summaries))
    metrics["meals_per_s"] = len(pred) / metrics["wall_s"] if metrics["wall_s"] > 0 else float("nan")
    calls = None
    if estimator == "llm":
        from runtime.estimators import call_stats

        calls = [c for s in summaries for c in s["calls"]]
        metrics.update(call_stats(calls))
    config = {**summaries[0]["config"], "shards": shards}
    out = _write_all(pred, metrics, config, data_path, layout, estimator, kb, retrieval, calls)
    return pred, metrics, config, out
