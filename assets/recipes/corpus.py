"""The recipe corpus as two tables: recipes and their ingredient lines, each line parsed."""
from __future__ import annotations

import gzip
import json
from pathlib import Path

import pandas as pd

from assets.recipes.lines import parse_line
from runtime.config import MissingInputError

CORPUS = "recipes/dpapathanasiou_recipes.jsonl.gz"


def load_corpus(data_dir: Path, limit: int | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``recipes`` (id, title, source, url, directions, tags) and ``recipe_ingredient_lines`` (id, position, raw)."""
    path = data_dir / CORPUS
    if not path.exists():
        raise MissingInputError(f"Missing input file {path}: the recipe corpus (see recipes/PROVENANCE.md).")
    recs, lines = [], []
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        for i, line in enumerate(fh):
            if limit is not None and i >= limit:
                break
            r = json.loads(line)
            recs.append({"recipe_id": r["id"], "title": r["title"], "source": r["source"], "url": r["url"],
                         "directions": "\n".join(r.get("directions") or []), "site_tags": r.get("tags") or []})
            for pos, raw in enumerate(r.get("ingredients") or []):
                lines.append({"recipe_id": r["id"], "position": pos, "raw": raw})
    return pd.DataFrame(recs), pd.DataFrame(lines)


def parse_lines(lines: pd.DataFrame) -> pd.DataFrame:
    """Add the parse of every raw line."""
    parsed = pd.DataFrame([parse_line(x).to_dict() for x in lines.raw])
    return pd.concat([lines.reset_index(drop=True), parsed.drop(columns=["raw"])], axis=1)
