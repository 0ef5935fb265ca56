"""The dispatch core: one state machine per robot and the fleet-level rules around them.

:class:`Dispatcher` takes events (:mod:`fleet.dispatch.events`) and returns actions
(:mod:`fleet.dispatch.actions`). It reads no clock and imports no ROS: the adapter passes the
steady time and the ROS time in every event and carries out the actions.

Rules (fleet/README.md, "Dispatch core"):

- Each robot has a FIFO queue and runs strictly one goal at a time; robots are independent.
- A task for "any robot" goes to the robot with the earliest predicted completion: its queue's
  ETA plus the predicted travel from the end of its queue to the task (``eta(pose, task)``).
- Every state but idle and out of service ends within a bound (:class:`DispatchConfig`).
- Failure policies ``continue``, ``abort_robot``, ``abort_mission`` as in the mission runner, and
  ``reassign``: the failed task is queued on another robot that has not tried it yet.
- A lost robot (its goal ended ``lost`` / ``no_server``, its server exited, or it has been
  undiscoverable for ``lost_grace``) hands its queued "any robot" tasks to the healthy robots at
  once; a robot put out of service hands them to any robot in service.
- Operator cancel: a queued task ends at once without a request to its server; a running one is
  canceled on the server (its result, or ``cancel_bound``, ends it).
- Resume: a task with a goal id of a previous run is adopted (``get_result``) before anything is
  sent; one sent but never accepted first cancels every goal on its server.
- Traffic (``DispatchConfig.traffic``, :mod:`fleet.traffic`): a goal is sent only once the space
  its predicted path sweeps overlaps no space another robot holds (parked robots hold their
  footprint; a driving robot releases its path behind it as feedback shows progress); until
  then its robot is BLOCKED. A cycle of waits, or a wait for a parked robot with no more goals,
  gets a side-step goal inserted for one robot (marked ``inserted``); without one the waiting
  robots fail, naming the conflict.
"""

from __future__ import annotations

import math
import uuid
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from fleet.dispatch import actions as act
from fleet.dispatch import events as ev
from fleet.dispatch.states import FAILURES, SERVER_LOSSES, GoalStatus, Policy, RobotState
from fleet.mission import MAX_LINEAR, predicted_travel_time
from fleet.mission import default_timeout as mission_default_timeout
from fleet.report import Outcome
from fleet.rules import ServerSilence
from fleet.traffic import Reservations, Space, body_radius, describe, find_cycle, predicted_path
from fleet.traffic import sidestep as find_sidestep

#: ``(x, y, yaw)`` in the ``odom`` frame.
Pose = tuple[float, float, float]
#: Predicted seconds for a robot at a pose to complete a task.
Eta = Callable[[Pose, ev.Task], float]
#: Predicted ``(x, y)`` positions, shape ``(n, 2)``, of a robot at a pose driving to a task.
PathFn = Callable[[Pose, ev.Task], np.ndarray]

#: States in which a goal request is out or a goal runs on the server.
_IN_FLIGHT = (RobotState.SENDING, RobotState.ACTIVE, RobotState.ADOPTING, RobotState.CANCELING)
#: States with a current task of which nothing reached the server yet.
_NOT_SENT = (
    RobotState.WAITING, RobotState.BLOCKED, RobotState.CONFIGURING, RobotState.RESYNCING,
)  # fmt: skip
#: States of a current task that has not been started (it may still move to another robot).
_UNSTARTED = (RobotState.WAITING, RobotState.BLOCKED)
#: ``_Robot`` fields the robot choice reads (queue ETA, queue-end pose, eligibility): setting
#: one marks the robot for a refresh of its entry in the choice cache.
_CHOICE_FIELDS = frozenset({"pose", "current", "queue", "queued_eta", "stop", "state", "lost"})


def travel_time(pose: Pose, task: ev.Task) -> float:
    """Default ETA: :func:`fleet.mission.predicted_travel_time` (the GP2 speed limits).

    Args:
        pose: ``(x, y, yaw)`` the robot starts from.
        task: The task (``x``, ``y``, ``final_heading``).

    Returns:
        Seconds.
    """
    return predicted_travel_time(pose, task)


def default_timeout(pose: Pose, task: ev.Task) -> float:
    """Goal timeout of a task that gives none: :func:`fleet.mission.default_timeout`.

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
        feedback_timeout: :class:`fleet.rules.ServerSilence` threshold.
        stalled_bound: :class:`fleet.rules.ServerSilence` stalled bound.
        traffic: Traffic management (zone reservations, deadlock side-steps); False: every
            robot drives as if alone (the behaviour before traffic management).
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
    traffic: bool = True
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


@dataclass
class _Task:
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

    @property
    def movable(self) -> bool:
        """Whether the task was given to any robot (and may move to another)."""
        return self.spec.robot is None


@dataclass
class _Robot:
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
        changed: The dispatcher's set of robots whose choice-cache entry is stale (shared).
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
        """Set a field; a field of :data:`_CHOICE_FIELDS` marks the robot's cache entry stale."""
        object.__setattr__(self, name, value)
        if name in _CHOICE_FIELDS:
            changed = self.__dict__.get("changed")
            if changed is not None:
                changed.add(self.index)

    @property
    def in_service(self) -> bool:
        """Whether the robot takes tasks."""
        return self.stop is None and self.state != RobotState.OUT_OF_SERVICE


@dataclass(frozen=True)
class _Spot:
    """A side-step candidate as a goal for the path prediction (heading: towards it)."""

    xy: tuple[float, float]
    start: Pose

    @property
    def x(self) -> float:
        """Goal x."""
        return self.xy[0]

    @property
    def y(self) -> float:
        """Goal y."""
        return self.xy[1]

    @property
    def final_heading(self) -> float:
        """The heading of the step."""
        return math.atan2(self.xy[1] - self.start[1], self.xy[0] - self.start[0])


