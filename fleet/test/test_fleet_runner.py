"""Runner tests over real rclpy/Fast DDS against scripted action servers (no simulation).

Each test builds a mission, plans it, and runs :class:`fleet.ros.runner.MissionRunner` on one
SingleThreadedExecutor together with the scripted servers of ``fleet_fake_server``.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from action_msgs.srv import CancelGoal
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from devkit.testing.fleet_fake_server import FakeNavServer
from devkit.testing.spin import spin_until
from fleet.core.mission import load_mission
from fleet.core.report import Outcome, Report, load_report, plan_mission, write_report
from fleet.ros.runner import MissionRunner


def _mission(
    tmp_path: Path, goals: dict[str, list[dict]], policy: str = "continue", **defaults: object
) -> Path:
    """Write a mission with one robot per goals entry, namespaces /<name>.

    Args:
        tmp_path: Folder.
        goals: Goal lists by robot name.
        policy: Default failure policy.
        **defaults: More defaults (timeout...).

    Returns:
        The mission file.
    """
    robots = [
        {"name": n, "namespace": f"/{n}", "start": {"x": float(i), "y": 0.0}}
        for i, n in enumerate(goals)
    ]
    doc = {"name": "t", "defaults": {"on_failure": policy, **defaults}, "robots": robots}
    # The scripted servers teleport and the robots share goals: the runner's rules without
    # traffic management (tests/test_fleet_traffic_system.py runs it on the sim).
    doc["traffic"] = False
    doc["goals"] = goals
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def _goals(n: int, **extra: object) -> list[dict]:
    """N distinct goals.

    Args:
        n: Count.
        **extra: Extra keys for every goal.

    Returns:
        The goal list.
    """
    return [{"x": float(k + 1), "y": 1.0, **extra} for k in range(n)]


def _run(
    context: Context,
    path: Path,
    servers: dict[str, FakeNavServer],
    tmp_path: Path,
    timeout: float = 30.0,
    during: object = None,
    **kwargs: object,
) -> tuple[MissionRunner, Report]:
    """Plan and run a mission to its end.

    Args:
        context: rclpy context.
        path: Mission file.
        servers: The scripted servers (already created on ``context``).
        tmp_path: Folder for the report.
        timeout: Bound (s).
        during: Optional callable(executor, runner) run once the mission started.
        **kwargs: MissionRunner options.

    Returns:
        The runner and its report.
    """
    report, _ = plan_mission(load_mission(path), path)
    runner = MissionRunner(report, tmp_path / "report.json", context=context, **kwargs)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(runner)
    for server in servers.values():
        executor.add_node(server.node)
    runner.start()
    if during is not None:
        during(executor, runner)
    assert spin_until(executor, lambda: runner.done, timeout), runner.snapshot()
    runner.destroy_node()
    return runner, report


def _outcomes(report: Report, robot: str) -> list[str]:
    """Outcomes of one robot's goals.

    Args:
        report: Report.
        robot: Robot name.

    Returns:
        The outcome values in order.
    """
    return [g.outcome.value for g in report.robot_goals(robot)]


def test_sequential_per_robot_parallel_across_robots(ros_context: Context, tmp_path: Path) -> None:
    """Goal k+1 starts after result k per robot; robots overlap; tolerances and status work."""
    goals = {"r1": _goals(3), "r2": _goals(3)}
    goals["r1"][1]["goal_tolerance"] = 0.3
    path = _mission(tmp_path, goals)
    servers = {n: FakeNavServer(ros_context, f"/{n}", duration=0.6) for n in goals}
    statuses: list[DiagnosticArray] = []
    probe = servers["r1"].node.create_subscription(
        DiagnosticArray, "/fleet_runner/status", statuses.append, 10
    )
    assert probe
    _, report = _run(ros_context, path, servers, tmp_path)
    assert report.state == "succeeded"
    saved = load_report(tmp_path / "report.json")
    assert saved.succeeded() and saved.state == "succeeded"
    for name, server in servers.items():
        assert [(g.x, g.outcome) for g in server.goals] == [(1.0, "succeed"), (2.0, "succeed"),
                                                            (3.0, "succeed")]  # fmt: skip
        recs = saved.robot_goals(name)
        for a, b in zip(recs, recs[1:], strict=False):
            assert b.started_at >= a.finished_at  # strictly sequential
        for a, b in zip(server.goals, server.goals[1:], strict=False):
            assert b.start >= a.end
    r1, r2 = saved.robot_goals("r1"), saved.robot_goals("r2")
    assert r1[0].started_at < r2[0].finished_at and r2[0].started_at < r1[0].finished_at
    # The per-goal tolerance is applied for goal 2 only; goal 3 gets the server's own value back.
    assert [g.goal_tolerance for g in servers["r1"].goals] == pytest.approx([0.1, 0.3, 0.1])
    assert [g.goal_tolerance for g in servers["r2"].goals] == pytest.approx([0.1, 0.1, 0.1])
    assert statuses, "no status received"
    names = {s.name for s in statuses[-1].status}
    assert names == {"fleet/r1", "fleet/r2", "fleet/mission"}
    assert saved.robots[0].path  # feedback poses sampled for the plot


def test_operator_cancel_one_robot_then_cli_cancel_all(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Cancel robot r1 through its service (current + remaining goals), then all via the CLI."""
    goals = {"r1": _goals(3), "r2": _goals(2), "r3": _goals(2)}
    path = _mission(tmp_path, goals)
    servers = {n: FakeNavServer(ros_context, f"/{n}", duration=60.0) for n in goals}
    servers["r3"].duration = 1.0

    def during(executor: SingleThreadedExecutor, runner: MissionRunner) -> None:
        """Cancel r1 by service once all are active, later everything with `fleet cancel --all`.

        Args:
            executor: Executor.
            runner: Runner.
        """
        assert spin_until(executor, lambda: all(s.active for s in servers.values()), 15)
        client = servers["r2"].node.create_client(Trigger, "/fleet_runner/cancel/r1")
        assert spin_until(executor, client.service_is_ready, 10)
        future = client.call_async(Trigger.Request())
        assert spin_until(executor, future.done, 10)
        assert future.result().success
        assert spin_until(executor, lambda: runner.robots["r1"].current is None, 10)
        assert servers["r1"].goals[0].outcome == "cancel"
        assert servers["r2"].active is not None  # the others keep going
        assert spin_until(executor, lambda: len(servers["r3"].goals) == 2, 15)
        servers["r3"].duration = 60.0  # its second goal is still running when the CLI cancels
        cli = subprocess.Popen(
            [sys.executable, "-m", "fleet.cli", "cancel", "--all", "--timeout", "20"],
            env=ros_env,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert spin_until(executor, lambda: cli.poll() is not None, 40)
        assert cli.returncode == 0, cli.stdout.read()

    _, report = _run(ros_context, path, servers, tmp_path, timeout=30, during=during)
    assert _outcomes(report, "r1") == ["operator_canceled"] * 3
    assert _outcomes(report, "r2") == ["operator_canceled"] * 2
    assert _outcomes(report, "r3") == ["succeeded", "operator_canceled"]
    assert len(servers["r1"].goals) == 1  # nothing sent after the cancel
    assert report.state == "canceled"


@pytest.mark.parametrize(
    ("policy", "r1_expected", "r2_expected"),
    [
        ("continue", ["failed", "succeeded", "succeeded"], ["succeeded"] * 3),
        ("abort_robot", ["failed", "skipped", "skipped"], ["succeeded"] * 3),
        ("abort_mission", ["failed", "skipped", "skipped"], ["aborted", "skipped", "skipped"]),
    ],
)
def test_failure_policies(
    ros_context: Context,
    tmp_path: Path,
    policy: str,
    r1_expected: list[str],
    r2_expected: list[str],
) -> None:
    """r1's first goal is aborted by its server; the policy decides what happens next."""
    path = _mission(tmp_path, {"r1": _goals(3), "r2": _goals(3)}, policy)
    servers = {
        "r1": FakeNavServer(ros_context, "/r1", duration=0.3, script={0: "abort"}),
        "r2": FakeNavServer(ros_context, "/r2", duration=1.5),
    }
    _, report = _run(ros_context, path, servers, tmp_path)
    assert _outcomes(report, "r1") == r1_expected
    assert _outcomes(report, "r2") == r2_expected
    assert report.state == "failed"
    if policy == "abort_mission":
        assert servers["r2"].goals[0].outcome == "cancel"


def test_reassign_retries_a_failed_goal_on_another_robot(
    ros_context: Context, tmp_path: Path
) -> None:
    """r1 rejects its goal (policy reassign): r2 runs it after its own; the report keeps the try."""
    goals = {"r1": [{"x": 5.0, "y": 1.0, "on_failure": "reassign"}, {"x": 6.0, "y": 1.0}],
             "r2": _goals(1)}  # fmt: skip
    path = _mission(tmp_path, goals)
    servers = {
        "r1": FakeNavServer(ros_context, "/r1", duration=0.3, script={0: "reject"}),
        "r2": FakeNavServer(ros_context, "/r2", duration=0.3),
    }
    _, report = _run(ros_context, path, servers, tmp_path)
    assert _outcomes(report, "r1") == ["succeeded", "succeeded"]
    assert report.state == "succeeded"
    assert [g.x for g in servers["r1"].goals] == [6.0]  # the rejected one never ran on r1
    assert sorted(g.x for g in servers["r2"].goals) == [1.0, 5.0]
    saved = load_report(tmp_path / "report.json")
    moved = saved.robot_goals("r1")[0]
    assert [(t.robot, t.outcome) for t in moved.tries] == [("r1", Outcome.REJECTED)]
    assert (moved.ended_on, moved.attempts) == ("r2", 2)
    assert saved.robot_goals("r1")[1].tries == [] and saved.robot_goals("r1")[1].ended_on is None


def test_external_cancel_reject_timeout_lost_and_missing_server(
    ros_context: Context, tmp_path: Path
) -> None:
    """Every failure kind is detected and, with policy continue, the robot goes on."""
    goals = {
        "ext": _goals(2),  # goal 1 canceled by another client straight on the server
        "rej": _goals(2),  # goal 1 rejected
        "slow": [{"x": 1.0, "y": 0.0, "timeout": 0.8}, {"x": 2.0, "y": 0.0}],  # goal 1 times out
        "gone": _goals(1),  # server vanishes mid-goal
        "none": _goals(1),  # no server at all
    }
    path = _mission(tmp_path, goals)
    servers = {
        "ext": FakeNavServer(ros_context, "/ext", duration=30.0),
        "rej": FakeNavServer(ros_context, "/rej", duration=0.3, script={0: "reject"}),
        "slow": FakeNavServer(ros_context, "/slow", duration=30.0),
        "gone": FakeNavServer(ros_context, "/gone", duration=30.0),
    }

    def during(executor: SingleThreadedExecutor, runner: MissionRunner) -> None:
        """Cancel ext's goal from another client; destroy gone's server mid-goal.

        Args:
            executor: Executor.
            runner: Runner.
        """
        assert spin_until(executor, lambda: servers["ext"].active and servers["gone"].active, 10)
        servers["ext"].duration = 0.3  # its second goal finishes quickly
        servers["slow"].duration = 2.0  # still longer than the 0.8 s timeout of its first goal
        other = servers["rej"].node.create_client(
            CancelGoal, "/ext/navigate_to_goal/_action/cancel_goal"
        )
        assert spin_until(executor, other.service_is_ready, 5)
        other.call_async(CancelGoal.Request())  # zero goal id: cancel every goal on the server
        executor.remove_node(servers["gone"].node)
        servers["gone"].destroy()

    _, report = _run(
        ros_context, path, servers, tmp_path, timeout=40, during=during,
        server_timeout=2.0, lost_grace=1.0,
    )  # fmt: skip
    assert _outcomes(report, "ext") == ["canceled", "succeeded"]
    assert _outcomes(report, "rej") == ["rejected", "succeeded"]
    assert _outcomes(report, "slow") == ["timeout", "succeeded"]
    assert servers["slow"].goals[0].outcome == "cancel"
    assert _outcomes(report, "gone") == ["lost"]
    assert _outcomes(report, "none") == ["no_server"]
    assert "navigate_to_goal" in report.robot_goals("none")[0].message


def test_resume_after_killed_runner(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """SIGKILL the runner mid-goal 2; the resumed runner never repeats goal 1 and loses nothing."""
    path = _mission(tmp_path, {"r1": _goals(3)})
    server = FakeNavServer(ros_context, "/r1", duration=1.0)
    server_exec = SingleThreadedExecutor(context=ros_context)
    server_exec.add_node(server.node)
    report_path = tmp_path / "report.json"
    cmd = [sys.executable, "-m", "fleet.cli", "runner", str(path), "--report", str(report_path)]
    first = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert spin_until(server_exec, lambda: len(server.goals) == 2, 30)
        server.duration = 3.0  # keep goal 2 running while the runner dies
        time.sleep(0.3)
        os.kill(first.pid, signal.SIGKILL)
        first.wait(5)
        killed = load_report(report_path)
        assert _outcomes(killed, "r1") == ["succeeded", "active", "pending"]
        second = subprocess.Popen(
            [*cmd, "--resume", str(report_path)], env=ros_env, stdout=subprocess.PIPE, text=True
        )
        assert spin_until(server_exec, lambda: second.poll() is not None, 40)
        assert second.returncode == 0, second.stdout.read()
    finally:
        for proc in (first,):
            if proc.poll() is None:
                proc.kill()
    final = load_report(report_path)
    assert _outcomes(final, "r1") == ["succeeded"] * 3
    # goal 1 was not repeated; the resumed runner adopted goal 2 (still running on the server for
    # the dead runner) by its id instead of resending it; goal 3 ran normally.
    assert [g.attempts for g in final.robot_goals("r1")] == [1, 1, 1]
    assert [(g.x, g.outcome) for g in server.goals] == [
        (1.0, "succeed"), (2.0, "succeed"), (3.0, "succeed"),
    ]  # fmt: skip
    assert Outcome.SUCCEEDED == final.goals[0].outcome


def test_a_server_that_stops_feedback_but_answers_is_not_lost(
    ros_context: Context, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No feedback at all for a 4 s goal with a 1 s lost threshold: the probes keep it alive.

    ``monkeypatch`` mutes the fake server's feedback.
    """
    from rclpy.action.server import ServerGoalHandle

    monkeypatch.setattr(ServerGoalHandle, "publish_feedback", lambda self, feedback: None)
    path = _mission(tmp_path, {"r1": _goals(1)})
    servers = {"r1": FakeNavServer(ros_context, "/r1", duration=4.0)}
    runner, report = _run(ros_context, path, servers, tmp_path, timeout=30, feedback_timeout=1.0)
    assert _outcomes(report, "r1") == ["succeeded"]
    assert runner.robots["r1"].silence.last_probe > 0  # it was probed, and answered


def test_plan_output_folders_for_run_and_resume(tmp_path: Path) -> None:
    """--out is honoured by a resume; without it a resume continues in the resumed report."""
    import argparse

    from rich.console import Console

    from fleet.commands.run import _plan

    path = _mission(tmp_path, {"r1": _goals(2)})
    console = Console(file=open(os.devnull, "w"))  # noqa: SIM115

    def plan(**kw: object) -> tuple:
        """Run _plan with defaults.

        Args:
            **kw: Overrides.

        Returns:
            (report, report path, out dir).
        """
        ns = argparse.Namespace(mission=str(path), resume=None, out=None, report=None, **{})
        vars(ns).update(kw)
        return _plan(ns, console)[1:]

    report, first, out1 = plan(out=str(tmp_path / "a"))
    assert (first, out1) == (tmp_path / "a" / "report.json", tmp_path / "a")
    assert not first.exists()  # _plan writes nothing (a refused run must not touch a report)
    write_report(report, first)
    _, again, out2 = plan(resume=str(first), out=str(tmp_path / "b"))
    assert (again, out2) == (tmp_path / "b" / "report.json", tmp_path / "b")
    _, same, out3 = plan(resume=str(first))
    assert (same, out3) == (first, tmp_path / "a")
    _, rep, out4 = plan(report=str(tmp_path / "c" / "r.json"))
    assert out4 == tmp_path / "c"
