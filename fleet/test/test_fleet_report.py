"""Report tests: planning, atomic writes, resume semantics, the plot, the terminal tables."""

import os
from pathlib import Path

import pytest
from rich.console import Console

from fleet.core.allocation import allocate
from fleet.core.mission import FailurePolicy, load_mission
from fleet.core.report import (
    Outcome,
    load_report,
    pending_count,
    plan_mission,
    prepare_resume,
    resent_on_resume,
    write_report,
)
from fleet.core.states import MissionState
from fleet.outputs.plot import plot_report
from fleet.outputs.view import allocation_table, summary_table

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_plan_resolves_defaults_and_allocates_pool() -> None:
    """Goal records carry resolved policy/timeout/tolerances; a pool is allocated exactly."""
    report, alloc = plan_mission(load_mission(MISSIONS / "swap.yaml"), MISSIONS / "swap.yaml")
    assert alloc is None and report.allocation is None
    first = report.robot_goals("robot1")[0]
    assert (first.goal_tolerance, first.yaw_tolerance, first.timeout) == (0.2, 0.3, 90.0)
    assert first.on_failure == FailurePolicy.CONTINUE
    assert report.robot_goals("robot1")[1].goal_tolerance is None
    pool = MISSIONS / "task_pool.yaml"
    report, alloc = plan_mission(load_mission(pool), pool)
    mission = load_mission(pool)
    expected = allocate(
        [(r.start.x, r.start.y) for r in mission.robots], [(t.x, t.y) for t in mission.tasks]
    )
    assert alloc == expected and report.allocation["optimal"] is True
    assert sorted(g.task for g in report.goals) == sorted(t.name for t in mission.tasks)
    text = Console(width=120, record=True)
    text.print(allocation_table(report, alloc))
    assert "total travel" in text.export_text()


