"""Collisions and closest approach in the report, the end rule, validate's warnings (no ROS)."""

import json
import math
from pathlib import Path

import pytest

from fleet import cli
from fleet.core.contacts import (
    MAX_PROXIMITY_WARNINGS,
    CollisionRecord,
    final_state,
    lower_separation,
    proximity_warnings,
    summary,
)
from fleet.core.mission import load_mission
from fleet.core.report import Outcome, load_report, plan_mission, write_report
from fleet.core.states import MissionState

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def _mission(tmp_path: Path, text: str) -> Path:
    """Write a mission file and return its path."""
    path = tmp_path / "m.yaml"
    path.write_text(text)
    return path


def test_a_collision_turns_succeeded_and_failed_into_collided_but_not_run_stops() -> None:
    """Collided replaces succeeded/failed; canceled, timeout, interrupted, running stay."""
    assert final_state(MissionState.SUCCEEDED, 1) == MissionState.COLLIDED
    assert final_state(MissionState.FAILED, 2) == MissionState.COLLIDED
    for state in (
        MissionState.CANCELED,
        MissionState.TIMEOUT,
        MissionState.INTERRUPTED,
        MissionState.RUNNING,
    ):
        assert final_state(state, 1) == state
    assert final_state(MissionState.SUCCEEDED, 0) == MissionState.SUCCEEDED


def test_lower_separation_keeps_the_smallest_named_finite_clearance() -> None:
    """A smaller value replaces the record; larger, infinite or pair-less values do not."""
    first = lower_separation(None, 0.5, "a", "b", 1.0)
    assert first is not None and (first.min_clearance, first.robot_a, first.robot_b) == (
        0.5,
        "a",
        "b",
    )
    assert lower_separation(first, 0.7, "a", "c", 2.0) is first
    assert lower_separation(first, math.inf, "", "", 2.0) is first
    assert lower_separation(None, math.inf, "", "", 2.0) is None
    closer = lower_separation(first, -0.001, "b", "c", 3.0)
    assert closer is not None and (closer.min_clearance, closer.sim_time) == (-0.001, 3.0)


def test_report_with_a_collision_is_not_succeeded_and_round_trips(tmp_path: Path) -> None:
    """Every goal succeeded plus one collision: succeeded() is False; the file keeps both fields."""
    report, _ = plan_mission(load_mission(MISSIONS / "swap.yaml"), MISSIONS / "swap.yaml")
    for goal in report.goals:
        goal.outcome = Outcome.SUCCEEDED
    assert report.succeeded()
    report.collisions.append(
        CollisionRecord(robot_a="robot1", robot_b="robot2", x=0.0, y=0.1, sim_time=3.2,
                        penetration=0.002)  # fmt: skip
    )
    report.separation = lower_separation(None, -0.002, "robot1", "robot2", 3.2)
    assert not report.succeeded()
    write_report(report, tmp_path / "r.json")
    loaded = load_report(tmp_path / "r.json")
    assert loaded.collisions == report.collisions and loaded.separation == report.separation


def test_report_written_before_the_contact_fields_still_loads(tmp_path: Path) -> None:
    """A report without ``collisions`` / ``separation`` loads with none recorded."""
    report, _ = plan_mission(load_mission(MISSIONS / "swap.yaml"), MISSIONS / "swap.yaml")
    data = json.loads(report.model_dump_json())
    del data["collisions"], data["separation"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    old = load_report(tmp_path / "old.json")
    assert old.collisions == [] and old.separation is None


def test_summary_names_the_closest_pair_and_each_collision() -> None:
    """The caption lines: closest approach with its pair, the count, one line per collision."""
    hit = CollisionRecord(robot_a="r1", robot_b="r2", x=0.5, y=-0.25, sim_time=12.345,
                          penetration=0.0012)  # fmt: skip
    text = summary([hit], lower_separation(None, -0.0012, "r1", "r2", 12.3))
    assert text.splitlines() == [
        "Closest approach: -0.001 m between r1 and r2 (gap between body boxes)",
        "Collisions: 1",
        "  r1 / r2 at (0.50, -0.25), sim time 12.35 s, penetration 1.2 mm",
    ]
    assert summary([], None).splitlines() == [
        "Closest approach: not reported by the sim",
        "Collisions: 0",
    ]


ROBOTS = """robots:
  - {name: a, namespace: /a, start: {x: 0.0, y: 0.0, yaw: 0.0}}
  - {name: b, namespace: /b, start: {x: 3.0, y: 0.0, yaw: 0.0}}
"""


def test_proximity_warnings_name_the_goal_and_the_other_robot(tmp_path: Path) -> None:
    """Goals near the other robot's start or goal are named; own start and far goals are not."""
    path = _mission(
        tmp_path,
        ROBOTS
        + "goals:\n"
        "  a: [{x: 3.1, y: 0.0}, {x: 1.0, y: 1.0}, {x: 0.05, y: 0.0}]\n"
        "  b: [{x: 1.0, y: 1.2}, {x: 5.0, y: 5.0}]\n",
    )
    warnings = proximity_warnings(load_mission(path))
    tail = " (robots closer than 0.248 m can touch)"
    assert warnings == [
        ("goals.a[0]", "0.100 m from the start of robot 'b'" + tail),
        ("goals.a[1]", "0.200 m from goal 1 of robot 'b'" + tail),
        ("goals.b[0]", "0.200 m from goal 2 of robot 'a'" + tail),
    ]


def test_proximity_warnings_for_pool_tasks_and_their_limit(tmp_path: Path) -> None:
    """A task near a robot's start or another task warns; many close goals are capped."""
    path = _mission(
        tmp_path,
        ROBOTS + "tasks:\n  - {name: t1, x: 0.1, y: 0.0}\n  - {name: t2, x: 1.0, y: 1.0}\n"
        "  - {name: t3, x: 1.0, y: 1.1}\n",
    )
    where = [w for w, _ in proximity_warnings(load_mission(path))]
    assert where == ["tasks[0]", "tasks[1]", "tasks[2]"]
    goals = ", ".join("{x: 3.0, y: 0.0}" for _ in range(30))
    path = _mission(tmp_path, ROBOTS + f"goals:\n  a: [{goals}]\n")
    warnings = proximity_warnings(load_mission(path))
    assert len(warnings) == MAX_PROXIMITY_WARNINGS + 1
    assert warnings[-1] == ("goals", "... and 10 more")


def test_validate_prints_warnings_and_keeps_exit_0(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``fleet validate`` of the head-on swap: exit 0, OK, one warning line per goal on stderr."""
    assert cli.main(["validate", str(MISSIONS / "head_on_swap.yaml")]) == 0
    out, err = capsys.readouterr()
    assert "OK (2 robot(s), 2 goal(s))" in out
    assert err.splitlines() == [
        f"{MISSIONS / 'head_on_swap.yaml'}: goals.robot1[0]: warning: 0.000 m from the start of "
        "robot 'robot2' (robots closer than 0.248 m can touch)",
        f"{MISSIONS / 'head_on_swap.yaml'}: goals.robot2[0]: warning: 0.000 m from the start of "
        "robot 'robot1' (robots closer than 0.248 m can touch)",
    ]
