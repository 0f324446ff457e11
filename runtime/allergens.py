"""Allergen vocabulary and detection, shared by the recipe pipeline (labels) and the runtime (hard filters).

The nine major US allergens (FALCPA + FASTER Act: milk, egg, fish, crustacean shellfish, tree nuts, peanuts,
wheat, soybeans, sesame), plus gluten (wheat, barley, rye) and molluscs (not a US major allergen, but "shellfish"
from a user covers them: the safe reading).

The lexicon is grown from the public label-reading lists: FARE's *How to Read a Food Label* pages (milk: butter,
casein, ghee, half-and-half, lactalbumin, whey ...; egg: albumin, lysozyme, mayonnaise, meringue, surimi ...;
wheat: bulgur, durum, einkorn, emmer, farina, kamut, matzoh, seitan, semolina, spelt, triticale ...; soy:
edamame, miso, natto, shoyu, tamari, tempeh, textured vegetable protein, tofu ...; sesame: benne, gingelly,
gomasio, halvah, sesamol, sim sim, tahini ...; shellfish: barnacle, crab, crawfish, krill, lobster, prawns,
shrimp and the molluscs abalone, clams, cockle, cuttlefish, limpet, mussels, octopus, oysters, periwinkle,
scallops, snails, squid, whelk), FDA's *Questions and Answers Regarding Food Allergens (Edition 5)*, January 2025
(Table 1 tree nuts; coconut and the other delisted nuts are kept: the safe reading) and FDA's *Seafood List*
(finfish species sold in the US: grouper, perch, pollock, pompano ...). Fish species and grains that a name
hides ("grouper fillets", "pearled farro") are named here, not left to the grounding.

Detection is by name: a text *contains* an allergen when it names it (after known look-alikes such as "coconut
milk" or "nutmeg" are removed) or when it names a prepared food known to carry it ("spinach soufflé": egg, milk).
A KB food's own status (:func:`food_allergen_status`) also reads its USDA category: a food filed under
"Finfish and Shellfish Products", "Cereal Grains and Pasta", "Legumes and Legume Products", "Dairy and Egg
Products" (or the FNDDS/WWEIA "Fish", "Shellfish", "Cheese", "Processed soy products" …) is ``contains`` or
``uncertain`` for what that category implies unless its name says which member it is. A prepared, composite or
branded food cannot be proven free.
"""
from __future__ import annotations

import re

