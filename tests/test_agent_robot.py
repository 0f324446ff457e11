"""The robot side of the embodied agent: home files, landmark store, simulated home, ZeroMQ bridge, episodes."""
from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import pytest
import zmq

from runtime.agent.bridge import FakeRobotServer, RobotError, RobotUnavailable, ZmqRobot, handle_request
from runtime.agent.home import HomeFileError, load_home
from runtime.agent.landmarks import LandmarkStore, UnknownLandmark
from runtime.agent.robot import DISTRACTORS, NAVIGATION_FAILED, Robot, SimulatedHome
from runtime.agent.trace import Episode, FoodAccessChange

REPO = Path(__file__).resolve().parent.parent
DEMO = REPO / "evaluation" / "embodied" / "homes" / "demo.yaml"
BRIEF_HOME = """\
name: demo-apartment
start: living room
landmarks:
  - {name: kitchen, x: 4.0, y: 1.5, aliases: [galley]}
  - {name: pantry, x: 5.2, y: 0.4}
  - {name: living room, x: 0.0, y: 0.0}
  - {name: reception, x: -3.0, y: 2.0}
objects:                       # what the camera sees at a landmark
  kitchen: [{label: orange, count: 3}, {label: greek yogurt}, {label: bread}, {label: chair}]
  pantry: [{label: rolled oats}, {label: peanut butter}]
people:                        # who is at a landmark and what they answer to ask_user
  reception: {name: guest, says: "I'm allergic to peanuts and I'd like something light."}
faults: {navigation_failure: 0.0, detection_miss: 0.0, false_detection: 0.0, seed: 0}
"""


@pytest.fixture
def home_file(tmp_path: Path) -> Path:
    path = tmp_path / "home.yaml"
    path.write_text(BRIEF_HOME)
    return path


@pytest.fixture
def home(home_file: Path):
    return load_home(home_file)


def with_faults(home, **faults):
    return home.model_copy(update={"faults": home.faults.model_copy(update=faults)})


# ------------------------------------------------------------------------------------------------ home file


def test_home_file_loads_with_defaults(home):
    assert home.name == "demo-apartment" and home.start == "living room"
    assert [lm.name for lm in home.landmarks] == ["kitchen", "pantry", "living room", "reception"]
    assert home.objects["kitchen"][0].count == 3 and home.objects["kitchen"][1].count == 1
    assert home.faults.confidence_noise == 0.0 and home.faults.seed == 0
    assert home.people["reception"].name == "guest"
    assert home.landmark(" Galley ").name == "kitchen"


def test_demo_homes_are_valid():
    demo = load_home(DEMO)
    kitchen = {o.label for o in demo.objects["kitchen"]}
    assert {"orange", "greek yogurt", "bread", "eggs", "chicken breast", "chair", "kettle"} <= kitchen
    assert {"rolled oats", "peanut butter", "canned tuna"} <= {o.label for o in demo.objects["pantry"]}
    faulty = load_home(DEMO.parent / "faulty.yaml")
    assert faulty.faults.navigation_failure > 0 and faulty.objects == demo.objects


@pytest.mark.parametrize("edit, needle", [
    (lambda t: t.replace("seed: 0}", "seed: 0, gremlins: 1}"), "unknown key 'gremlins' in faults"),
    (lambda t: t.replace("{label: bread}", "{label: bread, colour: brown}"), "unknown key 'colour' in objects.kitchen[2]"),
    (lambda t: t + "weather: sunny\n", "unknown key 'weather' in top level"),
    (lambda t: t.replace("pantry: [", "garage: ["), "objects.garage refers to unknown landmark 'garage'"),
    (lambda t: t.replace("start: living room", "start: attic"), "start refers to unknown landmark 'attic'"),
    (lambda t: t.replace("navigation_failure: 0.0", "navigation_failure: 1.5"), "faults.navigation_failure"),
    (lambda t: t.replace("aliases: [galley]", "aliases: [pantry]"), "is also used by"),
])
def test_home_file_errors_name_key_and_file(tmp_path, edit, needle):
    path = tmp_path / "bad.yaml"
    path.write_text(edit(BRIEF_HOME))
    with pytest.raises(HomeFileError) as err:
        load_home(path)
    assert needle in str(err.value) and str(path) in str(err.value)


def test_home_file_not_a_mapping(tmp_path):
    (tmp_path / "list.yaml").write_text("- a\n- b\n")
    with pytest.raises(HomeFileError, match="must be a YAML mapping"):
        load_home(tmp_path / "list.yaml")
    with pytest.raises(HomeFileError, match="does not exist"):
        load_home(tmp_path / "missing.yaml")


# ------------------------------------------------------------------------------------------------ landmarks


