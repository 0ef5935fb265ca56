"""NavigateToGoal server over real DDS, with odometry published by the test (no simulator).

Each test runs a real ``NavigateToGoalServer`` and a harness node on the test's own ROS domain;
the pose is teleported by the test, so the robot "moves" only when the test says so.
"""

import math
import re
import time

import pytest
from action_msgs.msg import GoalStatus
from gp2_test_utils import (
    ScriptedClock,
    ServerHarness,
    is_zero,
    make_odometry,
    rate_stats,
    stamp_sec,
)
from rclpy.context import Context
from rclpy.parameter import Parameter

import group_gp2.navigate_to_goal_server as server_module
from group_gp2.navigate_to_goal_server import NavigateToGoalServer


@pytest.fixture
def harness(ros_context: Context) -> ServerHarness:
    """A server in the root namespace with the default parameters, ready for goals."""
    h = ServerHarness(ros_context)
    h.wait_ready()
    yield h
    h.close()


def _status(record: object) -> int:
    """Terminal status of a goal record."""
    return record.result.status


@pytest.mark.parametrize("namespace", ["", "/robot7"])
def test_goal_succeeds_with_totals(ros_context: Context, namespace: str) -> None:
    """Teleported odometry reaching the goal ends in SUCCEEDED with non-zero totals and a stop.

    In the root namespace (GP2) and in a fleet namespace: the same code, relative names.
    """
    h = ServerHarness(ros_context, namespace=namespace)
    try:
        h.wait_ready()
        if namespace:
            assert h.server._cmd_pub.topic_name == "/robot7/cmd_vel"
            assert h.server._odom_sub.topic_name == "/robot7/odometry/filtered"
        record = h.send_goal(1.0, 0.0, 0.0)
        assert h.spin_until(lambda: record.answered, 5.0) and record.accepted
        assert h.spin_until(lambda: len(record.feedback) >= 1, 5.0)
        h.pose = (0.5, 0.0, 0.0)
        h.spin_for(0.3)
        h.pose = (0.96, 0.0, 0.01)
        h.wait_result(record)
        result = record.result.result
        assert _status(record) == GoalStatus.STATUS_SUCCEEDED and result.success is True
        assert result.total_distance == pytest.approx(0.96, abs=1e-6)
        assert result.elapsed_time > 0.3
        h.assert_stopped("the last command after success must be a stop")
        assert not h.server.busy
    finally:
        h.close()


def test_nan_and_concurrent_goals_are_rejected(harness: ServerHarness) -> None:
    """NaN / inf goals and a second goal while one executes are rejected; the first goes on."""
    h = harness
    h.pose = (0.0, 0.0, 0.0)
    for bad in [(math.nan, 0.0, 0.0), (1.0, math.inf, 0.0), (1.0, 0.0, -math.inf)]:
        record = h.send_goal(*bad)
        assert h.spin_until(lambda r=record: r.answered, 5.0)
        assert not record.accepted, f"goal {bad} must be rejected"
    first = h.send_goal(5.0, 0.0, 0.0)
    assert h.spin_until(lambda: first.answered, 5.0) and first.accepted
    second = h.send_goal(2.0, 2.0, 0.0)
    assert h.spin_until(lambda: second.answered, 5.0)
    assert not second.accepted
    # The first goal keeps executing and publishing feedback.
    n = len(first.feedback)
    assert h.spin_until(lambda: len(first.feedback) >= n + 2, 3.0)
    assert first.result is None
    cancel = first.handle.cancel_goal_async()
    assert h.spin_until(lambda: first.result is not None, 5.0) and cancel.done()
    assert _status(first) == GoalStatus.STATUS_CANCELED
    # Once it is over, a new goal is accepted again.
    third = h.send_goal(0.0, 0.0, 0.0)
    assert h.spin_until(lambda: third.result is not None, 5.0) and third.accepted
    assert third.result.result.success


