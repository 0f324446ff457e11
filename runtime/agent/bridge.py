"""A real robot behind ZeroMQ: the client the agent uses, a fake server for tests, and the wire protocol.

Wire protocol, version 1
========================

Transport. ZeroMQ REQ (agent) / REP (robot), one JSON object (UTF-8) per message, one reply per request.
Both ends use TCP on 127.0.0.1 only; a robot on another machine is reached through a tunnel or a local
proxy (e.g. ``ssh -L 5555:127.0.0.1:5555 robot``).

Request::

    {"v": 1, "id": 7, "op": "navigate", "args": {"landmark": "kitchen"}}

* ``v`` (int): protocol version, 1. A server that does not speak it answers ``unsupported_version``.
* ``id`` (int): request number, increasing per client from 1. The reply carries the same ``id``. A request
  that timed out is sent again with the same ``id``, op and args; a server should answer a repeat of its
  last request with its cached reply instead of executing it twice (a navigation must not run twice).
* ``op`` (str): one of the operations below. ``args`` (object): its arguments (``{}`` when it takes none).

Reply, success::

    {"v": 1, "id": 7, "ok": true, "result": {...}}

Reply, failure::

    {"v": 1, "id": 7, "ok": false,
     "error": {"code": "unknown_landmark", "message": "...", "name": "garage", "known": ["kitchen", "pantry"]}}

``error.code`` is one of ``bad_request`` (not JSON, not an object, or ``v``/``id``/``op``/``args`` missing or
of the wrong type; ``id`` is then null if it could not be read), ``unsupported_version``, ``unknown_op``,
``bad_args`` (missing or wrongly typed arguments), ``unknown_landmark`` (with ``name``: the name asked for, and
``known``: the robot's landmark names),
``internal`` (anything else on the robot). ``message`` is for people. Extra fields are allowed in ``error``.

Operations (``result`` fields; x, y in metres on the home map, durations in seconds):

* ``position``, args ``{}``, result ``{"x": float, "y": float, "landmark": str | null}``: where the robot is
  and the landmark it is at (null between landmarks).
* ``navigate``, args ``{"landmark": str}`` (name or alias, case/space-insensitive) or ``{"x": float, "y":
  float}``, result ``{"ok": bool, "landmark": str | null, "x": float, "y": float, "duration_s": float,
  "error": str | null}``. A move that was tried and failed is a *successful reply* with ``result.ok`` false,
  the robot's actual position and ``error`` (e.g. "navigation failed"); an unknown landmark is the
  ``unknown_landmark`` error. The reply is sent when the move has ended.
* ``detect``, args ``{}``, result ``{"detections": [{"label": str, "count": int >= 1, "confidence": float in
  [0, 1], "landmark": str | null}]}``: object classes the camera sees now.
* ``ask``, args ``{"question": str}``, result ``{"reply": {"who": str, "text": str} | null}``: the answer of
  the person here, null when no one is here.
* ``landmarks``, args ``{}``, result ``{"landmarks": [{"name": str, "x": float, "y": float, "aliases":
  [str]}]}``: the robot's map.

Versioning. Adding an op, an optional argument, a result field or an error code keeps ``v`` at 1: clients
ignore result fields they do not know, servers ignore unknown optional arguments. Removing or changing the
meaning of a field bumps ``v``.

Reliability (client side, the "lazy pirate" pattern). The client waits ``timeout_s`` for a reply; on a timeout
it closes its REQ socket (linger 0), opens a new one, and resends the same request, at most ``retries`` times;
then it raises :class:`RobotUnavailable`. So one call waits at most ``timeout_s * (retries + 1)`` seconds.
A reply whose ``v`` or ``id`` does not match the request is rejected (``RobotError`` with code ``bad_reply``);
an ``ok: false`` reply raises ``RobotError`` with the server's code (``UnknownLandmark`` for ``unknown_landmark``).

Over 250 lines because the client, the fake server used by the tests and the wire protocol's text are kept together so they cannot drift apart.
"""
from __future__ import annotations

import itertools
import json
import re
import threading
from collections.abc import Sequence
from typing import Any

