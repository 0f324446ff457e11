"""The parser's vocabulary: meal words, list and dish patterns, the alias table, statement, ask and limit
patterns, and the small lexicon of other languages. Data, not logic: ``runtime/request.py`` reads it.

Long because it is data: patterns and tables, no logic.
"""
from __future__ import annotations

import re

MAX_REQUEST_CHARS = 2000
MEAL_WORDS = {"breakfast": "breakfast", "brekkie": "breakfast", "brekky": "breakfast", "brunch": "lunch",
              "lunch": "lunch", "lunchtime": "lunch", "luncheon": "lunch", "midday meal": "lunch", "dinner": "dinner",
              "supper": "dinner", "dinnertime": "dinner", "evening meal": "dinner", "snack": "snack", "snacks": "snack",
              "afternoon snack": "snack", "evening snack": "snack", "munchies": "snack", "lunchbox": "lunch",
              "lunch box": "lunch", "packed lunch": "lunch"}
# meal words that name a meal only when no other one is said ("snack ideas for his lunchbox" asks for a snack)
WEAK_MEAL_WORDS = {"lunchbox", "lunch box"}
_MEAL_ALT = "|".join(sorted(map(re.escape, MEAL_WORDS), key=len, reverse=True))
TIME_MEALS = {"this morning": "breakfast", "in the morning": "breakfast", "at noon": "lunch", "at midday": "lunch",
              "last night": "dinner", "this evening": "dinner", "tonight": "dinner", "this afternoon": "snack",
              "this am": "breakfast"}
# other languages: the meal words are understood, the rest is reported as not understood
FOREIGN_MEALS = {"desayuno": "breakfast", "almuerzo": "lunch", "mediodía": "lunch", "cena": "dinner", "ce midi": "lunch",
                 "à midi": "lunch",
                 "merienda": "snack", "petit-déjeuner": "breakfast", "petit déjeuner": "breakfast", "déjeuner": "lunch",
                 "midi": "lunch", "dîner": "dinner", "goûter": "snack", "frühstück": "breakfast", "mittagessen": "lunch",
                 "mittag": "lunch", "abendessen": "dinner", "abendbrot": "dinner", "colazione": "breakfast",
                 "pranzo": "lunch", "café da manhã": "breakfast", "almoço": "lunch", "jantar": "dinner",
                 "lanche": "snack", "spuntino": "snack", "merendar": "snack", "stasera": "dinner", "ce soir": "dinner",
                 "heute abend": "dinner", "esta noche": "dinner", "hoje à noite": "dinner", "ceno": "dinner",
                 "cenar": "dinner", "cenamos": "dinner", "desayunar": "breakfast", "almorzar": "lunch",
                 "almoçar": "lunch", "jantar": "dinner", "pranzare": "lunch", "cenare": "dinner", "dîner": "dinner",
                 "déjeuner": "lunch", "frühstücken": "breakfast", "zu mittag": "lunch", "zu abend": "dinner"}
FOREIGN_WORDS = {
    "es": {"de", "la", "el", "y", "para", "que", "una", "un", "comí", "tomé", "desayuno", "almuerzo", "cena", "qué",
           "por", "con", "me", "puedes", "recomienda", "recomiendas", "sugiere", "soy", "alérgico", "alérgica", "nada",
           "tengo", "desayuné", "almorcé", "cené", "quiero", "algo", "sin", "como", "al", "mediodía", "huevos",
           "puedo", "merendar", "baja", "bajo", "alta", "presión"},
    "fr": {"le", "la", "les", "et", "pour", "que", "un", "une", "j'ai", "mangé", "déjeuner", "dîner", "avec", "du",
           "des", "au", "je", "suis", "propose", "proposez", "quoi", "midi", "ce", "soir", "bu", "idée", "aux",
           "léger", "légère", "allergique", "sans", "petit-déjeuner"},
    "de": {"ich", "und", "zum", "habe", "gegessen", "frühstück", "mittagessen", "abendessen", "was", "soll",
           "einen", "eine", "mit", "bin", "empfiehl", "empfehlen", "heute", "ein", "zu", "getrunken", "bitte", "hatte",
           "viel", "keine", "mag", "fürs", "vorschlag", "mittag", "essen", "zwei", "scheiben"},
    "it": {"ho", "mangiato", "per", "colazione", "pranzo", "cena", "che", "una", "con", "il", "cosa", "mi",
           "consigli", "sono", "della", "di", "bevuto", "idee", "leggera", "leggero", "quello", "frigo", "senza",
           "stamattina", "stasera", "oggi", "intollerante", "lattosio", "proteico", "proteica", "spuntino", "preparo",
           "mi", "sono", "fatto", "intera", "ristorante", "spremuta", "cornetto", "al", "e"},
    "pt": {"eu", "comi", "da", "manhã", "almoço", "jantar", "para", "que", "uma", "com", "o", "sugira", "sou",
           "tomei", "no", "um", "recomende", "devo", "comer", "algo", "pouco", "tenho", "pressão", "alta", "menos",
           "pão", "manteiga", "sem", "almocei", "jantei", "feijão", "bife", "e", "vegana", "vegano", "sugestão",
           "lanche", "muita", "fibra"},
}
# what a request in another language can still say, read by pattern: (pattern, field, value)
FOREIGN_FACTS = [
    (r"végétalien\w*|vegan(?:[oa]s?|er\w*)?", "diets", "vegan"),
    (r"végétarien\w*|vegetarian[oa]s?|vegetarier\w*", "diets", "vegetarian"),
    (r"c[eé]l[ií]ac[oa]|coeliaque|cœliaque|zöliakie|celiachia|sin gluten|sans gluten|glutenfrei|senza glutine|"
     r"sem gl[uú]ten", "allergies", "gluten"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa]|intoleran\w*)\b[^.?!]*?\b(?:arachides?|cacahuetes?|"
     r"cacahuates?|man[ií]|erdn[üu]ss\w*|arachidi|amendoim)", "allergies", "peanuts"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:noix|nueces|n[üu]ss\w*|noci|nozes)",
     "allergies", "tree_nuts"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa]|intoleran\w*)\b[^.?!]*?\b(?:lait|leche|milch|latte|"
     r"leite|lactose|lactosa|laktose|lattosio)", "allergies", "milk"),
    (r"intoll?eran\w*\s+(?:al\s+|à\s+|a\s+|gegen\s+|au\s+)?(?:lattosio|lactosa|lactose|laktose)|"
     r"la[ck]toseintoleran\w*|intol[ée]rance au lactose", "allergies", "milk"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:mariscos|fruits de mer|meeresfrüchte|"
     r"frutti di mare|frutos do mar|crostacei|crustac[ée]s|crust[áa]ceos|krebstiere\w*|schalentiere\w*)", "allergies",
     "crustacean_shellfish"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:crevettes?|camarones?|gambas?|"
     r"garnelen|gamberi|gamberetti|camar[õo]es|crabes?|cangrejos?|krabben|granchi|homards?|langostas?|hummer)",
     "allergies", "crustacean_shellfish"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:œufs?|oeufs?|huevos?|eiern?|uova|"
     r"uovo|ovos?)", "allergies", "egg"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:poissons?|pescados?|fisch\w*|pesce|"
     r"peixes?)", "allergies", "fish"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:soja|soia)", "allergies", "soybeans"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:bl[ée]|trigo|weizen|frumento)",
     "allergies", "wheat"),
    (r"(?:al[eé]rgic[oa]s?|allergique|allergisch|allergic[oa])\b[^.?!]*?\b(?:s[ée]samo|s[ée]same|sesam)",
     "allergies", "sesame"),
    (r"(?<!pr[ée]-)(?<!pre)diab[eéè]t\w*", "conditions", "diabetes"),
    (r"hipertens\w*|hypertens\w*|ipertens\w*|bluthochdruck|hoher blutdruck|press[ãa]o alta|presi[oó]n alta|"
     r"tensi[oó]n alta|pressione alta", "conditions", "hypertension"),
    (r"liger[oa]|l[ée]g[eè]re?|leicht\w*|legger[oa]|leve", "emphasis", "light"),
    (r"baj[oa] en (?:sal|sodio)|pauvre en sel|peu sal[ée]e?|sans sel|salzarm|wenig salz|pover[oa] di sale|poco sale|"
     r"pouco sal|baix[oa] (?:em|de) (?:sal|s[óo]dio)|pobre em sal", "diets", "low_sodium"),
    (r"prote(?:ic[oa]|in(?:é|ée)e?|inreich|ica)\b", "emphasis", "high-protein"),
    (r"(?:muita|mucha|rica? en|riche en|viel|molta|ricc[oa] di|alto en|alta em)\s+(?:fibras?|fibres?|ballaststoff\w*)",
     "emphasis", "high-fiber"),
    (r"(?:viel|mucha|rica? en|riche en|molte|muita|ricc[oa] di|alto en|alta em)\s+(?:prote[ií]nas?|prot[ée]ines?|"
     r"eiweiß|eiweiss|proteine?)", "emphasis", "high-protein"),
    (r"(?:pocos?|peu de|wenig|pochi|pouco|bajo en|baixo em|pauvre en|pobre en|pobre em|povero di|arm an)\s+"
     r"(?:carbohidratos|glucides|kohlenhydrate\w*|carboidrat\w*)", "emphasis", "low-carb"),
    (r"(?:poco|pocos|peu de|wenig|poco|pouco|bajo en|baixo em|pauvre en|sans|sin|senza|sem|ohne)\s+"
     r"(?:az[úu]car|sucre|zucker|zucchero|a[çc][úu]car)|zuckerarm\w*", "diets", "low_sugar"),
    (r"nevera|frigo(?:rífico)?|réfrigérateur|kühlschrank|geladeira|en casa|à la maison|zu hause|a casa|em casa|"
     r"despensa|garde-manger|vorratskammer|dispensa", "from_home", True),
]
FOREIGN_LIMIT = re.compile(r"(?:menos de|moins de|unter|weniger als|meno di|menos que|máximo|maximum|höchstens)\s*"
                           r"(?P<n>\d+(?:[.,]\d+)?)\s*(?P<u>kcal|calor[ií]as?|calories|kalorien|mg|g)\b\s*(?:de|di|an)?\s*"
                           r"(?P<what>sodio|s[óo]dio|sodium|natrium|carbohidratos|glucides|kohlenhydrate|carboidrati|"
                           r"carboidratos|az[úu]car|sucre|zucker|zucchero|a[çc][úu]car|grasa|graisses|fett|grassi|gordura)?",
                           re.IGNORECASE)
FOREIGN_NUTRIENT = {"sodio": "sodium", "sódio": "sodium", "sodium": "sodium", "natrium": "sodium", "sodio ": "sodium",
                    "carbohidratos": "carbs", "glucides": "carbs", "kohlenhydrate": "carbs", "carboidrati": "carbs",
                    "carboidratos": "carbs", "azúcar": "sugar", "azucar": "sugar", "sucre": "sugar", "zucker": "sugar",
                    "zucchero": "sugar", "açúcar": "sugar", "acucar": "sugar", "grasa": "fat", "graisses": "fat",
                    "fett": "fat", "grassi": "fat", "gordura": "fat"}
# common foods in the five languages -> the English the food index understands (intake in another language)
FOREIGN_FOODS = {
    "huevo": "egg", "huevos": "eggs", "œuf": "egg", "œufs": "eggs", "oeufs": "eggs", "ei": "egg", "eier": "eggs",
    "uovo": "egg", "uova": "eggs", "ovo": "egg", "ovos": "eggs",
    "café": "coffee", "kaffee": "coffee", "caffè": "coffee", "caffe": "coffee", "café au lait": "coffee with milk",
    "café con leche": "coffee with milk", "té": "tea", "thé": "tea", "tee": "tea", "tè": "tea", "chá": "tea",
    "pan": "bread", "pain": "bread", "brot": "bread", "pane": "bread", "pão": "bread", "tostada": "toast",
    "tostadas": "toast", "toast": "toast", "brötchen": "bread roll", "baguette": "baguette",
    "queso": "cheese", "fromage": "cheese", "käse": "cheese", "formaggio": "cheese", "queijo": "cheese",
    "leche": "milk", "lait": "milk", "milch": "milk", "latte": "milk", "leite": "milk",
    "mantequilla": "butter", "beurre": "butter", "butter": "butter", "burro": "butter", "manteiga": "butter",
    "arroz": "rice", "riz": "rice", "reis": "rice", "riso": "rice",
    "pollo": "chicken", "poulet": "chicken", "hähnchen": "chicken", "huhn": "chicken", "frango": "chicken",
    "carne": "beef", "bœuf": "beef", "rindfleisch": "beef", "manzo": "beef",
    "pescado": "fish", "poisson": "fish", "fisch": "fish", "pesce": "fish", "peixe": "fish",
    "manzana": "apple", "pomme": "apple", "apfel": "apple", "mela": "apple", "maçã": "apple",
    "plátano": "banana", "banana": "banana", "banane": "banana", "naranja": "orange", "orange": "orange",
    "laranja": "orange", "arancia": "orange", "yogur": "yogurt", "yaourt": "yogurt", "joghurt": "yogurt",
    "iogurte": "yogurt", "yogurt": "yogurt", "avena": "oatmeal", "flocons d'avoine": "oatmeal",
    "haferflocken": "oatmeal", "aveia": "oatmeal", "ensalada": "salad", "salade": "salad", "salat": "salad",
    "insalata": "salad", "salada": "salad", "sopa": "soup", "soupe": "soup", "suppe": "soup", "zuppa": "soup",
    "pasta": "pasta", "pâtes": "pasta", "nudeln": "noodles", "macarrão": "pasta", "patatas": "potatoes",
    "pommes de terre": "potatoes", "kartoffeln": "potatoes", "patate": "potatoes", "batatas": "potatoes",
    "jamón": "ham", "jambon": "ham", "schinken": "ham", "prosciutto": "ham", "presunto": "ham",
    "croissant": "croissant", "cornetto": "croissant", "frijoles": "beans", "feijão": "beans", "lentejas": "lentils",
    "lentilles": "lentils", "linsen": "lentils", "tomate": "tomato", "tomates": "tomatoes", "zumo de naranja":
    "orange juice", "jus d'orange": "orange juice", "orangensaft": "orange juice", "suco de laranja": "orange juice",
    "galletas": "cookies", "biscuits": "cookies", "kekse": "cookies", "biscotti": "cookies", "biscoitos": "cookies",
    "miel": "honey", "honig": "honey", "mel": "honey", "miele": "honey", "pizza": "pizza", "tortilla": "tortilla",
    # dishes and drinks by their own names, and more everyday foods
    "huevos revueltos": "scrambled eggs", "œufs brouillés": "scrambled eggs", "oeufs brouillés": "scrambled eggs",
    "rührei": "scrambled eggs", "uova strapazzate": "scrambled eggs", "ovos mexidos": "scrambled eggs",
    "café con leche": "latte", "café au lait": "latte", "milchkaffee": "latte", "caffellatte": "latte",
    "caffè latte": "latte", "café com leite": "latte", "cappuccino": "cappuccino",
    "hamburguesa": "hamburger", "hambúrguer": "hamburger", "papas fritas": "fries", "patatas fritas": "fries",
    "frites": "fries", "pommes frites": "fries", "batatas fritas": "fries", "patatine fritte": "fries",
    "bocadillo": "sandwich", "sándwich": "sandwich", "panino": "sandwich", "sanduíche": "sandwich",
    "pan tostado": "toast", "tostadas": "toast", "torrada": "toast",
    "torradas": "toast", "omelette au fromage": "cheese omelet", "omelette": "omelet", "tortilla española":
    "spanish omelet", "brezel": "soft pretzel", "brezeln": "soft pretzels", "bier": "beer", "cerveza": "beer",
    "bière": "beer", "birra": "beer", "cerveja": "beer", "vino": "wine", "vin": "wine", "wein": "wine",
    "vinho": "wine", "marmelade": "jam", "mermelada": "jam", "confiture": "jam", "marmellata": "jam",
    "geleia": "jam", "müsli": "muesli", "muesli": "muesli", "wurst": "sausage", "würstchen": "sausage",
    "salchicha": "sausage", "saucisse": "sausage", "salsiccia": "sausage", "salsicha": "sausage",
    "spaghetti al pomodoro": "spaghetti with tomato sauce", "pasta al pomodoro": "spaghetti with tomato sauce",
    "gelato": "ice cream", "helado": "ice cream", "glace": "ice cream", "sorvete": "ice cream", "eis": "ice cream",
    "agua": "water", "eau": "water", "wasser": "water", "acqua": "water", "água": "water",
    "zumo": "juice", "jus": "juice", "saft": "juice", "succo": "juice", "suco": "juice", "fruta": "fruit",
    "fruit": "fruit", "obst": "fruit", "frutta": "fruit", "pollo asado": "roast chicken", "poulet rôti": "roast chicken",
    "ensalada mixta": "salad", "salade verte": "salad", "gemischter salat": "salad", "insalata mista": "salad",
    "croque-monsieur": "ham and cheese sandwich", "jambon-beurre": "ham sandwich",
    "torta de jamón": "ham sandwich", "licuado de plátano": "banana smoothie", "licuado": "fruit smoothie",
    "schnitzel": "pork cutlet, breaded", "kartoffelsalat": "potato salad", "apfelsaft": "apple juice",
    "orangensaft": "orange juice", "apfelkuchen": "apple pie", "birra": "beer", "birre": "beer", "bière": "beer",
    "bières": "beer", "cerveza": "beer", "cervezas": "beer", "cerveja": "beer", "pizza capricciosa": "pizza with meat",
    "mamão": "papaya", "papaya": "papaya", "soupe à l'oignon": "onion soup", "soupe à l'oignon gratinée": "onion soup",
}
FOREIGN_NUMBERS = {"un": 1, "una": 1, "uno": 1, "une": 1, "ein": 1, "eine": 1, "einen": 1, "um": 1, "uma": 1,
                   "dos": 2, "deux": 2, "zwei": 2, "due": 2, "dois": 2, "duas": 2, "tres": 3, "trois": 3, "drei": 3,
                   "tre": 3, "três": 3, "meio": 0.5, "meia": 0.5, "medio": 0.5, "media": 0.5, "mezzo": 0.5,
                   "mezza": 0.5, "halb": 0.5, "halbe": 0.5, "halben": 0.5, "demi": 0.5, "demie": 0.5}