ALLERGENS = {
    "milk": r"\b(?:milks?|butter|buttermilk|butterfat|cream|creams|creamed|creamer|cheeses?|yogurts?|yoghurts?|whey|"
            r"casein|caseinates?|lactose|lactalbumin|lactoglobulin|ghee|kefir|custards?|puddings?|ice cream|gelato|"
            r"parmesan|parmigiano|reggiano|pecorino|romano|mozzarella|burrata|bocconcini|cheddar|ricotta|feta|"
            r"mascarpone|marscarpone|half-and-half|half and half|sour cream|dulce de leche|cajeta|brie|camembert|"
            r"gouda|gruy[eè]re|emmental(?:er)?|provolone|fontina|asiago|manchego|halloumi|paneer|queso|cotija|"
            r"taleggio|gorgonzola|roquefort|stilton|ch[eè]vre|neufch[aâ]tel|labneh|quark|skyr|raita|tzatziki|"
            r"b[eé]chamel|alfredo|buttercream|butterscotch|nougats?|dairy|colby|muenster|havarti|jarlsberg|raclette|"
            r"curds?|"
            r"boursin|kasseri|monterey jack|pepper ?jack|creme fraiche|crème fraîche|cr[eè]me fra[iî]che|"
            r"pesto|ovaltine|cambozola|ciliegine|comt[eé]|cool whip|crescenza|gjetost|kefalotyri|lactoferrin|"
            r"limburger|mizithra|myzithra|recaldent|scamorza|stracciatella|tagatose|montrachet)\b",
    "egg": r"\b(?:eggs?|egg whites?|yolks?|albumen|albumin|ovalbumin|lysozyme|mayonnaise|mayo|meringues?|aioli|"
           r"eggnog|hollandaise|b[eé]arnaise|souffl[eé]s?|frittatas?|quiches?|omelets?|omelettes?|custards?|"
           r"zabaglione|sabayon|pavlovas?|surimi|imitation crab|carbonara|challah|brioche|caesar|egg ?wash|livetin|"
           r"ovomucin|ovomucoid)\b",
    "fish": r"\b(?:fish(?:es)?|salmon|tuna|cod|codfish|bacalao|baccal[aà]|anchov(?:y|ies)|sardines?|halibut|tilapia|trout|"
            r"mackerel|haddock|snapper|bass|catfish|swordfish|mahi|mahimahi|flounder|sole|pollock|herring|grouper|"
            r"perch|pike|pompano|monkfish|hake|scrod|whitefish|whiting|turbot|branzino|orange roughy|arctic char|"
            r"sturgeon|bream|kippers?|gravlax|lox|eels?|unagi|carp|shad|smelts?|sablefish|barramundi|cusk|wahoo|"
            r"opah|skate|shark|marlin|yellowtail|hamachi|ahi|sashimi|katsuobushi|dashi|bottarga|colatura|garum|"
            r"taramasalata|tarama|fumet|bouillabaisse|cioppino|walleye|tilefish|porgy|dory|sprats?|pilchards?|"
            r"mullet|rockfish|lingcod|bluefish|redfish|cobia|amberjack|kingfish|fish sauce|nam pla|nuoc mam|"
            r"worcestershire|caesar|caviar|roe|bonito|surimi|imitation crab|butterfish|escolar|hoki|orata|"
            r"pissaladi[eè]re|roughy|tautog|weakfish|croakers?|sheepshead)\b",
    "crustacean_shellfish": r"\b(?:shrimps?|prawns?|crabs?|crabmeat|lobsters?|crawfish|crayfish|crawdads?|"
                            r"langoustines?|langouste|scampi|krill|barnacles?|[eé]crevisses?|tomalley|bagoong|"
                            r"crustaceans?|shellfish|seafood|cioppino|imitation crab|surimi|moreton bay bugs?)\b",
    "molluscs": r"\b(?:clams?|mussels?|oysters?|scallops?|squid|calamari|octopus|cuttlefish|snails?|escargots?|"
                r"abalone|conch|whelks?|periwinkles?|cockles?|geoduck|quahogs?|cherrystones?|littlenecks?|pismo|"
                r"limpets?|sea urchins?|uni|sea cucumbers?|mollusks?|molluscs?|shellfish|seafood|oyster sauce)\b",
    "tree_nuts": r"\b(?:almonds?|walnuts?|pecans?|cashews?|pistachios?|hazelnuts?|filberts?|macadamias?|brazil nuts?|"
                 r"pine nuts?|pignoli|pignolia|pi[nñ]ons?|pinyon|heartnuts?|chestnuts?|beechnuts?|butternuts?|"
                 r"hickory nuts?|"
                 r"ginkgo|lychee nuts?|litchi nuts?|pili nuts?|shea nuts?|pralines?|marzipan|gianduja|nutella|"
                 r"frangipane|frangelico|amaretti|nocino|baklava|romesco|dukkah|pesto|almond (?:milk|extract|flour|"
                 r"butter|paste)|coconuts?|nuts?)\b",
    "peanuts": r"\b(?:peanuts?|peanut butter|groundnuts?|ground nuts?|goobers?|monkey nuts|beer nuts|mixed nuts|"
               r"arachis|satays?|mandelonas)\b",
    "wheat": r"\b(?:wheat|flours?|breads?|breadcrumbs?|bread crumbs|crumbs|breaded|pasta|spaghetti|spaghettini|"
             r"noodles?|"
             r"couscous|semolina|farina|durum|einkorn|emmer|farro|freekeh|kamut|khorasan|spelt|triticale|"
             r"tortillas?|crackers?|biscuits?|pie crust|piecrust|puff pastry|pastry|pastries|phyllo|filo|fillo|"
             r"croutons?|bulgur|bulghur|bulgar|seitan|panko|cake mix|pancake mix|buns?|rolls?|pita|pitas|naan|lavash|"
             r"chapati|roti|paratha|bagels?|baguettes?|ciabatta|focaccia|croissants?|scones?|soy sauce|shoyu|"
             r"teriyaki|graham|cookies?|orzo|macaroni|lasagnas?|lasagne|ravioli|tortellini|tortelloni|gnocchi|"
             r"linguine|linguini|fettuccine|fettucine|fettuccini|penne|rigatoni|udon|ramen|soba|vermicelli|"
             r"capellini|angel hair|fusilli|farfalle|rotini|ziti|bucatini|pappardelle|tagliatelle|orecchiette|"
             r"cavatelli|ditalini|manicotti|cannelloni|dumplings?|wontons?|gyoza|pretzels?|cereals?|beer|muffins?|"
             r"matzo|matzoh|matzah|matza|wafers?|ladyfingers?|gingersnaps?|biscotti|bran|roux|stuffing|"
             r"shortbread|gingerbread|flatbread|cornbread|sourdough|pumpernickel|tabbouleh|tabouli|cr[eê]pes?|"
             r"pancakes?|waffles?|brownies?|tartlets?|strudel|cakes?|cupcakes?|lo mein|chow mein|"
             r"(?:pie|tart|pizza|cookie|bread|pastry|biscuit|crescent|dumpling|pasta) (?:dough|shells?|crusts?)|"
             r"wheat germ|vital wheat gluten|egg rolls?|spring rolls?|shaoxing|hsiao hsing|dough sheets?)\b",
    "soybeans": r"\b(?:soy|soya|soybeans?|soymilk|tofu|edamame|miso|tempeh|natto|soy sauce|tamari|shoyu|"
                r"soy lecithin|teriyaki|tvp|textured vegetable protein|texturi[sz]ed vegetable protein|yuba|okara|"
                r"hoisin|douchi|doenjang|gochujang|ponzu|kecap|ketjap|bean curd|black bean (?:sauce|paste)|"
                r"fermented black beans?|liquid aminos)\b",
    "sesame": r"\b(?:sesame|tahini|tahina|tehina|benne|benniseed|gingelly|gomasio|gomashio|sesamol|sim sim|halvah|"
              r"halva|halwa|za'atar|za’atar|zaatar|dukkah|duqqa|furikake|gomae|hummus|houmous|tarator|"
              r"baba gh?anou?sh|baba ghanouj|everything bagel|til (?:seeds?|oil))\b",
}
ALLERGENS["gluten"] = (ALLERGENS["wheat"][:-3] + r"|barley|rye|malt|malted|ale|lager|stout|porter|"
                       r"brewer'?s yeast|gluten)\b")
