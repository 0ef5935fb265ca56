"""Rules of tasks with stops, priority, earliest start and deadline (pure functions, ROS-free).

fleet/README.md, "Tasks: stops, priority, start, deadline":

- a robot's queue is ordered by priority (higher first), then by "at risk" (a task whose predicted
  finish is later than its deadline first), then by arrival; the order is stable and never
  touches the running task (priority never preempts a running goal);
- a task is *at risk* when it has a deadline and its predicted finish (the ETA the robot choice
  uses, from its place in its robot's queue) is later than the deadline;
- a task is never sent before its earliest start: a robot takes the first queued task, in queue
  order, whose earliest start has passed, and idles while none has;
- the ETA of a task with stops is the sum of its remaining stops' ETAs, each from the previous
  stop's predicted rest pose (its goal when the ETA predicts no rest pose).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fleet.core.dispatch.events import Task

#: ``(x, y, yaw)`` in the ``odom`` frame.
Pose = tuple[float, float, float]
#: A queue order key: ``(-priority, not at risk, arrival)``; smaller runs first.
Key = tuple[int, bool, int]


def at_risk(finish: float, deadline: float) -> bool:
    """Whether a task's predicted finish misses its deadline.

    Args:
        finish: Predicted finish (ROS time, s).
        deadline: Deadline (ROS time, s), 0 for none.

    Returns:
        True when a deadline is set and the finish is later than it.
    """
    return deadline > 0.0 and finish > deadline


def order_key(priority: int, risk: bool, arrival: int) -> Key:
    """The queue order key of a task.

    Args:
        priority: Its priority (higher first).
        risk: Whether it is at risk (:func:`at_risk`).
        arrival: Its arrival number (earlier first).

    Returns:
        The key; queued tasks run in ascending key order.
    """
    return (-priority, not risk, arrival)


def finishes(start: float, legs: Sequence[tuple[float, float]]) -> list[float]:
    """Predicted finish of each task of a queue run in order.

    Args:
        start: When the robot is free for the first queued task (ROS time, s).
        legs: ``(earliest_start, predicted seconds)`` per task, in queue order.

    Returns:
        Each task's finish: it starts once the previous one finished and not before its
        earliest start.
    """
    out = []
    t = start
    for earliest, seconds in legs:
        t = max(t, earliest) + seconds
        out.append(t)
    return out


def first_startable(earliest_starts: Sequence[float], now: float) -> int | None:
    """The first queued task a robot may start now.

    Args:
        earliest_starts: Earliest start per queued task (ROS time, s; 0: none), in queue order.
        now: ROS time (s), 0 when not known yet (then only tasks without a hold may start).

    Returns:
        Its index, or None when every queued task is held.
    """
    for i, earliest in enumerate(earliest_starts):
        if earliest <= 0.0 or (now > 0.0 and now >= earliest):
            return i
    return None


def stops_eta(eta: Callable[[Pose, Task], float]) -> Callable[[Pose, Task], float]:
    """Wrap a one-goal ETA so that a task with stops costs the sum of its remaining stops.

    Args:
        eta: ``eta(pose, task) -> s`` of one goal (reads the task's current stop).

    Returns:
        ``eta(pose, task)`` summing the task's stops from its current one on, each from the
        previous stop's predicted rest pose (``eta``'s ``rest_pose``, else its goal); a one-stop
        task (or one at its last stop) costs ``eta`` itself. The wrapper keeps ``eta``'s
        ``lower_bound`` (a bound of the first leg bounds the sum) and, when ``eta`` has one, a
        ``rest_pose`` of the whole rest of the task (the rest pose after its last stop).
    """
    rest: Any = getattr(eta, "rest_pose", None)

    def leg_end(at: Pose, leg: Task) -> Pose:
        """Where the robot rests after one leg."""
        return rest(at, leg) if rest is not None else (leg.x, leg.y, leg.final_heading)

    def total(pose: Pose, task: Task) -> float:
        """Seconds for a robot at ``pose`` to drive the task's remaining stops."""
        if task.last_stop:
            return eta(pose, task)
        seconds, at = 0.0, pose
        for leg in task.remaining():
            seconds += eta(at, leg)
            at = leg_end(at, leg)
        return seconds

    def rest_total(pose: Pose, task: Task) -> Pose:
        """Where a robot at ``pose`` rests after the task's remaining stops."""
        at = pose
        for leg in task.remaining():
            at = leg_end(at, leg)
        return at

    bound: Any = getattr(eta, "lower_bound", None)
    if bound is not None:
        total.lower_bound = bound  # type: ignore[attr-defined]
    if rest is not None:
        total.rest_pose = rest_total  # type: ignore[attr-defined]
    total.wrapped = eta  # type: ignore[attr-defined]
    return total