FOREIGN_EAT = re.compile(r"\b(?:com[ií]|desayun[ée]|almorc[ée]|cen[ée]|tom[ée]i?|beb[ií]|hatte|habe|gegessen|getrunken|aß|"
                         r"mangé|(?<=ai )mange|bu|pris|mangiato|bevuto|preso|bebi|almocei|jantei)\b", re.IGNORECASE)
LANGUAGE_NAMES = {"es": "Spanish", "fr": "French", "de": "German", "it": "Italian", "pt": "Portuguese"}
ENGLISH_WORDS = {"i", "had", "a", "an", "the", "and", "for", "what", "should", "suggest", "lunch", "dinner",
                 "breakfast", "snack", "with", "some", "of", "my", "me", "ate", "have", "to", "is", "am", "i'm",
                 "please", "recommend", "eat", "cup", "two", "can", "you", "today"}

# Informal and plain names -> the text the food is grounded by (a plain name maps to the plain food).
# Informal and plain names -> the food they mean: an exact knowledge-base name where one fits (grounded
# directly), else a plainer text for the ranking. Plain single foods ("peach", "bagel") need no entry: the
# plain-name rule of Stage 1 (runtime.stages.ground.Grounder.plain_row) finds them.
ALIASES = {
    "toast": "Bread, white, toasted", "toasts": "Bread, white, toasted", "white toast": "Bread, white, toasted",
    "wheat toast": "bread, whole wheat, toasted", "whole wheat toast": "bread, whole wheat, toasted",
    "brown toast": "bread, whole wheat, toasted", "milk": "Milk, whole", "glass of milk": "Milk, whole",
    "oj": "Orange juice, raw", "orange juice": "Orange juice, raw", "coffee": "Coffee, brewed",
    "bacon": "Pork, cured, bacon, pre-sliced, cooked, pan-fried", "bacon strips": "Pork, cured, bacon, pre-sliced, cooked, pan-fried",
    "black coffee": "Coffee, brewed", "cup of coffee": "Coffee, brewed", "cup of joe": "Coffee, brewed",
    "joe": "Coffee, brewed", "americano": "Coffee, brewed", "drip coffee": "Coffee, brewed",
    "latte": "coffee, latte", "cafe latte": "coffee, latte", "flat white": "coffee, latte",
    "cappuccino": "coffee, cappuccino", "espresso": "coffee, espresso",
    "cuppa": "Tea, hot, leaf, black", "tea": "Tea, hot, leaf, black", "cup of tea": "Tea, hot, leaf, black",
    "black tea": "Tea, hot, leaf, black", "brew": "Tea, hot, leaf, black",
    "pb&j": "Peanut butter and jelly sandwich, NFS", "pbj": "Peanut butter and jelly sandwich, NFS",
    "pb and j": "Peanut butter and jelly sandwich, NFS", "pb": "Peanut butter", "peanut butter": "Peanut butter",
    "mac n cheese": "Macaroni or noodles with cheese", "mac and cheese": "Macaroni or noodles with cheese",
    "mac & cheese": "Macaroni or noodles with cheese", "macaroni and cheese": "Macaroni or noodles with cheese",
    "spag bol": "Spaghetti with meat sauce, frozen entree", "spaghetti bolognese": "Spaghetti with meat sauce, frozen entree",
    "fries": "Potato, french fries, NFS", "french fries": "Potato, french fries, NFS", "egg": "Egg, whole, cooked, scrambled", "eggs": "Egg, whole, cooked, scrambled",
    "scrambled eggs": "Egg, whole, cooked, scrambled", "fried egg": "Egg, whole, cooked, fried",
    "fried eggs": "Egg, whole, cooked, fried", "boiled egg": "Egg, whole, cooked, hard-boiled",
    "boiled eggs": "Egg, whole, cooked, hard-boiled", "hard boiled egg": "Egg, whole, cooked, hard-boiled",
    "hard-boiled egg": "Egg, whole, cooked, hard-boiled", "yogurt": "Yogurt, plain, whole milk",
    "yoghurt": "Yogurt, plain, whole milk", "greek yogurt": "Yogurt, Greek, plain, whole milk",
    "rice": "Rice, white, cooked, no added fat", "white rice": "Rice, white, cooked, no added fat",
    "oatmeal": "Cereals, oats, regular and quick, unenriched, cooked with water (includes boiling and microwaving), "
               "without salt",
    "porridge": "Cereals, oats, regular and quick, unenriched, cooked with water (includes boiling and microwaving), "
                "without salt",
    "chicken": "Chicken breast, baked, broiled, or roasted, skin not eaten, from raw",
    "chicken breast": "Chicken breast, baked, broiled, or roasted, skin not eaten, from raw",
    "salmon": "Salmon, cooked, NS as to cooking method", "grilled salmon": "Salmon, cooked, NS as to cooking method",
    "steak": "Beef, steak, NFS", "shortbread": "Cookies, shortbread, commercially prepared, plain",
    "shortbread biscuits": "Cookies, shortbread, commercially prepared, plain", "granola": "Granola, homemade", "pasta": "Pasta, cooked",
    "string cheese": "Cheese, Mozzarella, part skim", "cheese stick": "Cheese, Mozzarella, part skim",
    "cereal": "Cereal, ready-to-eat, NFS", "smoothie": "Fruit smoothie, NFS",
    # staples of other cuisines said by their own names: a maize meal mush, collard greens, glutinous rice
    "polenta": "Cornmeal mush, no added fat", "ugali": "Cornmeal mush, no added fat",
    "nshima": "Cornmeal mush, no added fat", "sadza": "Cornmeal mush, no added fat",
    "posho": "Cornmeal mush, no added fat", "sukuma wiki": "Collards, cooked, boiled, drained, without salt",
    "sticky rice": "Rice, white, glutinous, unenriched, cooked",
    "glutinous rice": "Rice, white, glutinous, unenriched, cooked",
    "a salad": "Lettuce, salad with assorted vegetables including tomatoes and/or carrots, no dressing",
    "salad": "Lettuce, salad with assorted vegetables including tomatoes and/or carrots, no dressing",
    "green salad": "Lettuce, salad with assorted vegetables including tomatoes and/or carrots, no dressing",
    "side salad": "Lettuce, salad with assorted vegetables including tomatoes and/or carrots, no dressing",
    "garden salad": "Lettuce, salad with assorted vegetables including tomatoes and/or carrots, no dressing",
    "soda": "Soft drink, cola",
    "coke": "Soft drink, cola", "pop": "Soft drink, cola", "diet coke": "Soft drink, cola, diet",
    "diet soda": "Soft drink, NFS, diet", "diet pepsi": "Soft drink, cola, diet", "coke zero": "Soft drink, cola, diet",
    "sprite": "Beverages, carbonated, lemon-lime soda, no caffeine",
    "7up": "Beverages, carbonated, lemon-lime soda, no caffeine",
    "veggies": "Classic mixed vegetables, NS as to form, cooked", "brekkie": "",
    # brand and informal names the second dev set used (each an exact knowledge-base name)
    "bread": "Bread, white", "lox": "Fish, salmon, chinook, smoked, (lox), regular",
    "smoked salmon": "Fish, salmon, chinook, smoked, (lox), regular", "chai": "Tea, hot, chai, with milk",
    "chai latte": "Tea, hot, chai, with milk", "oreos": "Cookie, chocolate sandwich", "oreo": "Cookie, chocolate sandwich",
    "lays": "Potato chips, plain", "potato chips": "Potato chips, plain", "crisps": "Potato chips, plain",
    "blt": "Bacon, lettuce, and tomato sandwich with spread", "ginger snaps": "Cookies, gingersnaps",
    "gingersnaps": "Cookies, gingersnaps", "burger patty": "Beef, ground, patty",
    "hamburger patty": "Beef, ground, patty", "dinner roll": "Rolls, dinner, plain, commercially prepared (includes brown-and-serve)",
    "dinner rolls": "Rolls, dinner, plain, commercially prepared (includes brown-and-serve)",
    "carrot sticks": "Carrots, raw", "baby carrots": "Carrots, raw", "tuna salad": "Tuna salad, made with mayonnaise",
    "hot dog": "Hot dog sandwich, NFS, on white bun", "hot dogs": "Hot dog sandwich, NFS, on white bun",
    "hotdog": "Hot dog sandwich, NFS, on white bun", "club sandwich": "Club sandwich on white",
    "turkey club": "Club sandwich on white", "macchiato": "Coffee, macchiato",
    "caramel macchiato": "Coffee, macchiato, sweetened",
    # teas and beers by their kind, spreads and sandwiches by their everyday names
    "sweet tea": "Tea, iced, brewed, black, pre-sweetened with sugar",
    "iced tea": "Tea, iced, brewed, black, unsweetened", "green tea": "Tea, hot, leaf, green",
    "earl grey": "Tea, hot, leaf, black", "english breakfast": "Tea, hot, leaf, black",
    "english breakfast tea": "Tea, hot, leaf, black", "earl grey tea": "Tea, hot, leaf, black",
    "oolong": "Tea, hot, leaf, oolong", "herbal tea": "Tea, hot, herbal", "chamomile tea": "Tea, hot, chamomile",
    "beer": "Beer", "lager": "Beer", "ale": "Beer", "stout": "Beer", "ipa": "Beer", "pilsner": "Beer",
    "pint": "Beer", "a pint": "Beer", "pint of beer": "Beer", "pint of lager": "Beer", "light beer": "Beer, light",
    "nutella": "Chocolate-flavored hazelnut spread", "hazelnut spread": "Chocolate-flavored hazelnut spread",
    "tuna melt": "Tuna salad sandwich, on bread, with cheese",
    "cheesesteak": "Cheese steak sandwich or sub on white", "philly cheesesteak": "Cheese steak sandwich or sub on white",
    "cheese steak": "Cheese steak sandwich or sub on white",
    "rye": "Bread, rye", "rye bread": "Bread, rye", "rye toast": "Bread, rye, toasted",
    "wholemeal toast": "Bread, whole wheat, toasted", "wholemeal bread": "Bread, whole wheat",
    "whole grain toast": "Bread, whole wheat, toasted", "multigrain toast": "Bread, whole wheat, toasted",
    "crusty bread": "Bread, French or Vienna", "baguette": "Bread, French or Vienna", "guac": "Guacamole, NFS",
    "guacamole": "Guacamole, NFS", "mash": "Potato, mashed, NFS", "mashed potatoes": "Potato, mashed, NFS",
    "mashed potato": "Potato, mashed, NFS", "chips": "Potato chips, plain", "honeydew": "Melons, honeydew, raw",
    "lasagne": "Lasagna with meat", "lasagna": "Lasagna with meat",
    "basmati rice": "Rice, white, cooked, no added fat", "jasmine rice": "Rice, white, cooked, no added fat",
    "long grain rice": "Rice, white, cooked, no added fat", "sushi rice": "Rice, white, cooked, no added fat",
    "protein shake": "Nutritional drink or shake, high protein, ready-to-drink, NFS", "whey protein": "Nutritional powder mix, whey based, NFS",
    "whey protein shake": "Nutritional powder mix, whey based, NFS", "protein powder": "Nutritional powder mix, high protein, NFS",
    "mountain dew": "Soft drink, fruit flavored, caffeine containing", "quiche lorraine": "Quiche with meat, poultry or fish",
    "gyro": "Gyro sandwich", "lamb gyro": "Gyro sandwich", "cold brew": "Iced Coffee, brewed",
    "iced coffee": "Iced Coffee, brewed", "chicken broth": "Soup, chicken broth, ready-to-serve",
    "tacos al pastor": "Taco or tostada with meat", "taco al pastor": "Taco or tostada with meat",
    "fish tacos": "Taco or tostada with fish", "fish taco": "Taco or tostada with fish",
    "hard shell taco": "Taco or tostada with meat", "hard shell tacos": "Taco or tostada with meat",
    "margherita": "Pizza, cheese, from restaurant or fast food, NS as to type of crust",
    "margherita pizza": "Pizza, cheese, from restaurant or fast food, NS as to type of crust",
    "cheese pizza": "Pizza, cheese, from restaurant or fast food, NS as to type of crust",
    "egg whites": "Egg white omelet, scrambled, or fried, NS as to fat",
    "scrambled egg whites": "Egg white omelet, scrambled, or fried, NS as to fat",
    # everyday, brand-like and diner names (each an exact knowledge-base name)
    "chicken parm": "Restaurant, Italian, chicken parmesan without pasta",
    "chicken parmesan": "Restaurant, Italian, chicken parmesan without pasta",
    "chicken parmigiana": "Restaurant, Italian, chicken parmesan without pasta",
    "eggplant parm": "Eggplant parmesan casserole, regular", "eggplant parmesan": "Eggplant parmesan casserole, regular",
    "jello": "Gelatin dessert", "jell-o": "Gelatin dessert", "red jello": "Gelatin dessert",
    "cool whip": "Whipped topping", "whipped cream": "Cream, whipped", "froyo": "Frozen yogurt, NFS",
    "decaf": "Coffee, brewed, decaffeinated", "decaf coffee": "Coffee, brewed, decaffeinated",
    "chili dog": "Frankfurter or hot dog sandwich, with chili, on white bun",
    "chili dogs": "Frankfurter or hot dog sandwich, with chili, on white bun",
    "cafecito": "Coffee, Cuban", "cuban coffee": "Coffee, Cuban", "fruit roll-up": "Candy, fruit leather",
    "fruit roll-ups": "Candy, fruit leather", "fruit leather": "Candy, fruit leather", "fruit snacks": "Candy, fruit snacks",
    "pudding cup": "Pudding, flavors other than chocolate, ready-to-eat",
    "queso": "Cheese dip", "queso dip": "Cheese dip", "pizza rolls": "Pizza rolls",
    "cold cut sub": "Cold cut sumarine sandwich, with cheese, lettuce, tomato and spread",
    "italian sub": "Cold cut sumarine sandwich, with cheese, lettuce, tomato and spread",
    "italian cold cut sub": "Cold cut sumarine sandwich, with cheese, lettuce, tomato and spread",
    "brat": "Bratwurst", "brats": "Bratwurst", "sake": "Alcoholic beverage, rice (sake)",
    "warm sake": "Alcoholic beverage, rice (sake)", "light beers": "Beer, light",
    "arroz con gandules": "Restaurant, Latino, Arroz con grandules (rice and pigeonpeas)",
    "rice and beans": "Restaurant, Latino, Arroz con frijoles negros (rice and black beans)",
    "chicken adobo": "Adobo, with rice", "misir wot": "Lentil curry", "dal": "Dal", "dhal": "Dal", "daal": "Dal",
    "chicken souvlaki": "Chicken or turkey shish kabob with vegetables, excluding potatoes",
    "chicken kebab": "Chicken or turkey shish kabob with vegetables, excluding potatoes",
    "lamb kebab": "Lamb shish kabob with vegetables, excluding potatoes",
    "lamb shish kebab": "Lamb shish kabob with vegetables, excluding potatoes",
    "collard greens": "Collards, NS as to form, cooked", "collards": "Collards, NS as to form, cooked",
    "ribeye": "Beef, steak, NFS", "rib eye": "Beef, steak, NFS", "ribeye steak": "Beef, steak, NFS",
    "sweet plantains": "Plantain, cooked, fat added, NS as to fat type", "maduros": "Plantain, cooked, fat added, NS as to fat type",
    "masala dosa": "Dosa (Indian), with filling", "sloppy joe": "Sloppy joe sandwich, on white bun",
    "sloppy joes": "Sloppy joe sandwich, on white bun", "potato salad": "Potato salad with egg",
    "buttered roll": "Rolls, dinner, plain, commercially prepared (includes brown-and-serve)",
    "chicken tenders": "Chicken tenders or strips, NFS", "chicken strips": "Chicken tenders or strips, NFS",
    "chicken fingers": "Chicken tenders or strips, NFS", "crab legs": "Crab", "steamed crab legs": "Crab",
    "cornish hen": "Cornish game hen, roasted, skin eaten",
    "bacon egg and cheese": "Egg, cheese, and bacon on biscuit", "bacon, egg and cheese": "Egg, cheese, and bacon on biscuit",
    "bacon egg and cheese on a bagel": "Egg, cheese, and bacon on biscuit",
    "sausage egg and cheese": "Egg, cheese, and sausage on bun",
    "sausage egg and cheese biscuit": "Egg, cheese, and sausage on biscuit",
    "ham egg and cheese": "Egg, cheese, and ham on English muffin",
    # cream as poured in coffee or tea is FNDDS's unspecified cream, not heavy cream
    "cream": "Cream, NS as to light, heavy, or half and half", "half and half": "Cream, half and half",
    "half & half": "Cream, half and half", "coffee cream": "Cream, fluid, light (coffee cream or table cream)",
    "egg roll": "Egg roll, with beef and/or pork", "egg rolls": "Egg roll, with beef and/or pork",
    "wild rice": "Wild rice, cooked",
    "oat milk latte": "Coffee, Latte, with non-dairy milk", "almond milk latte": "Coffee, Latte, with non-dairy milk",
    "soy latte": "Coffee, Latte, with non-dairy milk", "oat latte": "Coffee, Latte, with non-dairy milk",
    "oat milk cappuccino": "Coffee, Cappuccino, with non-dairy milk",
    "almond milk cappuccino": "Coffee, Cappuccino, with non-dairy milk",
    "cheese puffs": "Cheese flavored corn snacks",
    # dishes USDA names whole, and drinks by their brand-like names
    "beef and broccoli": "Beef and broccoli", "chicken and dumplings": "Chicken or turkey with dumplings",
    "liver and onions": "Liver, beef or calves, and onions", "split pea soup with ham": "Split pea and ham soup",
    "split pea and ham soup": "Split pea and ham soup", "pad thai with shrimp": "Pad Thai with seafood",
    "pad thai with chicken": "Pad Thai with chicken", "ensure": "Nutritional drink or shake, ready-to-drink (Ensure)",
    "vanilla ensure": "Nutritional drink or shake, ready-to-drink (Ensure)",
    "lactaid": "Milk, lactose free, reduced fat (2%)", "lactaid milk": "Milk, lactose free, reduced fat (2%)",
    "lactose free milk": "Milk, lactose free, reduced fat (2%)", "jarritos": "Soft drink, fruit flavored, caffeine free",
    "mexican coke": "Soft drink, cola", "buffalo wings": 'Chicken "wings" with hot sauce, from other sources',
    "hot wings": 'Chicken "wings" with hot sauce, from other sources',
    "potstickers": "Wonton, dumpling or pot sticker, fried", "pork potstickers": "Wonton, dumpling or pot sticker, fried",
    "cold cut submarine sandwich": "Cold cut sumarine sandwich, with cheese, lettuce, tomato and spread",
    "italian cold cut submarine sandwich": "Cold cut sumarine sandwich, with cheese, lettuce, tomato and spread",
    "italian submarine sandwich": "Cold cut sumarine sandwich, with cheese, lettuce, tomato and spread",
    # plain names whose plain USDA form is not what is eaten: peas are eaten cooked, onion rings fried, a pizza is
    # the cheese pizza of a restaurant (not "Pizza, cheese, stuffed crust"), a bun is a burger bun (not a bao)
    "peas": "Green peas, NS as to form, cooked", "green peas": "Green peas, NS as to form, cooked",
    "garden peas": "Green peas, NS as to form, cooked", "onion rings": "Fried onion rings",
    "pizza": "Pizza, cheese, from restaurant or fast food, NS as to type of crust",
    "pepperoni pizza": "Pizza with pepperoni, from restaurant or fast food, NS as to type of crust",
    "pizza pepperoni": "Pizza with pepperoni, from restaurant or fast food, NS as to type of crust",
    "bun": "Roll, white, hamburger bun", "fried fish": "Fish, NS as to type, fried",
    "burger": "Hamburger, NFS", "ham sandwich": "Ham sandwich on white",
    "chicken sandwich": "Chicken fillet sandwich, NFS",
    "grilled chicken sandwich": "Chicken fillet sandwich, grilled, on white bun",
    "shake": "Milk shake, fast food, flavors other than chocolate",
    "vanilla shake": "Milk shake, fast food, flavors other than chocolate",
    "chocolate shake": "Milk shake, fast food, chocolate",
    "brown rice": "Rice, brown, cooked, no added fat", "steamed broccoli": "Broccoli, fresh, cooked, no added fat",
    "veggie omelet": "Egg omelet or scrambled egg, with vegetables other than dark green and/or tomatoes, NS as to fat",
    "veggie omelette": "Egg omelet or scrambled egg, with vegetables other than dark green and/or tomatoes, NS as to fat",
    "vegetable omelet": "Egg omelet or scrambled egg, with vegetables other than dark green and/or tomatoes, NS as to fat",
    "vegetable omelette": "Egg omelet or scrambled egg, with vegetables other than dark green and/or tomatoes, NS as to fat",
    "spaghetti": "Pasta, cooked", "meatballs": "Meatballs, NS as to type of meat, with sauce",
    "chicken caesar salad": "Chicken or turkey caesar garden salad, chicken and/or turkey, lettuce, tomato, cheese, "
                            "no dressing",
    "grilled chicken salad": "Chicken or turkey garden salad, chicken and/or turkey, tomato and/or carrots, other "
                             "vegetables, no dressing",
    "chicken wrap": "Chicken fillet wrap sandwich, grilled, from fast food", "cake": "Cake or cupcake, NFS",
    "sub": "Cold cut sumarine sandwich, with cheese, lettuce, tomato and spread",
    "sausage links": "Pork sausage, link/patty, cooked, pan-fried",
    "sausage link": "Pork sausage, link/patty, cooked, pan-fried",
    "breakfast sausage": "Pork sausage, link/patty, cooked, pan-fried",
    "breakfast sandwich": "Egg, cheese, and bacon on English muffin",
    "turkey sub": "Turkey submarine sandwich, with cheese, lettuce, tomato and spread",
    "turkey submarine sandwich": "Turkey submarine sandwich, with cheese, lettuce, tomato and spread",
    "chicken tikka masala": "Chicken curry", "tikka masala": "Chicken curry", "butter chicken": "Chicken curry",
    "chicken curry": "Chicken curry", "salmon fillet": "Salmon, cooked, NS as to cooking method",
    "beef stew": "Beef stew with potatoes and vegetables including carrots, broccoli, and/or dark-green leafy; gravy",
    "corn on the cob": "Corn, sweet, yellow, cooked, boiled, drained, without salt",
    "fettuccine alfredo": "Pasta with cream sauce, restaurant", "fettucine alfredo": "Pasta with cream sauce, restaurant",
    "pasta alfredo": "Pasta with cream sauce, restaurant", "cupcake": "Cake or cupcake, NFS",
    "candy bar": "Milk chocolate candy, plain", "chocolate bar": "Milk chocolate candy, plain",
    "dark chocolate": "Dark chocolate candy", "baked sweet potato": "Sweet potato, baked, peel eaten, no added fat",
    "peanut butter and j": "Peanut butter and jelly sandwich, NFS",
    "spaghetti with meat sauce": "Spaghetti with meat sauce, frozen entree",
    "spaghetti and meat sauce": "Spaghetti with meat sauce, frozen entree",
    "cheese enchiladas": "Enchilada, just cheese, meatless, no beans, red-chile or enchilada sauce",
    "cheese enchilada": "Enchilada, just cheese, meatless, no beans, red-chile or enchilada sauce",
    "black bean soup": "Black bean soup, home recipe, canned or ready-to-serve",
    "blueberry scone": "Scone, with fruit", "glazed donut": "Doughnuts, yeast-leavened, glazed, enriched (includes honey buns)",
    "glazed doughnut": "Doughnuts, yeast-leavened, glazed, enriched (includes honey buns)",
    "steamed carrots": "Carrots, NS as to form, cooked", "cooked carrots": "Carrots, NS as to form, cooked",
    "fruit salad": "Fruit salad, fresh or raw,  excluding citrus fruits, no dressing",
    # the English reading of another language's dishes (``FOREIGN_FOODS``) and their plain foods
    "banana smoothie": "Fruit smoothie, with whole fruit and dairy",
    "pizza with meat": "Pizza with meat other than pepperoni, from restaurant or fast food, NS as to type of crust",
    "meat lovers pizza": "Pizza with meat other than pepperoni, from restaurant or fast food, NS as to type of crust",
    "onion soup": "Onion soup, French", "french onion soup": "Onion soup, French",
    "pork cutlet, breaded": "Pork steak or cutlet, breaded or floured, fried, NS as to fat eaten",
    "ramen": "Ramen bowl, NFS", "bowl of ramen": "Ramen bowl, NFS", "tonkotsu ramen": "Ramen bowl, NFS",
    "instant ramen": "Soup, ramen noodles, water added", "cup noodles": "Soup, ramen noodles, water added",
    "roll": "Rolls, dinner, plain, commercially prepared (includes brown-and-serve)",
    "blueberry muffin": "Muffins, blueberry, commercially prepared (Includes mini-muffins)",
    "clif bar": "Nutrition bar (Clif Bar)", "champagne": "Wine, sparkling", "prosecco": "Wine, sparkling",
    "sparkling wine": "Wine, sparkling", "fruit cup": "Fruit cocktail, canned, NFS",
    "celery sticks": "Celery, raw", "celery stick": "Celery, raw", "pineapple chunks": "Pineapple, raw",
    "clam chowder": "Clam chowder, New England, prepared with milk",
    "grilled chicken breast": "Chicken breast, grilled without sauce, skin not eaten",
    "fish sticks": "Fish stick, patty or nugget from restaurant, home, or other place",
    "rotisserie chicken": "Chicken, NS as to part, rotisserie, NS as to skin eaten",
    "linguine": "Pasta, cooked", "fettuccine": "Pasta, cooked", "penne": "Pasta, cooked",
    "egg white omelet": "Egg white omelet, scrambled, or fried, NS as to fat",
    "egg white omelette": "Egg white omelet, scrambled, or fried, NS as to fat",
    "fish fillet": "Fish, NS as to type, baked or broiled, no added fat", "greek salad": "Greek Salad, no dressing",
    "steamed vegetables": "Classic mixed vegetables, NS as to form, cooked",
    "mixed vegetables": "Classic mixed vegetables, NS as to form, cooked",
    "roasted vegetables": "Classic mixed vegetables, NS as to form, cooked",
    "grilled vegetables": "Classic mixed vegetables, NS as to form, cooked",
    "dinner salad": "Lettuce, salad with assorted vegetables including tomatoes and/or carrots, no dressing",
    "english muffin": "Muffin, English", "toasted english muffin": "Muffin, English",
    "roast potatoes": "Potato, roasted, NFS", "roasted potatoes": "Potato, roasted, NFS",
    "hot chocolate": "Hot chocolate / cocoa, NFS", "hot choc": "Hot chocolate / cocoa, NFS",
    "chocolate milk": "Chocolate milk, NFS", "choc milk": "Chocolate milk, NFS",
    "skinny latte": "Coffee, Latte, nonfat", "nonfat latte": "Coffee, Latte, nonfat",
    # British, Australian, Canadian and Indian English (the seventh dev set's conventions, REQUESTS.md)
    "bap": "Roll, white, soft", "barm": "Roll, white, soft", "bread roll": "Roll, white, soft",
    "bangers": "Pork sausage", "banger": "Pork sausage", "rashers": "Pork, cured, bacon, pre-sliced, cooked, pan-fried",
    "rasher": "Pork, cured, bacon, pre-sliced, cooked, pan-fried",
    "bacon sarnie": "Bacon sandwich, with spread", "bacon butty": "Bacon sandwich, with spread",
    "bacon roll": "Bacon sandwich, with spread", "bacon sandwich": "Bacon sandwich, with spread",
    "jacket potato": "Potato, baked, peel eaten", "jacket potato with cheese": "Potato, baked, peel eaten, with cheese",
    "baked potato with cheese": "Potato, baked, peel eaten, with cheese",
    "long black": "Coffee, brewed", "short black": "Coffee, espresso", "filter coffee": "Coffee, brewed",
    "double double": "Coffee, pre-lightened and pre-sweetened with sugar",
    "weet-bix": "Cereals ready-to-eat, WEETABIX whole grain cereal",
    "weetbix": "Cereals ready-to-eat, WEETABIX whole grain cereal",
    "weetabix": "Cereals ready-to-eat, WEETABIX whole grain cereal",
    "avo": "Avocado, raw", "smashed avo": "Avocado, raw", "smashed avocado": "Avocado, raw",
    "digestives": "Graham crackers", "digestive biscuits": "Graham crackers", "digestive": "Graham crackers",
    "anzac biscuits": "Cookie, oatmeal", "anzac biscuit": "Cookie, oatmeal",
    "cheese toastie": "Grilled cheese sandwich, NFS", "toastie": "Grilled cheese sandwich, NFS",
    "toasted cheese sandwich": "Grilled cheese sandwich, NFS",
    "ham and cheese toastie": "Hot ham and cheese sandwich, on bun",
    "salt and vinegar crisps": "Potato chips, other flavored", "salt and vinegar chips": "Potato chips, other flavored",
    "fish fingers": "Fish stick, patty or nugget from restaurant, home, or other place",
    "fish finger": "Fish stick, patty or nugget from restaurant, home, or other place",
    "oven chips": "Potato, french fries, from frozen, baked", "prawn crackers": "Shrimp chips",
    "cottage pie": "Shepherd's pie with beef", "sausage roll": "Pig in a blanket",
    "mince pie": "Pie, mince, two crust", "hot cross bun": "Roll, sweet, with fruit, frosted",
    "hot cross buns": "Roll, sweet, with fruit, frosted", "spring roll": "Egg roll, meatless",
    "spring rolls": "Egg roll, meatless", "brown sauce": "Steak sauce", "muesli bar": "Cereal or Granola bar, NFS",
    "peameal bacon": "Canadian bacon, cooked", "semi skimmed milk": "Milk, reduced fat (2%)",
    "semi-skimmed milk": "Milk, reduced fat (2%)", "glass of red": "Wine, red", "red wine": "Wine, red",
    "mulled wine": "Wine, red", "kebab": "Gyro sandwich", "doner kebab": "Gyro sandwich",
    "masala chai": "Tea, hot, chai, with milk", "chai tea": "Tea, hot, chai, with milk",
    "lassi": "Yogurt, liquid", "sweet lassi": "Yogurt, liquid", "mango lassi": "Yogurt, liquid",
    "raita": "Tzatziki dip", "cucumber raita": "Tzatziki dip", "chaas": "Buttermilk",
    "curd": "Yogurt, plain, whole milk", "rajma": "Kidney beans, NFS", "rajma chawal": "Kidney beans and white rice",
    "jeera rice": "Rice, white, cooked, fat added, NS as to fat type", "poha": "Rice, white, cooked, fat added, NS as to fat type",
    "paratha": "Bread, paratha, wheat", "parathas": "Bread, paratha, wheat", "aloo paratha": "Bread, paratha, wheat",
    "aloo parathas": "Bread, paratha, wheat", "bhature": "Bread, puri, wheat", "bhatura": "Bread, puri, wheat",
    "puri": "Bread, puri, wheat", "chole": "Chickpeas, from dried, fat added", "chana masala": "Chickpeas, from dried, fat added",
    "aloo gobi": "Vegetable curry", "khichdi": "Lentil curry with rice",
    "egg bhurji": "Egg omelet or scrambled egg, with vegetables other than dark green and/or tomatoes, fat added",
}
# short informal words read before the list is split ("oj", "pb", "w" for with)
SHORTHAND = {"oj": "orange juice", "pb": "peanut butter", "pb&j": "pb and j", "pbj": "pb and j", "w": "with",
             "n": "and", "bfast": "breakfast", "veg": "vegetables",
             # everyday spellings of words USDA writes otherwise ("cider donut", "a veggie omelette")
             "donut": "doughnut", "donuts": "doughnuts", "omelette": "omelet", "omelettes": "omelets",
             "sub": "submarine sandwich", "subs": "submarine sandwiches"}
