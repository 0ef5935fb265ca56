"""A ROS-free fleet for the traffic rules of the dispatch core: robots that drive their paths.

:class:`TrafficDrive` wraps a :class:`~devkit.testing.fleet_dispatch_harness.Harness`: every
goal the core sends is accepted at once and driven along the controller rollout
(:func:`fleet.core.eta.predict`, one sample per 0.05 s control tick, with the tolerances the core
set), with feedback poses along it every ``feedback_period`` and a succeeded result at its end.
Delays: a robot may drive slower than predicted (``slow``: a factor on its clock) and stall at
random (``stall``: chance per tick of standing still for that tick, from a seeded ``rng``). Time
advances in ticks; after every event it checks that no two robots hold overlapping space in the
core's reservations or claims, and after every tick (all robots moved) that no two bodies
(circles of the half diagonal, no margin) overlap.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import numpy as np

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core.dispatch import (
    CancelGoal,
    Feedback,
    GoalAccepted,
    GoalStatus,
    Result,
    RobotState,
    SendGoal,
    ServerReady,
    SetTolerances,
    Task,
    TaskSubmitted,
    Tick,
    TolerancesSet,
)
from fleet.core.eta import predict
from fleet.core.traffic import body_radius
from group_gp2.controller import Gains

#: Body circle (m): the ROSbot box's half diagonal, no margin.
BODY = body_radius(0.0)


@dataclass
class _Run:
    """One goal being driven.

    Attributes:
        goal_id: The goal.
        samples: ``(t, x, y, yaw)`` of the rollout.
        t: Drive time so far (the robot's own clock: slower robots count slower).
        fed: Drive time of the last feedback.
        k: The sample it is at.
    """

    goal_id: str
    samples: list[tuple[float, float, float, float]]
    t: float
    fed: float
    k: int = 0


@dataclass
class TrafficDrive:
    """Drives a harness's robots along their predicted paths.

    Attributes:
        h: The harness (its core must have traffic on).
        feedback_period: Seconds between feedback poses of a driving robot.
        dt: Tick (s).
        poses: Where each robot is.
        runs: Goals being driven, per robot.
        min_gap: Smallest distance seen between two robot centres (m).
        overlaps: Reservation overlaps seen (should stay empty).
        states: Every ``(robot, state, waits_for)`` seen, in order, without repeats.
        slow: Per robot, the factor of its drive clock (1: as predicted; 0.5: half speed).
        stall: Chance per tick that a driving robot stands still (with ``rng``).
        rng: Source of the stalls.
        tolerances: Per robot, the ``(goal, yaw)`` tolerances set on its server (None: default).
        contacts: Ticks at which two bodies overlapped (pairs counted once per tick).
        split: Per robot, its seconds with a submitted task open by what it did: ``own`` (drove
            a submitted goal), ``hold``, ``sidestep`` or ``detour`` (drove an inserted goal of
            that kind) and ``stand`` (drove nothing; summed: :attr:`waiting`).
    """

    h: Harness
    feedback_period: float = 0.2
    dt: float = 0.1
    poses: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    runs: dict[str, _Run] = field(default_factory=dict)
    min_gap: float = math.inf
    overlaps: list[tuple[float, list[tuple[str, str]]]] = field(default_factory=list)
    states: list[tuple[str, str, tuple[str, ...]]] = field(default_factory=list)
    slow: dict[str, float] = field(default_factory=dict)
    stall: float = 0.0
    rng: random.Random = field(default_factory=lambda: random.Random(0))
    tolerances: dict[str, tuple[float | None, float | None]] = field(default_factory=dict)
    contacts: int = 0
    split: dict[str, dict[str, float]] = field(default_factory=dict)
    _last: dict[str, tuple[str, str, tuple[str, ...]]] = field(default_factory=dict)
    _checked: int = -1
    _pairs: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        """Start every robot's server and let it settle."""
        self.poses = dict(self.h.robots)
        for robot in self.h.robots:
            self.h.ev(ServerReady, robot=robot)
        self.h.now += 1.01
        self.h.ros += 1.01
        self._feed(Tick(now=self.h.now, ros_now=self.h.ros))

    def submit(self, task: Task) -> None:
        """Submit a task now.

        Args:
            task: The task.
        """
        self._feed(TaskSubmitted(task=task, now=self.h.now, ros_now=self.h.ros))

    def _feed(self, event: object) -> None:
        """Feed an event, accept new goals, check the invariants."""
        for action in self.h.feed(event):
            if isinstance(action, SendGoal):
                self._start(action)
            elif isinstance(action, CancelGoal):
                self._cancel(action)
            elif isinstance(action, SetTolerances):
                self.tolerances[action.robot] = (action.goal_tolerance, action.yaw_tolerance)
                self._feed(
                    TolerancesSet(robot=action.robot, request_id=action.request_id, ok=True,
                                  now=self.h.now, ros_now=self.h.ros)
                )  # fmt: skip
        self._check()

    def _start(self, goal: SendGoal) -> None:
        """Accept a goal and start driving it along its rollout."""
        pose = self.poses[goal.robot]
        tol, yaw_tol = self.tolerances.get(goal.robot, (None, None))
        g = Gains()
        gains = Gains(goal_tolerance=tol or g.goal_tolerance,
                      yaw_tolerance=yaw_tol or g.yaw_tolerance)  # fmt: skip
        p = predict(pose, (goal.x, goal.y, goal.final_heading), gains)
        samples = [(0.0, *pose)] + [(s.t + 0.05, s.x, s.y, s.yaw) for s in p.samples]
        self.runs[goal.robot] = _Run(goal.request_id, samples, 0.0, 0.0)
        self._feed(
            GoalAccepted(
                robot=goal.robot, request_id=goal.request_id, now=self.h.now, ros_now=self.h.ros
            )
        )

    def _cancel(self, cancel: CancelGoal) -> None:
        """Cancel a running goal: the robot stops where it is, the result says canceled."""
        run = self.runs.get(cancel.robot)
        if run is None or cancel.goal_id not in (None, run.goal_id):
            return
        del self.runs[cancel.robot]
        self._feed(
            Result(robot=cancel.robot, goal_id=run.goal_id, status=GoalStatus.CANCELED,
                   success=False, total_distance=1.0, elapsed_time=run.t, now=self.h.now,
                   ros_now=self.h.ros)
        )  # fmt: skip

    def _check(self) -> None:
        """Record reservation overlaps and state changes (gaps: once per :meth:`tick`)."""
        res, co = self.h.core.reservations, self.h.core.coordinator
        pairs = res.overlapping_pairs() if res is not None else []
        if co is not None and co.version != self._checked:  # claims changed since the last check
            self._checked = co.version
            pairs += co.conflicting_claims()
        if pairs:
            self.overlaps.append((self.h.ros, pairs))
        for r in self.h.core._robots.values():  # the status() fields, without building it
            seen = (r.name, str(r.state), r.waits_for)
            if self._last.get(r.name) != seen:
                self._last[r.name] = seen
                self.states.append(seen)

    def _gaps(self) -> np.ndarray:
        """The centre distance of every two robots (plain numpy: scipy's pdist costs more here)."""
        xy = np.array([p[:2] for p in self.poses.values()], dtype=float)
        if self._pairs is None or len(self._pairs[0]) != len(xy) * (len(xy) - 1) // 2:
            self._pairs = np.triu_indices(len(xy), 1)
        i, j = self._pairs
        return np.hypot(xy[i, 0] - xy[j, 0], xy[i, 1] - xy[j, 1])

    def tick(self) -> None:
        """Advance one tick: move the driving robots, feed feedback, results and a Tick."""
        self.h.now += self.dt
        self.h.ros += self.dt
        for robot, run in list(self.runs.items()):
            if self.runs.get(robot) is not run:
                continue  # canceled (or replaced) by another robot's event this tick
            if not (self.stall and self.rng.random() < self.stall):
                run.t += self.dt * self.slow.get(robot, 1.0)
            t = run.t
            k = run.k
            while k + 1 < len(run.samples) and run.samples[k + 1][0] <= t:
                k += 1
            run.k = k
            self.poses[robot] = run.samples[k][1:]
            times = {"now": self.h.now, "ros_now": self.h.ros}
            if k + 1 >= len(run.samples):
                del self.runs[robot]
                self._feed(
                    Result(robot=robot, goal_id=run.goal_id, status=GoalStatus.SUCCEEDED,
                           success=True, total_distance=1.0, elapsed_time=t, **times)
                )  # fmt: skip
            elif run.t - run.fed >= self.feedback_period - 1e-9:
                run.fed = run.t
                self._feed(
                    Feedback(robot=robot, goal_id=run.goal_id, pose=self.poses[robot],
                             distance_remaining=1.0, **times)
                )  # fmt: skip
        self._feed(Tick(now=self.h.now, ros_now=self.h.ros))
        busy = {t.robot for t in self.h.core._tasks.values() if not t.ended and not t.inserted}
        for robot in busy:
            kind = self._kind(robot) if robot in self.runs else "stand"
            times = self.split.setdefault(robot, {})
            times[kind] = times.get(kind, 0.0) + self.dt
        if len(self.poses) > 1:  # every robot moved: the poses of one instant
            gaps = self._gaps()
            self.min_gap = min(self.min_gap, float(gaps.min()))
            self.contacts += int((gaps < 2 * BODY).sum())

    @property
    def waiting(self) -> float:
        """Robot seconds with a submitted task open while not driving."""
        return sum(times.get("stand", 0.0) for times in self.split.values())

    def _kind(self, robot: str) -> str:
        """What ``robot`` drives now: ``own``, or the kind of the inserted goal (``hold-3-r1``)."""
        current = self.h.core._robots[robot].current
        task = self.h.core._tasks.get(current) if current is not None else None
        return current.split("-", 1)[0] if task is not None and task.inserted else "own"

    def run(self, limit: float = 600.0) -> float:
        """Tick until every task ended (or ``limit`` seconds passed).

        Args:
            limit: Most seconds to drive.

        Returns:
            Seconds driven (the makespan).

        Raises:
            AssertionError: Tasks still open after ``limit``.
        """
        start = self.h.ros
        while self.h.core.open_tasks:
            if self.h.ros - start > limit:
                states = {s.name: (s.state, s.waits_for) for s in self.h.core.status()}
                raise AssertionError(f"open after {limit} s: {self.h.core.open_tasks}; {states}")
            self.tick()
        return self.h.ros - start

    def blocked_seen(self, robot: str) -> list[tuple[str, ...]]:
        """Whom ``robot`` was seen waiting for, in order.

        Args:
            robot: Robot name.

        Returns:
            Each ``waits_for`` it had while BLOCKED.
        """
        return [w for n, s, w in self.states if n == robot and s == RobotState.BLOCKED]
