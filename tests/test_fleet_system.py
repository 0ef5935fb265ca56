"""Fleet system tests: `fleet run` with the real Drake sim and the real GP2 servers over Fast DDS.

Every test runs on its own ROS domain (``ros_env`` / ``ros_context``), keeps to few robots and
short goals, and runs the sim faster than real time where the check allows it.
"""

import math
import os
import signal
import time
from pathlib import Path

import pytest
from action_msgs.msg import GoalStatus
from rclpy.context import Context
from std_srvs.srv import Trigger

from devkit.testing.fleet_system_probe import (
    CMD_VEL_TIMEOUT,
    Command,
    Watch,
    braking_bound,
    fleet,
    log_tail,
    rest_time,
    runner_args,
    wait_for,
    write_mission,
)
from fleet.core.mission import load_mission
from fleet.core.report import load_report
from fleet.outputs import bag
from fleet.ros.bringup import Bringup

R = 1.5  # triangle radius (m): short legs keep the test quick
A = (R, 0.0, 0.0)
B = (-R / 2, R * math.sqrt(3) / 2, 2 * math.pi / 3)
C = (-R / 2, -R * math.sqrt(3) / 2, -2 * math.pi / 3)
GOAL_TOL, YAW_TOL = 0.10, 0.05  # the GP2 server defaults
# Success is decided on the EKF odometry; the sim runs with its default noisy IMU (its estimate
# holds the heading to the IMU's absolute yaw, as the ROSbot EKF does). The slack covers the last
# 50 ms control period, the sample timing and the estimate's few-mm error.
TRUTH_SLACK_M, TRUTH_SLACK_RAD = 0.02, 0.02


def _goal(p: tuple[float, float, float]) -> dict:
    """A goal entry.

    Args:
        p: (x, y, final_heading).

    Returns:
        The mission goal.
    """
    return {"x": p[0], "y": p[1], "final_heading": p[2]}


def _robot(name: str, x: float, y: float, yaw: float = 0.0) -> dict:
    """A robot entry in namespace /<name>.

    Args:
        name: Name.
        x: Start x.
        y: Start y.
        yaw: Start yaw.

    Returns:
        The robot entry.
    """
    return {"name": name, "namespace": f"/{name}", "start": {"x": x, "y": y, "yaw": yaw}}


def _run_args(mission: Path, out: Path, rtf: float, timeout: float = 120.0) -> list[str]:
    """Arguments of `fleet run` for a test.

    Args:
        mission: Mission file.
        out: Output folder.
        rtf: Real-time factor.
        timeout: Wall-clock mission limit.

    Returns:
        The argument list.
    """
    return [
        "run", str(mission), "--out", str(out), "--rtf", str(rtf), "--timeout", str(timeout),
        "--no-view", "--server-timeout", "40",
    ]  # fmt: skip


def _stop_command(watch: Watch, ns: str, since_wall: float) -> Command | None:
    """The robot's stop: the first command after its last non-zero one, if sent after a moment.

    A zero command in mid-goal (the server holds still on stale odometry under load) is not the
    stop, as the robot drives on after it.

    Args:
        watch: The recording node.
        ns: Robot namespace.
        since_wall: Wall time after which the stop must have arrived.

    Returns:
        The stop command, or None while there is none.
    """
    cmds = sorted(watch.cmds[ns], key=lambda c: c.stamp)
    last_move = max((c.stamp for c in cmds if c.v != 0.0 or c.w != 0.0), default=-1.0)
    zero = next((c for c in cmds if c.stamp > last_move), None)
    return zero if zero is not None and zero.wall >= since_wall else None