def test_landmark_store_persists_edits(home, tmp_path):
    path = tmp_path / "landmarks.sqlite"
    store = LandmarkStore.from_home(home, path)
    assert [lm.name for lm in store.list()] == ["kitchen", "living room", "pantry", "reception"]
    assert store.resolve("LIVING_room").name == "living room"
    assert store.resolve("livingroom").name == "living room"
    assert store.resolve("the galley".removeprefix("the ")).name == "kitchen"
    store.add("Bedroom", 1.0, -2.0, aliases=["master bedroom"])
    store.remove("reception")
    again = LandmarkStore.from_home(home, path)  # not empty: the edits stay
    assert [lm.name for lm in again.list()] == ["Bedroom", "kitchen", "living room", "pantry"]
    assert again.resolve("Master  Bedroom").x == 1.0
    reset = LandmarkStore.from_home(home, path, reset=True)
    assert "reception" in [lm.name for lm in reset.list()]


def test_landmark_store_errors_are_structured_and_atomic(home, tmp_path):
    store = LandmarkStore.from_home(home, tmp_path / "lm.sqlite")
    with pytest.raises(UnknownLandmark) as err:
        store.resolve("garage")
    assert err.value.known == ["kitchen", "living room", "pantry", "reception"]
    assert err.value.to_error()["code"] == "unknown_landmark" and "garage" in str(err.value)
    before = store.list()
    with pytest.raises(ValueError, match="already belongs to 'kitchen'"):
        store.add("scullery", 1, 1, aliases=["back door", "Galley"])  # second alias collides: nothing is written
    assert store.list() == before
    with pytest.raises(UnknownLandmark):
        store.resolve("back door")
    with pytest.raises(UnknownLandmark):
        store.remove("attic")


# ------------------------------------------------------------------------------------------------ simulation


def test_simulated_home_navigates_detects_asks(home):
    robot = SimulatedHome(home)
    assert isinstance(robot, Robot)
    assert robot.current_landmark() == "living room" and robot.position() == (0.0, 0.0)
    assert robot.ask("any allergies?") is None
    nav = robot.navigate("Galley")
    assert nav.ok and nav.landmark == "kitchen" and (nav.x, nav.y) == (4.0, 1.5)
    assert nav.duration_s == pytest.approx(math.hypot(4.0, 1.5) / 0.5) and robot.now_s == pytest.approx(nav.duration_s)
    seen = robot.detect()
    assert [(d.label, d.count, d.landmark) for d in seen] == [
        ("orange", 3, "kitchen"), ("greek yogurt", 1, "kitchen"), ("bread", 1, "kitchen"), ("chair", 1, "kitchen")]
    assert all(d.confidence == pytest.approx(0.9) for d in seen)
    robot.navigate("reception")
    reply = robot.ask("Do you have any allergies?")
    assert reply is not None and reply.who == "guest" and "peanuts" in reply.text
    between = robot.navigate((1.0, 1.0))
    assert between.ok and between.landmark is None and robot.detect() == []
    near = robot.navigate((5.1, 0.5))
    assert near.landmark == "pantry"
    with pytest.raises(UnknownLandmark):
        robot.navigate("garage")


def test_simulated_faults_are_seeded_and_reproducible(home):
    faulty = with_faults(home, navigation_failure=0.5, detection_miss=0.3, false_detection=0.5,
                         confidence_noise=0.2, seed=3)

    def run(seed=None):
        robot = SimulatedHome(faulty, seed=seed)
        out = []
        for target in ["kitchen", "pantry", "kitchen", "living room", "kitchen"] * 4:
            nav = robot.navigate(target)
            out.append((nav.ok, nav.landmark, tuple((d.label, round(d.confidence, 6)) for d in robot.detect())))
        return out, robot.now_s

    first, second, other = run(), run(), run(seed=4)
    assert first == second and first != other
    navs = [ok for ok, _, _ in first[0]]
    assert not all(navs) and any(navs)
    labels = {lab for _, _, dets in first[0] for lab, _ in dets}
    assert labels & set(DISTRACTORS)
    confs = [c for _, _, dets in first[0] for _, c in dets]
    assert all(0.0 <= c <= 1.0 for c in confs) and len(set(confs)) > 1


def test_failed_navigation_stays_put(home):
    robot = SimulatedHome(with_faults(home, navigation_failure=1.0))
    nav = robot.navigate("kitchen")
    assert not nav.ok and nav.error == NAVIGATION_FAILED and nav.landmark == "living room"
    assert robot.position() == (0.0, 0.0) and robot.now_s > 0


# ------------------------------------------------------------------------------------------------ bridge


