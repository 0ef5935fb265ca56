"""End to end on the headless Drake sim: a process stopped with SIGSTOP mid-goal is a pause.

A paused or starved Gazebo looks like this to the GP2 server: ``/clock`` and odometry stop, the
publishers stay in the graph. A starved server process (a loaded machine) wakes up to a backlog
of old ``/clock`` and odometry messages. Both are stood in for by stopping the real process for a
few seconds of wall time in the middle of a goal and then continuing it: the goal must not be
aborted, and it must still succeed.
"""

import math
import os
import re
import signal
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from action_msgs.msg import GoalStatus
from gp2_test_utils import (
    ObservedGoal,
    ServerHarness,
    is_zero,
    python_module_cmd,
    sim_available,
    start_process,
    stop_process,
    yaw_error,
)
from nav_msgs.msg import Odometry
from rclpy.context import Context

from group_gp2.quaternion import yaw_from_quaternion

pytestmark = pytest.mark.skipif(not sim_available(), reason="sim_drake is not built")

GOAL = (3.0, 0.0, 0.0)
"""The goal driven in both tests (about 10 s of sim time, 5 s of wall time at 2x)."""

ADVANCING_AGAIN = re.compile(r"/clock is advancing again after ([\d.]+) s stopped")
"""The server's log line when /clock resumes after a stop."""


@dataclass
class Bringup:
    """The sim and server processes and the test's harness node.

    Attributes:
        sim: The ``sim_drake`` process (2x real time).
        server: The GP2 server process on sim time.
        harness: Sends the goal and records commands and feedback.
        truth: Ground truth ``(sim stamp, x, y, yaw)``.
        server_log: The server's output file.
    """

    sim: subprocess.Popen
    server: subprocess.Popen
    harness: ServerHarness
    server_log: Path
    truth: list[tuple[float, float, float, float]] = field(default_factory=list)

    def on_truth(self, msg: Odometry) -> None:
        """Record a ground-truth sample."""
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.truth.append((stamp, p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)))

    def start_goal(self) -> ObservedGoal:
        """Send GOAL and wait until the robot is about a third of the way, driving."""
        h = self.harness
        record = h.send_goal(*GOAL)
        assert h.spin_until(lambda: record.answered and record.accepted, 10.0)
        assert h.spin_until(
            lambda: bool(record.feedback) and record.feedback[-1][1].distance_remaining < 2.0,
            30.0,
        )
        assert not is_zero(h.cmds[-1][1]), "the robot drives before the pause"
        return record

    def assert_succeeded(self, record: ObservedGoal) -> None:
        """Wait for the result: SUCCEEDED, stopped, at the goal by ground truth."""
        h = self.harness
        assert h.spin_until(lambda: record.result is not None, 60.0), "goal did not finish"
        assert record.result.status == GoalStatus.STATUS_SUCCEEDED, self.server_log.read_text()
        assert record.result.result.success
        h.spin_for(0.5)
        assert is_zero(h.cmds[-1][1])
        _, x, y, yaw = self.truth[-1]
        assert math.hypot(x - GOAL[0], y - GOAL[1]) <= 0.10, self.truth[-1]
        assert yaw_error(yaw, GOAL[2]) <= 0.05, self.truth[-1]


@pytest.fixture
def bringup(ros_context: Context, ros_env: dict[str, str], tmp_path: Path) -> Iterator[Bringup]:
    """Start the sim (2x) and the server (use_sim_time) as processes, and a harness.

    Args:
        ros_context: The test's rclpy context.
        ros_env: Environment for subprocesses on the test's domain.
        tmp_path: Per-test directory.

    Yields:
        The bring-up, ready for a goal; every process is continued and stopped afterwards.
    """
    sim = start_process(
        python_module_cmd("sim_drake.node", "-p", "real_time_factor:=2.0"),
        ros_env,
        tmp_path / "sim.log",
    )
    server = start_process(
        python_module_cmd(
            "group_gp2.scripts.main_navigate_to_goal_server", "-p", "use_sim_time:=true"
        ),
        ros_env,
        tmp_path / "server.log",
    )
    h = ServerHarness(ros_context, start_server=False)
    h.pose = None  # the sim publishes the odometry
    b = Bringup(sim, server, h, tmp_path / "server.log")
    h.node.create_subscription(Odometry, "ground_truth/odom", b.on_truth, 10)
    try:
        h.wait_ready(timeout=60.0)
        assert h.spin_until(lambda: len(b.truth) > 5, 30.0), "no ground truth from the sim"
        yield b
    finally:
        for proc in (sim, server):
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGCONT)  # a stopped process cannot handle SIGINT
        h.close()
        stop_process(server)
        stop_process(sim)


def _stop_for(b: Bringup, proc: subprocess.Popen, seconds: float) -> tuple[float, float]:
    """SIGSTOP a process, keep the harness spinning, SIGCONT it.

    Returns:
        Wall (monotonic) times of the stop and of the continue.
    """
    proc.send_signal(signal.SIGSTOP)
    stopped = time.monotonic()
    b.harness.spin_for(seconds)
    resumed = time.monotonic()
    proc.send_signal(signal.SIGCONT)
    return stopped, resumed


def test_sigstop_of_the_sim_mid_goal_holds_and_the_goal_succeeds(bringup: Bringup) -> None:
    """SIGSTOP the sim 4 s mid-goal, SIGCONT: zero commands and feedback meanwhile, then success."""
    b, h = bringup, bringup.harness
    record = b.start_goal()
    paused, resumed = _stop_for(b, b.sim, 4.0)
    assert record.result is None, "a paused sim must not end the goal"
    # A control tick already under way when the sim stopped may still land just after it.
    during = [c for (t, c) in h.cmds if paused + 0.3 < t <= resumed]
    assert during, "the server holds with zero commands"
    assert all(is_zero(c) for c in during), "no motion is commanded while the sim is stopped"
    feedback = [t for (t, _) in record.feedback if t <= resumed]
    rate = len([t for t in feedback if t > paused]) / (resumed - paused)
    gaps = [b - a for a, b in zip(feedback, feedback[1:], strict=False) if b > paused]
    # 1-5 Hz on the wall clock while the sim is stopped (2 Hz configured); the gap bound leaves
    # room for the server or this process being starved on a loaded machine.
    assert 1.0 <= rate <= 5.0 and gaps and max(gaps) < 2.0, (
        f"feedback in the pause: {rate:.2f} Hz, largest gap {max(gaps, default=0):.2f} s"
    )
    b.assert_succeeded(record)
    log = b.server_log.read_text(encoding="utf-8")
    assert "/clock has not advanced for" in log and "simulator paused, or starved" in log, log
    stops = [float(m) for m in ADVANCING_AGAIN.findall(log)]
    # The pause is logged when it ends (a loaded machine can add shorter real stops of the sim).
    assert any(stop >= 3.5 for stop in stops), f"stops logged: {stops}"


def test_sigstop_of_the_server_mid_goal_is_not_an_abort(bringup: Bringup) -> None:
    """A server process starved 3 s mid-goal (SIGSTOP) wakes to old messages and carries on.

    This is what a loaded machine does to the server: when it runs again its steady-clock
    watchdog sees no /clock and no odometry for 3 s before the backlog is read. The sim meanwhile
    brakes the robot (cmd_vel_timeout); the goal resumes and succeeds.
    """
    b = bringup
    record = b.start_goal()
    _stop_for(b, b.server, 3.0)
    b.assert_succeeded(record)
    assert "Goal aborted" not in b.server_log.read_text(encoding="utf-8")
