"""The GP2 log formats of goals, poses and result totals, as the course's example output shows them.

Used by the server's and the client's log lines (and by other tools that print GP2 goals), so each
shape is written once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from group_gp2.controller import Gains


def format_goal(x: float, y: float, final_heading: float, *, named: bool = True) -> str:
    """Format a goal with two decimals.

    Args:
        x: Goal x (m, odom frame).
        y: Goal y (m, odom frame).
        final_heading: Final heading (rad).
        named: Label the heading (``final_heading=h``); False gives the bare triple of the
            client's "Loaded 3 goals" line.

    Returns:
        ``"(5.00, 0.00, final_heading=0.00)"``, or ``"(5.00, 0.00, 0.00)"`` with ``named=False``.
    """
    heading = f"final_heading={final_heading:.2f}" if named else f"{final_heading:.2f}"
    return f"({x:.2f}, {y:.2f}, {heading})"


def format_pose(x: float, y: float, yaw: float) -> str:
    """Format a robot pose for the progress lines (two decimals).

    Args:
        x: Robot x (m, odom frame).
        y: Robot y (m, odom frame).
        yaw: Robot heading (rad).

    Returns:
        ``"pose=(0.50, 0.00, yaw=0.01)"``.
    """
    return f"pose=({x:.2f}, {y:.2f}, yaw={yaw:.2f})"


def format_totals(total_distance: float, elapsed_time: float) -> str:
    """Format the totals of a NavigateToGoal result.

    Args:
        total_distance: Path length travelled during the goal (m).
        elapsed_time: The goal's wall-clock duration (s).

    Returns:
        ``"total_distance=1.50, elapsed_time=0.30s"``.
    """
    return f"total_distance={total_distance:.2f}, elapsed_time={elapsed_time:.2f}s"


def format_accepted(x: float, y: float, final_heading: float, normalized: float) -> str:
    """Format an accepted goal, noting a final heading normalised to ``[-pi, pi]``.

    Args:
        x: Goal x (m, odom frame).
        y: Goal y (m, odom frame).
        final_heading: Final heading as requested (rad).
        normalized: The same heading normalised (rad).

    Returns:
        ``"(5.00, 0.00, final_heading=0.00)"``, followed by ``" (final_heading 7.0 rad
        normalised to 0.7168... rad)"`` when the two headings differ.
    """
    if normalized == final_heading:
        return format_goal(x, y, final_heading)
    note = f"(final_heading {final_heading!r} rad normalised to {normalized!r} rad)"
    return f"{format_goal(x, y, normalized)} {note}"


def format_progress(x: float, y: float, yaw: float, error: str, v: float, w: float) -> str:
    """Format the server's throttled progress line of a control step (after its phase tag).

    Args:
        x: Robot x (m, odom frame).
        y: Robot y (m, odom frame).
        yaw: Robot heading (rad).
        error: The phase's error term, formatted (``"rho=7.52"``, ``"yaw_error=0.120"``).
        v: Commanded linear velocity (m/s).
        w: Commanded angular velocity (rad/s).

    Returns:
        ``"pose=(0.48, 0.01, yaw=0.01) rho=7.52 cmd=(v=0.50, w=0.01)"``.
    """
    return f"{format_pose(x, y, yaw)} {error} cmd=(v={v:.2f}, w={w:.2f})"


def format_setup(gains: Gains, odom_topic: str, cmd_topic: str, sim_time: bool) -> str:
    """Format the server's second start-up line: tolerances, topics and clock.

    Args:
        gains: The gains and tolerances in force.
        odom_topic: The resolved odometry topic.
        cmd_topic: The resolved command topic.
        sim_time: True when the node clock follows ``/clock``.

    Returns:
        ``"Tolerances: goal_tolerance=0.1 m, yaw_tolerance=0.05 rad; odometry '...', commands
        '...'"``, with ``"; use_sim_time: following /clock"`` under sim time.
    """
    return (
        f"Tolerances: goal_tolerance={gains.goal_tolerance} m, yaw_tolerance={gains.yaw_tolerance} "
        f"rad; odometry '{odom_topic}', commands '{cmd_topic}'"
        + ("; use_sim_time: following /clock" if sim_time else "")
    )
