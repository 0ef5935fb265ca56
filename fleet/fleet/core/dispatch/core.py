"""The dispatch core: one state machine per robot and the fleet-level rules around them.

:class:`Dispatcher` takes events (:mod:`fleet.core.dispatch.events`) and returns actions
(:mod:`fleet.core.dispatch.actions`). It reads no clock and imports no ROS: the adapter passes the
steady time and the ROS time in every event and carries out the actions.

Rules (fleet/README.md, "Dispatch core"):

- Each robot has a queue and runs strictly one goal at a time; robots are independent. The
  queue is in arrival order unless priorities or deadlines differ (then priority, then at
  risk, then arrival: :mod:`fleet.core.dispatch.ordering`); a task is never started before its
  earliest start (the robot takes the first queued task that may start); the stops of a task
  run in order on one robot, each as one goal, and a cancel drops the stops not reached.
- A task for "any robot" goes to the robot with the earliest predicted completion: its queue's
  ETA plus the predicted travel from the end of its queue to the task (``eta(pose, task)``);
  ties go to the least-loaded robot. When a goal ends, a robot comes back into service or a task
  overruns its prediction by 20 %, queued "any robot" tasks move where they finish sooner.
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
(the traffic gate), :mod:`fleet.core.dispatch.replan` (queued tasks move where they finish
sooner); here the fleet rules: queues, failure policies, lost and stopped robots, operator
cancels.
"""

from __future__ import annotations

import itertools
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
    RestFn,
    RobotRecord,
    RobotStatus,
    TaskRecord,
    default_timeout,
    goal_pose,
    travel_time,
)
from fleet.core.dispatch.ordering import (
    at_risk,
    finishes,
    first_startable,
    order_key,
    stops_eta,
)
from fleet.core.dispatch.replan import Replanner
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


