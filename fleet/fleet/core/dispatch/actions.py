"""Actions out of the dispatch core: requests to robots' servers and notices for the report.

Requests (:class:`SendGoal`, :class:`CancelGoal`, :class:`SetTolerances`, :class:`GetResult`) are
carried out by the adapter, which feeds the answers back as events naming the same id. Notices
(:class:`TaskAssigned`, :class:`TaskAccepted`, :class:`StopReached`, :class:`TaskEnded`) only
inform (report, task log, the action server relaying a task).
"""

from __future__ import annotations

from dataclasses import dataclass

from fleet.core.report import Outcome


@dataclass(frozen=True, kw_only=True)
class SendGoal:
    """Send a NavigateToGoal goal whose goal id is ``request_id``.

    Attributes:
        robot: Robot name.
        task: Task id.
        request_id: Goal id (32 hex digits) of the request; answers name it.
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
        attempt: How many times the task has been sent, this one included.
        timeout: The goal timeout (s of ROS time) the core applies.
    """

    robot: str
    task: str
    request_id: str
    x: float
    y: float
    final_heading: float
    attempt: int
    timeout: float


@dataclass(frozen=True, kw_only=True)
class CancelGoal:
    """Cancel a goal on a robot's server (``_action/cancel_goal``).

    Attributes:
        robot: Robot name.
        task: Task id the cancel is about.
        goal_id: The goal id, or None for every goal on the server (resume resync).
        request_id: Id of this cancel request (:class:`~fleet.core.dispatch.events.CancelAnswered`).
        reason: Why (operator, timeout, abort, lost, resend).
    """

    robot: str
    task: str
    goal_id: str | None
    request_id: str
    reason: str


@dataclass(frozen=True, kw_only=True)
class SetTolerances:
    """Set the server's tolerances before a goal; None restores the server's own value.

    Attributes:
        robot: Robot name.
        task: Task id.
        request_id: Id of the request (:class:`~fleet.core.dispatch.events.TolerancesSet`).
        goal_tolerance: ``goal_tolerance`` (m), None for the server's original value.
        yaw_tolerance: ``yaw_tolerance`` (rad), None for the server's original value.
    """

    robot: str
    task: str
    request_id: str
    goal_tolerance: float | None
    yaw_tolerance: float | None


@dataclass(frozen=True, kw_only=True)
class GetResult:
    """Ask a server for a goal's result (``_action/get_result``).

    Attributes:
        robot: Robot name.
        task: Task id.
        goal_id: The goal to adopt, or a fresh id for a probe.
        probe: A liveness probe of a silent server (any answer is a sign of life).
    """

    robot: str
    task: str
    goal_id: str
    probe: bool = False


@dataclass(frozen=True, kw_only=True)
class TaskAssigned:
    """A task was queued on a robot (first assignment, or moved from another robot).

    Attributes:
        task: Task id.
        robot: The robot now holding it.
        previous: The robot it came from, or None.
        reason: Why it is there.
        predicted_finish: Predicted seconds from now until the robot has finished it.
        inserted: The dispatcher made the task up (a traffic side-step); ``reason`` says why.
        x: Goal x (m) of the task.
        y: Goal y (m) of the task.
    """

    task: str
    robot: str
    previous: str | None
    reason: str
    predicted_finish: float
    inserted: bool = False
    x: float = 0.0
    y: float = 0.0


@dataclass(frozen=True, kw_only=True)
class TaskAccepted:
    """A task's goal was accepted (the goal id lets a resumed run adopt it).

    Attributes:
        task: Task id.
        robot: Robot name.
        goal_id: The accepted goal id.
        started_ros: ROS time it was sent.
    """

    task: str
    robot: str
    goal_id: str
    started_ros: float


@dataclass(frozen=True, kw_only=True)
class StopReached:
    """A stop of a task with several stops succeeded; its next stop goes to the same robot.

    Attributes:
        task: Task id.
        robot: Robot name.
        stop: Index of the stop reached.
        total_distance: That goal's result ``total_distance`` (m).
        elapsed_time: That goal's result ``elapsed_time`` (s).
        finished_ros: ROS time it was reached.
    """

    task: str
    robot: str
    stop: int
    total_distance: float
    elapsed_time: float
    finished_ros: float


@dataclass(frozen=True, kw_only=True)
class Try:
    """One robot's failed try of a task that was then reassigned.

    Attributes:
        robot: Robot name.
        outcome: How the try ended.
        message: Detail.
    """

    robot: str
    outcome: Outcome
    message: str


@dataclass(frozen=True, kw_only=True)
class TaskEnded:
    """A task ended (exactly once per task).

    Attributes:
        task: Task id.
        robot: The robot it ended on, or None when it never had one.
        outcome: Terminal outcome.
        message: Detail for the report.
        success: The result's ``success``, None without a result.
        total_distance: The result's ``total_distance`` (m).
        elapsed_time: The result's ``elapsed_time`` (s).
        attempts: How many times it was sent (previous runs included).
        goal_id: The last accepted goal id, or None.
        started_ros: ROS time of the last send, or None when never sent.
        finished_ros: ROS time of the end.
        tries: Earlier failed tries on other robots (policy ``reassign``).
        was_current: It was its robot's current task when it ended (False: it ended while
            queued, or was never queued).
        inserted: The dispatcher made the task up (a traffic side-step), no submitted task.
        stop: Index of the stop it ended at (its last one when it succeeded).
        stop_distance: ``total_distance`` (m) of each stop reached in this session, in order.
        stop_elapsed: ``elapsed_time`` (s) of each stop reached in this session, in order.
    """

    task: str
    robot: str | None
    outcome: Outcome
    message: str
    success: bool | None = None
    total_distance: float = 0.0
    elapsed_time: float = 0.0
    attempts: int = 0
    goal_id: str | None = None
    started_ros: float | None = None
    finished_ros: float = 0.0
    tries: tuple[Try, ...] = ()
    was_current: bool = False
    inserted: bool = False
    stop: int = 0
    stop_distance: tuple[float, ...] = ()
    stop_elapsed: tuple[float, ...] = ()


#: Anything the core emits.
Action = (
    SendGoal | CancelGoal | SetTolerances | GetResult | TaskAssigned | TaskAccepted | StopReached
    | TaskEnded
)