class Dispatcher:
    """The fleet's dispatch rules over per-robot state machines (events in, actions out)."""

    def __init__(
        self,
        robots: Mapping[str, Pose],
        *,
        config: DispatchConfig | None = None,
        eta: Eta = travel_time,
        new_id: Callable[[], str] | None = None,
        servers: Mapping[str, str] | None = None,
        max_speed: float | None = None,
        path: PathFn | None = None,
    ) -> None:
        """Create the robots, idle, with unknown servers.

        Args:
            robots: Start pose ``(x, y, yaw)`` per robot name, in the fleet's order (ties of the
                predicted completion go to the earlier robot).
            config: Bounds (default :class:`DispatchConfig`).
            eta: Predicted seconds for a robot at a pose to complete a task (default
                :func:`travel_time`); used for robot choice, queue ETAs and the status.
            new_id: Source of request ids (32 hex digits; default random UUIDs).
            servers: How messages name a robot's server, e.g. ``on '/r1/navigate_to_goal'``
                (default ``for robot 'r1'``).
            max_speed: A promise about ``eta``: ``eta(pose, task) >= distance / max_speed`` (m/s)
                for every pose and task. The "any robot" choice then evaluates ``eta`` only for
                robots that can still win (by the bound: queue ETA plus straight-line distance
                over ``max_speed``), not for every robot. Default: ``MAX_LINEAR`` (0.5 m/s) with
                the default ``eta``, None (evaluate every robot) with another one.
            path: Traffic: predicted positions of a robot driving to a task (default
                :func:`fleet.traffic.predicted_path`, the controller rollout).

        Raises:
            ValueError: No robots, or a ``max_speed`` that is not positive.
        """
        if not robots:
            raise ValueError("Dispatcher needs at least one robot")
        if max_speed is None and eta is travel_time:
            max_speed = MAX_LINEAR
        if max_speed is not None and not max_speed > 0.0:
            raise ValueError(f"max_speed must be positive (m/s), got {max_speed!r}")
        self.config = config or DispatchConfig()
        self._eta = eta
        self._max_speed = max_speed
        self._new_id = new_id or (lambda: uuid.uuid4().hex)
        self._robots = {
            name: _Robot(
                name,
                i,
                tuple(pose),
                ServerSilence(
                    threshold=self.config.feedback_timeout,
                    stalled_bound=self.config.stalled_bound,
                ),
            )
            for i, (name, pose) in enumerate(robots.items())
        }
        self._servers = {n: f"for robot '{n}'" for n in self._robots} | dict(servers or {})
        self._by_index = list(self._robots.values())
        # The choice cache: per robot (by index) its queue ETA, queue-end position and
        # eligibility, refreshed for the robots marked in ``_changed`` (their fields changed).
        n = len(self._by_index)
        self._changed: set[int] = set(range(n))
        self._c_eta = np.zeros(n)
        self._c_x = np.zeros(n)
        self._c_y = np.zeros(n)
        self._c_end: list[Pose] = [r.pose for r in self._by_index]
        self._c_service = np.zeros(n, dtype=bool)
        self._c_lost = np.zeros(n, dtype=bool)
        for r in self._by_index:
            r.changed = self._changed
        self._tasks: dict[str, _Task] = {}
        self._path = path or predicted_path
        self.reservations: Reservations | None = None
        if self.config.traffic:
            radius = body_radius(self.config.traffic_margin)
            self.reservations = Reservations({n: r.pose for n, r in self._robots.items()}, radius)
        self._inserted = 0
        self._retrying = False
        self._retry_again = False
        self._aborted = ""  # why the mission was aborted, "" while it runs
        self._stopping_all = False
        self._now = 0.0
        self._ros = 0.0
        self._out: list[act.Action] = []
        self._handlers: dict[type, Callable[[object], None]] = {
            ev.TaskSubmitted: self._on_submit,
            ev.ServerReady: self._on_ready,
            ev.ServerGone: self._on_gone,
            ev.ServerExited: self._on_exited,
            ev.TolerancesSet: self._on_tolerances,
            ev.GoalAccepted: self._on_accepted,
            ev.GoalRejected: self._on_rejected,
            ev.RequestFailed: self._on_request_failed,
            ev.Feedback: self._on_feedback,
            ev.Result: self._on_result,
            ev.CancelAnswered: self._on_cancel_answered,
            ev.Tick: self._on_tick,
            ev.OperatorCancel: self._on_operator_cancel,
        }

    # ------------------------------------------------------------------ public API
    def handle(self, event: ev.Event) -> list[act.Action]:
        """Apply one event.

        Args:
            event: The event.

        Returns:
            The actions it causes, in order.

        Raises:
            ValueError: The event names an unknown robot or task, or submits a task twice.
            TypeError: Not an event of :mod:`fleet.dispatch.events`.
        """
        handler = self._handlers.get(type(event))
        if handler is None:
            raise TypeError(f"not a dispatch event: {event!r}")
        self._now, self._ros = event.now, event.ros_now
        self._out = []
        handler(event)
        out, self._out = self._out, []
        return out

    @property
    def robots(self) -> tuple[str, ...]:
        """Robot names in the fleet's order."""
        return tuple(self._robots)

    @property
    def open_tasks(self) -> tuple[str, ...]:
        """Ids of the tasks that have not ended."""
        return tuple(t for t, s in self._tasks.items() if not s.ended)

    def task_robot(self, task: str) -> str | None:
        """The robot holding (or that last held) a task.

        Args:
            task: Task id.

        Returns:
            Robot name, or None when it never had one.
        """
        return self._task(task).robot

    def status(self) -> list[RobotStatus]:
        """Each robot's phase, queue and predicted finish.

        Returns:
            One status per robot, in the fleet's order.
        """
        return [
            RobotStatus(
                name=r.name,
                state=r.state,
                current=r.current,
                queue=tuple(t for t, _ in r.queue),
                predicted_finish=self._queue_eta(r),
                pose=r.pose,
                distance_remaining=r.distance_remaining,
                lost=r.lost,
                stopped=r.stop[1] if r.stop else "",
                stop_outcome=r.stop[0] if r.stop else None,
                silence=r.silence,
                waits_for=r.waits_for,
                held=self.reservations.held(r.name) if self.reservations else None,
                wanted=r.want if r.state == RobotState.BLOCKED else None,
            )
            for r in self._robots.values()
        ]

    # ------------------------------------------------------------------ lookups, ETA
    def _robot(self, name: str) -> _Robot:
        """The robot called ``name``; ValueError naming the fleet otherwise."""
        try:
            return self._robots[name]
        except KeyError:
            known = ", ".join(self._robots)
            raise ValueError(f"unknown robot {name!r} (robots: {known})") from None

    def _task(self, task_id: str) -> _Task:
        """The task ``task_id``; ValueError otherwise."""
        try:
            return self._tasks[task_id]
        except KeyError:
            raise ValueError(f"unknown task {task_id!r}") from None

    def _queue_eta(self, r: _Robot) -> float:
        """Predicted seconds until robot ``r`` has done its current and queued tasks."""
        current = self._eta(r.pose, self._tasks[r.current].spec) if r.current else 0.0
        return current + r.queued_eta

    def _end_pose(self, r: _Robot) -> Pose:
        """The pose robot ``r`` is predicted to be in once its queue is done."""
        last = r.queue[-1][0] if r.queue else r.current
        if last is None:
            return r.pose
        spec = self._tasks[last].spec
        return (spec.x, spec.y, spec.final_heading)

    def _refresh_choice_cache(self) -> None:
        """Recompute the choice-cache entries of the robots whose fields changed."""
        for i in self._changed:
            r = self._by_index[i]
            end = self._end_pose(r)
            self._c_eta[i] = self._queue_eta(r)
            self._c_end[i] = end
            self._c_x[i], self._c_y[i] = end[0], end[1]
            self._c_service[i], self._c_lost[i] = r.in_service, r.lost
        self._changed.clear()

    def _choose(self, ts: _Task, exclude: set[str], healthy_only: bool) -> _Robot | None:
        """The robot with the earliest predicted completion of ``ts``.

        The cost of robot ``r`` is its queue ETA plus ``eta(end of its queue, task)``; ties go to
        the earlier robot. With a ``max_speed`` bound the robots are visited in the order of a
        lower bound of that cost (queue ETA plus distance over ``max_speed``, vectorised) and the
        visit stops at the first bound above the best cost: the same robot as a full scan, with
        ``eta`` evaluated only for the robots that could have won.

        Args:
            ts: The task.
            exclude: Robots not to consider.
            healthy_only: Never a lost robot (else lost robots only when no healthy one exists).

        Returns:
            The robot, or None when no robot in service is left.
        """
        self._refresh_choice_cache()
        eligible = self._c_service.copy()
        for name in exclude:
            eligible[self._robots[name].index] = False
        healthy = eligible & ~self._c_lost
        if healthy.any() or healthy_only:
            eligible = healthy
        if not eligible.any():
            return None
        spec = ts.spec
        candidates = np.flatnonzero(eligible)
        bounds = None
        if self._max_speed is not None:
            distance = np.hypot(self._c_x[candidates] - spec.x, self._c_y[candidates] - spec.y)
            bound = self._c_eta[candidates] + distance / self._max_speed
            bound -= 1e-9 * (1.0 + np.abs(bound))  # so that float rounding cannot prune the winner
            order = np.argsort(bound, kind="stable")
            candidates, bounds = candidates[order], bound[order].tolist()
        best_cost, best = math.inf, -1
        for k, i in enumerate(candidates.tolist()):
            if bounds is not None and bounds[k] > best_cost:
                break
            cost = self._c_eta[i] + self._eta(self._c_end[i], spec)
            if cost < best_cost or (cost == best_cost and i < best):
                best_cost, best = cost, i
        if best < 0:  # every cost is NaN or inf: the earliest robot, as min() would
            best = int(candidates.min())
        return self._by_index[best]

    # ------------------------------------------------------------------ queues
    def _assign(self, r: _Robot, ts: _Task, previous: str | None, reason: str) -> None:
        """Append a task to a robot's queue (and start it when the robot is idle)."""
        ts.robot = r.name
        cost = self._eta(self._end_pose(r), ts.spec)
        r.queue.append((ts.spec.id, cost))
        r.queued_eta += cost
        self._pump(r)
        finish = self._queue_eta(r)
        self._emit(
            act.TaskAssigned(
                task=ts.spec.id, robot=r.name, previous=previous, reason=reason,
                predicted_finish=finish, inserted=bool(ts.inserted), x=ts.spec.x, y=ts.spec.y,
            )
        )  # fmt: skip

    def _pump(self, r: _Robot) -> None:
        """Make the next queued task current when the robot is idle."""
        if r.current is not None or r.state != RobotState.IDLE or not r.queue or r.stop:
            return
        task_id, cost = r.queue.popleft()
        # The next task's prediction already starts from this task's goal.
        r.queued_eta = r.queued_eta - cost if r.queue else 0.0
        r.current = task_id
        r.state = RobotState.WAITING
        r.deadline = self._now + self.config.server_timeout
        r.tries = 0

    def _rechain(self, r: _Robot) -> None:
        """Recompute the queue's predictions from the current task's goal on."""
        pose = r.pose
        if r.current is not None:
            spec = self._tasks[r.current].spec
            pose = (spec.x, spec.y, spec.final_heading)
        chain: deque[tuple[str, float]] = deque()
        for task_id, _ in r.queue:
            spec = self._tasks[task_id].spec
            chain.append((task_id, self._eta(pose, spec)))
            pose = (spec.x, spec.y, spec.final_heading)
        r.queue = chain
        r.queued_eta = sum(c for _, c in chain)

    def _take(self, r: _Robot, task_id: str) -> None:
        """Remove a queued task from a robot's queue."""
        r.queue = deque(q for q in r.queue if q[0] != task_id)
        self._rechain(r)

    def _move_queued(self, r: _Robot, why: str, healthy_only: bool) -> None:
        """Hand robot ``r``'s not-started "any robot" tasks to the best other robots.

        Args:
            r: The robot.
            why: Reason recorded with each move.
            healthy_only: Only to robots that are not lost (else to any in service).
        """
        if self._aborted or self._stopping_all:
            return
        movable = [t for t, _ in r.queue if self._tasks[t].movable]
        if r.current and r.state in _UNSTARTED and self._tasks[r.current].movable:
            movable.insert(0, r.current)
        for task_id in movable:
            ts = self._tasks[task_id]
            target = self._choose(ts, {r.name} | {t.robot for t in ts.tries}, healthy_only)
            if target is None:
                continue
            if task_id == r.current:
                r.current, r.state, r.waits_for, r.want = None, RobotState.IDLE, (), None
            self._take(r, task_id)
            self._assign(target, ts, r.name, why)
        self._pump(r)

    def _close_queue(self, r: _Robot) -> None:
        """Robot ``r`` leaves service: move its "any robot" tasks, end the pinned ones."""
        assert r.stop is not None
        outcome, msg = r.stop
        self._move_queued(r, f"robot {r.name} out of service: {msg}", healthy_only=False)
        for task_id, _ in list(r.queue):
            self._end(self._tasks[task_id], outcome, msg)
        r.queue.clear()
        r.queued_eta = 0.0
        if r.current is None:
            r.state = RobotState.OUT_OF_SERVICE

    def _mark_lost(self, r: _Robot, why: str) -> None:
        """Robot ``r``'s server is lost: its "any robot" tasks move to healthy robots."""
        r.lost = True
        self._move_queued(r, f"robot {r.name} lost: {why}", healthy_only=True)

    # ------------------------------------------------------------------ per-robot steps
    def _emit(self, action: act.Action) -> None:
        """Queue an action for the caller."""
        self._out.append(action)

    def _start(self, r: _Robot) -> None:
        """Server ready and settled: adopt, resync, configure or send the current task."""
        ts = self._tasks[r.current]
        cfg = self.config
        if ts.adopt_id:
            r.request_id, ts.adopt_id = ts.adopt_id, None
            r.state, r.accepted = RobotState.ADOPTING, True
            r.timeout = ts.spec.timeout or default_timeout(r.pose, ts.spec)
            r.ros_deadline = ts.started_ros + r.timeout if ts.started_ros else None
            if self.reservations is not None:  # it drives already: hold its path, come what may
                path = self._path(r.pose, ts.spec)
                self.reservations.reserve(r.name, self.reservations.wanted(path))
            r.silence.reset(self._now, self._ros)
            r.probes.clear()
            self._emit(act.GetResult(robot=r.name, task=ts.spec.id, goal_id=r.request_id))
        elif ts.resync:
            r.request_id = self._new_id()
            r.state, r.deadline = RobotState.RESYNCING, self._now + cfg.cancel_bound
            self._emit(
                act.CancelGoal(
                    robot=r.name, task=ts.spec.id, goal_id=None, request_id=r.request_id,
                    reason="resume: cancel any goal left running by a previous run",
                )
            )  # fmt: skip
        else:
            self._gate(r)

    def _configure(self, r: _Robot) -> None:
        """Set the task's tolerances when they differ from the server's, else send."""
        spec = self._tasks[r.current].spec
        wanted = (spec.goal_tolerance, spec.yaw_tolerance)
        if wanted == r.applied:
            self._send(r)
            return
        r.request_id, r.wanted = self._new_id(), wanted
        r.state, r.deadline = RobotState.CONFIGURING, self._now + self.config.server_timeout
        self._emit(
            act.SetTolerances(
                robot=r.name, task=spec.id, request_id=r.request_id,
                goal_tolerance=wanted[0], yaw_tolerance=wanted[1],
            )
        )  # fmt: skip

    def _send(self, r: _Robot) -> None:
        """Send the current task's goal."""
        ts = self._tasks[r.current]
        cfg = self.config
        r.request_id, r.accepted = self._new_id(), False
        r.state, r.tries = RobotState.SENDING, r.tries + 1
        r.request_deadline = self._now + min(cfg.request_timeout, cfg.server_timeout)
        r.pending, r.pending_msg = None, ""
        r.probes.clear()
        ts.attempts += 1
        ts.started_ros = self._ros
        r.timeout = ts.spec.timeout or default_timeout(r.pose, ts.spec)
        r.ros_deadline = self._ros + r.timeout if self._ros > 0.0 else None
        s = ts.spec
        self._emit(
            act.SendGoal(
                robot=r.name, task=s.id, request_id=r.request_id, x=s.x, y=s.y,
                final_heading=s.final_heading, attempt=ts.attempts, timeout=r.timeout,
            )
        )  # fmt: skip

    def _cancel(self, r: _Robot, goal_id: str, reason: str) -> None:
        """Emit a cancel of one goal of robot ``r``'s current task."""
        self._emit(
            act.CancelGoal(
                robot=r.name, task=r.current or "", goal_id=goal_id,
                request_id=self._new_id(), reason=reason,
            )
        )  # fmt: skip

    def _request_cancel(self, r: _Robot, outcome: Outcome, reason: str) -> None:
        """Cancel robot ``r``'s current task; its end will carry ``outcome``.

        Nothing sent yet: it ends at once. Request out, not answered: the cancel goes out with
        the acceptance. Running: a cancel now; the result (or ``cancel_bound``) ends it.
        """
        if r.current is None or r.state == RobotState.CANCELING:
            return
        if r.state in _NOT_SENT:
            self._finish(r, outcome, f"{reason} (before it was sent)")
            return
        r.pending, r.pending_msg = outcome, reason
        r.cancel_deadline = self._now + self.config.cancel_bound
        if r.accepted:
            self._cancel(r, r.request_id, reason)
        r.state = RobotState.CANCELING

    def _lose(self, r: _Robot, outcome: Outcome, msg: str) -> None:
        """Give up on robot ``r``'s goal (best-effort cancel; hold before the next goal).

        The cancel names the goal id also when no acceptance arrived: a late acceptance after
        the loss would otherwise leave a goal running that nobody follows.
        """
        if r.state in _IN_FLIGHT and r.request_id:
            self._cancel(r, r.request_id, f"best effort after: {msg}")
        r.hold_until = self._now + self.config.hold
        self._finish(r, outcome, msg)

    def _finish(
        self, r: _Robot, outcome: Outcome, msg: str, result: ev.Result | None = None
    ) -> None:
        """End robot ``r``'s current try: apply the failure policy, then go on.

        Args:
            r: The robot.
            outcome: How the try ended.
            msg: Detail.
            result: The result, when one arrived.
        """
        ts = self._tasks[r.current]
        r.current, r.state, r.request_id, r.accepted = None, RobotState.IDLE, "", False
        r.waits_for, r.want = (), None
        if self.reservations is not None:
            self.reservations.park(r.name, r.pose)
        r.pending, r.pending_msg, r.ros_deadline = None, "", None
        r.probes.clear()
        r.distance_remaining = math.nan
        policy = ts.spec.on_failure if outcome in FAILURES and r.stop is None else None
        ended = True
        if policy == Policy.REASSIGN:
            ts.tries.append(act.Try(robot=r.name, outcome=outcome, message=msg))
            tried = {t.robot for t in ts.tries}
            target = self._choose(ts, tried, healthy_only=True)
            if target is not None and not self._aborted and not self._stopping_all:
                why = f"reassigned after {outcome.value} on {r.name}: {msg}"
                self._assign(target, ts, r.name, why)
                ended = False
            else:
                msg = f"{msg} (reassign: no other robot left; tried {', '.join(sorted(tried))})"
        elif policy == Policy.ABORT_ROBOT:
            r.stop = (Outcome.SKIPPED, f"robot aborted after task {ts.spec.id}")
        elif policy == Policy.ABORT_MISSION:
            r.stop = (Outcome.SKIPPED, f"mission aborted by {r.name}")
        if ended:
            self._end(ts, outcome, msg, result, robot=r.name, was_current=True)
        if policy == Policy.ABORT_MISSION:
            self._abort_mission(r.name)
        if outcome in SERVER_LOSSES:
            self._mark_lost(r, msg)
        if r.stop is not None:
            self._close_queue(r)
        else:
            self._pump(r)
        self._retry_blocked()

    def _end(
        self,
        ts: _Task,
        outcome: Outcome,
        msg: str,
        result: ev.Result | None = None,
        robot: str | None = None,
        was_current: bool = False,
    ) -> None:
        """Emit the one TaskEnded of a task."""
        if ts.ended:
            raise RuntimeError(f"task {ts.spec.id!r} ended twice")  # an internal bug
        ts.ended = True
        self._emit(
            act.TaskEnded(
                task=ts.spec.id,
                robot=robot or ts.robot,
                outcome=outcome,
                message=msg,
                success=None if result is None else bool(result.success),
                total_distance=0.0 if result is None else result.total_distance,
                elapsed_time=0.0 if result is None else result.elapsed_time,
                attempts=ts.attempts,
                goal_id=ts.goal_id,
                started_ros=ts.started_ros,
                finished_ros=self._ros,
                tries=tuple(ts.tries),
                was_current=was_current,
                inserted=bool(ts.inserted),
            )
        )

    def _abort_mission(self, culprit: str) -> None:
        """Stop every other robot: cancel its running goal, skip every queued task."""
        if self._aborted:
            return
        self._aborted = f"mission aborted by {culprit}"
        for r in self._robots.values():
            if r.name == culprit:
                continue
            r.stop = r.stop or (Outcome.SKIPPED, self._aborted)
            self._close_queue(r)
            self._request_cancel(r, Outcome.ABORTED, "canceled by the runner: mission aborted")

    def _stop_robot(self, r: _Robot, outcome: Outcome, reason: str) -> None:
        """Put robot ``r`` out of service (operator): cancel its task, close its queue."""
        r.stop = r.stop or (outcome, reason)
        self._close_queue(r)
        self._request_cancel(r, outcome, reason)

    # ------------------------------------------------------------------ traffic
    def _gate(self, r: _Robot) -> None:
        """Traffic gate before a goal: reserve its path and go on, or stand still BLOCKED."""
        res = self.reservations
        if res is None:
            self._configure(r)
            return
        ts = self._tasks[r.current]
        if r.want is None:
            r.want = res.wanted(self._path(r.pose, ts.spec))
        blockers = res.blockers(r.name, r.want)
        if blockers:
            r.state, r.waits_for = RobotState.BLOCKED, blockers
            self._retry_blocked()
            return
        res.reserve(r.name, r.want)
        self._go(r)

    def _go(self, r: _Robot) -> None:
        """Robot ``r``'s path is reserved: configure or send its goal.

        A submitted goal that starts is progress: its robot's side-step budget is restored, and
        so is that of every robot whose side-step freed it.
        """
        r.waits_for, r.want = (), None
        if not self._tasks[r.current].inserted:
            r.sidesteps = 0
            for other in self._by_index:
                if r.name in other.freed:
                    other.freed.discard(r.name)
                    other.sidesteps = 0
        self._configure(r)

    def _retry_blocked(self) -> None:
        """Re-check every BLOCKED robot (fleet order), then resolve what stays blocked."""
        if self.reservations is None:
            return
        if self._retrying:
            self._retry_again = True
            return
        self._retrying = True
        try:
            self._retry_again = True
            while self._retry_again:
                self._retry_again = False
                for r in self._robots.values():
                    if r.state != RobotState.BLOCKED:
                        continue
                    blockers = self.reservations.blockers(r.name, r.want)
                    if blockers:
                        r.waits_for = blockers
                        continue
                    self.reservations.reserve(r.name, r.want)
                    self._go(r)
                if not self._retry_again:
                    self._resolve()
        finally:
            self._retrying = False

    def _resolve(self) -> None:
        """Resolve one conflict among the BLOCKED robots (a side-step or failures), if any.

        Order: a wait for a robot that cannot move (out of service or lost, parked) fails the
        waiting robot; a wait for a parked robot with no more goals side-steps it; a cycle of
        waits side-steps one robot of the cycle. Without a side-step the conflict waits while
        any other robot is busy (its goal runs or is about to start: the space may change), and
        fails the robots once none is. Any change sets ``_retry_again`` (the caller re-checks).
        """
        blocked = {n: r for n, r in self._robots.items() if r.state == RobotState.BLOCKED}
        if not blocked:
            return
        waits = {n: r.waits_for for n, r in blocked.items()}
        for w, r in blocked.items():
            for b in r.waits_for:
                rb = self._robots[b]
                if rb.current is None and (not rb.in_service or rb.lost):
                    why = rb.stop[1] if rb.stop else "its server is lost"
                    self._traffic_fail(
                        [w], f"its path is blocked by {b}, which cannot move ({why}), "
                        f"parked at ({rb.pose[0]:.2f}, {rb.pose[1]:.2f})",
                    )  # fmt: skip
                    return
        unresolved: tuple[list[str], str] | None = None
        for b, rb in self._robots.items():
            if rb.current is not None or rb.queue or rb.state != RobotState.IDLE:
                continue
            waiting = [n for n, x in waits.items() if b in x]
            if not waiting:
                continue
            if self._sidestep(rb, waiting, blocked):
                return
            unresolved = unresolved or (
                waiting, f"blocked by {b}, parked with no more goals at "
                f"({rb.pose[0]:.2f}, {rb.pose[1]:.2f}), and no side-step of {b} frees the path",
            )  # fmt: skip
        cycle = find_cycle({w: [b for b in x if b in blocked] for w, x in waits.items()})
        if cycle is not None:
            for s in cycle:
                waiting = [n for n, x in waits.items() if s in x]
                if self._sidestep(self._robots[s], waiting, blocked):
                    return
            unresolved = unresolved or (
                cycle, f"traffic deadlock: {describe(waits, cycle)}; no side-step resolves it"
            )
        busy = any(r.current is not None and r.state != RobotState.BLOCKED for r in self._by_index)
        if unresolved is not None and not busy:
            self._traffic_fail(*unresolved)

    def _sidestep(self, s: _Robot, waiting: list[str], blocked: Mapping[str, _Robot]) -> bool:
        """Insert a side-step goal for robot ``s`` that frees the robots ``waiting`` for it.

        Args:
            s: The robot to move (parked: idle, or BLOCKED).
            waiting: The robots whose wanted paths it must leave.
            blocked: Every BLOCKED robot (their wanted paths are avoided when possible).

        Returns:
            Whether a side-step was inserted.
        """
        res = self.reservations
        if s.sidesteps >= self.config.traffic_sidesteps or not s.in_service or s.lost:
            return False
        spot = find_sidestep(
            (s.pose[0], s.pose[1]),
            res.radius,
            held=[res.held(n) for n in self._robots if n != s.name],
            free=[blocked[n].want for n in waiting],
            prefer_free=[b.want for n, b in blocked.items() if n != s.name],
            bounds=self.config.traffic_bounds,
            step=res.step,
            path=lambda c: self._path(s.pose, _Spot(c, s.pose)),
        )
        if spot is None:
            return False
        self._inserted += 1
        while f"sidestep-{self._inserted}-{s.name}" in self._tasks:  # a submitted id
            self._inserted += 1
        heading = math.atan2(spot[1] - s.pose[1], spot[0] - s.pose[0])
        spec = ev.Task(
            id=f"sidestep-{self._inserted}-{s.name}", x=spot[0], y=spot[1],
            final_heading=heading, robot=s.name, on_failure=Policy.CONTINUE,
        )  # fmt: skip
        why = f"traffic side-step to free {', '.join(waiting)}"
        ts = _Task(spec, robot=s.name, inserted=why)
        self._tasks[spec.id] = ts
        s.sidesteps += 1
        s.freed |= set(waiting)
        if s.current is not None:  # BLOCKED: its own task waits behind the side-step
            s.queue.appendleft((s.current, 0.0))
        s.current, s.state, s.waits_for, s.want = spec.id, RobotState.WAITING, (), None
        s.deadline, s.tries = self._now + self.config.server_timeout, 0
        # Held from now on (checked free above): its gate passes whenever its server is ready.
        res.reserve(s.name, res.wanted(self._path(s.pose, spec)))
        self._rechain(s)
        self._emit(
            act.TaskAssigned(
                task=spec.id, robot=s.name, previous=None, reason=why,
                predicted_finish=self._queue_eta(s), inserted=True, x=spot[0], y=spot[1],
            )
        )  # fmt: skip
        self._tick_robot(s)
        self._retry_again = True
        return True

    def _traffic_fail(self, robots: list[str], why: str) -> None:
        """Fail the BLOCKED robots' current goals (never driving into the conflict)."""
        for name in robots:
            r = self._robots[name]
            if r.state == RobotState.BLOCKED:
                self._finish(r, Outcome.FAILED, f"traffic: {name}: {why}")
        self._retry_again = True

    # ------------------------------------------------------------------ event handlers
    def _on_submit(self, e: ev.TaskSubmitted) -> None:
        """Queue a new task on its robot or on the best robot."""
        spec = e.task
        if spec.id in self._tasks:
            raise ValueError(f"task {spec.id!r} was already submitted")
        pinned = self._robot(spec.robot) if spec.robot is not None else None
        ts = _Task(
            spec, attempts=spec.attempts, adopt_id=spec.goal_id, goal_id=spec.goal_id,
            resync=spec.resumed and spec.goal_id is None, started_ros=spec.started_ros,
        )  # fmt: skip
        self._tasks[spec.id] = ts
        if self._aborted:
            self._end(ts, Outcome.SKIPPED, self._aborted)
        elif pinned is not None:
            if pinned.in_service:
                self._assign(pinned, ts, None, f"submitted for {pinned.name}")
            else:
                ts.robot = pinned.name
                why = pinned.stop[1] if pinned.stop else "stopped"
                self._end(ts, Outcome.SKIPPED, f"robot {pinned.name} is out of service ({why})")
        else:
            target = self._choose(ts, set(), healthy_only=False)
            if target is None:
                self._end(ts, Outcome.SKIPPED, "no robot in service")
            else:
                self._assign(target, ts, None, "earliest predicted completion")

    def _on_ready(self, e: ev.ServerReady) -> None:
        """A server became discoverable (a lost robot is healthy again)."""
        r = self._robot(e.robot)
        if not r.ready:
            r.ready, r.ready_since, r.not_ready_since, r.lost = True, e.now, None, False

    def _on_gone(self, e: ev.ServerGone) -> None:
        """A server is no longer discoverable (lost after ``lost_grace``)."""
        r = self._robot(e.robot)
        if r.ready or r.not_ready_since is None:
            r.ready, r.not_ready_since = False, e.now

    def _on_exited(self, e: ev.ServerExited) -> None:
        """A server process exited: the running goal is lost, the robot too."""
        r = self._robot(e.robot)
        msg = f"action server vanished mid-goal ({e.why})"
        if r.current is not None and r.state in (*_IN_FLIGHT, RobotState.CONFIGURING):
            outcome = r.pending if r.state == RobotState.CANCELING else None
            self._lose(r, outcome or Outcome.LOST, msg)
        if not r.lost:
            self._mark_lost(r, f"server exited ({e.why})")

    def _current_request(self, robot: str, request_id: str, states: tuple) -> _Robot | None:
        """The robot when ``request_id`` is its request in flight in one of ``states``."""
        r = self._robot(robot)
        if r.current is None or not request_id or request_id != r.request_id:
            return None
        return r if r.state in states else None

    def _on_tolerances(self, e: ev.TolerancesSet) -> None:
        """Tolerances answered: send the goal, or reject the task."""
        r = self._current_request(e.robot, e.request_id, (RobotState.CONFIGURING,))
        if r is None:
            return
        if e.ok:
            r.applied = r.wanted
            self._send(r)
        else:
            r.applied = None  # partly applied, maybe: set them again next time
            self._finish(r, Outcome.REJECTED, f"server refused tolerances: {e.message}")

    def _on_accepted(self, e: ev.GoalAccepted) -> None:
        """Goal accepted: active, or canceled now when a cancel came first."""
        states = (RobotState.SENDING, RobotState.CANCELING)
        r = self._current_request(e.robot, e.request_id, states)
        if r is None or r.accepted:
            return
        ts = self._tasks[r.current]
        r.accepted, ts.goal_id = True, e.request_id
        r.silence.reset(e.now, e.ros_now)
        self._emit(
            act.TaskAccepted(
                task=ts.spec.id, robot=r.name, goal_id=e.request_id,
                started_ros=ts.started_ros or 0.0,
            )
        )  # fmt: skip
        if r.state == RobotState.CANCELING:
            self._cancel(r, e.request_id, r.pending_msg)
        else:
            r.state = RobotState.ACTIVE

    def _on_rejected(self, e: ev.GoalRejected) -> None:
        """Goal rejected: ``rejected`` (or the pending cancel's outcome)."""
        states = (RobotState.SENDING, RobotState.CANCELING)
        r = self._current_request(e.robot, e.request_id, states)
        if r is None or r.accepted:
            return
        if r.state == RobotState.CANCELING and r.pending is not None:
            self._finish(r, r.pending, f"{r.pending_msg} (the server rejected the goal)")
        else:
            self._finish(r, Outcome.REJECTED, e.message)

    def _on_request_failed(self, e: ev.RequestFailed) -> None:
        """A goal or result request raised: ``lost``."""
        r = self._current_request(e.robot, e.request_id, _IN_FLIGHT)
        if r is not None:
            self._finish(r, Outcome.LOST, f"request failed: {e.message}")

    def _on_feedback(self, e: ev.Feedback) -> None:
        """Feedback of the current goal: a sign of life, the pose, the distance left."""
        r = self._current_request(e.robot, e.goal_id, _IN_FLIGHT)
        if r is None:
            return
        r.silence.feedback(e.ros_now)
        r.pose, r.distance_remaining = tuple(e.pose), e.distance_remaining
        if self.reservations is not None and self.reservations.advance(r.name, r.pose):
            self._retry_blocked()

    def _on_result(self, e: ev.Result) -> None:
        """A result: a probe's answer, an unknown adopted goal (resend), or the goal's end."""
        r = self._robot(e.robot)
        if e.goal_id in r.probes:
            r.silence.answered()
            return
        r = self._current_request(e.robot, e.goal_id, _IN_FLIGHT)
        if r is None:
            return
        if r.state == RobotState.ADOPTING and e.status == GoalStatus.UNKNOWN:
            # The server does not know the goal (it restarted): send it again.
            r.state, r.deadline = RobotState.WAITING, e.now + self.config.server_timeout
            r.request_id, r.accepted = "", False
            return
        if e.status == GoalStatus.SUCCEEDED and e.success:
            outcome, msg = Outcome.SUCCEEDED, "goal reached"
            spec = self._tasks[r.current].spec
            r.pose = (spec.x, spec.y, spec.final_heading)  # within tolerance: the next ETA's start
        elif e.status == GoalStatus.CANCELED:
            outcome = r.pending or Outcome.CANCELED
            msg = r.pending_msg or "canceled by another client on the action server"
        else:
            outcome = r.pending or Outcome.FAILED
            msg = f"server ended the goal with status {e.status}, success={e.success}"
        self._finish(r, outcome, msg, e)

    def _on_cancel_answered(self, e: ev.CancelAnswered) -> None:
        """The resume resync was answered: send after a hold when goals were canceled."""
        r = self._current_request(e.robot, e.request_id, (RobotState.RESYNCING,))
        if r is None:
            return
        self._tasks[r.current].resync = False
        r.state, r.request_id = RobotState.WAITING, ""
        r.hold_until = e.now + (self.config.hold if e.canceling else 0.0)
        r.deadline = e.now + self.config.server_timeout

    def _on_operator_cancel(self, e: ev.OperatorCancel) -> None:
        """Cancel a task, stop a robot, or stop every robot."""
        if e.task is not None:
            ts = self._task(e.task)
            if ts.ended:
                return
            r = self._robots[ts.robot]
            if r.current == e.task:
                self._request_cancel(r, e.outcome, e.reason)
            else:
                self._take(r, e.task)
                self._end(ts, e.outcome, f"{e.reason} (before it was sent)")
            return
        if e.robot is not None:
            self._stop_robot(self._robot(e.robot), e.outcome, e.reason)
            return
        self._stopping_all = True
        for r in self._robots.values():
            self._stop_robot(r, e.outcome, e.reason)

    def _on_tick(self, e: ev.Tick) -> None:
        """Every bounded wait, for every robot."""
        for r in self._robots.values():
            self._tick_robot(r)
        self._retry_blocked()

    def _tick_robot(self, r: _Robot) -> None:
        """Bounded waits of one robot."""
        cfg, now, ros = self.config, self._now, self._ros
        gone = r.not_ready_since is not None and now - r.not_ready_since > cfg.lost_grace
        s = r.state
        if gone and not r.lost and s not in _IN_FLIGHT:
            self._mark_lost(r, f"undiscoverable for {cfg.lost_grace:g} s")
            s = r.state
        if s == RobotState.WAITING:
            if now < r.hold_until:
                return
            if r.ready and now - r.ready_since >= cfg.settle:
                self._start(r)
            elif not r.ready and now > r.deadline:
                self._finish(
                    r,
                    Outcome.NO_SERVER,
                    f"no action server {self._servers[r.name]} within {cfg.server_timeout:g} s",
                )
        elif s == RobotState.CONFIGURING and now > r.deadline:
            why = f"could not set the goal's tolerances (no answer within {cfg.server_timeout:g} s)"
            self._finish(r, Outcome.REJECTED, why)
        elif s in (RobotState.SENDING, RobotState.ACTIVE, RobotState.ADOPTING):
            verdict, why = "ok", ""
            if s != RobotState.SENDING:
                verdict, why = r.silence.check(now, ros)
                if verdict == "probe":
                    probe = self._new_id()
                    r.probes.add(probe)
                    self._emit(
                        act.GetResult(robot=r.name, task=r.current, goal_id=probe, probe=True)
                    )
            if s == RobotState.SENDING and now > r.request_deadline and not gone:
                if r.tries <= cfg.request_retries:
                    self._cancel(r, r.request_id, "resend: no answer to the goal request")
                    r.state, r.request_id = RobotState.WAITING, ""
                    r.hold_until, r.deadline = now + cfg.hold, now + cfg.server_timeout
                else:
                    self._lose(r, Outcome.NO_SERVER, f"no answer to {r.tries} goal requests")
            elif gone or verdict == "lost":
                detail = f"undiscoverable for {cfg.lost_grace:g} s" if gone else f"silent: {why}"
                self._lose(r, Outcome.LOST, f"action server vanished mid-goal ({detail})")
            elif s != RobotState.SENDING:
                if r.ros_deadline is None and ros > 0.0:
                    r.ros_deadline = ros + r.timeout  # ROS time became known: count from here
                elif r.ros_deadline is not None and ros > r.ros_deadline:
                    self._request_cancel(r, Outcome.TIMEOUT, f"timed out after {r.timeout:g} s")
        elif s == RobotState.CANCELING and now > r.cancel_deadline:
            self._lose(r, r.pending or Outcome.CANCELED, f"{r.pending_msg}: no result after cancel")
        elif s == RobotState.RESYNCING and now > r.deadline:
            self._finish(
                r,
                Outcome.NO_SERVER,
                f"no answer within {cfg.cancel_bound:g} s to the cancel of goals left running "
                "by a previous run",
            )
