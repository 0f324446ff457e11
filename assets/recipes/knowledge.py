"""The recipe knowledge build, start to end: corpus -> parsed, grounded lines -> nutrition, tags, allergens ->
checks and validation figures -> ``recipes.duckdb``. The ``recipe_knowledge`` asset calls :func:`build_recipe_knowledge`."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from assets.build_cache import GroundingCache
from assets.progress import Log, Phases
from assets.recipes.allergens import allergen_validation, recipe_allergens
from assets.recipes.checks import recipe_checks
from assets.recipes.corpus import load_corpus, parse_lines
from assets.recipes.grounding import ground_lines
from assets.recipes.nutrition import epicurious_validation, recipe_nutrition, recipe_servings
from assets.recipes.store import write_recipe_db
from assets.recipes.tags import build_tags


@dataclass
class RecipeKnowledge:
    """What a build reports: headline figures, the 20 worst Epicurious disagreements, a markdown preview."""

    figures: dict[str, float]
    worst_20: list[dict]
    preview: str


def build_recipe_knowledge(data_dir: Path, grounder, db_path: Path, limit: int | None = None,
                           progress: bool = False, log: Log | None = None,
                           grounding_cache: GroundingCache | bool = True) -> RecipeKnowledge:
    """Build every recipe table from the corpus in ``data_dir`` with ``grounder`` and write ``db_path``.

    ``limit`` keeps the first N recipes; ``progress`` shows tqdm bars; ``log`` receives progress lines.
    ``grounding_cache``: ``True`` matches each phrase once per grounding context through the cache under the
    grounder's project home, ``False`` matches every phrase, or pass a cache."""
    phase = Phases("recipe_knowledge", log)
    with phase("corpus read and lines parsed"):
        recipes, lines = load_corpus(data_dir, limit)
        lines = parse_lines(lines)
    cache = GroundingCache.for_home(grounder.catalog.layout.root) if grounding_cache is True else \
        (grounding_cache or None)
    with phase("lines grounded"):
        lines = ground_lines(lines, grounder, progress=progress, log=log, cache=cache)
    with phase("nutrition"):
        nutrition = recipe_nutrition(recipes, lines, grounder)
    with phase("tags"):
        tags, tag_metrics = build_tags(recipes, lines, data_dir)
    with phase("servings"):
        nutrition, servings_metrics = recipe_servings(nutrition, recipes, lines, tags, data_dir,
                                                      grounder.catalog.nutrient_keys)
    with phase("allergens"):
        allergens = recipe_allergens(lines, grounder.catalog, recipes)
    with phase("checks and validation"):
        checks = recipe_checks(lines, nutrition)
        validation = epicurious_validation(nutrition, data_dir)
        allergen_metrics = allergen_validation(allergens, recipes, lines)
    with phase("database written"):
        write_recipe_db(db_path, recipes, lines, nutrition, tags, allergens)
    figures = {**{k: v for k, v in validation.items() if k != "worst_20"}, **tag_metrics, **allergen_metrics,
               **servings_metrics,
               **{k: v[1] for k, v in checks.items()}, "recipes": len(recipes), "ingredient_lines": len(lines),
               "servings_stated_share": float((nutrition.servings_method == "stated").mean()),
               **{f"seconds_{k.split()[0]}": v for k, v in phase.seconds.items()}}
    preview = nutrition.head(5)[["recipe_id", "servings", "energy_kcal_per_serving"]].to_markdown(index=False)
    return RecipeKnowledge(figures, validation["worst_20"], preview)