class Dispatcher(RobotMachine, TrafficGate, Replanner):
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
        rest_pose: RestFn | None = None,
    ) -> None:
        """Create the robots, idle, with unknown servers.

        Args:
            robots: Start pose ``(x, y, yaw)`` per robot name, in the fleet's order (ties of the
                predicted completion go to the less loaded, then the earlier robot).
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
            rest_pose: Where a robot at a pose comes to rest after a task, to start the next
                queued task's prediction from (default: the ``eta``'s own ``rest_pose`` when it
                has one, :meth:`fleet.core.eta_cache.CachedEta.rest_pose`, else the goal pose).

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
        eta = stops_eta(eta)  # a task with stops costs its remaining stops
        self._eta = eta
        self._rest: RestFn = rest_pose or getattr(eta, "rest_pose", goal_pose)
        self._arrivals = itertools.count(1)
        self._holds = False  # some task has an earliest start: idle robots re-check their queue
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

    def current_stop(self, task: str) -> int | None:
        """The index of the stop a task is at (0 for a one-stop task).

        Args:
            task: Task id.

        Returns:
            The index, None once the task ended.
        """
        ts = self._task(task)
        return None if ts.ended else ts.spec.stop

    def forecasts(self, robot: str) -> list[tuple[str, float, bool]]:
        """Every open task of a robot, current first, with its :meth:`forecast` (one pass).

        Args:
            robot: Robot name.

        Returns:
            ``(task, finish, at_risk)`` per task, in the order the robot runs them.
        """
        r = self._robot(robot)
        start, out = self._ros, []
        if r.current is not None:
            start += self._choice.queue_eta(r) - r.queued_eta
            spec = self._tasks[r.current].spec
            out.append((r.current, start, at_risk(start, spec.deadline)))
        specs = [self._tasks[t].spec for t, _ in r.queue]
        ends = finishes(start, [(s.earliest_start, c) for s, (_, c) in
                                zip(specs, r.queue, strict=True)])  # fmt: skip
        out += [(s.id, f, at_risk(f, s.deadline)) for s, f in zip(specs, ends, strict=True)]
        return out

    def forecast(self, task: str) -> tuple[float, bool] | None:
        """A task's predicted finish (ROS time) and whether it misses its deadline.

        The finish is the one the robot choice uses: the running task's countdown, then each
        queued task's predicted seconds from the previous one's goal, none started before its
        earliest start.

        Args:
            task: Task id.

        Returns:
            ``(finish, at_risk)``, or None when the task ended or is on no robot.
        """
        ts = self._task(task)
        if ts.ended or ts.robot is None:
            return None
        for task_id, finish, risk in self.forecasts(ts.robot):
            if task_id == task:
                return finish, risk
        return None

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
        if self._ordered(r, ts):
            r.queue.append((ts.spec.id, 0.0))
            self._reorder(r)
        else:
            start = self._choice.end_pose(r)
            cost = self._eta(start, ts.spec)
            ts.rest = self._rest(start, ts.spec)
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

    def _ordered(self, r: RobotRecord, ts: TaskRecord) -> bool:
        """Whether a task joining ``r``'s queue needs the ordering (else it goes last).

        Arrival order is the order when every queued task has the new task's priority and no
        task has a deadline; only then is appending the same as ordering (and cheaper).
        """
        spec = ts.spec
        if spec.deadline > 0.0:
            return True
        for task_id, _ in r.queue:
            other = self._tasks[task_id].spec
            if other.priority != spec.priority or other.deadline > 0.0:
                return True
        return False

    def _reorder(self, r: RobotRecord) -> None:
        """Order ``r``'s queue: priority, then at risk, then arrival (the running task stays).

        A task is at risk when, in its place by priority and arrival, its predicted finish is
        later than its deadline; at-risk tasks then go first within their priority. A task that
        an inserted goal (a traffic hold or side-step) runs before stays first: it had started.
        """
        ids = [t for t, _ in r.queue]
        keep = ids[:1] if r.current is not None and self._tasks[r.current].inserted else []
        ids = keep + sorted(
            ids[len(keep):],
            key=lambda t: order_key(self._tasks[t].spec.priority, False, self._tasks[t].arrival),
        )
        r.queue = deque((t, 0.0) for t in ids)
        self._rechain(r)
        risk = {task: late for task, _, late in self.forecasts(r.name)}
        ids = keep + sorted(ids[len(keep):], key=lambda t: order_key(
            self._tasks[t].spec.priority, risk[t], self._tasks[t].arrival))  # fmt: skip
        r.queue = deque((t, 0.0) for t in ids)
        self._rechain(r)

    def _pump(self, r: RobotRecord) -> None:
        """Make the first queued task that may start (earliest start) current when idle."""
        if r.current is not None or r.state != RobotState.IDLE or not r.queue or r.stop:
            return
        first = 0
        if self._holds:
            first = first_startable([self._tasks[t].spec.earliest_start for t, _ in r.queue],
                                    self._ros)  # fmt: skip
            if first is None:
                return
        if first == 0:
            task_id, cost = r.queue.popleft()
            # The next task's prediction already starts from this task's goal.
            r.queued_eta = r.queued_eta - cost if r.queue else 0.0
        else:  # an earlier task is held: this one goes first, the rest chain from its goal
            task_id = r.queue[first][0]
            del r.queue[first]
            r.current = task_id
            self._rechain(r)
        r.current = task_id
        r.state = RobotState.WAITING
        r.deadline = self._now + self.config.server_timeout
        r.tries = 0

    def _rechain(self, r: RobotRecord, limit: int | None = None, start: int = 0) -> None:
        """Recompute the queue's predictions from the current task's rest pose on.

        Args:
            r: The robot.
            limit: Recompute only ``limit`` queued tasks from ``start`` on (the later ones
                start from predicted rest poses that change little), None for all.
            start: Index of the first queued task to recompute.
        """
        pose = r.pose if r.current is None else self._tasks[r.current].end
        chain: deque[tuple[str, float]] = deque()
        for k, (task_id, cost) in enumerate(r.queue):
            ts = self._tasks[task_id]
            if k >= start and (limit is None or k < start + limit):
                cost = self._eta(pose, ts.spec)
                ts.rest = self._rest(pose, ts.spec)
            chain.append((task_id, cost))
            pose = ts.end
        r.queue = chain
        r.queued_eta = sum(c for _, c in chain)

    def _take(self, r: RobotRecord, task_id: str) -> None:
        """Remove a queued task; only the task after it is predicted again (a new start)."""
        index = next((k for k, q in enumerate(r.queue) if q[0] == task_id), None)
        if index is None:
            return
        del r.queue[index]
        self._rechain(r, limit=1, start=index)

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
        next_stop = outcome == Outcome.SUCCEEDED and not ts.spec.last_stop and r.stop is None
        r.current, r.state, r.request_id, r.accepted = None, RobotState.IDLE, "", False
        r.waits_for, r.want = (), None
        self._traffic_end(r, ts, outcome, result)
        r.pending, r.pending_msg, r.ros_deadline = None, "", None
        r.probes.clear()
        r.distance_remaining = math.nan
        if next_stop and result is not None and not self._aborted and not self._stopping_all:
            self._next_stop(r, ts, result)
            return
        policy = self._failure_policy(r, ts, outcome)
        ended = True
        if policy == Policy.REASSIGN:
            left = self._reassign(r, ts, outcome, msg)
            ended, msg = left is not None, left or msg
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
            self._take_over(r, f"re-planned: the goal on {r.name} ended")
        self._retry_blocked()

    @staticmethod
    def _failure_policy(r: RobotRecord, ts: TaskRecord, outcome: Outcome) -> Policy | None:
        """The failure policy that applies to task ``ts`` ending ``outcome`` on robot ``r``.

        Args:
            r: The robot.
            ts: The task.
            outcome: How it ended.

        Returns:
            Its ``on_failure``; None for an end that is no failure, or on a robot out of service.
        """
        return ts.spec.on_failure if outcome in FAILURES and r.stop is None else None

    def _reassign(self, r: RobotRecord, ts: TaskRecord, outcome: Outcome, msg: str) -> str | None:
        """Try task ``ts``, which failed on robot ``r``, on another robot (policy ``reassign``).

        Args:
            r: The robot it failed on.
            ts: The task (no longer ``r``'s current one, nor in its queue).
            outcome: How it failed.
            msg: Detail.

        Returns:
            None when another robot took it; else the message to end it with.
        """
        if ts.done:
            return (f"{msg} (reassign: {len(ts.done)} stop(s) already run on {r.name}; a task's "
                    "stops run on one robot)")  # fmt: skip
        ts.tries.append(act.Try(robot=r.name, outcome=outcome, message=msg))
        tried = {t.robot for t in ts.tries}
        target = self._choice.choose(ts, tried, healthy_only=True)
        if target is None or self._aborted or self._stopping_all:
            return f"{msg} (reassign: no other robot left; tried {', '.join(sorted(tried))})"
        self._assign(target, ts, r.name, f"reassigned after {outcome.value} on {r.name}: {msg}")
        return None

    def _next_stop(self, r: RobotRecord, ts: TaskRecord, result: ev.Result) -> None:
        """A stop of ``ts`` succeeded and more follow: the next one is ``r``'s current task."""
        ts.done.append((result.total_distance, result.elapsed_time))
        self._emit(
            act.StopReached(
                task=ts.spec.id, robot=r.name, stop=ts.spec.stop,
                total_distance=result.total_distance, elapsed_time=result.elapsed_time,
                finished_ros=self._ros,
            )
        )  # fmt: skip
        ts.spec = ts.spec.at_stop(ts.spec.stop + 1)
        ts.goal_id, ts.sent = None, None
        r.current, r.state, r.tries = ts.spec.id, RobotState.WAITING, 0
        r.deadline = self._now + self.config.server_timeout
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
        done = list(ts.done)
        if outcome == Outcome.SUCCEEDED and result is not None:
            done.append((result.total_distance, result.elapsed_time))
        last = (0.0, 0.0) if result is None else (result.total_distance, result.elapsed_time)
        if ts.done:  # a task with stops: its totals are those of every goal it drove
            last = (sum(d for d, _ in ts.done) + last[0], sum(e for _, e in ts.done) + last[1])
        self._emit(
            act.TaskEnded(
                task=ts.spec.id,
                robot=robot or ts.robot,
                outcome=outcome,
                message=msg,
                success=None if result is None else bool(result.success),
                total_distance=last[0],
                elapsed_time=last[1],
                stop=ts.spec.stop,
                stop_distance=tuple(d for d, _ in done),
                stop_elapsed=tuple(e for _, e in done),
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
        ts.arrival = next(self._arrivals)
        self._holds = self._holds or spec.earliest_start > 0.0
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
        self._take_over(r, f"re-planned: {r.name} back in service")

    def _on_tick(self, e: ev.Tick) -> None:
        """Every bounded wait, for every robot."""
        for r in self._robots.values():
            self._tick_robot(r)
            self._check_overrun(r)
            if self._holds and r.current is None and r.queue:
                self._pump(r)  # a held task's earliest start may have passed
        self._retry_blocked()
