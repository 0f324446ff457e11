"""Allergen vocabulary and detection, shared by the recipe pipeline (labels) and the runtime (hard filters).

The nine major US allergens (FALCPA + FASTER Act: milk, egg, fish, crustacean shellfish, tree nuts, peanuts,
wheat, soybeans, sesame) plus gluten (wheat, barley, rye). Detection is by name: a text *contains* an allergen
when it names it (after known look-alikes such as "coconut milk" or "nutmeg" are removed) or when it names a
prepared food known to carry it. A prepared, composite or branded food cannot be proven free.
"""
from __future__ import annotations

import re

ALLERGENS = {
    "milk": r"\b(?:milk|butter|cream|cheese|yogurt|yoghurt|whey|casein|ghee|buttermilk|kefir|custard|ice cream|"
            r"parmesan|mozzarella|cheddar|ricotta|feta|mascarpone|half-and-half|half and half|sour cream|dulce de leche|"
            r"brie|gouda|gruyere|provolone|queso|paneer|creme fraiche|crème fraîche)\b",
    "egg": r"\b(?:eggs?|egg whites?|yolks?|mayonnaise|mayo|meringue|aioli|eggnog)\b",
    "fish": r"\b(?:fish|salmon|tuna|cod|anchov(?:y|ies)|sardines?|halibut|tilapia|trout|mackerel|haddock|snapper|"
            r"bass|catfish|swordfish|mahi|flounder|sole|pollock|herring|fish sauce|worcestershire|caviar|roe|bonito)\b",
    "crustacean_shellfish": r"\b(?:shrimp|prawns?|crab|lobster|crawfish|crayfish|langoustines?|scampi)\b",
    # molluscs are not a US major allergen, but "shellfish" from a user covers them (the safe reading)
    "molluscs": r"\b(?:clams?|mussels?|oysters?|scallops?|squid|calamari|octopus|cuttlefish|snails?|escargots?|"
                r"abalone|conch|whelks?|periwinkles?|cockles?|geoduck|quahogs?|oyster sauce)\b",
    "tree_nuts": r"\b(?:almonds?|walnuts?|pecans?|cashews?|pistachios?|hazelnuts?|macadamias?|brazil nuts?|"
                 r"pine nuts?|chestnuts?|praline|marzipan|nutella|almond (?:milk|extract|flour|butter)|coconut|nuts?)\b",
    "peanuts": r"\b(?:peanuts?|peanut butter|groundnuts?)\b",
    "wheat": r"\b(?:wheat|flour|bread|breadcrumbs?|bread crumbs|pasta|spaghetti|noodles?|couscous|semolina|farina|"
             r"tortillas?|crackers?|biscuits?|pie crust|puff pastry|phyllo|filo|croutons?|bulgur|seitan|panko|"
             r"cake mix|pancake mix|buns?|rolls?|pita|bagels?|soy sauce|graham|cookies?|orzo|macaroni|lasagna|"
             r"ravioli|gnocchi|dumplings?|wonton|pretzels?|cereal|beer|muffins?)\b",
    "soybeans": r"\b(?:soy|soya|soybeans?|tofu|edamame|miso|tempeh|soy sauce|tamari|shoyu|soy lecithin|teriyaki)\b",
    "sesame": r"\b(?:sesame|tahini|halvah|halva|za'atar|zaatar|gomasio)\b",
}
ALLERGENS["gluten"] = ALLERGENS["wheat"][:-3] + r"|barley|rye|malt|spelt|farro|triticale|kamut)\b"
NOT_ALLERGEN = {  # phrases that look like an allergen but are not ("coconut milk" is not dairy)
    "milk": r"\b(?:coconut|almond|soy|oat|rice|cashew|hemp) (?:milk|cream|butter|yogurt)|peanut butter|"
            r"butternut|butter beans?|cream of tartar|cocoa butter|apple butter|almond butter|cashew butter|nut butter|"
            r"ice cream maker|milk chocolate-free",
    "egg": r"\beggplants?\b|\begg ?roll wrappers? \(egg-free\)",
    "tree_nuts": r"\b(?:nutmeg|butternut|doughnuts?|donuts?|water chestnuts?|peanuts?|peanut butter|coconut water)\b",
    "wheat": r"\b(?:buckwheat|rice flour|almond flour|coconut flour|corn tortillas?|rice noodles?|gluten-free|"
             r"cornbread|cornflour|corn flour|potato flour|tapioca flour|chickpea flour|rice crackers?)\b",
    "gluten": r"\b(?:buckwheat|rice flour|almond flour|coconut flour|corn tortillas?|rice noodles?|gluten-free|"
              r"cornflour|corn flour|potato flour|tapioca flour|chickpea flour|rice crackers?)\b",
    "fish": r"\b(?:fish-free|vegan worcestershire)\b",
    "soybeans": r"\bsoy-free\b",
}
_ALLERGEN_RE = {a: re.compile(p, re.IGNORECASE) for a, p in ALLERGENS.items()}
_NOT_RE = {a: re.compile(p, re.IGNORECASE) for a, p in NOT_ALLERGEN.items()}