# where and when something was eaten, not part of the food ("at my desk", "before bed", "at 10ish")
WHERE_WHEN = re.compile(r"\s+(?:right\s+|just\s+|straight\s+)?(?:pre|post)[\s-]+(?:a\s+|my\s+|the\s+)?(?:\w+\s+)?(?:run|workout|gym|"
                        r"game|training|practice|class|ride|swim|hike|lift|session)\s*$|"
                        r"\s+(?:(?:right|just|straight)\s+)?(?:at|before|after|on the way to|during|around|in|till|"
                        r"until)[\s-]+(?:(?:like|about|around|maybe)\s+)?(?:\d{1,2}(?::\d\d)?\s*(?:ish|am|pm)?|my desk|work|home|bed|school|the office|"
                        r"the gym|night|noon|midnight|lunchtime|the \w+|(?:my\s+|a\s+|the\s+)?(?:\w+\s+)?(?:run|workout|"
                        r"day|gym|practice|training|class|breakfast|brunch|lunch|dinner|supper|hike|swim|ride|game|shift|"
                        r"meeting|party|movie))\b.*$|\s+(?:to break (?:the|my) fast|all (?:day|morning|afternoon|evening|night)|this am|this pm|lol|lmao|haha|"
                        r"oops|rn|instead|for once|so far|for now|earlier)\b.*$|"
                        # what the person was doing ("right after lifting weights", "on the way in", "on the train")
                        r"\s+(?:right\s+|just\s+)?(?:after|before|while|during)\s+\w+ing\b.*$|"
                        r"\s+on the (?:way|train|bus|go|run|plane|subway|tube|commute|couch|sofa|porch|deck|patio|"
                        r"balcony|beach|lawn|bench|steps|stoop|sidelines)\b.*$|"
                        r"\s*,?\s*(?:and\s+)?(?:boxed|saved|packed|took|brought|wrapped)\s+(?:up\s+|home\s+)?(?:the\s+)?"
                        r"(?:rest|leftovers)\b.*$|"
                        r"\s+(?:dunked|dipped)\s+in\b.*$|"
                        # where it came from ("peanuts from the vending machine", "nutella straight from the jar")
                        r"\s+(?:(?:straight|right|fresh)\s+)?(?:from|out of|at)\s+(?:the|a|an|my|our)\s+(?:vending machine|"
                        r"jar|bag|box|tub|tin|carton|bottle|packet|pot|pan|fridge|freezer|store|shop|corner shop|"
                        r"bakery|deli|cafe|café|coffee shop|cafeteria|canteen|gas station|juice bar|food truck|"
                        r"drive[- ]?thru|market|farmers market|pub|bar|restaurant|diner|vendor|stand|cart|kiosk|"
                        r"office|break room|airport|cinema|movies|stadium|place|spot|food court|hospital|orchard|"
                        r"farm|fair|mall|station|gym|park|beach|game)\b.*$|"
                        r"\s+(?:from|at)\s+(?:the|a|my|our|his|her|their)\s+(?:[\w'-]+\s+){0,2}(?:place|spot|house|"
                        r"restaurant|truck|court|counter|joint|shop|stand|bar|cafe|café|diner|bistro|deli|bakery)\b.*$|"
                        r"\s+at\s+(?:my|our|his|her|their)\s+[\w-]+(?:'s)?(?:\s+(?:place|house))?\s*$|"
                        r"\s+(?:since|til|till)\s+(?:\d{1,2}(?::\d\d)?\s*(?:am|pm)?|midnight|noon|breakfast|lunch|this morning|"
                        r"last night|yesterday)\b.*$|"
                        r"\s+(?:counts?|doesn'?t count|does that count|if that counts)\b.*$|"
                        r"\s+to (?:mop|soak|wipe) (?:it|up|them)\b.*$|"
                        r"\s+(?:that'?s it|that'?s all|same as (?:them|him|her|everyone|the kids)|right now|just now|"
                        r"like (?:my )?(?:mom|mother|mum|grandma|grandmother|dad|nana) used to make|"
                        r"off (?:my|their|his|her|the kids'?) plates?|(?:with|for) (?:my|the) (?:friend|friends|wife|husband|"
                        r"kids?|twins|family|son|daughter|mom|dad|grandkids|granddaughter|grandson|coworkers?|boss)\b|"
                        r"(?:down|over|up) at (?:the|a|my)\b|(?:at|around) (?:one|two|three|four|five|six|seven|eight|nine|"
                        r"ten|eleven|twelve)(?: thirty| fifteen| forty[- ]five)? ?(?:am|pm|a\.m\.|p\.m\.|o'?clock)|"
                        r"(?:because|cause|cuz|since) (?:my|i|i'm|it)\b)\b.*$", re.IGNORECASE)