_NOT_SHARED = {
    "tools": r"\b(?:cake pans?|muffin (?:tins?|cups?|pans?|liners?)|loaf pans?|bread machine|bread knife|pizza "
             r"(?:stone|peel|pan)|cookie (?:sheets?|cutters?)|biscuit cutters?|pastry (?:bags?|brush|cutter|blender|"
             r"tips?)|cake tester|ice cream (?:maker|machine|scoop)|egg (?:cartons?|slicer)|fish spatula)\b",
}
NOT_ALLERGEN = {  # phrases that look like an allergen but are not ("coconut milk" is not dairy)
    "milk": r"\b(?:coconut|almond|soy|oat|rice|cashew|hemp) (?:milk|cream|creamer|butter|yogurt)|peanut butter|"
            r"butternut|butter beans?|butter lettuce|butterhead|cream of tartar|cream of coconut|cocoa butter|"
            r"shea butter|apple butter|pumpkin butter|fruit butter|almond butter|cashew butter|nut butter|"
            r"sunflower (?:seed )?butter|seed butter|cream soda|cream sherry|romano beans?|cr[eè]me de\b|"
            r"milk chocolate-free|bean curds?|" + _NOT_SHARED["tools"],
    "egg": r"\beggplants?\b|\begg ?plants?\b|\begg ?roll wrappers? \(egg-free\)|\begg replacer|\bflax eggs?\b|"
           + _NOT_SHARED["tools"],
    "tree_nuts": r"\b(?:nutmeg|butternut (?:squash|pumpkin|or acorn)|squash, winter, butternut|doughnuts?|donuts?|"
                 r"water chestnuts?|peanuts?|peanut butter|soy ?nuts?|tiger nuts?|nut-free)\b",
    "peanuts": r"\bpeanut-free\b",
    "wheat": r"\b(?:buckwheat|(?:sweet |glutinous )?rice flour|almond flour|coconut flour|corn tortillas?|"
             r"(?:rice|cellophane|glass|mung bean|shirataki|kelp|zucchini|sweet potato) noodles?|rice sticks?|"
             r"rice vermicelli|bean threads?|gluten-free|cornflour|corn flour|potato flour|tapioca flour|"
             r"cassava flour|sorghum flour|millet flour|teff flour|quinoa flour|arrowroot flour|oat flour|"
             r"amaranth flour|chickpea flour|garbanzo (?:bean )?flour|soy flour|nut flour|peanut flour|banana flour|"
             r"chestnut flour|rice crackers?|rice paper|rice cakes?|oat bran|rice bran|tortilla chips?|cake yeast|"
             r"yeast cakes?)\b|" + _NOT_SHARED["tools"],
    "fish": r"\b(?:fish-free|vegan worcestershire|vegetarian worcestershire|seafood seasoning|seafood rub)\b|"
            + _NOT_SHARED["tools"],
    "crustacean_shellfish": r"\b(?:seafood seasoning|seafood rub|crab boil|shrimp boil|crab ?apples?|"
                            r"(?:crab|lobster) crackers?|shrimp deveiner)\b",
    "molluscs": r"\b(?:oyster mushrooms?|oyster crackers?|oyster plant|seafood seasoning|seafood rub|"
                r"(?:oyster|clam) knife)\b",
    "soybeans": r"\bsoy-free\b|\bcoconut aminos\b",
}
NOT_ALLERGEN["gluten"] = NOT_ALLERGEN["wheat"] + r"|\b(?:ginger ale|root beer|ginger beer)\b"
_ALLERGEN_RE = {a: re.compile(p, re.IGNORECASE) for a, p in ALLERGENS.items()}
_NOT_RE = {a: re.compile(p, re.IGNORECASE) for a, p in NOT_ALLERGEN.items()}
# "nuts" with no tree nut named before it may be peanuts ("1 cup chopped nuts", "mixed nuts")
_ANY_NUT = re.compile(r"(\w+)?[\s-]*\bnuts?\b", re.IGNORECASE)
_SPECIFIC_NUT = re.compile(ALLERGENS["tree_nuts"].replace("|nuts?)", ")"), re.IGNORECASE)   # a tree nut by name
_NAMED_NUT = {"pine", "brazil", "bush", "macadamia", "cashew", "hickory", "pili", "shea", "beech", "ginkgo",
              "lychee", "litchi", "heart", "pinon", "kola", "cola", "betel", "tiger", "soy", "pistachio", "almond",
              "walnut", "pecan", "hazelnut", "filbert", "chestnut", "coconut", "candlenut", "kukui", "water"}


