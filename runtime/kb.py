"""Read-only access to the materialized knowledge base (``kb.duckdb``)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import duckdb

from runtime.config import HomeLayout, MissingInputError

MACROS = {"energy_kcal": 1008, "protein_g": 1003, "fat_g": 1004, "carb_g": 1005}


@dataclass
class Portion:
    measure: str
    amount: float
    gram_weight: float
    source: str


@dataclass
class FoodRecord:
    """A canonical food with its per-100 g macros, source ids and household portions."""

    food_id: str
    name: str
    source: str
    category: str
    sr_ndb: str | None
    fdc_id: int | None
    fndds_code: str | None
    energy_kcal: float
    protein_g: float
    fat_g: float
    carb_g: float
    portions: list[Portion] = field(default_factory=list)

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("food_id", "name", "source", "category", "sr_ndb", "fdc_id", "fndds_code",
                                           "energy_kcal", "protein_g", "fat_g", "carb_g")}
        d["portions"] = [p.__dict__ for p in self.portions]
        return d


def kb_checksum(kb_path) -> str:
    """A cheap identity of the knowledge base content: hash of its build time and food count. Indexes built
    from a KB record it, so the runtime can tell a stale index from a current one."""
    import hashlib

    with duckdb.connect(str(kb_path), read_only=True) as con:
        built = con.execute("select value from build_info where key='built_at'").fetchone()[0]
        n = con.execute("select count(*) from foods").fetchone()[0]
    return hashlib.sha256(f"{built}:{n}".encode()).hexdigest()[:16]


class KnowledgeBase:
    """Opens ``kb.duckdb`` read-only; fails with what to materialize when it is absent."""

    def __init__(self, path: Path | None = None) -> None:
        self.path = Path(path) if path else HomeLayout.default().kb_path
        if not self.path.exists():
            raise MissingInputError(f"Knowledge base {self.path} not found: materialize it with `make run` "
                                    "(or `dagster asset materialize -m pipelines.definitions --select knowledge_base`).")
        self.con = duckdb.connect(str(self.path), read_only=True)

    def close(self) -> None:
        self.con.close()

    def foods(self, food_ids: list[str]) -> list[FoodRecord]:
        """Records for ``food_ids``, in the given order (unknown ids are skipped)."""
        if not food_ids:
            return []
        pivot = ", ".join(f"max(n.amount) filter (where n.nutrient_id = {nid}) as {k}" for k, nid in MACROS.items())
        rows = self.con.execute(f"""
            select f.food_id, f.name, f.source, f.category, f.sr_ndb, f.fdc_id, f.fndds_code, {pivot}
            from foods f join food_nutrients n using (food_id)
            where f.food_id in (select unnest(?)) group by all""", [food_ids]).fetchall()
        por = self.con.execute("""select food_id, measure, amount, gram_weight, source from food_portions
            where food_id in (select unnest(?)) order by food_id, source, seq""", [food_ids]).fetchall()
        portions: dict[str, list[Portion]] = {}
        for fid, measure, amount, grams, src in por:
            portions.setdefault(fid, []).append(Portion(measure, float(amount) if amount is not None else 1.0,
                                                        float(grams), src))
        by_id = {r[0]: FoodRecord(*r[:7], *[float(x) if x is not None else 0.0 for x in r[7:]],
                                  portions=portions.get(r[0], [])) for r in rows}
        return [by_id[f] for f in food_ids if f in by_id]
