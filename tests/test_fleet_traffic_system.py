"""Traffic management end to end: `fleet run` on the Drake sim with the real GP2 servers.

Traffic ``on`` (space and time): at a crossing the second robot drives to a hold point short of
the crossing (an inserted goal, in the report and the bag), waits there until the first has
passed, then drives its own goal; the bodies never touch. Zone blocking (``traffic: zones``):
a crossing at a point and a head-on swap: every goal is reached, the
report records no collision and a positive smallest clearance (both from the sim's contact
monitor), and the robots' ground-truth footprints (the ROSbot box's half-diagonal circle, no
margin) never overlap, measured from ``/<robot>/ground_truth/odom`` at equal sim stamps. The run's
bag (``run.mcap``) holds the scene (``/fleet/markers``) with the reservations: the waiting robot's
wanted space and "blocked by" label at the crossing, the side-step goal in the swap.
"""

import math
from pathlib import Path

import yaml
from rclpy.context import Context
from visualization_msgs.msg import Marker

from devkit.testing.fleet_system_probe import Watch, fleet, log_tail, write_mission
from fleet.core.report import Report, load_report
from fleet.core.traffic import body_radius
from fleet.outputs import bag

#: Centre distance below which two ROSbot bodies (circles of the half diagonal) overlap.
CONTACT = 2 * body_radius(0.0)
GOAL_TOL = 0.10  # the GP2 server default
TRUTH_SLACK_M = 0.02  # the last control period, sample timing, the estimate's few-mm error


def _min_gap(watch: Watch, a: str, b: str) -> float:
    """Smallest ground-truth centre distance of two robots at equal sim stamps.

    Args:
        watch: The recording node.
        a: Namespace of one robot.
        b: Namespace of the other.

    Returns:
        Metres.
    """
    samples = watch.truth[a]
    assert len(samples) > 100 and len(watch.truth[b]) > 100
    gap = math.inf
    for s in samples:
        o = watch.truth_at(b, s.t)
        gap = min(gap, math.hypot(s.x - o.x, s.y - o.y))
    return gap


def _run(
    tmp_path: Path,
    ros_env: dict,
    ros_context: Context,
    starts: dict,
    goals: dict,
    traffic: str = "zones",
) -> tuple:
    """Run the mission with `fleet run` at 4x, recording ground truth.

    Args:
        tmp_path: Per-test folder.
        ros_env: Subprocess environment on the test's domain.
        ros_context: rclpy context on the same domain.
        starts: Start ``(x, y, yaw)`` by robot name (namespace ``/<name>``).
        goals: Goals by robot name.
        traffic: The mission's traffic mode.

    Returns:
        The report, the watch (closed) and the log path.
    """
    robots = [
        {"name": n, "namespace": f"/{n}", "start": {"x": p[0], "y": p[1], "yaw": p[2]}}
        for n, p in starts.items()
    ]
    mission = write_mission(tmp_path / "m.yaml", robots, goals, timeout=90.0)
    doc = yaml.safe_load(mission.read_text(encoding="utf-8"))
    mission.write_text(yaml.safe_dump({**doc, "traffic": traffic}, sort_keys=False))
    watch = Watch(ros_context, [r["namespace"] for r in robots])
    log = tmp_path / "fleet.log"
    args = ["run", str(mission), "--out", str(tmp_path / "out"), "--rtf", "4", "--timeout",
            "150", "--no-view", "--server-timeout", "40"]  # fmt: skip
    try:
        proc = fleet(args, ros_env, log)
        assert proc.wait(200) == 0, log_tail(log)
    finally:
        watch.close()
    return load_report(tmp_path / "out" / "report.json"), watch, log


def _scenes(tmp_path: Path) -> list[list[Marker]]:
    """The recorded ``/fleet/markers`` arrays of the run, each with one held space per robot.

    Args:
        tmp_path: Per-test folder (the run's output is ``out/``).

    Returns:
        The markers of each array (DELETEALL first).
    """
    arrays = [
        m.msg.markers for m in bag.messages(tmp_path / "out" / "run.mcap", ["/fleet/markers"])
    ]
    assert arrays, "no /fleet/markers in the bag"
    for markers in arrays:
        held = sorted(m.id for m in markers if m.ns == "reservation")
        assert held == [0, 1000], held  # robot index * MAX_RESERVATIONS: one list per robot
        assert all(m.type == Marker.SPHERE_LIST for m in markers if m.ns == "reservation")
    return arrays


