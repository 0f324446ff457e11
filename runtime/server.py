"""HTTP API (FastAPI): recommend, ground, substitutes, recipes, preferences, food access and the agent.

Request bodies are pydantic models with size limits; bad input is a 4xx with a message naming the field.
The OpenAPI schema is at ``/openapi.json`` and the interactive docs at ``/docs``.
"""
from __future__ import annotations

from typing import Literal, Optional

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from runtime.allergens import normalize_allergies
from runtime.targets import Profile

MAX_BODY_BYTES = 64_000


class ProfileIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    age: Optional[int] = Field(None, ge=2, le=120)
    sex: Optional[Literal["male", "female"]] = None
    weight_kg: Optional[float] = Field(None, gt=10, lt=400)
    height_cm: Optional[float] = Field(None, gt=50, lt=260)
    activity: Literal["sedentary", "moderate", "active", "very_active"] = "moderate"
    condition: Literal["none", "diabetes", "hypertension", "obesity"] = "none"
    restrictions: list[str] = Field(default_factory=list, max_length=10)
    daily_energy_kcal: Optional[float] = Field(None, ge=800, le=6000)


class RecommendIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    request: str = Field(..., min_length=1, max_length=2000,
                         examples=["I had oatmeal and an apple for breakfast, suggest a lunch"])
    user: Optional[str] = Field(None, min_length=1, max_length=128)
    allergies: list[str] = Field(default_factory=list, max_length=20)
    restrictions: list[str] = Field(default_factory=list, max_length=10)
    dislikes: list[str] = Field(default_factory=list, max_length=50)
    likes: list[str] = Field(default_factory=list, max_length=50, description="liked foods or cuisines (soft)")
    profile: Optional[ProfileIn] = None
    k_foods: int = Field(5, ge=1, le=20)
    k_recipes: int = Field(3, ge=1, le=20)


class GroundIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    text: str = Field(..., min_length=1, max_length=2000, examples=["two slices of avocado toast and a cup of milk"])


class SubstitutesIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    food: str = Field(..., min_length=1, max_length=200, description="a food id (sr:01123) or a food name")
    user: Optional[str] = Field(None, max_length=128)
    allergies: list[str] = Field(default_factory=list, max_length=20)
    k: int = Field(5, ge=1, le=50)


class PreferencesIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    allergies: list[str] = Field(default_factory=list, max_length=20)
    restrictions: list[str] = Field(default_factory=list, max_length=10)
    likes: list[str] = Field(default_factory=list, max_length=50)
    dislikes: list[str] = Field(default_factory=list, max_length=50)
    profile: Optional[ProfileIn] = None


class ChoiceIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    food_id: str = Field(..., min_length=1, max_length=64)


class ObservationIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(..., min_length=1, max_length=200, examples=["greek yogurt"])
    location: Optional[str] = Field(None, max_length=100, examples=["fridge"])
    source: Literal["user", "robot"] = "user"


class ObservationsIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    items: list[ObservationIn] = Field(..., min_length=1, max_length=100)


class AgentIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    request: str = Field(..., min_length=1, max_length=2000,
                         examples=["I had toast for breakfast. Recommend a lunch from what is in the kitchen."])
    home: Optional[str] = Field(None, max_length=500, description="path of a home YAML file on the server")
    home_inline: Optional[dict] = Field(None, description="a home as JSON (the home file's schema)")
    user: Optional[str] = Field(None, min_length=1, max_length=128)
    planner: Literal["deterministic", "llm"] = "deterministic"
    seed: Optional[int] = Field(None, ge=0, description="simulation seed (default the home's faults.seed)")


def guard(fn, *args, **kwargs):
    """Run ``fn``; a ``KeyError`` is a 404 and a ``ValueError`` a 422, each with the message."""
    try:
        return fn(*args, **kwargs)
    except KeyError as exc:
        raise HTTPException(404, str(exc).strip("'\"")) from exc
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from exc


