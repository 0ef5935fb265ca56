"""Recorder benchmark: the CPU the bag costs at 20 robots (``fleet run`` with and without it).

Runs the mission of ``bench_fleet.py`` (robots on a 1 m grid, two short goals each) with
``fleet run`` twice per size: recording (default) and ``--no-record``. While it runs, the CPU time
(user + system, ``/proc/<pid>/stat``) of every process of the run is sampled: the sim, the server
hosts, the runner (the ``fleet`` process) and the recorder. It prints per run:

- CPU share per process: CPU seconds / wall seconds of the run (1.00 = one full core);
- the recorder's share of all the run's CPU;
- the mission's wall time and achieved real-time factor (sim seconds per wall second from the
  goals' ROS and wall times in the report), the measure of whether recording slowed the run;
- the bag's size and message count.

The machine is shared (2 cores; other runs in parallel): print ``/proc/loadavg`` next to the
numbers and compare the two modes of one invocation.

Usage: ``source scripts/env.sh && python benchmarks/bench_record.py [--sizes 20] [--rtf 1]``
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
TICK = os.sysconf("SC_CLK_TCK")
ROLES = (
    ("recorder", "fleet.ros.recorder"),
    ("sim", "sim_drake.node"),
    ("servers", "fleet.ros.servers"),
)


def _bench_fleet() -> object:
    """``bench_fleet.py`` as a module (its mission writer), loaded from its file."""
    spec = importlib.util.spec_from_file_location("bench_fleet", ROOT / "bench_fleet.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _cpu(pid: int) -> float | None:
    """CPU seconds (user + system) of a process, None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICK


def _children(pid: int) -> list[int]:
    """Every descendant pid of a process."""
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids = [int(k) for k in (task / "children").read_text().split()]
        except OSError:
            continue
        for kid in kids:
            out += [kid, *_children(kid)]
    return out


def _role(pid: int) -> str:
    """Which part of the run a process is, from its command line."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return "?"
    return next((role for role, module in ROLES if module in cmd), "other")


def _run(n: int, rtf: float, work: Path, domain: int, record: bool) -> dict:
    """One ``fleet run`` of the n-robot mission, its CPU sampled every 0.5 s.

    Returns:
        CPU seconds per role, wall seconds, achieved RTF, exit status, bag size and messages.
    """
    from fleet.core.report import load_report
    from fleet.outputs import bag

    mission = _bench_fleet()._mission(work / f"bench{n}.yaml", n)
    out = work / f"out{n}_{'rec' if record else 'norec'}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "fleet.cli", "run", str(mission), "--out", str(out)]
    cmd += ["--rtf", str(rtf), "--no-view", "--timeout", "600", "--server-timeout", "120"]
    cmd += [] if record else ["--no-record"]
    last: dict[int, tuple[str, float]] = {}
    start = time.monotonic()
    with open(work / f"fleet{n}.log", "wb") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        while proc.poll() is None:
            for pid in [proc.pid, *_children(proc.pid)]:
                cpu = _cpu(pid)
                if cpu is not None:
                    role = "runner" if pid == proc.pid else last.get(pid, (_role(pid),))[0]
                    last[pid] = (role, cpu)
            time.sleep(0.5)
    wall = time.monotonic() - start
    cpu: dict[str, float] = {}
    for role, seconds in last.values():
        cpu[role] = cpu.get(role, 0.0) + seconds
    report = load_report(out / "report.json")
    goals = [g for g in report.goals if g.finished_ros is not None and g.started_ros is not None]
    sim = max(g.finished_ros for g in goals) - min(g.started_ros for g in goals)
    mission_wall = max(g.finished_at for g in goals) - min(g.started_at for g in goals)
    result = {
        "n": n, "record": record, "exit": proc.returncode, "wall": wall, "cpu": cpu,
        "mission_wall": mission_wall, "rtf": sim / mission_wall if mission_wall else 0.0,
        "ok": f"{sum(g.outcome.value == 'succeeded' for g in report.goals)}/{len(report.goals)}",
    }  # fmt: skip
    path = out / "run.mcap"
    if record and path.is_file():
        info = bag.info(path)
        result["bag_mb"] = path.stat().st_size / 1e6
        result["messages"] = sum(info.counts.values())
        result["finished"] = info.finished
    return result


def main() -> int:
    """Run the benchmark and print the table.

    Returns:
        0 when every run exited 0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20])
    parser.add_argument("--rtf", type=float, default=1.0, help="target real-time factor")
    parser.add_argument("--keep", help="keep missions, logs, reports and bags in this folder")
    args = parser.parse_args()
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain, lock_fd = reserve_domain_id()
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_record_") as tmp:
        work = Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        for n in args.sizes:
            for record in (True, False):
                mode = "recording" if record else "--no-record"
                print(f"{n} robot(s), {mode}, load {os.getloadavg()[0]:.2f} ...", flush=True)
                results.append(_run(n, args.rtf, work, domain, record))
    os.close(lock_fd)
    print(f"\nrecorder benchmark, target RTF {args.rtf}, load {open('/proc/loadavg').read()}")
    header = (
        f"{'robots':>6} {'mode':>11} {'goals':>6} {'RTF':>5} {'mission s':>9} "
        f"{'recorder':>8} {'sim':>5} {'servers':>7} {'runner':>6} {'rec/all':>7} "
        f"{'bag MB':>6} {'messages':>8}"
    )
    print(header + "\n" + "-" * len(header))
    for r in results:
        share = {k: v / r["wall"] for k, v in r["cpu"].items()}
        total = sum(r["cpu"].values())
        print(
            f"{r['n']:>6} {'record' if r['record'] else 'no-record':>11} {r['ok']:>6} "
            f"{r['rtf']:>5.2f} {r['mission_wall']:>9.1f} {share.get('recorder', 0):>8.2f} "
            f"{share.get('sim', 0):>5.2f} {share.get('servers', 0):>7.2f} "
            f"{share.get('runner', 0):>6.2f} "
            f"{r['cpu'].get('recorder', 0) / total if total else 0:>7.1%} "
            f"{r.get('bag_mb', 0):>6.1f} {r.get('messages', 0):>8}"
        )
    print("(CPU columns: CPU seconds per wall second of the run, 1.00 = one core)")
    return 0 if all(r["exit"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
