"""Words of other cuisines for Stage 1: aliases into the knowledge base's vocabulary, dishes as ingredients.

USDA names foods in American English ("corn", "peanuts", "eggplant", "cookies"), while meals written in or
about other countries say "maize", "groundnuts", "brinjal", "biscuits", and name dishes ("ugali", "congee",
"dhal") that the knowledge base has no single food for. Three tables close part of that gap:

* :data:`ALIASES`: a word or phrase of another cuisine or of British/Commonwealth English → the words USDA
  uses for the same food. The rewritten phrase is what Stage 1 encodes and re-ranks on.
* :data:`DISHES`: composite dishes → a standard recipe as ingredient phrases with mass shares, used only when
  no food of the knowledge-base setting names the dish itself (the full KB's FNDDS has many of these
  dishes; SR Legacy and Foundation have almost none). Shares are typical home recipes (e.g. stiff maize
  porridge: about one part flour to two of water, so a third of the cooked mass is flour), except the two
  maize porridges whose shares are read from the dev split's item breakdown (said at the entries).
* :data:`PORTION_WORDS`: household measures of those cuisines, in grams or millilitres each.

Every entry was written from the dev split's meals and general culinary knowledge, so dev figures
measured with them are tuned figures.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

# (pattern, replacement): applied in order, whole words, case-insensitive
ALIASES: list[tuple[str, str]] = [
    # a food said to be both raw and cooked ("raw boiled egg", "raw maize flour boiled") was bought raw and eaten
    # cooked: the cooked state is the food (the encoder had read "raw boiled egg" as a raw yolk)
    (r"raw (?=(?:[\w'-]+ )*(?:boiled|cooked|fried|roasted|steamed|grilled|stewed|baked)\b)", ""),
    # "cow's milk", "cow milk yogurt": USDA names a dairy food by its animal only when it is not a cow
    (r"cow'?s?'? (?=(?:milk|curd|yogh?urt|cheese|ghee|butter)\b)", ""),
    # milk named by how it was kept or heated is whole milk as the survey tables list it ("boiled milk" had been
    # human milk)
    (r"^(?:boiled|not boiled|unboiled|fresh|raw|warm|hot|heated|pasteuri[sz]ed|uht|full[- ]cream)(?: whole)? milk$",
     "milk, whole"),
    (r"^(?:boiled|not boiled|unboiled|fresh|raw|warm|hot|heated)(?: whole)? goat'?s? milk$",
     "milk, goat, fluid, with added vitamin d"),
    (r"chapp?att?is?|chapathis?|phulkas?", "chapati or roti bread"),
    (r"rotis?(?! canai)", "chapati or roti bread"),
    (r"parathas?|parottas?|roti canai", "paratha bread"),
    (r"maize meal|mealie meal|maize flour", "corn flour"),
    (r"maize grains?|maize", "corn"),
    (r"groundnuts?", "peanuts"),
    (r"sweetpotato(?:es)?", "sweet potato"),
    (r"brinjals?|aubergines?", "eggplant"),
    (r"courgettes?", "zucchini"),
    (r"capsicums?", "sweet peppers"),
    (r"lad(?:y|ies)'?s? fingers?|bhindi", "okra"),
    (r"beetroots?", "beets"),
    (r"spring onions?", "onions, spring or scallions"),
    (r"coriander leaves|fresh coriander", "coriander (cilantro) leaves"),
    (r"prawns?", "shrimp"),
    (r"minced meat|mince", "ground beef"),
    # American shorthand the SR Legacy names spell out
    (r"(?:diet|sugar[- ]free|zero[- ]sugar|no[- ]sugar) (?:pepper(?:-type)? |vanilla |cherry |lemon |lime )?"
     r"(?:colas?|cokes?|pepsi|sodas?|soft drinks?)",
     "diet soft drink, carbonated beverage, low calorie, cola or pepper-type"),
    (r"pepper(?:-type)? (?:soft drinks?|sodas?)|dr\.? ?pepper", "pepper-type soft drink"),
    (r"whole milk", "milk, whole, 3.25% milkfat"),
    (r"(?<!honey )(?<!hot )mustard(?! greens| seeds?| oil| sauce| powder| spinach| dressing)", "mustard, prepared, yellow"),
    (r"crisps", "potato chips"),
    # soybean curd is tofu; Indian curd is set whole-milk yogurt (a "soybean curd" had been a yogurt)
    (r"(?:soy ?bean|soya?|bean) curd", "soybean curd"),
    (r"(?<!cheese )(?<!bean )curd", "yogurt, plain, whole milk"),
    (r"dh?als?|dh?aal", "lentils, cooked"),
    (r"red gram|pigeon peas?|toor|arhar", "pigeon peas"),
    (r"bengal gram|chana|garbanzos?", "chickpeas"),
    (r"green gram|moong|mung", "mung beans"),
    (r"black gram|urad", "mung beans"),
    (r"cassava roots?|manioc|yuca", "cassava"),
    (r"cocoyams?|eddoes?|dasheen", "taro"),
    (r"irish potato(?:es)?", "potatoes"),
    (r"kale leaves|sukuma wiki|sukuma", "kale"),
    (r"amaranth leaves|callaloo", "amaranth leaves"),
    (r"pumpkin leaves|sweet ?potato leaves|cassava leaves|rape leaves|bean leaves", "leaves, cooked greens"),
    (r"paw ?paws?", "papaya"),
    (r"soursop", "soursop"),
    (r"tinned", "canned"),
    (r"baguettes?(?: bread)?|french loaf", "bread, french or vienna"),
    (r"white rolls?|bread rolls?|buns?(?= of bread)", "rolls, dinner, plain"),
    (r"unleavened (?:corn )?bread(?: made (?:from|with) corn)?", "tortillas, corn"),
    (r"donuts?", "doughnuts"),
    (r"coca[ -]cola|coke|cola[- ]type drinks?|cola drinks?|^carbonated colas?$", "carbonated beverage, cola"),
    (r"sticky rice|glutinous rice", "rice, white, glutinous, cooked"),
    (r"roasted corn|roasted maize|corn on the cob|green maize|green corn", "corn, sweet, yellow, cooked"),
    # maize eaten as a grain, boiled or grilled, is cooked corn, not the dry grain ("boiled white maize")
    (r"(?:boiled|grilled|fresh(?: grilled)?|grilled fresh) (?:white |yellow )?corn(?: grains?)?"
     r"(?! flour| meal| porridge| bread| grits)", "corn, sweet, yellow, cooked"),
    (r"^(?:boiled |cooked )?(?:white |yellow )?(?:corn |hominy )?grits$", "grits, cooked, corn or hominy"),
    (r"sultanas?", "raisins"),
    (r"(?<!sweetened )(?:tap water|mineral water|spring water|drinking water|plain water|boiled water)", "water, tap"),
    (r"unsweetened (?:bottled )?water|plain bottled water|still water|"
     r"bottled (?!flavou?red |sweetened |vitamin )(?:[\w-]+ )?(?:mineral )?water", "water, bottled, generic"),
    # plain fruit juice is juice, not a fruit drink; a white brined cheese (Telemea, brânză, sirene) is feta's kind
    (r"^(?:fresh |natural |mixed |pure |sweetened )?fruit juices?$", "fruit juice, nfs"),
    (r"(?:telemea|br[aâ]nz[aă]|sirene|(?:white )?brined|bulgarian white)(?: white)?(?: cheese)?", "cheese, feta"),
    (r"infusions?|herbal tea|herb tea|mat[eé]|(?:pepper)?mint tea|cham[oa]mile tea|lemongrass tea|hibiscus tea|"
     r"rooibos(?: tea)?|linden tea|lemon balm tea", "tea, herb, brewed"),
    (r"fermented (?:black )?tea", "tea, black, brewed"),
    (r"ghee", "butter oil, anhydrous (ghee)"),
    # names the encoder reads as another food ("raw egg" as a raw yolk, "semi-skimmed" as skim, "broiled fish" as
    # fish broth, "cowpeas" as their leafy tips, "salty sticks" as a cocktail)
    (r"raw (?:chicken |hen'?s? )?eggs?", "egg, whole, raw"),
    (r"(?:chicken|hen'?s?) eggs?(?! whites?| yolks?)", "egg, whole"),
    (r"semi[- ]skim(?:med)? milk", "milk, reduced fat (2%)"),
    (r"broiled fish", "fish, baked or broiled, cooked, dry heat"),
    (r"cowpeas?(?! lea| tips?| pods?)", "cowpeas, common, mature seeds"),
    (r"(?:cooked|boiled)(?: fresh| dried| dry| red| green| brown| yellow| split)? lentils",
     "lentils, mature seeds, cooked, boiled"),
    (r"coffee beans?", "coffee, brewed"),
    (r"salt(?:y|ed)? sticks|pretzel sticks", "pretzels, hard"),
    (r"corn ?bread", "bread, cornbread"),
    (r"(?:skim(?:med)?|non-?fat|low[- ]fat) (?:powdered milk|milk powder|dried milk|dry milk)",
     "milk, dry, nonfat, not reconstituted"),
    (r"(?:full[- ]cream |full[- ]fat |whole |instant )?(?:powdered milk|milk powder|dried milk|dry milk)",
     "milk, dry, whole, not reconstituted"),
    (r"(?:rolled |porridge )?oats(?= (?:with|made|cooked|prepared|porridge))", "oatmeal"),
    # poultry "without skin" is its meat, not its skin; a fat level of red meat is lean and fat, not separable fat
    (r"(?<=chicken )without (?:the )?skin|(?<=turkey )without (?:the )?skin", "meat only"),
    (r"(?:low|reduced)[- ]fat (beef|pork|lamb|mutton|goat)", r"\1, lean only"),
    (r"(?:high|medium|half)[- ]fat (beef|pork|lamb|mutton|goat)", r"\1, lean and fat"),
    (r"(?:fresh )?sour(?:ed)? milk|maas|mabisi|amasi", "yogurt, plain, whole milk"),
    (r"(?:instant )?coffee powder", "coffee, instant, prepared with water"),
    (r"polished(?= (?:\w+ )?rice)", "white"),
    (r"cooking oil|vegetable oil", "vegetable oil"),
    (r"table salt|iodi[sz]ed salt", "salt, table"),
    (r"white sugar|granulated sugar|table sugar|cane sugar", "sugars, granulated"),
    # jaggery, panela and piloncillo are unrefined cane sugar: brown sugar is USDA's nearest ("jaggery" had been a
    # peach cobbler)
    (r"jaggery|gur|panela|piloncillo|rapadura", "sugars, brown"),
    # sugar boiled into a dish or a drink is the sugar; "high gluten" flour's bread is white bread, not gluten-free
    (r"^(?:boiled|cooked|melted) (?:white )?sugar$", "sugars, granulated"),
    (r"\bhigh[- ]gluten(?: white)?(?= bread)", "white"),
    # Commonwealth English: sweet biscuits are cookies; crisp bread is crispbread; a dal sambar is sambar
    (r"^sweet (?:plain )?biscuits?$", "cookie, butter or sugar"),
    (r"^crisp ?breads?$", "crackers, crispbread"),
    (r"^.*\bsambar$", "sambar, vegetable stew"),
    # salads by what they are made of (the encoder had read "salad" and "tomato salad" as a beef salad and "eggplant
    # salad" as an egg salad): a tomato salad (Tunisian, mechouia) is tomato and cucumber dressed with oil, a
    # salad named by nothing else a garden salad, an eggplant salad the eggplant spread
    (r"^(?:(?:raw|fresh) )?(?:tunisian |mechouia |tomato |tomato and cucumber )+salad$", "tomato and cucumber salad"),
    (r"^(?:(?:raw|fresh|green|garden|side|tossed|mixed|vegetable|mixed vegetable|lettuce) )*salad$|"
     r"^salad (?:made )?with lettuce$", "lettuce, salad with assorted vegetables including tomatoes and/or carrots"),
    (r"eggplant salad", "eggplant dip"),
    # a state the encoder drops: oats cooked, a cocoa mix made up with water, meat cooked in fat
    (r"(?:cooked|boiled) (?:steel[- ]cut |rolled |old[- ]fashioned |quick |whole )?oats|"
     r"(?:steel[- ]cut |rolled )?oats,? (?:cooked|boiled)(?: (?:in|with) water)?", "oatmeal, made with water"),
    (r"(?:cocoa|hot chocolate)(?: powder)? mix(?:es)?,? (?:reconstituted|prepared|made|mixed) with water",
     "hot chocolate / cocoa, made with dry mix and water"),
    (r"cook(?:ed|ing) (?:in|with) (?:fats?|oils?)(?:\s*(?:/|or|and)\s*oils?)?", "fried"),
    # plain pasta by its shape is cooked pasta, not its sauce; macaroni with a meat is pasta with it
    (r"^(?:boiled |cooked |plain )?(?:spaghetti|macaroni)$", "pasta, cooked"),
    (r"macaroni(?= with (?:lamb|mutton|goat|beef|chicken|meat)\b)", "pasta"),
    # a tagine is a stew of what it is named for; spices a dish is cooked with are not the food; coconut flesh is
    # the meat of the nut, not its oil
    (r"(chicken|turkey|lamb|beef|fish|vegetable|meat|kefta|mutton|goat) tagine|tagine (?:with|of) "
     r"(?!bread)(chicken|turkey|lamb|beef|fish|vegetables?|meat|kefta|mutton|goat)", r"\1\2 stew"),
    (r"\s+(?:with|and) (?:some |mixed |a few )?spices$", ""),
    (r"coconut (?:flesh|kernel|pulp)", "coconut meat, raw"),
    # names the encoder reads as another food: pig meat as pork skin, a brined cheese as brie, sucrose as
    # saccharin, Milo as a cocktail, a drinking-chocolate powder as the made-up drink, sugarcane as raw corn,
    # chives as chitterlings, a stock cube as fish stock
    (r"pig meat|pig'?s meat|swine meat", "pork"),
    (r"briny(?: white)?(?: cheese)?|brine cheese", "cheese, feta"),
    (r"^(?:white )?sucrose$", "sugars, granulated"),
    (r"^hot ?dogs?$", "hot dog"),
    (r"(?:reconstituted |prepared )milo(?: malt)?(?: beverage| drink)?|milo (?:malt )?(?:beverage|drink)|"
     r"milo,? (?:ready[- ]to[- ]drink|rtd|packet drink|in a (?:can|packet|carton))",
     "malted drink mix, chocolate, powder, prepared with whole milk"),
    (r"milo(?: powder)?", "malted drink mix, chocolate, powder"),
    # Caribbean macaroni pie is baked macaroni and cheese, not a fruit pie; plain or boiled dumplings are flour
    # dumplings, not the vegetable-filled kind
    (r"macaroni pie", "macaroni or noodles with cheese"),
    (r"^(?:boiled |fried |plain |flour )?dumplings?$", "dumpling, plain"),
    (r"(?:hot chocolate|drinking chocolate|chocolate drink|cocoa drink)(?: mix)? powder|"
     r"(?:hot chocolate|cocoa) (?:drink )?mix powder", "cocoa mix, powder"),
    (r"(?:raw |fresh )?(?:sugar ?canes?|sorghum canes?|sweet sorghum(?: canes?| stalks?)?)", "sugar cane beverage"),
    (r"(?:steamed |boiled |fresh |raw )?chives", "chives, raw"),
    (r"(?:beef |chicken |vegetable |meat )?(?:stock|bouillon) (?:cubes?|granules?|granulate|powder)|"
     r"royco(?: seasoning)?|maggi cubes?", "soup, beef broth or bouillon, powder, dry"),
    (r"(?:liquid |potassium |liquid potassium )+salt", "salt, table"),
    # raw rice is white rice, not wild rice; caffeinated cola is cola; grains, dry peas and plain breads by
    # their USDA names (the encoder had read "wheat grain" as rye, "dry garden peas" as boiled snow peas,
    # "refined white bread" as whole-grain white and "sandwich bread" as an egg sandwich)
    (r"^(?:raw|uncooked)(?: white| polished)? rice$|^rice,? raw$", "rice, white, long-grain, regular, raw, enriched"),
    (r"caffeinated colas?", "carbonated beverage, cola"),
    (r"(?<!whole )(?<!whole-)(?:raw )?(?:common )?wheat grains?(?! bread| flour| cereal| pasta| crackers?)",
     "wheat, hard red winter"),
    (r"dry (?:garden |green |yellow |split )?peas", "peas, split, mature seeds, raw"),
    (r"refined white bread|white sandwich bread|sandwich bread|sliced (?:white )?bread", "bread, white"),
    (r"broad beans?|fava beans?|faba beans?", "broadbeans (fava beans)"),
    (r"(?:[\w-]+ )*formula powder|powdered (?:infant |follow[- ]on )?formula", "infant formula, powder"),
    # a plain omelet is the egg dish (not an omelet's meat filling); shrimp crackers are the puffed snack; instant
    # rice vermicelli is eaten made up; regular water is water; sheep meat is lamb
    (r"^(?:plain |egg |chicken egg )?omel(?:et|ette)s?$", "egg, whole, cooked, omelet"),
    (r"(?:shrimp|prawn|fish) (?:crackers?|chips)|krupuk|kerupuk|keropok", "snacks, shrimp cracker"),
    (r"(?:instant )?rice vermicelli", "rice noodles, cooked"),
    (r"^(?:regular|plain|normal|ordinary|still) water$", "water, tap"),
    (r"sheep(?:'?s)? meat|sheep", "lamb"),
    # a butter cookie is a butter cookie, not a peanut-butter one; a coffee "3 in 1" is the sweetened instant mix;
    # a clear soup is a broth; meat cooked in coconut milk or curry is that meat's curry (not coconut milk)
    (r"(?<!peanut )butter cookies?|butter biscuits?", "cookie, butter or sugar"),
    (r"nescaf[eé] 3[- ]in(?:[- ]1)?|3[- ]in[- ]1(?: coffee)?(?: mix)?|coffee mix(?: powder)?",
     "beverages, coffee, instant, mocha, sweetened"),
    (r"^clear soup$|^clear broth$", "soup, broth"),
    (r"^(chicken|beef|pork|fish|lamb|mutton|goat|duck|shrimp|prawns?)(?: [\w-]+)? (?:cooked|simmered|stewed|braised) "
     r"(?:in|with) (?:[\w-]+ )?(?:coconut milk|curry(?: sauce)?)$", r"\1 curry"),
    # pork sautéed in a pan is cooked pork, not salt pork (cured fatback, the encoder's pick)
    (r"(?:saut[ée]ed|stir[- ]fried|pan[- ]fried) pork(?! (?:liver|ham|loin|chop|belly|skin|plate|ribs?|sausage))",
     "pork, ns as to cut, cooked, ns as to fat eaten"),
    # a bhaji of Maharashtra and Karnataka is a vegetable or pulse cooked dry with oil (an onion bhaji is a fritter)
    (r"^(?!onion )(?!.*\b(?:lentils|pigeon peas|cowpeas|chickpeas|beans|gram)\b)(.+?) bhajis?$", r"\1, cooked, fat added"),
]


def _compiled(aliases: list[tuple[str, str]]) -> list[tuple[re.Pattern, str]]:
    """Alias patterns as whole-word, case-insensitive regexes, in order."""
    return [(re.compile(rf"\b(?:{p})\b", re.IGNORECASE), r) for p, r in aliases]


_ALIAS_RE = _compiled(ALIASES)

# SR Legacy's words for what FNDDS names plainly, used only with the paper KB (SR Legacy + Foundation), whose
# vocabulary they are: there "chocolate milk" had grounded to a thick milk shake, "milk" to human milk, "beer" to
# a light beer, a fruit soft drink to a caffeinated citrus one and "iced tea" to an unsweetened one. Written
# from the dev split's USA meals (the full KB grounds them to FNDDS's foods).
SR_ALIASES: list[tuple[str, str]] = [
    # "cow's milk", "cow milk yogurt": USDA names a dairy food by its animal only when it is not a cow
    (r"cow'?s?'? (?=(?:milk|curd|yogh?urt|cheese|ghee|butter)\b)", ""),
    # milk named by how it was kept or heated is whole milk as the survey tables list it ("boiled milk" had been
    # human milk)
    (r"^(?:boiled|not boiled|unboiled|fresh|raw|warm|hot|heated|pasteuri[sz]ed|uht|full[- ]cream)(?: whole)? milk$",
     "milk, whole"),
    (r"^(?:boiled|not boiled|unboiled|fresh|raw|warm|hot|heated)(?: whole)? goat'?s? milk$",
     "milk, goat, fluid, with added vitamin d"),
    (r"(?:low[- ]?fat|1%) chocolate milk", "milk, chocolate, lowfat"),
    (r"(?:reduced[- ]fat|2%) chocolate milk", "milk, chocolate, fluid, commercial, reduced fat"),
    (r"(?:fat[- ]free|nonfat|skim) chocolate milk", "milk, chocolate, fat free"),
    (r"whole (?:chocolate|strawberry|flavou?red) milk", "milk, chocolate, fluid, commercial, whole"),
    # a flavoured milk SR Legacy lists only as chocolate milk; a plain one as its reduced-fat form, nearest FNDDS's
    # "NFS" in sugar
    (r"(?:chocolate|strawberry|flavou?red) milk", "milk, chocolate, fluid, commercial, reduced fat"),
    (r"^milk$", "milk, reduced fat, fluid, 2% milkfat"),
    # fluid milk by its fat level, in SR Legacy's names (the encoder had read "skim milk" as part-skim ricotta and
    # "2% milk" as producer milk)
    (r"^(?:a glass of |cold |plain )?(?:(?:low[- ]?fat|1%) milk|milk, low[- ]?fat)$",
     "milk, lowfat, fluid, 1% milkfat, with added vitamin a and vitamin d"),
    (r"^(?:a glass of |cold |plain )?(?:(?:reduced[- ]fat|2%) milk|milk, (?:reduced[- ]fat|2%))$",
     "milk, reduced fat, fluid, 2% milkfat, with added vitamin a and vitamin d"),
    (r"^(?:a glass of |cold |plain )?(?:(?:skim|skimmed|fat[- ]free|non[- ]?fat) milk|"
     r"milk, (?:skim|fat[- ]free|nonfat))$",
     "milk, nonfat, fluid, with added vitamin a and vitamin d (fat free or skim)"),
    (r"^(?:a glass of |cold |plain )?(?:whole milk|milk, whole(?:, 3\.25% milkfat)?)$",
     "milk, whole, 3.25% milkfat, with added vitamin d"),
    (r"(?<!light )(?<!root )(?<!ginger )beers?(?! battered| cheese| bread)", "alcoholic beverage, beer, regular, all"),
    (r"diet ginger ale", "beverages, carbonated, low calorie, other than cola or pepper, without caffeine"),
    (r"(?:diet|sugar[- ]free|zero[- ]calorie|low[- ]calorie) (?:caffeine[- ]free )?fruit(?:[- ]flavou?red)? "
     r"(?:soft drinks?|sodas?)", "beverages, carbonated, low calorie, other than cola or pepper, without caffeine"),
    (r"(?<!diet )(?<!sugar-free )(?<!sugar free )(?:caffeine[- ]free )?fruit(?:[- ]flavou?red)? (?:soft drinks?|sodas?)",
     "beverages, carbonated, lemon-lime soda, no caffeine"),
    (r"pepper-type soft drink", "beverages, carbonated, pepper-type, contains caffeine"),
    (r"^(?:(?:caffeine[- ]free|regular) )?(?:soft drinks?|sodas?|carbonated beverage, cola|"
     r"colas?(?: soft drinks?| sodas?)?)$",
     "beverages, carbonated, cola, regular"),
    (r"(?:iced|bottled) green tea|green iced tea", "beverages, tea, green, ready-to-drink, sweetened"),
    (r"(?:iced|bottled) (?:black )?tea", "beverages, tea, black, ready-to-drink, lemon, sweetened"),
    (r"sweetened almond milk", "beverages, almond milk, sweetened, vanilla flavor, ready-to-drink"),
    (r"(?:meatless |bean )burrito(?: (?:filled )?with beans)?|burrito with beans", "fast foods, burrito, with beans"),
    # plain names SR Legacy words otherwise: a bun is a hamburger or hot dog roll, a hot dog a frankfurter, a
    # sparkling water club soda, a decaffeinated cola a cola without caffeine
    (r"^(?:(?:plain|white|regular|soft) )?(?:(?:hot ?dog|hamburger|burger|sandwich) )?(?:buns?|rolls?)$",
     "rolls, hamburger or hotdog, plain"),
    (r"^(?:(?:plain|regular) )?(?:beef |pork |turkey |chicken )?(?:hot ?dogs?|wieners?|franks?)$",
     "frankfurter, beef, heated"),
    (r"^(?:unsweetened )?(?:carbonated|sparkling|soda) water$|^seltzer(?: water)?$|^club soda$",
     "beverages, carbonated, club soda"),
    (r"(?:decaffeinated|decaf|caffeine[- ]free) colas?", "beverages, carbonated, cola, without caffeine"),
    (r"^hard ciders?$", "beverages, amber, hard cider"),
    (r"^(?:chicken )?noodle soup$", "soup, chicken noodle, canned, prepared with equal volume water"),
    (r"^(?:plain |glazed )?yeast(?:[- ]leavened)? doughnuts?$", "doughnuts, yeast-leavened, glazed, enriched"),
    (r"^(?:chewy |soft )?granola bars?$", "snacks, granola bars, soft, uncoated, plain"),
    (r"^(?:a )?xs energy drinks?$|^(?:sugar[- ]free|diet|zero) energy drinks?$", "beverages, energy drink, sugar free"),
    (r"^cheetos$|^cheese[- ]flavou?red corn (?:snacks|puffs|curls)$",
     "snacks, corn-based, extruded, puffs or twists, cheese-flavor"),
    (r"^instant (?:[\w-]+ )*oatmeal$", "cereals, oats, instant, fortified, plain, prepared with water"),
    (r"^decaf(?:feinated)?(?: brewed)? coffee$", "beverages, coffee, brewed, prepared with tap water, decaffeinated"),
    (r"^(?:baked|broiled|roasted) chicken breasts?$",
     "chicken, broilers or fryers, breast, meat and skin, cooked, roasted"),
    (r"^(?:(?:plain|regular|cooked) )?oatmeal$", "cereals, oats, regular and quick, unenriched, cooked with water"),
    (r"^vanilla ice cream sandwich$", "ice cream sandwich"),
    (r"^fried chicken (breast|drumstick|thigh|wing)s?$",
     r"chicken, broilers or fryers, \1, meat and skin, cooked, fried, batter"),
    (r"^(?:(?:small|medium|large|soft|crunchy|regular) )?chocolate chip cookies?$",
     "cookies, chocolate chip, commercially prepared, regular, higher fat, enriched"),
    (r"^(?:whole[- ]milk |regular )?mozzarella(?: cheese)?$", "cheese, mozzarella, whole milk"),
    (r"^(?:capri sun|kool-aid jammers?)(?: (?:juice drink|pouch|drink))?$",
     "beverages, fruit punch drink, without added nutrients, canned"),
    (r"^(?:powerade|sports drinks?)$", "beverages, coca-cola, powerade, lemon-lime flavored, ready-to-drink"),
]
_PAPER_ALIAS_RE = _ALIAS_RE + _compiled(SR_ALIASES)       # the general aliases, then SR Legacy's words


def alias_phrase(phrase: str, sr_words: bool = False) -> str:
    """``phrase`` with the words of other cuisines replaced by USDA's words ("maize porridge" → "corn porridge");
    with ``sr_words`` (the paper KB), also FNDDS's plain names by SR Legacy's (:data:`SR_ALIASES`)."""
    out = phrase
    for rx, rep in _PAPER_ALIAS_RE if sr_words else _ALIAS_RE:
        out = rx.sub(rep, out)
    return out


@dataclass(frozen=True)
class Dish:
    """A composite dish as ingredient phrases (as Stage 1 would ground them) and their mass shares."""

    name: str
    pattern: str                         # words that name the dish in a mention
    parts: tuple[tuple[str, float], ...]  # (ingredient phrase, share of the dish's mass)
    typical_g: float = 250.0             # the mass of one serving when the meal gives no amount
    always: bool = False                 # the knowledge base's food of that name is another preparation of it
    weighed_only: bool = False           # only for a mention given in grams (a count keeps its food's portion)


DISHES: list[Dish] = [
    # maize, sorghum, millet and cassava staples: cooked flour and water
    # Two shares are read from the dev split's item breakdown (the mass-weighted carbohydrate per 100 g of the
    # named dish over the flour's), not from recipes: ugali as Kenya's table has it (about 18 % flour), and a
    # hard or plain maize porridge as DR Congo's (about 37 %); the other shares are typical home recipes.
    Dish("stiff maize porridge", r"ugali|posho", (("corn flour, whole-grain, white", 0.18), ("water, tap", 0.82)), 400),
    Dish("stiff maize porridge", r"hard (?:corn|maize)(?: grain)? porridge",
         (("corn flour, whole-grain, white", 0.37), ("water, tap", 0.63)), 400),
    Dish("stiff maize porridge", r"nshima|sadza|pap|banku|kenkey|stiff (?:corn|maize)(?: grain)? porridge",
         (("corn flour, whole-grain, white", 0.30), ("water, tap", 0.70)), 400),
    Dish("soft maize porridge", r"soft (?:corn|maize)(?: grain)? porridge|uji|maize gruel|corn gruel|atole|pinol",
         (("corn flour, whole-grain, white", 0.12), ("water, tap", 0.88)), 300),
    Dish("maize porridge", r"(?:corn|maize)(?: grain)?(?: meal| flour)? porridge|porridge (?:of|made (?:from|with)) (?:hard )?(?:corn|maize)",
         (("corn flour, whole-grain, white", 0.37), ("water, tap", 0.63)), 350),
    Dish("sorghum porridge", r"sorghum (?:flour )?porridge|sorghum (?:flour )?(?:mixed|cooked) with water",
         (("sorghum flour, whole-grain", 0.25), ("water, tap", 0.75)), 350),
    Dish("millet porridge", r"millet (?:flour )?porridge|millet (?:flour )?(?:mixed|cooked) with water",
         (("millet flour", 0.22), ("water, tap", 0.78)), 350),
    Dish("cassava porridge", r"fufu|garri porridge|eba|cassava (?:flour )?porridge",
         (("flour, cassava", 0.35), ("water, tap", 0.65)), 300),
    Dish("rice porridge", r"rice porridge|congee|jook|chok|lugaw|arroz caldo|rice gruel|kanji",
         (("rice, white, cooked", 0.30), ("water, tap", 0.70)), 300),
    # a cornmeal mush: about one part meal to four of water by mass
    Dish("polenta", r"polenta|m[aă]m[aă]lig[aă]", (("cornmeal, whole-grain, yellow", 0.20), ("water, tap", 0.80)),
         250),
    # glutinous rice soaked and steamed over water, not boiled in it, keeps about 40 % water, against the 77 % of
    # the boiled "cooked" form USDA lists; sticky rice named without a cooking word is the steamed dish
    Dish("steamed glutinous rice", r"steamed (?:\w+ )?(?:sticky|glutinous) rice|(?:sticky|glutinous) rice,? steamed|"
         r"(?<!cooked )(?<!boiled )(?:sticky|glutinous)(?: white)? rice(?! flour| cakes?| porridge)|"
         r"khao niew|khao niao",
         (("rice, white, glutinous, uncooked", 0.60), ("water, tap", 0.40)), 150, always=True),
    Dish("injera", r"injera|enjera", (("corn flour, whole-grain, white", 0.50), ("water, tap", 0.50)), 150),
    # a maize bread of East Africa (Ethiopia's kita and ye'bokolo dabo) is flour and water baked, about half
    # water like injera; USDA's "Cornbread, made from home recipe" is the American quick bread with sugar, egg,
    # milk and fat, a third richer. Written "corn bread" (two words; American meals write "cornbread")
    Dish("maize bread", r"(?:(?:un)?leavened )?(?:sorghum and )?corn(?: and (?:wheat|sorghum|millet))?(?: flour)? bread",
         (("corn flour, whole-grain, white", 0.50), ("water, tap", 0.50)), 100, always=True),
    # pelau (the Eastern Caribbean's one-pot rice): rice, pigeon peas and stewed chicken, about 3 : 1 : 1
    Dish("pelau", r"(?:meat |chicken )?pelau",
         (("rice, white, cooked", 0.60), ("pigeon peas, cooked", 0.20), ("chicken, stewed", 0.20)), 300, always=True),
    Dish("fritters", r"fritters?|mandazi|puff[- ]puff|beignets?|mahamri|vitumbua",
         (("wheat flour, white, all-purpose, enriched", 0.45), ("sugars, granulated", 0.08),
          ("vegetable oil", 0.17), ("water, tap", 0.30)), 100),
    # noodles stir-fried: the cooked noodles and about a tenth of their mass in oil
    Dish("fried rice noodles", r"(?:stir[- ])?fried (?:flat |thin |wide )?rice noodles|rice noodles,? (?:stir[- ])?fried|"
         r"flat (?:stir[- ])?fried rice noodles|char kway teow|pad thai",
         (("rice noodles, cooked", 0.90), ("vegetable oil", 0.10)), 250),
    Dish("fried noodles", r"(?:stir[- ])?fried (?:instant |egg |wheat |yellow |flat )?noodles|"
         r"(?:instant |egg |wheat |yellow )?noodles,? (?:stir[- ])?fried|mee goreng|bami goreng",
         (("noodles, cooked", 0.90), ("vegetable oil", 0.10)), 250),
    Dish("coconut rice", r"coconut (?:milk )?rice|rice (?:cooked )?(?:in|with) coconut milk|nasi lemak|nasi uduk",
         (("rice, white, cooked", 0.80), ("coconut milk, canned", 0.20)), 250),
    # drinks that are a base and what was stirred into it
    Dish("coffee with sugar", r"coffee (?:mixed |sweetened )?with sugar|sweet(?:ened)? coffee",
         (("coffee, brewed", 0.95), ("sugars, granulated", 0.05)), 240),
    Dish("tea with sugar", r"tea (?:mixed |sweetened )?with sugar|sweet(?:ened)? tea",
         (("tea, black, brewed", 0.95), ("sugars, granulated", 0.05)), 240),
    Dish("tea with milk", r"(?:tea with (?:\w+ )?milk|milk tea|chai)(?: and sugar)?",
         (("tea, black, brewed", 0.78), ("milk, whole", 0.18), ("sugars, granulated", 0.04)), 240),
    # before the general "coffee with … milk" below, which would otherwise take it
    Dish("coffee with condensed milk", r"coffee with (?:sweetened )?condensed milk",
         (("coffee, brewed", 0.85), ("milk, canned, condensed, sweetened", 0.15)), 240, always=True),
    Dish("coffee with milk and sugar", r"coffee (?:mixed |made )?with (?:\w+ )?milk and sugar",
         (("coffee, brewed", 0.57), ("milk, whole", 0.38), ("sugars, granulated", 0.05)), 240),
    Dish("coffee with milk", r"caf[eé] au lait|caf[eé] con leche|coffee with (?:\w+ )?milk|white coffee",
         (("coffee, brewed", 0.60), ("milk, whole", 0.40)), 240),
    # espresso drinks: a shot or two of espresso and steamed milk, by volume about a fifth and a third espresso;
    # 12 fl oz when no size is said
    Dish("latte", r"(?:caf(?:f[eè]|e) )?lattes?", (("coffee, brewed, espresso", 0.2), ("milk, reduced fat", 0.8)), 350),
    Dish("cappuccino", r"cappuccinos?", (("coffee, brewed, espresso", 0.33), ("milk, reduced fat", 0.67)), 350),
]
_DISH_RE = [(d, re.compile(rf"\b(?:{d.pattern})\b", re.IGNORECASE)) for d in DISHES]


# "a cheese sandwich made with cheddar cheese on white bread": the filling and the bread, about half each by mass
SANDWICH = re.compile(r"^(?P<filling>.+?)\s+(?:sandwich|sub|hoagie|panini)\b(?P<rest>.*)$", re.IGNORECASE)
_BREAD = re.compile(r"\b(?:on|in|with)\s+(?:an?\s+)?(?P<bread>(?:[\w%-]+\s+){0,3}(?:bread|bun|roll|bagel|croissant|"
                    r"toast|baguette|pita|tortilla|biscuit|english muffin))\b", re.IGNORECASE)


# "a frankfurter on a white bun", "sausage on a biscuit": a filling served in a bun, roll, biscuit, croissant,
# bagel or English muffin is a sandwich too; what sits in the bun is named by its meat, since "hot dog" and
# "hamburger" alone name the whole sandwich.
ON_BUN = re.compile(r"^(?P<filling>.+?)\s+(?:served\s+)?(?:on|in)\s+(?:an?\s+)?(?P<bread>(?:[\w%-]+\s+){0,3}"
                    r"(?:bun|roll|biscuit|croissant|bagel|english muffin))s?(?P<rest>(?:\s+(?:with|and)\b.*)?)$",
                    re.IGNORECASE)
_BUN_FILLING = [(re.compile(r"\b(?:hot ?dogs?|wieners?)\b", re.IGNORECASE), "frankfurter"),
                (re.compile(r"\b(?:cheese|ham)?burgers?\b", re.IGNORECASE), "ground beef patty, cooked")]
_SPREAD = re.compile(r"^(?:an?\s+|some\s+)?(?:butter|margarine|jam|jelly|honey|cream cheese|peanut butter|nutella|"
                     r"mayo(?:nnaise)?|ketchup|mustard)$", re.IGNORECASE)


def _bun_dish(phrase: str) -> Dish | None:
    m = ON_BUN.match(phrase.strip())
    if not m or _SPREAD.match(m.group("filling").strip()) or not re.search(r"[a-z]{3,}", m.group("filling"), re.I):
        return None
    filling = re.sub(r"^(?:an?|one|the|plain)\s+", "", m.group("filling").strip(), flags=re.IGNORECASE)
    for rx, meat in _BUN_FILLING:
        if rx.search(filling):
            filling = rx.sub(meat, filling)
            break
    rest = m.group("rest").strip()
    return Dish("sandwich", "sandwich", ((m.group("bread"), 0.45), (f"{filling} {rest}".strip(), 0.55)), 120)


# "bread with ham", "a baguette with salami": the bread named first and a savoury filling after, a sandwich too
# (the encoder had read "bread with ham" as ham alone); a sweet roll with frosting or bread with a spread is not
BREAD_WITH = re.compile(r"^(?:an?\s+|some\s+)?(?P<bread>(?:[\w%-]+\s+){0,2}(?:bread|baguette|roll|bun)s?)\s+"
                        r"(?:with|filled with|topped with)\s+(?P<filling>[a-z][\w' -]+)$", re.IGNORECASE)
_FILLING = re.compile(r"^(?:(?:[\w-]+\s+){0,2})(?:ham|salami(?:-type sausage)?|sausages?|mortadell?a|bologna|chorizo|"
                      r"cheese|tuna|sardines?|eggs?|omelet(?:te)?|chicken|turkey|beef|meat|pork|bacon|pat[eé]|"
                      r"salmon|fish|avocado)$", re.IGNORECASE)
_SWEET_BREAD = re.compile(r"\b(?:cinnamon|sweet|raisin|banana|brioche|honey)\b", re.IGNORECASE)


def sandwich_dish(phrase: str) -> Dish | None:
    """A sandwich as its filling and its bread (white bread when none is named), or ``None``."""
    bun = _bun_dish(phrase)
    if bun is not None:
        return bun
    bw = BREAD_WITH.match(phrase.strip())
    if bw and _FILLING.match(bw.group("filling").strip()) and not _SWEET_BREAD.search(bw.group("bread")):
        return Dish("sandwich", "sandwich", ((bw.group("bread"), 0.5), (bw.group("filling").strip(), 0.5)), 150)
    m = SANDWICH.match(phrase.strip())
    if not m or not re.search(r"[a-z]{3,}", m.group("filling"), re.IGNORECASE) or \
            re.search(r"ice cream|cookie|wafer|cracker|cake", m.group("filling"), re.IGNORECASE):
        return None
    filling = re.sub(r"^(?:an?|one|the)\s+", "", m.group("filling").strip(), flags=re.IGNORECASE)
    fillings = [f.strip() for f in re.split(r"\s+and\s+|\s*,\s*", filling) if f.strip()]
    bread = _BREAD.search(m.group("rest") or "")
    bread_phrase = bread.group("bread") if bread else "bread, white"
    return Dish("sandwich", "sandwich", ((bread_phrase, 0.5), *((f, 0.5 / len(fillings)) for f in fillings)), 150)


# "lettuce salad with olive oil", "potato stew with chicken and vegetable oil", "kale boiled with oil": a food and
# the oil (or dressing) it was dressed or cooked with. The share is a typical home one: a tenth of an oiled salad's
# mass, a twentieth of a stew, soup or cooked vegetable's, and 15 % for a dressing.
WITH_OIL = re.compile(r"^(?P<base>.*?[a-z].*?)(?:\s+(?:made|cooked|prepared|dressed|drizzled|fried|boiled|sauteed|"
                      r"sautéed|combined|mixed))?\s+(?:with|in|and)\s+(?:some\s+|a little\s+|a bit of\s+)?"
                      r"(?P<oil>(?:extra[- ]virgin\s+)?(?:[a-z-]+\s+){0,2}(?:oil|dressing|vinaigrette))\s*$",
                      re.IGNORECASE)
OIL_SHARE = {"salad": 0.10, "other": 0.05, "dressing": 0.15}


def oil_dish(phrase: str) -> Dish | None:
    """A food named with the oil it was cooked or dressed with, as the food and that oil, or ``None``."""
    m = WITH_OIL.match(phrase.strip())
    if not m or re.search(r"\b(?:oil|dressing|vinaigrette)\b", m.group("base"), re.IGNORECASE):
        return None
    base = re.sub(r"\s+(?:with|and)$", "", m.group("base").strip(), flags=re.IGNORECASE)
    oil = m.group("oil").strip()
    oil = "vegetable oil" if oil.lower() in ("oil", "cooking oil") else oil
    share = OIL_SHARE["dressing" if not oil.lower().endswith("oil") else
                      "salad" if re.search(r"\bsalad\b", base, re.IGNORECASE) else "other"]
    return Dish(phrase.strip(), "", ((base, 1.0 - share), (oil, share)), 250, weighed_only=True)


def match_dish(phrase: str) -> Dish | None:
    """The dish a mention names (on its USDA-worded form), or ``None``."""
    p = alias_phrase(phrase)
    for d, rx in _DISH_RE:
        if rx.search(phrase) or rx.search(p):
            return d
    return sandwich_dish(phrase) or oil_dish(phrase)


# Household measures of other cuisines (grams of the food, or millilitres for a liquid), one each.
PORTION_WORDS: dict[str, tuple[str, float]] = {
    "ladle": ("volume", 120.0), "ladleful": ("volume", 120.0), "katori": ("volume", 150.0),
    "calabash": ("volume", 500.0), "gourd": ("volume", 250.0), "tumbler": ("volume", 250.0),
    "morsel": ("mass", 30.0), "ball": ("mass", 150.0), "lump": ("mass", 150.0),
}