# Prepared and composite foods whose allergens their names do not spell out ("Cake, pound": wheat, egg, milk).
COMPOSITE_ALLERGENS = [
    (r"\b(?:cakes?|cupcakes?|cookies?|brownies?|muffins?|pancakes?|waffles?|crepes?|pastry|pastries|croissants?|"
     r"doughnuts?|donuts?|danish|eclairs?|cream puffs?|pound cake|sponge cake|ladyfingers?|french toast|brioche|"
     r"challah|cornbread|corn bread|corn muffins?|spoonbread)\b",
     {"wheat", "gluten", "egg", "milk"}),
    (r"\b(?:pies?|tarts?|pie crust|biscuits?|scones?|pizza|lasagna|stuffing|dumplings?|pot pie|quiche)\b",
     {"wheat", "gluten", "milk"}),
    (r"\b(?:mayonnaise|mayo|aioli|hollandaise|custard|meringue|eggnog|caesar dressing|carbonara|souffl[eé]s?)\b",
     {"egg"}),
    (r"\b(?:lemon|lime|orange|passion fruit|fruit) curds?\b", {"egg", "milk"}),
    (r"\b(?:chocolate|milk chocolate|fudge|caramel|toffee|nougats?|pudding|whipped topping|alfredo|bechamel|"
     r"cream sauce|ranch|tzatziki|souffl[eé]s?|creamed)\b", {"milk"}),
    (r"\b(?:pesto)\b", {"tree_nuts", "milk"}),
    (r"\b(?:hummus|halva|halvah)\b", {"sesame"}),
    (r"\b(?:caesar)\b", {"fish"}),
    (r"\bmole\b(?! ?(?:crab|crickets?))", {"tree_nuts", "peanuts", "sesame"}),
    # condiments of fixed composition: their allergens, and no others (see KNOWN_COMPOSITION)
    (r"\b(?:soy sauce|shoyu|tamari|teriyaki)\b", {"soybeans", "wheat", "gluten"}),
    (r"\b(?:fish sauce|nam pla|nuoc mam)\b", {"fish"}),
    (r"\bworcestershire\b", {"fish", "gluten"}),
    (r"\boyster sauce\b", {"molluscs", "soybeans", "wheat", "gluten"}),
    (r"\bhoisin\b", {"soybeans", "wheat", "gluten", "sesame"}),
]
# Look-alikes of the names above: "cake flour" is no cake, "pie spice" no pie.
NOT_COMPOSITE = re.compile(r"\b(?:cake (?:flour|pans?|yeast|tester|board|rack|stand|plate)|flour, white, cake|"
                           r"cupcake (?:liners?|pans?|papers?)|cookie (?:sheets?|cutters?|scoop)|"
                           r"muffin (?:tins?|cups?|pans?|liners?)|pastry (?:bags?|brush|cutter|blender|tips?|flour)|"
                           r"pie (?:pumpkins?|spice|plates?|dish|pans?|weights|filling)|pumpkin pie spice|"
                           r"tart (?:apples?|cherr\w+|pans?)|tart,|biscuit cutters?|"
                           r"pizza (?:stones?|peel|pans?|cutter)|"
                           r"cream of tartar|chocolate-free)\b", re.IGNORECASE)