def _assert_comes_to_rest(watch: Watch, ns: str, since_wall: float) -> None:
    """The robot's last motion command is followed by a zero command, and it comes to rest.

    Measured on sim time: from the stop command's stamp the robot must be at rest within the
    sim's braking time from the speed it had then (``braking_bound``), and stay at rest. Waits
    (bounded) for both, since the stop reaches this node some time after the cancel was asked.

    Args:
        watch: The recording node (the sim must still be running).
        ns: Robot namespace.
        since_wall: Wall time after which the stop must have been commanded.
    """

    def stopped() -> bool:
        """Whether the stop arrived and the robot has been at rest since.

        Returns:
            True once both hold.
        """
        zero = _stop_command(watch, ns, since_wall)
        return zero is not None and rest_time(watch.truth[ns], zero.stamp) is not None

    assert wait_for(stopped, 30), (ns, "no stop, or not at rest", watch.truth[ns][-1:])
    zero = _stop_command(watch, ns, since_wall)
    assert zero.v == 0.0 and zero.w == 0.0
    speed = watch.truth_at(ns, zero.stamp).v
    took = rest_time(watch.truth[ns], zero.stamp) - zero.stamp
    print(f"{ns}: at rest {took:.2f} s of sim time after the zero command (from {speed:.2f} m/s)")
    assert took <= braking_bound(speed), (ns, took, speed)


