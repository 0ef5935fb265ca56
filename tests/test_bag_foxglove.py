"""Foxglove opens the fleet's bags: every recorded type read with Foxglove's own libraries.

The recorder (``python -m fleet.ros.recorder``, a real process over Fast DDS) records real rclpy
publishers of every message type a run records: ``/clock``, a robot's odometry, ground truth,
``cmd_vel``, ``tf``, the NavigateToGoal feedback and status topics, the sim's collisions and
separation, the fleet's markers and status. After SIGINT, ``devkit/bagcheck/check_bag.mjs`` reads
the file with ``@mcap/core``, ``@foxglove/rosmsg`` and ``@foxglove/rosmsg2-serialization`` (the
libraries the Foxglove app opens ROS 2 MCAP files with): every schema must parse and every message
must decode, and the counts must be those of the bag's own summary. ``make setup`` installs the
checker with ``npm ci`` when npm is on the machine; without Node.js the test skips.
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from action_msgs.msg import GoalStatus, GoalStatusArray
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from devkit.testing.spin import spin_until
from fleet.outputs import bag
from group_gp2_interfaces.action import NavigateToGoal
from sim_drake import processes
from sim_drake_msgs.msg import Collision, Separation

CHECKER = Path(__file__).resolve().parents[1] / "devkit" / "bagcheck"
NS = "/r1"
ROUNDS = 20


def _checker() -> list[str]:
    """The command that runs the checker, or skip when Node.js or its packages are missing."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("Node.js is not installed: the Foxglove bag check needs it")
    if not (CHECKER / "node_modules" / "@mcap" / "core").is_dir():
        pytest.skip(f"run `make setup` (npm ci in {CHECKER}) to install the Foxglove libraries")
    return [node, str(CHECKER / "check_bag.mjs")]


def _publishers(node: Node) -> list[tuple[object, object]]:
    """One (publisher, message) per recorded topic; the action status is latched like a server's."""
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    feedback = NavigateToGoal.Impl.FeedbackMessage()
    feedback.feedback.distance_remaining = 1.25
    status = GoalStatusArray(status_list=[GoalStatus(status=GoalStatus.STATUS_EXECUTING)])
    tf = TFMessage(transforms=[TransformStamped(child_frame_id="base_link")])
    marker = MarkerArray(markers=[Marker(ns="footprint", type=Marker.CUBE)])
    fleet_status = DiagnosticArray(status=[DiagnosticStatus(name="fleet/r1")])
    collision = Collision(robot_a="r1", robot_b="r2", penetration=0.001)
    return [
        (node.create_publisher(Clock, "/clock", 10), Clock()),
        (node.create_publisher(Odometry, f"{NS}/odometry/filtered", 10), Odometry()),
        (node.create_publisher(Odometry, f"{NS}/ground_truth/odom", 10), Odometry()),
        (node.create_publisher(TwistStamped, f"{NS}/cmd_vel", 10), TwistStamped()),
        (node.create_publisher(TFMessage, f"{NS}/tf", 10), tf),
        (
            node.create_publisher(
                NavigateToGoal.Impl.FeedbackMessage, f"{NS}/navigate_to_goal/_action/feedback", 10
            ),
            feedback,
        ),
        (
            node.create_publisher(
                GoalStatusArray, f"{NS}/navigate_to_goal/_action/status", latched
            ),
            status,
        ),
        (node.create_publisher(Collision, "/drake_sim/collisions", 10), collision),
        (node.create_publisher(Separation, "/drake_sim/separation", latched), Separation()),
        (node.create_publisher(MarkerArray, "/fleet/markers", 10), marker),
        (node.create_publisher(DiagnosticArray, "/fleet_runner/status", 10), fleet_status),
    ]


def _record(context: Context, out: Path, env: dict[str, str], kill: bool) -> list[str]:
    """Record ROUNDS of every publisher into ``out``; end the recorder by SIGINT or SIGKILL.

    Each recording has its own node and publishers, so no latched message of an earlier one
    reaches it. Before a SIGKILL the test waits until every message is in the file (the
    recorder flushes a chunk every second; ``fleet.outputs.bag`` reads the unfinished file), so what
    is checked is exactly what a kill leaves behind. Returns the recorded topics.
    """
    node = Node("bag_types", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    pubs = _publishers(node)
    topics = [p.topic_name for p, _ in pubs]
    log = out.with_suffix(".log")
    cmd = [sys.executable, "-m", "fleet.ros.recorder", str(out), "--namespace", NS]
    cmd += ["--topic", "/fleet_runner/status"]  # as fleet run's bring-up asks
    proc = processes.start(cmd, log, env=env)
    try:
        subscribed = lambda: all(node.count_subscribers(t) > 0 for t in topics)  # noqa: E731
        assert spin_until(executor, subscribed, 60), log.read_text()
        for _ in range(ROUNDS):
            for pub, msg in pubs:
                pub.publish(msg)
            spin_until(executor, lambda: False, 0.05)
        if kill:
            total = len(pubs) * ROUNDS
            everything = lambda: out.exists() and len(bag.messages(out)) == total  # noqa: E731
            assert spin_until(executor, everything, 30), log.read_text()
            proc.kill()
            proc.wait(10)
        else:
            spin_until(executor, lambda: False, 1.0)  # the last messages reach the recorder
            assert processes.stop(proc, 10.0) == [0], log.read_text()
    finally:
        processes.stop(proc, 5.0)
        executor.shutdown()
        node.destroy_node()
    return topics


def _foxglove_read(checker: list[str], path: Path) -> dict:
    """What Foxglove's readers make of the file (the checker's JSON), asserting no error."""
    done = subprocess.run([*checker, str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout)
    assert found["profile"] == "ros2" and found["errors"] == {}, found["errors"]
    encodings = {(c["encoding"], c["schemaEncoding"]) for c in found["channels"].values()}
    assert encodings == {("cdr", "ros2msg")}
    return found


def test_foxglove_libraries_read_every_recorded_type(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Every schema parses and every message decodes, after Ctrl-C and after a kill -9."""
    checker = _checker()
    topics = _record(ros_context, tmp_path / "run.mcap", ros_env, kill=False)
    _record(ros_context, tmp_path / "killed.mcap", ros_env, kill=True)
    info = bag.info(tmp_path / "run.mcap")
    assert info.finished and info.counts == dict.fromkeys(topics, ROUNDS)
    found = _foxglove_read(checker, tmp_path / "run.mcap")
    assert found["indexed"]
    channels = found["channels"]
    assert {t: c["count"] for t, c in channels.items()} == info.counts
    assert channels[f"{NS}/navigate_to_goal/_action/feedback"]["fields"] == ["goal_id", "feedback"]
    assert channels["/drake_sim/collisions"]["schema"] == "sim_drake_msgs/msg/Collision"
    # kill -9: no summary, no index; read front to back, every flushed message is there.
    assert not bag.info(tmp_path / "killed.mcap").finished
    killed = _foxglove_read(checker, tmp_path / "killed.mcap")
    assert not killed["indexed"]
    assert {t: c["count"] for t, c in killed["channels"].items()} == info.counts