def test_cancel_stops_within_one_control_period(harness: ServerHarness) -> None:
    """Cancel: zero command on the next tick, status CANCELED, success=false, partial totals."""
    h = harness
    record = h.send_goal(8.0, 0.0, 0.0)
    assert h.spin_until(lambda: len(record.feedback) >= 1, 5.0)
    h.pose = (0.4, 0.0, 0.0)
    assert h.spin_until(lambda: len(record.feedback) >= 3, 5.0)
    cancel = record.handle.cancel_goal_async()
    accepted_at: list[float] = []
    cancel.add_done_callback(lambda _f: accepted_at.append(time.monotonic()))
    assert h.spin_until(lambda: cancel.done(), 5.0)
    assert len(cancel.result().goals_canceling) == 1, "the server must accept the cancel"
    h.wait_result(record)
    h.spin_for(0.2)
    # The last moving command came at most one tick after the cancel was accepted (its reply
    # reached us at accepted_at), and every command after it is a stop.
    last_moving = max(i for i, (_, c) in enumerate(h.cmds) if not is_zero(c))
    tail = [c for (_, c) in h.cmds[last_moving + 1 :]]
    assert tail and all(is_zero(c) for c in tail), "the robot must stay stopped"
    assert h.cmds[last_moving][0] <= accepted_at[0] + 0.05 + 0.05, "moved after the cancel"
    # Ticks sit on a 50 ms grid: a gap below two periods means the stop was the very next tick
    # (the slack above one period is scheduling jitter on a shared machine, not a missed tick).
    gap = stamp_sec(tail[0]) - stamp_sec(h.cmds[last_moving][1])
    assert 0.0 < gap < 0.05 * 2, f"stop came {gap:.3f} s after the last moving command"
    result = record.result.result
    assert _status(record) == GoalStatus.STATUS_CANCELED and result.success is False
    assert result.total_distance == pytest.approx(0.4, abs=1e-6)
    assert result.elapsed_time > 0.0


