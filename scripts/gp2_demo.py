"""``make demo``: the GP2 mission on the headless Drake sim, with a plot and a JSON report.

Starts the simulator, the NavigateToGoal server (tolerances from the launch file's argument
defaults) and the client (``config/goals.yaml``, the file the launch file loads) with
``devkit.gp2_mission``, shows the
client's log as it runs, then writes ``gp2_mission.png`` (ground-truth and odometry paths, the
three goal markers red/green/blue with heading arrows, drawn from the recorded bag ``run.mcap``)
and ``report.json`` (per goal: totals, sim
and wall durations, final errors against ground truth and against odometry) to the output folder
printed at the end.

Usage::

    python scripts/gp2_demo.py [--real-time | --rtf 5.0 | --pacing realtime] [--no-imu-noise]
        [--out out/gp2_demo]

By default the sim runs in lockstep with the server (``sim_drake.lockstep``) as fast as the
machine allows: no control tick is lost and every run is the same. ``--real-time`` runs it free
at real time, as an operator demo (or Gazebo) would.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from devkit.gp2_mission import package_files
from devkit.gp2_mission.analysis import analyse
from devkit.gp2_mission.harness import isolated_env, run_mission
from devkit.gp2_mission.outputs import write_outputs
from devkit.gp2_mission.records import MissionRecord
from devkit.repo import REPO_DIR


def _print_summary(report: dict, record: MissionRecord) -> None:
    """Print the per-goal table of ``analyse``'s ``report`` and the control-rate line."""
    print("--- summary ---")
    print(
        f"{'goal':>4} {'status':>10} {'sim s':>7} {'wall s':>7} {'dist m':>7} {'gt path':>8} "
        f"{'gt pos err':>10} {'gt yaw err':>10} {'odom pos err':>12} {'odom yaw err':>12}"
    )
    for g in report["goals"]:
        print(
            f"{g['goal']:>4} {g['status']:>10} {g['sim_duration_s']:7.2f} "
            f"{g['wall_duration_s']:7.2f} {g.get('result_total_distance_m', float('nan')):7.2f} "
            f"{g['ground_truth_path_m']:8.2f} {g['final_position_error_m']:10.3f} "
            f"{g['final_yaw_error_rad']:10.3f} {g['odometry_final_position_error_m']:12.3f} "
            f"{g['odometry_final_yaw_error_rad']:12.3f}"
        )
    c = report["cmd_vel"]
    print(
        f"cmd_vel: {c['rate_hz']:.2f} Hz of sim time, p99 |period - 50 ms| = "
        f"{c['p99_abs_period_error'] * 1000:.1f} ms, {c['lost_ticks']} lost control tick(s); "
        f"client exit status {record.client_rc}; "
        f"wall time {record.wall_duration:.1f} s"
    )
    print(
        "(errors are m / rad; 'gt' = against the sim's ground truth, 'odom' = against "
        "odometry/filtered, which is all the controller sees; the gap between the two is the "
        "error of the robot's own estimate)"
    )


def _shown(installed: Path) -> Path:
    """An installed group_gp2 file as the source file it links to, relative to the checkout."""
    source = installed.resolve()
    return source.relative_to(REPO_DIR) if source.is_relative_to(REPO_DIR) else installed


def main() -> int:
    """Run the demo.

    Returns:
        0 when all three goals succeeded, 1 otherwise.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--real-time", action="store_true", help="free-running sim at real time (--rtf 1)"
    )
    parser.add_argument(
        "--pacing",
        choices=("lockstep", "realtime"),
        help="lockstep (default; --real-time: realtime): see the module docstring",
    )
    parser.add_argument(
        "--rtf",
        type=float,
        help="sim speed-up: lockstep's upper bound (default 0 = none), realtime's target "
        "(default 5)",
    )
    parser.add_argument(
        "--no-imu-noise", action="store_true", help="noise-free gyro (odometry = ground truth)"
    )
    parser.add_argument("--out", type=Path, default=REPO_DIR / "out" / "gp2_demo")
    args = parser.parse_args()
    pacing = args.pacing or ("realtime" if args.real_time else "lockstep")
    rtf = args.rtf if args.rtf is not None else (1.0 if args.real_time else 0.0)
    if pacing == "realtime" and rtf <= 0.0:
        rtf = 5.0

    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain_id, lock_fd = reserve_domain_id()
    env = isolated_env(domain_id)
    defaults = package_files.launch_defaults()
    print(
        f"GP2 demo: Drake sim {pacing}, "
        + (f"at most {rtf:g}x" if pacing == "lockstep" and rtf > 0 else "")
        + ("as fast as it goes" if pacing == "lockstep" and rtf <= 0 else "")
        + (f"at {rtf:g}x real time" if pacing == "realtime" else "")
        + f" (imu_noise={not args.no_imu_noise}), "
        f"ROS_DOMAIN_ID={domain_id}\n"
        f"  server tolerances: launch defaults of {_shown(package_files.launch_file())} "
        f"(goal_tolerance={defaults['goal_tolerance']}, "
        f"yaw_tolerance={defaults['yaw_tolerance']})\n"
        f"  client goals: {_shown(package_files.goals_file())}\n"
        "--- navigate_to_goal_client output ---",
        flush=True,
    )
    sim_args = ("imu_noise:=false",) if args.no_imu_noise else ()
    try:
        record = run_mission(
            env,
            args.out,
            rtf,
            timeout=max(150.0, 400.0 / rtf) if rtf > 0 else 150.0,
            echo=True,
            sim_args=sim_args,
            lockstep=pacing == "lockstep",
        )
    finally:
        os.close(lock_fd)
    report = analyse(record, float(defaults["goal_tolerance"]))
    report["settings"] = {
        "real_time_factor": rtf,
        "pacing": pacing,
        "imu_noise": not args.no_imu_noise,
        **{k: float(v) for k, v in defaults.items() if k != "use_sim_time"},
    }
    plotting = time.monotonic()
    png = write_outputs(record, report, args.out)
    plot_duration = time.monotonic() - plotting
    _print_summary(report, record)
    print(
        f"phases: bring-up {record.bringup_duration:.1f} s, goals {record.wall_duration:.1f} s, "
        f"plot {plot_duration:.1f} s"
    )
    print(f"Output folder: {args.out.resolve()}")
    print(
        f"  plot: {png.name}   report: report.json   bag: run.mcap (the recorded run)   "
        "logs: client.log server.log sim.log recorder.log"
    )
    return 0 if record.client_rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
