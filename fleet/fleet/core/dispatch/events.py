"""Events into the dispatch core: frozen records, each with the times it needs.

Every event carries ``now`` (steady, monotonic seconds: bounded waits) and ``ros_now`` (ROS time,
sim time under ``use_sim_time``, 0 when not known yet: goal timeouts and server silence). Answers
from a server name the request or goal id they answer; answers to an id that is no longer current
are stale and ignored.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from fleet.core.dispatch.states import Policy
from fleet.core.report import Outcome
from fleet.core.requests import RequestError, TaskRequest
from group_gp2.controller import Gains

#: The GP2 server's own position tolerance (m), which a task with none set gets.
DEFAULT_GOAL_TOLERANCE = Gains().goal_tolerance


@dataclass(frozen=True)
class Stop:
    """One stop of a multi-stop task: one GP2 goal.

    Attributes:
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
        goal_tolerance: Position tolerance to set on the server first, None for its own.
        yaw_tolerance: Heading tolerance to set on the server first, None for its own.
    """

    x: float
    y: float
    final_heading: float = 0.0
    goal_tolerance: float | None = None
    yaw_tolerance: float | None = None


#: Fields of a :class:`Task` that are those of its current stop.
STOP_FIELDS = ("x", "y", "final_heading", "goal_tolerance", "yaw_tolerance")


@dataclass(frozen=True, kw_only=True)
class Task:
    """A navigation task: one or more stops (GP2 goals, in order), for a named or any robot.

    A multi-stop task is one task: ``stops`` lists every stop, ``stop`` is the index of the
    current one and ``x`` ... ``yaw_tolerance`` are that stop's (set from ``stops`` when it is
    given). :meth:`at_stop` is the same task at another stop.

    Attributes:
        id: Unique task id.
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
        robot: The robot that must run it (pinned), or None for any robot (the dispatcher picks
            the earliest predicted completion and may move it when the robot is lost).
        goal_tolerance: Position tolerance to set on the server first, None for the server's own.
        yaw_tolerance: Heading tolerance to set on the server first, None for the server's own.
        timeout: Goal timeout (s of ROS time); None derives one from the predicted travel
            (:func:`fleet.core.dispatch.core.default_timeout`).
        on_failure: Failure policy (a :class:`Policy` or ``FailurePolicy`` or its string).
        goal_id: Resume: the goal id (32 hex digits) the task ran under in a previous run; the
            task is adopted (``get_result``) before anything is sent. Needs ``robot``.
        resumed: Resume: the task was sent in a previous run but not accepted (no id): every goal
            on the server is canceled before it is sent again.
        started_ros: Resume: ROS time the previous run sent it (its timeout counts from there).
        attempts: Resume: how many times previous runs sent it.
        stops: Every stop, in order; empty for a one-stop task (its stop is ``x``, ``y``, ...).
        stop: Index of the current stop in ``stops`` (resume: the first stop not done yet).
        priority: Higher runs first among a robot's queued tasks (never preempts a running one).
        earliest_start: Never sent before this ROS time (s; 0: no hold).
        deadline: Should be done by this ROS time (s; 0: none); a predicted finish later than
            it makes the task "at risk".
    """

    id: str
    x: float = 0.0
    y: float = 0.0
    final_heading: float = 0.0
    robot: str | None = None
    goal_tolerance: float | None = None
    yaw_tolerance: float | None = None
    timeout: float | None = None
    on_failure: Policy = Policy.ABORT_ROBOT
    goal_id: str | None = None
    resumed: bool = False
    started_ros: float | None = None
    attempts: int = 0
    stops: tuple[Stop, ...] = ()
    stop: int = 0
    priority: int = 0
    earliest_start: float = 0.0
    deadline: float = 0.0

    def __post_init__(self) -> None:
        """Validate the fields, take the current stop's fields from ``stops``, normalise the policy.

        Raises:
            ValueError: A field is out of range, naming the task and the field.
        """
        where = f"task {self.id!r}"
        if not self.id:
            raise ValueError("task id must not be empty")
        object.__setattr__(self, "stops", tuple(self.stops))
        if self.stops:
            if not 0 <= self.stop < len(self.stops):
                raise ValueError(
                    f"{where}: stop must be in 0..{len(self.stops) - 1}, got {self.stop!r}"
                )
            for name in STOP_FIELDS:
                object.__setattr__(self, name, getattr(self.stops[self.stop], name))
        elif self.stop != 0:
            raise ValueError(f"{where}: stop {self.stop} of a task without stops")
        for name in ("earliest_start", "deadline"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{where}: {name} must be >= 0 and finite, got {value!r}")
        for name in ("x", "y", "final_heading"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{where}: {name} must be finite, got {getattr(self, name)!r}")
        for name in ("goal_tolerance", "yaw_tolerance", "timeout"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{where}: {name} must be positive and finite, got {value!r}")
        try:
            object.__setattr__(self, "on_failure", Policy(self.on_failure))
        except ValueError:
            allowed = ", ".join(p.value for p in Policy)
            raise ValueError(
                f"{where}: on_failure must be one of {allowed}, got {self.on_failure!r}"
            ) from None
        if self.goal_id is not None:
            try:
                ok = len(bytes.fromhex(self.goal_id)) == 16
            except ValueError:
                ok = False
            if not ok:
                raise ValueError(f"{where}: goal_id must be 32 hex digits, got {self.goal_id!r}")
            if self.robot is None:
                raise ValueError(
                    f"{where}: a goal id from a previous run needs the robot that ran it"
                )
        if self.attempts < 0:
            raise ValueError(f"{where}: attempts must be >= 0, got {self.attempts}")

    @property
    def all_stops(self) -> tuple[Stop, ...]:
        """Every stop in order (a one-stop task: its own pose and tolerances)."""
        if self.stops:
            return self.stops
        return (Stop(self.x, self.y, self.final_heading, self.goal_tolerance, self.yaw_tolerance),)

    @property
    def last_stop(self) -> bool:
        """Whether the current stop is the task's last."""
        return self.stop >= len(self.stops) - 1

    @property
    def loose(self) -> bool:
        """Whether the current stop's position tolerance is wider than the server's default.

        The robot may then succeed that far short of the stop, still driving: the stop's pose
        says little of where it ends up.
        """
        return self.goal_tolerance is not None and self.goal_tolerance > DEFAULT_GOAL_TOLERANCE

    @property
    def end_pose(self) -> tuple[float, float, float]:
        """``(x, y, final_heading)`` of the task's last stop: where the robot is once it is done."""
        last = self.all_stops[-1]
        return (last.x, last.y, last.final_heading)

    def at_stop(self, index: int) -> Task:
        """The same task with stop ``index`` current (a one-stop task: index 0 only).

        Args:
            index: Stop index.

        Returns:
            The task, its ``x`` ... ``yaw_tolerance`` those of that stop.

        Raises:
            ValueError: No such stop.
        """
        if index == self.stop:
            return self
        return dataclasses.replace(self, stop=index)

    def remaining(self) -> list[Task]:
        """The task at each stop from the current one on (what is left to drive, in order).

        Returns:
            One task per stop left, the current one first.
        """
        return [self.at_stop(i) for i in range(self.stop, max(len(self.stops), 1))]

    @classmethod
    def of_request(cls, request: TaskRequest, task_id: str, on_failure: Policy) -> Task:
        """The task of a validated request: its stops, priority, earliest start and deadline.

        Args:
            request: What :func:`fleet.core.requests.validate_request` returned.
            task_id: The task's id.
            on_failure: Its failure policy.

        Returns:
            The task (tolerances of 0: the server's own; a one-stop request gives a task
            without ``stops``, as every one-stop way in always did).

        Raises:
            RequestError: A stop the task refuses (naming the stop).
        """
        stops = []
        for i, s in enumerate(request.stops):
            try:
                stops.append(
                    Stop(
                        x=s.x,
                        y=s.y,
                        final_heading=s.final_heading,
                        goal_tolerance=s.goal_tolerance or None,
                        yaw_tolerance=s.yaw_tolerance or None,
                    )
                )
                cls(id=task_id, stops=(stops[-1],))  # the task's own checks, per stop
            except ValueError as exc:
                raise RequestError([(f"stops[{i}]", str(exc))]) from None
        return cls(
            id=task_id,
            robot=request.robot,
            **{name: getattr(stops[0], name) for name in STOP_FIELDS},
            on_failure=on_failure,
            stops=tuple(stops) if len(stops) > 1 else (),
            priority=request.priority,
            earliest_start=request.earliest_start,
            deadline=request.deadline,
        )


