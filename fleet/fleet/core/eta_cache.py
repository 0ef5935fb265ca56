"""The controller-rollout ETA as the dispatch core's ``eta(pose, task)`` callable (ROS-free).

:func:`fleet.core.eta.predict` rolls out the GP2 controller tick by tick (a few ms per goal on this
machine, fleet/README.md "ETA"). The core asks for ETAs on every "any robot" decision (one per
robot in service), on every queue change and for every status (the current task from the
robot's latest feedback pose), so :class:`CachedEta` keeps the answers in a bounded LRU keyed by
the pose and goal rounded to ``quantum_m`` / ``quantum_rad`` and whether the pose is within the
goal tolerance: a robot standing still, or a queue that did not change, costs a dictionary lookup;
a moving robot costs one rollout per ``quantum_m`` of travel at most. The rollout starts from the
pose itself, not from its rounded cell: a robot turning to its final heading rests just inside
the tolerance, and a start rounded outside it was predicted to drive back in first (8.35 s
instead of 1.3 s in ``benchmarks/bench_serve.py``).

Every rollout is bounded in wall time (``budget_s``, besides the rollout's own tick cap), so no
single goal can hold the dispatcher; :meth:`CachedEta.lower_bound`
(:func:`fleet.core.eta.lower_bound`) lets the dispatcher skip the rollouts of robots that cannot
win.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from fleet.core.dispatch.core import Pose, default_timeout
from fleet.core.dispatch.events import Task
from fleet.core.eta import Shortcut, default_long_goals, predict_fast
from fleet.core.eta_hops import default_short_hops
from group_gp2.controller import Gains

#: Default wall-time budget of one rollout (s): about 5 000 control ticks on this machine, 120 m
#: of straight drive; a longer goal gets the default time bound as its ETA.
ROLLOUT_BUDGET_S = 0.1


class CachedEta:
    """``eta(pose, task) -> seconds`` from :func:`fleet.core.eta.predict`, memoised and bounded.

    A goal the rollout does not reach within its caps (gains that never converge, a goal beyond
    the wall-time budget) is given the mission's default time bound instead of infinity, so
    queue sums stay finite and such a robot still sorts last in practice; that bound is above
    :meth:`lower_bound` too.

    Attributes:
        maxsize: Most cached predictions (the least recently used is dropped first).
        quantum_m: Rounding of positions in the cache key (m).
        quantum_rad: Rounding of headings in the cache key (rad).
        hits: Lookups answered from the cache.
        misses: Rollouts run.
    """

    def __init__(
        self,
        maxsize: int = 4096,
        quantum_m: float = 0.02,
        quantum_rad: float = 0.02,
        budget_s: float = ROLLOUT_BUDGET_S,
    ) -> None:
        """Create an empty cache.

        Args:
            maxsize: Most cached predictions (>= 1).
            quantum_m: Position rounding (m, > 0): poses this close share one prediction.
            quantum_rad: Heading rounding (rad, > 0).
            budget_s: Wall-time budget of one rollout (s, > 0).

        Raises:
            ValueError: A bound that is not positive.
        """
        if maxsize < 1 or not quantum_m > 0.0 or not quantum_rad > 0.0 or not budget_s > 0.0:
            raise ValueError(
                f"CachedEta needs maxsize >= 1 and positive quanta and budget, got {maxsize}, "
                f"{quantum_m}, {quantum_rad}, {budget_s}"
            )
        self.budget_s = budget_s
        self.maxsize, self.quantum_m, self.quantum_rad = maxsize, quantum_m, quantum_rad
        self._cache: OrderedDict[tuple[int, ...], Shortcut] = OrderedDict()
        self.hits = self.misses = 0
        #: The rollout's position tolerance (its default gains): its start phase depends on it.
        self._tolerance = Gains().goal_tolerance
        self._long_goals = default_long_goals()
        self._hops = default_short_hops()

    def _key(self, pose: Pose, task: Task) -> tuple[int, ...]:
        """The rounded ``(pose, goal)`` key, and whether the pose is within the goal tolerance."""
        qm, qr = self.quantum_m, self.quantum_rad
        yaw = math.remainder(pose[2], 2.0 * math.pi)
        heading = math.remainder(task.final_heading, 2.0 * math.pi)
        return (
            round(pose[0] / qm),
            round(pose[1] / qm),
            round(yaw / qr),
            round(task.x / qm),
            round(task.y / qm),
            round(heading / qr),
            math.hypot(pose[0] - task.x, pose[1] - task.y) <= self._tolerance,
        )

    def warm(self) -> None:
        """Roll out the shortcuts' tables now (about 2 s of CPU), at start-up, not in a decision."""
        self._long_goals.warm()
        self._hops.warm()

    def _predict(self, pose: Pose, task: Task) -> Shortcut:
        """The memoised prediction: seconds (or the default time bound) and the rest pose."""
        key = self._key(pose, task)
        value = self._cache.get(key)
        if value is not None:
            self.hits += 1
            self._cache.move_to_end(key)
            return value
        self.misses += 1
        goal = (task.x, task.y, task.final_heading)
        value = self._hops.predict(pose, goal)
        if value is None:
            value = predict_fast(pose, goal, self._long_goals, budget_s=self.budget_s)
        if not math.isfinite(value.duration_s):
            value = Shortcut(default_timeout(pose, task), goal)
        self._cache[key] = value
        if len(self._cache) > self.maxsize:
            self._cache.popitem(last=False)
        return value

    def __call__(self, pose: Pose, task: Task) -> float:
        """Predicted seconds for a robot at rest at ``pose`` to reach ``task``'s goal.

        Args:
            pose: ``(x, y, yaw)`` in the odom frame (m, m, rad).
            task: The task (its goal ``x``, ``y``, ``final_heading``).

        Returns:
            The rollout's duration (sim seconds), or :func:`fleet.core.dispatch.default_timeout`
            when the rollout does not reach the goal.
        """
        return self._predict(pose, task).duration_s

    def rest_pose(self, pose: Pose, task: Task) -> Pose:
        """Where a robot at rest at ``pose`` comes to rest after ``task`` (same cache entry).

        The next queued task's ETA starts here, not at the goal's nominal pose: within the
        tolerances the robot stops up to 0.1 m and 0.05 rad away from it, which on short hops
        is a large part of the next hop.

        Args:
            pose: ``(x, y, yaw)`` in the odom frame (m, m, rad).
            task: The task.

        Returns:
            The rollout's rest pose, or the goal's pose when the rollout does not reach it.
        """
        return self._predict(pose, task).end_pose

    def lower_bound(
        self, distance: np.ndarray, bearing: np.ndarray, final_turn: np.ndarray
    ) -> np.ndarray:
        """What :meth:`__call__` never undercuts, from the geometry alone.

        Args:
            distance: Distances from the robot to goals (m).
            bearing: Heading errors of the robot towards the goals (rad).
            final_turn: Final headings minus the goals' bearings (rad).

        Returns:
            Seconds (:meth:`fleet.core.eta.LongGoals.lower_bound`: with the canonical approach
            and the table of final turns).
        """
        return self._long_goals.lower_bound(distance, bearing, final_turn)