def test_three_robot_mission_reaches_every_goal_in_order_and_in_parallel(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Three robots tour a triangle from different starts at 5x real time.

    Every goal is reached within tolerance by ground truth (the pose the robot rests at after
    the goal), each robot's goals are strictly sequential (report timestamps) and the robots'
    goals overlap in time.

    Args:
        ros_env: Subprocess environment on the test's domain.
        ros_context: rclpy context on the same domain.
        tmp_path: Per-test folder.
    """
    robots = [_robot("robot1", 0.4, 0.0), _robot("robot2", -0.2, 0.35, 2.1),
              _robot("robot3", -0.2, -0.35, -2.1)]  # fmt: skip
    goals = {
        "robot1": [_goal(A), _goal(B), _goal(C)],
        "robot2": [_goal(B), _goal(C), _goal(A)],
        "robot3": [_goal(C), _goal(A), _goal(B)],
    }
    mission = write_mission(tmp_path / "tri3.yaml", robots, goals, timeout=60.0)
    watch = Watch(ros_context, [r["namespace"] for r in robots])
    log = tmp_path / "fleet.log"
    try:
        proc = fleet(_run_args(mission, tmp_path / "out", 5.0), ros_env, log)
        assert proc.wait(150) == 0, log_tail(log)
    finally:
        watch.close()
    report = load_report(tmp_path / "out" / "report.json")
    assert report.state == "succeeded" and (tmp_path / "out" / "paths.png").stat().st_size > 0
    for robot in robots:
        recs = report.robot_goals(robot["name"])
        assert [(g.x, g.y) for g in recs] == [(g["x"], g["y"]) for g in goals[robot["name"]]]
        for a, b in zip(recs, recs[1:], strict=False):
            assert a.finished_at <= b.started_at, "goal k+1 sent before result k"
        rests = watch.rest_poses(robot["namespace"], [g.goal_id for g in recs])
        for g, truth in zip(recs, rests, strict=True):
            assert g.success and g.total_distance > 0 and g.elapsed_time > 0
            err = math.hypot(truth.x - g.x, truth.y - g.y)
            yaw_err = abs(math.remainder(truth.yaw - g.final_heading, 2 * math.pi))
            assert err <= GOAL_TOL + TRUTH_SLACK_M, (robot["name"], g.index, err)
            assert yaw_err <= YAW_TOL + TRUTH_SLACK_RAD, (robot["name"], g.index, yaw_err)
    first = [report.robot_goals(r["name"])[0] for r in robots]
    assert max(g.started_at for g in first) < min(g.finished_at for g in first), "no overlap"


def test_cancel_one_robot_mid_goal_stops_it_and_the_others_finish(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Cancel robot2 through the runner's service mid-goal: it stops, the others finish.

    The zero command must follow the server's acceptance of the cancel (the CANCELING status it
    publishes) within one control period, 50 ms of sim time; the sim runs at real time here so
    DDS latency does not count five-fold.
    """
    # Lanes 2 m apart: robot3's way back is straight behind it, for which traffic management
    # reserves both arcs the controller may swing (0.5 m radius); with 1 m lanes the upper arc
    # touched the zone where the canceled robot2 stops, and robot3's goal failed (by design).
    robots = [_robot("robot1", 0.0, 2.0), _robot("robot2", 0.0, 0.0), _robot("robot3", 0.0, -2.0)]
    goals = {
        "robot1": [_goal((1.5, 2.0, 0.0))],
        "robot2": [_goal((6.0, 0.0, 0.0)), _goal((0.0, 0.0, 0.0))],
        "robot3": [_goal((1.2, -2.0, 0.0)), _goal((0.5, -2.0, 0.0))],
    }
    mission = write_mission(tmp_path / "cancel1.yaml", robots, goals, timeout=60.0)
    watch = Watch(ros_context, [r["namespace"] for r in robots])
    log = tmp_path / "fleet.log"
    try:
        proc = fleet(_run_args(mission, tmp_path / "out", 1.0), ros_env, log)
        assert wait_for(lambda: watch.driving("/robot2"), 60, proc), log_tail(log)
        client = watch.create_client(Trigger, "/fleet_runner/cancel/robot2")
        assert wait_for(client.service_is_ready, 10)
        sim_at_request, wall_at_request = watch.sim_time, time.time()
        future = client.call_async(Trigger.Request())
        assert wait_for(future.done, 10) and future.result().success
        # Checked while the others still drive (the sim runs until `fleet run` ends).
        _assert_comes_to_rest(watch, "/robot2", wall_at_request)
        assert proc.wait(90) == 1, log_tail(log)  # canceled => not a success
        canceling_wall = next(
            w for w, _t, codes in watch.goal_status["/robot2"]
            if w >= wall_at_request and GoalStatus.STATUS_CANCELING in codes
        )  # fmt: skip
        cmds = sorted(watch.cmds["/robot2"], key=lambda c: c.stamp)
        zero = _stop_command(watch, "/robot2", wall_at_request)
        # Both stamps are the server's own clock: the command it sent last before it published
        # CANCELING, and its stop. Picking the former by arrival at this node can be one message
        # early (the status and cmd_vel topics are separate readers), hence two periods.
        before = max(c.stamp for c in cmds if c.wall <= canceling_wall)
        latency = zero.stamp - before
        print(
            f"cancel accepted -> zero command: {latency * 1000:.0f} ms sim; operator request -> "
            f"zero command: {(zero.stamp - sim_at_request) * 1000:.0f} ms sim"
        )
        # Two control periods, plus 20 ms for the 100 Hz /clock granularity of both stamps.
        assert latency <= 2 * 0.05 + 0.02, latency
    finally:
        watch.close()
    report = load_report(tmp_path / "out" / "report.json")
    outcomes = {
        r.name: [g.outcome.value for g in report.robot_goals(r.name)] for r in report.robots
    }
    assert outcomes == {
        "robot1": ["succeeded"],
        "robot2": ["operator_canceled", "operator_canceled"],
        "robot3": ["succeeded", "succeeded"],
    }
    assert report.robot_goals("robot2")[1].attempts == 0  # never sent


def test_cancel_all_with_the_cli_stops_every_robot(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """`fleet cancel --all` mid-mission: every robot stops, every goal is operator_canceled.

    The test starts the sim and servers itself and runs `fleet runner`, so the sim outlives the
    runner and each robot's braking is observed to the end instead of being cut off when
    `fleet run` stops the sim (what made this test flaky).
    """
    robots = [_robot("robot1", 0.0, 0.5), _robot("robot2", 0.0, -0.5)]
    # 8 m at 2x real time: about 8 s of wall time for the CLI to start and cancel mid-goal.
    goals = {n["name"]: [_goal((8.0, n["start"]["y"], 0.0)), _goal(A)] for n in robots}
    mission = write_mission(tmp_path / "cancelall.yaml", robots, goals)
    report_path = tmp_path / "report.json"
    namespaces = [r["namespace"] for r in robots]
    watch = Watch(ros_context, namespaces)
    log = tmp_path / "runner.log"
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission), 2.0)
        bringup.start_servers(namespaces)
        try:
            assert wait_for(lambda: all(watch.truth.values()), 60), "no ground truth from the sim"
            runner = fleet(runner_args(mission, report_path), ros_env, log)
            moving = lambda: all(watch.driving(ns) for ns in namespaces)  # noqa: E731
            assert wait_for(moving, 60, runner), log_tail(log)
            wall_at_request = time.time()
            cancel = fleet(["cancel", "--all"], ros_env, tmp_path / "cancel.log")
            assert cancel.wait(30) == 0, log_tail(tmp_path / "cancel.log")
            assert runner.wait(60) == 1, log_tail(log)
            for ns in namespaces:
                _assert_comes_to_rest(watch, ns, wall_at_request)
        finally:
            watch.close()
            assert not bringup.dead(), bringup.dead()
    report = load_report(report_path)
    assert report.state == "canceled"
    assert {g.outcome.value for g in report.goals} == {"operator_canceled"}