def test_feedback_and_command_rates_in_both_phases(harness: ServerHarness) -> None:
    """Feedback is steady within 1-5 Hz in phase 1 and phase 2; cmd_vel runs at 20 Hz."""
    h = harness
    record = h.send_accepted(3.0, 0.0, 1.0)
    t0 = time.monotonic()
    h.spin_for(3.0)
    phase1_fb = [t for (t, _) in record.feedback if t > t0]
    phase1_cmds = h.cmds_after(t0)
    # Phase 2: at the goal position, 1 rad of yaw error, held still.
    h.pose = (3.0, 0.0, 0.0)
    h.spin_for(0.3)
    t1 = time.monotonic()
    h.spin_for(3.0)
    phase2_fb = [t for (t, _) in record.feedback if t > t1]
    phase2_cmds = h.cmds_after(t1)
    record.handle.cancel_goal_async()
    h.spin_until(lambda: record.result is not None, 5.0)

    for name, times in (("phase 1", phase1_fb), ("phase 2", phase2_fb)):
        rate, worst = rate_stats(times)
        assert 1.0 <= rate <= 5.0, f"{name} feedback at {rate:.2f} Hz"
        assert worst < 1.0, f"{name} feedback gap {worst:.2f} s"
    # Phase 1 law: v = clip(0.4 * 3, 0.5) = 0.5, w = 0; phase 2: v = 0, w = clip(0.8 * 1, 1).
    assert all(c.twist.linear.x == pytest.approx(0.5) for c in phase1_cmds)
    assert all(c.twist.linear.x == 0.0 for c in phase2_cmds)
    assert all(c.twist.angular.z == pytest.approx(0.8) for c in phase2_cmds)
    assert record.feedback[-1][1].distance_remaining == pytest.approx(0.0)
    for name, cmds in (("phase 1", phase1_cmds), ("phase 2", phase2_cmds)):
        stamps = [stamp_sec(c) for c in cmds]
        periods = sorted(b - a for a, b in zip(stamps, stamps[1:], strict=False))
        rate, _ = rate_stats(stamps)
        # The contract is the 50 ms timer period (median). The mean drops only when this test
        # process (server + harness on one thread) is starved and the rcl timer skips ticks:
        # 20.0 Hz measured on a quiet machine, down to 15 Hz under the teammates' test load
        # (load average > 10 on 2 cores), hence the loose sanity bound.
        assert periods[len(periods) // 2] == pytest.approx(0.05, abs=0.003), name
        assert 10.0 <= rate <= 20.5, f"{name} cmd_vel at {rate:.2f} Hz"


def test_odometry_dropout_aborts_and_stops(harness: ServerHarness) -> None:
    """Odometry that stops during a goal aborts it after odom_timeout with a zero command."""
    h = harness
    record = h.send_goal(5.0, 0.0, 0.0)
    assert h.spin_until(lambda: len(record.feedback) >= 2, 5.0)
    h.pose = None  # the odometry source goes silent
    dropped = time.monotonic()
    h.wait_result(record)
    aborted_after = time.monotonic() - dropped
    assert _status(record) == GoalStatus.STATUS_ABORTED and not record.result.result.success
    assert 0.9 <= aborted_after <= 3.0
    h.assert_stopped()


def test_odometry_wait_is_bounded_and_cancellable(ros_context: Context) -> None:
    """Without any odometry a goal waits at most odom_wait_timeout, and cancel still works."""
    h = ServerHarness(ros_context, overrides={"odom_wait_timeout": 1.0})
    h.pose = None
    try:
        h.wait_ready()
        record = h.send_goal(1.0, 1.0, 0.0)
        assert h.wait_result(record) == GoalStatus.STATUS_ABORTED
        assert not [c for (_, c) in h.cmds if not is_zero(c)], "no motion without odometry"
        record = h.send_accepted(1.0, 1.0, 0.0)
        record.handle.cancel_goal_async()
        assert h.wait_result(record) == GoalStatus.STATUS_CANCELED
    finally:
        h.close()


def test_parameters_are_validated(ros_context: Context) -> None:
    """Invalid gains fail start-up with a clear error; invalid changes are refused at run time."""
    with pytest.raises(ValueError, match="k_rho"):
        NavigateToGoalServer(
            context=ros_context, parameter_overrides=[Parameter("k_rho", value=-0.4)]
        )
    with pytest.raises(ValueError, match="feedback_rate"):
        NavigateToGoalServer(
            context=ros_context, parameter_overrides=[Parameter("feedback_rate", value=10.0)]
        )
    with pytest.raises(ValueError, match="yaw_tolerance"):
        NavigateToGoalServer(
            context=ros_context, parameter_overrides=[Parameter("yaw_tolerance", value="small")]
        )
    node = NavigateToGoalServer(
        context=ros_context, parameter_overrides=[Parameter("k_alpha", value=1)]
    )
    try:
        assert node.gains.k_alpha == 1.0, "an integer override is taken as a double"
        results = node.set_parameters([Parameter("k_rho", value="fast")])
        assert not results[0].successful and "k_rho" in results[0].reason
        assert node.gains.goal_tolerance == 0.10
        results = node.set_parameters([Parameter("goal_tolerance", value=math.nan)])
        assert not results[0].successful and "goal_tolerance" in results[0].reason
        results = node.set_parameters([Parameter("k_yaw", value=0.0)])
        assert not results[0].successful
        assert node.gains.k_yaw == 0.8 and node.get_parameter("k_yaw").value == 0.8
        results = node.set_parameters([Parameter("goal_tolerance", value=0.05)])
        assert results[0].successful and node.gains.goal_tolerance == 0.05
    finally:
        node.destroy_node()


def test_control_loop_exception_aborts_and_stops(
    harness: ServerHarness, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An exception inside the control law aborts the goal and publishes a stop."""
    h = harness
    record = h.send_goal(5.0, 0.0, 0.0)
    assert h.spin_until(lambda: len(record.feedback) >= 1, 5.0)

    def broken(*args: object, **kwargs: object) -> None:
        """Fail like a bug in the law would.

        Raises:
            RuntimeError: Always.
        """
        raise RuntimeError("injected failure")

    monkeypatch.setattr(server_module, "compute_command", broken)
    assert h.wait_result(record) == GoalStatus.STATUS_ABORTED
    h.assert_stopped()


def test_node_shutdown_stops_the_robot(harness: ServerHarness) -> None:
    """Destroying the server while a goal runs publishes a zero command first."""
    h = harness
    record = h.send_goal(5.0, 0.0, 0.0)
    assert h.spin_until(lambda: len(record.feedback) >= 1 and len(h.cmds) > 2, 5.0)
    assert not is_zero(h.cmds[-1][1])
    server = h.server
    h.executor.remove_node(server)
    server.destroy_node()
    h.server = None
    assert h.spin_until(lambda: is_zero(h.cmds[-1][1]), 2.0)


def test_frozen_sim_clock_still_stops_and_cancels(
    ros_context: Context, capfd: pytest.CaptureFixture[str]
) -> None:
    """Under use_sim_time a frozen /clock (dead simulator) still aborts, stops and cancels.

    The control timer follows /clock, so it stops with it; the steady-clock watchdog then
    takes over cancel, the odometry wait and the abort. A simulator that dies takes its /clock
    publisher with it: that is told apart from a pause (publisher still there, a long hold,
    see test_paused_clock_holds_the_goal_then_it_succeeds) and aborts after odom_timeout.
    """
    from rosgraph_msgs.msg import Clock

    h = ServerHarness(ros_context, overrides={"use_sim_time": True})
    h.pose = None
    clock_pub = h.node.create_publisher(Clock, "/clock", 10)
    sim = {"t": 1.0, "running": False}

    def tick_clock() -> None:
        """Advance and publish sim time at 100 Hz while the 'simulator' runs."""
        if sim["running"]:
            sim["t"] += 0.01
            msg = Clock()
            msg.clock.sec = int(sim["t"])
            msg.clock.nanosec = int((sim["t"] % 1.0) * 1e9)
            clock_pub.publish(msg)

    h.node.create_timer(0.01, tick_clock)
    try:
        h.wait_ready()
        # 1. No clock, no odometry yet: the goal waits and a cancel is honoured.
        record = h.send_accepted(2.0, 0.0, 0.0)
        h.spin_for(1.5)
        record.handle.cancel_goal_async()
        assert h.wait_result(record) == GoalStatus.STATUS_CANCELED
        # 2. The simulator runs: a goal drives on sim time.
        sim["running"] = True
        h.pose = (0.0, 0.0, 0.0)
        record = h.send_goal(5.0, 0.0, 0.0)
        assert h.spin_until(lambda: len(record.feedback) >= 2, 10.0)
        assert not is_zero(h.cmds[-1][1])
        # 3. The simulator dies: /clock and odometry stop together, the /clock publisher goes.
        sim["running"] = False
        h.node.destroy_publisher(clock_pub)
        h.pose = None
        died = time.monotonic()
        assert h.wait_result(record) == GoalStatus.STATUS_ABORTED
        assert time.monotonic() - died < 3.0
        h.assert_stopped()
    finally:
        h.close()
    log = capfd.readouterr().err
    assert "has no publisher any more: the simulator is gone" in log, log


def test_sim_clock_ahead_of_odometry_holds_still_instead_of_aborting(
    ros_context: Context,
) -> None:
    """Under a clock 10x faster than real time, sparse odometry is a hold, not an abort.

    Odometry every 15 clock steps is 1.5 s of sim time apart, older than odom_timeout on the
    node clock, but only about 0.15 s of wall time apart (what a starved process sees under a
    fast simulator): the goal holds still between samples, keeps its feedback going and still
    succeeds. Both spacings are counted in clock steps, so a slower machine stretches the wall
    gap (it stays below odom_timeout up to 6x slower) but never shortens the sim-time gap.
    Odometry that stops for good aborts the goal within about odom_timeout of wall time.
    """
    from rosgraph_msgs.msg import Clock

    h = ServerHarness(ros_context, overrides={"use_sim_time": True})
    h.pose = None  # the harness's own 20 Hz odometry stays off; this test publishes its own
    clock_pub = h.node.create_publisher(Clock, "/clock", 10)
    sim = {"t": 1.0, "step": 0, "pose": (0.0, 0.0, 0.0), "last_odom": 0.0}

    def tick_clock() -> None:
        """Advance sim time by 0.1 s every 10 ms of wall time; odometry every 15th step."""
        sim["t"] += 0.1
        sim["step"] += 1
        msg = Clock()
        msg.clock.sec = int(sim["t"])
        msg.clock.nanosec = int((sim["t"] % 1.0) * 1e9)
        clock_pub.publish(msg)
        if sim["step"] % 15 == 0 and sim["pose"] is not None:
            h.odom_pub.publish(make_odometry(*sim["pose"]))
            sim["last_odom"] = time.monotonic()

    h.node.create_timer(0.01, tick_clock)
    try:
        h.wait_ready()
        record = h.send_accepted(2.0, 0.0, 0.0)
        assert h.spin_until(lambda: len(record.feedback) >= 1, 5.0)
        started, arrivals = time.monotonic(), [sim["t"]]

        def note_feedback() -> bool:
            """Note the sim time at which each new feedback message arrived.

            Returns:
                False, so the spin runs its full time.
            """
            arrivals.extend([sim["t"]] * (len(record.feedback) - len(arrivals)))
            return False

        h.spin_until(note_feedback, 2.0)
        assert record.result is None, "sparse odometry on a fast clock must not abort the goal"
        gap = max(b - a for a, b in zip(arrivals, arrivals[1:], strict=False))
        assert gap <= 0.8, f"feedback paused {gap:.1f} s of sim time while holding (2 Hz due)"
        during = [c for (t, c) in h.cmds if t >= started]
        assert any(not is_zero(c) for c in during), "it drives on fresh odometry"
        assert any(is_zero(c) for c in during), "it holds still while odometry is old"
        sim["pose"] = (1.95, 0.0, 0.0)
        assert h.wait_result(record) == GoalStatus.STATUS_SUCCEEDED
        record = h.send_accepted(5.0, 0.0, 0.0)
        h.spin_for(0.5)
        sim["pose"] = None
        assert h.wait_result(record) == GoalStatus.STATUS_ABORTED
        assert 0.9 <= time.monotonic() - sim["last_odom"] <= 3.0
        h.assert_stopped()
    finally:
        h.close()


def test_stale_odometry_before_a_goal_is_waited_for(harness: ServerHarness) -> None:
    """Odometry that went quiet before the goal is a bounded wait, not an instant abort."""
    h = harness
    h.spin_for(0.3)
    h.pose = None
    h.spin_for(1.5)  # older than odom_timeout
    record = h.send_accepted(3.0, 0.0, 0.0)
    h.spin_for(1.5)
    assert record.result is None, "the goal must wait for fresh odometry"
    assert not [c for (_, c) in h.cmds if not is_zero(c)], "no motion on stale odometry"
    h.pose = (0.0, 0.0, 0.0)
    assert h.spin_until(lambda: len(record.feedback) >= 2, 5.0)
    assert h.spin_until(lambda: any(not is_zero(c) for (_, c) in h.cmds), 2.0)
    record.handle.cancel_goal_async()
    assert h.wait_result(record) == GoalStatus.STATUS_CANCELED


# --------------------------------------------------------------------------- time: paused clock


def _drive_then_freeze(h: ServerHarness, clock: ScriptedClock, goal: tuple[float, ...]) -> object:
    """Start a goal on a running sim clock, see it drive, then freeze the 'simulator'.

    Freezing stops ``/clock`` (its publisher stays) and the odometry together, as a SIGSTOP of
    the simulator does.

    Args:
        h: The harness (server on sim time).
        clock: The scripted clock, running.
        goal: (x, y, final_heading).

    Returns:
        The goal record, with the goal executing and the clock paused.
    """
    record = h.send_accepted(*goal)
    assert h.spin_until(lambda: len(record.feedback) >= 2, 10.0)
    assert h.spin_until(lambda: any(not is_zero(c) for c in h.cmds_after(0.0)), 5.0)
    assert not is_zero(h.cmds[-1][1]), "the goal drives before the pause"
    clock.pause()
    h.pose = None
    return record


def test_paused_clock_holds_the_goal_then_it_succeeds(
    ros_context: Context, capfd: pytest.CaptureFixture[str]
) -> None:
    """/clock paused 4 s of wall time mid-goal: hold (zero commands, feedback), then success.

    Then a second goal is canceled during a pause: the steady-clock watchdog honours it.
    ``capfd`` captures the server's log (rcutils writes to the process's stderr).
    """
    h = ServerHarness(ros_context, overrides={"use_sim_time": True})
    clock = ScriptedClock(h.node, rate=1.0)
    try:
        h.wait_ready()
        record = _drive_then_freeze(h, clock, (2.0, 0.0, 0.0))
        paused = time.monotonic()
        h.spin_for(4.0)
        resumed = time.monotonic()
        assert record.result is None, "a paused clock must not end the goal"
        # A control tick already under way when /clock stopped may still land just after it.
        during = h.cmds_after(paused + 0.2)
        assert during, "the server holds with zero commands"
        assert all(is_zero(c) for c in during), "no motion is commanded while the clock is paused"
        feedback = [t for (t, _) in record.feedback if t <= resumed]
        rate = len([t for t in feedback if t > paused]) / (resumed - paused)
        gaps = [b - a for a, b in zip(feedback, feedback[1:], strict=False) if b > paused]
        # 1-5 Hz on the wall clock while the sim clock is stopped (2 Hz configured). The gap bound
        # leaves room for this process (server and harness) being starved on a loaded machine.
        assert 1.0 <= rate <= 5.0 and max(gaps) < 2.0, (
            f"feedback during the pause: {rate:.2f} Hz, largest gap {max(gaps):.2f} s"
        )
        clock.resume()
        h.pose = (1.0, 0.0, 0.0)
        assert h.spin_until(lambda: any(not is_zero(c) for c in h.cmds_after(resumed)), 5.0)
        h.pose = (1.96, 0.0, 0.01)
        assert h.wait_result(record) == GoalStatus.STATUS_SUCCEEDED and record.result.result.success
        # A cancel during a pause is honoured by the watchdog.
        record = _drive_then_freeze(h, clock, (5.0, 0.0, 0.0))
        h.spin_for(1.5)
        assert record.result is None
        cancel = record.handle.cancel_goal_async()
        assert h.spin_until(lambda: cancel.done(), 5.0)
        asked = time.monotonic()
        h.wait_result(record)
        assert time.monotonic() - asked < 1.0, "cancel during a pause within the watchdog period"
        assert _status(record) == GoalStatus.STATUS_CANCELED
        h.assert_stopped()
    finally:
        h.close()
    log = capfd.readouterr().err
    assert "/clock has not advanced for" in log and "simulator paused, or starved" in log, log
    stops = [
        float(m) for m in re.findall(r"/clock is advancing again after ([\d.]+) s stopped", log)
    ]
    # The 4 s pause ended and was logged (on a loaded machine this process can also be starved
    # for more than odom_timeout: that is a real, shorter stop of the scripted clock).
    assert any(stop >= 3.5 for stop in stops), f"stops that ended: {stops}"


def test_clock_paused_beyond_clock_pause_timeout_aborts(
    ros_context: Context, capfd: pytest.CaptureFixture[str]
) -> None:
    """A pause longer than clock_pause_timeout aborts the goal with the 'paused' reason."""
    h = ServerHarness(ros_context, overrides={"use_sim_time": True, "clock_pause_timeout": 2.0})
    clock = ScriptedClock(h.node, rate=1.0)
    try:
        h.wait_ready()
        record = _drive_then_freeze(h, clock, (5.0, 0.0, 0.0))
        paused = time.monotonic()
        assert h.spin_until(lambda: record.result is not None, 10.0)
        aborted_after = time.monotonic() - paused
        assert _status(record) == GoalStatus.STATUS_ABORTED and not record.result.result.success
        # Measured from the last /clock message the server saw, on the wall clock.
        assert 2.0 <= aborted_after <= 3.5, f"aborted {aborted_after:.2f} s into the pause"
        h.assert_stopped()
    finally:
        h.close()
    log = capfd.readouterr().err
    assert "(> clock_pause_timeout=2 s) although it still has a publisher: the simulator is " in log
    assert "paused or starved" in log


def test_stale_odometry_while_the_clock_runs_aborts_after_odom_timeout(
    ros_context: Context, capfd: pytest.CaptureFixture[str]
) -> None:
    """Odometry that stops while /clock advances is the real fault: abort after odom_timeout."""
    h = ServerHarness(ros_context, overrides={"use_sim_time": True})
    ScriptedClock(h.node, rate=1.0)
    try:
        h.wait_ready()
        record = h.send_goal(5.0, 0.0, 0.0)
        assert h.spin_until(lambda: len(record.feedback) >= 2, 10.0)
        h.pose = None
        dropped = time.monotonic()
        h.wait_result(record)
        aborted_after = time.monotonic() - dropped
        assert _status(record) == GoalStatus.STATUS_ABORTED
        assert 0.9 <= aborted_after <= 3.0
        h.assert_stopped()
    finally:
        h.close()
    log = capfd.readouterr().err
    assert "odometry on '/odometry/filtered' is stale" in log and "odom_timeout=1 s" in log


def test_slow_clock_is_neither_a_pause_nor_a_fault(ros_context: Context) -> None:
    """A sim at 0.1x real time: the goal drives on, with feedback and commands on sim time.

    Control ticks are 500 ms of wall time apart there; the watchdog must not mistake that for
    a stopped clock (no holds, no wall-clock feedback on top of the sim-time schedule).
    """
    h = ServerHarness(ros_context, overrides={"use_sim_time": True})
    clock = ScriptedClock(h.node, rate=0.1)
    try:
        h.wait_ready()
        record = h.send_goal(5.0, 0.0, 0.0)
        assert h.spin_until(lambda: len(record.feedback) >= 1, 10.0)
        started, sim_started = time.monotonic(), clock.t
        # 0.6 s of sim time (6 s of wall time unless this process is starved).
        h.spin_until(lambda: clock.t - sim_started >= 0.6, 20.0)
        sim_elapsed = clock.t - sim_started
        assert sim_elapsed >= 0.6
        assert record.result is None
        cmds = h.cmds_after(started)
        assert cmds and all(c.twist.linear.x == pytest.approx(0.5) for c in cmds), "no holds"
        # 20 Hz of sim time (a tick or two of slack for the window edges and skipped ticks).
        assert 20.0 * sim_elapsed - 3 <= len(cmds) <= 20.0 * sim_elapsed + 2, len(cmds)
        feedback = [t for (t, _) in record.feedback if t > started]
        # 2 Hz of sim time over ~0.6 s of sim time, not 2 Hz of wall time. Only where this
        # process starved the scripted clock itself for more than CONTROL_STALL does the
        # watchdog rightly add feedback on the wall clock (2 Hz): allow for those real stops.
        stops = [b - a for a, b in zip(clock.published, clock.published[1:], strict=False)]
        allowance = sum(int(gap / 0.5) + 1 for gap in stops if gap > 0.2)
        assert 1 <= len(feedback) <= 2.0 * sim_elapsed + 2 + allowance, (
            len(feedback),
            sim_elapsed,
            allowance,
        )
        record.handle.cancel_goal_async()
        assert h.wait_result(record) == GoalStatus.STATUS_CANCELED
    finally:
        h.close()


# --------------------------------------------------------------------------- goals, parameters


def test_huge_heading_is_normalised_and_far_goals_are_rejected(
    harness: ServerHarness, capfd: pytest.CaptureFixture[str]
) -> None:
    """final_heading 1e300 is executed as its normalised angle; goals beyond 1e6 m are rejected."""
    h = harness
    for far in [(1.0e6 + 1.0, 0.0, 0.0), (0.0, -1.0e12, 0.0)]:
        record = h.send_goal(*far)
        assert h.spin_until(lambda r=record: r.answered, 5.0)
        assert not record.accepted, f"goal {far} must be rejected"
    heading = math.remainder(1.0e300, 2 * math.pi)
    h.pose = (0.0, 0.0, heading + 0.5)
    record = h.send_accepted(0.0, 0.0, 1.0e300)
    h.spin_for(0.5)
    turning = h.cmds_after(time.monotonic() - 0.3)
    # Phase 2 towards the normalised heading: w = clip(0.8 * -0.5, 1) = -0.4.
    assert turning and all(c.twist.angular.z == pytest.approx(-0.4) for c in turning)
    h.pose = (0.0, 0.0, heading + 0.01)
    assert h.wait_result(record) == GoalStatus.STATUS_SUCCEEDED
    log = capfd.readouterr().err
    assert f"(final_heading 1e+300 rad normalised to {heading!r} rad)" in log, log
    assert "is beyond max_goal_coordinate=1e+06 m" in log


def test_integer_parameters_stay_doubles(ros_context: Context) -> None:
    """goal_tolerance:=1 (an integer) from overrides, the command line or a set stays a double."""
    node = NavigateToGoalServer(
        context=ros_context,
        parameter_overrides=[Parameter("k_rho", value=1)],
        cli_args=["--ros-args", "-p", "goal_tolerance:=1", "-p", "clock_pause_timeout:=30"],
    )
    try:
        for name, value in (("k_rho", 1.0), ("goal_tolerance", 1.0), ("clock_pause_timeout", 30.0)):
            param = node.get_parameter(name)
            assert param.type_ is Parameter.Type.DOUBLE and param.value == value, name
        assert node.gains.goal_tolerance == 1.0 and node.gains.k_rho == 1.0
        results = node.set_parameters([Parameter("yaw_tolerance", value=2)])
        assert results[0].successful
        param = node.get_parameter("yaw_tolerance")
        assert param.type_ is Parameter.Type.DOUBLE and param.value == 2.0
        assert node.gains.yaw_tolerance == 2.0
        # Still validated after the conversion; the refused change leaves the double in force.
        results = node.set_parameters([Parameter("odom_timeout", value=0)])
        assert not results[0].successful and "odom_timeout" in results[0].reason
        assert node.get_parameter("odom_timeout").type_ is Parameter.Type.DOUBLE
    finally:
        node.destroy_node()


def test_watchdog_runs_only_while_a_goal_is_active(harness: ServerHarness) -> None:
    """The steady-clock watchdog exists while a goal is accepted or executing, not while idle."""
    server = harness.server
    assert server._guard.watchdog_timer is None, "an idle server runs no watchdog"
    record = harness.send_goal(1.0, 0.0, 0.0)
    assert harness.spin_until(lambda: record.answered, 5.0) and record.accepted
    watchdog = server._guard.watchdog_timer
    assert watchdog is not None and not watchdog.is_canceled(), "acceptance starts the watchdog"
    assert watchdog in list(server.timers)
    assert harness.spin_until(lambda: len(record.feedback) >= 1, 5.0)
    assert server._guard.watchdog_timer is watchdog
    harness.pose = (1.0, 0.0, 0.0)
    harness.wait_result(record)
    assert _status(record) == GoalStatus.STATUS_SUCCEEDED
    # The next watchdog tick (0.1 s steady) sees the idle server and stops the watchdog.
    assert harness.spin_until(lambda: server._guard.watchdog_timer is None, 2.0), "gone once idle"
    assert watchdog not in list(server.timers)
    second = harness.send_goal(1.0, 0.0, 0.0)  # where the robot is: it succeeds at once
    assert harness.spin_until(lambda: second.answered, 5.0) and second.accepted
    assert server._guard.watchdog_timer is not None, "the next goal starts it again"
    harness.wait_result(second)


def test_odometry_with_an_invalid_orientation_is_ignored(harness: ServerHarness) -> None:
    """A zero or non-finite quaternion keeps the last valid pose; the goal still succeeds on it."""
    record = harness.send_goal(0.5, 0.0, 0.0)
    assert harness.spin_until(lambda: record.answered, 5.0) and record.accepted
    assert harness.spin_until(lambda: len(record.feedback) >= 1, 5.0)
    harness.pose = None  # only the messages below reach the server (well within odom_timeout)
    harness.spin_for(0.1)
    for quaternion in [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, math.nan, 1.0), (0.0, math.inf, 0.0, 1.0)]:
        msg = make_odometry(0.5, 0.0, 0.0)
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = quaternion
        harness.odom_pub.publish(msg)
        harness.spin_for(0.05)
    assert not record.result, "no invalid odometry sample counts as reaching the goal"
    assert harness.server.pose == (0.0, 0.0, 0.0)
    harness.pose = (0.5, 0.0, 0.0)
    harness.wait_result(record)
    assert _status(record) == GoalStatus.STATUS_SUCCEEDED
