"""End to end on the headless Drake sim: sim, server and client as real processes.

The sim runs in lockstep with the server (``sim_drake.lockstep``: it waits at every 50 ms control
boundary for the server's command) as fast as the machine allows, with its default IMU (gyro bias
and noise on, heading held by the IMU's absolute yaw as on the real robot's EKF), so the final
ground-truth errors are held to the server's tolerances through the robot's own estimate, the
control loop runs at exactly 20 Hz of sim time, and a run is the same run on a quiet or a loaded
machine. The mission harness is ``devkit.gp2_mission``
(shared with ``make demo`` and the benchmark); the course workspace of the submission zip has
neither devkit nor the sim, and skips this module.
"""

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from action_msgs.msg import GoalStatus
from gp2_test_utils import ServerHarness, is_zero, python_module_cmd, sim_available
from rclpy.context import Context

if not sim_available():
    pytest.skip("sim_drake is not built", allow_module_level=True)
_NO_DEVKIT = "devkit (the repository's mission harness) is not importable: not part of the GP2 zip"
analysis = pytest.importorskip("devkit.gp2_mission.analysis", reason=_NO_DEVKIT)
harness = pytest.importorskip("devkit.gp2_mission.harness", reason=_NO_DEVKIT)
processes = pytest.importorskip("sim_drake.processes", reason="sim_drake is not built")


def test_three_goal_mission_on_the_sim(ros_env: dict[str, str], tmp_path: Path) -> None:
    """All goals succeed within tolerance of ground truth; totals, feedback and cmd_vel rates."""
    record = harness.run_mission(ros_env, tmp_path, timeout=150.0)
    assert record.client_rc == 0, record.client_log + record.server_log
    report = analysis.analyse(record)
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
    # Lockstep: every control tick of every goal, exactly 50 ms of sim time apart.
    assert report["cmd_vel"]["lost_ticks"] == 0, report["cmd_vel"]
    assert report["cmd_vel"]["p99_abs_period_error"] < 1e-6, report["cmd_vel"]
    assert report["cmd_vel"]["max_period"] == pytest.approx(0.05, abs=1e-6), report["cmd_vel"]
    for line in ("First odometry received", "[position]", "[orientation]", "Goal reached"):
        assert line in record.server_log


def _until_mission_end(record: object) -> dict[str, list[tuple[float, ...]]]:
    """The run's commands, odometry and ground truth up to the last goal's stop command.

    Samples are de-duplicated (the sim publishes the first boundary's odometry again while it
    waits for the server) and cut after the stop that ended the last goal: the server's
    shutdown command, later, comes at a wall-clock-dependent sim time.
    """
    moving = [t for t, v, w in record.cmds if v != 0.0 or w != 0.0]
    end = max(moving) + 0.05 + 1e-9
    return {
        name: sorted({s for s in getattr(record, name) if s[0] <= end})
        for name in ("cmds", "odometry", "ground_truth")
    }


def _first_difference(a: list[tuple[float, ...]], b: list[tuple[float, ...]]) -> str:
    """Where two sample lists part (for the assertion message)."""
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        if x != y:
            return f"sample {i}: {x} != {y}"
    return f"lengths {len(a)} != {len(b)}"


def test_the_mission_is_the_same_run_on_a_quiet_and_a_loaded_machine(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Lockstep: the same mission twice, the second time with both cores busy, bit for bit.

    Every command (stamp, v, w), odometry and ground-truth sample (stamp, x, y, yaw) up to the
    end of the last goal is equal, and so is each goal's travelled distance (its result).
    """
    quiet = harness.run_mission(ros_env, tmp_path / "quiet", timeout=150.0)
    load = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = harness.run_mission(ros_env, tmp_path / "loaded", timeout=300.0)
    finally:
        for proc in load:
            proc.kill()
            proc.wait()
    for record in (quiet, loaded):
        assert record.client_rc == 0, record.client_log + record.server_log
    a, b = _until_mission_end(quiet), _until_mission_end(loaded)
    for name in a:
        assert len(a[name]) > 1000, name
        assert a[name] == b[name], f"{name}: {_first_difference(a[name], b[name])}"
    distances = [
        [t["total_distance"] for t in analysis.result_totals(r.client_log)] for r in (quiet, loaded)
    ]
    assert len(distances[0]) == 3 and distances[0] == distances[1]


def test_ctrl_c_on_the_server_stops_the_robot(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """SIGINT to a server process mid-goal: zero command, goal ABORTED, clean exit status 0."""
    server = processes.start(
        python_module_cmd("group_gp2.scripts.main_navigate_to_goal_server"),
        tmp_path / "server.log",
        ros_env,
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
        processes.stop(server, timeout=10.0)
        h.close()
    log = (tmp_path / "server.log").read_text()
    assert "Interrupted (SIGINT): stopping the robot" in log and "Goal aborted" in log
    assert math.isfinite(record.result.result.elapsed_time)
