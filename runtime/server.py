"""HTTP API (FastAPI): recommend, ground, substitutes, recipes, preferences, food access and the agent.

Request bodies are pydantic models with size limits and closed vocabularies (allergy names, diets); bad input
is a 4xx with a message naming the field, and every status a route can answer is in its OpenAPI responses
(``/openapi.json``, interactive docs at ``/docs``), so a schema-driven fuzzer (schemathesis) can hold the server
to its schema.

Access: ``nutri-atlas serve`` binds to 127.0.0.1; any other host needs a bearer token (``NUTRI_ATLAS_API_TOKEN``,
:func:`check_bind`). With a token, every route that writes (preferences, choices, food access, the agent, a
recommendation for a named user, which logs intake) and every route that reads a named user's stored
preferences answers 401 without ``Authorization: Bearer <token>`` (compared in constant time), and ``POST /agent``
reads home files only under the folders ``serve --home-dir`` names (none by default). The token is one
secret for the household's API, not a per-user login: a user is whoever the ``user`` parameter names, and a
request only reads and writes the user it names (tests/test_api_security.py).

Over 250 lines because the request and response models, the published schema, sit beside the routes they
describe.
"""
from __future__ import annotations

import hmac
import ipaddress
from typing import Annotated, Literal, Optional

from fastapi import Depends, FastAPI, HTTPException, Path, Request
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel, ConfigDict, Field, model_validator
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from runtime.allergens import ALIASES, normalize_allergies
from runtime.targets import RESTRICTIONS, Profile

MAX_BODY_BYTES = 64_000
API_TOKEN_ENV = "NUTRI_ATLAS_API_TOKEN"
MIN_TOKEN_CHARS = 16

# Closed vocabularies in the schema: a schema-valid request is one the server accepts.
Allergy = Literal[tuple(sorted(ALIASES))]  # type: ignore[valid-type]
Restriction = Literal[tuple(sorted(RESTRICTIONS))]  # type: ignore[valid-type]
USER_PATTERN = r"^[A-Za-z0-9_.@-]{1,128}$"
# Free text needs one character that is whitespace neither to Python's str.strip nor to JSON Schema's \s.
_BLANKS = r"\t\n\v\f\r \x1c-\x1f\x85\xa0\u1680\u2000-\u200a\u2028\u2029\u202f\u205f\u3000\ufeff"
NOT_BLANK = rf"[^{_BLANKS}]"
UserId = Annotated[str, Field(pattern=USER_PATTERN, description="a user id: letters, digits, _ . @ -")]


def is_loopback(host: str) -> bool:
    """Whether ``host`` only listens on this machine (``localhost``, 127.0.0.0/8, ``::1``)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(host: str, token: str | None) -> None:
    """Refuse (``ValueError``) to serve on a non-loopback ``host`` without a token of at least
    ``MIN_TOKEN_CHARS`` characters, and refuse a short token anywhere."""
    if token is not None and len(token) < MIN_TOKEN_CHARS:
        raise ValueError(f"{API_TOKEN_ENV} is {len(token)} characters; use at least {MIN_TOKEN_CHARS} "
                         "(e.g. `python -c 'import secrets; print(secrets.token_urlsafe(32))'`).")
    if not is_loopback(host) and not token:
        raise ValueError(f"refusing to serve on {host!r} without a token: the API would take writes from the "
                         f"network. Set {API_TOKEN_ENV} (clients send `Authorization: Bearer <token>`), or "
                         "serve on 127.0.0.1.")


class ErrorOut(BaseModel):
    """Every error answer: ``detail`` is a message, or FastAPI's list of field errors for a malformed body."""

    detail: str | list[dict]


def _errors(*codes: int) -> dict:
    text = {400: "body is not valid JSON", 401: "missing or wrong bearer token (only when the server has one)",
            404: "unknown id or name", 413: "body too large", 422: "invalid input (the message names the field)"}
    return {c: {"model": ErrorOut, "description": text[c]} for c in codes}


BODY_ERRORS = _errors(400, 413, 422)


class ProfileIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    age: Optional[int] = Field(None, ge=2, le=120)
    sex: Optional[Literal["male", "female"]] = None
    weight_kg: Optional[float] = Field(None, gt=10, lt=400)
    height_cm: Optional[float] = Field(None, gt=50, lt=260)
    activity: Literal["sedentary", "moderate", "active", "very_active"] = "moderate"
    condition: Literal["none", "diabetes", "hypertension", "obesity"] = "none"
    restrictions: list[Restriction] = Field(default_factory=list, max_length=10)
    daily_energy_kcal: Optional[float] = Field(None, ge=800, le=6000)


class RecommendIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    request: str = Field(..., min_length=1, max_length=2000, pattern=NOT_BLANK,
                         examples=["I had oatmeal and an apple for breakfast, suggest a lunch"])
    user: Optional[UserId] = None
    allergies: list[Allergy] = Field(default_factory=list, max_length=20)
    restrictions: list[Restriction] = Field(default_factory=list, max_length=10)
    dislikes: list[str] = Field(default_factory=list, max_length=50)
    likes: list[str] = Field(default_factory=list, max_length=50, description="liked foods or cuisines (soft)")
    profile: Optional[ProfileIn] = None
    k_foods: int = Field(5, ge=1, le=20)
    k_recipes: int = Field(3, ge=1, le=20)


class GroundIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    text: str = Field(..., min_length=1, max_length=2000, pattern=NOT_BLANK, examples=["two slices of avocado toast and a cup of milk"])


class SubstitutesIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    food: str = Field(..., min_length=1, max_length=200, pattern=NOT_BLANK, description="a food id (sr:01123) or a food name")
    user: Optional[UserId] = None
    allergies: list[Allergy] = Field(default_factory=list, max_length=20)
    k: int = Field(5, ge=1, le=50)


class PreferencesIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    allergies: list[Allergy] = Field(default_factory=list, max_length=20)
    restrictions: list[Restriction] = Field(default_factory=list, max_length=10)
    likes: list[str] = Field(default_factory=list, max_length=50)
    dislikes: list[str] = Field(default_factory=list, max_length=50)
    profile: Optional[ProfileIn] = None


class ChoiceIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    food_id: str = Field(..., min_length=1, max_length=64)


class ObservationIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(..., min_length=1, max_length=200, pattern=NOT_BLANK, examples=["greek yogurt"])
    location: Optional[str] = Field(None, max_length=100, examples=["fridge"])
    source: Literal["user", "robot"] = "user"


class ObservationsIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    items: list[ObservationIn] = Field(..., min_length=1, max_length=100)


_LANDMARK = {"type": "object", "required": ["name", "x", "y"], "additionalProperties": False,
             "properties": {"name": {"type": "string", "pattern": "[A-Za-z0-9]"}, "x": {"type": "number"},
                            "y": {"type": "number"}, "aliases": {"type": "array", "items": {"type": "string"}}}}
HOME_PROPERTIES = {"name": {"type": "string", "minLength": 1}, "start": {"type": "string"},
                   "landmarks": {"type": "array", "minItems": 1, "items": _LANDMARK},
                   "objects": {"type": "object"}, "people": {"type": "object"}, "faults": {"type": "object"}}


class AgentIn(BaseModel):
    # exactly one of home / home_inline (the schema says so too: a schema-valid body is never refused for it)
    model_config = ConfigDict(extra="forbid", json_schema_extra={
        "oneOf": [{"required": ["home"], "properties": {"home": {"type": "string"}}},
                  {"required": ["home_inline"], "properties": {"home_inline": {"type": "object"}}}]})
    request: str = Field(..., min_length=1, max_length=2000, pattern=NOT_BLANK,
                         examples=["I had toast for breakfast. Recommend a lunch from what is in the kitchen."])
    home: Optional[str] = Field(None, max_length=500, pattern=r"\.ya?ml$",
                                description="path of a home YAML file on the server")
    home_inline: Optional[dict] = Field(None, description="a home as JSON (the home file's schema: "
                                        "runtime/agent/home.py); landmark references are checked on the server",
                                        json_schema_extra={"required": ["name", "start", "landmarks"],
                                                           "properties": HOME_PROPERTIES,
                                                           "additionalProperties": False})
    user: Optional[UserId] = None
    planner: Literal["deterministic", "llm"] = "deterministic"
    seed: Optional[int] = Field(None, ge=0, le=2**32 - 1, description="simulation seed (default the home's faults.seed)")

    @model_validator(mode="after")
    def _one_home(self) -> "AgentIn":
        if (self.home is None) == (self.home_inline is None):
            raise ValueError("give exactly one of home (a home file path) or home_inline (the home as JSON)")
        return self