# Prepared and composite foods whose allergens their names do not spell out ("Cake, pound": wheat, egg, milk).
COMPOSITE_ALLERGENS = [
    (r"\b(?:cakes?|cupcakes?|cookies?|brownies?|muffins?|pancakes?|waffles?|crepes?|pastry|pastries|croissants?|"
     r"doughnuts?|donuts?|danish|eclairs?|cream puffs?|pound cake|sponge|ladyfingers?|french toast|brioche|challah)\b",
     {"wheat", "gluten", "egg", "milk"}),
    (r"\b(?:pies?|tarts?|pie crust|biscuits?|scones?|pizza|lasagna|stuffing|dumplings?|pot pie|quiche)\b",
     {"wheat", "gluten", "milk"}),
    (r"\b(?:mayonnaise|aioli|hollandaise|custard|meringue|eggnog|caesar dressing|carbonara)\b", {"egg"}),
    (r"\b(?:chocolate|milk chocolate|fudge|caramel|toffee|nougat|pudding|whipped topping|alfredo|bechamel|"
     r"cream sauce|ranch|tzatziki)\b", {"milk"}),
    (r"\b(?:teriyaki|hoisin|miso|tofu|edamame)\b", {"soybeans"}),
    (r"\b(?:pesto)\b", {"tree_nuts", "milk"}),
    (r"\b(?:hummus|tahini|halva)\b", {"sesame"}),
    (r"\b(?:worcestershire|caesar|fish sauce)\b", {"fish"}),
]
_COMPOSITE_RE = [(re.compile(p, re.IGNORECASE), a) for p, a in COMPOSITE_ALLERGENS]
# Categories of prepared foods: even after the map above, other allergens may hide in them.
PREPARED_CATEGORY = re.compile(r"baked products|fast foods|meals, entrees|restaurant foods|snacks|baby foods|"
                               r"breakfast cereals|mixed dishes|sandwiches|pizza|cakes|cookies|pies|pastries|candy|"
                               r"nutrition bars|cereal bars|frozen meals|dips|salad dressings(?! and vegetable oils)|"
                               r"formula", re.IGNORECASE)
SINGLE_INGREDIENT = re.compile(r"\b(?:leavening|baking soda|baking powder|yeast|cream of tartar)\b", re.IGNORECASE)
PREPARED_NAME = re.compile(r"\b(?:candy|candies|chocolate|granola|frosting|icing|mix|ready-to-eat|frozen meal|"
                           r"entree|dressing|pesto|curry paste|bouillon)\b", re.IGNORECASE)
BRAND_SIGNAL = re.compile(r"[®™]|\b[A-Z][A-Z'’&-]{3,}\b")


def composite_allergens(name: str) -> set[str]:
    """Allergens implied by a prepared food's name ("Cake, pound" -> wheat, gluten, egg, milk)."""
    found: set[str] = set()
    for rx, allergens in _COMPOSITE_RE:
        if rx.search(name or ""):
            found |= allergens
    return found


def is_prepared(raw: str, food_name: str, category: str) -> bool:
    """A prepared, composite or branded food: its full ingredient list is unknown here."""
    if SINGLE_INGREDIENT.search(food_name or ""):
        return False
    return bool(PREPARED_CATEGORY.search(category or "") or BRAND_SIGNAL.search(raw or "")
                or PREPARED_NAME.search(food_name or "") or composite_allergens(food_name) or composite_allergens(raw))


def line_allergens(text: str) -> set[str]:
    """Allergens a line's text (raw line or grounded food name) names, after removing known look-alikes."""
    found = set()
    for a, rx in _ALLERGEN_RE.items():
        t = _NOT_RE[a].sub(" ", text) if a in _NOT_RE else text
        if rx.search(t):
            found.add(a)
    return found




# What users type -> canonical allergen keys. "nuts" covers both tree nuts and peanuts (the safe reading).
ALIASES = {
    "milk": {"milk"}, "dairy": {"milk"}, "lactose": {"milk"}, "cheese": {"milk"},
    "egg": {"egg"}, "eggs": {"egg"},
    "fish": {"fish"},
    "shellfish": {"crustacean_shellfish", "molluscs"}, "crustacean": {"crustacean_shellfish"},
    "shrimp": {"crustacean_shellfish"}, "molluscs": {"molluscs"}, "mollusc": {"molluscs"}, "mollusk": {"molluscs"},
    "mollusks": {"molluscs"}, "seafood": {"crustacean_shellfish", "molluscs", "fish"},
    "crustacean_shellfish": {"crustacean_shellfish"},
    "tree_nuts": {"tree_nuts"}, "tree nuts": {"tree_nuts"}, "tree nut": {"tree_nuts"}, "tree-nut": {"tree_nuts"},
    "nuts": {"tree_nuts", "peanuts"}, "nut": {"tree_nuts", "peanuts"},
    "peanut": {"peanuts"}, "peanuts": {"peanuts"},
    "wheat": {"wheat"}, "gluten": {"gluten"}, "celiac": {"gluten"}, "coeliac": {"gluten"},
    "soy": {"soybeans"}, "soya": {"soybeans"}, "soybean": {"soybeans"}, "soybeans": {"soybeans"},
    "sesame": {"sesame"},
}


def normalize_allergies(names) -> set[str]:
    """Map user allergy names to allergen keys; ``ValueError`` naming an unknown one (never silently ignored)."""
    out: set[str] = set()
    for raw in names or []:
        key = str(raw).strip().lower().replace("-", " ")
        if key in ("", "none"):
            continue
        hit = ALIASES.get(key) or ALIASES.get(key.replace(" ", "_")) or ALIASES.get(key.rstrip("s"))
        if not hit:
            raise ValueError(f"Unknown allergy {raw!r}; known: {', '.join(sorted(ALIASES))}")
        out |= hit
    return out


def food_allergen_status(name: str, category: str) -> dict[str, str]:
    """Per allergen, ``contains`` / ``uncertain`` / ``free`` for one KB food from its name and category.

    A prepared food (mixed dishes, baked products, fast foods, branded items …) is ``uncertain`` for every
    allergen its name does not already show, so an allergic user is never offered it."""
    contains = line_allergens(name) | composite_allergens(name)
    uncertain = is_prepared(name, name, category)
    return {a: "contains" if a in contains else "uncertain" if uncertain else "free" for a in ALLERGENS}
