"""Fleet benchmark: 1, 5, 10, 20 robots running one mission together with `fleet run`.

For each fleet size it writes a mission (robots on a 1 m grid, each with two short goals), runs
``fleet run`` (Drake sim + one process hosting every GP2 server + the runner) on a private ROS
domain and observes ``/clock`` and every robot's ``cmd_vel`` from this process. It prints:

- achieved real-time factor: sim seconds per wall second while robots were driving;
- control rate per robot: ``cmd_vel`` messages per sim second while its goals ran (target 20 Hz);
- p99 period error per robot: 99th percentile of ``|stamp_k - stamp_{k-1} - 50 ms|`` (sim time)
  over consecutive commands within each goal (the zero command a terminal transition publishes in
  the same tick as the last control command is not counted as a period);
- mission wall time: from the first goal sent to the mission's end (report timestamps).

Per-robot numbers are summarised as min / median / max over the robots (``--per-robot`` lists
them all). The machine is shared (2 cores, other test runs in parallel): numbers vary run to run.

Usage: ``source scripts/env.sh && python benchmarks/bench_fleet.py [--sizes 1 5 10 20] [--rtf 1]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _mission(path: Path, n: int) -> Path:
    """Write an n-robot mission: robot i at (0, i), goals (2, i, 0) then (2, i + 0.5, pi/2)."""
    robots = [
        {"name": f"robot{i + 1}", "namespace": f"/robot{i + 1}", "start": {"x": 0.0, "y": float(i)}}
        for i in range(n)
    ]
    goals = {
        f"robot{i + 1}": [
            {"x": 2.0, "y": float(i), "final_heading": 0.0},
            {"x": 2.0, "y": i + 0.5, "final_heading": 1.5707963},
        ]
        for i in range(n)
    }
    doc = {"name": f"bench{n}", "defaults": {"timeout": 120.0, "on_failure": "continue"}}
    doc.update(robots=robots, goals=goals)
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def _observe(n: int, domain: int, stop: threading.Event, out: dict) -> None:
    """Record /clock (with wall time) and every robot's cmd_vel stamps until ``stop`` is set.

    Args:
        n: Number of robots.
        domain: ROS domain id.
        stop: Set to end observing.
        out: Filled with ``clock`` [(wall, sim)] and ``cmds`` {ns: [(stamp, v, w)]}.
    """
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_fleet_observer", context=context)
    out["clock"], out["cmds"] = [], {f"/robot{i + 1}": [] for i in range(n)}

    def on_clock(msg: Clock) -> None:
        """Record a clock tick with its wall time."""
        out["clock"].append((time.time(), msg.clock.sec + 1e-9 * msg.clock.nanosec))

    node.create_subscription(Clock, "/clock", on_clock, 10)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    for ns, samples in out["cmds"].items():

        def on_cmd(msg: TwistStamped, samples: list = samples) -> None:
            """Append the command's (stamp, v, w) to this robot's ``samples``."""
            s = msg.header.stamp
            samples.append((s.sec + 1e-9 * s.nanosec, msg.twist.linear.x, msg.twist.angular.z))

        node.create_subscription(TwistStamped, f"{ns}/cmd_vel", on_cmd, qos)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _run(n: int, rtf: float, work: Path, domain: int, server_procs: int) -> dict:
    """Run the n-robot mission and compute the metrics.

    Args:
        n: Number of robots.
        rtf: Target real-time factor.
        work: Scratch folder.
        domain: ROS domain id.
        server_procs: Server host processes (0 = fleet run's default).

    Returns:
        Metrics: exit, rtf, rates, p99 errors, wall time.
    """
    from fleet.report import load_report

    mission = _mission(work / f"bench{n}.yaml", n)
    out_dir = work / f"out{n}"
    stop, data = threading.Event(), {}
    observer = threading.Thread(target=_observe, args=(n, domain, stop, data), daemon=True)
    observer.start()
    time.sleep(1.0)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "fleet.cli", "run", str(mission), "--out", str(out_dir)]
    cmd += ["--rtf", str(rtf), "--no-view", "--timeout", "600", "--server-timeout", "120"]
    cmd += ["--server-processes", str(server_procs)]
    with open(work / f"fleet{n}.log", "wb") as log:
        code = subprocess.call(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
    stop.set()
    observer.join(10)
    report = load_report(out_dir / "report.json")
    t0 = min(g.started_at for g in report.goals)
    t1 = max(g.finished_at for g in report.goals)
    clock = [(w, s) for w, s in data["clock"] if t0 <= w <= t1]
    achieved = (clock[-1][1] - clock[0][1]) / (clock[-1][0] - clock[0][0]) if len(clock) > 1 else 0
    rates, p99s = {}, {}
    for rec in report.robots:
        stamps_all = sorted(s for s, _, _ in data["cmds"][rec.namespace])
        periods, active = [], 0.0
        for g in report.robot_goals(rec.name):  # per goal: the server is idle between goals
            st = np.array([s for s in stamps_all if g.started_ros <= s <= g.finished_ros])
            if len(st) < 3:
                continue
            diffs = np.diff(st)
            # A terminal transition publishes its zero command in the same tick as the last
            # control command (same stamp): not a control period.
            periods.extend(diffs[diffs > 1e-3])
            active += st[-1] - st[0]
        rates[rec.name] = len(periods) / active if active else 0.0
        errors = np.abs(np.array(periods) - 0.05)
        p99s[rec.name] = float(np.percentile(errors, 99)) * 1e3 if len(errors) else float("nan")
    ok = sum(g.outcome.value == "succeeded" for g in report.goals)
    return {
        "n": n, "exit": code, "ok": f"{ok}/{len(report.goals)}", "rtf": achieved,
        "rates": rates, "p99": p99s, "wall": t1 - t0,
    }  # fmt: skip


def _spread(values: list[float], fmt: str) -> str:
    """``min / median / max`` of ``values``, each formatted with ``fmt``."""
    return " / ".join(format(v, fmt) for v in (min(values), statistics.median(values), max(values)))


def main() -> int:
    """Run the benchmark and print the table.

    Returns:
        0 when every mission succeeded.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 5, 10, 20])
    parser.add_argument("--rtf", type=float, default=1.0, help="target real-time factor")
    parser.add_argument(
        "--domain", type=int, help="ROS domain id (default: one reserved like the tests' own)"
    )
    parser.add_argument("--per-robot", action="store_true", help="print every robot's numbers")
    parser.add_argument("--keep", help="keep missions, logs and reports in this folder")
    parser.add_argument(
        "--server-processes", type=int, default=0, help="server hosts (0: one per 5 robots)"
    )
    args = parser.parse_args()
    results = []
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain, lock_fd = (args.domain, None) if args.domain is not None else reserve_domain_id()
    print(f"ROS_DOMAIN_ID={domain}", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_fleet_") as tmp:
        work = Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        for n in args.sizes:
            print(f"running {n} robot(s) at target real-time factor {args.rtf} ...", flush=True)
            results.append(_run(n, args.rtf, work, domain, args.server_processes))
    if lock_fd is not None:
        os.close(lock_fd)
    hosts = args.server_processes or "1 per 5 robots"
    print(f"\nfleet benchmark, target RTF {args.rtf}, server processes: {hosts} (shared 2 cores)")
    header = (
        f"{'robots':>6} {'goals ok':>9} {'achieved RTF':>12} {'control rate Hz min/med/max':>28}"
        f" {'p99 period err ms min/med/max':>30} {'mission wall s':>14}"
    )
    print(header)
    print("-" * len(header))
    for r in results:
        rates, p99 = list(r["rates"].values()), list(r["p99"].values())
        print(
            f"{r['n']:>6} {r['ok']:>9} {r['rtf']:>12.2f} {_spread(rates, '.2f'):>28}"
            f" {_spread(p99, '.1f'):>30} {r['wall']:>14.1f}"
        )
        if args.per_robot:
            for name in r["rates"]:
                print(
                    f"{'':>6} {name:>9} rate {r['rates'][name]:.2f} Hz, p99 {r['p99'][name]:.1f} ms"
                )
    return 0 if all(r["exit"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
