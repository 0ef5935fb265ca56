"""``/fleet/markers`` over real Fast DDS and the Foxglove live view of a serve node (no sim).

The fleet nodes run against the scripted servers of ``fleet_fake_server``; the Foxglove side is
checked with the protocol client of ``devkit.testing.foxglove_client`` over a real WebSocket.
"""

import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from visualization_msgs.msg import Marker, MarkerArray

from devkit.testing.fleet_fake_server import FakeNavServer
from devkit.testing.foxglove_client import FoxgloveClient
from devkit.testing.spin import spin_until
from fleet.core.dispatch import Task
from fleet.core.mission import load_mission
from fleet.core.report import Outcome, plan_mission
from fleet.core.tasklog import TaskLog
from fleet.ros.adapter import RobotSpec
from fleet.ros.live import CANCEL_ALL, CANCEL_PREFIX, STATUS_TOPIC, LiveView, status_message
from fleet.ros.markers import MARKERS_TOPIC
from fleet.ros.runner import MissionRunner
from fleet.ros.serve import ServeNode

NAMES = ("r1", "r2", "r3")


def _mission(tmp_path: Path) -> Path:
    """Three robots with two goals each."""
    lines = ["name: m", "robots:"]
    lines += [f"  - {{name: {n}, namespace: /{n}, start: {{x: 0.0, y: {i}.0}}}}"
              for i, n in enumerate(NAMES)]  # fmt: skip
    lines += ["goals:"]
    for i, n in enumerate(NAMES):
        lines += [f"  {n}:", f"    - {{x: 3.0, y: {i}.0}}", f"    - {{x: 0.0, y: {i}.0}}"]
    path = tmp_path / "m.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _with_servers(context: Context, node: Node) -> tuple[SingleThreadedExecutor, list]:
    """An executor spinning ``node`` and one scripted 30 s server per robot of NAMES."""
    servers = [FakeNavServer(context, f"/{n}", duration=30.0) for n in NAMES]
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    for s in servers:
        executor.add_node(s.node)
    return executor, servers


def _footprints(msg: MarkerArray) -> list[Marker]:
    """The footprint markers of an array."""
    return [m for m in msg.markers if m.ns == "footprint"]


def test_markers_only_with_a_subscriber_one_footprint_per_robot(
    ros_context: Context, tmp_path: Path
) -> None:
    """No subscriber: nothing published; then DELETEALL first, a footprint and goal per robot."""
    path = _mission(tmp_path)
    report, _ = plan_mission(load_mission(path), path)
    runner = MissionRunner(report, None, context=ros_context)
    executor, servers = _with_servers(ros_context, runner)
    runner.start()
    active = lambda: all(r.current for r in runner.status())  # noqa: E731
    assert spin_until(executor, lambda: active() and all(s.goals for s in servers), 30)
    spin_until(executor, lambda: False, 2.0)  # four publishing periods, nobody listening
    assert runner.markers.published == 0
    probe = Node("marker_probe", context=ros_context)
    got: list[MarkerArray] = []
    probe.create_subscription(MarkerArray, MARKERS_TOPIC, got.append, 1)
    executor.add_node(probe)
    try:
        assert spin_until(executor, lambda: bool(got), 20), "no MarkerArray with a subscriber"
        msg = got[-1]
        assert msg.markers[0].action == Marker.DELETEALL
        feet = _footprints(msg)
        assert len(feet) == len(NAMES)
        assert all(m.header.frame_id == "odom" and m.type == Marker.CUBE for m in feet)
        assert sorted(m.id for m in feet) == [0, 1, 2]
        assert [round(m.scale.x, 3) for m in feet] == [0.197] * 3
        arrows = {m.id: m for m in msg.markers if m.ns == "goal"}
        assert sorted(arrows) == [0, 1, 2]
        assert all(abs(arrows[i].pose.position.x - 3.0) < 1e-9 for i in arrows)
        queued = [m for m in msg.markers if m.ns == "queue" and m.type == Marker.SPHERE_LIST]
        assert len(queued) == 3 and all(len(m.points) == 1 for m in queued)
        labels = sorted(m.text for m in msg.markers if m.ns == "name")
        assert labels == [f"{n} (active)" for n in NAMES]
        # traffic on (the default): each robot's held path, one SPHERE_LIST of its discs, along
        # its lane (y = i) up to its goal at x = 3; feedback releases it behind the robot, so
        # how much is left depends on when the scene was built, and only ever shrinks.
        held = {m.id: m for m in msg.markers if m.ns == "reservation"}
        assert sorted(held) == [0, 1000, 2000]
        for i, status in enumerate(runner.status()):
            discs = held[1000 * i]
            assert discs.type == Marker.SPHERE_LIST and len(discs.points) >= 2
            assert all(abs(p.y - i) < 1e-6 for p in discs.points)
            assert abs(max(p.x for p in discs.points) - 3.0) <= status.held.radius
            assert len(discs.points) >= len(status.held.points)
            assert abs(discs.scale.x - 2 * status.held.radius) < 1e-9
        assert not any(m.ns == "wanted" for m in msg.markers)  # nobody blocked
        runner.cancel_all()
        assert spin_until(executor, lambda: runner.done, 20)
    finally:
        probe.destroy_node()
        runner.destroy_node()
        for s in servers:
            s.node.destroy_node()


