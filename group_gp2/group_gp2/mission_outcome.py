"""How the client's mission ends: goal outcomes, status names, the summary and exit statuses."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

from action_msgs.msg import GoalStatus

from group_gp2.log_format import format_totals

if TYPE_CHECKING:
    from group_gp2.goals import YamlGoal
    from group_gp2_interfaces.action import NavigateToGoal

EXIT_SUCCESS = 0
"""Exit status after the mission-complete summary."""

EXIT_GOAL_FAILED = 1
"""Exit status when a goal was rejected, failed, or the server vanished."""

EXIT_CONFIG_ERROR = 2
"""Exit status when goals.yaml is missing entries or has mistyped ones."""

EXIT_NO_SERVER = 3
"""Exit status when the action server never appeared within ``server_wait_timeout``."""

EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT)."""


class ActionStatus(IntEnum):
    """The ``action_msgs/GoalStatus`` codes by name, as the client's log lines print them."""

    UNKNOWN = GoalStatus.STATUS_UNKNOWN
    ACCEPTED = GoalStatus.STATUS_ACCEPTED
    EXECUTING = GoalStatus.STATUS_EXECUTING
    CANCELING = GoalStatus.STATUS_CANCELING
    SUCCEEDED = GoalStatus.STATUS_SUCCEEDED
    CANCELED = GoalStatus.STATUS_CANCELED
    ABORTED = GoalStatus.STATUS_ABORTED


def status_name(status: int) -> str:
    """Name a goal status code for the log.

    Args:
        status: ``GetResult`` response status (an ``action_msgs/GoalStatus`` code).

    Returns:
        ``"SUCCEEDED"``, ``"ABORTED"``, ...; the number itself for a code the message does not
        define.
    """
    try:
        return ActionStatus(status).name
    except ValueError:
        return str(status)


@dataclass(frozen=True)
class GoalOutcome:
    """The result of one goal as the client received it.

    Attributes:
        index: 1-based goal number.
        goal: The goal that was sent.
        status: Terminal ``action_msgs/GoalStatus`` code.
        success: ``result.success``.
        total_distance: ``result.total_distance`` (m).
        elapsed_time: ``result.elapsed_time`` (s).
    """

    index: int
    goal: YamlGoal
    status: int
    success: bool
    total_distance: float
    elapsed_time: float

    @classmethod
    def of(cls, index: int, goal: YamlGoal, response: NavigateToGoal.Impl.GetResultService.Response
           ) -> GoalOutcome:  # fmt: skip
        """The outcome of a goal from its ``GetResult`` response.

        Args:
            index: 1-based goal number.
            goal: The goal that was sent.
            response: The response: ``status`` and ``result``.

        Returns:
            The outcome.
        """
        r = response.result
        return cls(index, goal, response.status, bool(r.success), r.total_distance,
                   r.elapsed_time)  # fmt: skip

    @property
    def succeeded(self) -> bool:
        """True when the server reported success and the goal's status is ``SUCCEEDED``."""
        return self.success and self.status == GoalStatus.STATUS_SUCCEEDED

    @property
    def failure(self) -> str:
        """Why the goal failed, for the client's error line: status, success flag and totals."""
        return f"failed (status {status_name(self.status)}, success={self.success}). {self.totals}"

    @property
    def totals(self) -> str:
        """The result's totals as the log lines print them."""
        return format_totals(self.total_distance, self.elapsed_time)


def summary_lines(outcomes: list[GoalOutcome]) -> list[str]:
    """The mission-complete summary: one line per goal with its totals, then the sums.

    Args:
        outcomes: The succeeded goals, in order.

    Returns:
        The log lines, starting with ``"Mission complete. All 3 goals reached."``.
    """
    distance = sum(o.total_distance for o in outcomes)
    elapsed = sum(o.elapsed_time for o in outcomes)
    return [
        f"Mission complete. All {len(outcomes)} goals reached.",
        *(f"  Goal {o.index}: {o.goal.describe()} {o.totals}" for o in outcomes),
        f"  Total: {format_totals(distance, elapsed)}",
    ]
