"""The deterministic planner: intent rules over the parsed request, no model.

It reads the request once (``Session.stated``, a ``runtime.request.ParsedRequest``) and runs, in order:

1. **preferences**: stated allergies, diets, likes, dislikes and conditions → ``update_preference``;
2. **landmarks**: when it must move (availability words, a person to ask) → ``list_landmarks``;
3. **people**: "ask the guest at reception" (an ask verb, a person, at/in a landmark) → ``navigate_to_landmark``
   there, ``ask_user``; what the person answers is parsed and applied as constraints by the skill;
4. **food access**: availability words (``from_home``) → for each landmark the request names (the kitchen and
   pantry regions; "kitchen" when it names none), in order of mention: navigate, ``get_detected_objects``
   (looked at once more when nothing food-relevant was seen: detections can be missed), and
   ``update_food_access`` with what was kept;
5. ``food_recommendation``.

A failed navigation is retried up to :data:`NAV_TRIES` times in all; then the planner goes on without that
landmark and says so. An unknown landmark is not retried. The rules read the request and the landmark names only:
nothing in here knows a task.
"""
from __future__ import annotations

import re

from runtime.agent.session import Session
from runtime.agent.trace import DETECT, NAVIGATE, UPDATE_FOOD_ACCESS, Episode

NAV_TRIES = 3
DEFAULT_FOOD_PLACE = "kitchen"
QUESTION = "Do you have any food allergies, health conditions or food preferences I should know about?"
ASK_PERSON = re.compile(r"\b(?:ask|check with|talk to|speak (?:to|with)|find out from)\s+(?:the\s+|my\s+|our\s+|a\s+)?"
                        r"(?P<who>(?!me\b|you\b|him\b|her\b|them\b|about\b|if\b|whether\b|what\b)[a-z][\w'-]{1,30})"
                        r"\s+(?:who is\s+|who's\s+|waiting\s+)?(?:at|in|by|near|from)\s+(?:the\s+)?", re.IGNORECASE)


def _name_rx(name: str) -> re.Pattern:
    words = [re.escape(w) for w in re.split(r"[\s_\-]+", name.strip()) if w]
    return re.compile(r"\b" + r"[\s_\-]*".join(words) + r"s?\b", re.IGNORECASE)


def mentioned_landmarks(text: str, landmarks: list[dict]) -> list[tuple[int, str]]:
    """(position, canonical name) of every landmark the text names by name or alias, in order of mention."""
    found: dict[str, int] = {}
    for lm in landmarks:
        for n in [lm["name"], *lm.get("aliases", [])]:
            m = _name_rx(n).search(text)
            if m and (lm["name"] not in found or m.start() < found[lm["name"]]):
                found[lm["name"]] = m.start()
    return sorted((pos, name) for name, pos in found.items())


def people_to_ask(text: str, landmarks: list[dict]) -> list[tuple[str, str, int]]:
    """(who, landmark, position) for each "ask <person> at <landmark>" in the text."""
    out = []
    for m in ASK_PERSON.finditer(text):
        after = mentioned_landmarks(text[m.end():m.end() + 60], landmarks)
        if after and after[0][0] == 0:
            out.append((m.group("who").lower(), after[0][1], m.end()))
    return out


class DeterministicPlanner:
    """Intent rules over the parsed request (see the module docstring)."""

    name = "deterministic"

    def __init__(self, nav_tries: int = NAV_TRIES) -> None:
        self.nav_tries = nav_tries

    def go(self, s: Session, landmark: str) -> bool:
        """Navigate, retrying a failed move; False (and a note) when the landmark cannot be reached."""
        for attempt in range(1, self.nav_tries + 1):
            step = s.call(NAVIGATE, {"landmark": landmark})
            if step.ok:
                return True
            if step.error and step.error.code != "navigation_failed":
                s.note(f"Could not go to {landmark}: {step.error.message}")
                return False
        s.note(f"Navigation to {landmark} failed {self.nav_tries} times; I went on without it.")
        return False

    def look(self, s: Session, landmark: str) -> bool:
        """Detect (twice when the first look keeps no food) and store what was kept; True when food was stored."""
        kept: list[dict] = []
        for _ in range(2):
            step = s.call(DETECT, {})
            if not step.ok:
                s.note(f"Looking at {landmark} failed: {step.error.message if step.error else 'no result'}")
                return False
            kept = [d for d in step.result["detections"] if d["kept"]]
            if kept:
                break
        if not kept:
            return False
        step = s.call(UPDATE_FOOD_ACCESS, {"items": [{"label": d["label"], "landmark": landmark, "count": d["count"]}
                                                     for d in kept]})
        return step.ok and bool(step.result["stored"])

    def preferences(self, s: Session) -> None:
        req = s.stated
        args: dict = {k: v for k, v in (("allergies", req.allergies), ("restrictions", req.diets),
                                        ("likes", req.likes), ("dislikes", req.dislikes)) if v}
        conditions = [c for c in req.conditions if c in ("diabetes", "hypertension", "obesity")]
        if conditions:
            args["condition"] = conditions[0]
        if args:
            step = s.call("update_preference", args)
            if not step.ok and step.error:
                s.note(f"Could not store the stated preferences: {step.error.message}")
        for cond in conditions[1:]:
            s.call("update_preference", {"condition": cond})

    def run(self, s: Session) -> Episode:
        """Plan and run the whole episode in ``s``; returns the finished episode."""
        req = s.stated
        self.preferences(s)
        wants_person = bool(ASK_PERSON.search(req.text))
        if req.from_home or wants_person:
            step = s.call("list_landmarks", {})
            landmarks = step.result["landmarks"] if step.ok else []
            people = people_to_ask(req.text, landmarks)
            for who, where, _ in people:
                if self.go(s, where):
                    asked = s.call("ask_user", {"question": QUESTION})
                    if not asked.ok and asked.error:
                        s.note(f"I could not ask the {who} at {where}: {asked.error.message}")
                    elif asked.ok:
                        s.note(f"The {who} at {where} said: \"{asked.result['reply']}\"")
            if req.from_home:
                person_places = {where for _, where, _ in people}
                places = [n for _, n in mentioned_landmarks(req.text, landmarks) if n not in person_places]
                for place in places or [DEFAULT_FOOD_PLACE]:
                    if self.go(s, place):
                        self.look(s, place)          # the answer says what was (not) found where
        args = {"without_food_access": True} if req.from_home and not s.looked else {}
        step = s.call("food_recommendation", args)
        if not step.ok and step.error:
            s.note(f"The recommendation failed: {step.error.message}")
        return s.finish()
