"""Benchmark of ``fleet serve --http``: submission latency, event delay, idle CPU.

Each part starts ``fleet serve`` as a user would (``python -m fleet.cli serve MISSION --http
127.0.0.1:0 ...``) on a ROS domain reserved with :func:`sim_drake.domain.reserve_domain_id`,
localhost discovery, and talks to it over a real socket with httpx. Printed, each row with the
``/proc/loadavg`` 1-minute load before and after it (the machine is shared):

- submissions: N ``POST /api/tasks`` one after another on one keep-alive connection, wall
  latency p50 / p99 / max, to a ``--no-sim`` session (the robots' servers are absent: the tasks
  queue, the dispatcher decides each placement; pinned round-robin, and "any robot"), then N
  ``GET /api/tasks/{id}`` (the same path without the dispatcher's decision);
- event delay: C clients on ``/api/events`` while R robots on the Drake sim (real time) run T
  short tasks: for every event, the wall time it was read minus the wall time serve published
  it (``wall`` in the payload), p50 / p99 / max, for ``task`` events and ``robots`` snapshots;
- idle CPU: serve's own process (``/proc/PID/stat``, the HTTP server is a thread of it) over a
  window of W s with nothing to do, ``--no-sim``, without and with ``--http`` (and with one open
  event stream), alternating, the median of K windows each.

Usage (from the repository root, after ``source scripts/env.sh``)::

    python benchmarks/bench_http.py [--submissions 1000] [--any 200] [--clients 10]
        [--robots 20] [--tasks 40] [--window 20] [--rounds 3] [--parts submit,events,idle]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from devkit.testing.fleet_system_probe import robots_mission, wait_for
from devkit.testing.http_probe import EventReader, Serve, start_serve
from fleet.outputs.benchmetrics import stat_cpu_ticks

SPACING = 1.5  # m between robots on the grid


def load() -> float:
    """The 1-minute load average.

    Returns:
        It, from ``/proc/loadavg``.
    """
    return float(Path("/proc/loadavg").read_text().split()[0])


def _grid(n: int) -> list[tuple[str, float, float]]:
    """``n`` robots on a square grid ``SPACING`` apart."""
    side = math.ceil(math.sqrt(n))
    return [(f"r{i + 1}", (i % side) * SPACING, (i // side) * SPACING) for i in range(n)]


def _stats(values: list[float]) -> str:
    """``p50 / p99 / max`` in milliseconds."""
    if not values:
        return "-"
    p50, p99 = np.percentile(values, [50, 99])
    return f"{1e3 * p50:.1f} / {1e3 * p99:.1f} / {1e3 * max(values):.1f}"


def _serve(folder: Path, name: str, robots: int, env: dict[str, str], *extra: str,
           http: bool = True) -> Serve:  # fmt: skip
    """Start one serve session in its own sub-folder."""
    sub = folder / name
    sub.mkdir()
    mission = robots_mission(sub / f"{name}.yaml", _grid(robots))
    return start_serve(mission, sub / "out", env, sub / "serve.log", *extra, http=http,
                       timeout=180)  # fmt: skip


def submissions(folder: Path, env: dict[str, str], n: int, n_any: int, robots: int) -> list[str]:
    """Rows: POST latency of pinned and any-robot submissions to a --no-sim session.

    Args:
        folder: Where the session's files go.
        env: Its environment (the reserved domain).
        n: Pinned submissions (and as many GETs).
        n_any: Any-robot submissions.
        robots: Robots of the mission.

    Returns:
        Table rows.

    Raises:
        RuntimeError: A submission was refused, or the list does not hold them all.
    """
    rows = []
    serve = _serve(folder, "submit", robots, env, "--no-sim", "--server-timeout", "3600")
    names = [r for r, _, _ in _grid(robots)]
    try:
        with serve.client() as client:
            for label, count in (("pinned, round robin", n), ("any robot", n_any)):
                before, lat = load(), []
                for k in range(count):
                    body = {"stops": [{"x": 0.5 + 0.01 * (k % 200), "y": 0.3 * (k % 7)}],
                            "robot": names[k % len(names)] if label.startswith("p") else None}
                    t = time.perf_counter()
                    r = client.post("/api/tasks", json=body)
                    lat.append(time.perf_counter() - t)
                    if r.status_code != 201:
                        raise RuntimeError(f"submission {k}: {r.status_code} {r.text}")
                rows.append(f"| submissions, {label} | {count} | {_stats(lat)} | "
                            f"{count / sum(lat):.0f}/s | {before:.1f} → {load():.1f} |")
            before, lat = load(), []
            task = r.json()["id"]
            for _ in range(n):
                t = time.perf_counter()
                client.get(f"/api/tasks/{task}").raise_for_status()
                lat.append(time.perf_counter() - t)
            rows.append(f"| GET /api/tasks/{{id}} (the HTTP path and the executor hop) | {n} | "
                        f"{_stats(lat)} | {n / sum(lat):.0f}/s | {before:.1f} → {load():.1f} |")
            listed = len(client.get("/api/tasks").json())
            if listed != n + n_any:
                raise RuntimeError(f"{listed} tasks listed, {n + n_any} submitted")
    finally:
        serve.stop()
        serve.kill()
    return rows


def event_delay(folder: Path, env: dict[str, str], clients: int, robots: int, tasks: int,
                timeout: float) -> list[str]:  # fmt: skip
    """Rows: delay of task events and robot snapshots to ``clients`` streams, sim robots.

    Args:
        folder: Where the session's files go.
        env: Its environment (the reserved domain).
        clients: Event streams read at once.
        robots: Robots on the sim.
        tasks: Short tasks submitted (any robot).
        timeout: Wall seconds to wait for them to end.

    Returns:
        Table rows.

    Raises:
        RuntimeError: Not every stream got its ``hello``.
    """
    before = load()
    serve = _serve(folder, "events", robots, env, "--rtf", "1")
    readers = [EventReader(serve.url) for _ in range(clients)]
    try:
        if not wait_for(lambda: all(r.of("hello") for r in readers), 60):
            raise RuntimeError("not every stream got its hello")
        with serve.client() as client:
            ids = []
            for k in range(tasks):
                _, x, y = _grid(robots)[k % robots]
                body = {"stops": [{"x": x + 0.5, "y": y + 0.4 * (k // robots)}]}
                ids.append(client.post("/api/tasks", json=body).json()["id"])

            def all_ended() -> bool:
                """Whether every task ended."""
                return all(t["ended"] for t in client.get("/api/tasks").json())

            ok = wait_for(all_ended, timeout)
            outcomes = [t["state"] for t in client.get("/api/tasks").json()]
    finally:
        for r in readers:
            r.close()
        serve.stop()
        serve.kill()
    rows = []
    for kind in ("task", "robots"):
        for when in ("all", "after hello"):
            # "after hello": published after that stream's hello arrived (the events queued
            # while the hello's snapshot was gathered wait for it; they are in "all").
            delays = [e.received - e.data["wall"] for r in readers for e in r.of(kind)
                      if when == "all" or e.data["wall"] > r.of("hello")[0].received]
            per = len(delays) / clients
            rows.append(f"| event delay, `{kind}` ({when}), {clients} clients, {robots} robots "
                        f"on the sim | {per:.0f} per client | {_stats(delays)} | - | "
                        f"{before:.1f} → {load():.1f} |")
    done = sum(o == "succeeded" for o in outcomes)
    rows.append(f"| (those tasks: {done}/{tasks} succeeded{'' if ok else ', timed out'}) "
                "| | | | |")
    return rows


def _cpu(serve: Serve, window: float) -> float:
    """Cores serve's own process used over ``window`` wall seconds."""
    stat = Path(f"/proc/{serve.proc.pid}/stat")
    t0, c0 = time.monotonic(), stat_cpu_ticks(stat.read_text())
    time.sleep(window)
    t1, c1 = time.monotonic(), stat_cpu_ticks(stat.read_text())
    return (c1 - c0) / os.sysconf("SC_CLK_TCK") / (t1 - t0)


