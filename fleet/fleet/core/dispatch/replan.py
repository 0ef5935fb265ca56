"""Re-planning of queued "any robot" tasks: they move where they finish sooner (issue 22).

The robot choice (:mod:`fleet.core.dispatch.choice`) places a task once, on the predictions of the
moment. Predictions go stale: a goal ends earlier or later than predicted, a robot comes back into
service, a task overruns. So at each of those moments the dispatcher reconsiders: a robot that
could finish a queued "any robot" task sooner than the robot holding it takes it over.

Rules (each one bounded per event, so no event costs more than a few predictions):

- **Who gives.** Only not-started tasks for any robot (``robot`` empty in the request), the last
  of them in a queue: it finishes latest there, and taking it changes one other prediction of
  that queue (the task after it starts elsewhere). A task never moves to a robot it already
  failed on.
- **When.** A robot whose goal ended (any outcome) or that comes back into service takes from the
  robots whose queues finish latest (:data:`DONORS` of them, latest first). A running task that
  overruns its prediction by more than :data:`OVERRUN` makes its robot give to the robots that
  finish earliest; its own predictions then count as many times longer as it has run so far
  against its prediction (a slow robot stays slow).
- **Gain.** A move happens only when the task's predicted finish improves by more than
  :data:`MIN_GAIN_S`: ping-pong between robots with equal finishes cannot arise, and ties stay
  where they are (the choice itself gives ties to the least-loaded robot).
- At most :data:`MAX_MOVES` moves per event; lost, stopped and out-of-service robots are handled
  by the dispatcher (they give every queued "any robot" task at once).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

from fleet.core.dispatch.choice import RobotChoice
from fleet.core.dispatch.model import Eta, RobotRecord, TaskRecord

#: A running task counts as overrunning once its elapsed ROS time exceeds its prediction by this
#: fraction (the issue's 20 %).
OVERRUN = 0.2
#: Least improvement (s) of a task's predicted finish that moves it.
MIN_GAIN_S = 1.0
#: Robots a re-planning robot looks at per move (latest / earliest finishing first).
DONORS = 3
#: Most moves per event.
MAX_MOVES = 5


class Replanner:
    """Mixin of :class:`~fleet.core.dispatch.Dispatcher`: queued tasks move to finish sooner.

    The attributes below are the dispatcher's.
    """

    _tasks: dict[str, TaskRecord]
    _robots: dict[str, RobotRecord]
    _choice: RobotChoice
    _eta: Eta
    _ros: float
    _aborted: str
    _stopping_all: bool
    _assign: Callable[[RobotRecord, TaskRecord, str | None, str], None]
    _take: Callable[[RobotRecord, str], None]

    def _movable_last(
        self, donor: RobotRecord, taker: RobotRecord
    ) -> tuple[TaskRecord | None, float]:
        """The last queued "any robot" task of ``donor`` that may move to ``taker``.

        Args:
            donor: The robot holding the queue.
            taker: The robot that may take a task.

        Returns:
            The task and ``donor``'s predicted finish of it (s from now), or ``(None, inf)``.
        """
        finish = self._choice.queue_eta(donor)
        for task_id, cost in reversed(donor.queue):
            ts = self._tasks[task_id]
            if ts.movable and taker.name not in {t.robot for t in ts.tries}:
                return ts, finish
            finish -= cost
        return None, math.inf

    def _can_take(self, r: RobotRecord) -> bool:
        """Whether robot ``r`` may be given tasks by a re-plan."""
        return r.in_service and not r.lost and not self._aborted and not self._stopping_all

    def _slowdown(self, r: RobotRecord) -> float:
        """How much slower than predicted robot ``r`` runs: elapsed over predicted, once overrun."""
        ts = self._tasks[r.current] if r.current is not None else None
        if ts is None or not ts.overran or ts.sent is None or ts.sent[1] <= 0.0:
            return 1.0
        return max(1.0, (self._ros - ts.sent[0]) / ts.sent[1])

    def _move_if_sooner(self, donor: RobotRecord, taker: RobotRecord, why: str) -> bool:
        """Move ``donor``'s last queued task to ``taker`` when it finishes there sooner.

        An overrunning donor's predictions count :meth:`_slowdown` times longer: a robot that
        took three times its prediction so far is expected to go on at that pace.

        Args:
            donor: The robot holding the task.
            taker: The robot that may take it.
            why: Reason recorded with the move.

        Returns:
            Whether the task moved.
        """
        ts, there = self._movable_last(donor, taker)
        if ts is None:
            return False
        there *= self._slowdown(donor)
        here = self._choice.queue_eta(taker)
        if here + MIN_GAIN_S >= there:  # even an instant goal would not gain enough
            return False
        here += self._eta(self._choice.end_pose(taker), ts.spec)
        if here + MIN_GAIN_S >= there:
            return False
        self._take(donor, ts.spec.id)
        self._assign(taker, ts, donor.name, f"{why} (predicted finish {there:.1f} -> {here:.1f} s)")
        return True

    def _take_over(self, taker: RobotRecord, why: str) -> None:
        """Robot ``taker`` takes queued tasks of the robots that finish latest, while it gains.

        Args:
            taker: The robot whose goal ended or that came back into service.
            why: Reason recorded with each move.
        """
        if not self._can_take(taker):
            return
        for _ in range(MAX_MOVES):
            donors = heapq.nlargest(
                DONORS,
                (r for r in self._robots.values() if r is not taker and r.queue),
                key=self._choice.queue_eta,
            )
            if not any(self._move_if_sooner(d, taker, why) for d in donors):
                return

    def _give_away(self, donor: RobotRecord, why: str) -> None:
        """Robot ``donor`` (overrunning) gives queued tasks to the robots that finish earliest.

        Args:
            donor: The robot whose running task overran its prediction.
            why: Reason recorded with each move.
        """
        if self._aborted or self._stopping_all:
            return
        for _ in range(MAX_MOVES):
            takers = heapq.nsmallest(
                DONORS,
                (r for r in self._robots.values() if r is not donor and self._can_take(r)),
                key=self._choice.queue_eta,
            )
            if not any(self._move_if_sooner(donor, t, why) for t in takers):
                return

    def _check_overrun(self, r: RobotRecord) -> None:
        """Once per running task: give queued tasks away when it overruns its prediction."""
        if r.current is None or not r.queue:
            return
        ts = self._tasks[r.current]
        if ts.sent is None or ts.overran:
            return
        sent_ros, predicted = ts.sent
        if self._ros - sent_ros > (1.0 + OVERRUN) * predicted:
            ts.overran = True
            self._give_away(r, f"re-planned: task {ts.spec.id} on {r.name} overran its prediction")