_COMPOSITE_RE = [(re.compile(p, re.IGNORECASE), a) for p, a in COMPOSITE_ALLERGENS]

# Foods whose composition is fixed enough to label by name alone (soy sauce: soy, wheat; mayonnaise: egg): not
# treated as prepared, so they do not make every other allergen uncertain.
_KNOWN = (r"soy sauce|shoyu|tamari|teriyaki sauce|fish sauce|nam pla|nuoc mam|worcestershire(?: sauce)?|"
          r"oyster sauce|hoisin(?: sauce)?|mayonnaise|mayo|ketchup|catsup|mustard|tabasco|sriracha|hot sauce|"
          r"pepper sauce|mirin")
KNOWN_COMPOSITION = re.compile(rf"\b(?:{_KNOWN})\b", re.IGNORECASE)
_KNOWN_HEAD = re.compile(rf"^\W*(?:sauces?,\s*)?(?:{_KNOWN})\b", re.IGNORECASE)     # the food is the condiment
# Categories of prepared foods: even after the map above, other allergens may hide in them.
PREPARED_CATEGORY = re.compile(r"baked products|fast foods|meals, entrees|restaurant foods|snacks|baby foods|"
                               r"breakfast cereals|ready-to-eat cereal|mixed dishes|vegetable dishes|legume dishes|"
                               r"quick breads|yeast breads|"
                               r"rolls and buns|bagels and english muffins|doughnuts, sweet rolls|pancakes, waffles|"
                               r"turnovers|"
                               r"sandwiches|pizza|cakes|cookies|pies|pastries|candy|nutrition bars|cereal bars|"
                               r"frozen meals|dips|gravies|sauces|soups|salad dressings(?! and vegetable oils)|"
                               r"formula|fried rice|egg rolls|burritos|mexican mixed|fried vegetables|potato mixtures|"
                               r"coleslaw|macaroni and cheese|nachos|ramen|turnovers|smoothies|milk shakes|"
                               r"nutritional|protein and nutritional powders|pudding|ice cream|crackers|pretzels|"
                               r"chips|stir-fry|sausages|cold cuts|frankfurters|luncheon meats", re.IGNORECASE)
