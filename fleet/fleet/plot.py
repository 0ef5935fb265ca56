"""PNG plot of every robot's path with its goals, drawn from a report (ROS-free)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: no display on this machine or in CI
import matplotlib.pyplot as plt  # noqa: E402

from fleet.report import Outcome, Report  # noqa: E402

_MARKERS = {Outcome.SUCCEEDED: "o", Outcome.PENDING: "s", Outcome.SKIPPED: "s"}
#: Above this many goals the numbers next to the goals are left out (unreadable, and each label is
#: a matplotlib artist: 10 000 labelled goals took a minute to draw).
LABEL_LIMIT = 200


def plot_report(report: Report, path: str | Path) -> Path:
    """Draw each robot's sampled path, start and numbered goals, and save a PNG.

    Succeeded goals are filled circles, failed ones crosses, never-reached ones hollow squares;
    goals the dispatcher inserted (traffic side-steps, ``Report.inserted``) small hollow diamonds;
    a short arrow shows each goal's final heading. Goals are drawn as one scatter and one quiver
    per robot and kind, so the time does not grow with artists per goal; numbers are drawn up to
    ``LABEL_LIMIT`` goals.

    Args:
        report: The mission report (finished or not: open goals are drawn as never reached).
        path: Output PNG file; missing parent folders are created.

    Returns:
        ``path`` as a Path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 8), dpi=100)
    colors = plt.get_cmap("tab20" if len(report.robots) > 10 else "tab10")
    by_robot: dict[str, list] = {r.name: [] for r in report.robots}
    for goal in report.goals:
        by_robot.setdefault(goal.robot, []).append(goal)
    label = len(report.goals) <= LABEL_LIMIT
    for i, robot in enumerate(report.robots):
        color = colors(i % colors.N)
        xs = [robot.start.x] + [p[1] for p in robot.path]
        ys = [robot.start.y] + [p[2] for p in robot.path]
        ax.plot(xs, ys, "-", color=color, lw=1.5, label=robot.name)
        ax.plot(robot.start.x, robot.start.y, "^", color=color, ms=9, mec="k")
        goals = sorted(by_robot.get(robot.name, []), key=lambda g: g.index)
        kinds: dict[tuple[str, bool], list] = {}
        for goal in goals:
            marker = _MARKERS.get(goal.outcome, "x")
            kinds.setdefault((marker, goal.outcome == Outcome.SUCCEEDED), []).append(goal)
        for (marker, filled), group in kinds.items():
            style = {"c": [color]} if marker == "x" else {
                "facecolors": color if filled else "none", "edgecolors": color
            }  # fmt: skip
            ax.scatter([g.x for g in group], [g.y for g in group], s=100, marker=marker,
                       linewidths=2, **style)  # fmt: skip
        if goals:
            ax.quiver(
                [g.x for g in goals],
                [g.y for g in goals],
                [0.4 * math.cos(g.final_heading) for g in goals],
                [0.4 * math.sin(g.final_heading) for g in goals],
                color=color,
                angles="xy",
                scale_units="xy",
                scale=1.0,
                width=0.004,
            )
        if label:
            for goal in goals:
                ax.annotate(
                    str(goal.index + 1),
                    (goal.x, goal.y),
                    xytext=(6, 6),
                    textcoords="offset points",
                    color=color,
                    fontsize=9,
                )
    names = [r.name for r in report.robots]
    for step in report.inserted:  # traffic side-steps: small diamonds, "s" for side-step
        i = names.index(step.robot) if step.robot in names else 0
        ax.scatter([step.x], [step.y], s=40, marker="D", facecolors="none",
                   edgecolors=[colors(i % colors.N)], linewidths=1.5)  # fmt: skip
        if label:
            ax.annotate("s", (step.x, step.y), xytext=(5, -10), textcoords="offset points",
                        color=colors(i % colors.N), fontsize=8)  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x [m] (odom)")
    ax.set_ylabel("y [m] (odom)")
    ok = sum(g.outcome == Outcome.SUCCEEDED for g in report.goals)
    ax.set_title(f"{report.mission}: {ok}/{len(report.goals)} goals succeeded ({report.state})")
    if len(report.robots) <= 40:
        ax.legend(loc="best", fontsize=8, ncol=2 if len(report.robots) > 6 else 1)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
