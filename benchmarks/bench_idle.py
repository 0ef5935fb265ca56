"""Idle-server benchmark: CPU share of idle GP2 servers hosted in one ``fleet.ros.servers`` process.

For each size N it starts the Drake sim with N robots at real-time factor 1 (it publishes
``/clock`` and every robot's odometry, as in a fleet run) and one ``python -m fleet.ros.servers``
process hosting N GP2 server nodes with ``use_sim_time``, no goal sent. After a warm-up it reads
``utime + stime`` of both processes from ``/proc/PID/stat`` at the start and the end of a fixed
wall window and prints, per N: CPU of the server host (fraction of one core), the share per idle
server (host CPU / N), the sim's CPU, and the 1-minute load average at the end of the window.

``--clock-hz`` is the sim's ``/clock`` publication rate: 20 (default) as ``fleet run`` starts it
(only at the control boundaries, ``fleet.ros.bringup.CLOCK_PUBLISH_RATE``), 100 as the sim's own
default. ``--variant plain`` hosts the servers as before issue 13 (``fleet servers --plain``: one
``/clock`` subscription per node, the type-description service on); the default ``lean`` is how
``fleet run`` hosts them now. Both variants run the same server node code.

Usage: ``source scripts/env.sh && python benchmarks/bench_idle.py [--sizes 1 5 20]
[--variant lean plain] [--clock-hz 20 100] [--window 15] [--warmup 5]``
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import yaml

from sim_drake import processes
from sim_drake.domain import reserve_domain_id

TICKS = os.sysconf("SC_CLK_TCK")
"""Clock ticks per second of ``/proc/PID/stat`` times."""


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds used so far by process ``pid`` (its threads included)."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # fields 14 and 15 of proc(5)


def _robots_file(path: Path, n: int) -> Path:
    """Write the sim's robots file: robot i at (0, i)."""
    robots = [
        {"name": f"robot{i + 1}", "namespace": f"/robot{i + 1}", "start": {"x": 0.0, "y": float(i)}}
        for i in range(n)
    ]
    path.write_text(yaml.safe_dump({"robots": robots}, sort_keys=False), encoding="utf-8")
    return path


def _ready(log: Path, n: int) -> bool:
    """True once the host's log shows every server's ready line."""
    return log.exists() and log.read_text(errors="replace").count("server ready") >= n


def _measure(
    n: int, variant: str, clock_hz: float, work: Path, env: dict, warmup: float, window: float
) -> dict:
    """Run the sim and one host of ``n`` idle servers; measure both over ``window`` wall s."""
    sim_cmd = [sys.executable, "-m", "sim_drake.node", "--ros-args"]
    sim_cmd += ["-p", f"robots_file:={_robots_file(work / f'robots{n}.yaml', n)}"]
    sim_cmd += ["-p", "real_time_factor:=1.0", "-p", f"clock_publish_rate:={clock_hz}"]
    host_cmd = [sys.executable, "-m", "fleet.ros.servers", *[f"/robot{i + 1}" for i in range(n)]]
    if variant == "plain":
        host_cmd.append("--plain")
    host_log = work / f"servers{n}_{variant}.log"
    sim = processes.start(sim_cmd, work / f"sim{n}_{variant}.log", env)
    host = processes.start(host_cmd, host_log, env)
    try:
        deadline = time.monotonic() + 60.0 + n
        while not _ready(host_log, n):
            if host.poll() is not None or sim.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"bring-up of {n} servers failed; see {work}")
            time.sleep(0.2)
        time.sleep(warmup)
        wall0, host0, sim0 = time.monotonic(), _cpu_seconds(host.pid), _cpu_seconds(sim.pid)
        time.sleep(window)
        wall1, host1, sim1 = time.monotonic(), _cpu_seconds(host.pid), _cpu_seconds(sim.pid)
        load = os.getloadavg()[0]
    finally:
        processes.stop([host, sim])
    span = wall1 - wall0
    return {
        "n": n, "variant": variant, "clock": clock_hz, "host": (host1 - host0) / span,
        "sim": (sim1 - sim0) / span, "load": load,
    }  # fmt: skip


def main() -> int:
    """Run the benchmark and print the table.

    Returns:
        0 (the numbers are the result).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 5, 20])
    parser.add_argument("--variant", nargs="+", choices=["lean", "plain"], default=["lean"])
    parser.add_argument(
        "--clock-hz", type=float, nargs="+", default=[20.0], help="/clock rates (Hz): 20, 100"
    )
    parser.add_argument("--warmup", type=float, default=5.0, help="wall s after bring-up")
    parser.add_argument("--window", type=float, default=15.0, help="measured wall s")
    parser.add_argument("--keep", help="keep robots files and logs in this folder")
    args = parser.parse_args()
    domain, lock_fd = reserve_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    print(f"ROS_DOMAIN_ID={domain}", flush=True)
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_idle_") as tmp:
        work = Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        for n in args.sizes:
            for variant in args.variant:
                for hz in args.clock_hz:
                    print(f"{n} idle server(s), {variant} host, /clock {hz:g} Hz ...", flush=True)
                    results.append(
                        _measure(n, variant, hz, work, env, args.warmup, args.window)
                    )
    os.close(lock_fd)
    window = f"{args.window:.0f} s window"
    print(f"\nidle GP2 servers next to the sim at RTF 1, {window} (2 cores shared)")
    columns = (
        "servers", "host", "/clock Hz", "host CPU core", "per server core", "sim CPU core",
        "load 1 min",
    )  # fmt: skip
    rows = [
        (r["n"], r["variant"], f"{r['clock']:g}", f"{r['host']:.3f}", f"{r['host'] / r['n']:.4f}",
         f"{r['sim']:.3f}", f"{r['load']:.2f}")
        for r in results
    ]  # fmt: skip
    widths = [max(len(str(c)) for c in col) for col in zip(columns, *rows, strict=True)]
    for k, row in enumerate([columns, *rows]):
        print("  ".join(str(cell).rjust(w) for cell, w in zip(row, widths, strict=True)))
        if k == 0:
            print("-" * (sum(widths) + 2 * (len(widths) - 1)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
