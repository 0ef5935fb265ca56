"""The fleet's state machines as string enums (ROS-free).

Each value is the text the report JSON, the logs, the ``~/status`` DiagnosticArray and the CLI
show, so an enum member serialises and compares exactly as the string it replaced. A goal's state
is :class:`fleet.report.Outcome`; a server's liveness is :class:`fleet.rules.Liveness`.
"""

from __future__ import annotations

from enum import StrEnum


class RobotState(StrEnum):
    """The runner's phase for one robot (``_Robot.state``); shown as the robot's status.

    Attributes:
        IDLE: Created, the mission has not started.
        WAITING: Waiting for its action server (discovery, settle time, a held orphan).
        CONFIGURING: Setting per-goal tolerances on the server before sending.
        SENDING: A goal request is in flight.
        ACTIVE: The goal was accepted and runs.
        ADOPTING: On resume: following a goal a previous run left running on the server.
        RESYNCING: On resume: canceling whatever goal a dead runner left on the server.
        CANCELING: A cancel was sent; waiting for the goal's result.
        DONE: No work left; the view then shows :class:`RobotEnd`.
    """

    IDLE = "idle"
    WAITING = "waiting"
    CONFIGURING = "configuring"
    SENDING = "sending"
    ACTIVE = "active"
    ADOPTING = "adopting"
    RESYNCING = "resyncing"
    CANCELING = "canceling"
    DONE = "done"


class RobotEnd(StrEnum):
    """How a robot's work ended (``_Robot.final``), shown in place of :attr:`RobotState.DONE`.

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
        CANCELED: The operator canceled (``fleet cancel``).
        TIMEOUT: The run's ``--timeout`` stopped it.
        INTERRUPTED: Ctrl-C / SIGTERM stopped it.
    """

    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELED = "canceled"
    TIMEOUT = "timeout"
    INTERRUPTED = "interrupted"
