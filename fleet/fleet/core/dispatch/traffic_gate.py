"""The dispatch core's traffic gate: a goal goes out only once its path is free.

With ``DispatchConfig.traffic`` (:mod:`fleet.core.traffic`) a goal is sent only once the space its
predicted path sweeps overlaps no space another robot holds (parked robots hold their footprint; a
driving robot releases its path behind it as feedback shows progress); until then its robot is
BLOCKED. Every change re-checks the BLOCKED robots in the fleet's order; what stays blocked is
resolved: a cycle of waits, or a wait for a parked robot with no more goals, gets a side-step goal
inserted for one robot (marked ``inserted``); without one the waiting robots wait while another
robot is busy and fail, naming the conflict, once none is (fleet/README.md, "Traffic").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from fleet.core.dispatch import actions as act
from fleet.core.dispatch import events as ev
from fleet.core.dispatch.choice import RobotChoice
from fleet.core.dispatch.model import DispatchConfig, PathFn, Pose, RobotRecord, TaskRecord
from fleet.core.dispatch.states import Policy, RobotState
from fleet.core.report import Outcome
from fleet.core.traffic import Reservations, body_radius, describe, find_cycle, predicted_path
from fleet.core.traffic import sidestep as find_sidestep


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
    ``_tick_robot``, re-plans a queue with ``_rechain``, emits with ``_emit``), and those steps call
    back into it (``_gate``, ``_retry_blocked``); one object keeps the calls plain. It owns the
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
        """Reservations of the robots' start poses (None with traffic off), no side-steps yet."""
        self._path = path or predicted_path
        self.reservations = None
        if self.config.traffic:
            radius = body_radius(self.config.traffic_margin)
            self.reservations = Reservations({n: r.pose for n, r in self._robots.items()}, radius)
        self._inserted = 0
        self._retrying = False
        self._retry_again = False

    def _gate(self, r: RobotRecord) -> None:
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
                cycle,
                f"traffic deadlock: {describe(waits, cycle)}; no side-step resolves it",
            )
        busy = any(r.current is not None and r.state != RobotState.BLOCKED for r in self._by_index)
        if unresolved is not None and not busy:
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
        ts = TaskRecord(spec, robot=s.name, inserted=why)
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
                predicted_finish=self._choice.queue_eta(s), inserted=True, x=spot[0], y=spot[1],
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