import zmq

from runtime.agent.home import Home
from runtime.agent.landmarks import Landmark, UnknownLandmark
from runtime.agent.robot import Detection, NavResult, Reply, SimulatedHome

PROTOCOL_VERSION = 1
OPS = ("position", "navigate", "detect", "ask", "landmarks")
_LOCAL_ENDPOINT = re.compile(r"^tcp://127\.0\.0\.1:(\d+|\*)$")


class RobotError(RuntimeError):
    """The robot answered with an error (``code`` as in the protocol, ``message`` for people)."""

    def __init__(self, code: str, message: str, details: dict | None = None) -> None:
        self.code = code
        self.details = details or {}
        super().__init__(f"robot error {code}: {message}")


class RobotUnavailable(RobotError):
    """No reply after every retry: the robot or its bridge is down or unreachable."""

    def __init__(self, endpoint: str, attempts: int, timeout_s: float) -> None:
        super().__init__("unavailable", f"no reply from {endpoint} after {attempts} attempts of {timeout_s:g} s; "
                         "is the robot bridge running and the tunnel to 127.0.0.1 open?")
        self.endpoint = endpoint


def check_local_endpoint(endpoint: str, bind: bool) -> None:
    """Accept only ``tcp://127.0.0.1:<port>`` (``*`` as the port only when binding)."""
    m = _LOCAL_ENDPOINT.match(endpoint)
    if not m or (m.group(1) == "*" and not bind):
        raise ValueError(f"Endpoint {endpoint!r} is not allowed: use tcp://127.0.0.1:<port>"
                         f"{' (or :* for any free port)' if bind else ''}; reach a remote robot through a tunnel "
                         "to 127.0.0.1.")


class ZmqRobot:
    """The :class:`runtime.agent.robot.Robot` protocol over ZeroMQ REQ/REP (thread-safe, one request at a time)."""

    def __init__(self, endpoint: str, timeout_s: float = 5.0, retries: int = 3) -> None:
        check_local_endpoint(endpoint, bind=False)
        if timeout_s <= 0 or retries < 0:
            raise ValueError(f"timeout_s must be positive and retries >= 0 (got {timeout_s}, {retries}).")
        self.endpoint = endpoint
        self.timeout_s = timeout_s
        self.retries = retries
        self._ctx = zmq.Context()
        self._sock: zmq.Socket | None = None
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self.reconnects = 0

    # ------------------------------------------------------------------ transport

    def _open(self) -> zmq.Socket:
        sock = self._ctx.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(self.endpoint)
        return sock

    def _drop(self) -> None:
        if self._sock is not None:
            self._sock.close(linger=0)
            self._sock = None

    def request(self, op: str, args: dict | None = None) -> dict:
        """Send one request and return its ``result``; ``RobotError`` / ``RobotUnavailable`` on failure."""
        with self._lock:
            msg_id = next(self._ids)
            payload = json.dumps({"v": PROTOCOL_VERSION, "id": msg_id, "op": op, "args": args or {}}).encode()
            for attempt in range(self.retries + 1):
                if self._sock is None:
                    self._sock = self._open()
                self._sock.send(payload)
                if self._sock.poll(int(self.timeout_s * 1000), zmq.POLLIN):
                    raw = self._sock.recv()
                    break
                # lazy pirate: a REQ socket that missed its reply cannot send again; replace it
                self._drop()
                if attempt < self.retries:
                    self.reconnects += 1
            else:
                raise RobotUnavailable(self.endpoint, self.retries + 1, self.timeout_s)
        return self._parse(raw, msg_id)

    @staticmethod
    def _parse(raw: bytes, msg_id: int) -> dict:
        try:
            reply = json.loads(raw)
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise RobotError("bad_reply", f"reply is not JSON: {err}") from None
        if not isinstance(reply, dict) or reply.get("v") != PROTOCOL_VERSION or reply.get("id") != msg_id:
            raise RobotError("bad_reply", f"expected a v{PROTOCOL_VERSION} reply to id {msg_id}, got {reply!r:.200}")
        if reply.get("ok") is True and isinstance(reply.get("result"), dict):
            return reply["result"]
        err = reply.get("error") if isinstance(reply.get("error"), dict) else {}
        code, message = str(err.get("code", "bad_reply")), str(err.get("message", "error without a message"))
        if code == UnknownLandmark.code:
            raise UnknownLandmark(str(err.get("name", "?")), list(err.get("known", [])))
        raise RobotError(code, message, {k: v for k, v in err.items() if k not in ("code", "message")})

    def close(self) -> None:
        """Close the socket and the ZeroMQ context."""
        with self._lock:
            self._drop()
            self._ctx.term()

    def __enter__(self) -> ZmqRobot:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ the Robot protocol

    def position(self) -> tuple[float, float]:
        """The robot's (x, y)."""
        r = self.request("position")
        return (float(r["x"]), float(r["y"]))

    def current_landmark(self) -> str | None:
        """The landmark the robot is at, or None."""
        return self.request("position").get("landmark")

    def navigate(self, target: str | tuple[float, float]) -> NavResult:
        """Go to a landmark or a point (the reply comes when the move has ended)."""
        if isinstance(target, str):
            args: dict[str, Any] = {"landmark": target}
        else:
            x, y = target
            args = {"x": float(x), "y": float(y)}
        return NavResult.model_validate(self._known(self.request("navigate", args), NavResult))

    def detect(self) -> list[Detection]:
        """The objects the camera sees now."""
        return [Detection.model_validate(self._known(d, Detection)) for d in self.request("detect")["detections"]]

    def ask(self, question: str) -> Reply | None:
        """Ask whoever is here; None when no one is."""
        reply = self.request("ask", {"question": question}).get("reply")
        return Reply.model_validate(self._known(reply, Reply)) if reply else None

    def landmarks(self) -> list[Landmark]:
        """The robot's map."""
        return [Landmark.model_validate(self._known(lm, Landmark)) for lm in self.request("landmarks")["landmarks"]]

    @staticmethod
    def _known(fields: dict, model) -> dict:
        """Drop result fields this client does not know (allowed by the versioning rule)."""
        return {k: v for k, v in fields.items() if k in model.model_fields}