# a unit said without a number at the start of a food ("handful of pretzels", "mug of tea"): one of it
BARE_UNIT = re.compile(r"^\s*(?=(?:handful|mug|cup|glass|bowl|slice|plate|piece|bottle|can|tin|scoop|spoonful|bag|"
                       r"packet|box|pint|serving|portion|square|wedge|stick|bar|tub|pot|jar)\s+of\s)", re.IGNORECASE)
# food eaten on another day ("had chili yesterday", "a massive steak last night"): not today's intake
PAST_DAY = re.compile(r"\b(?:yesterday|last night|the night before|the other (?:day|night)|over the weekend|"
                      r"last (?:week|weekend|monday|tuesday|wednesday|thursday|friday|saturday|sunday)|"
                      r"(?:two|three|four|a few|a couple of|couple|\d+) days ago)\b", re.IGNORECASE)
# ... unless the clause also speaks of today ("skipped dinner last night; this morning only a coffee")
TODAY_WORDS = re.compile(r"\b(?:today|this morning|tonight|this afternoon|this evening|now|just|so far)\b", re.IGNORECASE)
# the part of a food that was eaten, said after it ("a burger but only ate half of it", "pizza, had a third")
PART_SHARES = {"half": 0.5, "a half": 0.5, "a third": 1 / 3, "a quarter": 0.25, "two thirds": 2 / 3,
               "three quarters": 0.75, "most": 0.75}
_SHARE = "|".join(sorted(map(re.escape, PART_SHARES), key=len, reverse=True))
PART_EATEN = re.compile(r"[\s,]*\b(?:but\s+|and\s+)?(?:i\s+)?(?:only\s+|just\s+)?(?:ate|had|finished|eaten|managed)\s+"
                        rf"(?:like\s+|about\s+|maybe\s+)?(?P<share>{_SHARE})(?:\s+of)?(?:\s+(?:it|them|that|the|my))?\b",
                        re.IGNORECASE)
# a food left unfinished, and the share of it eaten said in the next clause ("I didn't finish my sandwich, only had
# half", "couldn't finish my bowl of oatmeal, had like half")
UNFINISHED = re.compile(r"\b(?:(?:didn'?t|did not|couldn'?t|could not|never|can'?t|cannot)\s+(?:quite\s+|even\s+)?finish|"
                        r"left (?:most|half|a lot|some|part|much|a third|a quarter) of)\s+(?P<food>.+)$", re.IGNORECASE)
SHARE_ONLY = re.compile(r"^\s*(?:but\s+|and\s+)?(?:i\s+)?(?:only\s+|just\s+|maybe\s+|probably\s+)?(?:had|ate|drank|managed|"
                        r"finished|got through)?\s*"
                        rf"(?:like\s+|about\s+|maybe\s+|around\s+|probably\s+)?(?P<share>{_SHARE})"
                        r"(?:\s+of\s+(?:it|them|that))?\s*$", re.IGNORECASE)
# a diet named, denied or given up ("not vegetarian", "used to be vegan") is a statement, never a food eaten
DIET_NOUNS = {"vegan", "vegans", "vegetarian", "vegetarians", "veggie", "pescatarian", "pescetarian", "keto", "paleo",
              "not", "no", "longer", "anymore", "used", "to", "be", "formerly", "ex", "strict", "mostly", "kinda", "i'm",
              "am", "was", "a"}
# another language's negation before a food ("mag keinen Fisch"): a dislike, not intake
FOREIGN_NEG = {"kein", "keine", "keinen", "keinem", "nicht", "pas", "sin", "senza", "sem", "ni", "nunca", "jamais"}
# dish names that contain a list word but are one food
COMPOUND_DISHES = re.compile(
    r"\b(?:mac(?:aroni)? (?:and|n|&) cheese|fish (?:and|&|n) chips|bread and butter|pb (?:and|&) j|peanut butter "
    r"(?:and|&) jelly|peanut butter (?:and|&|n) j\b|sweet and sour|surf and turf|franks and beans|biscuits and gravy|chicken and waffles|"
    r"spaghetti and meatballs|bangers and mash|cookies and cream|salt and (?:vinegar|pepper)|half and half|"
    r"(?:bacon|sausage|ham),? egg,? (?:and|n|&) cheese|beef and broccoli|chicken and dumplings|liver and onions|"
    r"split pea (?:soup )?(?:and|with) ham(?: soup)?|"
    r"ham and cheese|pork and beans|chips and salsa|corn on the cob|(?:chicken|ham|tuna|egg|turkey|"
    r"cheese|peanut butter|bacon) (?:salad )?(?:sandwich|sub|wrap|melt|roll))\b", re.IGNORECASE)
PASTA_WITH = re.compile(r"\b(?:spaghetti|pasta|linguine|linguini|fettuccine|penne|noodles|macaroni|rigatoni|ziti|"
                        r"tortellini|ravioli|gnocchi)\s+(?:with|w/?|in)\s+(?:\w+\s+){0,2}?(?:sauce|meatballs|pesto|"
                        r"marinara|bolognese|alfredo|carbonara|clams)\b", re.IGNORECASE)
