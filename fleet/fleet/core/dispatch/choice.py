"""The "any robot" choice of the dispatch core: earliest predicted completion, over a cache.

A task for any robot goes to the robot with the earliest predicted completion: its queue's ETA plus
the predicted travel from the end of its queue to the task (``eta(pose, task)``); ties go to the
robot with fewer tasks, then to the earlier robot. :class:`RobotChoice` keeps, per robot, its
queue ETA, queue-end pose and eligibility in arrays, refreshed only for the robots whose fields
changed (a :class:`~fleet.core.dispatch.model.RobotRecord` marks itself in
:attr:`RobotChoice.changed` when a field of :data:`~fleet.core.dispatch.model.CHOICE_FIELDS`
is set).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from fleet.core.dispatch.model import Eta, Pose, RobotRecord, TaskRecord

#: A lower bound of ``eta`` from the geometry alone, vectorised over robots:
#: ``bound(distance, bearing, final_turn) -> seconds`` with the distance to the goal (m), the
#: heading error of the robot's pose towards the goal (rad) and the final heading minus the
#: goal's bearing (rad); e.g. :func:`fleet.core.eta.lower_bound`.
Bound = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class RobotChoice:
    """The robot choice and its cache, over the dispatcher's robots and tasks (shared, not copied).

    Attributes:
        changed: Indices of the robots whose cache entry is stale (every robot's ``changed``).
    """

    def __init__(
        self,
        robots: Sequence[RobotRecord],
        tasks: Mapping[str, TaskRecord],
        eta: Eta,
        bound: Bound | None,
        clock: Callable[[], float] = lambda: 0.0,
        max_evaluations: int | None = None,
    ) -> None:
        """Start with every entry stale; make every robot mark its own entry on a change.

        Args:
            robots: The robots in the fleet's order (``index`` = position).
            tasks: The dispatcher's tasks by id (read for the queues' goals).
            eta: Predicted seconds for a robot at a pose to complete a task.
            bound: A lower bound of ``eta`` from the distance (see
                :class:`~fleet.core.dispatch.Dispatcher`), None to evaluate ``eta`` for every
                eligible robot.
            clock: The ROS time of the event being handled (the running tasks' countdown).
            max_evaluations: With a ``bound``: evaluate ``eta`` for at most this many robots
                per choice, the lowest bounds first (None: as many as the bound cannot rule
                out, the exact choice). A cap makes each decision's cost bounded whatever the
                fleet; it can only miss a robot whose bound was within the gap of the best
                cost found, so the choice is at most that gap later than the best.
        """
        self._by_index = list(robots)
        self._index = {r.name: r.index for r in self._by_index}
        self._tasks = tasks
        self._eta = eta
        self._bound = bound
        self._clock = clock
        self._max_evaluations = max_evaluations
        #: ``eta`` evaluations by :meth:`choose` (the rollouts the bound did not save).
        self.evaluations = 0
        n = len(self._by_index)
        self.changed: set[int] = set(range(n))
        self._c_eta = np.zeros(n)
        self._c_x = np.zeros(n)
        self._c_y = np.zeros(n)
        self._c_yaw = np.zeros(n)
        self._c_end: list[Pose] = [r.pose for r in self._by_index]
        self._c_service = np.zeros(n, dtype=bool)
        self._c_lost = np.zeros(n, dtype=bool)
        for r in self._by_index:
            r.changed = self.changed

    def queue_eta(self, r: RobotRecord) -> float:
        """Predicted seconds until robot ``r`` has done its current and queued tasks.

        Args:
            r: The robot.

        Returns:
            The current task's ETA plus the queue's predictions. A task sent in this session
            counts down from its prediction at the send (ROS time): updated without a rollout
            per feedback. Once past its prediction, or without one, ``eta`` from the robot's
            pose.
        """
        if r.current is None:
            return r.queued_eta
        ts = self._tasks[r.current]
        now = self._clock()
        if ts.sent is None or now <= 0.0:
            return self._eta(r.pose, ts.spec) + r.queued_eta
        sent_ros, predicted = ts.sent
        left = predicted - (now - sent_ros)
        if left <= 0.0:  # running late: predict again from where the robot is
            left = self._eta(r.pose, ts.spec)
        return left + r.queued_eta

    def end_pose(self, r: RobotRecord) -> Pose:
        """The pose robot ``r`` is predicted to be in once its queue is done.

        Args:
            r: The robot.

        Returns:
            The last queued (else the current) task's predicted rest pose (its goal pose when
            it has none), else the robot's pose.
        """
        last = r.queue[-1][0] if r.queue else r.current
        if last is None:
            return r.pose
        return self._tasks[last].end

    def _load(self, i: int) -> tuple[int, int]:
        """Tie-break key of robot ``i``: its tasks (queued and current), then its index."""
        r = self._by_index[i]
        return (len(r.queue) + (r.current is not None), i)

    def _refresh(self) -> None:
        """Recompute the cache entries of the robots whose fields changed."""
        for i in self.changed:
            r = self._by_index[i]
            end = self.end_pose(r)
            self._c_eta[i] = self.queue_eta(r)
            self._c_end[i] = end
            self._c_x[i], self._c_y[i], self._c_yaw[i] = end
            self._c_service[i], self._c_lost[i] = r.in_service, r.lost
        self.changed.clear()

    def choose(self, ts: TaskRecord, exclude: set[str], healthy_only: bool) -> RobotRecord | None:
        """The robot with the earliest predicted completion of ``ts``.

        The cost of robot ``r`` is its queue ETA plus ``eta(end of its queue, task)``; ties go to
        the robot with fewer tasks (queued and current), then to the earlier robot. With a
        ``bound`` the robots are visited in the order of a
        lower bound of that cost (queue ETA plus the bound of the distance, vectorised) and the
        visit stops at the first bound above the best cost: the same robot as a full scan, with
        ``eta`` evaluated only for the robots that could have won.

        Args:
            ts: The task.
            exclude: Robots not to consider.
            healthy_only: Never a lost robot (else lost robots only when no healthy one exists).

        Returns:
            The robot, or None when no robot in service is left.
        """
        self._refresh()
        eligible = self._c_service.copy()
        for name in exclude:
            eligible[self._index[name]] = False
        healthy = eligible & ~self._c_lost
        if healthy.any() or healthy_only:
            eligible = healthy
        if not eligible.any():
            return None
        spec = ts.spec
        candidates = np.flatnonzero(eligible)
        bounds = None
        if self._bound is not None:
            dx, dy = spec.x - self._c_x[candidates], spec.y - self._c_y[candidates]
            bearing = np.arctan2(dy, dx)
            bound = self._c_eta[candidates] + self._bound(
                np.hypot(dx, dy), bearing - self._c_yaw[candidates], spec.final_heading - bearing
            )
            bound -= 1e-9 * (1.0 + np.abs(bound))  # so that float rounding cannot prune the winner
            order = np.argsort(bound, kind="stable")
            candidates, bounds = candidates[order], bound[order].tolist()
        best_cost, best = math.inf, -1
        for k, i in enumerate(candidates.tolist()):
            if bounds is not None and (bounds[k] > best_cost or k == self._max_evaluations):
                break
            self.evaluations += 1
            cost = self._c_eta[i] + self._eta(self._c_end[i], spec)
            if cost < best_cost or (cost == best_cost and self._load(i) < self._load(best)):
                best_cost, best = cost, i
        if best < 0:  # every cost is NaN or inf: the earliest robot, as min() would
            best = int(candidates.min())
        return self._by_index[best]
