"""States of a robot in the dispatch core, failure policies and goal status codes (no ROS)."""

from __future__ import annotations

from enum import IntEnum, StrEnum

from fleet.report import Outcome


class RobotState(StrEnum):
    """Phase of one robot. Every phase but IDLE and OUT_OF_SERVICE ends within a bound.

    Attributes:
        IDLE: No task; the next submitted or reassigned task starts at once.
        WAITING: A task is current; waiting (``server_timeout``) for the server to be ready for
            ``settle`` seconds and for any hold to pass.
        CONFIGURING: A SetTolerances request is out (``server_timeout``).
        SENDING: A goal request is out (``request_timeout`` per request, ``request_retries``
            resends, ``lost_grace`` undiscoverable).
        ACTIVE: The goal runs (goal timeout on ROS time; server silence; ``lost_grace``).
        ADOPTING: A goal left running by a previous run is followed through ``get_result``
            (same bounds as ACTIVE).
        CANCELING: A cancel is out; waiting for the goal's result (``cancel_bound``).
        RESYNCING: On resume without a goal id: a cancel of every goal on the server is out
            (``cancel_bound``).
        OUT_OF_SERVICE: Stopped by a failure policy, an operator cancel or a mission abort; takes
            no more tasks.
    """

    IDLE = "idle"
    WAITING = "waiting"
    CONFIGURING = "configuring"
    SENDING = "sending"
    ACTIVE = "active"
    ADOPTING = "adopting"
    CANCELING = "canceling"
    RESYNCING = "resyncing"
    OUT_OF_SERVICE = "out_of_service"


class Policy(StrEnum):
    """What happens when a task fails: :class:`fleet.mission.FailurePolicy` plus ``reassign``.

    The values equal ``FailurePolicy``'s, so either enum (or its string) may be given.

    Attributes:
        CONTINUE: The robot goes on with its next task.
        ABORT_ROBOT: The robot goes out of service; its pinned queued tasks are skipped, its
            "any robot" queued tasks move to the other robots.
        ABORT_MISSION: Every other robot's running goal is canceled (``aborted``), every queued
            task is skipped and every robot goes out of service.
        REASSIGN: The failed task is queued on another robot that has not tried it yet (at most
            once per robot; earliest predicted completion); the robot that failed goes on. When
            no robot is left the task ends with its last failure.
    """

    CONTINUE = "continue"
    ABORT_ROBOT = "abort_robot"
    ABORT_MISSION = "abort_mission"
    REASSIGN = "reassign"


class GoalStatus(IntEnum):
    """``action_msgs/GoalStatus`` codes (kept here so that the core imports no ROS)."""

    UNKNOWN = 0
    ACCEPTED = 1
    EXECUTING = 2
    CANCELING = 3
    SUCCEEDED = 4
    CANCELED = 5
    ABORTED = 6


#: Outcomes to which the failure policy applies (the runner's ``_FAILURES``).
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