@dataclass(frozen=True, kw_only=True)
class Event:
    """Base of every event.

    Attributes:
        now: Steady (monotonic) seconds.
        ros_now: ROS time (s), 0 when not known yet.
    """

    now: float
    ros_now: float


@dataclass(frozen=True, kw_only=True)
class TaskSubmitted(Event):
    """A task enters the dispatcher (queued on its robot, or on the best robot for "any").

    Attributes:
        task: The task.
    """

    task: Task


@dataclass(frozen=True, kw_only=True)
class ServerReady(Event):
    """A robot's action server became discoverable (a transition, not a poll).

    Attributes:
        robot: Robot name.
    """

    robot: str


@dataclass(frozen=True, kw_only=True)
class ServerGone(Event):
    """A robot's action server is no longer discoverable; lost after ``lost_grace`` seconds.

    Attributes:
        robot: Robot name.
    """

    robot: str


@dataclass(frozen=True, kw_only=True)
class ServerExited(Event):
    """The process of a robot's server exited: its running goal is lost at once.

    Attributes:
        robot: Robot name.
        why: What happened (label and exit code).
    """

    robot: str
    why: str


@dataclass(frozen=True, kw_only=True)
class TolerancesSet(Event):
    """Answer to :class:`~fleet.core.dispatch.actions.SetTolerances`.

    Attributes:
        robot: Robot name.
        request_id: The request answered.
        ok: The server applied every value.
        message: Why not, when not.
    """

    robot: str
    request_id: str
    ok: bool
    message: str = ""


