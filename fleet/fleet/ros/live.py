"""Foxglove live view of a fleet (``fleet run --foxglove[=PORT]``, ``fleet serve --foxglove``).

A Foxglove WebSocket server (``foxglove-sdk``, protocol ``foxglove.websocket.v1``, localhost by
default) that needs nothing of ROS on the operator's side: open ``ws://localhost:PORT`` in the
Foxglove app. Channels:

- ``/fleet/markers``: the very ``visualization_msgs/msg/MarkerArray`` of the DDS topic
  (:mod:`fleet.ros.markers`), schema encoding ``ros2msg`` (the ``.msg`` definitions, dependencies
  appended as ``MSG:`` sections, the format ``ros2 bag`` writes into MCAP), message encoding
  ``cdr`` (``rclpy.serialization``). Foxglove's 3D panel renders MarkerArray natively, and the
  live view, the DDS topic and a recorded bag then show one message type with one schema.
- ``/fleet/status``: JSON (with a JSON schema), per robot its state (``blocked`` while traffic
  holds it, ``waits_for`` naming the robots it waits for), pose (the start pose before the first
  feedback), goal i/n, queue, predicted finish, distance remaining and counts (Raw Messages,
  Plot and Table panels).

Services (JSON request ``{}``, JSON response ``{"success": bool, "message": str}``, as
``std_srvs/Trigger``; Foxglove's Service Call panel calls them):

- ``/fleet/cancel/<robot>``, ``/fleet/cancel_all``. In ``fleet run`` they answer exactly as the
  runner's ``~/cancel/<robot>`` and ``~/cancel_all`` (both call
  :meth:`fleet.ros.runner.MissionRunner.operator_cancel`). In ``fleet serve``
  (which has no such services) they cancel the robot's current and queued tasks (all open tasks)
  as a client's cancel of those goals would; the robots stay in service.

Threads: the SDK calls a service handler on its own thread; the handler hands the cancel to the
node's executor (a guard condition wakes it) and waits, at most :data:`CANCEL_ANSWER_S`, for the
answer, so the fleet node is only ever touched from the executor.
"""

from __future__ import annotations

import json
import math
import queue
import re
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import foxglove
from ament_index_python.packages import get_package_share_directory
from foxglove.websocket import Capability
from rclpy.node import Node
from rclpy.serialization import serialize_message
from visualization_msgs.msg import MarkerArray

from fleet.core.report import Outcome
from fleet.outputs.scene import RobotScene, split_state
from fleet.ros.markers import MARKERS_TOPIC
from fleet.ros.runner import MissionRunner

#: Default port of the Foxglove WebSocket protocol.
DEFAULT_PORT = 8765
#: Channel of the robots' status (JSON).
STATUS_TOPIC = "/fleet/status"
#: Services: one per robot, and one for every robot.
CANCEL_PREFIX = "/fleet/cancel/"
CANCEL_ALL = "/fleet/cancel_all"
#: Longest wait (s) of a service handler for the executor to carry out a cancel.
CANCEL_ANSWER_S = 5.0

_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
}  # fmt: skip

_STATUS_SCHEMA = {
    "type": "object",
    "properties": {
        "stamp": {"type": "number", "description": "ROS time (s)"},
        "robots": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "name": {"type": "string"},
                    "namespace": {"type": "string"},
                    "state": {"type": "string"},
                    "waits_for": {"type": "array", "items": {"type": "string"}},
                    "goal": {"type": "integer"},
                    "goals": {"type": "integer"},
                    "queue": {"type": "integer"},
                    "x": {"type": ["number", "null"]},
                    "y": {"type": ["number", "null"]},
                    "yaw": {"type": ["number", "null"]},
                    "distance_remaining": {"type": ["number", "null"]},
                    "predicted_finish": {"type": ["number", "null"]},
                    "succeeded": {"type": "integer"},
                    "failed": {"type": "integer"},
                },
            },
        },
    },
}
_TRIGGER_REQUEST = {"type": "object", "properties": {}}
_TRIGGER_RESPONSE = {
    "type": "object",
    "properties": {"success": {"type": "boolean"}, "message": {"type": "string"}},
}