def test_write_is_atomic_and_round_trips(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The report goes through a temp file and os.replace; a failed write keeps the old file."""
    report, _ = plan_mission(load_mission(MISSIONS / "gp2.yaml"), MISSIONS / "gp2.yaml")
    path = tmp_path / "r" / "report.json"
    calls: list[tuple[str, str]] = []
    real_replace = os.replace

    def spy(src: str, dst: str) -> None:
        """Record and perform os.replace.

        Args:
            src: Source.
            dst: Destination.
        """
        calls.append((str(src), str(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    write_report(report, path)
    assert calls and calls[0][1] == str(path) and Path(calls[0][0]).parent == path.parent
    assert load_report(path) == report
    assert report.totals["mission"]["goals"] == 3 and report.totals["rosbot"]["succeeded"] == 0
    before = path.read_bytes()

    def boom(src: str, dst: str) -> None:
        """Fail like a crash between write and rename.

        Args:
            src: Source.
            dst: Destination.

        Raises:
            OSError: Always.
        """
        raise OSError("simulated crash")

    monkeypatch.setattr(os, "replace", boom)
    report.goals[0].outcome = Outcome.SUCCEEDED
    with pytest.raises(OSError):
        write_report(report, path)
    assert path.read_bytes() == before
    assert [p.name for p in path.parent.iterdir()] == ["report.json"]  # no temp file left


def test_resume_keeps_finished_goals_and_resends_the_interrupted_one(tmp_path: Path) -> None:
    """Terminal goals stay, the active one becomes pending again, nothing is dropped."""
    mission_file = tmp_path / "m.yaml"
    mission_file.write_bytes((MISSIONS / "gp2.yaml").read_bytes())
    report, _ = plan_mission(load_mission(mission_file), mission_file)
    g1, g2, g3 = report.goals
    g1.outcome, g1.attempts = Outcome.SUCCEEDED, 1
    g2.outcome, g2.attempts = Outcome.ACTIVE, 1
    write_report(report, tmp_path / "report.json")
    resumed = prepare_resume(load_report(tmp_path / "report.json"), mission_file)
    assert [g.outcome for g in resumed.goals] == [
        Outcome.SUCCEEDED,
        Outcome.PENDING,
        Outcome.PENDING,
    ]
    assert resumed.goals[1].attempts == 1 and resumed.state == "running"
    mission_file.write_text(mission_file.read_text() + "\n# edited\n")
    with pytest.raises(ValueError, match="changed"):
        prepare_resume(load_report(tmp_path / "report.json"), mission_file)


def test_plot_and_summary(tmp_path: Path) -> None:
    """The plot is a PNG; the summary lists every goal and per-robot totals."""
    mission_file = MISSIONS / "triangle_3robots.yaml"
    report, _ = plan_mission(load_mission(mission_file), mission_file)
    for i, goal in enumerate(report.goals):
        goal.outcome = Outcome.SUCCEEDED if i % 2 else Outcome.FAILED
        goal.total_distance = 1.0
    report.robots[0].path = [(0.0, 1.0, 0.0), (1.0, 3.0, 0.5)]
    png = plot_report(report, tmp_path / "p.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    console = Console(width=200, record=True)
    console.print(summary_table(report))
    text = console.export_text()
    assert text.count("succeeded") >= 4 and "total" in text and "3.00" in text


def test_resume_resends_goals_the_end_of_the_run_stopped(tmp_path: Path) -> None:
    """Interrupted (Ctrl-C, SIGTERM) and mission-timeout goals are sent again; others are final."""
    assert [o.value for o in Outcome if resent_on_resume(o)] == [
        "pending", "active", "mission_timeout", "interrupted",
    ]  # fmt: skip
    mission_file = tmp_path / "m.yaml"
    mission_file.write_bytes((MISSIONS / "triangle_3robots.yaml").read_bytes())
    report, _ = plan_mission(load_mission(mission_file), mission_file)
    ends = [Outcome.SUCCEEDED, Outcome.OPERATOR_CANCELED, Outcome.INTERRUPTED,
            Outcome.MISSION_TIMEOUT, Outcome.TIMEOUT, Outcome.INTERRUPTED]  # fmt: skip
    for goal, outcome in zip(report.goals, ends, strict=False):
        goal.outcome, goal.attempts, goal.goal_id = outcome, 1, "ab" * 16
    report.state = MissionState.INTERRUPTED
    write_report(report, tmp_path / "report.json")
    resumed = prepare_resume(load_report(tmp_path / "report.json"), mission_file)
    assert [g.outcome.value for g in resumed.goals[: len(ends)]] == [
        "succeeded", "operator_canceled", "pending", "pending", "timeout", "pending",
    ]  # fmt: skip
    assert resumed.goals[2].goal_id is None  # canceled: nothing to adopt on the server
    assert "interrupted in the previous run" in resumed.goals[2].message
    assert pending_count(resumed) == 3 + (len(resumed.goals) - len(ends))


def test_plot_of_a_huge_mission_does_not_grow_per_goal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """10 000 goals: a constant number of artists per robot, no per-goal labels; a valid PNG.

    ``monkeypatch`` captures the figure before the plot closes it.
    """
    import time

    import matplotlib.pyplot as plt

    mission_file = MISSIONS / "triangle_3robots.yaml"
    report, _ = plan_mission(load_mission(mission_file), mission_file)
    template = report.goals[0]
    report.goals = [
        template.model_copy(
            update={"robot": report.robots[k % 3].name, "index": k // 3, "x": k * 0.01}
        )
        for k in range(10_000)
    ]
    figures = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig: (figures.append(fig), real_close(fig)))
    began = time.monotonic()
    png = plot_report(report, tmp_path / "big.png")
    print(f"plot of 10 000 goals: {time.monotonic() - began:.2f} s")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = figures[0].axes[0]
    assert len(ax.texts) == 0 and len(ax.get_children()) < 20 * len(report.robots)
    console = Console(width=200, record=True)
    console.print(summary_table(report))
    assert console.export_text().count("\n") < 50  # per-robot totals only


def test_a_report_without_tries_still_loads(tmp_path: Path) -> None:
    """Reports written before the reassign fields (``tries``, ``ended_on``) load with defaults."""
    import json

    report, _ = plan_mission(load_mission(MISSIONS / "swap.yaml"), MISSIONS / "swap.yaml")
    doc = json.loads(report.model_dump_json())
    for goal in doc["goals"]:
        del goal["tries"], goal["ended_on"]
    old = tmp_path / "old.json"
    old.write_text(json.dumps(doc), encoding="utf-8")
    loaded = load_report(old)
    assert all(g.tries == [] and g.ended_on is None for g in loaded.goals)
    assert [g.x for g in loaded.goals] == [g.x for g in report.goals]
