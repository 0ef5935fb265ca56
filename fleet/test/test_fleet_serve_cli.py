"""`fleet serve` / `fleet submit` input checks that need no simulation and no ROS graph.

Everything here is refused before rclpy starts: exit 2 with one line naming the problem.
"""

from pathlib import Path

import pytest
import yaml

from fleet import cli
from fleet.core.mission import MissionError, load_mission
from fleet.ros.serve import mission_tasks

ROBOTS = [
    {"name": "r1", "namespace": "/r1", "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}},
    {"name": "r2", "namespace": "/r2", "start": {"x": 1.0, "y": 0.0, "yaw": 0.0}},
]


def _write(path: Path, **doc: object) -> Path:
    """Write a mission document."""
    path.write_text(yaml.safe_dump({"name": "m", "robots": ROBOTS, **doc}), encoding="utf-8")
    return path


def test_robots_only_is_valid_for_serve_and_still_refused_by_run(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """Serve accepts a fleet without work; run and load_mission keep refusing it."""
    path = _write(tmp_path / "robots.yaml")
    assert load_mission(path, work_required=False).goals is None
    assert mission_tasks(load_mission(path, work_required=False)) == []
    with pytest.raises(MissionError, match="no work"):
        load_mission(path)
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o")]) == cli.EXIT_INVALID
    assert "(root): no work" in capsys.readouterr().err


def test_mission_work_becomes_pinned_goals_and_any_robot_tasks(tmp_path: Path) -> None:
    """Goal lists stay on their robots in order; a pool goes to any robot, with its settings."""
    goals = {"r2": [{"x": 1.0, "y": 1.0, "goal_tolerance": 0.2}, {"x": 2.0, "y": 1.0}]}
    tasks = mission_tasks(load_mission(_write(tmp_path / "g.yaml", goals=goals)))
    assert [(t.id, t.robot, t.x, t.goal_tolerance) for t in tasks] == [
        ("r2/1", "r2", 1.0, 0.2),
        ("r2/2", "r2", 2.0, None),
    ]
    pool = [{"name": "dock", "x": 3.0, "y": 0.5, "timeout": 40, "on_failure": "reassign"}]
    (task,) = mission_tasks(load_mission(_write(tmp_path / "p.yaml", tasks=pool)))
    assert (task.id, task.robot, task.timeout, task.on_failure.value) == (
        "dock", None, 40.0, "reassign",
    )  # fmt: skip


def test_a_pool_task_with_stops_priority_and_times(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """Serve runs a pool task's stops, robot, priority and times; run refuses them, naming them."""
    pool = [{"name": "tour", "x": 1.0, "y": 0.0, "goal_tolerance": 0.3, "robot": "r2",
             "stops": [{"x": 2.0, "y": 1.0, "final_heading": 1.0}, {"x": 0.0, "y": 1.0}],
             "priority": 2, "earliest_start": 5.0, "deadline": 80.0}]  # fmt: skip
    path = _write(tmp_path / "p.yaml", tasks=pool)
    (task,) = mission_tasks(load_mission(path))
    assert [(s.x, s.y, s.goal_tolerance) for s in task.stops] == [
        (1.0, 0.0, 0.3), (2.0, 1.0, 0.3), (0.0, 1.0, 0.3),
    ]  # fmt: skip
    assert (task.robot, task.priority, task.earliest_start, task.deadline) == ("r2", 2, 5.0, 80.0)
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o")]) == cli.EXIT_INVALID
    err = capsys.readouterr().err
    assert "tasks[0]: stops, robot, priority, earliest_start, deadline of task 'tour'" in err


def test_serve_refuses_a_used_log_and_a_bad_resume(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """A log of an earlier session is never mixed into; a corrupt or foreign log is named."""
    mission = _write(tmp_path / "m.yaml")
    out = tmp_path / "out"
    out.mkdir()
    (out / "tasks.jsonl").write_text('{"event":"accepted","task":"t","x":0,"y":0}\n')
    assert cli.main(["serve", str(mission), "--out", str(out)]) == cli.EXIT_INVALID
    assert "exists: continue it with --resume" in capsys.readouterr().err
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"event":"accepted","task":"t","x":0,"y":0}\ngarbage\n{"event":"x"}\n')
    assert cli.main(["serve", str(mission), "--resume", str(bad)]) == cli.EXIT_INVALID
    assert "line 2: not a JSON object" in capsys.readouterr().err
    foreign = tmp_path / "foreign.jsonl"
    foreign.write_text('{"event":"accepted","task":"t","robot":"r9","x":0,"y":0}\n')
    assert cli.main(["serve", str(mission), "--resume", str(foreign)]) == cli.EXIT_INVALID
    assert "tasks of robots not in" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["submit", "nan", "0", "0"], "stops[0].x: Input should be a finite number"),
        (["submit", "1", "0", "inf"], "stops[0].final_heading: Input should be a finite number"),
        (["submit", "2000", "0", "0"], "stops[0].x: Input should be less than or equal to 1000"),
        (["submit", "1", "0", "0", "--stop", "2", "nan", "0"], "stops[1].y: Input should be a"),
        (["submit"], "stops: List should have at least 1 item"),
        (["submit", "--stop", "1", "0", "0", "--after", "9", "--deadline", "5"],
         "deadline: 5 s is before earliest_start 9 s"),
        (["submit", "--stop", "1", "0", "0", "--priority", str(2**31)], "priority: Input should"),
        (["submit", "--stop", "1", "0", "0", "--deadline", "inf"], "deadline: Input should be a"),
        (["submit", "1", "0"], "give X Y HEADING together"),
    ],
)
def test_submit_refuses_a_non_finite_goal(
    args: list[str], message: str, capsys: pytest.CaptureFixture
) -> None:
    """A goal the servers would reject never leaves the machine (the same validation)."""
    assert cli.main(args) == cli.EXIT_INVALID
    assert message in capsys.readouterr().err


def test_submit_request_and_its_action() -> None:
    """X Y HEADING alone is a NavigateToGoal goal; stops or settings make a DispatchTask."""
    from fleet.commands.submit import submit_request

    parser = cli._parser()
    args = parser.parse_args(["submit", "1", "2", "0.5"])
    request, dispatch = submit_request(args)
    assert not dispatch and request["stops"] == [{"x": 1.0, "y": 2.0, "final_heading": 0.5}]
    args = parser.parse_args(["submit", "1", "2", "0", "--stop", "3", "4", "1", "--stop", "5",
                              "6", "0", "--robot", "r1", "--priority", "7", "--after", "2",
                              "--deadline", "50"])  # fmt: skip
    request, dispatch = submit_request(args)
    assert dispatch and [(s["x"], s["y"]) for s in request["stops"]] == [(1, 2), (3, 4), (5, 6)]
    assert (request["robot"], request["priority"], request["earliest_start"],
            request["deadline"]) == ("r1", 7, 2.0, 50.0)  # fmt: skip


def test_submit_and_serve_usage_errors() -> None:
    """Bad robot names and factors are argparse errors (exit 2)."""
    for args in (["submit", "1", "2", "0", "--robot", "../x"], ["serve", "m.yaml", "--rtf", "0"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(args)
        assert exc.value.code == 2
