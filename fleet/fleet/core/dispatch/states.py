"""Failure policies, failure outcomes and goal status codes of the dispatch core (no ROS).

The robot phases are :class:`fleet.core.states.RobotState` (re-exported here).
"""

from __future__ import annotations

from enum import IntEnum

from fleet.core.mission import FailurePolicy
from fleet.core.report import Outcome
from fleet.core.states import RobotState

__all__ = ["FAILURES", "SERVER_LOSSES", "GoalStatus", "Policy", "RobotState"]


#: Failure policies of a task: the mission's :class:`fleet.core.mission.FailurePolicy`
#: (``continue``, ``abort_robot``, ``abort_mission``, ``reassign``). ``abort_robot`` puts the
#: robot out of service (its pinned queued tasks are skipped, its "any robot" ones move to the
#: other robots); ``reassign`` queues the failed task on another robot that has not tried it yet
#: (at most once per robot, earliest predicted completion) while the robot that failed goes on;
#: with no robot left the task ends with its last failure.
Policy = FailurePolicy


class GoalStatus(IntEnum):
    """``action_msgs/GoalStatus`` codes (kept here so that the core imports no ROS)."""

    UNKNOWN = 0
    ACCEPTED = 1
    EXECUTING = 2
    CANCELING = 3
    SUCCEEDED = 4
    CANCELED = 5
    ABORTED = 6


#: Outcomes to which the failure policy applies.
FAILURES = frozenset(
    {
        Outcome.FAILED,
        Outcome.CANCELED,
        Outcome.TIMEOUT,
        Outcome.REJECTED,
        Outcome.LOST,
        Outcome.NO_SERVER,
    }
)
#: Outcomes that mark the robot's server as lost (its "any robot" queued tasks move away).
SERVER_LOSSES = frozenset({Outcome.LOST, Outcome.NO_SERVER})
