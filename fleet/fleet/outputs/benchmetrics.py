"""Metrics of the fleet benchmark (``benchmarks/bench_fleet.py``), free of ROS and tested in ms.

The benchmark records every robot's ``cmd_vel`` header stamps (sim time, s), ``/clock`` with the
wall time it arrived, and ``/proc`` CPU times of the ``fleet run`` process tree; these functions
turn them into the table's numbers:

- :func:`bench_mission`: the mission of one fleet size (robots on a 1 m grid column, two short
  goals each);
- :func:`merged_stamps`, :func:`goal_periods`, :func:`lost_ticks`, :func:`period_error_p99`: the
  control loop of one robot during one goal, on sim time;
- :func:`stat_cpu_ticks`, :func:`process_kind`, :func:`cpu_share`: CPU share of a process over a
  wall-time window, from ``/proc/PID/stat`` samples;
- :func:`spread`: min / median / max over robots or hosts.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence

import numpy as np

#: Period (s, sim time) of the GP2 server's control timer (20 Hz): the lockstep boundary.
CONTROL_PERIOD = 0.05

#: Stamp gaps (s) at or below this are no control period: a terminal transition publishes its zero
#: command in the same tick (same stamp) as the last control command.
SAME_TICK = 1e-3


def bench_mission(n: int, timeout: float = 120.0) -> dict:
    """The benchmark's mission for ``n`` robots, as the mission file's mapping.

    Robot ``i`` (0-based, named ``robot{i+1}``) starts at ``(0, i)``, drives to ``(2, i)`` heading
    0, then to ``(2, i + 0.5)`` heading pi/2. The lanes are 1 m apart, so with the traffic
    footprint (R = 0.224 m) no goal's swept path reaches another robot's (tested): traffic
    management does not serialise the fleet, every robot drives at once.

    Args:
        n: Number of robots, >= 1.
        timeout: Each goal's timeout (s of sim time, the mission's ``defaults.timeout``).

    Returns:
        ``{"name", "defaults", "robots", "goals"}`` ready for ``yaml.safe_dump``.

    Raises:
        ValueError: ``n`` < 1.
    """
    if n < 1:
        raise ValueError(f"a benchmark mission needs at least 1 robot, got {n}")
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
    return {
        "name": f"bench{n}",
        "defaults": {"timeout": timeout, "on_failure": "continue"},
        "robots": robots,
        "goals": goals,
    }


def goal_periods(stamps: Sequence[float], start: float, end: float) -> np.ndarray:
    """Control periods of one robot during one goal: gaps between consecutive command stamps.

    Args:
        stamps: The robot's ``cmd_vel`` header stamps (s, sim time), any order, the whole run.
        start: The goal's start on sim time (report ``started_ros``).
        end: Its end on sim time (``finished_ros``).

    Returns:
        The gaps (s) between consecutive stamps within ``(start, end]``, without the
        same-tick gaps (<= :data:`SAME_TICK`); empty when fewer than 3 stamps fall inside. A
        command stamped at ``start`` itself is the previous goal's stop when the next goal is
        sent on the same sim instant (lockstep holds the clock there): the time until this
        goal's first tick is not a control period.
    """
    st = np.sort(np.asarray(stamps, dtype=float))
    st = st[(st > start) & (st <= end)]
    if len(st) < 3:
        return np.zeros(0)
    gaps = np.diff(st)
    return gaps[gaps > SAME_TICK]


def merged_stamps(*sources: Sequence[float]) -> tuple[np.ndarray, list[int]]:
    """One robot's command stamps seen by any source, and how many each source missed.

    The benchmark sees every ``cmd_vel`` twice, by its own subscription and in the run's bag; a
    loaded observer may drop messages, so a control tick counts as lost only when no source saw
    a command stamped in it. Stamps are compared to the nanosecond (a terminal zero command and
    the control command of its tick share a stamp and count once).

    Args:
        *sources: Stamps (s) per source, any order.

    Returns:
        The distinct stamps, ascending, and per source how many of them it did not see.
    """
    sets = [set(np.rint(np.asarray(src, dtype=float) * 1e9).astype(np.int64)) for src in sources]
    union = set().union(*sets)
    merged = np.array(sorted(union), dtype=np.int64) * 1e-9
    return merged, [len(union - s) for s in sets]


def lost_ticks(periods: Sequence[float] | np.ndarray, period: float = CONTROL_PERIOD) -> int:
    """Control ticks that produced no command: ``sum(round(gap / period) - 1)`` over the gaps.

    A gap of one period loses nothing, a gap of two periods one tick, and so on; a gap shorter
    than half a period (two commands in one tick) counts 0, not -1. Lockstep promises 0.

    Args:
        periods: Gaps (s, sim time) between consecutive commands (:func:`goal_periods`).
        period: The control period (s).

    Returns:
        The number of lost ticks.
    """
    gaps = np.asarray(periods, dtype=float)
    if not len(gaps):
        return 0
    return int(np.maximum(np.rint(gaps / period) - 1.0, 0.0).sum())


def period_error_p99(
    periods: Sequence[float] | np.ndarray, period: float = CONTROL_PERIOD
) -> float:
    """99th percentile of ``|gap - period|``.

    Args:
        periods: Gaps (s) between consecutive commands.
        period: The control period (s).

    Returns:
        The percentile (s); NaN without gaps.
    """
    gaps = np.asarray(periods, dtype=float)
    if not len(gaps):
        return math.nan
    return float(np.percentile(np.abs(gaps - period), 99))


def stat_cpu_ticks(stat: str) -> int:
    """CPU time (clock ticks) a process used so far, from the text of ``/proc/PID/stat``.

    ``utime + stime`` (fields 14 and 15) of every thread of the process; children's times are not
    included (``cutime`` counts only children that were waited for). The command name (field 2)
    is in parentheses and may hold spaces and parentheses itself, so the fields are counted from
    the last ``)``.

    Args:
        stat: The file's content.

    Returns:
        ``utime + stime`` in clock ticks (``os.sysconf("SC_CLK_TCK")`` per second).

    Raises:
        ValueError: The text is not a ``stat`` line.
    """
    tail = stat[stat.rfind(")") + 1 :].split()
    if ")" not in stat or len(tail) < 13:
        raise ValueError(f"not a /proc/PID/stat line: {stat[:80]!r}")
    return int(tail[11]) + int(tail[12])  # fields 3.. after the name: utime is 14, stime 15


def process_kind(argv: Sequence[str]) -> str:
    """What a child of ``fleet run`` is, from its command line (``/proc/PID/cmdline``).

    Args:
        argv: The command line's words.

    Returns:
        ``"sim"`` (``-m sim_drake.node``), ``"servers"`` (``-m fleet.ros.servers``, a server host),
        ``"recorder"`` (``-m fleet.ros.recorder``) or ``"other"``.
    """
    kinds = {
        "sim_drake.node": "sim",
        "fleet.ros.servers": "servers",
        "fleet.ros.recorder": "recorder",
    }
    for i, word in enumerate(argv[:-1]):
        if word == "-m" and argv[i + 1] in kinds:
            return kinds[argv[i + 1]]
    return "other"


def cpu_share(samples: Sequence[tuple[float, float]], t0: float, t1: float) -> float:
    """Fraction of one core a process used over the wall window ``[t0, t1]``.

    The process's CPU time is interpolated linearly between the samples at ``t0`` and ``t1``;
    outside the sampled span it is the first or last sample's (a process that exited inside the
    window used no more CPU after its last sample; one started inside it is counted from its
    first sample).

    Args:
        samples: ``(wall time s, CPU time s)`` of one process, ascending wall time.
        t0: Window start (same clock as the samples).
        t1: Window end, > ``t0``.

    Returns:
        CPU seconds per wall second (1.0 = one core busy); NaN without samples or window.
    """
    if not samples or not t1 > t0:
        return math.nan
    wall = np.array([s[0] for s in samples], dtype=float)
    cpu = np.array([s[1] for s in samples], dtype=float)
    c0, c1 = np.interp([t0, t1], wall, cpu)
    return float((c1 - c0) / (t1 - t0))


def spread(values: Sequence[float]) -> tuple[float, float, float]:
    """Min, median and max of the values that are not NaN.

    Args:
        values: Per-robot (or per-host) numbers.

    Returns:
        ``(min, median, max)``; all NaN when no value is a number.
    """
    vals = [v for v in values if not math.isnan(v)]
    if not vals:
        return math.nan, math.nan, math.nan
    return min(vals), statistics.median(vals), max(vals)
