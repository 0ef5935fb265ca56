"""End to end on the headless Drake sim: a simulator stopped with SIGSTOP mid-goal is a pause.

A paused or starved Gazebo looks like this to the GP2 server: ``/clock`` and odometry stop, the
publishers stay in the graph. The real sim process is stopped for 4 s of wall time in the middle
of a goal and then continued; the goal must hold still meanwhile and still succeed.
"""

import math
import os
import re
import signal
import time
from pathlib import Path

import pytest
from action_msgs.msg import GoalStatus
from gp2_test_utils import (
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

from group_gp2.controller import yaw_from_quaternion

pytestmark = pytest.mark.skipif(not sim_available(), reason="sim_drake is not built")

PAUSE_WALL_S = 4.0
"""How long the sim process is stopped (wall seconds)."""


def test_sigstop_of_the_sim_mid_goal_holds_and_the_goal_succeeds(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """SIGSTOP the sim 4 s mid-goal, SIGCONT: zero commands and feedback meanwhile, then success.

    Args:
        ros_context: The test's rclpy context.
        ros_env: Environment for subprocesses on the test's domain.
        tmp_path: Per-test directory.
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
    truth: list[tuple[float, float, float, float]] = []

    def on_truth(msg: Odometry) -> None:
        """Record ground truth (sim stamp, x, y, yaw).

        Args:
            msg: The sim's ground-truth odometry.
        """
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        truth.append((stamp, p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)))

    h.node.create_subscription(Odometry, "ground_truth/odom", on_truth, 10)
    stopped = False
    try:
        h.wait_ready(timeout=60.0)
        assert h.spin_until(lambda: len(truth) > 5, 30.0), "no ground truth from the sim"
        goal = (3.0, 0.0, 0.0)
        record = h.send_goal(*goal)
        assert h.spin_until(lambda: record.answered and record.accepted, 10.0)
        # Mid-goal: driving, about a third of the way.
        assert h.spin_until(
            lambda: bool(record.feedback) and record.feedback[-1][1].distance_remaining < 2.0,
            30.0,
        )
        assert not is_zero(h.cmds[-1][1]), "the robot drives before the pause"
        sim.send_signal(signal.SIGSTOP)
        stopped = True
        paused = time.monotonic()
        h.spin_for(PAUSE_WALL_S)
        resumed = time.monotonic()
        sim.send_signal(signal.SIGCONT)
        stopped = False
        assert record.result is None, "a paused sim must not end the goal"
        # A control tick already under way when the sim stopped may still land just after it.
        during = [c for (t, c) in h.cmds if paused + 0.3 < t <= resumed]
        assert during, "the server holds with zero commands"
        assert all(is_zero(c) for c in during), "no motion is commanded while the sim is stopped"
        feedback = [t for (t, _) in record.feedback if t <= resumed]
        gaps = [b - a for a, b in zip(feedback, feedback[1:], strict=False) if b > paused]
        assert gaps and max(gaps) < 1.0, f"feedback gap {max(gaps, default=0):.2f} s in the pause"
        assert h.spin_until(lambda: record.result is not None, 60.0), "goal did not finish"
        assert record.result.status == GoalStatus.STATUS_SUCCEEDED
        assert record.result.result.success
        h.spin_for(0.5)
        assert is_zero(h.cmds[-1][1])
        _, x, y, yaw = truth[-1]
        assert math.hypot(x - goal[0], y - goal[1]) <= 0.10, truth[-1]
        assert yaw_error(yaw, goal[2]) <= 0.05, truth[-1]
    finally:
        if stopped:
            os.kill(sim.pid, signal.SIGCONT)
        h.close()
        stop_process(server)
        stop_process(sim)
    log = (tmp_path / "server.log").read_text(encoding="utf-8")
    assert "/clock has not advanced for" in log and "simulator paused, or starved" in log, log
    stops = [
        float(m) for m in re.findall(r"/clock is advancing again after ([\d.]+) s stopped", log)
    ]
    assert len(stops) == 1 and stops[0] >= PAUSE_WALL_S - 0.5, f"one pause logged: {stops}"
    assert "Goal reached" in log, log