def ros2msg_schema(type_name: str) -> str:
    """The ``ros2msg`` schema text of a message type: its ``.msg`` and every dependency's.

    Args:
        type_name: ``package/msg/Type`` (or ``package/Type``), e.g.
            ``visualization_msgs/msg/MarkerArray``.

    Returns:
        The type's definition, then for each nested type a line of 80 ``=``, ``MSG: pkg/Type``
        and its definition (the MCAP ``ros2msg`` encoding that Foxglove and ``ros2 bag`` read).

    Raises:
        ValueError: A type whose ``.msg`` file is not installed.
    """

    def path_of(full: str) -> Path:
        """The installed .msg file of ``pkg/msg/Type``."""
        pkg, _, name = full.split("/")
        try:
            return Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg"
        except LookupError as exc:
            raise ValueError(f"message package {pkg!r} is not installed") from exc

    def normal(name: str, package: str) -> str:
        """``pkg/msg/Type`` of a field type written in a .msg of ``package``."""
        if name == "Header":
            return "std_msgs/msg/Header"
        parts = name.split("/")
        if len(parts) == 1:
            return f"{package}/msg/{name}"
        return f"{parts[0]}/msg/{parts[-1]}"

    root = normal(type_name, "")
    texts: dict[str, str] = {}
    todo = [root]
    while todo:
        full = todo.pop(0)
        if full in texts:
            continue
        path = path_of(full)
        if not path.is_file():
            raise ValueError(f"no definition of {full} ({path} does not exist)")
        texts[full] = text = path.read_text(encoding="utf-8")
        for line in text.splitlines():
            fields = line.split("#", 1)[0].split()
            if len(fields) < 2 or "=" in fields[1]:
                continue  # blank, or a constant
            base = re.sub(r"\[.*\]$", "", fields[0])
            base = re.sub(r"<=\d+$", "", base)
            if base not in _PRIMITIVES:
                todo.append(normal(base, full.split("/")[0]))
    parts = [texts[root].rstrip("\n")]
    for full, text in texts.items():
        if full != root:
            name = full.replace("/msg/", "/")
            parts.append("=" * 80 + f"\nMSG: {name}\n" + text.rstrip("\n"))
    return "\n".join(parts) + "\n"


def _number(value: float) -> float | None:
    """A finite float, None for NaN or infinity (JSON has neither)."""
    return float(value) if value is not None and math.isfinite(value) else None


def status_message(node: Any, stamp: float) -> dict[str, Any]:
    """The ``/fleet/status`` message of a fleet node.

    Args:
        node: A :class:`fleet.ros.runner.MissionRunner` or :class:`fleet.ros.serve.ServeNode` (its
            ``snapshot()`` and ``status()``).
        stamp: ROS time (s).

    Returns:
        ``{"stamp": s, "robots": [...]}``, one entry per robot in the fleet's order; ``state``
        is ``blocked`` (not the view's ``blocked by r2``) while ``waits_for`` names robots.
    """
    robots = []
    for v, s in zip(node.snapshot(), node.status(), strict=True):
        pose = v.pose or (math.nan, math.nan, math.nan)
        robots.append({
            "name": v.name, "namespace": v.namespace or "/",
            "state": split_state(str(v.state), s.waits_for), "waits_for": list(s.waits_for),
            "goal": v.goal, "goals": v.goals, "queue": v.queue,
            "x": _number(pose[0]), "y": _number(pose[1]), "yaw": _number(pose[2]),
            "distance_remaining": _number(v.distance_remaining),
            "predicted_finish": _number(v.predicted_finish),
            "succeeded": v.succeeded, "failed": v.failed,
        })  # fmt: skip
    return {"stamp": stamp, "robots": robots}


def operator_cancel(node: Any, robot: str | None) -> tuple[bool, str]:
    """Cancel one robot's work (None: every robot's), as the node's operator cancel does.

    Runs in the executor's thread.

    Args:
        node: The fleet node.
        robot: Robot name, None for all.

    Returns:
        ``(success, message)``: for a :class:`fleet.ros.runner.MissionRunner` the answer of its
        ``~/cancel/<robot>`` / ``~/cancel_all`` service; for a serve node whether any task was
        canceled, and which.
    """
    if isinstance(node, MissionRunner):  # fleet run: what its Trigger services answer
        return node.operator_cancel(robot)
    canceled = []
    for s in node.status():
        if robot is not None and s.name != robot:
            continue
        for task in ([s.current] if s.current else []) + list(s.queue):
            node.cancel(task, Outcome.OPERATOR_CANCELED, "canceled by the operator (Foxglove)")
            canceled.append(task)
    who = robot or "every robot"
    if not canceled:
        return False, f"{who}: nothing to cancel"
    return True, f"{who}: canceling {len(canceled)} task(s): {', '.join(canceled)}"