# ---------------------------------------------------------------------------------------------- the fake robot


def _error(msg_id, code: str, message: str, **extra) -> dict:
    return {"v": PROTOCOL_VERSION, "id": msg_id, "ok": False, "error": {"code": code, "message": message, **extra}}


def handle_request(robot: SimulatedHome, request: object) -> dict:
    """The reply of a v1 server backed by ``robot`` to one decoded request (used by :class:`FakeRobotServer`)."""
    if not isinstance(request, dict):
        return _error(None, "bad_request", "a request must be a JSON object")
    msg_id = request.get("id") if isinstance(request.get("id"), int) else None
    if msg_id is None or not isinstance(request.get("op"), str) or not isinstance(request.get("args", {}), dict) \
            or "v" not in request:
        return _error(msg_id, "bad_request", "a request needs v (int), id (int), op (str) and args (object)")
    if request["v"] != PROTOCOL_VERSION:
        return _error(msg_id, "unsupported_version", f"this robot speaks v{PROTOCOL_VERSION}, not v{request['v']}")
    op, args = request["op"], request.get("args", {})
    try:
        if op == "position":
            x, y = robot.position()
            result: dict = {"x": x, "y": y, "landmark": robot.current_landmark()}
        elif op == "navigate":
            if isinstance(args.get("landmark"), str):
                target: str | tuple[float, float] = args["landmark"]
            elif all(isinstance(args.get(k), (int, float)) and not isinstance(args.get(k), bool) for k in "xy"):
                target = (float(args["x"]), float(args["y"]))
            else:
                return _error(msg_id, "bad_args", "navigate needs {landmark: str} or {x: number, y: number}")
            result = robot.navigate(target).model_dump()
        elif op == "detect":
            result = {"detections": [d.model_dump() for d in robot.detect()]}
        elif op == "ask":
            if not isinstance(args.get("question"), str):
                return _error(msg_id, "bad_args", "ask needs {question: str}")
            reply = robot.ask(args["question"])
            result = {"reply": reply.model_dump() if reply else None}
        elif op == "landmarks":
            result = {"landmarks": [lm.model_dump() for lm in robot.landmarks()]}
        else:
            return _error(msg_id, "unknown_op", f"unknown op {op!r}; known: {', '.join(OPS)}")
    except UnknownLandmark as err:
        return _error(msg_id, err.code, str(err), name=err.name, known=err.known)
    except Exception as err:  # the robot's own failure: reported to the client, the server keeps serving
        return _error(msg_id, "internal", f"{type(err).__name__}: {err}")
    return {"v": PROTOCOL_VERSION, "id": msg_id, "ok": True, "result": result}