@contextmanager
def _spinning(executor: SingleThreadedExecutor) -> Iterator[None]:
    """Spin ``executor`` in a thread (the WebSocket client blocks the test's thread)."""
    stop = threading.Event()

    def run() -> None:
        """Spin until stopped."""
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(5)


def test_foxglove_view_of_serve_streams_and_cancels(ros_context: Context, tmp_path: Path) -> None:
    """A serve node's live view: scene and status decode; cancel/r2 and cancel_all end tasks."""
    specs = [RobotSpec(n, f"/{n}", (0.0, float(i), 0.0)) for i, n in enumerate(NAMES)]
    log = TaskLog(tmp_path / "tasks.jsonl")
    node = ServeNode(specs, log, context=ros_context)
    executor, servers = _with_servers(ros_context, node)
    watches = {}
    for i, n in enumerate(NAMES):
        for k in range(2):
            t = Task(id=f"{n}/{k + 1}", robot=n, x=2.0 + k, y=float(i), final_heading=0.0)
            watches[t.id] = node.submit_logged(t, "mission", None)
    first = status_message(node, 0.0)["robots"]  # before any feedback: the start poses
    assert [(r["x"], r["y"], r["waits_for"]) for r in first] == [(0.0, 0.0, []), (0.0, 1.0, []),
                                                                 (0.0, 2.0, [])]  # fmt: skip
    live = LiveView(node, port=0)
    try:
        with _spinning(executor), FoxgloveClient.open(live.url) as client:
            assert client.ws.subprotocol == "foxglove.sdk.v1"
            assert client.wait(lambda: MARKERS_TOPIC in client.channels
                               and STATUS_TOPIC in client.channels, 10)  # fmt: skip
            channel = client.channels[MARKERS_TOPIC]
            assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg")
            assert channel["schemaName"] == "visualization_msgs/msg/MarkerArray"
            assert "MSG: visualization_msgs/Marker" in channel["schema"]
            assert set(client.services) == {CANCEL_ALL} | {CANCEL_PREFIX + n for n in NAMES}
            client.subscribe(MARKERS_TOPIC)
            client.subscribe(STATUS_TOPIC)

            def scene_active() -> bool:
                """The newest status shows every robot active."""
                status = client.messages.get(STATUS_TOPIC)
                if not status or not client.messages.get(MARKERS_TOPIC):
                    return False
                robots = json.loads(status[-1])["robots"]
                return [r["state"] for r in robots] == ["active"] * 3

            assert client.wait(scene_active, 30), client.messages.get(STATUS_TOPIC, [])[-1:]
            msg = deserialize_message(client.messages[MARKERS_TOPIC][-1], MarkerArray)
            assert len(_footprints(msg)) == 3
            status = json.loads(client.messages[STATUS_TOPIC][-1])
            assert [r["name"] for r in status["robots"]] == list(NAMES)
            call = client.call(CANCEL_PREFIX + "r2", b"{}")
            assert client.wait(lambda: call in client.responses, 10)
            encoding, payload = client.responses[call]
            answer = json.loads(payload)
            assert encoding == "json" and answer["success"], answer
            assert "r2/1" in answer["message"] and "r2/2" in answer["message"]
            ended = lambda *ids: all(watches[i].done.done() for i in ids)  # noqa: E731
            assert client.wait(lambda: ended("r2/1", "r2/2"), 20)
            assert not ended("r1/1") and not ended("r3/1")
            call = client.call(CANCEL_ALL, b"{}")
            assert client.wait(lambda: call in client.responses, 10)
            assert json.loads(client.responses[call][1])["success"]
            assert client.wait(lambda: ended(*watches), 20)
        outcomes = {t: w.done.result().outcome for t, w in watches.items()}
        assert set(outcomes.values()) == {Outcome.OPERATOR_CANCELED}, outcomes
    finally:
        live.close()
        node.destroy_node()
        log.close()
        for s in servers:
            s.node.destroy_node()