DISH_NOUNS = r"(?:sandwich|sub|wrap|omelet|omelette|pizza|salad|soup|pie|toast|bagel|burrito|quesadilla|roll|casserole|stew|curry|bowl)"
# what a dish is eaten beside, not made with: "curry with rice", "soup with a roll" are two foods
SIDE_DISH = (r"(?:(?:white|brown|basmati|jasmine|fried|steamed|garlic|sourdough|spanish|mexican|sweet potato)\s+)?"
             r"(?:rice|naan|bread|toast|fries|chips|crackers|rolls?|potatoes|mash|quinoa|couscous|tortillas?|pita|"
             r"cornbread|biscuits?)\b")
# a dish described with its own ingredients is one food ("a spinach omelette with feta", "a croissant sandwich w
# ham n cheese"), up to the next list item that has its own article or number ("..., and a coffee")
DISH_WITH = re.compile(r"\b(?:(?:sandwich|wrap|omelet|omelette|salad|burrito|bowl|quesadilla|panini|sub|tacos?|pizza|"
                       r"crepe|frittata)\s+(?:with|w/?)|"
                       # a porridge and the liquid it was cooked in: "oatmeal made with milk" (toppings after "with"
                       # stay foods of their own: "oatmeal w/ blueberries")
                       r"(?:oatmeal|porridge|grits|polenta|congee)\s+(?:made|cooked|prepared)\s+(?:with|w/?|in)(?=\s)|"
                       # a dish whose ingredients follow it: "a smoothie with banana and oat milk", "tofu scramble
                       # with spinach", "pad thai w shrimp", "a thai chicken curry w coconut milk"
                       rf"(?:smoothie|shake|scramble|stir[- ]fry|pad thai|alfredo|stroganoff|curry|soup|stew|chili|"
                       rf"fajitas?|ramen|pho)\s+(?:made\s+)?(?:with|w/?)(?!\s+(?:a\s+|some\s+|a\s+side\s+of\s+)?{SIDE_DISH}))"
                       r"\s+(?:(?!\b(?:and|n|with|w|plus|along with|&)\s+(?:a|an|some|the|"
                       r"my|one|two|three|\d+)\b)[\w' &-]){1,120}?(?=\s*(?:$|[,;+]|\b(?:and|n|with|w|plus|along with|&)\s+"
                       r"(?:a|an|some|the|my|one|two|three|\d+)\b))", re.IGNORECASE)
# what a hot drink is taken "with" is a splash or a spoonful, not a cup of its own: "coffee with milk" logs a
# splash (2 tbsp) of milk, "tea with honey" a teaspoon, unless an amount is said ("tea with 1 cup of milk")
DRINK_ADDITION_AMOUNTS = {"milk": "2 tbsp", "whole milk": "2 tbsp", "skim milk": "2 tbsp", "oat milk": "2 tbsp",
                          "soy milk": "2 tbsp", "almond milk": "2 tbsp", "cream": "1 tbsp", "creamer": "1 tbsp",
                          "half and half": "1 tbsp", "half & half": "1 tbsp", "sugar": "1 tsp", "honey": "1 tsp",
                          "sweetener": "1 tsp", "lemon": "1 slice"}
_ADDITION = "|".join(sorted(map(re.escape, DRINK_ADDITION_AMOUNTS), key=len, reverse=True))
_ADDITION_LEAD = r"(?:a\s+(?:splash|dash|drop|bit|little|spoon)\s+of\s+|some\s+|a\s+)?"
_ONE_ADDITION = rf"{_ADDITION_LEAD}(?:{_ADDITION})\b"
DRINK_ADDITION = re.compile(rf"\b(?P<drink>coffee|coffees|tea|teas|latte|espresso|americano|cappuccino|chai)\b"
                            rf"(?P<rest>\s+(?:with|w/)\s+{_ONE_ADDITION}(?:\s+(?:and|&)\s+{_ONE_ADDITION})*)",
                            re.IGNORECASE)
DRINK_ADDITION_ONE = re.compile(rf"(?P<sep>\s+(?:with|w/|and|&)\s+){_ADDITION_LEAD}(?P<what>{_ADDITION})\b",
                                re.IGNORECASE)
LIST_SPLIT = re.compile(r"\s*(?:,|;|\band then\b|\band\b|\bwith\b|\bw/|\bplus\b|\+|&|\balong with\b|\bas well as\b|"
                        r"\bon\b(?! the side| the way| my way| the go| the run| top| the (?:train|bus|plane|subway|tube|commute|couch|sofa))|\bover\b|\bn\b|"
                        r"\bin my\b(?!\s+(?:car|office|room|bed|kitchen|desk|lunch ?box|bag|house|apartment|break|"
                        r"hotel|dorm|sleep|dreams?))|\bpiled on\b)\s*", re.IGNORECASE)
# whose food it was, not part of the food ("my friend's brownie", "my smoothie", "her fries")
POSSESSIVE = re.compile(r"\b(?:my|his|her|their|our|your)\s+(?:(?:\w+\s+)?(?!(?:shepherd|chef|devil|farmer|baker|hunter|"
                        r"cook|confectioner|brewer|miller|fisherman|ploughman|shepherds)'s)\w+'s\s+)?", re.IGNORECASE)
# "a pb&j on wheat", "turkey on rye": the bread a sandwich is on, said by its kind alone, is not a food of its own
ON_BREAD_KIND = re.compile(r"\s+on\s+(?:whole[- ]?)?(?:wheat|white|rye|sourdough|multigrain|multi-grain|grain|"
                           r"pumpernickel)\b(?=\s*(?:$|[,;.!?+&]|\band\b|\bwith\b|\bw\b|\bplus\b))", re.IGNORECASE)
# the bread a burger or sandwich is served on, said with its article ("a veggie burger on a whole wheat bun")
ON_BUN = re.compile(r"\s+on\s+(?:a|an|the)\s+(?:[\w-]+\s+){0,2}?(?:bun|roll|bagel|english muffin|brioche|ciabatta|"
                    r"focaccia|baguette|pita|croissant|biscuit)\b", re.IGNORECASE)
SANDWICH_WORDS = (r"\b(?:sandwich\w*|subs?|wraps?|pb\s*(?:&|and|n)\s*j|pbj|blt|burgers?|bagels?|toast|melt|club|panini|hoagie|"
                  r"hero|roll|bun|pitas?|tacos?|burritos?|quesadillas?|(?:bacon|sausage|ham),? egg,? (?:and|n|&) cheese|"
                  # a hot dog is the sandwich (USDA's "Hot dog sandwich, ... on white bun"): its bun is not a food more
                  r"hot ?dogs?)\b")
GOALS = re.compile(r"\b(?:lose|losing|lost) (?:some )?weight|\bweight loss\b|\bon a diet\b|\bdieting\b|\bcutting\b|"
                   r"\bbulking\b|\b(?:gain|build|building) muscle\b|\beat(?:ing)? (?:healthier|healthy|better|clean)\b|"
                   r"\bbe(?:ing)? healthier\b|\bwatching my weight\b|\btraining for\b|\b(?:drop|lose|losing|shed|dropping) "
                   r"(?:\d+|a few|some|a couple(?: of)?)\s*(?:lbs?|pounds|kilos?|kg|stone)\b|\bkeep(?:ing)? kosher\b|"
                   r"\bkosher\b|\bhalal\b", re.IGNORECASE)

# what a person tells the robot to do on the way ("ask the guest at reception", "check the pantry"): the agent's
# planner acts on it; for the assistant it is neither food nor an ask
AGENT_DIRECTIVE = re.compile(r"^(?:please\s+)?(?:ask|check|look in|look at|go to|go and|search|see what's in|"
                             r"find out|have a look)\b", re.IGNORECASE)
FILLER = re.compile(r"^(?:hi|hello|hey|hiya|yo|thanks|thank you|thx|please|pls|plz|ok|okay|hmm+|um+|uh+|so|well|"
                    r"nvm|never ?mind|are you there|you there|i'm (?:so |really )?(?:stuffed|full)|stuffed|"
                    r"i (?:don't|do not) have (?:it|that|one|any)|not that hungry|not very hungry|"
                    r"help|help me|please help|what now|now what|anyway|good morning|good evening|oh|ah|lol|"
                    r"any ideas|ideas|thoughts|cheers|yes|no|sure|right|hm+|erm|quick question|question|"
                    r"where do i (?:even )?start|idk|i don'?t know|no idea|any meal|whatever meal|"
                    r"(?:i|we) (?:only )?have (?:about |like )?\d+ ?(?:min|mins|minutes|hours?)|i'?m in a (?:hurry|rush))"
                    r"(?:[\s,!.?]+(?:hi|hello|hey|thanks|please|ok|okay|hmm+|so|help|now|what now|well|anyway|there|"
                    r"assistant|me|guys))*[\s!.?,]*$", re.IGNORECASE)
EAT_VERB = re.compile(r"\b(?:had|have had|ate|eaten|eat|drank|drunk|drink|having|eating|drinking|grabbed|snacked on|"
                      r"settled for|ended up with|opted for|"
                      r"consumed|finished|munched|i'm having|just had|got|devoured|nibbled on|tried|chugged|snacking on|"
                      r"so far(?: only| just)?|"
                      # "breakfast was ...", "brekkie was ...": any meal word (informal ones too) before was/were
                      rf"(?:{_MEAL_ALT})\s+(?:was|were))\b|\b(?:{_MEAL_ALT})\s*:", re.IGNORECASE)   # "Lunch: tuna salad"
ASK = re.compile(r"\b(?:what (?:\w+ ){1,2}(?:should|can|could|do|shall) (?:i|we) (?:eat|have|make|cook|pack|get|bring|order)|whats|what(?:'s| is) (?:a |an |the )?(?:good|best|safe|ok|okay|fine|healthy|quick|easy|decent|nice)|suggest|recommend|(?:i'm |i am |im )?(?:so |really |very )?(?:hungry|starving|famished)|what(?:'s| is)? (?:for|next)\b|what (?:should|can|could|shall|do) (?:i|we)\b|what (?:i|we) (?:could|can|should|might) (?:eat|have|make|cook)\b|what to|what (?:should|can|could|do|shall) (?:i|we) (?:eat|have|make|cook|get|do)|"
                 r"what(?:'s| is) (?:good|best|a good|safe|ok|okay|fine|healthy)|give me|sort out|"
                 r"(?:planning|cooking|making|prepping|fixing|throwing together)\s+(?:a|an|him|her|them|us|me)\s+(?:\w+\s+){0,2}?(?=(?:breakfast|lunch|dinner|supper|snack|brunch)\b)|anything (?:for|to|good|light|healthy|quick|with|i can)|ideas? for|any ideas|plan|what about|what for|"
                 r"what to (?:eat|have|make|cook)|help me (?:pick|choose|plan|with)|i(?:'d| would) like|i want|"
                 r"i need|can (?:you|i) (?:get|have)|could you|can you|how about|options for|thoughts on|"
                 r"something (?:for|to|light(?:er)?|health(?:y|ier)|quick(?:er)?|with|high|low|filling|else|different|"
                 r"small(?:er)?|simple|sweet|savou?ry|warm|hot|cold|fresh)|make me|"
                 r"looking for|need (?:a|an|some)|want (?:a|an|some)|ideas|"
                 r"(?:breakfast|brunch|lunch|dinner|supper|snack|meal) idea|what should|what can|what could|"
                 r"what do you|tell me)\b", re.IGNORECASE)
NEGATED_MEAL = re.compile(r"\b(?:skipped|skip|missed|pass on|passing on|didn'?t have|did not have|didn'?t eat|did not eat|haven'?t had|"
                          r"never got|didn'?t get|did not get|never ate|never had|"
                          r"not eating|not having|no time for|"
                          r"have not had|no|without|forgot|never had)\s+(?:my\s+|any\s+|a\s+|the\s+)?"
                          r"(?:(?:usual|morning|afternoon|evening|late|early|mid-morning)\s+)?"
                          r"(?:(?:breakfast|brekkie|lunch|dinner|supper|snack|brunch)\s*(?:,|and|&|or)\s*(?:my\s+)?)*"
                          r"(breakfast|brekkie|lunch|dinner|supper|snacks?|brunch)\b", re.IGNORECASE)
NOTHING_EATEN = re.compile(r"\b(?:(?:didn't|did not|haven't|have not|havent|didnt)\s+(?:eat(?:en)?|had)\s+"
                           r"(?:anything|a thing|yet|today)|nothing\s+(?:yet|today|so far|at all|since)|(?:i've|i have)?"
                           r"\s*eaten nothing|ate nothing|had nothing|not eaten (?:yet|today)|empty stomach|"
                           r"haven't eaten|have not eaten|fasted|fasting|zero food|no food|nothing(?!\s+(?:too\s+)?(?:heavy|fancy|big|spicy|fried|greasy|sweet|"
                           r"complicated|special|crazy|rich|with)\b))\b", re.IGNORECASE)
NEGATED_EAT = re.compile(r"\b(?:(?:meant|planned|planning|plan|wanted|was going|were going|am going|i'm going|was supposed|supposed) to|"
                         r"was gonna|i'm gonna|gonna)\s+(?:have|eat|make|cook|get|grab|order|meal prep|prep|prepare|bake|try)\b|"
                         r"\b(?:didn'?t|did not|haven'?t|have not|hasn'?t|never|won'?t|not|decided not to|couldn'?t|"
                         r"could not|can'?t|cannot|"
                         r"don'?t|do not)\s+(?:\w+\s+)?(?:eat|eaten|eating|have|had|having|finish|finished|touch|cook|drink|"
                         r"drank|drinking|"
                         r"cooked|order|ordered)\b|\b(?:passed on|turned down|said no to|resisted|skipped)\b|"
                         r"\bgave up (?:on )?\w+|\bleft (?:the|my) \w+(?: \w+)? (?:on the plate|uneaten|behind)\b|"
                         r"^\s*no\s+(?:\w+\s+){1,3}(?:today|yet|so far|all day)\b(?!\s*(?:please|pls|plz|for me|thanks|thx))|"
                         r"\bgoing to have\b.*\bbut (?:didn'?t|did not)\b", re.IGNORECASE)
EXCEPT = re.compile(r"\b(?:except(?: for)?|but|just|only|apart from|other than|besides|save for|unless|settled for|"
                    r"ended up (?:with|having|eating|getting)|opted for|went with)\b\s+"
                    r"(?!didn|did not|not|never|no\b|forgot|ran out|changed|decided|it\b|that\b|was\b|wasn't|couldn|"
                    r"could not|got busy|fell asleep|overslept)(?:had\s+|a\s+bit\s+of\s+)?",
                    re.IGNORECASE)