def idle_cpu(folder: Path, env: dict[str, str], window: float, rounds: int,
             robots: int) -> list[str]:  # fmt: skip
    """Rows: serve's idle CPU without HTTP, with it, and with one open event stream.

    Args:
        folder: Where the sessions' files go.
        env: Their environment (the reserved domain).
        window: Wall seconds measured per session.
        rounds: Sessions per configuration (alternating).
        robots: Robots of the mission (``--no-sim``).

    Returns:
        Table rows.
    """
    samples: dict[str, list[float]] = {"without --http": [], "with --http": [],
                                       "with --http, 1 open event stream": []}  # fmt: skip
    loads = [load()]
    for k in range(rounds):
        for tag, label in zip(("plain", "http", "stream"), samples, strict=True):
            http = tag != "plain"
            serve = _serve(folder, f"idle{k}_{tag}", robots, env, "--no-sim", http=http)
            reader = EventReader(serve.url) if "stream" in label else None
            try:
                time.sleep(3.0)  # start-up done
                samples[label].append(_cpu(serve, window))
            finally:
                if reader is not None:
                    reader.close()
                serve.stop()
                serve.kill()
            loads.append(load())
    base = statistics.median(samples["without --http"])
    rows = []
    for label, values in samples.items():
        med = statistics.median(values)
        extra = "" if label.startswith("without") else f" ({100 * (med - base):+.2f} % of a core)"
        rows.append(f"| idle CPU, {label}, {robots} robots, --no-sim | {rounds} × {window:.0f} s | "
                    f"{100 * med:.2f} % of a core{extra} (min {100 * min(values):.2f}, max "
                    f"{100 * max(values):.2f}) | - | {min(loads):.1f}-{max(loads):.1f} |")
    return rows