def _reached(report: Report, watch: Watch, traffic: str = "zones") -> None:
    """Every goal succeeded, rests within tolerance (ground truth); the sim saw no contact.

    The report's ``collisions`` and ``separation`` come from the sim's contact monitor (body
    boxes, every physics step): no collision, and a positive smallest clearance between the boxes.
    """
    assert report.state == "succeeded" and report.traffic == traffic
    assert report.collisions == [], report.collisions
    assert report.separation is not None, "the sim reported no separation"
    assert report.separation.min_clearance > 0.0, report.separation
    assert {report.separation.robot_a, report.separation.robot_b} == {"robot1", "robot2"}
    assert len(report.goals) == 2
    for g in report.goals:
        assert g.success, g
        last = watch.truth[f"/{g.robot}"][-1]
        assert math.hypot(last.x - g.x, last.y - g.y) <= GOAL_TOL + TRUTH_SLACK_M, (g, last)


def test_crossing_spacetime_second_holds_mid_path_and_bodies_never_touch(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Traffic on, paths crossing at the origin 2 m out: the second holds short of it, mid-path.

    Its holds are inserted goals that end short of the crossing (``inserted`` in the report,
    drawn in the bag's scene); its own goal starts once the first robot has passed; both
    reach, the sim sees no contact and the ground-truth bodies never overlap.
    """
    robots = {"robot1": (0.0, -2.0, math.pi / 2), "robot2": (-2.0, 0.0, 0.0)}
    goals = {"robot1": [{"x": 0.0, "y": 2.0, "final_heading": math.pi / 2}],
             "robot2": [{"x": 2.0, "y": 0.0, "final_heading": 0.0}]}  # fmt: skip
    report, watch, log = _run(tmp_path, ros_env, ros_context, robots, goals, traffic="spacetime")
    _reached(report, watch, traffic="spacetime")
    gap = _min_gap(watch, "/robot1", "/robot2")
    print(
        f"crossing (on): min ground-truth centre distance {gap:.3f} m (contact below "
        f"{CONTACT:.3f}), sim min clearance {report.separation.min_clearance:.3f} m, "
        f"inserted {[(s.task, s.reason) for s in report.inserted]}"
    )
    assert gap > CONTACT
    # Holds (inserted goals), all short of the crossing on the second robot's own path, 1 to
    # 1.8 m out: one, then (the follow rule) one closer behind the first robot as it crosses.
    assert 1 <= len(report.inserted) <= 2, report.inserted
    hold = report.inserted[0]
    first = next(g for g in report.goals if g.robot != hold.robot)
    second = next(g for g in report.goals if g.robot == hold.robot)
    (sx, sy, _), (gx, gy) = robots[hold.robot], (second.x, second.y)
    ux, uy = (gx - sx) / math.hypot(gx - sx, gy - sy), (gy - sy) / math.hypot(gx - sx, gy - sy)
    for s in report.inserted:
        assert s.robot == hold.robot and s.outcome == "succeeded", s
        assert s.reason.startswith("traffic hold"), s
        assert f"waiting for {first.robot} at section" in s.reason
        along, off = (s.x - sx) * ux + (s.y - sy) * uy, (s.y - sy) * ux - (s.x - sx) * uy
        assert 1.0 < along < 1.8 and abs(off) < 0.1, (s.x, s.y)
    assert second.started_ros > first.started_ros + 2.0  # its own goal went out after the hold
    assert "inserted goal" in log.read_text()
    assert any(len(m.points) > 10 for ms in _scenes(tmp_path) for m in ms if m.ns == "reservation")


def test_crossing_one_waits_and_bodies_never_touch(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Paths crossing at the origin: the second waits, both reach, the bodies never overlap."""
    robots = {"robot1": (0.0, -1.5, math.pi / 2), "robot2": (-1.5, 0.0, 0.0)}
    goals = {"robot1": [{"x": 0.0, "y": 1.5, "final_heading": math.pi / 2}],
             "robot2": [{"x": 1.5, "y": 0.0, "final_heading": 0.0}]}  # fmt: skip
    report, watch, _ = _run(tmp_path, ros_env, ros_context, robots, goals)
    _reached(report, watch)
    gap = _min_gap(watch, "/robot1", "/robot2")
    print(
        f"crossing: min ground-truth centre distance {gap:.3f} m (contact below {CONTACT:.3f}),"
        f" sim min clearance {report.separation.min_clearance:.3f} m"
    )
    assert gap > CONTACT
    first, second = sorted(report.goals, key=lambda g: g.started_ros)
    assert second.started_ros > first.started_ros + 1.0  # the second one waited
    assert report.inserted == []
    waiting, other = second.robot, first.robot
    scenes = _scenes(tmp_path)
    blocked = [ms for ms in scenes if f"{waiting} (blocked by {other})" in {m.text for m in ms}]
    assert blocked, "the waiting robot's label never said whom it waited for"
    wanted = [m for m in blocked[0] if m.ns == "wanted"]
    assert len(wanted) == 1 and len(wanted[0].points) > 10  # its path through the crossing
    assert any(len(m.points) > 10 for ms in scenes for m in ms if m.ns == "reservation")


def test_head_on_swap_sidesteps_and_bodies_never_touch(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Head-on swap: one robot side-steps (an inserted goal), both reach, no overlap."""
    robots = {"robot1": (0.0, 0.0, 0.0), "robot2": (2.5, 0.0, math.pi)}
    goals = {"robot1": [{"x": 2.5, "y": 0.0, "final_heading": 0.0}],
             "robot2": [{"x": 0.0, "y": 0.0, "final_heading": math.pi}]}  # fmt: skip
    report, watch, log = _run(tmp_path, ros_env, ros_context, robots, goals)
    _reached(report, watch)
    gap = _min_gap(watch, "/robot1", "/robot2")
    print(
        f"swap: min ground-truth centre distance {gap:.3f} m (contact below {CONTACT:.3f}),"
        f" sim min clearance {report.separation.min_clearance:.3f} m"
    )
    assert gap > CONTACT
    assert len(report.inserted) == 1, report.inserted
    step = report.inserted[0]
    assert step.outcome == "succeeded" and step.reason.startswith("traffic side-step")
    assert "inserted goal" in log.read_text()
    marks = [m for ms in _scenes(tmp_path) for m in ms if m.ns == "sidestep"]
    assert any(m.text == f"side-step of {step.robot}" for m in marks), "side-step not drawn"
    disc = next(m for m in marks if m.type == Marker.CYLINDER)
    assert math.hypot(disc.pose.position.x - step.x, disc.pose.position.y - step.y) < 1e-9


def test_goal_behind_reserves_both_arcs_and_sidesteps_the_parked_robot(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """robot1 heads back from (1.5, 1) to (0, 1): its arc may swing down onto parked robot2.

    The GP2 controller drives and turns at once (radius 0.5 m arc) and which way it turns for a
    goal straight behind is noise; both arcs are reserved, so robot2 (parked at (0.9, 0), no more
    goals, on the downward arc) side-steps first. Bodies never overlap.
    """
    robots = {"robot1": (0.0, 1.0, 0.0), "robot2": (0.5, 0.0, 0.0)}
    goals = {"robot1": [{"x": 1.5, "y": 1.0}, {"x": 0.0, "y": 1.0}],
             "robot2": [{"x": 0.9, "y": 0.0}]}  # fmt: skip
    report, watch, _ = _run(tmp_path, ros_env, ros_context, robots, goals)
    assert report.state == "succeeded" and all(g.success for g in report.goals), report.goals
    last = watch.truth["/robot1"][-1]
    assert math.hypot(last.x - 0.0, last.y - 1.0) <= GOAL_TOL + TRUTH_SLACK_M, last
    gap = _min_gap(watch, "/robot1", "/robot2")
    print(f"back: min ground-truth centre distance {gap:.3f} m (contact below {CONTACT:.3f})")
    assert gap > CONTACT and report.collisions == []
    assert [s.robot for s in report.inserted] == ["robot2"], report.inserted
