"""Benchmark of the GP2 mission on the Drake sim against the ideal control law.

Runs the three-goal mission (sim + server + client, see ``devkit.gp2_mission``) and prints
a table per goal: sim time, wall time, ground-truth path length, final position / yaw errors
(against ground truth and against odometry); the achieved control rate and its p99 period error
(cmd_vel header stamps, sim time); and the same mission computed with the ideal control law
(``group_gp2.controller``) on a perfect unicycle with the diff_drive_controller's acceleration and
speed limits, with the ratio measured / ideal.

Usage::

    python benchmarks/bench_gp2.py [--pacing lockstep|realtime] [--rtf R] [--no-imu-noise]

Lockstep (the default) runs as fast as it goes unless ``--rtf`` bounds it; realtime runs the
sim free at ``--rtf`` (default 5).

Numbers depend on machine load (the benchmark shares the CPU with whatever else runs).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from devkit.gp2_mission.analysis import analyse
from devkit.gp2_mission.harness import isolated_env, run_mission
from devkit.gp2_mission.package_files import launch_defaults, load_goals
from devkit.repo import REPO_DIR
from group_gp2.controller import CONTROL_RATE_HZ, Gains, Phase, compute_command

# diff_drive_controller limits of the ROSbot (DESIGN §3).
MAX_V, MAX_W = 1.0, 3.14
MAX_DV, MAX_DW = 1.0, 4.0
PHYSICS_DT = 0.004


@dataclass
class IdealGoal:
    """One goal of the ideal mission.

    Attributes:
        sim_time: Seconds from goal start to success.
        path_length: Metres travelled.
        final_pose: (x, y, yaw) at success.
    """

    sim_time: float
    path_length: float
    final_pose: tuple[float, float, float]


def _towards(current: float, target: float, max_step: float) -> float:
    """``current`` moved towards ``target`` by at most ``max_step`` (a rate limit)."""
    return current + max(-max_step, min(max_step, target - current))


def ideal_mission(
    goals: list[tuple[float, float, float]], gains: Gains, limit_s: float = 300.0
) -> list[IdealGoal]:
    """The control law at 20 Hz on a perfect unicycle with acceleration limits.

    Args:
        goals: ``(x, y, final_heading)`` in order.
        gains: Controller gains and tolerances.
        limit_s: Give up on a goal after this many seconds.

    Returns:
        Per-goal results.
    """
    x = y = yaw = v = w = 0.0
    out = []
    steps_per_tick = round(1.0 / CONTROL_RATE_HZ / PHYSICS_DT)
    for gx, gy, gh in goals:
        t = length = 0.0
        phase = Phase.POSITION
        cmd_v = cmd_w = 0.0
        tick = 0
        while t < limit_s:
            if tick % steps_per_tick == 0:
                cmd = compute_command(x, y, yaw, gx, gy, gh, gains, phase)
                phase = cmd.phase
                if cmd.reached:
                    break
                cmd_v, cmd_w = min(MAX_V, max(-MAX_V, cmd.v)), min(MAX_W, max(-MAX_W, cmd.w))
            v = _towards(v, cmd_v, MAX_DV * PHYSICS_DT)
            w = _towards(w, cmd_w, MAX_DW * PHYSICS_DT)
            x += v * math.cos(yaw) * PHYSICS_DT
            y += v * math.sin(yaw) * PHYSICS_DT
            yaw = math.atan2(math.sin(yaw + w * PHYSICS_DT), math.cos(yaw + w * PHYSICS_DT))
            length += abs(v) * PHYSICS_DT
            t += PHYSICS_DT
            tick += 1
        out.append(IdealGoal(t, length, (x, y, yaw)))
        # The robot brakes to a stop before the next goal (zero command on success).
        v = w = 0.0
    return out


def main() -> int:
    """Run the benchmark and print the table.

    Returns:
        0 when the mission succeeded.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pacing", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument(
        "--rtf", type=float, help="sim speed-up (lockstep: bound, default none; realtime: 5)"
    )
    parser.add_argument("--no-imu-noise", action="store_true", help="noise-free gyro")
    parser.add_argument("--out", type=Path, default=REPO_DIR / "out" / "bench_gp2")
    args = parser.parse_args()
    lockstep = args.pacing == "lockstep"
    if args.rtf is None:
        args.rtf = 0.0 if lockstep else 5.0
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain_id, lock_fd = reserve_domain_id()
    try:
        record = run_mission(
            isolated_env(domain_id),
            args.out,
            args.rtf,
            sim_args=("imu_noise:=false",) if args.no_imu_noise else (),
            lockstep=lockstep,
        )
    finally:
        os.close(lock_fd)
    defaults = launch_defaults()
    tolerance = float(defaults["goal_tolerance"])
    report = analyse(record, tolerance)
    gains = Gains(goal_tolerance=tolerance, yaw_tolerance=float(defaults["yaw_tolerance"]))
    ideal = ideal_mission(load_goals(), gains)
    load = os.getloadavg()
    print(
        f"GP2 benchmark: Drake sim {args.pacing} at {args.rtf:g}x (0 = as fast as it goes), "
        f"imu_noise={not args.no_imu_noise}, "
        f"client exit {record.client_rc}, wall {record.wall_duration:.1f} s, "
        f"load average {load[0]:.2f} on {os.cpu_count()} CPUs (shared machine)"
    )
    head = (
        f"{'goal':>4} {'sim s':>7} {'ideal s':>7} {'ratio':>6} {'wall s':>7} {'path m':>7} "
        f"{'ideal m':>7} {'ratio':>6} {'gt pos':>7} {'gt yaw':>7} {'odo pos':>7} {'odo yaw':>7}"
    )
    print(head)
    print("-" * len(head))
    for g, i in zip(report["goals"], ideal, strict=False):
        print(
            f"{g['goal']:>4} {g['sim_duration_s']:7.2f} {i.sim_time:7.2f} "
            f"{g['sim_duration_s'] / i.sim_time:6.2f} {g['wall_duration_s']:7.2f} "
            f"{g['ground_truth_path_m']:7.2f} {i.path_length:7.2f} "
            f"{g['ground_truth_path_m'] / i.path_length:6.2f} "
            f"{g['final_position_error_m']:7.3f} {g['final_yaw_error_rad']:7.3f} "
            f"{g['odometry_final_position_error_m']:7.3f} {g['odometry_final_yaw_error_rad']:7.3f}"
        )
    total_sim = sum(g["sim_duration_s"] for g in report["goals"])
    total_ideal = sum(i.sim_time for i in ideal)
    print(
        f" all {total_sim:7.2f} {total_ideal:7.2f} {total_sim / total_ideal:6.2f}   "
        "(errors: m / rad, 'gt' vs ground truth, 'odo' vs odometry/filtered)"
    )
    c = report["cmd_vel"]
    print(
        f"control rate: {c['rate_hz']:.2f} Hz of sim time over {c['count']} periods, "
        f"p99 |period - 50 ms| = {c['p99_abs_period_error'] * 1000:.1f} ms, "
        f"max period {c['max_period'] * 1000:.0f} ms, {c['lost_ticks']} lost control tick(s)"
    )
    fb = [
        f"goal {g['goal']}: {g['feedback_rate_phase1_hz']:.2f} / {g['feedback_rate_phase2_hz']:.2f}"
        for g in report["goals"]
    ]
    print("feedback rate phase 1 / phase 2 (Hz, sim time): " + "; ".join(fb))
    return 0 if record.client_rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
