"""The dispatch core's traffic gate: a goal goes out only as far as its path is free.

``DispatchConfig.traffic`` picks the mode (fleet/README.md, "Traffic"):

- ``"spacetime"`` (the default, also ``True`` and ``"on"``): space and time
  (:mod:`fleet.core.traffic.coordinator`).
  A robot claims its predicted path up to the first critical section another robot passes first
  (or still occupies); short of its goal it gets an inserted *hold* goal to the end of its claim
  (marked ``inserted``) and its own goal once the rest is claimed; a hold whose way on becomes
  free while the robot drives to it is canceled and ends as reached (*lifted*). It is BLOCKED
  only while it stands still waiting. Feedback releases the stations behind a robot and
  re-checks the others.
- ``"zones"``: zone blocking
  (:class:`fleet.core.traffic.Reservations`): a goal is sent only once the space its whole
  predicted path sweeps overlaps no space another robot holds.
- ``"off"`` (also ``False``): every robot drives as if alone.

In both managed modes what stays blocked is resolved alike: a cycle of waits, or a wait for a
parked robot with no more goals, gets a side-step goal inserted for one robot (marked
``inserted``); without one the waiting robots wait while another robot is busy and fail, naming
the conflict, once none is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fleet.core.dispatch import actions as act
from fleet.core.dispatch import events as ev
from fleet.core.dispatch.choice import RobotChoice
from fleet.core.dispatch.model import DispatchConfig, PathFn, Pose, RobotRecord, TaskRecord
from fleet.core.dispatch.states import Policy, RobotState
from fleet.core.report import Outcome
from fleet.core.traffic import (
    BRANCH,
    Reservations,
    Space,
    body_radius,
    describe,
    find_cycle,
    predicted_path,
    resample,
)
from fleet.core.traffic import detour as find_detour
from fleet.core.traffic import sidestep as find_sidestep
from fleet.core.traffic.coordinator import Coordinator, Grant, SectionView
from fleet.core.traffic.reservations import braking_distance, stopping_distance

#: Position tolerance (m) of an inserted hold goal: the robot stops up to this short of the hold
#: point (its claim ends there), without the controller's slow final approach to 0.10 m.
HOLD_TOLERANCE = 0.25
#: Heading tolerance (rad) of a hold goal: its heading is the travel direction; no turn on the spot.
HOLD_YAW_TOLERANCE = 0.6
#: Most distance (m) between the points of a stop zone that a stopped robot's next path is
#: rolled out from (:meth:`TrafficGate._path_from_rest`): a body between two of them keeps at
#: least 0.06 m of the 0.10 m margin inside the claimed discs.
ZONE_STEP = 0.25
#: Claims mode: steady seconds between two searches for side-steps that resolve a conflict.
RESOLVE_PERIOD = 1.0
#: Claims mode: steady seconds an unresolvable conflict may last, nobody busy, before it fails.
STUCK_GRACE = 10.0
#: Spacetime: position tolerance (m) of a side-step goal when there is room for it: the robot
#: may stop up to this short of its spot (every such place frees the robots it steps aside
#: for), so that it does not creep through the controller's final approach to 0.10 m; heading
#: tolerance as for a hold (its heading is the travel direction).
STEP_TOLERANCE = 0.25
#: Prefix of the ids of inserted hold goals.
HOLD_PREFIX = "hold-"


def traffic_mode(value: bool | str | None) -> str:
    """``"spacetime"``, ``"zones"`` or ``"off"`` from a mission's or config's ``traffic`` value.

    Space and time is the default: it reaches every goal wherever it was measured, as zones do,
    with no contact, mostly faster (fleet/README.md, "Traffic"). YAML reads an unquoted ``on`` as
    ``true``, so each mode has a name of its own.

    Args:
        value: ``"zones"``; ``True``/``"on"``/``"spacetime"``/None (spacetime); ``False``/``"off"``.

    Returns:
        The mode.

    Raises:
        ValueError: Anything else.
    """
    if value == "zones":
        return "zones"
    if value is False or value == "off":
        return "off"
    if value is None or value is True or value in ("on", "spacetime"):
        return "spacetime"
    raise ValueError(f"traffic must be zones (on), spacetime or off, got {value!r}")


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


class TrafficGate:
    """Mixin of :class:`~fleet.core.dispatch.Dispatcher`: gate before a goal, re-checks, side-steps.

    A mixin rather than a helper object: the gate is a step of the robot machine (it goes on with
    the dispatcher's ``_configure``, ends goals with ``_finish``, starts an inserted side-step with
    ``_tick_robot``, re-plans a queue with ``_rechain``, emits with ``_emit``, ends the goal of a
    failed hold by the dispatcher's rule, ``_failure_policy`` and ``_reassign``), and those steps
    call back into it (``_gate``, ``_retry_blocked``); one object keeps the calls plain. It owns the
    traffic state (:meth:`_init_traffic`); the attributes below are the dispatcher's.
    """

    config: DispatchConfig
    reservations: Reservations | None
    _robots: dict[str, RobotRecord]
    _by_index: list[RobotRecord]
    _tasks: dict[str, TaskRecord]
    _choice: RobotChoice
    _now: float

    def _init_traffic(self, path: PathFn | None) -> None:
        """Reservations or claims of the robots' start poses (none with traffic off)."""
        self._path = path or predicted_path
        self.reservations = None
        self.coordinator: Coordinator | None = None
        self.traffic_mode = traffic_mode(self.config.traffic)
        radius = body_radius(self.config.traffic_margin)
        poses = {n: r.pose for n, r in self._robots.items()}
        if self.traffic_mode == "zones":
            self.reservations = Reservations(poses, radius)
        elif self.traffic_mode == "spacetime":
            self.coordinator = Coordinator(poses, radius)
        self._inserted = 0
        self._planned_at: dict[str, float] = {}
        self._next_resolve = -math.inf
        self._stuck_since: float | None = None
        self._retrying = False
        self._retry_again = False

    @property
    def _managed(self) -> bool:
        """Traffic is managed (``spacetime`` or ``zones``)."""
        return self.reservations is not None or self.coordinator is not None

    # ------------------------------------------------------------------ hooks of the core
    def _traffic_held(self, robot: str) -> Space | None:
        """The space ``robot`` holds (zones) or claims (on); None with traffic off."""
        if self.coordinator is not None:
            return self.coordinator.claimed(robot)
        return self.reservations.held(robot) if self.reservations is not None else None

    def _traffic_note(self, r: RobotRecord) -> str:
        """``waiting for r3 at section 2`` while ``r`` waits or drives to a hold point (on)."""
        co = self.coordinator
        if co is None or r.current is None:
            return ""
        if r.state == RobotState.BLOCKED or r.current.startswith(HOLD_PREFIX):
            return co.why(r.name)
        return ""

    def _traffic_sections(self, r: RobotRecord) -> tuple[SectionView, ...]:
        """The critical sections ahead where ``r`` passes second (spacetime; else none)."""
        co = self.coordinator
        if co is None or co.tracks[r.name].fixed:
            return ()
        return co.views(r.name)

    def _traffic_hold_point(self, r: RobotRecord) -> tuple[float, float] | None:
        """Where ``r`` waits while it has a traffic note (spacetime), else None."""
        co = self.coordinator
        if co is None or not self._traffic_note(r):
            return None
        tr = co.tracks[r.name]
        return None if tr.fixed else tr.route.xy(tr.c)

    def _traffic_advance(self, r: RobotRecord) -> bool:
        """A feedback pose of ``r``: release space behind it; True when some was released."""
        if self.coordinator is not None:
            return self.coordinator.advance(r.name, r.pose)
        return self.reservations is not None and self.reservations.advance(r.name, r.pose)

    def _traffic_adopt(self, r: RobotRecord, ts: TaskRecord) -> None:
        """An adopted goal (resume) drives already: hold its whole path, come what may."""
        path = self._path(r.pose, ts.spec)
        if self.coordinator is not None:
            self._claim_all(r.name, path, ts.spec.id)
        elif self.reservations is not None:
            self.reservations.reserve(r.name, self.reservations.wanted(path))

    def _traffic_end(
        self, r: RobotRecord, ts: TaskRecord, outcome: Outcome, result: ev.Result | None
    ) -> None:
        """Robot ``r``'s goal of task ``ts`` ended: hold where it stands, or may still brake to.

        A hold goal that succeeded keeps the route of the task it holds for (its own goal goes
        out next, from there); any other success parks the robot at its goal, except that of a
        stop with a loose position tolerance (:attr:`~fleet.core.dispatch.events.Task.loose`),
        which, like any other end, holds the path ahead of its last pose that it may still
        drive (zones: the reservation).
        """
        if not self._managed:
            return
        if self.coordinator is not None:
            co = self.coordinator
            hold = ts.inserted and ts.spec.id.startswith(HOLD_PREFIX)
            if outcome == Outcome.SUCCEEDED and hold:
                co.arrive(r.name)
            elif outcome == Outcome.SUCCEEDED and ts.spec.loose:  # it may still drive on
                co.stop(r.name, r.pose, braking_distance(), on_route=True)
            elif outcome == Outcome.SUCCEEDED:
                co.park(r.name, r.pose)
            elif result is None:
                co.stop(r.name, r.pose, stopping_distance())
            else:
                co.stop(r.name, r.pose, braking_distance())
            if hold and outcome != Outcome.SUCCEEDED and r.queue:
                # The goal it held for ends with it (else a silent server would get hold
                # after hold); the hold carries that goal's failure policy, and a goal to
                # reassign is tried on another robot.
                own = self._tasks[r.queue[0][0]]
                self._take(r, own.spec.id)
                msg = f"its traffic hold {ts.spec.id} ended {outcome.value}"
                if self._failure_policy(r, own, outcome) == Policy.REASSIGN:
                    msg = self._reassign(r, own, outcome, msg)
                if msg is not None:
                    self._end(own, outcome, msg, robot=r.name)
            return
        if outcome == Outcome.SUCCEEDED and not ts.spec.loose:
            self.reservations.park(r.name, r.pose)
        elif result is None:
            self.reservations.stop(r.name, r.pose, stopping_distance())
        else:  # a failure, or a loose stop's success: it may still drive on
            self.reservations.stop(r.name, r.pose, braking_distance(), result.total_distance)

    def _claim_all(self, robot: str, path: object, task: str) -> None:
        """Claims mode: ``robot`` drives ``path`` whole from now (an adopted goal, a side-step)."""
        co = self.coordinator
        co.plan(robot, co.route(path), task)
        co.claim_whole(robot)

    # ------------------------------------------------------------------ the gate
    def _gate(self, r: RobotRecord) -> None:
        """Traffic gate before a goal: claim or reserve its path and go on, or wait BLOCKED."""
        if self.coordinator is not None:
            self._claim_gate(r)
            return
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

    def _go(self, r: RobotRecord) -> None:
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

    def _claim_gate(self, r: RobotRecord) -> None:
        """Claims mode: the current task's goal, a hold goal before it, or BLOCKED."""
        co = self.coordinator
        ts = self._tasks[r.current]
        if ts.inserted:  # a hold or a side-step: claimed when it was inserted
            self._go(r)
            return
        if not co.planned(r.name, ts.spec.id):
            co.plan(r.name, co.route(self._path_from_rest(r, ts.spec)), ts.spec.id)
            self._planned_at[r.name] = self._now
        if not self._apply_grant(r, self._grant(r.name)):
            r.state = RobotState.BLOCKED
            self._retry_blocked()

    def _path_from_rest(self, r: RobotRecord, spec: ev.Task) -> np.ndarray:
        """The predicted path of ``spec`` from wherever robot ``r`` may stand (claims mode).

        After a goal that ended without success, or a loose stop, the robot may have braked to
        anywhere on its stop zone (up to the braking distance past its last feedback pose): the
        path is then rolled out from points of the zone at most :data:`ZONE_STEP` apart, each a
        branch of one route, so that its claims cover the robot wherever it came to rest.
        """
        zone = self.coordinator.stop_zone(r.name)
        if zone is None:
            return self._path(r.pose, spec)
        # The zone starts at the pose, or at its route's station nearest to it (a loose stop).
        start = (float(zone[0][0]), float(zone[0][1]), r.pose[2])
        parts = [np.asarray(self._path(start, spec), dtype=float)]
        for x, y in resample(zone, ZONE_STEP)[1:]:
            parts += [np.array([BRANCH]), self._path((float(x), float(y), r.pose[2]), spec)]
        return np.vstack(parts)

    def _grant(self, robot: str) -> Grant:
        """The coordinator's grant for ``robot``, or a wait while routes are still being planned.

        Goals submitted together are gated one by one. While another robot was planned at this
        same moment, a robot gets nothing yet: at the next event time every route is known, the
        fleet's plan (:mod:`fleet.core.traffic.schedule`) can order the sections, and it is
        granted then. Without the wait, the first robots gated would take whole goals before
        the routes of the others were known. A robot planned alone at its moment is granted at
        once.
        """
        if not self._may_hold(robot) and any(
            t == self._now for n, t in self._planned_at.items() if n != robot
        ):
            return Grant("wait", self.coordinator.tracks[robot].c)
        return self.coordinator.grant(robot, self._may_hold(robot), self._ros)

    def _may_hold(self, robot: str) -> bool:
        """Whether ``robot`` may get a hold now: not at the moment its route was planned.

        Goals submitted together are gated one by one; a hold point must lie in none of their
        routes, so holds wait for the next event time, when all of them are planned.
        """
        return self._now > self._planned_at.get(robot, -math.inf)

    def _apply_grant(self, r: RobotRecord, g: Grant) -> bool:
        """Go on after a grant: the goal itself, an inserted hold goal; False when it must wait."""
        co = self.coordinator
        if g.kind == "goal":
            self._go(r)
            return True
        r.waits_for = co.waits(r.name)
        r.want = co.remaining(r.name)
        if g.kind == "wait":
            return False
        self._inserted += 1
        while f"{HOLD_PREFIX}{self._inserted}-{r.name}" in self._tasks:  # a submitted id
            self._inserted += 1
        own = self._tasks[r.current].spec.on_failure
        spec = ev.Task(
            id=f"{HOLD_PREFIX}{self._inserted}-{r.name}", x=g.x, y=g.y, final_heading=g.heading,
            robot=r.name, goal_tolerance=HOLD_TOLERANCE, yaw_tolerance=HOLD_YAW_TOLERANCE,
            on_failure=Policy.CONTINUE if own == Policy.REASSIGN else own,
        )  # fmt: skip
        why = f"traffic hold before its goal: {co.why(r.name)}"
        self._tasks[spec.id] = TaskRecord(spec, robot=r.name, inserted=why)
        r.queue.appendleft((r.current, 0.0))
        r.current, r.state, r.want = spec.id, RobotState.WAITING, None
        r.deadline, r.tries = self._now + self.config.server_timeout, 0
        self._rechain(r)
        self._emit(
            act.TaskAssigned(
                task=spec.id, robot=r.name, previous=None, reason=why,
                predicted_finish=self._choice.queue_eta(r), inserted=True, x=g.x, y=g.y,
            )
        )  # fmt: skip
        self._go(r)
        return True

    def _retry_blocked(self) -> None:
        """Re-check every BLOCKED robot (fleet order), then resolve what stays blocked."""
        if not self._managed:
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
                    if self.coordinator is not None:
                        g = self._grant(r.name)
                        if self._apply_grant(r, g):
                            self._retry_again = True
                        continue
                    blockers = self.reservations.blockers(r.name, r.want)
                    if blockers:
                        r.waits_for = blockers
                        continue
                    self.reservations.reserve(r.name, r.want)
                    self._go(r)
                if not self._retry_again:
                    self._lift_holds()
                    self._resolve()
        finally:
            self._retrying = False

    def _lift_holds(self) -> None:
        """Spacetime: end a running hold goal early once its robot may drive on to its goal.

        The robot claims the rest of its route at once (:meth:`Coordinator.lift`) and its hold
        goal is canceled; the canceled result ends the hold as reached (``lifted``), and its own
        goal goes out from where it is, so that it does not slow down for a hold point it no
        longer needs. A cancel that comes late is harmless: the robot stops at its hold point by
        itself, as it would have, inside its claim.
        """
        co = self.coordinator
        if co is None:
            return
        for r in self._by_index:
            if r.state != RobotState.ACTIVE or not r.accepted or r.current is None:
                continue
            ts = self._tasks[r.current]
            if ts.lifted or not (ts.inserted and ts.spec.id.startswith(HOLD_PREFIX)):
                continue
            if co.lift(r.name):
                ts.lifted = True
                self._cancel(r, r.request_id, "traffic hold lifted: the way to its goal is free")

    def _resolve(self) -> None:
        """Resolve one conflict among the BLOCKED robots (a side-step or failures), if any.

        Order: a wait for a robot that cannot move (out of service or lost, parked) fails the
        waiting robot (claims mode: unless a detour round it is free); a wait for a parked robot
        with no more goals side-steps it (claims mode: or takes a waiting robot round it); a
        cycle of waits side-steps one robot of the cycle. Without a side-step the conflict waits
        while
        any other robot is busy (its goal runs or is about to start: the space may change), and
        fails the robots once none is. Any change sets ``_retry_again`` (the caller re-checks).
        """
        blocked = {n: r for n, r in self._robots.items() if r.state == RobotState.BLOCKED}
        if not blocked:
            return
        if self.coordinator is not None:
            # Claims change with every feedback: search side-steps at most once per second.
            if self._now < self._next_resolve:
                return
            self._next_resolve = self._now + RESOLVE_PERIOD
        waits = {n: r.waits_for for n, r in blocked.items()}
        for w, r in blocked.items():
            for b in r.waits_for:
                rb = self._robots[b]
                if rb.current is None and (not rb.in_service or rb.lost):
                    if self.coordinator is not None and self._detour(r, rb):
                        return  # claims mode: round the robot that cannot move
                    why = rb.stop[1] if rb.stop else "its server is lost"
                    self._traffic_fail(
                        [w], f"its path is blocked by {b}, which cannot move ({why}), "
                        f"parked at ({rb.pose[0]:.2f}, {rb.pose[1]:.2f}), and no detour "
                        "round it is free",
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
            # Claims mode: the waiting robots may crowd round it; free one of them at a time.
            if self.coordinator is not None and len(waiting) > 1:
                if any(self._sidestep(rb, [w], blocked) for w in waiting):
                    return
            # Claims mode: or a waiting robot goes round it.
            if self.coordinator is not None:
                if any(self._detour(self._robots[w], rb) for w in waiting):
                    return
            unresolved = unresolved or (
                waiting, f"blocked by {b}, parked with no more goals at "
                f"({rb.pose[0]:.2f}, {rb.pose[1]:.2f}), and no side-step of {b} nor detour "
                "round it frees the path",
            )  # fmt: skip
        cycle = find_cycle({w: [b for b in x if b in blocked] for w, x in waits.items()})
        if cycle is not None:
            for s in cycle:
                waiting = [n for n, x in waits.items() if s in x]
                if self._sidestep(self._robots[s], waiting, blocked):
                    return
            unresolved = unresolved or (
                cycle,
                f"traffic deadlock: {describe(waits, cycle)}; no side-step resolves it",
            )
        busy = any(r.current is not None and r.state != RobotState.BLOCKED for r in self._by_index)
        if unresolved is None or busy:
            self._stuck_since = None
        elif self.coordinator is not None and (
            self._stuck_since is None or self._now - self._stuck_since < STUCK_GRACE
        ):
            # Claims mode: robots stand round the conflict; a side-step elsewhere may free it.
            self._stuck_since = self._now if self._stuck_since is None else self._stuck_since
        else:
            self._traffic_fail(*unresolved)

    def _sidestep(
        self, s: RobotRecord, waiting: list[str], blocked: Mapping[str, RobotRecord]
    ) -> bool:
        """Insert a side-step goal for robot ``s`` that frees the robots ``waiting`` for it.

        Args:
            s: The robot to move (parked: idle, or BLOCKED).
            waiting: The robots whose wanted paths it must leave.
            blocked: Every BLOCKED robot (their wanted paths are avoided when possible).

        Returns:
            Whether a side-step was inserted.
        """
        if s.sidesteps >= self.config.traffic_sidesteps or not s.in_service or s.lost:
            return False
        radius = body_radius(self.config.traffic_margin)
        avoid = [b.want for n, b in blocked.items() if n != s.name]
        co = self.coordinator
        if co is not None:  # every route still to drive, not only the blocked robots' ones
            avoid += [co.remaining(n) for n, tr in co.tracks.items()
                      if n != s.name and n not in blocked and not tr.fixed]  # fmt: skip
        held = [self._traffic_held(n) for n in self._robots if n != s.name]
        # Spacetime: a quick step if there is room, else an exact one. Zones: exact (its stop
        # zones hold the footprint at the last pose, which may lie outside the held path).
        for slack in (STEP_TOLERANCE, 0.0) if co is not None else (0.0,):
            spot = find_sidestep(
                (s.pose[0], s.pose[1]),
                radius,
                held=held,
                free=[blocked[n].want for n in waiting],
                prefer_free=avoid,
                bounds=self.config.traffic_bounds,
                step=radius / 2.0,
                path=lambda c: self._path(s.pose, _Spot(c, s.pose)),
                slack=slack,
                yaw=s.pose[2],
            )
            if spot is not None:
                break
        if spot is None:
            return False
        s.freed |= set(waiting)
        self._insert_step(
            s, spot, "sidestep", f"traffic side-step to free {', '.join(waiting)}",
            (slack, HOLD_YAW_TOLERANCE) if slack else None,
        )  # fmt: skip
        return True

    def _detour(self, w: RobotRecord, b: RobotRecord) -> bool:
        """Claims mode: a via point that takes BLOCKED robot ``w`` round parked robot ``b``.

        Args:
            w: The waiting robot (its current task is its own goal).
            b: The robot parked in its way.

        Returns:
            Whether a detour goal was inserted.
        """
        if w.sidesteps >= self.config.traffic_sidesteps or w.current is None:
            return False
        goal = self._tasks[w.current].spec
        radius = body_radius(self.config.traffic_margin)
        spot = find_detour(
            (w.pose[0], w.pose[1]),
            (goal.x, goal.y),
            radius,
            obstacle=self._traffic_held(b.name),
            held=[self._traffic_held(n) for n in self._robots if n != w.name],
            bounds=self.config.traffic_bounds,
            step=radius / 2.0,
            path=lambda c: self._path(w.pose, _Spot(c, w.pose)),
        )
        if spot is None:
            return False
        self._insert_step(w, spot, "detour", f"traffic detour round {b.name}, parked in its way")
        return True

    def _insert_step(
        self,
        s: RobotRecord,
        spot: tuple[float, float],
        prefix: str,
        why: str,
        tolerances: tuple[float, float] | None = None,
    ) -> None:
        """Insert a goal to ``spot`` for robot ``s`` before its own (a side-step, a detour).

        Args:
            s: The robot (parked: idle, or BLOCKED).
            spot: Where it goes (checked free: its path is held from now on).
            prefix: Id prefix (``sidestep``, ``detour``).
            why: The reason announced and reported.
            tolerances: ``(position, heading)`` tolerances of the goal (None: the server's).
        """
        self._inserted += 1
        while f"{prefix}-{self._inserted}-{s.name}" in self._tasks:  # a submitted id
            self._inserted += 1
        heading = math.atan2(spot[1] - s.pose[1], spot[0] - s.pose[0])
        tol, yaw_tol = tolerances or (None, None)
        spec = ev.Task(
            id=f"{prefix}-{self._inserted}-{s.name}", x=spot[0], y=spot[1],
            final_heading=heading, robot=s.name, on_failure=Policy.CONTINUE,
            goal_tolerance=tol, yaw_tolerance=yaw_tol,
        )  # fmt: skip
        ts = TaskRecord(spec, robot=s.name, inserted=why)
        self._tasks[spec.id] = ts
        s.sidesteps += 1
        if s.current is not None:  # BLOCKED: its own task waits behind the side-step
            s.queue.appendleft((s.current, 0.0))
        s.current, s.state, s.waits_for, s.want = spec.id, RobotState.WAITING, (), None
        s.deadline, s.tries = self._now + self.config.server_timeout, 0
        # Held from now on (checked free above): its gate passes whenever its server is ready.
        if self.coordinator is not None:
            self._claim_all(s.name, self._path(s.pose, spec), spec.id)
        else:
            self.reservations.reserve(s.name, self.reservations.wanted(self._path(s.pose, spec)))
        self._rechain(s)
        self._emit(
            act.TaskAssigned(
                task=spec.id, robot=s.name, previous=None, reason=why,
                predicted_finish=self._choice.queue_eta(s), inserted=True, x=spot[0], y=spot[1],
            )
        )  # fmt: skip
        self._tick_robot(s)
        self._retry_again = True

    def _traffic_fail(self, robots: list[str], why: str) -> None:
        """Fail the BLOCKED robots' current goals (never driving into the conflict)."""
        for name in robots:
            r = self._robots[name]
            if r.state == RobotState.BLOCKED:
                self._finish(r, Outcome.FAILED, f"traffic: {name}: {why}")
        self._retry_again = True