class LiveView:
    """The Foxglove WebSocket server of one fleet node (see the module docstring).

    Attributes:
        server: The SDK's server (``server.port`` is the port it listens on).
        url: ``ws://host:port``.
        sent: Scene messages logged to the WebSocket so far.
    """

    def __init__(self, node: Node, port: int = DEFAULT_PORT, host: str = "127.0.0.1") -> None:
        """Start the server and hook it to the node's marker publisher.

        Args:
            node: A fleet node with a ``markers`` :class:`fleet.ros.markers.MarkerPublisher`.
            port: TCP port (0: any free port).
            host: Address to listen on (default localhost only).
        """
        self.node = node
        self._context = foxglove.Context()
        schema = foxglove.Schema(
            name="visualization_msgs/msg/MarkerArray",
            encoding="ros2msg",
            data=ros2msg_schema("visualization_msgs/msg/MarkerArray").encode(),
        )
        self._markers = foxglove.Channel(
            MARKERS_TOPIC, schema=schema, message_encoding="cdr", context=self._context
        )
        self._status = foxglove.Channel(STATUS_TOPIC, schema=_STATUS_SCHEMA,
                                        context=self._context)  # fmt: skip
        self._requests: queue.Queue[tuple[str | None, Future]] = queue.Queue()
        self._guard = node.create_guard_condition(self._serve_requests)
        names = [s.name for s in node.status()]
        services = [self._service(CANCEL_PREFIX + n, n) for n in names]
        services.append(self._service(CANCEL_ALL, None))
        self.server = foxglove.start_server(
            name=f"fleet ({node.get_name()})",
            host=host,
            port=port,
            capabilities=[Capability.Services],
            supported_encodings=["json"],
            services=services,
            context=self._context,
        )
        self.url = f"ws://{host}:{self.server.port}"
        self.sent = 0
        self._closed = False
        node.markers.sinks.append(self)

    def _service(self, name: str, robot: str | None) -> foxglove.Service:
        """A cancel service whose handler waits for the executor's answer."""
        schema = foxglove.ServiceSchema(
            name="fleet/Cancel",
            request=foxglove.MessageSchema(encoding="json", schema=foxglove.Schema(
                name="fleet/CancelRequest", encoding="jsonschema",
                data=json.dumps(_TRIGGER_REQUEST).encode())),
            response=foxglove.MessageSchema(encoding="json", schema=foxglove.Schema(
                name="fleet/CancelResponse", encoding="jsonschema",
                data=json.dumps(_TRIGGER_RESPONSE).encode())),
        )  # fmt: skip

        def handler(_request: foxglove.ServiceRequest) -> bytes:
            """Hand the cancel to the executor and return its answer (SDK thread)."""
            done: Future = Future()
            self._requests.put((robot, done))
            self._guard.trigger()
            success, message = done.result(timeout=CANCEL_ANSWER_S)
            return json.dumps({"success": success, "message": message}).encode()

        return foxglove.Service(name, schema=schema, handler=handler)

    def _serve_requests(self) -> None:
        """Carry out the queued cancels (executor thread)."""
        while True:
            try:
                robot, done = self._requests.get_nowait()
            except queue.Empty:
                return
            if done.set_running_or_notify_cancel():
                try:
                    done.set_result(operator_cancel(self.node, robot))
                except Exception as exc:  # noqa: BLE001 - the client gets the error text
                    done.set_exception(exc)

    def wanted(self) -> bool:
        """Whether a WebSocket client subscribed to a channel.

        Returns:
            True while one is subscribed (the marker publisher then builds the scene).
        """
        return not self._closed and (self._markers.has_sinks() or self._status.has_sinks())

    def send(self, msg: MarkerArray, _robots: list[RobotScene]) -> None:
        """Log the scene and the status to the subscribed clients.

        Args:
            msg: The MarkerArray just built.
            _robots: The robots it shows (unused: the status comes from the node's snapshot).
        """
        if self._closed:
            return
        now = self.node.get_clock().now().nanoseconds
        if self._markers.has_sinks():
            self._markers.log(serialize_message(msg))
            self.sent += 1
        if self._status.has_sinks():
            self._status.log(status_message(self.node, now * 1e-9))

    def close(self) -> None:
        """Stop the server (idempotent); pending service calls time out."""
        if self._closed:
            return
        self._closed = True
        if self in self.node.markers.sinks:
            self.node.markers.sinks.remove(self)
        self.server.stop()


def start_live_view(node: Node, port: int | None) -> LiveView | None:
    """Start the Foxglove live view of ``node`` if a port was asked for (``--foxglove``).

    Args:
        node: The fleet node.
        port: ``--foxglove``'s value (None: no live view; 0: any free port).

    Returns:
        The live view, or None.
    """
    return None if port is None else LiveView(node, port)
