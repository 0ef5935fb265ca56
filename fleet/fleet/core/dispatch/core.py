"""The dispatch core: one state machine per robot and the fleet-level rules around them.

:class:`Dispatcher` takes events (:mod:`fleet.core.dispatch.events`) and returns actions
(:mod:`fleet.core.dispatch.actions`). It reads no clock and imports no ROS: the adapter passes the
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
- Traffic (``DispatchConfig.traffic``, :mod:`fleet.core.traffic`): by default (``spacetime``) a
  robot drives its predicted path up to the first critical section another robot passes first,
  on an inserted hold goal, and its own goal once the rest is free; with ``zones`` a goal is sent
  only once the space its whole predicted path sweeps overlaps no space another robot holds
  (parked robots hold their footprint; a driving robot releases its path behind it as feedback
  shows progress); while it waits its robot is BLOCKED. A cycle of waits, or a wait for a parked
  robot with no more goals, gets a side-step goal (or, ``spacetime``, a detour) inserted for one
  robot (marked ``inserted``); without one the waiting robots fail, naming the conflict.

The modules: :mod:`fleet.core.dispatch.model` (bounds, status, records),
:mod:`fleet.core.dispatch.machine` (one robot's goal on its server),
:mod:`fleet.core.dispatch.choice` (the "any robot" choice), :mod:`fleet.core.dispatch.traffic_gate`
(the traffic gate); here the fleet rules: queues, failure policies, lost and stopped robots,
operator cancels.
"""

from __future__ import annotations

import math
import uuid
from collections import deque
from collections.abc import Callable, Mapping

from fleet.core.dispatch import actions as act
from fleet.core.dispatch import events as ev
from fleet.core.dispatch.choice import Bound, RobotChoice
from fleet.core.dispatch.machine import RobotMachine
from fleet.core.dispatch.model import (
    UNSTARTED,
    DispatchConfig,
    Eta,
    PathFn,
    Pose,
    RobotRecord,
    RobotStatus,
    TaskRecord,
    default_timeout,
    travel_time,
)
from fleet.core.dispatch.states import FAILURES, SERVER_LOSSES, Policy, RobotState
from fleet.core.dispatch.traffic_gate import TrafficGate
from fleet.core.mission import MAX_LINEAR
from fleet.core.report import Outcome
from fleet.core.rules import ServerSilence

#: Also importable from here, as before the split (``fleet.core.eta_cache``, ``fleet.ros.adapter``).
__all__ = [
    "DispatchConfig",
    "Dispatcher",
    "Eta",
    "PathFn",
    "Pose",
    "RobotStatus",
    "default_timeout",
    "travel_time",
]