# chit-chat that carries nothing to act on (a clause of only these words is filler)
CHAT_WORDS = {"kiddo", "kiddos", "kid", "kids", "hubby", "wife", "husband", "partner", "bf", "gf", "boyfriend", "girlfriend",
              "roommate", "roomie", "coworker", "coworkers", "family", "friends", "mom", "dad", "grandma", "grandpa",
              "busy", "good", "great", "fine", "tired", "huge", "big", "work", "gym", "day", "week", "late", "early",
              "rough", "long", "sick", "full", "stuffed", "been", "too", "pretty", "kinda", "honestly", "lol", "haha",
              "ugh", "whatever", "anyway", "yesterday", "morning", "afternoon", "evening", "night", "tonight",
              "ago", "hours", "hour", "bit", "little", "lot", "much", "more", "less", "though", "tho", "quite", "oops",
              "light", "heavy", "small", "filling", "greasy", "so", "was", "were",
              "feeling", "feel", "meh", "ok", "okay", "nice", "yum", "yummy", "delicious", "amazing", "hmm", "oops",
              "classic", "lmao", "rn", "em", "them", "tbh", "don't", "judge", "sorry", "starving", "now", "today",
              "sometimes", "faves", "fave", "favorite", "favourite", "sunshine", "hey", "hello", "hiya"}
NOT_HUNGRY = re.compile(r"\bnot (?:hungry|in the mood) for\b|\bnot (?:really |very |that )?hungry"
                        r"(?: (?:tonight|today|this morning|this evening|right now|now|yet))?(?=\s*(?:,|\.|$|and\b|so\b|only\b|just\b|but\b|except\b))|\bno (?:dessert|sweets) (?:for me|tonight|today)\b",
                        re.IGNORECASE)

# the words that change what the parser reads; a request word one typo away from one of them (a letter missing,
# added, changed or two swapped) is read as it when it has at least RESPELL_MIN_CHARS letters ("alergic",
# "allergie", "vegitarian", "breakfsat"); inflections that must stay as typed are listed too
CUE_WORDS = ["allergic", "allergy", "allergies", "intolerant", "intolerance", "vegetarian", "vegetarians",
             "pescatarian", "breakfast", "breakfasts", "dinner", "dinners", "supper", "diabetes", "diabetic",
             "diabetics", "hypertension", "celiac", "coeliac", "gluten", "shellfish", "peanuts", "peanut", "lactose",
             "protein", "calories", "sodium", "cholesterol"]
RESPELL_MIN_CHARS = 6
# an ask's time words: "what can I eat tonight" asks for dinner ("last night" is intake, never an ask)
ASK_TIME_MEALS = {"tonight": "dinner", "this evening": "dinner", "later tonight": "dinner", "this afternoon": "snack",
                  "at noon": "lunch", "at midday": "lunch", "this morning": "breakfast", "tomorrow morning": "breakfast",
                  "in the morning": "breakfast"}
ASK_TIME = re.compile(r"\b(?:" + "|".join(sorted(map(re.escape, ASK_TIME_MEALS), key=len, reverse=True)) + r")\b",
                      re.IGNORECASE)

# allergies
ALLERGY_CUE = re.compile(r"\ballerg(?:ic|y|ies)\b|\bintoleran(?:t|ce)\b|\bceliac\b|\bcoeliac\b|\banaphyla|\bswell|"
                         r"\bhives\b|\breaction\b|\bepipen\b|\bbreaks? me out\b|\bmakes? me sick\b|"
                         r"\bcan(?:'t|not| not) (?:have|eat|tolerate)\b|\bsensitive to\b|\bsensitivity\b",
                         re.IGNORECASE)
# questions about the assistant itself, not about food ("can you hear me", "what can you do")
META_QUESTION = re.compile(r"^(?:can you hear me|are you (?:there|a robot|real|listening|working)|what can you do|"
                           r"who are you|what are you|how do (?:you|i use you|i use this)|what do you do|is this working)"
                           r"[\s?!.]*$", re.IGNORECASE)
# someone else eating ("my sister got the rest", "the kids had pizza"): not the person's intake
SOMEONE_ELSE_ATE = re.compile(r"^(?:and\s+|but\s+)?(?:my|our|the)\s+(?:sister|brother|friend|friends|wife|husband|kids?|"
                              r"son|daughter|mom|mum|dad|partner|roommate|family|boyfriend|girlfriend|colleague|"
                              r"coworker|dog|cat|toddler|baby|little one|grandson|granddaughter|grandkids)\s+"
                              r"(?:only\s+|just\s+|also\s+|barely\s+|hardly\s+|already\s+)?"
                              r"(?:got|had|ate|took|finished|drank|wanted|is having|are having)\b|"
                              r"^(?:he|she|they)\s+(?:only\s+|just\s+|also\s+)?(?:got|had|ate|took|finished)\b", re.IGNORECASE)
# "no soda today", "no snacks yet": a day's abstinence, not a dislike
TODAY_ONLY = re.compile(r"\b(?:today|yet|so far|all day|this morning|since breakfast|since lunch)\b"
                        r"(?!\s*(?:please|pls|plz|for me|thanks|thx))", re.IGNORECASE)
# "only water all day", "just a salad": after a negation, what was eaten after all
ONLY_LEAD = re.compile(r"^\s*(?:but\s+)?(?:only|just)\s+(?:had\s+|ate\s+|drank\s+)?", re.IGNORECASE)
# a clause after a skipped meal that opens with when it was eaten ("skipped dinner; this morning only a coffee")
TIME_LEAD = re.compile(r"^\s*(?:but\s+|and\s+)?(?:this morning|in the morning|at noon|at lunch(?:time)?|last night|this "
                       r"evening|this afternoon|earlier(?: today)?|today|for (?:breakfast|lunch|dinner|a snack))\s*[,:-]?\s*"
                       r"(?:i\s+)?(?:only|just)?\s*(?:had|ate|drank|grabbed)?\s+", re.IGNORECASE)
# what was eaten after a fast or a skipped meal, in the same clause ("fasting till 2, then a bowl of soup")
THEN_ATE = re.compile(r"(?:,|;)?\s*\b(?:and\s+)?then\s+(?:i\s+)?(?:had\s+|ate\s+|grabbed\s+|drank\s+)?", re.IGNORECASE)
# who or what a meal is for, in an ask ("dinner for two", "snacks for a long hike")
ASK_PURPOSE = re.compile(r"\bfor (?:a |the |my |our )?(?:\w+\s+)?(?:two|three|four|\d+|us|family|kids|hike|trip|road|work|"
                         r"school|office|gym|flight|drive|week|night|party|game|crowd|people|guests)\b|"
                         r"\ba couple(?: of)?\b|\bseveral\b|\bsome\b|\bpre[- ]workout\b|\bpost[- ]workout\b|"
                         r"\bmidnight\b|\bafternoon\b|\bmorning\b|\bevening\b|\bok\b|\bokay\b|\bfine\b|\bis\b",
                         re.IGNORECASE)
# an allergy denied ("no allergies", "not allergic to anything", "not an allergy tho"): nothing becomes an allergy
# The denial's own span is taken out of the clause, and what is left is read as usual: "no allergies except
# shellfish", "not allergic to anything but peanuts", "not an allergy, it's celiac" keep shellfish, peanuts, gluten.
NO_ALLERGY = re.compile(r"\bno (?:food |known |real )?allerg(?:y|ies)\b|\bnot allergic to (?:anything|any food)(?: else)?\b|"
                        r"\ballergic to nothing(?: else)?\b|\bnothing i'?m allergic to\b|\bnot (?:an? )?allerg(?:y|ic|ies)\b",
                        re.IGNORECASE)
# what reopens an allergy after its denial ("no allergies except shellfish")
ALLERGY_REOPEN = re.compile(r"\b(?:except(?: for)?|apart from|other than|besides|save for|but|only)\b", re.IGNORECASE)
# where an allergy clause goes on to a dislike ("allergic to shellfish and also hate fish")
DISLIKE_TURN = re.compile(r"\s*(?:,|\band\b|\bbut\b)?\s*(?:also\s+|i\s+)?(?:hate|hates|dislike|dislikes|don'?t like|"
                          r"can'?t stand|not a fan of)\b.*$", re.IGNORECASE)
# an allergen the person says they can have ("tree nut allergy (peanuts are fine though)", "I can eat eggs"): not
# an allergy, even where a broader word ("nuts") would have covered it
# Only a short noun phrase right after a comma, a bracket or "but/though", never one holding "allergy" or a
# relative pronoun, and never in a question; "can eat/have" must be followed by the allergen itself.
ALLERGEN_OK = re.compile(r"(?:^|[,;(]\s*|\b(?:but|though|tho)\s+)(?P<x>(?:[a-z]+\s+)?[a-z]+)\s+(?:are|is|'re|'s)\s+"
                         r"(?:totally\s+|perfectly\s+|all\s+)?(?:fine|ok|okay|safe|no problem|not a problem)\b|"
                         r"(?:\bi\s+|^|,\s*|\bbut\s+)can\s+(?:eat|have)\s+(?P<y>[a-z]+)\b"
                         r"(?!\s+(?:except|but|apart|other|besides|save|and get|and end))", re.IGNORECASE)
NOT_OK_WORDS = re.compile(r"\b(?:allerg\w*|which|that|who|my|his|her|their|nothing|zero|none|no|hives|anaphyla\w*|"
                          r"reactions?)\b", re.IGNORECASE)
# allergen nouns a misspelling of which is read as the noun inside an allergy clause ("allergic to egss")
ALLERGEN_NOUNS = ["eggs", "peanuts", "peanut", "dairy", "wheat", "shellfish", "sesame", "almonds", "walnuts",
                  "cashews", "shrimp", "gluten", "lactose", "salmon", "lobster", "pecans", "soybeans"]
ALLERGEN_WORDS = [   # (pattern, user-level key); longer phrases first
    (r"tree[- ]?nuts?|almonds?|walnuts?|cashews?|pecans?|pistachios?|hazelnuts?|macadamias?|brazil nuts?", "tree_nuts"),
    (r"peanuts?|peanut butter|groundnuts?", "peanuts"),
    (r"shellfish|seafood|clams?|mussels?|oysters?|scallops?|squid|calamari|octopus|molluscs?|mollusks?", "shellfish"),
    (r"crustaceans?|shrimps?|prawns?|crabs?|lobsters?|crayfish|crawfish", "crustacean_shellfish"),
    (r"nuts?", "nuts"),
    (r"dairy|milk|lactose|cheese|casein|whey", "milk"),
    (r"eggs?", "egg"),
    (r"fish|salmon|tuna|cod", "fish"),
    (r"wheat", "wheat"),
    (r"bread|pasta|flour", "gluten"),        # gluten's label covers wheat, barley and rye alike
    (r"gluten|celiac|coeliac", "gluten"),
    (r"soy|soya|soybeans?|tofu", "soybeans"),
    (r"sesame|tahini", "sesame"),
]
ALLERGEN_RX = [(re.compile(rf"\b(?:{p})\b", re.IGNORECASE), k) for p, k in ALLERGEN_WORDS]
# "less of a nutrient" however a person says it: a verb of cutting down before it ("cut back on carbs", "go easy on
# the salt", "avoiding sugar"), keeping it low after it ("keep carbs down", "keeping my sodium in check"), or an
# adjective of little before it ("minimal carbs", "not too many carbs"); ``noun`` is the nutrient's alternation
_LESS_VERB = (r"cut|cuts|cutting|reduce|reducing|limit|limiting|watch|watching|avoid|avoiding|minimi[sz]e|minimi[sz]ing|"
              r"lower|lowering|go easy on|going easy on|easy on|careful (?:with|about)|mindful of|lay off|laying off|"
              r"ditch|ditching|skip|skipping|stay away from|staying away from|steer clear of|trying to (?:avoid|limit)")
_LESS_AFTER = r"low|lower|down|in check|under control|to a minimum|minimal|light|manageable|reasonable"
_LESS_ADJ = r"minimal|minimum|not (?:too |that |so )?many|not (?:a lot of|much)|hardly any|barely any|very few|few|fewer|less|low on"


def less_of(noun: str) -> str:
    """A regex for the ways of asking for less ``noun`` (an alternation such as ``carbs?|carbohydrates?``)."""
    return (rf"\b(?:{_LESS_VERB})\s+(?:back on |down on |out |out on )?(?:my |the |on |all |any )?(?:{noun})\b|"
            rf"\b(?:keep|keeps|keeping|kept|keep my|keeping my|keep the|keeping the)\s+(?:my |the )?(?:{noun})"
            rf"(?:\s+intake|\s+count)?\s+(?:{_LESS_AFTER})\b|"
            rf"\b(?:{_LESS_ADJ})\s+(?:{noun})\b|\b(?:{noun})[- ](?:conscious|light|smart)\b")


CONDITION_RX = {"diabetes": re.compile(r"(?<!pre-)(?<!pre )\bdiabet(?:es|ic)\b|\bblood sugar\b|\bt[12]d\b|"
                                       r"\btype (?:1|2|one|two|i|ii)\b(?! (?:of|kind|sort|food|meal|fat))", re.IGNORECASE),
                "hypertension": re.compile(r"\bhypertensi(?:on|ve)\b|\bhigh blood pressure\b|\bhigh bp\b|\bhbp\b|"
                                           r"\b(?:blood pressure|bp)(?:'s| is| has been| was| been| runs| tends to run| is running| running)*\s+(?:been\s+)?"
                                           r"(?:high|up|elevated|through the roof)\b|"
                                           r"\b(?:blood pressure|bp) and (?:my )?[a-z]{4,15} (?:are |is |both |are both )*"
                                           r"(?:high|up|elevated)\b", re.IGNORECASE),
                "obesity": re.compile(r"\bobes(?:e|ity)\b", re.IGNORECASE)}
DIET_RX = {"vegan": re.compile(r"\bvegan\b|\bplant[- ]based\b|\bno animal products\b", re.IGNORECASE),
           "vegetarian": re.compile(r"\bvegetarian\b|\bveggie\b(?!\s+(?:burger|wrap|pizza|sandwich|omelet|stir))|"
                                    r"\bno meat\b|\bdon'?t eat meat\b|\bmeat-free\b|\bmeatless\b", re.IGNORECASE),
           "pescatarian": re.compile(r"\bpesc[ae]tarian\b|\b(?:eat|have|do) fish but (?:no|not) (?:other |any other )?meat\b|"
                                     r"\bno meat (?:but|except|other than) (?:fish|seafood)\b|\bfish but no meat\b|"
                                     r"\bvegetarian,? (?:except|but|apart from|other than|plus) (?:for )?(?:fish|seafood)\b|"
                                     r"\bvegetarian\b[^.!?]{0,10}\b(?:but|except|though|plus)\b[^.!?]{0,20}\b(?:eat|have|do|"
                                     r"allow)\s+(?:fish|seafood)\b|"
                                     r"\b(?:i\s+)?(?:don'?t|do not|never) eat meat\b[^.!?]{0,25}?\b(?:only|but|except|just|"
                                     r"apart from|other than)\b[^.!?]{0,15}?\b(?:fish|seafood)\b",
                                     re.IGNORECASE),
           # "cut back on salt", "keeping my sodium low", "less sugar": less_of() below
           "low_sodium": re.compile(r"\blow[- ](?:sodium|salt)\b|\blow in (?:sodium|salt)\b|"
                                    r"\b(?:sodium|salt)[- ]restrict(?:ed|ion)\b|\brestrict(?:ed|ing)? (?:my )?(?:sodium|salt)\b|"
                                    r"\bsalt[- ]free\b|\bno salt\b|" + less_of(r"salt|sodium|salty (?:food|foods|stuff)"),
                                    re.IGNORECASE),
           "low_sugar": re.compile(r"\blow[- ]sugar\b|\blow in sugar\b|\bsugar[- ]free\b|\bno (?:added )?sugar\b|"
                                   r"\b(?:quit|quitting) (?:back on |down on |out )?(?:my )?sugar\b|"
                                   + less_of(r"sugar|sugars|sweets"), re.IGNORECASE)}
