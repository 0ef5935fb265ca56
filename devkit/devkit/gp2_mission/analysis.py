"""Numbers of a recorded GP2 mission: per-goal errors, path lengths, feedback and command rates.

ROS-free (it reads a :class:`~devkit.gp2_mission.records.MissionRecord` and the installed
``goals.yaml``); rates are on sim time, the clock of the robot's behaviour.
"""

from __future__ import annotations

import math
import re
from typing import Any

from devkit.gp2_mission.package_files import load_goals
from devkit.gp2_mission.records import MissionRecord


def _sample_at(samples: list[tuple[float, float, float, float]], t: float) -> tuple[float, ...]:
    """The latest of the time-ordered ``samples`` at or before ``t`` (the first one if none)."""
    best = samples[0]
    for s in samples:
        if s[0] > t:
            break
        best = s
    return best


def path_length(samples: list[tuple[float, float, float, float]], t0: float, t1: float) -> float:
    """Length of the planar path between two times.

    Args:
        samples: Time-ordered ``(t, x, y, yaw)`` samples.
        t0: Start (s).
        t1: End (s).

    Returns:
        Sum of the distances between consecutive samples within ``[t0, t1]``.
    """
    pts = [(x, y) for (t, x, y, _) in samples if t0 <= t <= t1]
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:], strict=False))


def period_stats(stamps: list[float], nominal: float = 0.05) -> dict[str, float]:
    """Rate and period-error statistics of a stamp series.

    Args:
        stamps: Increasing times (s).
        nominal: Nominal period (s).

    Returns:
        ``rate_hz``, ``mean_period``, ``p99_abs_period_error``, ``max_period``, ``count``,
        ``lost_ticks``; always all six keys, zeros (and ``count`` 0) when fewer than two
        increasing stamps were recorded.
    """
    return segment_period_stats([stamps], nominal)


def segment_period_stats(segments: list[list[float]], nominal: float = 0.05) -> dict[str, float]:
    """:func:`period_stats` over several series, without the gaps between them.

    The periods are taken within each segment (e.g. one goal's commands); the time from the end of
    one segment to the start of the next is not a period of the control loop.

    Args:
        segments: Series of increasing times (s).
        nominal: Nominal period (s).

    Returns:
        The keys of :func:`period_stats`; ``lost_ticks`` counts the control ticks missing
        between consecutive stamps: ``round(period / nominal) - 1`` summed over the periods.
    """
    periods = sorted(
        b - a for stamps in segments for a, b in zip(stamps, stamps[1:], strict=False) if b > a
    )
    if not periods:
        return {
            "rate_hz": 0.0,
            "mean_period": 0.0,
            "p99_abs_period_error": 0.0,
            "max_period": 0.0,
            "count": 0,
            "lost_ticks": 0,
        }
    errors = sorted(abs(p - nominal) for p in periods)
    mean = sum(periods) / len(periods)
    return {
        "rate_hz": 1.0 / mean,
        "mean_period": mean,
        "p99_abs_period_error": errors[min(len(errors) - 1, int(0.99 * len(errors)))],
        "max_period": periods[-1],
        "count": len(periods),
        "lost_ticks": sum(max(0, round(p / nominal) - 1) for p in periods),
    }


def result_totals(client_log: str) -> list[dict[str, float]]:
    """Parse the per-goal results the client logged.

    Args:
        client_log: The client's output.

    Returns:
        ``[{"total_distance": ..., "elapsed_time": ...}, ...]`` for each succeeded goal.
    """
    pattern = re.compile(
        r"Goal (\d+)/\d+ succeeded\. total_distance=([\d.]+), elapsed_time=([\d.]+)s"
    )
    return [
        {"goal": int(m[1]), "total_distance": float(m[2]), "elapsed_time": float(m[3])}
        for m in pattern.finditer(client_log)
    ]


def analyse(record: MissionRecord, tolerance: float = 0.10) -> dict[str, Any]:
    """Per-goal and overall numbers of a mission run.

    Args:
        record: The run (goal windows are matched, in order, with the installed goals.yaml).
        tolerance: Goal tolerance (m) that separates phase 1 and phase 2 feedback.

    Returns:
        A JSON-serialisable report: ``client_exit_status``, ``wall_duration_s``, ``goals`` (one
        entry per finished goal: status, sim / wall durations, ground-truth and odometry path
        lengths and final errors, feedback rates per phase, ``cmd_vel`` period statistics, the
        client's logged totals) and the mission-wide ``cmd_vel`` statistics.
    """
    goals = load_goals()
    totals = result_totals(record.client_log)
    per_goal = []
    for i, window in enumerate(record.goals):
        if window.end is None or i >= len(goals):
            continue
        gx, gy, gh = goals[i]
        _, x, y, yaw = _sample_at(record.ground_truth, window.end)
        _, ox, oy, oyaw = _sample_at(record.odometry, window.end) if record.odometry else (0,) * 4
        fb = [(t, d) for (t, gid, d) in record.feedback if gid == window.goal_id]
        phase1 = [t for (t, d) in fb if d > tolerance]
        phase2 = [t for (t, d) in fb if d <= tolerance]
        stamps = [t for t in record.cmd_stamps if window.start <= t <= window.end]
        entry = {
            "goal": i + 1,
            "target": {"x": gx, "y": gy, "final_heading": gh},
            "status": window.status,
            "sim_duration_s": window.end - window.start,
            "wall_duration_s": (window.wall_end or window.wall_start) - window.wall_start,
            "ground_truth_path_m": path_length(record.ground_truth, window.start, window.end),
            "odometry_path_m": path_length(record.odometry, window.start, window.end),
            "final_position_error_m": math.hypot(gx - x, gy - y),
            "final_yaw_error_rad": abs(math.atan2(math.sin(gh - yaw), math.cos(gh - yaw))),
            "odometry_final_position_error_m": math.hypot(gx - ox, gy - oy),
            "odometry_final_yaw_error_rad": abs(
                math.atan2(math.sin(gh - oyaw), math.cos(gh - oyaw))
            ),
            "feedback_rate_phase1_hz": period_stats(phase1, 0.5)["rate_hz"],
            "feedback_rate_phase2_hz": period_stats(phase2, 0.5)["rate_hz"],
            "cmd_vel": period_stats(stamps),
        }
        if i < len(totals):
            entry.update(
                {
                    "result_total_distance_m": totals[i]["total_distance"],
                    "result_elapsed_time_s": totals[i]["elapsed_time"],
                }
            )
        per_goal.append(entry)
    # Per goal: the pause between one goal's end and the next goal's start is not a period.
    in_goal = [
        [t for t in record.cmd_stamps if w.start <= t <= w.end]
        for w in record.goals
        if w.end is not None
    ]
    return {
        "client_exit_status": record.client_rc,
        "wall_duration_s": record.wall_duration,
        "goals": per_goal,
        "cmd_vel": segment_period_stats(in_goal),
    }
