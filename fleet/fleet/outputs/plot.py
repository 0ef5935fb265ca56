"""PNG plot of every robot's path with its goals, from the run's bag and report (ROS-free).

The paths are the robots' recorded ground truth (``run.mcap``, :mod:`fleet.outputs.bag`) when the
run was recorded, else the path the report sampled from the action feedback (``--no-record``).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: no display on this machine or in CI
import matplotlib.pyplot as plt  # noqa: E402

from fleet.core.report import Outcome, Report, RobotRecord, load_report  # noqa: E402
from fleet.outputs import bag as bags  # noqa: E402
from sim_drake.robot_model import StartPose  # noqa: E402

_MARKERS = {Outcome.SUCCEEDED: "o", Outcome.PENDING: "s", Outcome.SKIPPED: "s"}
#: Above this many goals the numbers next to the goals are left out (unreadable, and each label is
#: a matplotlib artist: 10 000 labelled goals took a minute to draw).
LABEL_LIMIT = 200


def plot_report(
    report: Report, path: str | Path, paths: dict[str, list[tuple[float, float]]] | None = None
) -> Path:
    """Draw each robot's sampled path, start and numbered goals, and save a PNG.

    Succeeded goals are filled circles, failed ones crosses, never-reached ones hollow squares;
    goals the dispatcher inserted (traffic side-steps, ``Report.inserted``) small hollow diamonds;
    a short arrow shows each goal's final heading. Goals are drawn as one scatter and one quiver
    per robot and kind, so the time does not grow with artists per goal; numbers are drawn up to
    ``LABEL_LIMIT`` goals.

    Args:
        report: The mission report (finished or not: open goals are drawn as never reached).
        path: Output PNG file; missing parent folders are created.
        paths: Robot name -> ``[(x, y), ...]`` drawn instead of the report's sampled paths (the
            bag's ground truth, :func:`bag_paths`); robots missing here keep the report's.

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
        if paths is not None and paths.get(robot.name):
            xs, ys = [p[0] for p in paths[robot.name]], [p[1] for p in paths[robot.name]]
        else:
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


def bag_paths(bag: str | Path, report: Report) -> dict[str, list[tuple[float, float]]]:
    """The report's robots' ground-truth paths from a bag.

    Args:
        bag: The run's ``run.mcap``.
        report: Names and namespaces of the robots.

    Returns:
        Robot name -> ``[(x, y), ...]`` (empty lists for robots the bag does not have).
    """
    recorded = bags.robot_paths(bag, [r.namespace for r in report.robots])
    return {r.name: [(s[1], s[2]) for s in recorded[r.namespace]] for r in report.robots}


def report_of_bag(bag: str | Path) -> Report:
    """A goal-less report of the robots a bag recorded (for ``fleet plot run.mcap`` of a serve).

    Args:
        bag: The bag.

    Returns:
        One robot per recorded namespace, started at its first recorded pose.
    """
    robots = []
    for ns, samples in bags.robot_paths(bag, bags.recorded_namespaces(bag)).items():
        _, x, y, yaw = samples[0] if samples else (0.0, 0.0, 0.0, 0.0)
        name = ns.strip("/").replace("/", "_") or "robot"
        robots.append(RobotRecord(name=name, namespace=ns, start=StartPose(x=x, y=y, yaw=yaw)))
    stamp = Path(bag).stat().st_mtime
    return Report(
        mission=Path(bag).parent.name or Path(bag).stem,
        mission_file=str(bag),
        mission_sha256="",
        created=stamp,
        updated=stamp,
        robots=robots,
        goals=[],
    )


def plot_run(path: str | Path, report: Report | None, bag: str | Path | None) -> Path:
    """Draw a run: the report's goals, the bag's paths (when there is a readable bag).

    Args:
        path: Output PNG.
        report: The mission report; None draws the bag's robots without goals.
        bag: The run's bag; None (or a missing file) draws the report's sampled paths.

    Returns:
        The PNG's path.

    Raises:
        ValueError: When neither a report nor a bag is given.
    """
    bag = Path(bag) if bag is not None and Path(bag).is_file() else None
    if report is None:
        if bag is None:
            raise ValueError("nothing to plot: no report and no bag")
        report = report_of_bag(bag)
    return plot_report(report, path, bag_paths(bag, report) if bag is not None else None)


def plot_target(target: str | Path, output: str | Path | None = None) -> Path:
    """``fleet plot``: redraw from a report (with the ``run.mcap`` next to it) or from a bag.

    Args:
        target: ``report.json`` or ``run.mcap`` (then the ``report.json`` next to it gives the
            goals, when there is one).
        output: The PNG; default the target with the suffix ``.png``.

    Returns:
        The PNG's path.

    Raises:
        OSError: When the target cannot be read or the PNG written.
        ValueError: When the report is not a report.
    """
    target = Path(target)
    if target.suffix == ".mcap":
        if not target.is_file():
            raise FileNotFoundError(f"no such bag: {target}")
        bag = target
        near = target.parent / "report.json"
        report = load_report(near) if near.is_file() else None
    else:
        report = load_report(target)
        bag = target.parent / bags.BAG_NAME
    return plot_run(output or target.with_suffix(".png"), report, bag)
