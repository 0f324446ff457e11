"""Grounding of ingredient lines: each food phrase to a canonical food, each amount to grams.

Grounding and grams reuse the runtime's Stage 1 code (``runtime.stages.ground.Grounder`` and
``runtime.portions.grams_for``), so recipes and meals are matched the same way.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from assets.progress import Log, ProgressLog
from runtime.meal_parser import Mention
from runtime.portions import grams_for

GROUNDING_THRESHOLD = 0.55      # re-ranked text score above which a food line counts as grounded
GROUNDING_BATCH = 4096          # phrases per ranking call: the grounder's own batch, so results do not change
SIZES = ("small", "medium", "large", "extra large", "jumbo")


def ground_lines(lines: pd.DataFrame, grounder, progress: bool = True, log: Log | None = None) -> pd.DataFrame:
    """Ground each food line's phrase (unique phrases encoded once) and convert its amount to grams.

    ``progress`` shows a tqdm bar; ``log`` (e.g. a Dagster ``context.log.info``) gets progress lines with the
    rate and the time left: every 10 % of the phrases, every 25 % of the lines."""
    food = lines.kind == "food"
    phrases = lines.loc[food, "food"].str.lower().str.strip()
    uniq = sorted(set(phrases))
    best, score = match_unique_phrases(uniq, grounder, progress, log)
    idx = phrases.map({p: i for i, p in enumerate(uniq)}).to_numpy()
    out = _attach_matches(lines, food, best[idx], score[idx], grounder.catalog)
    out["grams"], out["grams_method"] = line_grams(out, grounder.catalog, log)
    return out


def match_unique_phrases(phrases: list[str], grounder, progress: bool = True,
                         log: Log | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Best food row and its re-ranked score for each phrase, one grounder batch at a time."""
    best = np.zeros(len(phrases), dtype=np.int64)
    score = np.zeros(len(phrases), dtype=np.float32)
    report = ProgressLog(len(phrases), "grounding phrases", log, unit="phrases")
    for start in tqdm(range(0, len(phrases), GROUNDING_BATCH), desc="grounding", disable=not progress):
        chunk = phrases[start:start + GROUNDING_BATCH]
        best[start:start + len(chunk)], score[start:start + len(chunk)] = grounder.match_phrases(
            chunk, batch=GROUNDING_BATCH)
        report.advance(len(chunk))
    return best, score


def _attach_matches(lines: pd.DataFrame, food: pd.Series, best: np.ndarray, score: np.ndarray,
                    catalog) -> pd.DataFrame:
    """The matched food (row, id, name, category), its confidence and the grounded flag on every line."""
    out = lines.copy()
    out["food_row"] = -1
    out.loc[food, "food_row"] = best
    out["confidence"] = np.nan
    out.loc[food, "confidence"] = score
    out["food_id"] = None
    out.loc[food, "food_id"] = [catalog.ids[i] for i in best]
    out["food_name"] = None
    out.loc[food, "food_name"] = [catalog.names[i] for i in best]
    out["food_category"] = None
    out.loc[food, "food_category"] = [catalog.categories[i] for i in best]
    out["grounded"] = food & (out.confidence >= GROUNDING_THRESHOLD)
    return out


def line_grams(lines: pd.DataFrame, catalog, log: Log | None = None) -> tuple[list[float], list[str]]:
    """Grams of every line and how they were obtained; a grounded line without an amount is a 0 g trace."""
    grams, methods = [], []
    report = ProgressLog(len(lines), "grams of ingredient lines", log, every=0.25, unit="lines")
    for r in lines.itertuples(index=False):
        report.advance()
        if not r.grounded:
            g = r.grams_as_written if r.kind == "food" and _present(r.grams_as_written) else np.nan
            grams.append(g)
            methods.append("mass as written (not grounded)" if not pd.isna(g) else "")
            continue
        m = _mention(r)
        if m.quantity is None and m.grams_as_written is None:
            grams.append(0.0)          # "salt to taste": no amount, counted as a trace
            methods.append("unquantified (trace, 0 g)")
            continue
        row = int(r.food_row)
        g, how = grams_for(m, catalog.portions.get(row, []), catalog.categories[row], catalog.names[row])
        grams.append(g)
        methods.append(how)
    return grams, methods


def _present(v) -> bool:
    return v is not None and not pd.isna(v)


def _mention(r) -> Mention:
    """The parsed line as the Stage 1 mention ``grams_for`` expects."""
    if _present(r.grams_as_written):
        return Mention(r.food, r.quantity, "g", "mass", grams_as_written=float(r.grams_as_written))
    if _present(r.ml_as_written):
        return Mention(r.food, float(r.ml_as_written), "ml", "volume")
    q = float(r.quantity) if _present(r.quantity) else None
    unit = r.unit if isinstance(r.unit, str) else None
    size = unit if unit in SIZES else None
    if size:
        unit = None
    kind = "count" if q is not None else "none"
    return Mention(r.food, q, unit, kind, size=size)
