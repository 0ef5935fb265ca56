"""End to end on the headless Drake sim: sim, server and client as real processes.

The sim runs at 5x real time with its default IMU (gyro bias and noise on, heading held by the
IMU's absolute yaw as on the real robot's EKF), so the final ground-truth errors are held to the
server's tolerances through the robot's own estimate.
"""

import importlib.util
import math
import signal
import sys
import time
from pathlib import Path

import pytest
from action_msgs.msg import GoalStatus
from gp2_test_utils import (
    REPO_DIR,
    ServerHarness,
    is_zero,
    python_module_cmd,
    sim_available,
    start_process,
    stop_process,
)
from rclpy.context import Context

_MISSION_SCRIPT = REPO_DIR / "scripts" / "gp2_sim_mission.py"
pytestmark = [
    pytest.mark.skipif(not sim_available(), reason="sim_drake is not built"),
    # The course workspace (the submission zip) has the package but not the repository's scripts.
    pytest.mark.skipif(
        not _MISSION_SCRIPT.exists(), reason=f"{_MISSION_SCRIPT} is not part of this checkout"
    ),
]


def _mission_module() -> object:
    """Import scripts/gp2_sim_mission.py (shared with make demo and the benchmark)."""
    spec = importlib.util.spec_from_file_location("gp2_sim_mission", _MISSION_SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["gp2_sim_mission"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_three_goal_mission_on_the_sim(ros_env: dict[str, str], tmp_path: Path) -> None:
    """All goals succeed within tolerance of ground truth; totals, feedback and cmd_vel rates.

    Args:
        ros_env: Environment for subprocesses on the test's domain.
        tmp_path: Per-test directory.
    """
    mission = _mission_module()
    record = mission.run_mission(ros_env, tmp_path, real_time_factor=5.0, timeout=150.0)
    assert record.client_rc == 0, record.client_log + record.server_log
    report = mission.analyse(record)
    assert [g["status"] for g in report["goals"]] == ["SUCCEEDED"] * 3
    assert "Mission complete. All 3 goals reached." in record.client_log
    for g in report["goals"]:
        assert g["final_position_error_m"] <= 0.10, g
        assert g["final_yaw_error_rad"] <= 0.05, g
        assert g["result_total_distance_m"] > 0.0 and g["result_elapsed_time_s"] > 0.0
        # total_distance within 5 % of the ground-truth path length.
        assert g["result_total_distance_m"] == pytest.approx(g["ground_truth_path_m"], rel=0.05)
        assert 1.0 <= g["feedback_rate_phase1_hz"] <= 5.0, g
        phase2 = [t for (t, gid, d) in record.feedback if d <= 0.10]
        if len(phase2) >= 3 and g["feedback_rate_phase2_hz"] > 0.0:
            assert 1.0 <= g["feedback_rate_phase2_hz"] <= 5.0, g
        # elapsed_time is wall-clock (the sim's achieved speed-up varies with machine load, so
        # compare with the wall time the recorder saw, not with sim time).
        assert g["result_elapsed_time_s"] == pytest.approx(g["wall_duration_s"], abs=0.5, rel=0.1)
    # Goals 2 and 3 turn ~0.65 rad in place, long enough to measure phase-2 feedback.
    assert all(1.0 <= g["feedback_rate_phase2_hz"] <= 5.0 for g in report["goals"][1:])
    # 20 Hz of sim time: the typical (median) period is 50 ms. At 5x on a shared 2-core machine
    # the process is sometimes starved for tens of ms of wall time and the rcl timer skips the
    # missed ticks (measured 18.5-19.9 Hz mean at load 3-5, 19.97 Hz at real time), so the
    # mean is only held to >= 16 Hz here; the wall-clock DDS test holds 20 Hz +- 5 %.
    periods = sorted(
        b - a for a, b in zip(record.cmd_stamps, record.cmd_stamps[1:], strict=False) if b > a
    )
    assert periods[len(periods) // 2] == pytest.approx(0.05, abs=0.002), report["cmd_vel"]
    assert 16.0 <= report["cmd_vel"]["rate_hz"] <= 20.5, report["cmd_vel"]
    for line in ("First odometry received", "[position]", "[orientation]", "Goal reached"):
        assert line in record.server_log


def test_ctrl_c_on_the_server_stops_the_robot(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """SIGINT to a server process mid-goal: zero command, goal ABORTED, clean exit status 0.

    Args:
        ros_context: The test's rclpy context.
        ros_env: Environment for subprocesses on the test's domain.
        tmp_path: Per-test directory.
    """
    server = start_process(
        python_module_cmd("group_gp2.scripts.main_navigate_to_goal_server"),
        ros_env,
        tmp_path / "server.log",
    )
    h = ServerHarness(ros_context, start_server=False)
    try:
        h.wait_ready()
        record = h.send_goal(5.0, 0.0, 0.0)
        assert h.spin_until(lambda: len(record.feedback) >= 2, 10.0)
        assert not is_zero(h.cmds[-1][1])
        server.send_signal(signal.SIGINT)
        interrupted = time.monotonic()
        assert h.spin_until(lambda: record.result is not None, 5.0)
        assert record.result.status == GoalStatus.STATUS_ABORTED
        assert not record.result.result.success
        h.spin_for(0.3)
        after = h.cmds_after(interrupted)
        assert after and is_zero(after[-1]), "the last command must be a stop"
        assert server.wait(10.0) == 0
    finally:
        stop_process(server)
        h.close()
    log = (tmp_path / "server.log").read_text()
    assert "Interrupted (SIGINT): stopping the robot" in log and "Goal aborted" in log
    assert math.isfinite(record.result.result.elapsed_time)
