"""The GP2 log formats of goals, poses and result totals, as the course's example output shows them.

Used by the server's and the client's log lines (and by other tools that print GP2 goals), so each
shape is written once.
"""

from __future__ import annotations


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