def test_abort_mission_policy_on_a_timed_out_goal(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """robot1's goal times out (2 s of sim time for 4 m): policy abort_mission cancels robot2."""
    robots = [_robot("robot1", 0.0, 0.5), _robot("robot2", 0.0, -0.5)]
    goals = {
        "robot1": [{**_goal((4.0, 0.5, 0.0)), "timeout": 2.0}, _goal((0.0, 0.5, 0.0))],
        "robot2": [_goal((6.0, -0.5, 0.0)), _goal((0.0, -0.5, 0.0))],
    }
    mission = write_mission(
        tmp_path / "abort.yaml", robots, goals, on_failure="abort_mission", timeout=60.0
    )
    report_path = tmp_path / "report.json"
    args = runner_args(mission, report_path)
    watch = Watch(ros_context, [r["namespace"] for r in robots])
    log = tmp_path / "runner.log"
    # The mission is over within about a second of wall time, which may be less than the watch
    # needs to discover the sim on a loaded machine: start the sim first and wait for its data.
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission), 5.0)
        bringup.start_servers([r["namespace"] for r in robots])
        try:
            assert wait_for(lambda: all(watch.truth.values()), 60), "no ground truth from the sim"
            started = time.time()
            runner = fleet(args, ros_env, log)
            assert runner.wait(90) == 1, log_tail(log)
            for r in robots:
                _assert_comes_to_rest(watch, r["namespace"], started)
        finally:
            watch.close()
            assert not bringup.dead(), bringup.dead()
    report = load_report(report_path)
    outcomes = {
        r.name: [g.outcome.value for g in report.robot_goals(r.name)] for r in report.robots
    }
    assert outcomes == {"robot1": ["timeout", "skipped"], "robot2": ["aborted", "skipped"]}
    assert report.state == "failed"


