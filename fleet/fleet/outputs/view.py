"""Rich renderables for the terminal: allocation, live per-robot view, final summary (ROS-free)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from rich.table import Table

from fleet.core.allocation import Allocation
from fleet.core.contacts import summary as contact_summary
from fleet.core.report import Outcome, Report
from fleet.core.states import RobotEnd, RobotState
from group_gp2.log_format import format_goal

#: Rich style of a robot state or goal outcome (members of different enums with the same text,
#: e.g. ``RobotState.ACTIVE`` and ``Outcome.ACTIVE``, share one entry).
_STYLE: dict[str, str] = {
    RobotState.ACTIVE: "green",
    RobotEnd.DONE: "bold green",
    Outcome.SUCCEEDED: "green",
    RobotState.CANCELING: "yellow",
    RobotEnd.CANCELED: "yellow",
    Outcome.OPERATOR_CANCELED: "yellow",
    RobotState.WAITING: "cyan",
    RobotState.BLOCKED: "magenta",
    RobotEnd.ABORTED: "red",
    Outcome.SKIPPED: "dim",
    Outcome.PENDING: "dim",
    RobotEnd.INTERRUPTED: "yellow",
    Outcome.MISSION_TIMEOUT: "yellow",
    RobotEnd.TIMEOUT: "red",
}


@dataclass
class RobotView:
    """What the terminal view and the status topic show for one robot.

    Attributes:
        name: Robot name.
        namespace: Its namespace.
        state: What the robot does: its :class:`fleet.core.states.RobotState`, its
            :class:`fleet.core.states.RobotEnd` once done, or ``waiting for /clock``.
        goal: 1-based number of the current (or last) goal.
        goals: Number of goals.
        distance_remaining: Last feedback's distance remaining (m), NaN before any.
        pose: Last feedback pose ``(x, y, yaw)`` or None.
        succeeded: Goals succeeded so far.
        failed: Goals ended in a failure outcome so far.
        queue: Tasks queued behind the current one.
        predicted_finish: ROS time (s) at which its queue is predicted to be done, NaN when it
            has no work.
    """

    name: str
    namespace: str
    state: str
    goal: int
    goals: int
    distance_remaining: float
    pose: tuple[float, float, float] | None
    succeeded: int
    failed: int
    queue: int = 0
    predicted_finish: float = math.nan


def allocation_table(report: Report, allocation: Allocation) -> Table:
    """Show which pool tasks each robot got, in visiting order.

    Args:
        report: The planned report (tasks already assigned).
        allocation: The allocation result.

    Returns:
        A rich table.
    """
    label = "optimal" if allocation.optimal else "heuristic"
    table = Table(
        title=f"Allocation ({allocation.method}, {label}): total travel "
        f"{allocation.total_travel:.2f} m"
    )
    table.add_column("robot")
    table.add_column("tasks, in order")
    for robot in report.robots:
        goals = report.robot_goals(robot.name)
        table.add_row(robot.name, " -> ".join(g.task or "?" for g in goals) or "(idle)")
    return table


def live_table(views: Sequence[RobotView], title: str) -> Table:
    """The live per-robot view: goal i/n, queue, predicted finish, distance remaining, state.

    Args:
        views: One view per robot.
        title: Table title (mission name and elapsed time).

    Returns:
        A rich table.
    """
    table = Table(title=title)
    columns = ("robot", "namespace", "goal", "queue", "finish [s]", "remaining [m]", "state",
               "ok", "failed")  # fmt: skip
    for column in columns:
        right = column in ("goal", "queue", "finish [s]", "ok", "failed")
        table.add_column(column, justify="right" if right else "left")
    for v in views:
        remaining = "-" if math.isnan(v.distance_remaining) else f"{v.distance_remaining:6.2f}"
        finish = "-" if math.isnan(v.predicted_finish) else f"{v.predicted_finish:.1f}"
        style = _STYLE.get(v.state, _STYLE.get(str(v.state).split(" ", 1)[0], ""))
        table.add_row(
            v.name,
            v.namespace or "/",
            f"{v.goal}/{v.goals}",
            str(v.queue),
            finish,
            remaining,
            f"[{style}]{v.state}[/]" if style else v.state,
            str(v.succeeded),
            str(v.failed),
        )
    return table


#: Above this many goals the summary shows per-robot totals only (the report has every goal).
SUMMARY_GOAL_LIMIT = 200


def summary_table(report: Report) -> Table:
    """The final summary: one row per goal with outcome and totals, plus per-robot totals.

    Its caption gives the closest approach of two robots and the collisions
    (``fleet.core.contacts``).

    Above ``SUMMARY_GOAL_LIMIT`` goals only the per-robot totals (with outcome counts) are shown.

    Args:
        report: The finished (or interrupted) report.

    Returns:
        A rich table.
    """
    table = Table(
        title=f"Mission {report.mission}: {report.state}",
        caption=contact_summary(report.collisions, report.separation),
        caption_justify="left",
    )
    for column in ("robot", "goal", "target", "outcome", "distance [m]", "time [s]", "detail"):
        table.add_column(column)
    by_robot: dict[str, list] = {r.name: [] for r in report.robots}
    for goal in report.goals:
        by_robot.setdefault(goal.robot, []).append(goal)
    every_goal = len(report.goals) <= SUMMARY_GOAL_LIMIT
    for robot in report.robots:
        goals = sorted(by_robot[robot.name], key=lambda g: g.index)
        if not every_goal:
            counts: dict[str, int] = {}
            for g in goals:
                counts[g.outcome.value] = counts.get(g.outcome.value, 0) + 1
            detail = ", ".join(f"{n} {o}" for o, n in sorted(counts.items()))
        else:
            detail = ""
        for g in goals if every_goal else []:
            style = _STYLE.get(g.outcome.value, "red" if g.outcome != Outcome.SUCCEEDED else "")
            table.add_row(
                robot.name,
                f"{g.index + 1}/{len(goals)}" + (f" ({g.task})" if g.task else ""),
                format_goal(g.x, g.y, g.final_heading, named=False),
                f"[{style}]{g.outcome.value}[/]" if style else g.outcome.value,
                f"{g.total_distance:.2f}",
                f"{g.elapsed_time:.2f}",
                g.message,
            )
        ok = sum(g.outcome == Outcome.SUCCEEDED for g in goals)
        table.add_row(
            f"[bold]{robot.name}[/]",
            "total",
            "",
            f"{ok}/{len(goals)} succeeded",
            f"{sum(g.total_distance for g in goals):.2f}",
            f"{sum(g.elapsed_time for g in goals):.2f}",
            detail,
            end_section=True,
        )
    return table