# single-ingredient foods whose name or category reads prepared ("Leavening agents, baking powder", "Sauce, tomato")
# (anchored at the start of the name: "Cereals, corn grits, cooked with water" is no water, "Cereals, honey nut"
# no honey)
SINGLE_INGREDIENT = re.compile(r"^(?:leavening agents|baking soda|baking powder|yeast, baker|cream of tartar|water|"
                               r"beverages, water|vinegar|tomato sauce|sauce, tomato|tomato paste|tomato products|"
                               r"applesauce|hot sauce|sauce, (?:hot|pepper)|pepper sauce|salsa|tabasco|sriracha|"
                               r"cranberry sauce|simple syrup|syrups?, (?:maple|corn|table)|maple syrup|corn syrup|"
                               r"jams?|jellies|jelly|preserves|marmalade|honey|molasses)\b", re.IGNORECASE)
# broth and stock are single foods too, unless the line or the food is the dried, cubed or instant kind
# (bouillon cubes and bases carry wheat, milk or soy fillers)
BROTH = re.compile(r"\b(?:broth|stock|consomm[eé])\b", re.IGNORECASE)
NOT_SINGLE = re.compile(r"\b(?:cubes?|cubed|granules?|granulated|powder|powdered|dry|dried|dehydrated|instant|"
                        r"base|concentrate|paste|mix|cream)\b", re.IGNORECASE)
PREPARED_NAME = re.compile(r"\b(?:candy|candies|chocolate|granola|frosting|icing|mix|ready-to-eat|frozen meal|"
                           r"entree|dressing|pesto|curry paste|bouillon|vegetarian|meatless|veggie|vegan|"
                           r"imitation|substitutes?|replacer|analog|meat extender|scrambled|omelets?|"
                           r"seasoning mix|margarine|spread|creamer|toppings?|batter|breaded|coated|stuffed|"
                           r"sauce|gravy|soup|dip|liqueur|cordial|ice creams?|gelato|frozen yogurt|frozen custard|"
                           r"sherbet)\b", re.IGNORECASE)
BRAND_SIGNAL = re.compile(r"[®™]|\b[A-Z][A-Z'’&-]{3,}\b")

# USDA categories that imply an allergen, and names that clear it: (category pattern, {allergen: clearing name
# pattern or None}, how strong). "contains": every food of the category carries it (WWEIA "Cheese"); "suggests":
# the category's foods may carry it, so a food whose name does not say which member it is stays uncertain.
_GF_GRAIN = (r"\b(?:rice|corn|maize|cornmeal|cornstarch|hominy|masa|polenta|grits|oats?|oatmeal|quinoa|millet|"
             r"amaranth|buckwheat|sorghum|teff|wild rice|arrowroot|tapioca|potato|cassava|chia|flax|sago|"
             r"popcorn)\b")
_NOT_SOY_LEGUME = (r"\b(?:beans?|lentils?|chickpeas?|garbanzos?|peas|split peas|cowpeas|black-eyed|lima|mung|"
                   r"adzuki|fava|broad beans?|lupins?|carob|pigeon peas|hummus|falafel|peanuts?|alfalfa|"
                   r"yardlong|hyacinth|winged|jicama|lentil)\b")
