"""The ``drake_sim`` node over real rclpy / Fast DDS: topics, rates, controller semantics, robots.

Every test starts the simulation as a subprocess on the test's own ROS domain (``ros_env``) and
observes it with a real node in ``ros_context``; the sim runs at 5× real time (the kinematics
checks at 1×, see ``STEADY``).
"""

import importlib.util
import itertools
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from devkit.testing.sim_drake_probe import Probe, at, ready_probe, running_sim

FAST = {"real_time_factor": 5.0}
# For checks of kinematics, not of the timeout: the probe's commands must never go stale. At 5x
# even a 2 s timeout was 0.4 s of wall time, and under the parallel suite (load 10 on 2 cores) a
# probe was starved that long and the robot braked mid-turn; at real time it has 2 s.
STEADY = {"real_time_factor": 1.0, "cmd_vel_timeout": 2.0}
CONFIG = Path(__file__).resolve().parents[1] / "config"


def test_straight_command_travels_two_metres_with_odometry_at_20_hz(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """0.5 m/s for ~4 s: 0.5 m/s × the sim time it moved ± 5 %, odometry within 5 %, 20 ± 1 Hz.

    The probe stops publishing 4 s of sim time after its first command by its own view of
    /clock; a probe starved on a loaded machine sends the stop later on the sim's clock (at 5x
    real time, 0.2 s of wall time is 1 s of sim time). So the time the robot drove is read from
    the ground truth (sim time), and the distance is checked against that time, not against the
    probe's 4 s.
    """
    with (
        running_sim(ros_env, tmp_path / "sim.log", STEADY),
        ready_probe(ros_context, [""]) as probe,
    ):
        start = probe.truth[""][-1]
        t0, _ = probe.drive({"": (0.5, 0.0)}, 4.0)
        probe.drive({"": (0.0, 0.0)}, 1.0)
        truth, odom = probe.truth[""][-1], probe.odom[""][-1]
        window = [s.t for s in probe.odom[""] if t0 <= s.t < t0 + 4.0]
        clock = [t for t in probe.clock_stamps if t0 <= t < t0 + 4.0]
        # Above half the speed: from the middle of the speed-up to the middle of the braking.
        fast = [s for s in probe.truth[""] if s.v > 0.25]
    travelled = math.hypot(truth.x - start.x, truth.y - start.y)
    drove = fast[-1].t - fast[0].t
    assert drove > 3.0
    assert all(s.v == pytest.approx(0.5, rel=0.02) for s in fast if 1.0 < s.t - fast[0].t < 3.0)
    # Speed-up and braking are the same ramp, so the distance is the commanded speed times the
    # time between their midpoints (to one 50 ms sample at each end, 2.5 % of 4 s).
    assert travelled == pytest.approx(0.5 * drove, rel=0.05)
    assert math.hypot(odom.x - truth.x, odom.y - truth.y) < 0.05 * travelled
    assert 19 <= len(window) / 4.0 <= 21
    assert all(abs(b - a - 0.05) < 1e-6 for a, b in zip(window, window[1:], strict=False))
    assert len(clock) / 4.0 == pytest.approx(100.0, rel=0.1)  # /clock at 100 Hz of sim time
    assert probe.frames[""] == ("odom", "base_link")


def test_spin_command_turns_at_the_commanded_rate_in_place(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """1.0 rad/s: ground-truth yaw rate within 5 % after the ramp, drift below 0.05 m."""
    with (
        running_sim(ros_env, tmp_path / "sim.log", STEADY),
        ready_probe(ros_context, [""]) as probe,
    ):
        start = probe.truth[""][-1]
        t0, _ = probe.drive({"": (0.0, 1.0)}, 3.0)
        samples = list(probe.truth[""])
    steady = [s for s in samples if t0 + 0.5 <= s.t <= t0 + 2.9]
    assert steady and all(abs(s.w - 1.0) < 0.05 for s in steady)
    first, last = at(samples, t0 + 1.0), at(samples, t0 + 2.5)
    turned = math.remainder(last.yaw - first.yaw, 2.0 * math.pi) + 0.0
    assert turned / (last.t - first.t) == pytest.approx(1.0, rel=0.05)
    assert max(math.hypot(s.x - start.x, s.y - start.y) for s in samples) < 0.05


def test_old_commands_ignored_acceleration_limited_and_stale_commands_brake(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Commands 1 s old do nothing; 0 → 0.5 m/s takes ≈ 0.5 s; silence brakes to 0 in 0.5 s."""
    # At real time: this test keeps the default 0.5 s command timeout, which at 5x would be
    # 0.1 s of wall time, and a probe starved that long (a parallel suite on 2 cores) lets the
    # robot brake before the checks below.
    with (
        running_sim(ros_env, tmp_path / "sim.log", {"real_time_factor": 1.0, "report_period": 0.2}),
        ready_probe(ros_context, [""]) as probe,
    ):
        probe.spin_until(lambda: probe.now >= 1.5, 10.0)  # room for stamps 1 s in the past
        probe.drive({"": (0.5, 0.0)}, 1.0, stamp_offset=-1.0)
        probe.wait_sim(0.2)
        still = probe.truth[""][-1]
        _, last = probe.drive({"": (0.5, 0.0)}, 2.0, zero_stamp=True)
        probe.wait_sim(1.5)
        samples = list(probe.truth[""])
    assert math.hypot(still.x, still.y) < 1e-9 and still.v == 0.0
    moving = [s for s in samples if s.v > 0.005]
    ramp = next(s.t for s in moving if s.v >= 0.49) - moving[0].t
    assert 0.4 <= ramp <= 0.65
    assert at(samples, last + 0.45).v > 0.45  # the last command is still fresh
    assert at(samples, last + 0.8).v < 0.45  # ignored after the 0.5 s timeout: braking
    assert abs(at(samples, last + 1.2).v) < 0.01  # stopped within 0.5 s of the timeout
    assert "arrived older than cmd_vel_timeout=0.5 s" in (tmp_path / "sim.log").read_text()


def test_a_backlogged_sim_applies_the_newest_command(ros_context: Context) -> None:
    """Ten commands queued while the sim is busy: its one next callback takes the newest.

    The sim runs in this process and is not spun while the burst is delivered, as when it is
    behind schedule and takes one callback per step.
    """
    from geometry_msgs.msg import TwistStamped
    from rclpy.qos import ReliabilityPolicy

    from sim_drake.node import DrakeSimNode

    sim = DrakeSimNode(context=ros_context)
    sender = Node("burst_sender", context=ros_context)
    pub = sender.create_publisher(
        TwistStamped, "/cmd_vel", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    try:
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "the sim's cmd_vel subscription never matched"
            time.sleep(0.05)
        for k in range(1, 11):
            msg = TwistStamped()
            msg.twist.linear.x = 0.05 * k
            pub.publish(msg)
        time.sleep(0.5)  # DDS delivers into the reader's queue without any spinning
        executor.spin_once(timeout_sec=2.0)
        v, _, stamp = sim.commands[0]
    finally:
        executor.shutdown()
        sender.destroy_node()
        sim.destroy_node()
    assert v == pytest.approx(0.5) and math.isfinite(stamp)


def test_several_robots_are_independent_in_their_namespaces(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Three namespaced robots: one drives, one spins, one stays; each odom starts at its pose."""
    namespaces = ["/robot1", "/robot2", "/robot3"]
    params = {**STEADY, "robots_file": str(CONFIG / "three_robots.yaml")}
    tf_received: list[object] = []
    with running_sim(ros_env, tmp_path / "sim.log", params):
        probe = Probe(ros_context, namespaces)
        if importlib.util.find_spec("tf2_msgs") is not None:
            from tf2_msgs.msg import TFMessage

            probe.create_subscription(TFMessage, "/robot1/tf", tf_received.append, 10)
        try:
            probe.wait_ready()
            begin = {ns: probe.truth[ns][-1] for ns in namespaces}
            probe.drive({"/robot1": (0.5, 0.0), "/robot2": (0.0, 1.0)}, 2.0)
            end = {ns: probe.truth[ns][-1] for ns in namespaces}
            odom = {ns: probe.odom[ns][-1] for ns in namespaces}
            spin = [s.yaw for s in probe.truth["/robot2"] if s.t >= begin["/robot2"].t]
        finally:
            probe.close()
    # The turn, unwrapped sample by sample: a starved probe publishes for longer than 2 s of sim
    # time (the command is held for cmd_vel_timeout), and past pi the end yaw alone wraps.
    turned = sum(math.remainder(b - a, 2.0 * math.pi) for a, b in itertools.pairwise(spin))
    assert (begin["/robot2"].x, begin["/robot2"].y) == (0.0, 2.0)
    assert end["/robot1"].x - begin["/robot1"].x > 0.7 and abs(end["/robot1"].y) < 1e-6
    assert math.hypot(end["/robot2"].x, end["/robot2"].y - 2.0) < 0.05
    assert turned > 1.0
    assert (end["/robot3"].x, end["/robot3"].y, end["/robot3"].v) == (0.0, -2.0, 0.0)
    for ns in namespaces:
        assert math.hypot(odom[ns].x - end[ns].x, odom[ns].y - end[ns].y) < 0.05
    if importlib.util.find_spec("tf2_msgs") is not None:
        transform = tf_received[-1].transforms[0]
        assert (transform.header.frame_id, transform.child_frame_id) == ("odom", "base_link")


def paced_factor(clocks: list[tuple[float, float]], wall_a: float, wall_b: float) -> float:
    """Sim seconds per wall second between two wall times, from /clock arrivals.

    A starved subscriber receives a message late, never early: in the second before each end
    the message with the least delay is the one whose arrival is earliest for its sim time, and
    the factor between those two is what the sim achieved, not the subscriber's jitter. The
    subscription keeps the newest message only, so that a backlog cannot build up.

    Args:
        clocks: ``(wall arrival, sim time)`` of every /clock message received.
        wall_a: Start of the window (monotonic s).
        wall_b: End of the window.

    Returns:
        The factor.
    """
    first = [c for c in clocks if wall_a - 1.0 <= c[0] <= wall_a]
    last = [c for c in clocks if wall_b - 1.0 <= c[0] <= wall_b]
    rough = (last[-1][1] - first[0][1]) / (last[-1][0] - first[0][0])
    a = min(first, key=lambda c: c[0] - c[1] / rough)
    b = min(last, key=lambda c: c[0] - c[1] / rough)
    return (b[1] - a[1]) / (b[0] - a[0])


def test_console_script_reports_the_achieved_real_time_factor(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """The installed ``drake_sim`` runs paced and reports the factor it really achieves.

    The report is checked against the probe's own measurement (sim time on /clock over wall
    time, :func:`paced_factor`), so the test holds on a loaded machine, where the sim may run
    slower than the target and the probe may be starved.
    """
    from ament_index_python.packages import get_package_prefix

    script = Path(get_package_prefix("sim_drake")) / "lib" / "sim_drake" / "drake_sim"
    assert script.is_file()
    reports: list[tuple[float, float, float]] = []  # (wall, sim now, reported factor)
    clocks: list[tuple[float, float]] = []  # (wall, sim time) of every /clock message
    params = {**FAST, "report_period": 1.0}
    with running_sim(ros_env, tmp_path / "sim.log", params, command=[str(script)]):
        probe = Probe(ros_context, [""])
        probe.create_subscription(
            Float64,
            "/drake_sim/real_time_factor",
            lambda m: reports.append((time.monotonic(), probe.now, m.data)),
            QoSProfile(depth=10),
        )
        probe.create_subscription(
            Clock, "/clock",
            lambda m: clocks.append((time.monotonic(), m.clock.sec + 1e-9 * m.clock.nanosec)),
            QoSProfile(depth=1),  # the newest only: no backlog of a starved probe
        )  # fmt: skip
        try:
            probe.wait_ready()
            # Ten reports: an 8 s window to compare them over.
            probe.spin_until(lambda: len(reports) >= 10, 40.0)
        finally:
            probe.close()
    measured = paced_factor(clocks, reports[1][0], reports[-1][0])
    reported = sum(r for _, _, r in reports[2:]) / len(reports[2:])
    assert measured <= 1.05 * 5.0  # never faster than the target
    assert reported == pytest.approx(measured, rel=0.15)
    assert "achieved real-time factor" in (tmp_path / "sim.log").read_text()


def test_unknown_model_parameter_is_a_startup_error(ros_env: dict[str, str]) -> None:
    """``model`` other than reduced/multibody: exit status 1 and a fatal log saying so."""
    result = subprocess.run(
        [sys.executable, "-m", "sim_drake.node", "--ros-args", "-p", "model:=gazebo"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert "model must be 'reduced' or 'multibody', not 'gazebo'" in result.stdout + result.stderr


def test_bad_robots_file_stops_the_sim_with_a_clear_error(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """A bad entry: exit status 1 and a fatal log naming the file, the robot entry and the field."""
    robots = tmp_path / "bad_robots.yaml"
    robots.write_text(
        "robots:\n  - {name: robot1, namespace: /robot1}\n"
        "  - {name: robot2, namespace: /robot2, start: {x: fast}}\n",
        encoding="utf-8",
    )
    start = time.monotonic()
    result = subprocess.run(
        [sys.executable, "-m", "sim_drake.node", "--ros-args", "-p", f"robots_file:={robots}"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert time.monotonic() - start < 30
    output = result.stdout + result.stderr
    assert f"robots file '{robots}'" in output
    assert "robots[1] (name 'robot2'): field 'start.x'" in output