def guard(fn, *args, **kwargs):
    """Run ``fn``; a ``KeyError`` is a 404 and a ``ValueError`` a 422, each with the message."""
    try:
        return fn(*args, **kwargs)
    except KeyError as exc:
        raise HTTPException(404, str(exc).strip("'\"")) from exc
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from exc


class HealthOut(BaseModel):
    status: Literal["ok"]
    retrieval: str
    foods: int
    recipes: int


class GroundOut(BaseModel):
    items: list[dict] = Field(description="one grounded food per mention (food_id, name, grams, confidence, ...)")


class RecommendOut(BaseModel):
    """The answer (``runtime.assistant.Assistant.recommend``); the fields below always present, more beside."""

    model_config = ConfigDict(extra="allow")
    request: str
    user: Optional[str]
    constraints: dict
    intake: dict
    meals: list[dict]
    foods: list[dict]
    recipes: list[dict]
    relaxed: list[str]
    explanation: str


class SubstitutesOut(BaseModel):
    seed: dict
    scope: str
    substitutes: list[dict]


class PreferencesOut(BaseModel):
    user_id: str
    profile: dict
    allergies: list[str]
    restrictions: list[str]
    likes: list[str]
    dislikes: list[str]


class ChoiceOut(BaseModel):
    food_id: str
    offered: int
    chosen: int
    p: float


class FoodAccessItem(BaseModel):
    model_config = ConfigDict(extra="allow")
    item_id: int
    name: str
    food_id: Optional[str]
    location: Optional[str]
    source: str


class FoodAccessOut(BaseModel):
    items: list[FoodAccessItem]


class RemovedOut(BaseModel):
    removed: int


ITEM_ID = Annotated[int, Path(ge=1, le=2**63 - 1, description="an item id from GET /food-access")]
# OpenAPI links: what a stateful fuzzer chains (a stored item is removable; written preferences are readable)
ITEM_LINKS = {"DeleteObservedItem": {"operationId": "remove_item", "parameters": {
    "item_id": "$response.body#/items/0/item_id"}}}
PREFERENCE_LINKS = {"GetPreferences": {"operationId": "get_preferences", "parameters": {
    "user": "$request.path.user"}}}


def _authorizer(token: str | None):
    """A dependency giving ``check(needed: bool)``: with a token, a needed check without the right bearer token
    is a 401 (compared in constant time). Without one (a loopback server) everything passes, and the schema
    declares no security scheme."""
    if token is None:
        def open_check() -> object:
            return lambda needed=True: None
        return open_check
    scheme = HTTPBearer(auto_error=False, description=f"the server's {API_TOKEN_ENV}")
    expected = token.encode()

    def authorizer(creds: Optional[HTTPAuthorizationCredentials] = Depends(scheme)):
        def check(needed: bool = True) -> None:
            given = creds.credentials.encode() if creds is not None else b""
            if needed and not hmac.compare_digest(given, expected):
                raise HTTPException(401, "this route needs `Authorization: Bearer <token>` (the server's "
                                         f"{API_TOKEN_ENV})", headers={"WWW-Authenticate": "Bearer"})
        return check
    return authorizer


# Routes where the token is needed only when the body names a user: their security is optional in the schema.
USER_OPTIONAL_AUTH = (("/recommend", "post"), ("/substitutes", "post"))


def _optional_security(app: FastAPI) -> None:
    """Mark the token as optional (``security: [{}, {HTTPBearer: []}]``) where only a named user needs it."""
    build = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is None:
            schema = build()
            for path, method in USER_OPTIONAL_AUTH:
                op = schema["paths"][path][method]
                op["security"] = [{}, *op.get("security", [])]
            app.openapi_schema = schema
        return app.openapi_schema
    app.openapi = openapi


