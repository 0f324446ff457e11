"""The request context: built once per request, read by every stage.

It carries the loaded catalogs, the text encoder, α of the hybrid primitive, the user's constraints
(stored and per request, merged) and what the home has, so no stage takes them as loose arguments.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from runtime.catalog import FoodCatalog
from runtime.filters import (FOOD_LOW_SODIUM_MG_100G, FOOD_LOW_SODIUM_MG_SERVING, FOOD_LOW_SUGAR_G_100G, Constraints,
                             hard_filter, without_dislikes)
from runtime.recipe_catalog import RecipeCatalog
from runtime.text_encoder import TextEncoder


@dataclass
class RequestContext:
    """Everything a stage needs besides its own inputs."""

    foods: FoodCatalog
    recipes: RecipeCatalog | None
    encoder: TextEncoder
    alpha: float
    cons: Constraints = field(default_factory=Constraints)
    available: set[str] = field(default_factory=set)      # food ids present in the home
    emphasis: list[str] = field(default_factory=list)     # "high-protein", "light", …
    from_home: bool = False                               # the request asks for what the home has
    wanted: list[str] = field(default_factory=list)       # ingredients the ask names
    eaten_families: set[int] = field(default_factory=set)  # food families eaten today (Stage 2 suggests others)
    eaten_rows: list[int] = field(default_factory=list)   # food rows eaten today (Stage 2 and 4 complement them)
    eaten_group_grams: np.ndarray | None = None           # grams per MyPlate group eaten today (the plate term)
    variety_seed: int | None = None                       # near-ties drawn with this seed (None: plain order)

    def allowed_foods(self) -> np.ndarray:
        """Foods that pass the hard filter and name no disliked word (Stages 2 and 3)."""
        f = self.foods
        c = f.col
        ok = hard_filter(f.allergen, f.meat, f.fish, f.animal, f.per100[:, c["sodium_mg"]], f.per100[:, c["sugars_g"]],
                         self.cons, FOOD_LOW_SODIUM_MG_100G, FOOD_LOW_SUGAR_G_100G)
        if "low_sodium" in self.cons.restrictions:
            ok &= f.per100[:, c["sodium_mg"]] * f.serving_grams / 100.0 <= FOOD_LOW_SODIUM_MG_SERVING
        return ok & without_dislikes(f.names, f.allergen, self.cons.dislikes, f.meat)

    def preference_row(self) -> np.ndarray:
        """``p = chosen/offered`` per food (0.5 where never offered)."""
        pref = np.full(len(self.foods.ids), 0.5)
        for fid, p in self.cons.preference.items():
            if fid in self.foods.pos:
                pref[self.foods.pos[fid]] = p
        return pref
