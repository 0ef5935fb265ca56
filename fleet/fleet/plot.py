"""PNG plot of every robot's path with its goals, drawn from a report (ROS-free)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: no display on this machine or in CI
import matplotlib.pyplot as plt  # noqa: E402

from fleet.report import Outcome, Report  # noqa: E402

_MARKERS = {Outcome.SUCCEEDED: "o", Outcome.PENDING: "s", Outcome.SKIPPED: "s"}


def plot_report(report: Report, path: str | Path) -> Path:
    """Draw each robot's sampled path, start and numbered goals, and save a PNG.

    Succeeded goals are filled circles, failed ones crosses, never-reached ones hollow squares;
    a short arrow shows each goal's final heading.

    Args:
        report: The mission report.
        path: Output PNG file.

    Returns:
        The written path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 8), dpi=100)
    colors = plt.get_cmap("tab20" if len(report.robots) > 10 else "tab10")
    for i, robot in enumerate(report.robots):
        color = colors(i % colors.N)
        xs = [robot.start.x] + [p[1] for p in robot.path]
        ys = [robot.start.y] + [p[2] for p in robot.path]
        ax.plot(xs, ys, "-", color=color, lw=1.5, label=robot.name)
        ax.plot(robot.start.x, robot.start.y, "^", color=color, ms=9, mec="k")
        for goal in report.robot_goals(robot.name):
            marker = _MARKERS.get(goal.outcome, "x")
            filled = goal.outcome == Outcome.SUCCEEDED
            ax.plot(
                goal.x,
                goal.y,
                marker,
                ms=10,
                color=color,
                mfc=color if filled else "none",
                mew=2,
            )
            ax.annotate(
                str(goal.index + 1),
                (goal.x, goal.y),
                xytext=(6, 6),
                textcoords="offset points",
                color=color,
                fontsize=9,
            )
            ax.arrow(
                goal.x,
                goal.y,
                0.4 * math.cos(goal.final_heading),
                0.4 * math.sin(goal.final_heading),
                color=color,
                width=0.02,
            )
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x [m] (odom)")
    ax.set_ylabel("y [m] (odom)")
    ok = sum(g.outcome == Outcome.SUCCEEDED for g in report.goals)
    ax.set_title(f"{report.mission}: {ok}/{len(report.goals)} goals succeeded ({report.state})")
    ax.legend(loc="best", fontsize=8, ncol=2 if len(report.robots) > 6 else 1)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