def _assistant_routes(app: FastAPI, assistant) -> None:
    """Recommend, ground, substitutes, recipes and health."""
    @app.get("/health")
    def health() -> dict:
        return {"status": "ok", "retrieval": assistant.foods.mode, "foods": len(assistant.foods.ids),
                "recipes": len(assistant.recipes.ids)}

    @app.post("/recommend")
    def recommend(body: RecommendIn) -> dict:
        profile = Profile(**body.profile.model_dump()) if body.profile else None
        return guard(assistant.recommend, body.request, user=body.user, allergies=body.allergies,
                     restrictions=body.restrictions, dislikes=body.dislikes, likes=body.likes, profile=profile,
                     k_foods=body.k_foods, k_recipes=body.k_recipes)

    @app.post("/ground")
    def ground(body: GroundIn) -> dict:
        return {"items": guard(assistant.ground, body.text)}

    @app.post("/substitutes")
    def substitutes(body: SubstitutesIn) -> dict:
        return guard(assistant.substitutes, body.food, user=body.user, allergies=body.allergies, k=body.k)

    @app.get("/recipes/{recipe_id:path}")
    def recipe(recipe_id: str) -> dict:
        return guard(assistant.recipes.show, recipe_id)   # one read-only connection, a cursor per call


def _user_routes(app: FastAPI, assistant) -> None:
    """A user's preferences and choices."""
    @app.get("/users/{user}/preferences")
    def get_preferences(user: str) -> dict:
        return assistant.memory.user(user).to_dict()

    @app.put("/users/{user}/preferences")
    def put_preferences(user: str, body: PreferencesIn) -> dict:
        guard(normalize_allergies, body.allergies)
        mem = assistant.memory
        for kind, vals in (("allergy", body.allergies), ("restriction", body.restrictions), ("like", body.likes),
                           ("dislike", body.dislikes)):
            if vals:
                guard(mem.add, user, kind, vals)
        if body.profile:
            guard(Profile, **body.profile.model_dump())
            mem.set_profile(user, **body.profile.model_dump())
        return mem.user(user).to_dict()

    @app.post("/users/{user}/choices")
    def choose(user: str, body: ChoiceIn) -> dict:
        if body.food_id not in assistant.foods.pos:
            raise HTTPException(404, f"Unknown food id {body.food_id!r}")
        assistant.memory.record_choice(user, body.food_id)
        offered, chosen = assistant.memory.counts(user, body.food_id)
        return {"food_id": body.food_id, "offered": offered, "chosen": chosen, "p": chosen / offered}


def _food_access_routes(app: FastAPI, assistant) -> None:
    """The home's food-accessibility store."""
    @app.get("/food-access")
    def food_access() -> dict:
        return {"items": assistant.memory.available()}

    @app.post("/food-access")
    def observe(body: ObservationsIn) -> dict:
        return {"items": [assistant.observe(o.name, o.location, o.source) for o in body.items]}

    @app.delete("/food-access/{item_id}")
    def remove(item_id: int) -> dict:
        if not assistant.memory.remove_item(item_id):
            raise HTTPException(404, f"No item {item_id} in the home")
        return {"removed": item_id}


def _agent_routes(app: FastAPI, assistant) -> None:
    """One embodied-agent episode per request."""
    @app.post("/agent")
    def agent(body: AgentIn) -> dict:
        """One agent episode in a simulated home (a file on the server or inline); returns the episode: its trace
        (every skill call with arguments, result, duration, store changes) and its answer."""
        from runtime.agent.home import HomeFileError, load_home, parse_home
        from runtime.agent.session import simulated_session

        if (body.home is None) == (body.home_inline is None):
            raise HTTPException(422, "give exactly one of home (a home file path) or home_inline (the home as JSON)")
        try:
            if body.home is not None:
                if not body.home.endswith((".yaml", ".yml")):
                    raise HomeFileError(f"home {body.home!r} is not a .yaml file")
                home = load_home(body.home)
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


def create_app(assistant) -> FastAPI:
    """The app over a loaded :class:`runtime.assistant.Assistant`."""
    app = FastAPI(title="Nutri-ATLAS", version="0.1.0",
                  description="Nutrition recommendations grounded in USDA FoodData Central.")

    @app.middleware("http")
    async def limit_body(request: Request, call_next):
        size = request.headers.get("content-length")
        if size is not None and int(size) > MAX_BODY_BYTES:
            return JSONResponse({"detail": f"request body over {MAX_BODY_BYTES} bytes"}, status_code=413)
        return await call_next(request)

    for routes in (_assistant_routes, _user_routes, _food_access_routes, _agent_routes):
        routes(app, assistant)
    return app
