"""The embodied agent: the robot side (homes, landmarks, the robot interface), the agent on top of it, and the
episode record.

* ``home``: the home YAML file (:func:`load_home` → :class:`Home`);
* ``landmarks``: :class:`LandmarkStore`, persisted named places, resolved by name or alias;
* ``robot``: the :class:`Robot` protocol and :class:`SimulatedHome`;
* ``bridge``: ``ZmqRobot`` and ``FakeRobotServer`` (JSON over ZeroMQ; imported on its own so the rest works
  without pyzmq);
* ``trace``: :class:`Episode`, the record a planner fills and the benchmark grades;
* ``skills``: the seven typed skills, their validators, OpenAI tools and call grammar;
* ``session``: ``Session`` (one episode's state; the only place skills run) and ``replay``;
* ``planner``: ``DeterministicPlanner`` (intent rules); ``llm_planner``: ``LLMPlanner`` (tool calling under a
  grammar or through ``tools``, falling back to the rules). These import the assistant's modules, so they are
  imported on their own.
"""
from __future__ import annotations

from runtime.agent.home import Faults, Home, HomeFileError, Person, SceneObject, load_home, parse_home
from runtime.agent.landmarks import LANDMARKS_DB, Landmark, LandmarkStore, UnknownLandmark, landmark_key
from runtime.agent.robot import Detection, NavResult, Reply, Robot, SimulatedHome
from runtime.agent.trace import Answer, Episode, FoodAccessChange, MealAnswer, Step, StepError

__all__ = ["Answer", "Detection", "Episode", "Faults", "FoodAccessChange", "Home", "HomeFileError", "LANDMARKS_DB",
           "Landmark", "LandmarkStore", "MealAnswer", "NavResult", "Person", "Reply", "Robot", "SceneObject",
           "SimulatedHome", "Step", "StepError", "UnknownLandmark", "landmark_key", "load_home", "parse_home"]