@dataclass(frozen=True, kw_only=True)
class GoalAccepted(Event):
    """The server accepted the goal request ``request_id`` (which is also the goal id).

    Attributes:
        robot: Robot name.
        request_id: The goal request answered.
    """

    robot: str
    request_id: str


@dataclass(frozen=True, kw_only=True)
class GoalRejected(Event):
    """The server rejected the goal request ``request_id``.

    Attributes:
        robot: Robot name.
        request_id: The goal request answered.
        message: Detail.
    """

    robot: str
    request_id: str
    message: str = "goal rejected by the server"


@dataclass(frozen=True, kw_only=True)
class RequestFailed(Event):
    """A goal or result request failed in the middleware (its future raised): the goal is lost.

    Attributes:
        robot: Robot name.
        request_id: The goal id the request was about.
        message: The error.
    """

    robot: str
    request_id: str
    message: str


@dataclass(frozen=True, kw_only=True)
class Feedback(Event):
    """Feedback of a goal.

    Attributes:
        robot: Robot name.
        goal_id: The goal.
        pose: ``(x, y, yaw)`` of ``current_pose``.
        distance_remaining: Metres left.
    """

    robot: str
    goal_id: str
    pose: tuple[float, float, float]
    distance_remaining: float


@dataclass(frozen=True, kw_only=True)
class Result(Event):
    """A ``get_result`` answer: a goal's terminal status, or a probe's (status UNKNOWN).

    Attributes:
        robot: Robot name.
        goal_id: The goal (or probe) id asked about.
        status: ``action_msgs/GoalStatus`` code (:class:`~fleet.core.dispatch.states.GoalStatus`).
        success: The result's ``success``.
        total_distance: The result's ``total_distance`` (m).
        elapsed_time: The result's ``elapsed_time`` (s).
    """

    robot: str
    goal_id: str
    status: int
    success: bool = False
    total_distance: float = 0.0
    elapsed_time: float = 0.0


@dataclass(frozen=True, kw_only=True)
class CancelAnswered(Event):
    """Answer to a :class:`~fleet.core.dispatch.actions.CancelGoal` (only the resync waits for it).

    Attributes:
        robot: Robot name.
        request_id: The cancel request answered.
        canceling: How many goals the server is canceling.
    """

    robot: str
    request_id: str
    canceling: int


@dataclass(frozen=True, kw_only=True)
class Tick(Event):
    """Supervision step (the adapter ticks at 10 Hz of steady time): every bounded wait."""


@dataclass(frozen=True, kw_only=True)
class OperatorCancel(Event):
    """Cancel a task, or stop a robot, or (neither given) stop every robot.

    A queued task ends at once without any request to a server; a running one is canceled on
    its robot. Stopping a robot cancels its running goal, ends its pinned queued tasks with
    ``outcome``, moves its "any robot" queued tasks to the other robots and puts it out of
    service; stopping every robot ends every task with ``outcome``.

    Attributes:
        task: Task id to cancel.
        robot: Robot to stop.
        outcome: ``operator_canceled``, ``mission_timeout`` or ``interrupted``.
        reason: Message recorded with it.
    """

    task: str | None = None
    robot: str | None = None
    outcome: Outcome = Outcome.OPERATOR_CANCELED
    reason: str = "canceled by the operator"

    def __post_init__(self) -> None:
        """Check that at most one target is named.

        Raises:
            ValueError: Both a task and a robot were given.
        """
        if self.task is not None and self.robot is not None:
            raise ValueError("OperatorCancel: give a task or a robot, not both")


@dataclass(frozen=True, kw_only=True)
class RobotInService(Event):
    """An operator puts a robot that was out of service back into service.

    The robot takes tasks again: new "any robot" tasks may be queued on it and pinned ones are
    accepted. A robot still stopping its last goal takes the next one once that goal has ended.
    Nothing happens once the mission was aborted or every robot was stopped.

    Attributes:
        robot: Robot name.
    """

    robot: str