def main() -> int:
    """Run the parts and print the table.

    Returns:
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submissions", type=int, default=1000)
    parser.add_argument("--any", type=int, default=200, help="any-robot submissions")
    parser.add_argument("--submit-robots", type=int, default=4)
    parser.add_argument("--clients", type=int, default=10)
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--tasks", type=int, default=40)
    parser.add_argument("--timeout", type=float, default=240.0)
    parser.add_argument("--window", type=float, default=20.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--idle-robots", type=int, default=4)
    parser.add_argument("--parts", default="submit,events,idle")
    args = parser.parse_args()

    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain, lock_fd = reserve_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")  # fmt: skip
    env.pop("ROS_LOCALHOST_ONLY", None)
    parts = set(args.parts.split(","))
    print(f"ROS_DOMAIN_ID={domain}; {time.strftime('%Y-%m-%d %H:%M')}; "
          f"{os.cpu_count()} cores", flush=True)  # fmt: skip
    print("| what | count | latency / delay ms: p50 / p99 / max (or CPU) | rate | load |")
    print("| --- | ---: | --- | ---: | --- |", flush=True)
    try:
        with tempfile.TemporaryDirectory(prefix="bench_http_") as tmp:
            folder = Path(tmp)
            if "submit" in parts:
                _show(submissions(folder, env, args.submissions, args.any, args.submit_robots))
            if "events" in parts:
                _show(event_delay(folder, env, args.clients, args.robots, args.tasks,
                                  args.timeout))  # fmt: skip
            if "idle" in parts:
                _show(idle_cpu(folder, env, args.window, args.rounds, args.idle_robots))
    except (RuntimeError, AssertionError, httpx.HTTPError) as exc:
        print(f"bench_http: {exc}", file=sys.stderr)
        return 1
    finally:
        os.close(lock_fd)
    return 0


def _show(rows: list[str]) -> None:
    """Print table rows as they come (a later part's failure keeps them)."""
    print("\n".join(rows), flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