def test_resume_after_killed_runner_on_the_sim(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Kill the runner (SIGKILL) during goal 2 while sim and servers keep running; resume.

    Goal 1 is not repeated, goal 2 is adopted (not lost, not resent), goal 3 runs, and every goal
    is reached by ground truth.
    """
    robots = [_robot("robot1", 0.0, 0.0)]
    goals = {
        "robot1": [_goal((1.0, 0.0, 0.0)), _goal((1.0, 2.5, 1.5707963)), _goal((0.0, 0.0, 0.0))]
    }
    mission_file = write_mission(tmp_path / "resume.yaml", robots, goals, timeout=60.0)
    report_path = tmp_path / "report.json"
    args = runner_args(mission_file, report_path)
    watch = Watch(ros_context, ["/robot1"])
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission_file), 2.0)
        bringup.start_servers(["/robot1"])
        try:
            first = fleet(args, ros_env, tmp_path / "first.log")

            def in_goal_2() -> bool:
                """Goal 1 done and goal 2 running with the robot moving.

                Returns:
                    Whether the runner is mid goal 2.
                """
                if not report_path.exists():
                    return False
                recs = load_report(report_path).goals
                return recs[1].outcome.value == "active" and recs[1].goal_id is not None

            assert wait_for(in_goal_2, 90, first), log_tail(tmp_path / "first.log")
            time.sleep(1.0)
            os.kill(first.pid, signal.SIGKILL)
            first.wait(5)
            second = fleet([*args, "--resume", str(report_path)], ros_env, tmp_path / "second.log")
            assert second.wait(90) == 0, log_tail(tmp_path / "second.log")
        finally:
            watch.close()
            assert not bringup.dead(), bringup.dead()
    report = load_report(report_path)
    assert [g.outcome.value for g in report.goals] == ["succeeded"] * 3
    assert [g.attempts for g in report.goals] == [1, 1, 1]  # nothing sent twice
    assert "adopting goal 2" in log_tail(tmp_path / "second.log")
    rests = watch.rest_poses("/robot1", [g.goal_id for g in report.goals])
    for g, truth in zip(report.goals, rests, strict=True):
        assert math.hypot(truth.x - g.x, truth.y - g.y) <= GOAL_TOL + TRUTH_SLACK_M


def test_server_vanishing_mid_goal_is_handled_by_the_policy(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGKILL the servers process mid-goal: lost, then policy continue, then no_server.

    The robot brakes (the sim's cmd_vel timeout) and the run fails.
    """
    robots = [_robot("robot1", 0.0, 0.0)]
    goals = {"robot1": [_goal((6.0, 0.0, 0.0)), _goal((0.0, 0.0, 0.0))]}
    mission_file = write_mission(tmp_path / "vanish.yaml", robots, goals, on_failure="continue")
    args = [
        "runner",
        str(mission_file),
        "--use-sim-time",
        "--no-view",
        "--report",
        str(tmp_path / "report.json"),
        "--server-timeout",
        "3",
        "--feedback-timeout",
        "2",
    ]
    watch = Watch(ros_context, ["/robot1"])
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission_file), 2.0)
        (servers,) = bringup.start_servers(["/robot1"])
        try:
            runner = fleet(args, ros_env, tmp_path / "runner.log")
            assert wait_for(lambda: watch.driving("/robot1"), 60, runner), log_tail(
                tmp_path / "runner.log"
            )
            servers.kill()
            assert runner.wait(60) == 1, log_tail(tmp_path / "runner.log")
            # No zero command from a killed server: the sim's cmd_vel timeout brakes the robot.
            last = max(watch.cmds["/robot1"], key=lambda c: c.stamp)
            speed = watch.truth_at("/robot1", last.stamp).v
            truth = watch.truth["/robot1"]
            assert wait_for(lambda: rest_time(truth, last.stamp) is not None, 30), truth[-1]
            took = rest_time(truth, last.stamp) - last.stamp
            assert took <= braking_bound(speed, delay=CMD_VEL_TIMEOUT), (took, speed)
        finally:
            watch.close()
    report = load_report(tmp_path / "report.json")
    assert [g.outcome.value for g in report.goals] == ["lost", "no_server"]
    assert "vanished" in report.goals[0].message


def test_gp2_mission_file_end_to_end(ros_env: dict[str, str], tmp_path: Path) -> None:
    """`fleet run missions/gp2.yaml`: the GP2 triangle in the root namespace succeeds at 5x."""
    mission = Path(__file__).resolve().parents[1] / "missions" / "gp2.yaml"
    log = tmp_path / "fleet.log"
    proc = fleet(_run_args(mission, tmp_path / "out", 5.0), ros_env, log)
    assert proc.wait(150) == 0, log_tail(log)
    report = load_report(tmp_path / "out" / "report.json")
    assert [r.namespace for r in report.robots] == [""]
    assert [(g.x, g.y, g.final_heading) for g in report.goals] == [
        (5.0, 0.0, 0.0), (-2.5, 4.330127, 2.0943951), (-2.5, -4.330127, -2.0943951),
    ]  # fmt: skip
    assert all(g.success and g.total_distance > 0 for g in report.goals)
    assert "Mission gp2: succeeded" in log.read_text()
    # The run's bag: finished, with the fleet status, and the robot's recorded path is the
    # distance the server reported (the plot and the summary's distances are drawn from it).
    path = tmp_path / "out" / "run.mcap"
    recorded = bag.info(path)
    assert recorded.finished, recorded
    assert recorded.counts["/fleet_runner/status"] > 0 and recorded.counts["/clock"] > 0
    (row,) = bag.robot_summary(path, [("rosbot", "")])
    reported = sum(g.total_distance for g in report.goals)
    assert row["ground_truth_m"] == pytest.approx(reported, rel=0.05), (row, reported)
    assert "rosbot: travelled" in log.read_text()
