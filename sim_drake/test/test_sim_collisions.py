"""The ``drake_sim`` node reports robot contact over real rclpy / Fast DDS (issue 10).

Two robots 1 m apart are driven head-on; the sim runs at 5x real time on the test's own domain.
"""

import math
from pathlib import Path

import pytest
from rclpy.context import Context
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from devkit.testing.sim_drake_probe import ready_probe, running_sim
from sim_drake_msgs.msg import Collision, Separation

ROBOTS = """robots:
  - {name: east, namespace: /east, start: {x: 0.0, y: 0.0, yaw: 0.0}}
  - {name: west, namespace: /west, start: {x: 1.0, y: 0.0, yaw: 3.141592653589793}}
"""


def test_head_on_robots_publish_one_collision_and_a_negative_separation(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Driven into each other: one Collision (names, place, sim time), then both stand still."""
    robots = tmp_path / "robots.yaml"
    robots.write_text(ROBOTS)
    params = {
        "real_time_factor": 5.0,
        "cmd_vel_timeout": 2.0,
        "report_period": 0.2,
        "robots_file": str(robots),
    }
    collisions: list[Collision] = []
    separations: list[Separation] = []
    latched = QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    with (
        running_sim(ros_env, tmp_path / "sim.log", params),
        ready_probe(ros_context, ["/east", "/west"]) as probe,
    ):
        probe.create_subscription(Collision, "/drake_sim/collisions", collisions.append, 100)
        probe.create_subscription(Separation, "/drake_sim/separation", separations.append, latched)
        probe.spin_until(lambda: bool(separations), 20.0)
        t0, _ = probe.drive({"/east": (0.5, 0.0), "/west": (0.5, 0.0)}, 2.5)
        t1, _ = probe.drive({"/east": (0.5, 0.0), "/west": (0.5, 0.0)}, 0.5)
        east, west = probe.truth["/east"][-1], probe.truth["/west"][-1]
        probe.spin_until(
            lambda: separations[-1].stamp.sec + 1e-9 * separations[-1].stamp.nanosec > t1, 20.0
        )
    assert len(collisions) == 1
    hit = collisions[0]
    assert (hit.robot_a, hit.robot_b) == ("east", "west")
    assert (hit.position.x, hit.position.y) == pytest.approx((0.5, 0.0), abs=0.01)
    assert 0.0 < hit.penetration <= 0.004  # at most one physics step of both robots
    stamp = hit.stamp.sec + 1e-9 * hit.stamp.nanosec
    assert t0 < stamp < t1  # sim time, while they were driven at each other
    # Still pushed at each other for the last 0.5 s: they stand nose to nose, wheels stopped.
    assert west.x - east.x == pytest.approx(0.197, abs=0.005)
    assert abs(east.v) < 0.05 and abs(west.v) < 0.05
    last = separations[-1]
    assert last.collisions == 1
    assert last.overall_min_clearance == pytest.approx(-hit.penetration, abs=1e-9)
    assert (last.overall_robot_a, last.overall_robot_b) == ("east", "west")
    assert math.isfinite(last.min_clearance) and last.min_clearance <= 0.0
    assert "1 collision(s)" in (tmp_path / "sim.log").read_text()