# what the person did, not what they ate ("just finished a 10k run", "got back from the gym", "after yoga")
ACTIVITY = re.compile(r"^\s*(?:(?:i|we)(?:'ve| have)?\s+)?(?:just\s+)?(?:finished|got back from|came back from|back from|"
                      r"did|done with|home from|got home from|off to|going to|heading to)\s+(?:a\s+|an\s+|my\s+|the\s+|"
                      r"some\s+)?(?:[\w.-]+\s+){0,2}?(?:run|race|marathon|workout|gym|hike|ride|swim|walk|jog|practice|"
                      r"training|session|class|game|shift|lift|lifting|yoga|pilates|spin|match|crossfit|bike ride)\b"
                      r"[^,;.]*$", re.IGNORECASE)
# the time it is now, as a request says it ("it's 3pm", "it's almost noon", "it is now 7:30 pm")
CLOCK_NOW = re.compile(r"\b(?:it'?s|it is|its|now|it's now|it is now|currently|right now it'?s|"
                       # "just got home from the gym at 7pm": the time one has just arrived is now
                       r"just\s+(?:got|came|arrived|finished|woke up|got off|landed)\b[^.,;?!\d]{0,40}?\s+at)\s+(?:now\s+)?"
                       r"(?:almost\s+|nearly\s+|about\s+|around\s+|past\s+|just after\s+|after\s+|like\s+)?"
                       r"(?:(?P<h>\d{1,2})(?::(?P<m>\d\d))?\s*(?P<ap>am|pm|a\.m\.|p\.m\.)?(?![\w:])|(?P<word>noon|midnight|midday)\b)",
                       re.IGNORECASE)
# a habit, present tense: "i still eat chicken", "I do eat eggs", "we only eat fish on fridays"
HABIT_EAT = re.compile(r"^\s*(?:but\s+|and\s+|though\s+)?(?:i|we)\s+(?:(?:still|do|also|can|only|usually|normally|mostly|"
                       r"sometimes|often|never|rarely|always)\s+(?:eat|drink)|(?:still|can|usually|normally|mostly|"
                       r"sometimes|often|never|rarely|always)\s+have)\b", re.IGNORECASE)   # "I also have a banana" is intake
HEDGED_DIET = re.compile(r"\b(?:mostly|mainly|largely|kinda|kind of|sort of|semi|semi-|part-time|sometimes|almost|"
                         r"trying to be|trying to go|wannabe)\s*$", re.IGNORECASE)
NEGATION_BEFORE = re.compile(r"\b(?:not|no|don't|dont|do not|isn't|am not|i'm not|never|without|used to be|no longer|"
                             r"formerly|stopped being|gave up being|quit being)\s+(?:\w+\s+){0,2}$",
                             re.IGNORECASE)
LIKE_RX = re.compile(r"(?:^|[,;]\s*|\b(?:and|but)\s+|\bi\s+(?:really\s+|do\s+|also\s+|just\s+|absolutely\s+)?)(?:love|adore|enjoy)\s+"
                     r"(?P<x>[^.,;!?]+)|\bi\s+(?:really\s+|do\s+|also\s+|just\s+)?(?:like|prefer|fancy|dig)\s+"
                     r"(?P<y>[^.,;!?]+)|\b(?:(?:i'm|i am|im)\s+)?(?:a\s+)?(?:big\s+|huge\s+)?(?:fan of|sucker for|into|"
                     r"crazy about)\s+(?P<z>[^.,;!?]+)", re.IGNORECASE)
DISLIKE_RX = re.compile(r"(?:^|[,;]\s*|\b(?:and|but)\s+(?:also\s+)?|\b(?:i|who)\s+(?:really\s+|just\s+|also\s+|kinda\s+)?)(?:hates?|"
                        r"dislikes?|detests?|loathes?|can't stand|cannot stand)\s+(?P<x>(?:(?!\bbut\b)[^.,;!?])+)|"
                        r"\bnothing (?:too )?(?P<u>spicy|fried|greasy|sweet|fishy|raw|deep[- ]fried)\b|\bi\s+(?:don't|do not|won't|never|dont)\s+"
                        r"(?:like|want|eat|do)\s+(?P<y>[^.,;!?]+)|\bnot (?:a (?:big |huge )?fan of|into)\s+"
                        r"(?P<z>[^.,;!?]+)|\b(?:sick|tired) of\s+(?P<w>[^.,;!?]+)|\bi\s+(?:try to\s+|always\s+|usually\s+)?(?:avoid|stay away from|"
                        r"steer clear of|gave up|cut out)\s+(?!(?:carbs?|carbohydrates?|sugars?|salt|sodium|fats?|calories|"
                        r"gluten|sweets|junk)\b)(?P<s>[^.,;!?]+)|^(?:and\s+|also\s+|please\s+|but\s+)?(?:no|without|"
                        r"hold the|skip the|nothing with|avoid|avoiding)\s+(?P<v>[a-z][a-z ]{1,30})|"
                        # "zucchini, squash, beets are a hard no", "bell peppers are gross", "coconut anything = no"
                        r"(?:^|:\s*|\band\s+)(?P<t>[a-z][a-z ,&']{1,60}?)\s+(?:(?:is|are)\s+(?:a\s+)?(?:hard\s+|big\s+|definite\s+)?"
                        r"(?:no(?!\s+(?:good|longer|more|big|problem|issue|fun))|nope|gross|disgusting|nasty|off limits|a no-go|no-go)|"
                        r"=\s*(?:no|nope|nah)|gross(?:es)? me out)\b",
                        re.IGNORECASE)
LIKE_EQ = re.compile(r"(?:^|[.;]\s*)(?P<x>[a-z][a-z ,&']{1,60}?)\s*=\s*(?:yes|yum|love)\b", re.IGNORECASE)
NOT_DISLIKE = re.compile(r"^(?:idea|ideas|time|cooking|more|less|rush|problem|problems|worries|thanks|way|money|"
                         r"energy|appetite|pressure|clue|plans?|preference|preferences|restrictions?|allerg\w*|"
                         r"big deal|hurry|fuss|oven|stove|kitchen|one|thing|things|matter)\b", re.IGNORECASE)
# "had a nut-free granola bar": a food eaten that is free of an allergen says nothing about the person
FREE_OF_EATEN = re.compile(r"\b(?:had|ate|grabbed|drank|got|having|eating|bought|tried)\s+(?:a|an|the|some|my|\d+)\s+"
                           r"(?:[\w-]+\s+){0,2}?[\w]+[- ]free\s+\w+", re.IGNORECASE)
# allergen nouns' misspellings that are other common words ("daily" is one letter from "dairy")
NOT_ALLERGEN_TYPO = {"daily", "fishy", "wheats", "milky", "eggy", "dairy"}
FREE_OF = re.compile(r"\b(?:gluten|dairy|nut|peanut|egg|soy|wheat|lactose|shellfish|fish|sesame|milk)[- ]free\b",
                     re.IGNORECASE)
SOMEONE_ELSE = re.compile(r"\bruns in (?:my|the) family|\bfamily history|\bmy (?:mom|mum|mother|dad|father|wife|husband|"
                          r"son|daughter|brother|sister|friend|grandma|grandpa|grandmother|grandfather|parents?|kids?|"
                          r"partner|boss|aunt|uncle|roommate)(?:'s)?\s+(?:has|have|is|had|was)\b", re.IGNORECASE)
# a meal for the household: what others have counts for it ("my husband has diabetes ... dinner for both of us")
SHARED_MEAL = re.compile(r"\bfor (?:both of us|the two of us|us both|us all|all of us)\b|"
                         r"\b(?:cooking|making|fixing|preparing|prepping|planning)\s+(?:him|her|them)\b", re.IGNORECASE)
# someone else's condition said in the present ("my husband has diabetes"), not a family history or a past one
OTHERS_NOW = re.compile(r"\bmy (?:mom|mum|mother|dad|father|wife|husband|son|daughter|brother|sister|partner|"
                        r"boyfriend|girlfriend|roommate)(?:'s)?\s+(?:has|have|is)\b", re.IGNORECASE)
PREDIABETES = re.compile(r"\bpre-?\s?diabet\w*", re.IGNORECASE)
ENERGY_UNIT = r"(?:kilocalories|kilocalorie|calories|calorie|k?cals?)"   # longest first: "calorie" is not "cal"
_UNIT = rf"(?:{ENERGY_UNIT}|grams?|g|milligrams?|mg)\b"
_NUTRIENT = r"(?:carbs?|carbohydrates?|sodium|salt|fat|sugars?|protein|calories|kcal)"
_BELOW = (r"(?:under|below|less than|less then|fewer than|at most|no more than|no more then|not more then|no higher than|"
          r"max(?:imum)?(?: of)?|up to|not more than|within|<|"
          r"≤|tops|lower than|not over|under about|around|about)")
LIMIT_MAX = re.compile(rf"{_BELOW}\s*(?P<n>\d+(?:[.,]\d+)?)\s*(?P<u>{_UNIT})?\s*(?:of\s+)?(?P<what>{_NUTRIENT})?",
                       re.IGNORECASE)
LIMIT_PRE = re.compile(rf"(?P<what>{_NUTRIENT})\s+(?:intake\s+|content\s+)?(?:to\s+|at\s+|is\s+)?{_BELOW}\s*"
                       rf"(?P<n>\d+(?:[.,]\d+)?)\s*(?P<u>{_UNIT})?", re.IGNORECASE)
LIMIT_POST = re.compile(rf"(?P<n>\d+(?:[.,]\d+)?)\s*(?P<u>{_UNIT})\s*(?:of\s+)?(?P<what>{_NUTRIENT})?\s*(?:or less|max(?:imum)?|"
                        rf"tops|or under|or fewer|at most|limit|total|in total|a day|per day|for the day|daily)\b", re.IGNORECASE)
LIMIT_MORE = re.compile(rf"\s*(?:,\s*)?(?:and|&|,|plus)\s*(?P<n>\d+(?:[.,]\d+)?)\s*(?P<u>{_UNIT})\s*(?:of\s+)?"
                        rf"(?P<what>{_NUTRIENT})?", re.IGNORECASE)
CALORIE_MEAL = re.compile(rf"\b(?P<n>\d{{3,4}})[- ]?{ENERGY_UNIT}\s+(?:lunch|dinner|breakfast|snack|meal)", re.IGNORECASE)
PROTEIN_MIN = re.compile(r"(?:at least|over|more than|minimum(?: of)?|min|no less than|>|(?:with|has|having|got) "
                         r"(?:like |about |around |roughly |maybe )?)\s*(?P<n>\d+(?:\.\d+)?)\s*"
                         r"(?:g|grams?)\s*(?:of\s+)?protein|"
                         r"\b(?P<n2>\d+(?:\.\d+)?)\s*(?:\+\s*(?:g|grams?)\s*(?:of\s+)?protein|(?:g|grams?)\s*(?:\+\s*(?:of\s+)?protein|(?:of\s+)?protein\s*"
                         r"(?:\+|minimum|min\b|or more|at least|at minimum)))", re.IGNORECASE)
EMPHASIS = {"high-protein": r"high[- ]protein|protein[- ]rich|protein[- ]packed|more protein|lots of protein|"
                            r"high in protein|plenty of protein|protein[- ]heavy",
            "low-carb": r"low[- ]carb|fewer carbs|less carbs|keto|low in (?:both )?carbs|low[- ]carbohydrate|light on (?:the )?carbs|"
                        + less_of(r"carbs?|carbohydrates?|starch|starches|starchy (?:food|foods|stuff)"),
            "high-fiber": r"high[- ]fib(?:er|re)|fib(?:er|re)[- ](?:rich|packed|heavy)|more fib(?:er|re)|lots of fib(?:er|re)|"
                          r"high in fib(?:er|re)|full of fib(?:er|re)",
            "low-fat": r"low[- ]fat|less fat|lean\b|low in fat|low in (?:both )?carbs(?: and|,) fat|low in (?:both )?fat|"
                       + less_of(r"fat|fats|fatty (?:food|foods|stuff)|greasy (?:food|foods|stuff)"),
            "light": r"\blighter\b(?! fluid)|\blight\b(?! on| beers?\b| mayo| yogh?urt| cream| sour cream| cheese| dressing| rum| syrup| soy"
                     r"| bread| roast| brown)|low[- ]cal(?:orie)?|something (?:small|tiny|little)|not too heavy|nothing (?:too )?heavy|"
                     r"small (?:lunch|dinner|meal)"}
_EMPHASIS_RX = {k: re.compile(v, re.IGNORECASE) for k, v in EMPHASIS.items()}
# what the asked meal is for, beyond its share of the day: a dessert course ("what's for dessert", "something sweet
# after dinner"), or a meal after exercise ("a post-workout snack", "what should I eat after my run")
OCCASIONS = {"dessert": r"\bdessert(?:s|-?y)?\b|\bsomething sweet\b|\bsweet (?:treat|tooth)\b|\bpudding for afters\b",
             "post-workout": r"\bpost[- ]?(?:workout|exercise|training|run|gym|game|match)\b|\brecovery (?:meal|snack|food)\b|"
                             r"\bafter (?:a |my |the |this )?(?:\w+ )?(?:workout|gym|run|training|exercise|practice|game|match|"
                             r"swim|ride|hike|lifting|session)\b"}
OCCASION_RX = {k: re.compile(v, re.IGNORECASE) for k, v in OCCASIONS.items()}
# hungry again after a meal: what is asked is for now, a snack, not the next meal of the day ("had a salad for
# lunch and I'm still hungry, something filling" had planned a dinner)
STILL_HUNGRY = re.compile(r"\b(?:still|again) (?:hungry|starving|peckish|famished)\b|\bhungry again\b|"
                          r"\bnot (?:full|satisfied)(?: yet)?\b|\bdidn'?t fill me(?: up)?\b|\bwasn'?t (?:enough|filling)\b",
                          re.IGNORECASE)
# words that make a clause naming an occasion an ask ("dessert ideas", "post-workout snack options")
IDEAS = re.compile(r"\b(?:ideas?|options?|suggestions?|recipes?|recs?)\b", re.IGNORECASE)
# a negation in the three words before the occasion's words ("not hungry for dessert", "skipped dessert")
NEGATED_BEFORE = re.compile(r"\b(?:no|not|never|without|skip(?:ped|ping)?|didn'?t|did not|don'?t|do not|won'?t|can'?t)\b",
                            re.IGNORECASE)
# an exercise finished ("just finished a 10k run", "back from the gym"): the next meal is a post-workout one
EXERCISE_DONE = re.compile(r"\b(?:finished|got back from|came back from|back from|done with|home from|got home from|did)\b"
                           r"(?!.*\b(?:shift|class|game|match)\b)", re.IGNORECASE)