def _assistant_routes(app: FastAPI, assistant, auth) -> None:
    """Recommend, ground, substitutes, recipes and health."""
    @app.get("/health")
    def health() -> HealthOut:
        return HealthOut(status="ok", retrieval=assistant.foods.mode, foods=len(assistant.foods.ids),
                         recipes=len(assistant.recipes.ids))

    @app.post("/recommend", responses=_errors(400, 401, 404, 413, 422))
    def recommend(body: RecommendIn, check=Depends(auth)) -> RecommendOut:
        """A named user's recommendation reads their stored preferences and logs the intake: a token route."""
        check(body.user is not None)
        profile = guard(Profile, **body.profile.model_dump()) if body.profile else None
        return guard(assistant.recommend, body.request, user=body.user, allergies=body.allergies,
                     restrictions=body.restrictions, dislikes=body.dislikes, likes=body.likes, profile=profile,
                     k_foods=body.k_foods, k_recipes=body.k_recipes)

    @app.post("/ground", responses=BODY_ERRORS)
    def ground(body: GroundIn) -> GroundOut:
        return GroundOut(items=guard(assistant.ground, body.text))

    @app.post("/substitutes", responses=_errors(400, 401, 404, 413, 422))
    def substitutes(body: SubstitutesIn, check=Depends(auth)) -> SubstitutesOut:
        check(body.user is not None)                 # a named user's stored allergies are read
        return guard(assistant.substitutes, body.food, user=body.user, allergies=body.allergies, k=body.k)

    @app.get("/recipes/{recipe_id:path}", responses=_errors(404))
    def recipe(recipe_id: str) -> dict:
        return guard(assistant.recipes.show, recipe_id)   # one read-only connection, a cursor per call


def _user_routes(app: FastAPI, assistant, auth) -> None:
    """A user's preferences and choices (each route reads or writes only the user in its path)."""
    @app.get("/users/{user}/preferences", operation_id="get_preferences", responses=_errors(401, 422))
    def get_preferences(user: Annotated[str, Path(pattern=USER_PATTERN)], check=Depends(auth)) -> PreferencesOut:
        check()
        return assistant.memory.user(user).to_dict()

    @app.put("/users/{user}/preferences", operation_id="put_preferences",
             responses={**_errors(400, 401, 413, 422), 200: {"links": PREFERENCE_LINKS}})
    def put_preferences(user: Annotated[str, Path(pattern=USER_PATTERN)], body: PreferencesIn,
                        check=Depends(auth)) -> PreferencesOut:
        check()
        guard(normalize_allergies, body.allergies)
        if body.profile:
            guard(Profile, **body.profile.model_dump())
        mem = assistant.memory
        for kind, vals in (("allergy", body.allergies), ("restriction", body.restrictions), ("like", body.likes),
                           ("dislike", body.dislikes)):
            if vals:
                guard(mem.add, user, kind, vals)
        if body.profile:
            mem.set_profile(user, **body.profile.model_dump())
        return mem.user(user).to_dict()

    @app.post("/users/{user}/choices", responses=_errors(400, 401, 404, 413, 422))
    def choose(user: Annotated[str, Path(pattern=USER_PATTERN)], body: ChoiceIn, check=Depends(auth)) -> ChoiceOut:
        check()
        if body.food_id not in assistant.foods.pos:
            raise HTTPException(404, f"Unknown food id {body.food_id!r}")
        assistant.memory.record_choice(user, body.food_id)
        offered, chosen = assistant.memory.counts(user, body.food_id)
        return ChoiceOut(food_id=body.food_id, offered=offered, chosen=chosen, p=chosen / offered)


def _food_access_routes(app: FastAPI, assistant, auth) -> None:
    """The home's food-accessibility store (one per home, shared by its users)."""
    @app.get("/food-access")
    def food_access() -> FoodAccessOut:
        return FoodAccessOut(items=assistant.memory.available())

    @app.post("/food-access", operation_id="observe_items",
              responses={**_errors(400, 401, 413, 422), 200: {"links": ITEM_LINKS}})
    def observe(body: ObservationsIn, check=Depends(auth)) -> FoodAccessOut:
        check()
        return FoodAccessOut(items=[guard(assistant.observe, o.name, o.location, o.source) for o in body.items])

    @app.delete("/food-access/{item_id}", operation_id="remove_item", responses=_errors(401, 404, 422))
    def remove(item_id: ITEM_ID, check=Depends(auth)) -> RemovedOut:
        check()
        if not assistant.memory.remove_item(item_id):
            raise HTTPException(404, f"No item {item_id} in the home")
        return RemovedOut(removed=item_id)


