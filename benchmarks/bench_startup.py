"""Start-up benchmark: DDS discovery, ``fleet run``'s start, ``make demo``'s phases, the suite.

Prints one table per part (each part can be chosen with ``--parts``):

- ``discovery``: K = 1..16 idle one-node rclpy processes on a reserved domain, then a new
  process that creates a node and polls the graph until it sees all K; the time from its
  context's creation to that moment, median and max over ``--repeats`` rounds, with every
  process on the repository's fast-discovery profile (``sim_drake.discovery``) and with none.
- ``cost``: what the profile costs: K idle one-node processes on one domain, their CPU (all of
  them, from ``/proc``) over a 20 s window, with the profile and without.
- ``foreign``: a plain rclpy ``/clock`` publisher (no profile: it announces every 3 s) started
  0-3 s (random) before ``fleet run missions/gp2.yaml``; the run must be refused (exit 5)
  every time. Tries, misses and the time to the refusal.
- ``fleet``: ``fleet run missions/gp2.yaml --rtf 0``: seconds from the command's start to the
  first goal sent (the runner's log line) and to its exit.
- ``demo``: ``make demo`` (``scripts/gp2_demo.py``): its printed phases (bring-up, goals, plot),
  the printed wall time, lost control ticks, and whether every run's summary rows are equal.
- ``suite``: ``pytest`` per top-level test folder, serially, with its wall and CPU time
  (children included); slow (minutes), so not in the default parts.

Usage: ``source scripts/env.sh && python benchmarks/bench_startup.py [--parts discovery cost
foreign fleet demo suite] [--sizes 1 2 4 8 16] [--repeats 3] [--tries 20] [--runs 5]``. Run it
on a quiet machine; the load average is printed with each table.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from devkit.testing.dds_peers import FOREIGN_SIM, IDLE_NODE
from fleet.outputs.benchmetrics import stat_cpu_ticks
from sim_drake.discovery import PROFILE_VARIABLES, use_fast_discovery
from sim_drake.domain import reserve_domain_id

REPO = Path(__file__).resolve().parents[1]
PROBE = """
import sys, time, rclpy
want = set(sys.argv[1].split(","))
rclpy.init()
start = time.monotonic()
node = rclpy.create_node("startup_probe")
while time.monotonic() - start < 15:
    if want <= {n for n, _ in node.get_node_names_and_namespaces()}:
        print(f"{time.monotonic() - start:.3f}")
        break
    time.sleep(0.005)
else:
    print("nan")