class FakeRobotServer:
    """Serves a :class:`SimulatedHome` over REP on 127.0.0.1 in a background thread (tests, demos).

    ``with FakeRobotServer(home) as server: ZmqRobot(server.endpoint)``; ``server.port`` is the bound port.
    A repeat of the last request (same id, op and args, as the client's retry sends) gets the cached reply
    instead of running again. ``delays`` holds the first replies back, the i-th by ``delays[i]`` seconds (to
    provoke client timeouts); ``received`` and ``handled`` count messages and executed requests."""

    def __init__(self, home: Home, endpoint: str = "tcp://127.0.0.1:*", seed: int | None = None,
                 delays: Sequence[float] = ()) -> None:
        check_local_endpoint(endpoint, bind=True)
        self.robot = SimulatedHome(home, seed=seed)
        self.requested_endpoint = endpoint
        self.delays = list(delays)
        self.port: int | None = None
        self.received = 0
        self.handled = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._failure: BaseException | None = None

    @property
    def endpoint(self) -> str:
        """The bound endpoint, for clients (after :meth:`start`)."""
        if self.port is None:
            raise RuntimeError("FakeRobotServer is not started; call start() or use it as a context manager.")
        return f"tcp://127.0.0.1:{self.port}"

    def start(self) -> FakeRobotServer:
        """Bind and start serving; returns when the socket is bound (``port`` set)."""
        if self._thread is not None:
            raise RuntimeError("FakeRobotServer already started")
        self._stop.clear()
        self._ready.clear()
        self._thread = threading.Thread(target=self._serve, name="fake-robot-server", daemon=True)
        self._thread.start()
        self._ready.wait(10.0)
        if self._failure is not None:
            self._thread.join()
            self._thread = None
            raise RuntimeError(f"FakeRobotServer could not bind {self.requested_endpoint}: {self._failure}")
        return self

    def stop(self) -> None:
        """Stop serving and close the socket (the port is free again when this returns)."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join(10.0)
        self._thread = None

    def __enter__(self) -> FakeRobotServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _serve(self) -> None:
        ctx = zmq.Context()
        sock = ctx.socket(zmq.REP)
        sock.setsockopt(zmq.LINGER, 0)
        try:
            sock.bind(self.requested_endpoint)
            self.port = int(sock.getsockopt_string(zmq.LAST_ENDPOINT).rsplit(":", 1)[1])
        except zmq.ZMQError as err:
            self._failure = err
            sock.close()
            ctx.term()
            self._ready.set()
            return
        self._ready.set()
        last: tuple[bytes, bytes] | None = None
        try:
            while not self._stop.is_set():
                if not sock.poll(50, zmq.POLLIN):
                    continue
                raw = sock.recv()
                delay = self.delays[self.received] if self.received < len(self.delays) else 0.0
                self.received += 1
                if delay and self._stop.wait(delay):
                    break
                if last is not None and last[0] == raw:
                    reply = last[1]
                else:
                    try:
                        request = json.loads(raw)
                    except (UnicodeDecodeError, json.JSONDecodeError):
                        request = None
                    reply = json.dumps(handle_request(self.robot, request)).encode()
                    last = (raw, reply)
                    self.handled += 1
                sock.send(reply)
        finally:
            sock.close(linger=0)
            ctx.term()