def _home_file(path: str, home_dirs: list | None):
    """The home file a request names: 404 when absent, 422 outside ``home_dirs`` (when the server has them)."""
    from pathlib import Path as FilePath

    try:
        file = FilePath(path).expanduser()
        resolved = file.resolve()
    except (ValueError, OSError, RuntimeError) as exc:      # a NUL byte, a symlink loop, an unknown ~user
        raise HTTPException(422, f"home {path[:80]!r} is not a usable path ({exc})") from exc
    if home_dirs is not None:
        roots = [FilePath(d).expanduser().resolve() for d in home_dirs]
        if not any(resolved.is_relative_to(r) for r in roots):
            raise HTTPException(422, "this server reads home files only under "
                                     f"{', '.join(map(str, roots)) or 'no folder (send home_inline)'}")
    if not file.is_file():
        raise HTTPException(404, f"No home file {path!r} on the server")
    return file


def _agent_routes(app: FastAPI, assistant, auth, home_dirs: list | None = None) -> None:
    """One embodied-agent episode per request."""
    @app.post("/agent", responses=_errors(400, 401, 404, 413, 422))
    def agent(body: AgentIn, check=Depends(auth)) -> dict:
        """One agent episode in a simulated home (a file on the server or inline); returns the episode: its trace
        (every skill call with arguments, result, duration, store changes) and its answer."""
        from runtime.agent.home import HomeFileError, load_home, parse_home
        from runtime.agent.session import simulated_session

        check()                                      # an episode stores preferences, food access and a session
        try:
            if body.home is not None:
                home = load_home(_home_file(body.home, home_dirs))
            else:
                home = parse_home(body.home_inline, "home_inline")
        except HomeFileError as exc:
            raise HTTPException(422, str(exc)) from exc
        if body.planner == "llm":
            if assistant.llm is None:
                raise HTTPException(422, "planner 'llm' needs an LLM: start the server with --llm (e.g. --llm tiny)")
            from runtime.agent.llm_planner import LLMPlanner

            planner = LLMPlanner(assistant.llm)
        else:
            from runtime.agent.planner import DeterministicPlanner

            planner = DeterministicPlanner()
        session = guard(simulated_session, assistant, home, body.request, body.user, body.seed, body.planner)
        return guard(planner.run, session).model_dump(mode="json")


def _allowed_methods(app: FastAPI, scope) -> set[str]:
    """Every method some route serves at the request's path (Starlette's 405 names only the first route's)."""
    methods: set[str] = set()
    for route in app.router.routes:
        match, _ = route.matches({**scope, "method": "GET"})
        if match != Match.NONE:
            methods |= set(getattr(route, "methods", None) or ())
    return methods


def create_app(assistant, token: str | None = None, home_dirs: list | None = None) -> FastAPI:
    """The app over a loaded :class:`runtime.assistant.Assistant`; with ``token``, the write routes (and reads of
    a named user's data) need ``Authorization: Bearer <token>``; with ``home_dirs``, ``POST /agent`` reads home
    files only under those folders (an empty list: none, only ``home_inline``)."""
    if token is not None:
        check_bind("127.0.0.1", token)               # the length rule
    app = FastAPI(title="Nutri-ATLAS", version="0.1.0",
                  description="Nutrition recommendations grounded in USDA FoodData Central.")

    @app.middleware("http")
    async def limit_body(request: Request, call_next):
        size = request.headers.get("content-length")
        if size is not None and not (size.isdigit() and int(size) <= MAX_BODY_BYTES):
            if not size.isdigit():
                return JSONResponse({"detail": f"Content-Length {size[:40]!r} is not a byte count"}, status_code=400)
            return JSONResponse({"detail": f"request body over {MAX_BODY_BYTES} bytes"}, status_code=413)
        return await call_next(request)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        headers = dict(exc.headers or {})
        if exc.status_code == 405:
            headers["Allow"] = ", ".join(sorted(_allowed_methods(app, request.scope)))
        return JSONResponse({"detail": exc.detail}, status_code=exc.status_code, headers=headers)

    auth = _authorizer(token)
    for routes in (_assistant_routes, _user_routes, _food_access_routes):
        routes(app, assistant, auth)
    _agent_routes(app, assistant, auth, home_dirs)
    if token is not None:
        _optional_security(app)
    return app