"""


def _load() -> str:
    """The 1-minute load average, for the tables."""
    return f"{os.getloadavg()[0]:.1f}"


def _env(domain: int, profile: bool) -> dict[str, str]:
    """Environment on ``domain`` with localhost discovery, with or without the profile."""
    env = {k: v for k, v in os.environ.items() if k not in PROFILE_VARIABLES}
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    if profile:
        use_fast_discovery(env)
    return env


def _start_idle(names: list[str], env: dict[str, str]) -> list[subprocess.Popen[str]]:
    """Start one idle node process per name and wait until each is up."""
    idle = [
        subprocess.Popen(
            [sys.executable, "-c", IDLE_NODE, name],
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for name in names
    ]
    for proc in idle:
        proc.stdout.readline()
    return idle


def _end(procs: list[subprocess.Popen[str]]) -> None:
    """Ask the idle processes to exit (stdin closed); kill any still there after 5 s."""
    for proc in procs:
        proc.stdin.close()
    deadline = time.monotonic() + 5.0
    for proc in procs:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


@contextmanager
def _idle_domain(
    names: list[str], profile: bool
) -> Iterator[tuple[dict[str, str], list[subprocess.Popen[str]]]]:
    """Idle node processes, one per name, on a domain of their own, for the ``with`` block.

    Args:
        names: Node names.
        profile: Whether they (and the environment yielded) use the discovery profile.

    Yields:
        The domain's environment and the idle processes; ended, and the domain freed, after.
    """
    domain, fd = reserve_domain_id()
    try:
        env = _env(domain, profile)
        idle = _start_idle(names, env)
        try:
            yield env, idle
        finally:
            _end(idle)
    finally:
        os.close(fd)


def discovery(sizes: list[int], repeats: int) -> None:
    """Print the discovery table.

    Args:
        sizes: Numbers K of idle processes to discover.
        repeats: Rounds per size and setting.
    """
    print(f"\n## discovery (load {_load()})")
    print("| K | profile: median / max s | no profile: median / max s |")
    print("| ---: | --- | --- |")
    for k in sizes:
        cells = []
        for profile in (True, False):
            times = []
            for _ in range(repeats):
                names = [f"idle_{i}" for i in range(k)]
                with _idle_domain(names, profile) as (env, _):
                    time.sleep(3.5)  # past the idle processes' own initial announcements
                    out = subprocess.run(
                        [sys.executable, "-c", PROBE, ",".join(names)],
                        env=env,
                        capture_output=True,
                        text=True,
                        timeout=60,
                    ).stdout.strip()
                    times.append(float(out or "nan"))
            cells.append(f"{statistics.median(times):.2f} / {max(times):.2f}")
        print(f"| {k} | {cells[0]} | {cells[1]} |", flush=True)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
        return stat_cpu_ticks(stat.read()) / os.sysconf("SC_CLK_TCK")


def cost(sizes: list[int], window: float = 15.0) -> None:
    """Print the idle CPU of K participants with and without the profile.

    Args:
        sizes: Numbers K of idle processes.
        window: Wall seconds measured (after a 4 s warm-up).
    """
    print(f"\n## idle participants' CPU over {window:g} s (load {_load()})")
    print("| K | profile: cores, all K | no profile: cores, all K |")
    print("| ---: | ---: | ---: |")
    for k in sizes:
        cells = []
        for profile in (True, False):
            with _idle_domain([f"idle_{i}" for i in range(k)], profile) as (_, idle):
                time.sleep(4.0)
                before = sum(_cpu_seconds(p.pid) for p in idle)
                time.sleep(window)
                used = sum(_cpu_seconds(p.pid) for p in idle) - before
                cells.append(f"{used / window:.3f}")
        print(f"| {k} | {cells[0]} | {cells[1]} |", flush=True)


def foreign(tries: int) -> None:
    """Print the foreign-process refusal table.

    Args:
        tries: How many foreign processes (each on a domain of its own).
    """
    rng = random.Random(1919)
    misses, waits = 0, []
    for _ in range(tries):
        domain, fd = reserve_domain_id()
        os.close(fd)  # fleet run takes the domain's own lock
        plain = _env(domain, profile=False)
        proc = subprocess.Popen(
            [sys.executable, "-c", FOREIGN_SIM], env=plain, stdout=subprocess.PIPE, text=True
        )
        try:
            proc.stdout.readline()
            time.sleep(rng.uniform(0.0, 3.0))
            start = time.monotonic()
            with tempfile.TemporaryDirectory() as out:
                rc = subprocess.run(
                    ["fleet", "run", str(REPO / "missions" / "gp2.yaml"), "--out", out],
                    env=_env(domain, profile=True),
                    capture_output=True,
                    timeout=120,
                ).returncode
            waits.append(time.monotonic() - start)
            misses += rc != 5
        finally:
            proc.terminate()
            proc.wait(timeout=20)
    print(f"\n## foreign plain /clock publisher vs fleet run (load {_load()})")
    print("| tries | misses | refusal after: median / max s |")
    print("| ---: | ---: | --- |")
    print(f"| {tries} | {misses} | {statistics.median(waits):.2f} / {max(waits):.2f} |")


def fleet_run(runs: int) -> None:
    """Print the fleet run start table.

    Args:
        runs: How many runs.
    """
    rows = []
    for _ in range(runs):
        domain, fd = reserve_domain_id()
        os.close(fd)
        with tempfile.TemporaryDirectory() as out:
            start = time.monotonic()
            proc = subprocess.Popen(
                ["fleet", "run", str(REPO / "missions" / "gp2.yaml"), "--rtf", "0", "--out", out],
                env=_env(domain, profile=True),
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            first = None
            for line in proc.stdout:
                if first is None and "sending goal 1/" in line:
                    first = time.monotonic() - start
            rc = proc.wait(timeout=300)
            rows.append((first, time.monotonic() - start, rc))
    print(f"\n## fleet run missions/gp2.yaml --rtf 0 (load {_load()})")
    print("| run | first goal sent after s | exit after s | exit status |")
    print("| ---: | ---: | ---: | ---: |")
    for i, (first, end, rc) in enumerate(rows, 1):
        print(f"| {i} | {first if first is None else round(first, 2)} | {end:.2f} | {rc} |")


def demo(runs: int) -> None:
    """Print the make demo table.

    Args:
        runs: How many runs in a row.
    """
    rows, summaries = [], []
    for _ in range(runs):
        start = time.monotonic()
        text = subprocess.run(
            ["make", "-s", "demo"], cwd=REPO, capture_output=True, text=True, timeout=300
        ).stdout
        whole = time.monotonic() - start
        phases = re.search(r"phases: bring-up ([\d.]+) s, goals ([\d.]+) s, plot ([\d.]+) s", text)
        lost = re.search(r"(\d+) lost control tick", text)
        wall = re.search(r"wall time ([\d.]+) s", text)
        table = text.split("--- summary ---", 1)[-1].splitlines()[2:5]
        # Every column but the wall-time one must repeat exactly.
        summaries.append([re.sub(r"^(\s*\S+\s+\S+\s+\S+)\s+\S+", r"\1", row) for row in table])
        rows.append((whole, wall, phases, lost))
    print(f"\n## make demo, {runs} runs in a row (load {_load()})")
    print("| run | whole command s | printed wall s | bring-up s | goals s | plot s | lost ticks |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for i, (whole, wall, phases, lost) in enumerate(rows, 1):
        p = phases.groups() if phases else ("?", "?", "?")
        w = wall.group(1) if wall else "?"
        n = lost.group(1) if lost else "?"
        print(f"| {i} | {whole:.1f} | {w} | {p[0]} | {p[1]} | {p[2]} | {n} |")
    same = all(s == summaries[0] for s in summaries)
    print(f"summary rows equal in every run (wall-time column aside): {same}")
    if not same:
        for i, rows in enumerate(summaries, 1):
            print(f"run {i}:", *rows, sep="\n  ")


def suite() -> None:
    """Print the suite table (pytest per folder, serially)."""
    print(f"\n## pytest per folder, serial (load {_load()})")
    print("| folder | wall s | CPU s (user + sys, children included) | result |")
    print("| --- | ---: | ---: | --- |")
    for folder in (
        "group_gp2_interfaces/test",
        "group_gp2/test",
        "sim_drake/test",
        "fleet/test",
        "tests",
    ):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.monotonic()
        out = (
            subprocess.run(
                [sys.executable, "-m", "pytest", "-q", "-p", "no:randomly", folder],
                cwd=REPO,
                capture_output=True,
                text=True,
            )
            .stdout.strip()
            .splitlines()
        )
        wall = time.monotonic() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        print(f"| {folder} | {wall:.0f} | {cpu:.0f} | {out[-1] if out else '?'} |", flush=True)


def main() -> int:
    """Run the chosen parts.

    Returns:
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parts",
        nargs="+",
        default=["discovery", "cost", "foreign", "fleet", "demo"],
        choices=["discovery", "cost", "foreign", "fleet", "demo", "suite"],
    )
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    parser.add_argument("--repeats", type=int, default=3, help="discovery rounds per size")
    parser.add_argument("--tries", type=int, default=20, help="foreign-process tries")
    parser.add_argument("--runs", type=int, default=5, help="fleet run / make demo runs")
    args = parser.parse_args()
    if "discovery" in args.parts:
        discovery(args.sizes, args.repeats)
    if "cost" in args.parts:
        cost([k for k in args.sizes if k > 1] or args.sizes)
    if "foreign" in args.parts:
        foreign(args.tries)
    if "fleet" in args.parts:
        fleet_run(args.runs)
    if "demo" in args.parts:
        demo(args.runs)
    if "suite" in args.parts:
        suite()
    return 0


if __name__ == "__main__":
    sys.exit(main())
