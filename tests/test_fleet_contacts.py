"""`fleet run` records collisions the sim reports: a head-on swap without traffic management.

Real Drake sim, real GP2 servers, Fast DDS, on the test's own ROS domain.
"""

from pathlib import Path

import yaml

from devkit.testing.fleet_system_probe import fleet, log_tail
from fleet.core.report import load_report

MISSION = Path(__file__).resolve().parents[1] / "missions" / "head_on_swap.yaml"


def test_head_on_swap_collision_is_recorded_and_the_run_does_not_succeed(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Two robots driven through each other's start: >= 1 collision in the report, state collided.

    The mission is ``missions/head_on_swap.yaml`` with ``traffic: off`` and a short goal timeout
    (the robots bump and stand nose to nose until their goals time out); what is checked is the
    recording of the collision, not the dispatcher (with traffic management on, the mission's
    default, the swap is collision-free: ``tests/test_fleet_traffic_system.py``).
    """
    doc = yaml.safe_load(MISSION.read_text())
    assert doc.get("traffic", True) is True  # the file demonstrates traffic management
    doc["traffic"] = False  # the robots drive as if alone, so they meet
    doc["defaults"]["timeout"] = 10.0  # sim seconds; the meeting happens after about 2.5 s
    mission = tmp_path / "head_on_swap.yaml"
    mission.write_text(yaml.safe_dump(doc, sort_keys=False))
    out, log = tmp_path / "out", tmp_path / "fleet.log"
    args = ["run", str(mission), "--out", str(out), "--rtf", "5", "--timeout", "120",
            "--no-view", "--server-timeout", "40"]  # fmt: skip
    proc = fleet(args, ros_env, log)
    assert proc.wait(150) == 1, log_tail(log)
    report = load_report(out / "report.json")
    assert report.traffic is False and report.inserted == []
    assert report.state == "collided"
    assert len(report.collisions) >= 1
    first = report.collisions[0]
    assert (first.robot_a, first.robot_b) == ("robot1", "robot2")
    assert abs(first.x) < 0.15 and abs(first.y) < 0.05  # they meet in the middle
    assert 0.0 < first.sim_time and 0.0 <= first.penetration < 0.01
    assert [g.outcome.value for g in report.goals] == ["timeout", "timeout"]
    assert report.separation is not None and report.separation.min_clearance <= 0.0
    assert {report.separation.robot_a, report.separation.robot_b} == {"robot1", "robot2"}
    text = log.read_text()
    assert "Collisions: " in text and "Result: collided (exit 1)" in text
