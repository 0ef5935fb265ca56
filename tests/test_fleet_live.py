"""The Foxglove live view of a real `fleet run` (Drake sim, GP2 servers) over a real WebSocket.

A protocol client (``devkit.testing.foxglove_client``, written from the protocol specification,
not with the SDK) connects to ``fleet run --foxglove=0``, receives the advertised channels and the
scene, and cancels one robot through the WebSocket service; the run's report must show it.
"""

import json
import re
import time
from pathlib import Path

from rclpy.serialization import deserialize_message
from visualization_msgs.msg import Marker, MarkerArray

from devkit.testing.fleet_system_probe import fleet, log_tail, wait_for, write_mission
from devkit.testing.foxglove_client import FoxgloveClient
from fleet.core.report import load_report
from sim_drake import processes

NAMES = ("robot1", "robot2", "robot3")


def _robot(name: str, y: float) -> dict:
    """A robot entry in namespace /<name> at (0, y)."""
    return {"name": name, "namespace": f"/{name}", "start": {"x": 0.0, "y": y, "yaw": 0.0}}


def test_foxglove_view_of_fleet_run_streams_the_scene_and_cancels_a_robot(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Scene and status of three robots arrive over the WebSocket; cancel/robot2 cancels it.

    robot2 drives 8 m (about 20 s of sim time), the others 1.5 m and back; robot2 is canceled
    once the status shows it active, so its goals end operator_canceled and the others succeed.
    The lanes are 2 m apart: robot1's way back is an arc (the controller turns while it drives)
    that dips 1 m below its lane, and must stay clear of where robot2 stops.
    """
    robots = [_robot(n, y) for n, y in zip(NAMES, (2.0, 0.0, -2.0), strict=True)]
    goals = {
        "robot1": [{"x": 1.5, "y": 2.0}, {"x": 0.0, "y": 2.0}],
        "robot2": [{"x": 8.0, "y": 0.0}, {"x": 0.0, "y": 0.0}],
        "robot3": [{"x": 1.5, "y": -2.0}],
    }
    mission = write_mission(tmp_path / "live.yaml", robots, goals, timeout=90.0)
    out, log = tmp_path / "out", tmp_path / "fleet.log"
    args = ["run", str(mission), "--out", str(out), "--rtf", "1.0", "--timeout", "150",
            "--no-view", "--server-timeout", "40", "--foxglove=0"]  # fmt: skip
    proc = fleet(args, ros_env, log)
    try:
        url = lambda: re.search(r"Foxglove live view: (ws://\S+)", log.read_text())  # noqa: E731
        assert wait_for(lambda: log.exists() and url() is not None, 60, proc), log_tail(log)
        with FoxgloveClient.open(url().group(1)) as client:
            topics = ("/fleet/markers", "/fleet/status")
            assert client.wait(lambda: all(t in client.channels for t in topics), 10)
            markers = client.channels["/fleet/markers"]
            assert markers["schemaName"] == "visualization_msgs/msg/MarkerArray"
            assert (markers["encoding"], markers["schemaEncoding"]) == ("cdr", "ros2msg")
            assert {"/fleet/cancel/robot2", "/fleet/cancel_all"} <= set(client.services)
            for topic in topics:
                client.subscribe(topic)

            def robot2_active() -> bool:
                """The newest status has robot2 driving its first goal, and a scene arrived."""
                status = client.messages.get("/fleet/status")
                if not status or not client.messages.get("/fleet/markers"):
                    return False
                r2 = json.loads(status[-1])["robots"][1]
                return r2["state"] == "active" and r2["goal"] == 1 and (r2["x"] or 0.0) > 0.3

            assert client.wait(robot2_active, 90), log_tail(log)
            msg = deserialize_message(client.messages["/fleet/markers"][-1], MarkerArray)
            assert msg.markers[0].action == Marker.DELETEALL
            feet = sorted((m for m in msg.markers if m.ns == "footprint"), key=lambda m: m.id)
            assert len(feet) == 3 and all(m.header.frame_id == "odom" for m in feet)
            labels = sorted(m.text.split(" ")[0] for m in msg.markers if m.ns == "name")
            assert labels == list(NAMES)
            r2_goal = next(m for m in msg.markers if m.ns == "goal" and m.id == 1)
            assert abs(r2_goal.pose.position.x - 8.0) < 1e-9
            status = json.loads(client.messages["/fleet/status"][-1])
            assert [r["name"] for r in status["robots"]] == list(NAMES)
            call = client.call("/fleet/cancel/robot2", b"{}")
            assert client.wait(lambda: call in client.responses, 15), log_tail(log)
            encoding, payload = client.responses[call]
            answer = json.loads(payload)
            assert encoding == "json" and answer["success"], answer
            assert answer["message"] == "robot2: canceling goal 1 and the remaining goals"
            canceled_at = time.monotonic()
            assert client.wait(
                lambda: json.loads(client.messages["/fleet/status"][-1])["robots"][1]["state"]
                in ("canceling", "canceled"),
                15,
            )
        assert proc.wait(120) == 1, log_tail(log)  # a canceled robot: not a success
        print(f"cancel -> run end {time.monotonic() - canceled_at:.1f} s wall")
    finally:
        processes.stop(proc)  # a failed check: SIGINT, the run stops its children
    report = load_report(out / "report.json")
    outcomes = {
        r.name: [g.outcome.value for g in report.robot_goals(r.name)] for r in report.robots
    }
    assert outcomes == {
        "robot1": ["succeeded", "succeeded"],
        "robot2": ["operator_canceled", "operator_canceled"],
        "robot3": ["succeeded"],
    }, log_tail(log)
    assert report.state == "canceled"