_NOT_PEANUT_LEGUME = _NOT_SOY_LEGUME.replace("|peanuts?", "") + r"|\b(?:soy|soybeans?|tofu|tempeh|miso|natto|soymilk)\b"
_SEED = (r"\b(?:sunflower|pumpkin|squash|flax|flaxseed|chia|hemp|poppy|watermelon|cottonseed|safflower|lotus|"
         r"breadfruit|sisymbrium|seeds?)\b")
_BAKED_CLEAR = r"\b(?:gluten-free|rice cakes?|rice crackers?)\b"
CATEGORY_ALLERGENS = [
    (r"^finfish and shellfish products$|^seafood", "suggests",
     {"fish": None, "crustacean_shellfish": None, "molluscs": None}),
    (r"^fish$", "contains", {"fish": None}),
    (r"^shellfish$", "suggests", {"crustacean_shellfish": None, "molluscs": None}),
    (r"^cereal grains and pasta$|^pasta, noodles, cooked grains$|^breakfast cereals$|^grits and other cooked "
     r"cereals$|^oatmeal$|^ready-to-eat cereal|^tortillas$|^rice$", "suggests",
     {"wheat": _GF_GRAIN, "gluten": _GF_GRAIN}),
    (r"^legumes and legume products$|^beans, peas, legumes$|^bean, pea, legume dishes$", "suggests",
     {"soybeans": _NOT_SOY_LEGUME, "peanuts": _NOT_PEANUT_LEGUME}),
    (r"^dairy and egg products$", "suggests", {"milk": None, "egg": None}),
    (r"^cheese$|^milk, |^flavored milk|^yogurt|^cottage/ricotta|^cream cheese|^ice cream|^milk shakes|"
     r"^cream and cream substitutes$", "contains", {"milk": None}),
    (r"^eggs and omelets$", "contains", {"egg": None}),
    (r"^nut and seed products$|^nuts and seeds$", "suggests",
     {"tree_nuts": _SEED, "peanuts": _SEED, "sesame": r"\b(?:sunflower|pumpkin|squash|flax|flaxseed|chia|hemp|"
                                                         r"poppy|watermelon|cottonseed|safflower|lotus)\b"}),
    (r"^milk substitutes$|^plant-based milk$|^plant-based yogurt$", "suggests",
     {"soybeans": r"\b(?:almond|rice|oat|coconut|cashew|hemp)\b", "tree_nuts": r"\b(?:soy|soymilk|rice|oat|hemp)\b"}),
    (r"^processed soy products$|^soy and meat-alternative products$|^stir-fry and soy-based sauce mixtures$",
     "contains", {"soybeans": None}),
    (r"^soy-based condiments$", "suggests", {"soybeans": r"\b(?:fish sauce|oyster sauce)\b"}),
    (r"^yeast breads$|^rolls and buns$|^bagels and english muffins$|^crackers, excludes saltines$|"
     r"^saltine crackers$|^cakes and pies$|^cookies and brownies$|^doughnuts, sweet rolls, pastries$|"
     r"^biscuits, muffins, quick breads$|^pancakes, waffles, french toast$|^turnovers and other grain-based items$|"
     r"^pasta mixed dishes|^macaroni and cheese$|^pretzels/snack mix$|^baked products$", "suggests",
     {"wheat": _BAKED_CLEAR, "gluten": _BAKED_CLEAR}),
    (r"^beer$", "contains", {"gluten": None}),
]
_CATEGORY_RE = [(re.compile(p, re.IGNORECASE), how, {a: re.compile(c, re.IGNORECASE) if c else None
                                                     for a, c in rules.items()})
                for p, how, rules in CATEGORY_ALLERGENS]


def composite_allergens(name: str) -> set[str]:
    """Allergens implied by a prepared food's name ("Cake, pound" -> wheat, gluten, egg, milk)."""
    found: set[str] = set()
    text = NOT_COMPOSITE.sub(" ", name or "")
    for rx, allergens in _COMPOSITE_RE:
        if rx.search(text):
            found |= allergens
    return found