# ingredients the ask wants ("dinner ideas with chicken", "something using lentils")
# words that introduce what a dish should have ("ideas with chicken", "a lunch using leftovers")
WITH_WORDS = r"with|using|featuring|including|based on|made with"
# "dinner with chicken", "a quick lunch using leftovers": a meal named with what it should have is an ask
MEAL_WITH = re.compile(r"^\W*(?:(?:a|an|some|the|any|quick|easy|healthy|light|simple|nice|good)\s+)*(?:"
                       + "|".join(sorted(map(re.escape, MEAL_WORDS), key=len, reverse=True))
                       + r")s?\s+(?:idea\s+|ideas\s+|options?\s+|recipes?\s+)?(?:" + WITH_WORDS + r")\b(?!\s+(?:my|our|his|her|their|friends?|family|the (?:kids|family|team)|"
                       r"kids|mom|mum|dad|colleagues|coworkers|co-workers)\b)(?!.*\b(?:was|were)\b)", re.IGNORECASE)
# what follows a with-word up to where the clause ends, read as a list ("with chicken, rice and broccoli")
WANTED_LIST = re.compile(r"\b(?:" + WITH_WORDS + r"|that has|containing)\s+(?P<x>[a-z][a-z ,&'-]{2,80}?)(?=\s*(?:[?.!;]|$|"
                         r"\bplease\b|\bpls\b|\bfor\b|\bfrom\b|\bin\b|\bat\b|\bon hand\b|\btonight\b|\btoday\b|"
                         r"\bthat\b|\bwhich\b))",
                         re.IGNORECASE)
# "what can I make with ...", "something using lentils": an ask for dishes of those ingredients; "what can I make
# with" says the person has them
MAKE_WITH = re.compile(r"\bwhat (?:can|could|should|shall|do) (?:i|we) (?:make|cook|prepare|whip up|fix|do)(?: \w+)? "
                       r"(?:with|using)\b", re.IGNORECASE)
SOMETHING_WITH = re.compile(r"^\W*(?:(?:any|some)\s+)?(?:something|anything|ideas?|recipes?|a dish|dishes)\s+"
                            r"(?:using|with|made with|featuring|based on)\b", re.IGNORECASE)
# "no X of any kind", "no X whatsoever": an allergen said this way is kept out like an allergy, and the words are
# not part of a disliked item
EMPHATIC_NONE = re.compile(r"\b(?:of any kind|of any sort|in any form|whatsoever)\b", re.IGNORECASE)
# nutrients a person may ask for that the meal targets do not carry: read as not understood, never as an
# ingredient ("with iron" must not favour foods whose names say "iron")
MICRONUTRIENT = re.compile(r"^(?:(?:lots of|more|extra|enough|plenty of|some|high|rich in)\s+)?(?:iron|calcium|vitamins?(?: [a-k]\d*)?|"
                           r"potassium|magnesium|zinc|folate|folic acid|omega[- ]?3s?|b12|vitamin b12|iodine|"
                           r"selenium|antioxidants?|electrolytes?|minerals?)$", re.IGNORECASE)
NOT_WANTED = re.compile(r"^(?:what|whatever|less|more|lots|high|low|no|little|few|fewer|plenty|extra|it|that|this|them|"
                        r"my|our|me|us|food|something|anything|stuff|what's|whats)\b", re.IGNORECASE)
FROM_HOME = re.compile(r"\b(?:kitchen|fridge|refrigerator|pantry|cupboard|freezer|at home|in the house|"
                       r"(?<!i'll )(?<!i will )(?<!probably )(?<!gonna )(?<!going to )grab(?! \w+ (?:later|on the way|out))|"
                       r"what (?:we|i)(?:'ve| have| got)|(?:we|i) have (?:here|at home|in)|we've got|on hand|in stock|"
                       r"we have (?!\d|no\b|not\b|to\b|been\b|had\b|got to\b|a\b|an\b|time\b|guests\b|people\b|company\b|"
                       r"plans?\b|kids\b|friends\b|family\b|dinner\b|lunch\b|breakfast\b|a party\b|party\b)|"
                       r"(?:that |which )?we have$|"
                       r"available|availability|make here|cook here|here at home|from home|what's (?:here|there|around))\b",
                       re.IGNORECASE)
# foods the home has, said in the request ("we have eggs, spinach and feta, what can I cook"): what to cook with
HAVE_FOODS = re.compile(r"^(?:so\s+|and\s+|but\s+)?(?:we|i)(?:'ve| have)(?:\s+got)?\s+(?:some\s+|a\s+|an\s+|the\s+)?"
                        r"(?P<x>[a-z][a-z ,&'-]{1,80}?)(?:\s+(?:at home|in the fridge|in the pantry|here|left|leftover))?"
                        r"\s*$", re.IGNORECASE)
# the same inside a longer ask: "I only have chicken thighs and frozen peas at home what's for dinner", "what can I
# cook tonight I have rice beans and canned tomatoes"
HAVE_FOODS_IN = re.compile(r"\b(?:we|i)(?:'ve| have)?\s+(?:only|just)?\s*(?:have|got)(?:\s+got)?\s+(?:only\s+|just\s+)?"
                           r"(?:some\s+|a\s+|an\s+|the\s+)?(?P<x>[a-z][a-z ,&'-]{1,80}?)(?=\s+(?:at home|in the fridge|in the "
                           r"pantry|here|left|leftover|in the house|on hand)\b|\s+(?:what|whats|what's|how|any|can|could|so|"
                           r"for|to|tonight|today)\b|\s*[?.!;]|\s*,(?!\s*[a-z][a-z' -]*(?:,|\band\b|\s*$))|\s*$)", re.IGNORECASE)
# words a short clause may hold besides meal words and still be an ask ("high fiber dinner?", "lunch ideas")
ASK_ONLY_WORDS = {"idea", "ideas", "something", "quick", "healthy", "easy", "good", "big", "small", "tonight", "today",
                  "later", "tomorrow", "next", "now", "please", "suggestions", "suggestion", "options", "option", "then",
                  "nice", "tasty", "simple", "filling", "hearty", "decent", "proper", "real", "meal", "food", "eat",
                  "pls", "plz", "thx", "thanks"}
FOREIGN_ASK = re.compile(r"\?|\b(?:id[ée]es?|ideas?|idee|ideias?|vorschlag|sugerencias?|suggestions?|consigli\w*|"
                         r"sugest\w*|sugir\w*|recomiend\w*|recomend\w*|recommand\w*|empfiehl\w*|empfehl\w*|"
                         r"propos\w*|qu[ée]|quoi|was|cosa|o que|quiero|puedo|preparo|voudrais|veux|aimerais|möchte|hätte gern|"
                         r"vorrei|gostaria|quero|s'il (?:te|vous) pla[iî]t|por favor|bitte|per favore)\b", re.IGNORECASE)
# indefinite articles a meal word may follow and still lead its sentence, as an ask ("Un dîner pauvre en glucides");
# a definite one is most often a statement ("Le déjeuner était une salade")
FOREIGN_ARTICLES = {"un", "une", "una", "ein", "eine", "einen", "um", "uma", "uno"}
STOPWORDS = {"except", "besides", "a", "an", "the", "and", "or", "of", "for", "to", "with", "i", "me", "my", "we", "our", "is", "am", "are",
             "was", "it", "some", "this", "that", "today", "now", "just", "also", "so", "then", "please", "thanks",
             "you", "can", "could", "would", "should", "what", "in", "on", "at", "but", "too", "really", "very",
             "be", "do", "did", "have", "had", "has", "i'm", "im", "i've", "ive", "oh", "well", "yeah", "ok", "okay",
             "hmm", "um", "hi", "hey", "hello", "as", "by", "up", "any", "all", "earlier", "later", "again", "still"}
_WORD = re.compile(r"[a-zà-ÿ']+", re.IGNORECASE)
CLAUSE_SPLIT = re.compile(
    r"(?<!\d)[.!?;]+(?!\d)|(?<=\d)[.!?;]+(?=\s)|\n+|"
    r"\s+-\s+(?=(?:i\s+)?(?:just\s+)?(?:had|ate|drank)\b)|"        # "tree nut allergy - had a pb sandwich"
    r"(?:,\s*|\s+)(?:and|but|so|also|plus|then)\s+(?=(?:i|i'm|im|i've|ive|i'd|i am|my|we|we're|can you|could you|"
    r"please|what|suggest|recommend|give|plan|any|how about|help|tell|no\b|not\b|nothing|skipped|allergic|i have|"
    r"had|ate|just had|drank)\b)|"
    r",\s*(?:(?:now|so|ok|okay|anyway)\s+)?(?=(?:i|i'm|im|i've|i'd|i am|my|we|can you|could you|please|what|suggest|recommend|give|plan|any|how about|"
    r"help|tell|allergic|no|not|skipped|also|je|j'ai|yo|soy|tengo|ich|bin|io|sono|eu|sou|tenho|breakfast|brekkie|lunch|"
    r"dinner|supper|snack|had|ate|just had|drank|"
    r"(?:a\s+)?(?:light|quick|healthy|big|small|easy|simple|filling|low[- ]\w+|high[- ]\w+)\s+"
    r"(?:breakfast|brekkie|lunch|dinner|supper|snack))\b)", re.IGNORECASE)

RUN_ON_EAT = re.compile(r"(?<=[a-z0-9'])" + "".join(f"(?<!\\b{w})" for w in (
                            "think", "guess", "wish", "thought", "know", "sure", "hope", "what", "that", "if", "when",
                            "before", "after", "since", "because", "say", "said", "remember", "lunch", "breakfast",
                            "dinner", "supper", "snack", "brunch", "today", "morning", "night", "tonight", "earlier",
                            "yesterday", "then", "and", "so", "but", "also", "noon")) + r"\s+(?=(?:so far\s+)?(?:i|we)(?:\s+all|\s+both)?\s+(?:just\s+|already\s+|only\s+|also\s+)?"
                        r"(?:had|ate|drank|am eating|was eating|eat today|have had)\b)", re.IGNORECASE)
RUN_ON_HAD = re.compile(r"(?:" + "|".join(f"(?<=\\b{w})" for w in ("diabetes", "diabetic", "pressure", "celiac", "coeliac",
                       "vegan", "vegetarian", "pescatarian", "diet", "intolerant", "kidneys", "disease", "allergy",
                       "allergies", "cholesterol", "heart")) + r")\s+(?=(?:just\s+|then\s+|so far\s+)?(?:had|ate|drank)\b|so\s+(?:just|only)\b(?![^.!?]*(?:\?|\b(?:please|pls|plz|suggest|ideas?|recommend|should|can|could|want|need)\b)))",
                       re.IGNORECASE)
# the assistant or robot addressed by name ("robot, suggest a dinner", "hey kitchen", "ok assistant:"), at the start
# of the request or of a sentence: who is asked, not a food
ADDRESS = re.compile(r"(?:^|(?<=[.!?;]\s))\s*(?:(?:hey|hi|hello|ok|okay|yo)\s+)?(?:robot|kitchen|assistant|computer|"
                     r"nutri-?atlas|atlas)\b\s*[,:!-]?\s*", re.IGNORECASE)
# a logging command before what was eaten ("log: flat white + a croissant", "add to diary: 2 weet-bix", "note that I
# had ..."): the food after it is intake
LOG_COMMAND = re.compile(r"^\s*(?:please\s+)?(?:(?:log|record|track)(?:\s+(?:this|that))?|note(?:\s+down|\s+that)?|"
                         r"add\s+(?:this\s+)?(?:to|in)\s+(?:my\s+|the\s+)?(?:food\s+)?(?:diary|log|journal|tracker))"
                         r"\s*(?::|-|\bthat\b|(?=\s+(?:i\b|my\b|breakfast|brekkie|lunch|dinner|supper|snack|tea\b|b\b|l\b|d\b|s\b)))\s*",
                         re.IGNORECASE)
# a food diary's line labels: "b: yogurt / l: chili / snack: 2 clementines", "b - oats, l - wrap, d - stir fry"; the
# British and Australian "tea" meal ("tea: cottage pie", "for my tea") is dinner, "morning tea" a snack
DIARY_LABEL = re.compile(r"(?:^|(?<=[/\n;|,]))\s*(?P<k>b|l|d|s|bf|tea|morning tea|afternoon tea)\s*(?::|\s-)\s+",
                         re.IGNORECASE)
DIARY_MEALS = {"b": "breakfast", "bf": "breakfast", "l": "lunch", "d": "dinner", "s": "snack", "tea": "dinner",
               "morning tea": "snack", "afternoon tea": "snack"}
TEA_MEAL = re.compile(r"\bfor (?:my|our|me|his|her) tea\b", re.IGNORECASE)
# hesitations a transcript keeps ("um", "uh"), dropped before anything is read
HESITATION = re.compile(r"(?<![\w'])(?:u+m+|u+h+|e+r+m*|h+m+|mm+)(?![\w'])[,.]?", re.IGNORECASE)
# spoken amounts written as the parser reads them: "two percent milk", "three quarters of a cup"
SPOKEN_AMOUNTS = [(re.compile(r"\b(one|two|zero)\s+percent\b", re.IGNORECASE),
                   lambda m: {"one": "1%", "two": "2%", "zero": "0%"}[m.group(1).lower()]),
                  (re.compile(r"\bthree quarters? of an?\b", re.IGNORECASE), "3/4"),
                  (re.compile(r"\btwo thirds of an?\b", re.IGNORECASE), "2/3"),
                  (re.compile(r"\b(?:a|one) third of an?\b", re.IGNORECASE), "1/3"),
                  (re.compile(r"\b(?:a|one) quarter of an?\b", re.IGNORECASE), "1/4")]
ALLERGEN_WORDS_ONLY = re.compile(r"allerg\w*", re.IGNORECASE)
MEAL_MARKER = re.compile(rf"\b(?:(?:for|at|during|as|with|from)\s+(?:my\s+|a\s+|an\s+|the\s+|today's\s+)?"
                         rf"(?:late\s+|early\s+|quick\s+)?(?P<m1>{_MEAL_ALT})|(?P<m2>{_MEAL_ALT})\s+(?:was|is|were|today)|"
                         rf"(?P<t>{'|'.join(map(re.escape, TIME_MEALS))}))\b|"
                         # "Lunch: chicken caesar salad", "lunch at my desk: a scoop of tuna salad"
                         rf"\b(?P<m4>{_MEAL_ALT})(?:\s+at\s+[\w' ]{{1,30}}?)?\s*:", re.IGNORECASE)
EAT_LEAD = re.compile(r"\b(?:i|we)(?:'ve|'d| have| had)?\s+(?:all\s+|both\s+)?(?:just\s+|already\s+|only\s+)?(?:had|ate|eaten|drank|drunk|"
                      r"grabbed|snacked on|consumed|finished|munched on|devoured|tried|got)\b|"
                      r"\b(?:had|ate|eaten|drank|having|eating|drinking|chugged|snacked on|snacking on|munched on|"
                      r"munching on|nibbled on|settled for|ended up with|opted for|finished)\b|^\s*so far(?:\s+(?:only|just))?\b",
                      re.IGNORECASE)
