"""The three goals of goals.yaml as the client loads them: names, the goal, the config error."""

from __future__ import annotations

from dataclasses import dataclass

from group_gp2.log_format import format_goal
from group_gp2_interfaces.action import NavigateToGoal

GOAL_NAMES = ("goal1", "goal2", "goal3")
"""The three goal blocks of goals.yaml, in mission order."""

GOAL_FIELDS = ("x", "y", "final_heading")
"""The fields of one goal block."""


class GoalsConfigError(ValueError):
    """The goal parameters did not all come, correctly typed, from the parameters file."""


@dataclass(frozen=True)
class YamlGoal:
    """One goal block (``goal1`` ... ``goal3``) of goals.yaml, as the client sends it.

    Attributes:
        x: Goal x in the odom frame (m).
        y: Goal y in the odom frame (m).
        final_heading: Desired yaw at the goal (rad).
    """

    x: float
    y: float
    final_heading: float

    def describe(self, *, named: bool = True) -> str:
        """Format the goal for the client's log lines.

        Args:
            named: Label the heading (``final_heading=h``); False for the "Loaded 3 goals" line.

        Returns:
            The :func:`group_gp2.log_format.format_goal` text, e.g.
            ``"(5.00, 0.00, final_heading=0.00)"``.
        """
        return format_goal(self.x, self.y, self.final_heading, named=named)

    def to_msg(self) -> NavigateToGoal.Goal:
        """The goal as the action's goal message.

        Returns:
            ``goal_position`` (x, y, z = 0) and ``final_heading``.
        """
        msg = NavigateToGoal.Goal()
        msg.goal_position.x, msg.goal_position.y, msg.goal_position.z = self.x, self.y, 0.0
        msg.final_heading = self.final_heading
        return msg


def goals_error(missing: list[str], invalid: list[str], goals_file: str | None) -> str:
    """The error line of goal parameters that did not all come, valid, from the file.

    Args:
        missing: Parameter names absent from the file.
        invalid: Parameter names with why each is invalid.
        goals_file: The parameters file given with ``--params-file``, or None.

    Returns:
        The message naming every missing or invalid key, the file and the expected layout.
    """
    source = goals_file or "the parameters file (none was given with --params-file)"
    problems = []
    if missing:
        problems.append("missing: " + ", ".join(missing))
    if invalid:
        problems.append("invalid: " + ", ".join(invalid))
    return (
        f"Goals not loaded from {source}: {'; '.join(problems)}. Expected blocks "
        "goal1..goal3 under '/**: ros__parameters:', each with x, y and final_heading "
        "written as floats (e.g. 5.0, not 5). No goal will be sent."
    )


def params_file_from_args(args: list[str] | None) -> str | None:
    """Find the last ``--params-file`` given on a ROS command line.

    Args:
        args: Command-line arguments (``sys.argv`` style), or None.

    Returns:
        The path after the last ``--params-file``, or None.
    """
    found = None
    for i, arg in enumerate(args or []):
        if arg == "--params-file" and i + 1 < len(args):
            found = args[i + 1]
    return found