def test_zmq_client_against_fake_server_every_op(home):
    with FakeRobotServer(home) as server, ZmqRobot(server.endpoint, timeout_s=2.0, retries=1) as robot:
        assert server.port and server.endpoint == f"tcp://127.0.0.1:{server.port}"
        assert isinstance(robot, Robot)
        assert robot.position() == (0.0, 0.0) and robot.current_landmark() == "living room"
        assert [lm.name for lm in robot.landmarks()][:2] == ["kitchen", "pantry"]
        assert robot.landmarks()[0].aliases == ["galley"]
        nav = robot.navigate("galley")
        assert nav.ok and nav.landmark == "kitchen" and nav.duration_s > 0
        assert [d.label for d in robot.detect()] == ["orange", "greek yogurt", "bread", "chair"]
        assert robot.ask("hello?") is None
        robot.navigate((-3.0, 2.0))
        assert robot.current_landmark() == "reception" and robot.ask("allergies?").who == "guest"
        with pytest.raises(UnknownLandmark) as err:
            robot.navigate("garage")
        assert "kitchen" in err.value.known and err.value.name == "garage"
        with pytest.raises(RobotError) as err:
            robot.request("dance")
        assert err.value.code == "unknown_op"
        with pytest.raises(RobotError) as err:
            robot.request("navigate", {"x": "far"})
        assert err.value.code == "bad_args"


def test_server_validates_envelopes(home):
    sim = SimulatedHome(home)
    assert handle_request(sim, [1])["error"]["code"] == "bad_request"
    assert handle_request(sim, {"v": 1, "op": "position", "args": {}})["error"]["code"] == "bad_request"
    assert handle_request(sim, {"v": 2, "id": 1, "op": "position", "args": {}})["error"]["code"] == "unsupported_version"
    ok = handle_request(sim, {"v": 1, "id": 5, "op": "position", "args": {}})
    assert ok == {"v": 1, "id": 5, "ok": True, "result": {"x": 0.0, "y": 0.0, "landmark": "living room"}}


def test_endpoints_are_local_only(home):
    with pytest.raises(ValueError, match="127.0.0.1"):
        ZmqRobot("tcp://10.0.0.5:5555")
    with pytest.raises(ValueError, match="127.0.0.1"):
        ZmqRobot("tcp://127.0.0.1:*")
    with pytest.raises(ValueError, match="127.0.0.1"):
        FakeRobotServer(home, endpoint="tcp://0.0.0.0:*")


def test_silent_server_times_out_reconnects_then_unavailable():
    ctx = zmq.Context()
    silent = ctx.socket(zmq.ROUTER)  # reads every request, answers none
    silent.setsockopt(zmq.LINGER, 0)
    port = silent.bind_to_random_port("tcp://127.0.0.1")
    try:
        robot = ZmqRobot(f"tcp://127.0.0.1:{port}", timeout_s=0.15, retries=2)
        t0 = time.perf_counter()
        with pytest.raises(RobotUnavailable, match="after 3 attempts"):
            robot.position()
        assert time.perf_counter() - t0 < 2.0 and robot.reconnects == 2
        received = []
        while silent.poll(200, zmq.POLLIN):
            received.append(json.loads(silent.recv_multipart()[-1]))
        assert len(received) == 3 and {r["id"] for r in received} == {1}  # the same request, resent
        robot.close()
    finally:
        silent.close()
        ctx.term()


def test_client_recovers_when_server_restarts(home):
    first = FakeRobotServer(home).start()
    port = first.port
    robot = ZmqRobot(first.endpoint, timeout_s=0.2, retries=10)
    try:
        assert robot.navigate("kitchen").ok
        first.stop()
        second = FakeRobotServer(home, endpoint=f"tcp://127.0.0.1:{port}")
        timer = threading.Timer(0.5, second.start)  # comes back while the client is retrying
        timer.start()
        try:
            assert robot.current_landmark() == "living room"  # a fresh robot: the restart is visible
            assert robot.reconnects >= 1
        finally:
            timer.join()
            second.stop()
    finally:
        first.stop()
        robot.close()


def test_late_reply_is_resent_and_executed_once(home):
    with FakeRobotServer(home, delays=[0.4]) as server, ZmqRobot(server.endpoint, timeout_s=0.2, retries=3) as robot:
        nav = robot.navigate("kitchen")
        assert nav.ok and nav.landmark == "kitchen" and robot.reconnects >= 1
        assert server.received >= 2 and server.handled == 1  # the resend got the cached reply
        assert robot.navigate("pantry").ok and server.handled == 2


# ------------------------------------------------------------------------------------------------ episodes


def test_episode_round_trip(tmp_path):
    ep = Episode(request="I had toast", planner="scripted", user="t7", home="demo-apartment")
    ep.add_step("navigate_to_landmark", {"landmark": "kitchen"}, ok=True, result={"ok": True, "landmark": "kitchen"},
                duration_s=0.01, sim_time_s=8.5)
    ep.add_step("navigate_to_landmark", {"landmark": "garage"}, ok=False, error={"code": "unknown_landmark", "message": "no",
                                                                   "known": ["kitchen"]})
    ep.add_step("update_food_access", {}, ok=True,
                store_changes=[FoodAccessChange(label="bread", food_id="sr:1", landmark="kitchen").model_dump()])
    path = ep.save(tmp_path / "episodes" / "task7.json")
    back = Episode.load(path)
    assert back == ep and [s.i for s in back.trace] == [0, 1, 2]
    assert back.trace[1].error.model_extra == {"known": ["kitchen"]}
    assert list(path.parent.iterdir()) == [path]
