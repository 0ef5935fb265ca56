"""The fleet's state machines as string enums (ROS-free).

Each value is the text the report JSON, the logs, the ``~/status`` DiagnosticArray and the CLI
show, so an enum member serialises and compares exactly as the string it replaced. A goal's state
is :class:`fleet.core.report.Outcome`; a server's liveness is :class:`fleet.core.rules.Liveness`.
"""

from __future__ import annotations

from enum import StrEnum


class RobotState(StrEnum):
    """Phase of one robot in the dispatch core (:mod:`fleet.core.dispatch`); shown as its status.

    Every phase but IDLE and OUT_OF_SERVICE ends within a bound
    (:class:`fleet.core.dispatch.DispatchConfig`). Once a mission robot has no work left, the view
    shows its :class:`RobotEnd` instead.

    Attributes:
        IDLE: No task; the next submitted or reassigned task starts at once.
        WAITING: A task is current; waiting (``server_timeout``) for the server to be ready for
            ``settle`` seconds and for any hold to pass.
        BLOCKED: Traffic: the current goal's predicted path crosses space another robot holds;
            the robot stands still until it is free (re-checked on every feedback, result and
            tick). Bounded by the blockers: a moving one ends its goal, a cycle of waits or a
            parked robot with no more goals is resolved by a side-step, or fails the robots
            once no other robot is busy (:mod:`fleet.core.traffic`).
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
    BLOCKED = "blocked"
    CONFIGURING = "configuring"
    SENDING = "sending"
    ACTIVE = "active"
    ADOPTING = "adopting"
    CANCELING = "canceling"
    RESYNCING = "resyncing"
    OUT_OF_SERVICE = "out_of_service"


class RobotEnd(StrEnum):
    """How a mission robot's work ended, shown in place of its :class:`RobotState` once done.

    Attributes:
        DONE: Every goal ran to its own end.
        ABORTED: Stopped by a failure policy (its own or another robot's ``abort_mission``).
        CANCELED: Canceled by the operator (``fleet cancel``).
        TIMEOUT: Stopped by the run's ``--timeout``.
        INTERRUPTED: Stopped by Ctrl-C / SIGTERM of the run.
    """

    DONE = "done"
    ABORTED = "aborted"
    CANCELED = "canceled"
    TIMEOUT = "timeout"
    INTERRUPTED = "interrupted"


class MissionState(StrEnum):
    """The state of a whole run (``Report.state``, the CLI's ``Result:`` line).

    Attributes:
        RUNNING: Goals are open (also the state of a report a crashed run left).
        SUCCEEDED: Every goal succeeded.
        FAILED: Some goal ended in another outcome, none by a run-level stop.
        COLLIDED: Robots collided in the sim (no run-level stop); never ``succeeded``, even when
            every goal was reached (``fleet.core.contacts``).
        CANCELED: The operator canceled (``fleet cancel``).
        TIMEOUT: The run's ``--timeout`` stopped it.
        INTERRUPTED: Ctrl-C / SIGTERM stopped it.
    """

    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    COLLIDED = "collided"
    CANCELED = "canceled"
    TIMEOUT = "timeout"
    INTERRUPTED = "interrupted"
