"""A ROS-free fleet for the traffic rules of the dispatch core: robots that drive their paths.

:class:`TrafficDrive` wraps a :class:`~devkit.testing.fleet_dispatch_harness.Harness`: every
goal the core sends is accepted at once and driven along the controller rollout
(:func:`fleet.core.eta.predict`, one sample per 0.05 s control tick), with feedback poses along it
every ``feedback_period`` and a succeeded result at its end. Time advances in ticks; after every
event it checks that no two robots hold overlapping space in the core's reservations and that
no two bodies (circles of the half diagonal, no margin) ever overlap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core.dispatch import (
    Feedback,
    GoalAccepted,
    GoalStatus,
    Result,
    RobotState,
    SendGoal,
    ServerReady,
    Task,
    TaskSubmitted,
    Tick,
)
from fleet.core.eta import predict
from fleet.core.traffic import body_radius

#: Body circle (m): the ROSbot box's half diagonal, no margin.
BODY = body_radius(0.0)


@dataclass
class _Run:
    """One goal being driven.

    Attributes:
        goal_id: The goal.
        samples: ``(t, x, y, yaw)`` of the rollout.
        t0: Drive time at the start.
        fed: Drive time of the last feedback.
    """

    goal_id: str
    samples: list[tuple[float, float, float, float]]
    t0: float
    fed: float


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
    """

    h: Harness
    feedback_period: float = 0.2
    dt: float = 0.1
    poses: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    runs: dict[str, _Run] = field(default_factory=dict)
    min_gap: float = math.inf
    overlaps: list[tuple[float, list[tuple[str, str]]]] = field(default_factory=list)
    states: list[tuple[str, str, tuple[str, ...]]] = field(default_factory=list)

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
        self._check()

    def _start(self, goal: SendGoal) -> None:
        """Accept a goal and start driving it along its rollout."""
        pose = self.poses[goal.robot]
        p = predict(pose, (goal.x, goal.y, goal.final_heading))
        samples = [(0.0, *pose)] + [(s.t + 0.05, s.x, s.y, s.yaw) for s in p.samples]
        self.runs[goal.robot] = _Run(goal.request_id, samples, self.h.ros, self.h.ros)
        self._feed(
            GoalAccepted(
                robot=goal.robot, request_id=goal.request_id, now=self.h.now, ros_now=self.h.ros
            )
        )

    def _check(self) -> None:
        """Record reservation overlaps, the smallest centre gap and state changes."""
        res = self.h.core.reservations
        if res is not None:
            pairs = res.overlapping_pairs()
            if pairs:
                self.overlaps.append((self.h.ros, pairs))
        names = list(self.poses)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                pa, pb = self.poses[a], self.poses[b]
                self.min_gap = min(self.min_gap, math.hypot(pa[0] - pb[0], pa[1] - pb[1]))
        for s in self.h.core.status():
            seen = (s.name, str(s.state), s.waits_for)
            last = next((x for x in reversed(self.states) if x[0] == s.name), None)
            if last != seen:
                self.states.append(seen)

    def tick(self) -> None:
        """Advance one tick: move the driving robots, feed feedback, results and a Tick."""
        self.h.now += self.dt
        self.h.ros += self.dt
        for robot, run in list(self.runs.items()):
            t = self.h.ros - run.t0
            k = 0
            while k + 1 < len(run.samples) and run.samples[k + 1][0] <= t:
                k += 1
            self.poses[robot] = run.samples[k][1:]
            times = {"now": self.h.now, "ros_now": self.h.ros}
            if k + 1 >= len(run.samples):
                del self.runs[robot]
                self._feed(
                    Result(robot=robot, goal_id=run.goal_id, status=GoalStatus.SUCCEEDED,
                           success=True, total_distance=1.0, elapsed_time=t, **times)
                )  # fmt: skip
            elif self.h.ros - run.fed >= self.feedback_period - 1e-9:
                run.fed = self.h.ros
                self._feed(
                    Feedback(robot=robot, goal_id=run.goal_id, pose=self.poses[robot],
                             distance_remaining=1.0, **times)
                )  # fmt: skip
        self._feed(Tick(now=self.h.now, ros_now=self.h.ros))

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
