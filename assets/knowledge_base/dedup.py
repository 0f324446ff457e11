"""Deduplication of USDA source records into canonical foods.

Records are visited in source priority order (SR28, Foundation, FNDDS 2017-18, FNDDS 2021-23). SR Legacy
records join their SR28 food by NDB number. Every other record either merges into the best existing
canonical food or becomes a new one. A merge needs both signals to agree:

* name similarity: cosine of the text encoder's embeddings of the two names, and
* nutrient-profile similarity: ``1 - max`` over energy, protein, fat and carbohydrate of the relative
  difference ``|a-b| / max(a, b, floor)`` (floors 20 kcal and 2 g keep near-zero values from dominating).

Candidates are the text top-k among canonical foods plus, for Foundation, the SR food with the same NDB
number. Each decision (merged or not, with both scores) is recorded so it can be audited.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from assets.ingest.usda import CARB, ENERGY, FAT, PROTEIN, SourceRecords

CORE = [ENERGY, PROTEIN, FAT, CARB]
FLOORS = np.array([20.0, 2.0, 2.0, 2.0])
PRIORITY = ["sr28", "foundation", "fndds_2017_2018", "fndds_2021_2023"]
ID_PREFIX = {"sr28": "sr", "foundation": "fdn", "fndds_2017_2018": "fndds", "fndds_2021_2023": "fndds"}


@dataclass(frozen=True)
class DedupConfig:
    """Thresholds of the merge rule; see the module docstring."""

    top_k: int = 5
    foundation_text: float = 0.90     # Foundation vs SR: new analyses of the same food
    foundation_nutrient: float = 0.80
    cross_text: float = 0.95          # FNDDS vs SR/Foundation: only near-identical names and profiles
    cross_nutrient: float = 0.90
    release_text: float = 0.85        # the same FNDDS food code across releases
    release_nutrient: float = 0.60


@dataclass
class DedupResult:
    """Canonical foods and the full record → food crosswalk."""

    foods: pd.DataFrame
    crosswalk: pd.DataFrame
    food_nutrients: pd.DataFrame
    food_portions: pd.DataFrame

    def counts(self) -> pd.DataFrame:
        """Records in and canonical foods out, per source."""
        cw = self.crosswalk
        out = pd.crosstab(cw.source, cw.status).reindex(columns=["canonical", "merged", "rejected"], fill_value=0)
        out.insert(0, "records_in", out.sum(axis=1))
        return out.reset_index()


def nutrient_similarity(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Profile similarity of rows of ``a`` and ``b`` (energy, protein, fat, carb per 100 g), in [0, 1] for non-negative amounts."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    rel = np.abs(a - b) / np.maximum(np.maximum(a, b), FLOORS)
    return 1.0 - rel.max(axis=1)


def core_macros(nutrients: pd.DataFrame) -> pd.DataFrame:
    """Wide frame indexed by record id with the four core nutrients (NaN where absent)."""
    sub = nutrients[nutrients.nutrient_id.isin(CORE)]
    wide = sub.pivot_table(index="record_id", columns="nutrient_id", values="amount", aggfunc="first")
    return wide.reindex(columns=CORE)


def deduplicate(sources: dict[str, SourceRecords], embed: Callable[[list[str]], np.ndarray],
                cfg: DedupConfig = DedupConfig()) -> DedupResult:
    """Merge the parsed sources into canonical foods (see module docstring for the rule)."""
    rows: list[dict] = []          # crosswalk rows
    canon_ids: list[str] = []
    canon_vecs: list[np.ndarray] = []
    canon_macros: list[np.ndarray] = []
    canon_rep: dict[str, str] = {}  # food_id -> representative record id
    by_record: dict[str, str] = {}

    def add_canonical(rec, vec, mac, prefix):
        fid = f"{prefix}:{rec.source_key}"
        if fid in canon_rep:
            fid = f"{fid}@{rec.source}"
        canon_ids.append(fid)
        canon_vecs.append(vec)
        canon_macros.append(mac)
        canon_rep[fid] = rec.record_id
        rows.append(dict(record_id=rec.record_id, source=rec.source, source_key=rec.source_key, name=rec.name,
                         food_id=fid, status="canonical", method="representative", text_sim=None,
                         nutrient_sim=None, reason=""))
        by_record[rec.record_id] = fid

    for src in PRIORITY:
        s = sources[src]
        recs = s.records.reset_index(drop=True)
        mac = core_macros(s.nutrients).reindex(recs.record_id)
        valid = mac.notna().all(axis=1).to_numpy()
        vecs = embed(recs.name.tolist())
        prev = np.vstack(canon_vecs) if canon_vecs else np.zeros((0, vecs.shape[1]), np.float32)
        prev_mac = np.vstack(canon_macros) if canon_macros else np.zeros((0, 4))
        n_prev = len(canon_ids)
        prev_ids = list(canon_ids)
        sims = vecs @ prev.T if n_prev else np.zeros((len(recs), 0))
        ndb_to_fid = {fid.split(":", 1)[1]: fid for fid in prev_ids if fid.startswith("sr:")}
        code_to_fid = {fid.split(":", 1)[1]: fid for fid in prev_ids if fid.startswith("fndds:")}
        for i, rec in enumerate(tqdm(recs.itertuples(index=False), total=len(recs), desc=f"dedup {src}",
                                     leave=False, mininterval=2)):
            m = mac.iloc[i].to_numpy(dtype=float)
            if not valid[i]:
                missing = [n for n, v in zip(["energy", "protein", "fat", "carbohydrate"], m) if np.isnan(v)]
                rows.append(dict(record_id=rec.record_id, source=src, source_key=rec.source_key, name=rec.name,
                                 food_id=None, status="rejected", method="", text_sim=None, nutrient_sim=None,
                                 reason="missing " + ", ".join(missing)))
                continue
            if n_prev == 0:
                add_canonical(rec, vecs[i], m, ID_PREFIX[src])
                continue
            cand = set(np.argsort(-sims[i])[: cfg.top_k].tolist())
            if src == "foundation":
                t_text, t_nut, method = cfg.foundation_text, cfg.foundation_nutrient, "name+nutrients"
                if isinstance(rec.sr_ndb, str) and rec.sr_ndb in ndb_to_fid:
                    cand.add(prev_ids.index(ndb_to_fid[rec.sr_ndb]))
            else:
                t_text, t_nut, method = cfg.cross_text, cfg.cross_nutrient, "name+nutrients"
            same_code = code_to_fid.get(str(rec.source_key)) if src == "fndds_2021_2023" else None
            cand_idx = np.array(sorted(cand))
            nsim = nutrient_similarity(np.repeat(m[None], len(cand_idx), 0), prev_mac[cand_idx])
            best, best_score = None, -np.inf
            for j, ns in zip(cand_idx, nsim):
                ts = float(sims[i, j])
                tt, tn, meth = t_text, t_nut, method
                if same_code is not None and prev_ids[j] == same_code:
                    tt, tn, meth = cfg.release_text, cfg.release_nutrient, "same_food_code"
                if ts >= tt and ns >= tn and ts + ns > best_score:
                    best, best_score = (j, ts, float(ns), meth), ts + ns
            if same_code is not None and best is None:
                j = prev_ids.index(same_code)
                ts = float(vecs[i] @ prev[j])
                ns = float(nutrient_similarity(m, prev_mac[j])[0])
                if ts >= cfg.release_text and ns >= cfg.release_nutrient:
                    best = (j, ts, ns, "same_food_code")
            if best is None:
                add_canonical(rec, vecs[i], m, ID_PREFIX[src])
            else:
                j, ts, ns, meth = best
                fid = prev_ids[j]
                rows.append(dict(record_id=rec.record_id, source=src, source_key=rec.source_key, name=rec.name,
                                 food_id=fid, status="merged", method=meth, text_sim=round(ts, 4),
                                 nutrient_sim=round(ns, 4), reason=f"merged into {fid}"))
                by_record[rec.record_id] = fid
        if src == "sr28":
            _merge_sr_legacy(sources["sr_legacy"], canon_rep, rows, by_record)

    crosswalk = pd.DataFrame(rows)
    all_recs = pd.concat([sources[s].records for s in ["sr28", "sr_legacy", *PRIORITY[1:]]], ignore_index=True)
    rep = pd.DataFrame({"food_id": list(canon_rep), "record_id": list(canon_rep.values())})
    foods = rep.merge(all_recs, on="record_id", how="left")
    n_records = crosswalk.dropna(subset=["food_id"]).groupby("food_id").size().rename("n_records")
    foods = foods.merge(n_records, left_on="food_id", right_index=True, how="left")
    # SR foods get their FDC id from the SR Legacy record merged into them.
    leg = crosswalk[(crosswalk.source == "sr_legacy") & (crosswalk.status == "merged")]
    leg_fdc = dict(zip(leg.food_id, pd.to_numeric(leg.source_key)))
    foods["fdc_id"] = [fdc if pd.notna(fdc) else leg_fdc.get(fid, pd.NA) for fid, fdc in zip(foods.food_id, foods.fdc_id)]
    foods = foods[["food_id", "name", "category", "source", "sr_ndb", "fdc_id", "fndds_code", "aliases",
                   "n_records"]].astype({"fdc_id": "Int64"})

    all_nut = pd.concat([sources[s].nutrients for s in PRIORITY], ignore_index=True)
    food_nutrients = rep.merge(all_nut, on="record_id")[["food_id", "nutrient_id", "amount"]]
    food_nutrients = food_nutrients.groupby(["food_id", "nutrient_id"], as_index=False).amount.first()

    all_por = pd.concat([sources[s].portions.assign(source=s) for s in ["sr28", "sr_legacy", *PRIORITY[1:]]],
                        ignore_index=True)
    all_por["food_id"] = all_por.record_id.map(by_record)
    por = all_por.dropna(subset=["food_id", "gram_weight"])
    por = por[por.gram_weight > 0]
    por = por.drop_duplicates(subset=["food_id", "amount", "measure", "gram_weight"])
    food_portions = por[["food_id", "record_id", "source", "seq", "amount", "measure", "gram_weight"]].reset_index(drop=True)
    return DedupResult(foods, crosswalk, food_nutrients, food_portions)


def _merge_sr_legacy(legacy: SourceRecords, canon_rep: dict, rows: list, by_record: dict) -> None:
    for rec in legacy.records.itertuples(index=False):
        fid = f"sr:{rec.sr_ndb}"
        if fid in canon_rep:
            rows.append(dict(record_id=rec.record_id, source="sr_legacy", source_key=rec.source_key, name=rec.name,
                             food_id=fid, status="merged", method="same_ndb", text_sim=None, nutrient_sim=None,
                             reason=f"same NDB number as {fid}"))
            by_record[rec.record_id] = fid
        else:
            rows.append(dict(record_id=rec.record_id, source="sr_legacy", source_key=rec.source_key, name=rec.name,
                             food_id=None, status="rejected", method="", text_sim=None, nutrient_sim=None,
                             reason="not in SR28; its FDC nutrient amounts are not in the available data"))