def is_prepared(raw: str, food_name: str, category: str) -> bool:
    """A prepared, composite or branded food: its full ingredient list is unknown here.

    Foods of known composition (:data:`KNOWN_COMPOSITION`: soy sauce, mayonnaise, mustard …) are not, unless
    something else in the name says prepared ("Salad dressing, mayonnaise type")."""
    if BRAND_SIGNAL.search(raw or ""):
        return True
    if SINGLE_INGREDIENT.search(food_name or ""):
        return False
    if BROTH.search(food_name or "") and not NOT_SINGLE.search(f"{raw} {food_name}"):
        return False
    known = bool(_KNOWN_HEAD.match(food_name or ""))       # the condiment itself, not a dish made with it
    name = KNOWN_COMPOSITION.sub(" ", food_name or "")
    if known:
        name = re.sub(r"\b(?:sauces?|ready-to-serve|bottled|prepared)\b", " ", name, flags=re.IGNORECASE)
    line = KNOWN_COMPOSITION.sub(" ", raw or "")
    return bool((not known and PREPARED_CATEGORY.search(category or "")) or PREPARED_NAME.search(name)
                or composite_allergens(name) or composite_allergens(line))


def line_allergens(text: str, only: set[str] | None = None) -> set[str]:
    """Allergens a line's text (raw line or grounded food name) names, after removing known look-alikes;
    ``only`` restricts the search to those allergens (a long text checked for the few still in question)."""
    found = set()
    text = text or ""
    wanted = set(_ALLERGEN_RE) if only is None else set(only) | ({"tree_nuts"} if "peanuts" in only else set())
    for a, rx in _ALLERGEN_RE.items():
        if a not in wanted:
            continue
        t = _NOT_RE[a].sub(" ", text) if a in _NOT_RE else text
        if rx.search(t):
            found.add(a)
    if only is not None and "peanuts" not in only:
        return found & set(only)
    if "tree_nuts" in found and "peanuts" not in found:
        t = _NOT_RE["tree_nuts"].sub(" ", text)
        for m in _ANY_NUT.finditer(t) if not _SPECIFIC_NUT.search(t) else ():
            before = (m.group(1) or "").lower().rstrip("s")
            if before not in _NAMED_NUT and before not in {"pea", "peanut"}:
                found.add("peanuts")
                break
    return found if only is None else found & set(only)


def category_allergens(name: str, category: str) -> tuple[set[str], set[str]]:
    """(contains, uncertain) implied by a food's USDA/FNDDS category that its name does not settle."""
    contains: set[str] = set()
    uncertain: set[str] = set()
    if SINGLE_INGREDIENT.search(name or ""):          # baking soda under "Baked Products" is no baked product
        return contains, uncertain
    named = line_allergens(name)
    for rx, how, rules in _CATEGORY_RE:
        if not rx.search(category or ""):
            continue
        for a, clears in rules.items():
            if a in named:
                continue
            if how == "contains":
                contains.add(a)
            elif not (named & set(rules)) and not (clears is not None and clears.search(name or "")):
                uncertain.add(a)
    return contains, uncertain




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
    """Per allergen, ``contains`` / ``uncertain`` / ``free`` for one KB food from its name and its category.

    The name's allergens and those its USDA category implies are ``contains``; what the category suggests but the
    name does not settle ("Vegetarian fillets" under legumes: soy) is ``uncertain``; a prepared food (mixed
    dishes, baked products, fast foods, branded items …) is ``uncertain`` for every allergen its name does not
    already show, so an allergic user is never offered it."""
    contains = line_allergens(name) | composite_allergens(name)
    cat_contains, cat_uncertain = category_allergens(name, category)
    contains |= cat_contains
    prepared = is_prepared(name, name, category)
    return {a: "contains" if a in contains else "uncertain" if prepared or a in cat_uncertain else "free"
            for a in ALLERGENS}
