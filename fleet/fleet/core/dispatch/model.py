"""The dispatch core's data: bounds, the status it shows, and the per-robot / per-task records.

No rules here (they are in :mod:`fleet.core.dispatch.core` and the modules it names); the records
are internal to the core (:class:`TaskRecord`, :class:`RobotRecord`), :class:`DispatchConfig` and
:class:`RobotStatus` are public (exported by :mod:`fleet.core.dispatch`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fleet.core.dispatch import actions as act
from fleet.core.dispatch import events as ev
from fleet.core.dispatch.states import RobotState
from fleet.core.mission import default_timeout as mission_default_timeout
from fleet.core.mission import predicted_travel_time
from fleet.core.report import Outcome
from fleet.core.rules import ServerSilence
from fleet.core.traffic import Space
from fleet.core.traffic.coordinator import SectionView

#: ``(x, y, yaw)`` in the ``odom`` frame.
Pose = tuple[float, float, float]
#: Predicted seconds for a robot at a pose to complete a task.
Eta = Callable[[Pose, ev.Task], float]
#: Predicted ``(x, y)`` positions, shape ``(n, 2)``, of a robot at a pose driving to a task.
PathFn = Callable[[Pose, ev.Task], np.ndarray]
#: Predicted pose in which a robot at a pose comes to rest after a task.
RestFn = Callable[[Pose, ev.Task], Pose]

#: States in which a goal request is out or a goal runs on the server.
IN_FLIGHT = (RobotState.SENDING, RobotState.ACTIVE, RobotState.ADOPTING, RobotState.CANCELING)
#: States with a current task of which nothing reached the server yet.
NOT_SENT = (
    RobotState.WAITING, RobotState.BLOCKED, RobotState.CONFIGURING, RobotState.RESYNCING,
)  # fmt: skip
#: States of a current task that has not been started (it may still move to another robot).
UNSTARTED = (RobotState.WAITING, RobotState.BLOCKED)
#: ``RobotRecord`` fields the robot choice reads (queue ETA, queue-end pose, eligibility): setting
#: one marks the robot for a refresh of its entry in the choice cache.
CHOICE_FIELDS = frozenset({"pose", "current", "queue", "queued_eta", "stop", "state", "lost"})


def travel_time(pose: Pose, task: ev.Task) -> float:
    """Default ETA: :func:`fleet.core.mission.predicted_travel_time` (the GP2 speed limits).

    Args:
        pose: ``(x, y, yaw)`` the robot starts from.
        task: The task (``x``, ``y``, ``final_heading``).

    Returns:
        Seconds.
    """
    return predicted_travel_time(pose, task)


def goal_pose(pose: Pose, task: ev.Task) -> Pose:
    """Default rest pose: the task's last goal pose itself (for an ETA without ``rest_pose``).

    Args:
        pose: ``(x, y, yaw)`` the robot starts from (unused).
        task: The task.

    Returns:
        ``(x, y, final_heading)`` of the task's last stop.
    """
    del pose
    return task.end_pose


def default_timeout(pose: Pose, task: ev.Task) -> float:
    """Goal timeout of a task that gives none: :func:`fleet.core.mission.default_timeout`.

    Args:
        pose: ``(x, y, yaw)`` the goal starts from.
        task: The task.

    Returns:
        ``TIMEOUT_FACTOR * travel_time + TIMEOUT_MARGIN`` seconds.
    """
    return mission_default_timeout(pose, task)


@dataclass(frozen=True, kw_only=True)
class DispatchConfig:
    """Bounds of the dispatch rules (defaults: those of ``fleet run``).

    Attributes:
        server_timeout: Steady s to wait for a server to be ready (``no_server``) and for a
            SetTolerances answer (``rejected``).
        settle: Steady s a server must have been ready before the first request to it.
        request_timeout: Steady s to wait for the answer to a goal request before resending it.
        request_retries: Resends of an unanswered goal request before ``no_server``.
        hold: Steady s before the next goal after a lost goal or a resend (lets a cancel land).
        lost_grace: Steady s a server may be undiscoverable before it is lost.
        cancel_bound: Steady s to wait for the result after a cancel, or for the answer to the
            resume resync.
        feedback_timeout: :class:`fleet.core.rules.ServerSilence` threshold.
        stalled_bound: :class:`fleet.core.rules.ServerSilence` stalled bound.
        traffic: Traffic management: ``"spacetime"`` (or True or ``"on"``, the default: claims,
            critical sections and passing orders, :mod:`fleet.core.traffic.coordinator`),
            ``"zones"`` (zone reservations of whole paths) or ``"off"`` (or False: every robot
            drives as if alone).
        traffic_margin: Clearance (m) added around the ROSbot body's circle.
        traffic_bounds: ``(x_min, x_max, y_min, y_max)`` a side-step must stay inside (the
            mission's workspace), None for anywhere.
        traffic_sidesteps: Side-steps a robot may make until its own submitted goal, or one of a
            robot it freed, starts; beyond that the conflict counts as unresolvable.
    """

    server_timeout: float = 30.0
    settle: float = 1.0
    request_timeout: float = 5.0
    request_retries: int = 2
    hold: float = 1.0
    lost_grace: float = 2.0
    cancel_bound: float = 5.0
    feedback_timeout: float = 5.0
    stalled_bound: float = 30.0
    traffic: bool | str = True
    traffic_margin: float = 0.10
    traffic_bounds: tuple[float, float, float, float] | None = None
    traffic_sidesteps: int = 3


@dataclass(frozen=True, kw_only=True)
class RobotStatus:
    """What the status topic and the view show for one robot.

    Attributes:
        name: Robot name.
        state: Its phase.
        current: Current task id, or None.
        queue: Queued task ids, next first.
        predicted_finish: Predicted seconds until its queue is done.
        pose: Last known pose.
        distance_remaining: Last feedback's distance remaining, NaN without one.
        lost: Its server counts as lost.
        stopped: Why it is out of service ("" when in service).
        stop_outcome: The outcome its stop gives its remaining tasks (``skipped`` for a failure
            policy or a mission abort, else the operator cancel's), None when in service.
        silence: Its server-silence watch (probes, last sign of life).
        waits_for: Traffic: the robots whose held space its next goal's path crosses (BLOCKED).
        held: Traffic: the space it holds (None with traffic off).
        wanted: Traffic: the space its blocked goal's path needs (None unless BLOCKED).
        traffic_note: Traffic ``spacetime``: ``waiting for r3 at section 2`` while it waits or
            drives to a hold point ("" otherwise).
        sections: Traffic ``spacetime``: the critical sections ahead where it passes second
            (:class:`fleet.core.traffic.coordinator.SectionView`), for the markers and the bag.
        hold_point: Traffic ``spacetime``: where it waits (the end of its claim short of its
            goal) while it has a traffic note, else None.
    """

    name: str
    state: RobotState
    current: str | None
    queue: tuple[str, ...]
    predicted_finish: float
    pose: Pose
    distance_remaining: float
    lost: bool
    stopped: str
    stop_outcome: Outcome | None = None
    silence: ServerSilence | None = None
    waits_for: tuple[str, ...] = ()
    held: Space | None = None
    wanted: Space | None = None
    traffic_note: str = ""
    sections: tuple[SectionView, ...] = ()
    hold_point: tuple[float, float] | None = None


@dataclass
class TaskRecord:
    """A task's progress (internal).

    Attributes:
        spec: The submitted task.
        robot: The robot holding it.
        ended: It ended (a TaskEnded was emitted).
        attempts: Sends so far (previous runs included).
        goal_id: Last accepted goal id.
        adopt_id: Goal id still to adopt (resume).
        resync: Cancel every goal on the server before sending (resume without an id).
        started_ros: ROS time of the last send.
        tries: Failed tries of the reassign policy.
        inserted: Why the dispatcher inserted it (a traffic side-step), "" for submitted ones.
        sent: ``(ROS time, predicted seconds)`` of its last send in this session: the running
            task's ETA counts down from it instead of a rollout from every feedback pose.
        rest: Predicted pose the robot comes to rest in after it, from the pose its prediction
            started at (the previous task's ``rest``, or where the robot was when it was
            sent); the next queued task's prediction starts here. None until predicted.
        overran: Its running goal overran its prediction (the re-plan is done once per send).
        arrival: Its arrival number (queue order among equal priority and risk).
        done: ``(total_distance, elapsed_time)`` of each stop reached in this session.
        lifted: A traffic hold the dispatcher canceled because the way on became free: its
            canceled result ends it as reached.
    """

    spec: ev.Task
    robot: str | None = None
    ended: bool = False
    attempts: int = 0
    goal_id: str | None = None
    adopt_id: str | None = None
    resync: bool = False
    started_ros: float | None = None
    tries: list[act.Try] = field(default_factory=list)
    inserted: str = ""
    sent: tuple[float, float] | None = None
    rest: Pose | None = None
    overran: bool = False
    arrival: int = 0
    done: list[tuple[float, float]] = field(default_factory=list)
    lifted: bool = False

    @property
    def end(self) -> Pose:
        """Where the robot is predicted to be once it is done: :attr:`rest`, else its last goal."""
        return self.rest or self.spec.end_pose

    @property
    def movable(self) -> bool:
        """Whether the task was given to any robot and no stop ran yet (it may move)."""
        return self.spec.robot is None and not self.done and self.spec.stop == 0


@dataclass
class RobotRecord:
    """One robot's state machine data (internal).

    Attributes:
        name: Robot name.
        index: Position among the robots (tie break).
        pose: Last known pose (start pose, then feedback).
        silence: Server silence watch during a goal.
        state: Phase.
        queue: ``(task id, predicted seconds from the previous task's goal)``, next first.
        queued_eta: Sum of the queue's predictions.
        current: Current task id.
        ready: The server is discoverable.
        ready_since: Steady time it became so.
        not_ready_since: Steady time it stopped being so (None: discoverable or never seen).
        lost: The server counts as lost (no "any robot" tasks while a healthy robot exists).
        stop: ``(outcome, reason)`` once it is being put out of service.
        deadline: Steady deadline of the WAITING / CONFIGURING / RESYNCING wait.
        hold_until: Steady time before which no request is sent.
        request_id: Id of the request in flight (goal, tolerances, resync cancel).
        accepted: The goal ``request_id`` is known to the server (accepted or adopted).
        tries: Goal requests sent for the current task on this robot.
        request_deadline: Steady deadline for the answer to the goal request.
        timeout: Goal timeout (s, ROS time) of the current goal.
        ros_deadline: ROS deadline of the current goal (None until ROS time is known).
        pending: Outcome to record when the canceled goal ends.
        pending_msg: Its message.
        cancel_deadline: Steady deadline for the result after a cancel.
        probes: Ids of the probes sent during the current goal.
        applied: Tolerances set on the server, None for its own; None when unknown.
        wanted: Tolerances of the SetTolerances in flight.
        distance_remaining: Last feedback's distance remaining.
        changed: The robot choice's set of stale cache entries (``RobotChoice.changed``, shared).
        waits_for: Traffic: robots it waits for (BLOCKED).
        want: Traffic: the space its blocked goal needs.
        sidesteps: Traffic: side-steps since the budget was last restored (its own submitted
            goal started, or one of a robot its side-steps freed).
        freed: Traffic: robots its side-steps freed that have not started a goal since.
    """

    name: str
    index: int
    pose: Pose
    silence: ServerSilence
    state: RobotState = RobotState.IDLE
    queue: deque[tuple[str, float]] = field(default_factory=deque)
    queued_eta: float = 0.0
    current: str | None = None
    ready: bool = False
    ready_since: float = 0.0
    not_ready_since: float | None = None
    lost: bool = False
    stop: tuple[Outcome, str] | None = None
    deadline: float = 0.0
    hold_until: float = -math.inf
    request_id: str = ""
    accepted: bool = False
    tries: int = 0
    request_deadline: float = 0.0
    timeout: float = 0.0
    ros_deadline: float | None = None
    pending: Outcome | None = None
    pending_msg: str = ""
    cancel_deadline: float = 0.0
    probes: set[str] = field(default_factory=set)
    applied: tuple[float | None, float | None] | None = (None, None)
    wanted: tuple[float | None, float | None] = (None, None)
    distance_remaining: float = math.nan
    changed: set[int] | None = None
    waits_for: tuple[str, ...] = ()
    want: Space | None = None
    sidesteps: int = 0
    freed: set[str] = field(default_factory=set)

    def __setattr__(self, name: str, value: object) -> None:
        """Set a field; a field of :data:`CHOICE_FIELDS` marks the robot's cache entry stale."""
        object.__setattr__(self, name, value)
        if name in CHOICE_FIELDS:
            changed = self.__dict__.get("changed")
            if changed is not None:
                changed.add(self.index)

    @property
    def in_service(self) -> bool:
        """Whether the robot takes tasks."""
        return self.stop is None and self.state != RobotState.OUT_OF_SERVICE
