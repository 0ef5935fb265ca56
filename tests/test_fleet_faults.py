"""Fleet fault tests on the Drake sim with the real GP2 servers over Fast DDS (issue 8).

Dead vs paused servers, one fleet per domain, SIGTERM and resume. Each test has its own ROS domain,
one robot and short goals.
"""

import os
import signal
import time
from pathlib import Path

from rclpy.context import Context
from rclpy.node import Node

from devkit.testing.fleet_system_probe import (
    Watch,
    fleet,
    log_tail,
    runner_args,
    wait_for,
    write_mission,
)
from fleet.core.mission import load_mission
from fleet.core.report import load_report
from fleet.ros.bringup import Bringup

ROBOT = {"name": "robot1", "namespace": "/robot1", "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}}
#: The runner's documented lost-server threshold for servers it did not start (s of silence on
#: both clocks, ``--feedback-timeout``), see fleet/README.md.
LOST_AFTER_S = 5.0


def _active(report: Path) -> bool:
    """Whether the first goal was accepted.

    Args:
        report: Report path.

    Returns:
        True once goal 1 has a goal id.
    """
    return report.exists() and load_report(report).goals[0].goal_id is not None


def _children(pid: int) -> list[tuple[int, str]]:
    """Child processes of a process, with their command lines.

    Args:
        pid: Parent pid.

    Returns:
        ``(pid, cmdline)`` pairs.
    """
    text = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    out = []
    for child in map(int, text):
        try:
            out.append(
                (child, Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode())
            )
        except OSError:
            continue
    return out


def test_dead_server_is_lost_within_the_documented_time(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGKILL the server mid-goal: lost after the documented silence (it stays in the DDS graph).

    First a server the runner did not start (`fleet runner`): lost ``LOST_AFTER_S`` after its last
    sign of life; before issue 8 this took the 20 s feedback timeout. The sim runs at 2x, so the
    wall clock is the longer of the two clocks of the rule; the bound adds the 0.5 s feedback
    period and load. Then a server process `fleet run` started: lost as soon as it exits.
    """
    mission = write_mission(tmp_path / "dead.yaml", [ROBOT],
                            {"robot1": [{"x": 6.0, "y": 0.0, "final_heading": 0.0}]},
                            on_failure="continue", timeout=60.0)  # fmt: skip
    report = tmp_path / "report.json"
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission), 2.0)
        (servers,) = bringup.start_servers(["/robot1"])
        runner = fleet(runner_args(mission, report), ros_env, tmp_path / "runner.log")
        assert wait_for(lambda: _active(report), 60, runner), log_tail(tmp_path / "runner.log")
        time.sleep(1.0)
        killed = time.time()
        servers.kill()
        assert runner.wait(60) == 1, log_tail(tmp_path / "runner.log")
    goal = load_report(report).goals[0]
    detection = goal.finished_at - killed
    print(f"external server SIGKILL -> lost: {detection:.2f} s wall "
          f"(load {open('/proc/loadavg').read()[:14]})")  # fmt: skip
    assert goal.outcome.value == "lost" and "silent" in goal.message, goal.message
    assert LOST_AFTER_S - 0.5 <= detection <= LOST_AFTER_S + 0.5 + 1.5, detection
    # A server process of `fleet run`: its exit is certain, no silence to wait for.
    out = tmp_path / "out"
    run = fleet(["run", str(mission), "--out", str(out), "--rtf", "2", "--no-view",
                 "--timeout", "90"], ros_env, tmp_path / "run.log")  # fmt: skip
    assert wait_for(lambda: _active(out / "report.json"), 60, run), log_tail(tmp_path / "run.log")
    time.sleep(1.0)
    (pid,) = [p for p, cmd in _children(run.pid) if "fleet.ros.servers" in cmd]
    killed = time.time()
    os.kill(pid, signal.SIGKILL)
    assert run.wait(60) == 3, log_tail(tmp_path / "run.log")  # a child died
    goal = load_report(out / "report.json").goals[0]
    print(f"fleet run server SIGKILL -> lost: {goal.finished_at - killed:.2f} s wall")
    assert goal.outcome.value == "lost" and "exited with -9" in goal.message, goal.message
    assert goal.finished_at - killed <= 1.5


def test_paused_sim_is_not_a_lost_server(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGSTOP the sim for longer than the lost threshold mid-goal: no feedback, yet not lost.

    The servers hold with their default parameters (a stopped ``/clock`` that still has a
    publisher is a pause, not stale odometry); the runner's probes are answered while ``/clock``
    stands still, so the goal continues and succeeds once the sim runs again.
    """
    mission = write_mission(tmp_path / "pause.yaml", [ROBOT],
                            {"robot1": [{"x": 2.5, "y": 0.0, "final_heading": 0.0}]},
                            on_failure="continue", timeout=60.0)  # fmt: skip
    report = tmp_path / "report.json"
    watch = Watch(ros_context, ["/robot1"])
    log = tmp_path / "runner.log"
    try:
        with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
            sim = bringup.start_sim(load_mission(mission), 1.0)
            bringup.start_servers(["/robot1"])
            runner = fleet(runner_args(mission, report), ros_env, log)
            assert wait_for(lambda: watch.driving("/robot1", 0.2), 60, runner), log_tail(log)
            os.kill(sim.pid, signal.SIGSTOP)
            try:
                time.sleep(LOST_AFTER_S + 3.0)
                assert runner.poll() is None, log_tail(log)
            finally:
                os.kill(sim.pid, signal.SIGCONT)
            assert runner.wait(60) == 0, log_tail(log)
    finally:
        watch.close()
    goal = load_report(report).goals[0]
    assert goal.outcome.value == "succeeded", goal.message
    assert "/clock has not advanced" in log.read_text()


def test_second_fleet_on_a_domain_is_refused_and_the_first_is_unaffected(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """A second `fleet run` while one runs, next to a foreign sim or server: refused (exit 5)."""
    goal = {"x": 2.0, "y": 0.0, "final_heading": 0.0}
    mission = write_mission(tmp_path / "first.yaml", [ROBOT], {"robot1": [goal]}, timeout=60.0)
    out = tmp_path / "out"
    args = ["run", str(mission), "--out", str(out), "--rtf", "2", "--no-view", "--timeout", "90"]
    first = fleet(args, ros_env, tmp_path / "first.log")
    assert wait_for(lambda: _active(out / "report.json"), 60, first), log_tail(
        tmp_path / "first.log"
    )
    second = fleet([*args[:3], str(tmp_path / "out2"), *args[4:]], ros_env, tmp_path / "2.log")
    assert second.wait(40) == 5, log_tail(tmp_path / "2.log")
    text = log_tail(tmp_path / "2.log")
    assert f"ROS domain {ros_env['ROS_DOMAIN_ID']}" in text and "ROS_DOMAIN_ID=" in text, text
    assert not (tmp_path / "out2" / "sim.log").exists()  # nothing was started
    assert first.wait(90) == 0, log_tail(tmp_path / "first.log")
    rec = load_report(out / "report.json").goals[0]
    assert rec.success and rec.total_distance < 2.5, rec  # not driven by another fleet
    # A sim that no `fleet` started (no lock): seen on the DDS graph.
    # The refusals below are promised for a sim / a server that is on the graph: wait until it
    # is (a fixed 2 s sleep raced the foreign process's start-up on a loaded machine, once).
    # Each wait starts once the previous owner's entity has left the graph.
    graph = Node("fault_test_graph", context=ros_context)
    assert wait_for(lambda: graph.count_publishers("/clock") == 0, 30), "first sim still there"
    with Bringup(tmp_path / "foreign", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission), 1.0)
        assert wait_for(lambda: graph.count_publishers("/clock") > 0, 30), "no foreign sim"
        third = fleet([*args[:3], str(tmp_path / "out3"), *args[4:]], ros_env, tmp_path / "3.log")
        assert third.wait(60) == 5, log_tail(tmp_path / "3.log")
        assert "/clock publisher" in log_tail(tmp_path / "3.log")
        assert not bringup.dead()
    # A server in the mission's namespace that no `fleet` started, for a run with its own servers.
    status = "/robot1/navigate_to_goal/_action/status"
    assert wait_for(lambda: graph.count_publishers(status) == 0, 30), "first server still there"
    with Bringup(tmp_path / "foreign_servers", env=ros_env) as bringup:
        bringup.start_servers(["/robot1"])
        assert wait_for(lambda: graph.count_publishers(status) > 0, 30), "no foreign server"
        fourth = fleet([*args[:3], str(tmp_path / "out4"), *args[4:], "--no-sim"], ros_env,
                       tmp_path / "4.log")  # fmt: skip
        assert fourth.wait(60) == 5, log_tail(tmp_path / "4.log")
        assert "navigate_to_goal server in namespace /robot1" in log_tail(tmp_path / "4.log")


def test_sigterm_stops_the_robot_and_resume_resends_the_interrupted_goals(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGTERM mid-goal: exit 130, zero command, final report; resume resends and keeps logs.

    Goal 1 lasts about 7 s of wall time (3 m at real time): this process's view of the robot
    can take seconds to be discovered on a loaded machine, and the signal must come mid-goal.
    """
    goals = [{"x": 3.0, "y": 0.0, "final_heading": 0.0}, {"x": 1.0, "y": 0.0, "final_heading": 0.0}]
    mission = write_mission(tmp_path / "term.yaml", [ROBOT], {"robot1": goals}, timeout=60.0)
    out = tmp_path / "out"
    args = ["run", str(mission), "--out", str(out), "--rtf", "1", "--no-view", "--timeout", "90"]
    watch = Watch(ros_context, ["/robot1"])
    try:
        first = fleet(args, ros_env, tmp_path / "first.log")
        assert wait_for(lambda: watch.driving("/robot1"), 60, first), log_tail(
            tmp_path / "first.log"
        )
        first.send_signal(signal.SIGTERM)
        assert first.wait(60) == 130, log_tail(tmp_path / "first.log")
        # The robot was commanded to stop (the last command may reach this node after the exit).
        cmds = watch.cmds["/robot1"]
        assert wait_for(lambda: (cmds[-1].v, cmds[-1].w) == (0.0, 0.0), 5), cmds[-1]
    finally:
        watch.close()
    report = load_report(out / "report.json")
    assert report.state == "interrupted"
    assert [g.outcome.value for g in report.goals] == ["interrupted", "interrupted"]
    old_sim_log = (out / "sim.log").read_bytes()
    assert old_sim_log
    second = fleet([*args, "--resume", str(out / "report.json")], ros_env, tmp_path / "2.log")
    assert second.wait(90) == 0, log_tail(tmp_path / "2.log")
    resumed = load_report(out / "report.json")
    assert [g.outcome.value for g in resumed.goals] == ["succeeded", "succeeded"]
    assert [g.attempts for g in resumed.goals] == [2, 1]  # goal 1 sent again, goal 2 once
    new_sim_log = (out / "sim.log").read_bytes()
    assert new_sim_log.startswith(old_sim_log) and b"resumed run" in new_sim_log


def test_timeout_is_honoured_while_waiting_for_servers(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """`--timeout 4` while no server ever appears: exit 4, goals `mission_timeout`, bounded stop.

    Before issue 8 the deadline started after bring-up, and the stop was `operator_canceled`.
    """
    goals = [{"x": 1.0, "y": 0.0, "final_heading": 0.0}, {"x": 0.0, "y": 0.0, "final_heading": 0.0}]
    mission = write_mission(tmp_path / "late.yaml", [ROBOT], {"robot1": goals}, timeout=60.0)
    out = tmp_path / "out"
    began = time.monotonic()
    proc = fleet(["run", str(mission), "--out", str(out), "--no-servers", "--server-timeout", "60",
                  "--timeout", "4", "--no-view"], ros_env, tmp_path / "run.log")  # fmt: skip
    assert proc.wait(60) == 4, log_tail(tmp_path / "run.log")
    wall = time.monotonic() - began
    print(f"--timeout 4 with no servers: exit after {wall:.1f} s")
    report = load_report(out / "report.json")
    assert report.state == "timeout"
    assert [g.outcome.value for g in report.goals] == ["mission_timeout"] * 2
    assert all("mission timeout (4 s)" in g.message for g in report.goals)
    # 4 s, then the stop: at most 10 s for cancels plus the children's bounded stop.
    assert wall < 4 + 10 + 15, wall