class Dispatcher(RobotMachine, TrafficGate):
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
        lower_bound: Bound | None = None,
        max_evaluations: int | None = None,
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
                the default ``eta``, the ``eta``'s own ``lower_bound`` when it has one
                (:class:`fleet.core.eta_cache.CachedEta`), else None (evaluate every robot).
            path: Traffic: predicted positions of a robot driving to a task (default
                :func:`fleet.core.traffic.predicted_path`, the controller rollout).
            lower_bound: A promise about ``eta`` more general than ``max_speed``:
                ``eta(pose, task) >= lower_bound(distance, bearing, final_turn)`` (arrays, see
                :data:`fleet.core.dispatch.choice.Bound`), e.g.
                :func:`fleet.core.eta.lower_bound`. Takes precedence over ``max_speed``.
            max_evaluations: Cap on ``eta`` evaluations per "any robot" choice (see
                :class:`~fleet.core.dispatch.choice.RobotChoice`; None: the exact choice).

        Raises:
            ValueError: No robots, a ``max_speed`` that is not positive, or a
                ``max_evaluations`` below 1.
        """
        if not robots:
            raise ValueError("Dispatcher needs at least one robot")
        if max_evaluations is not None and max_evaluations < 1:
            raise ValueError(f"max_evaluations must be >= 1, got {max_evaluations!r}")
        if max_speed is None and eta is travel_time:
            max_speed = MAX_LINEAR
        if max_speed is not None and not max_speed > 0.0:
            raise ValueError(f"max_speed must be positive (m/s), got {max_speed!r}")
        if lower_bound is None and max_speed is not None:
            speed = max_speed
            lower_bound = lambda distance, *_: distance / speed  # noqa: E731
        elif lower_bound is None:
            lower_bound = getattr(eta, "lower_bound", None)
        self.config = config or DispatchConfig()
        self._eta = eta
        self._new_id = new_id or (lambda: uuid.uuid4().hex)
        self._robots = {
            name: RobotRecord(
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
        self._tasks: dict[str, TaskRecord] = {}
        self._choice = RobotChoice(
            self._by_index,
            self._tasks,
            eta,
            lower_bound,
            clock=lambda: self._ros,
            max_evaluations=max_evaluations,
        )
        self._init_traffic(path)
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
            ev.RobotInService: self._on_in_service,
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
            TypeError: Not an event of :mod:`fleet.core.dispatch.events`.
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
                predicted_finish=self._choice.queue_eta(r),
                pose=r.pose,
                distance_remaining=r.distance_remaining,
                lost=r.lost,
                stopped=r.stop[1] if r.stop else "",
                stop_outcome=r.stop[0] if r.stop else None,
                silence=r.silence,
                waits_for=r.waits_for,
                held=self._traffic_held(r.name),
                wanted=r.want if r.state == RobotState.BLOCKED else None,
                traffic_note=self._traffic_note(r),
                sections=self._traffic_sections(r),
                hold_point=self._traffic_hold_point(r),
            )
            for r in self._robots.values()
        ]

    # ------------------------------------------------------------------ lookups, ETA
    def _robot(self, name: str) -> RobotRecord:
        """The robot called ``name``; ValueError naming the fleet otherwise."""
        try:
            return self._robots[name]
        except KeyError:
            known = ", ".join(self._robots)
            raise ValueError(f"unknown robot {name!r} (robots: {known})") from None

    def _task(self, task_id: str) -> TaskRecord:
        """The task ``task_id``; ValueError otherwise."""
        try:
            return self._tasks[task_id]
        except KeyError:
            raise ValueError(f"unknown task {task_id!r}") from None

    # ------------------------------------------------------------------ queues
    def _assign(self, r: RobotRecord, ts: TaskRecord, previous: str | None, reason: str) -> None:
        """Append a task to a robot's queue (and start it when the robot is idle)."""
        ts.robot = r.name
        cost = self._eta(self._choice.end_pose(r), ts.spec)
        r.queue.append((ts.spec.id, cost))
        r.queued_eta += cost
        self._pump(r)
        finish = self._choice.queue_eta(r)
        self._emit(
            act.TaskAssigned(
                task=ts.spec.id, robot=r.name, previous=previous, reason=reason,
                predicted_finish=finish, inserted=bool(ts.inserted), x=ts.spec.x, y=ts.spec.y,
            )
        )  # fmt: skip

    def _pump(self, r: RobotRecord) -> None:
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

    def _rechain(self, r: RobotRecord) -> None:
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

    def _take(self, r: RobotRecord, task_id: str) -> None:
        """Remove a queued task from a robot's queue."""
        r.queue = deque(q for q in r.queue if q[0] != task_id)
        self._rechain(r)

    def _move_queued(self, r: RobotRecord, why: str, healthy_only: bool) -> None:
        """Hand robot ``r``'s not-started "any robot" tasks to the best other robots.

        Args:
            r: The robot.
            why: Reason recorded with each move.
            healthy_only: Only to robots that are not lost (else to any in service).
        """
        if self._aborted or self._stopping_all:
            return
        movable = [t for t, _ in r.queue if self._tasks[t].movable]
        if r.current and r.state in UNSTARTED and self._tasks[r.current].movable:
            movable.insert(0, r.current)
        for task_id in movable:
            ts = self._tasks[task_id]
            target = self._choice.choose(ts, {r.name} | {t.robot for t in ts.tries}, healthy_only)
            if target is None:
                continue
            if task_id == r.current:
                r.current, r.state, r.waits_for, r.want = None, RobotState.IDLE, (), None
            self._take(r, task_id)
            self._assign(target, ts, r.name, why)
        self._pump(r)

    def _close_queue(self, r: RobotRecord) -> None:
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

    def _mark_lost(self, r: RobotRecord, why: str) -> None:
        """Robot ``r``'s server is lost: its "any robot" tasks move to healthy robots."""
        r.lost = True
        self._move_queued(r, f"robot {r.name} lost: {why}", healthy_only=True)

    # ------------------------------------------------------------------ ends of tries
    def _emit(self, action: act.Action) -> None:
        """Queue an action for the caller."""
        self._out.append(action)

    def _finish(
        self, r: RobotRecord, outcome: Outcome, msg: str, result: ev.Result | None = None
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
        self._traffic_end(r, ts, outcome, result)
        r.pending, r.pending_msg, r.ros_deadline = None, "", None
        r.probes.clear()
        r.distance_remaining = math.nan
        policy = ts.spec.on_failure if outcome in FAILURES and r.stop is None else None
        ended = True
        if policy == Policy.REASSIGN:
            ts.tries.append(act.Try(robot=r.name, outcome=outcome, message=msg))
            tried = {t.robot for t in ts.tries}
            target = self._choice.choose(ts, tried, healthy_only=True)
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
        ts: TaskRecord,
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

    def _stop_robot(self, r: RobotRecord, outcome: Outcome, reason: str) -> None:
        """Put robot ``r`` out of service (operator): cancel its task, close its queue."""
        r.stop = r.stop or (outcome, reason)
        self._close_queue(r)
        self._request_cancel(r, outcome, reason)

    # ------------------------------------------------------------------ fleet events
    def _on_submit(self, e: ev.TaskSubmitted) -> None:
        """Queue a new task on its robot or on the best robot."""
        spec = e.task
        if spec.id in self._tasks:
            raise ValueError(f"task {spec.id!r} was already submitted")
        pinned = self._robot(spec.robot) if spec.robot is not None else None
        ts = TaskRecord(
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
            target = self._choice.choose(ts, set(), healthy_only=False)
            if target is None:
                self._end(ts, Outcome.SKIPPED, "no robot in service")
            else:
                self._assign(target, ts, None, "earliest predicted completion")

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

    def _on_in_service(self, e: ev.RobotInService) -> None:
        """Put an out-of-service robot back into service (no-op once everything stops)."""
        r = self._robot(e.robot)
        if self._aborted or self._stopping_all or r.in_service:
            return
        r.stop = None
        if r.current is None:
            r.state = RobotState.IDLE

    def _on_tick(self, e: ev.Tick) -> None:
        """Every bounded wait, for every robot."""
        for r in self._robots.values():
            self._tick_robot(r)
        self._retry_blocked()
