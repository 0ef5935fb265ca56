"""Tasks with stops, priority, earliest start and deadline in the ROS-free dispatch core.

The rules (:mod:`fleet.core.dispatch.ordering`) as tables, scripted sequences of the core through
:class:`devkit.testing.fleet_dispatch_harness.Harness` (robot ``a`` at the origin, ``b`` at
(10, 0), ROS time 50 s at the start), and seeded property tests of the queue order and of
multi-stop sequencing with a cancel.
"""

from __future__ import annotations

import random
from typing import Any

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core.dispatch import (
    SendGoal,
    Stop,
    StopReached,
    Task,
    TaskEnded,
    travel_time,
)
from fleet.core.dispatch.ordering import at_risk, finishes, first_startable, order_key, stops_eta
from fleet.core.report import Outcome

READY = ("ready", "a", "b")
SETTLE = ("wait", 1.1)
THREE = (Stop(1.0, 0.0), Stop(2.0, 0.0), Stop(2.0, 1.0, 1.5))


# ---------------------------------------------------------------------------------- rules
@pytest.mark.parametrize(
    ("finish", "deadline", "risk"),
    [(10.0, 0.0, False), (10.0, 10.0, False), (10.0, 9.9, True), (0.0, 5.0, False)],
)
def test_at_risk(finish: float, deadline: float, risk: bool) -> None:
    """At risk: a deadline is set and the predicted finish is later than it."""
    assert at_risk(finish, deadline) is risk


def test_order_key_sorts_priority_then_risk_then_arrival() -> None:
    """Higher priority first; within a priority at-risk first; then arrival."""
    tasks = [("p0", 0, False, 1), ("p0risk", 0, True, 2), ("p5", 5, False, 3), ("p0b", 0, False, 0)]
    got = [t for t, *_ in sorted(tasks, key=lambda t: order_key(t[1], t[2], t[3]))]
    assert got == ["p5", "p0risk", "p0b", "p0"]


@pytest.mark.parametrize(
    ("start", "legs", "want"),
    [
        (0.0, [], []),
        (10.0, [(0.0, 5.0), (0.0, 2.0)], [15.0, 17.0]),
        (10.0, [(30.0, 5.0), (0.0, 2.0)], [35.0, 37.0]),  # held until 30
        (10.0, [(12.0, 5.0), (11.0, 2.0)], [17.0, 19.0]),  # a past hold does not wait
    ],
)
def test_finishes(start: float, legs: list, want: list) -> None:
    """Each finish follows the previous one and not before its earliest start."""
    assert finishes(start, legs) == want


@pytest.mark.parametrize(
    ("starts", "now", "want"),
    [([0.0, 5.0], 1.0, 0), ([5.0, 0.0], 1.0, 1), ([5.0, 6.0], 1.0, None), ([5.0], 5.0, 0),
     ([5.0], 0.0, None), ([], 3.0, None)],  # fmt: skip
)
def test_first_startable(starts: list, now: float, want: int | None) -> None:
    """The first task whose earliest start passed; ROS time unknown (0) holds every hold."""
    assert first_startable(starts, now) == want


def test_stops_eta_sums_the_remaining_stops() -> None:
    """Legs chain from each stop's goal; at the last stop the one-goal ETA itself."""
    eta = stops_eta(travel_time)
    task = Task(id="t", stops=THREE)
    pose = (0.0, 0.0, 0.0)
    legs = travel_time(pose, task) + travel_time((1.0, 0.0, 0.0), task.at_stop(1))
    legs += travel_time((2.0, 0.0, 0.0), task.at_stop(2))
    assert eta(pose, task) == pytest.approx(legs)
    assert eta(pose, task.at_stop(2)) == travel_time(pose, task.at_stop(2))
    assert eta(pose, Task(id="u", x=3.0, y=0.0)) == travel_time(pose, Task(id="u", x=3.0, y=0.0))


def test_task_rejects_a_stop_index_out_of_range() -> None:
    """A task at a stop it does not have, or with a negative start: an error naming the field."""
    with pytest.raises(ValueError, match="stop must be in 0..2"):
        Task(id="t", stops=THREE, stop=3)
    with pytest.raises(ValueError, match="earliest_start"):
        Task(id="t", x=1.0, y=0.0, earliest_start=-1.0)


# ---------------------------------------------------------------------------------- core
def sends(h: Harness, task: str | None = None) -> list[tuple[str, str, float, float]]:
    """``(robot, task, x, y)`` of every goal sent (of one task)."""
    return [(a.robot, a.task, a.x, a.y) for a in h.of(SendGoal) if task in (None, a.task)]


def test_stops_run_in_order_on_one_robot() -> None:
    """Each stop is one goal on the same robot; the end lists every stop's result."""
    h = Harness().run([("submit", "t", {"stops": THREE}), READY, SETTLE])
    for _ in THREE:
        h.run([("run", "a"), ("wait", 0.2)])
    assert sends(h) == [("a", "t", 1.0, 0.0), ("a", "t", 2.0, 0.0), ("a", "t", 2.0, 1.0)]
    assert [a.stop for a in h.of(StopReached)] == [0, 1]
    end = h.ended["t"]
    assert end.outcome == Outcome.SUCCEEDED and end.stop == 2
    assert end.stop_distance == (1.0, 1.0, 1.0) and end.stop_elapsed == (2.0, 2.0, 2.0)
    assert end.total_distance == 3.0 and end.elapsed_time == 6.0


def test_cancel_in_the_middle_ends_the_running_stop_and_drops_the_rest() -> None:
    """A cancel during stop 1: the goal is canceled, stop 2 is never sent, stop 0 is listed."""
    h = Harness().run([("submit", "t", {"stops": THREE}), READY, SETTLE, ("run", "a"),
                       ("wait", 0.2), ("accept", "a"), ("cancel_task", "t")])  # fmt: skip
    assert h.last(SendGoal).x == 2.0 and h.last(SendGoal).y == 0.0
    h.run([("result", "a", 5, False), ("wait", 2.0)])  # 5: CANCELED
    end = h.ended["t"]
    assert end.outcome == Outcome.OPERATOR_CANCELED and end.stop == 1
    assert end.stop_distance == (1.0,) and len(sends(h)) == 2
    assert h.core.open_tasks == ()


def test_a_failed_stop_ends_the_task_and_a_reassign_keeps_it_on_its_robot() -> None:
    """Policy reassign after a stop was reached: the task ends (its stops run on one robot)."""
    h = Harness().run([("submit", "t", {"stops": THREE, "on_failure": "reassign"}), READY,
                       SETTLE, ("run", "a"), ("wait", 0.2), ("reject", "a"),
                       ("wait", 2.0)])  # fmt: skip
    assert h.ended["t"].outcome == Outcome.REJECTED
    assert "stops run on one robot" in h.ended["t"].message
    assert {a.robot for a in h.of(SendGoal)} == {"a"}


def test_priority_overtakes_the_queue_not_the_running_goal() -> None:
    """A later high-priority task runs right after the running one, before earlier queued ones."""
    h = Harness().run([("submit", "t1", {"robot": "a"}), ("submit", "t2", {"robot": "a"}),
                       ("submit", "t3", {"robot": "a"}), READY, SETTLE, ("accept", "a"),
                       ("submit", "hi", {"robot": "a", "priority": 5})])  # fmt: skip
    assert [s.queue for s in h.core.status()][0] == ("hi", "t2", "t3")
    for _ in range(4):
        h.run([("wait", 0.2), ("succeed", "a"), ("wait", 1.2), ("accept", "a")])
    assert [t for _, t, *_ in sends(h)] == ["t1", "hi", "t2", "t3"]


def test_a_task_at_risk_goes_first_within_its_priority() -> None:
    """A deadline the queue would miss puts the task ahead of earlier tasks of its priority."""
    h = Harness().run([("submit", "t1", {"robot": "a"}), ("submit", "t2", {"robot": "a",
                       "x": 5.0}), READY, SETTLE, ("accept", "a")])  # fmt: skip
    # 50 s ROS now; behind t2 (about 10 s to drive), a deadline 8 s from now is missed.
    h.run([("submit", "late", {"robot": "a", "deadline": h.ros + 8.0}),
           ("submit", "easy", {"robot": "a", "deadline": h.ros + 500.0})])  # fmt: skip
    assert h.core.status()[0].queue == ("late", "t2", "easy")
    finish, risk = h.core.forecast("easy")
    assert finish > h.ros and not risk
    assert h.core.forecast("late")[1] is False  # ahead of t2 it makes it


def test_forecast_reports_a_running_task_at_risk() -> None:
    """A deadline earlier than the running goal's predicted finish: at risk."""
    h = Harness().run([("submit", "t", {"robot": "a", "x": 5.0, "deadline": 52.0}), READY,
                       SETTLE, ("accept", "a")])  # fmt: skip
    finish, risk = h.core.forecast("t")
    assert risk and finish > 52.0
    h.run([("succeed", "a")])
    assert h.core.forecast("t") is None


def test_earliest_start_holds_a_task_and_the_robot_takes_another() -> None:
    """Never sent before its earliest start; meanwhile the robot runs the next queued task."""
    h = Harness().run([("submit", "held", {"robot": "a", "earliest_start": 60.0}),
                       ("submit", "now", {"robot": "a", "x": 2.0}), READY, SETTLE])  # fmt: skip
    assert [t for _, t, *_ in sends(h)] == ["now"]
    h.run([("run", "a"), ("wait", 1.0)])
    assert [t for _, t, *_ in sends(h)] == ["now"] and h.ros < 60.0
    h.run([("wait", 60.0 - h.ros + 0.3)])
    assert [t for _, t, *_ in sends(h)] == ["now", "held"]
    assert h.core.status()[0].current == "held"


# ---------------------------------------------------------------------------------- properties
@pytest.mark.parametrize("seed", range(25))
def test_queue_order_property(seed: int) -> None:
    """Random priorities and deadlines: the queue is ordered, the running task never changes."""
    rng = random.Random(seed)
    h = Harness().run([("submit", "run", {"robot": "a", "x": 3.0}), READY, SETTLE,
                       ("accept", "a")])  # fmt: skip
    arrival = {}
    for k in range(rng.randint(1, 12)):
        kw: dict[str, Any] = {"robot": "a", "x": rng.uniform(-3, 3), "y": rng.uniform(-3, 3),
                              "priority": rng.choice([0, 0, 1, 5, -2])}  # fmt: skip
        if rng.random() < 0.4:
            kw["deadline"] = h.ros + rng.uniform(1.0, 60.0)
        h.run([("submit", f"q{k}", kw)])
        arrival[f"q{k}"] = k
        status = h.core.status()[0]
        assert status.current == "run"
        queue = status.queue
        prio = [h.core._tasks[t].spec.priority for t in queue]
        assert prio == sorted(prio, reverse=True), (seed, queue)
        for p in set(prio):
            group = [t for t in queue if h.core._tasks[t].spec.priority == p]
            # within a priority only a task with a deadline (at risk) overtakes an earlier one
            for i, t in enumerate(group):
                for later in group[:i]:
                    if arrival[later] > arrival[t]:
                        assert h.core._tasks[later].spec.deadline > 0.0, (seed, group)
    assert [a.task for a in h.of(SendGoal)] == ["run"]


@pytest.mark.parametrize("seed", range(25))
def test_at_risk_forecast_property(seed: int) -> None:
    """Forecasts: monotone, after each hold, ending at the robot's predicted finish.

    At risk is exactly "finish later than a deadline that is set".
    """
    rng = random.Random(seed)
    legs = [(rng.choice([0.0, rng.uniform(0, 100)]), rng.uniform(0, 20)) for _ in range(8)]
    start = rng.uniform(0, 50)
    ends = finishes(start, legs)
    assert all(b >= a for a, b in zip([start, *ends], ends, strict=False))
    assert all(f >= e + s - 1e-9 for f, (e, s) in zip(ends, legs, strict=True))
    h = Harness().run([("submit", "run", {"robot": "a", "x": 2.0}), READY, SETTLE, ("accept", "a")])
    for k in range(rng.randint(1, 6)):
        deadline = rng.choice([0.0, h.ros + rng.uniform(1.0, 40.0)])
        h.run([("submit", f"q{k}", {"robot": "a", "x": rng.uniform(-3, 3), "y": rng.uniform(-3, 3),
                                    "deadline": deadline})])  # fmt: skip
    got = h.core.forecasts("a")
    assert [t for t, *_ in got] == ["run", *h.core.status()[0].queue]
    assert got[-1][1] == pytest.approx(h.ros + h.core.status()[0].predicted_finish)
    for task, finish, risk in got:
        deadline = h.core._tasks[task].spec.deadline
        assert risk == (deadline > 0.0 and finish > deadline)
        assert h.core.forecast(task) == (finish, risk)


@pytest.mark.parametrize("seed", range(25))
def test_multi_stop_cancel_property(seed: int) -> None:
    """Random stops and cancel point: goals go in stop order, the end lists the reached stops."""
    rng = random.Random(seed)
    n = rng.randint(1, 6)
    stops = tuple(
        Stop(rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-3, 3)) for _ in range(n)
    )
    cut = rng.randint(0, n)  # stops reached before the cancel (n: no cancel)
    h = Harness().run([("submit", "t", {"stops": stops, "robot": rng.choice([None, "a"])}),
                       READY, SETTLE])  # fmt: skip
    robot = h.core.task_robot("t")
    for _ in range(cut):
        h.run([("run", robot), ("wait", 1.2)])
    if cut < n:
        h.run([("accept", robot), ("cancel_task", "t"), ("result", robot, 5, False)])
    end: TaskEnded = h.ended["t"]
    sent = [(a.x, a.y, a.final_heading) for a in h.of(SendGoal)]
    assert sent == [(s.x, s.y, s.final_heading) for s in stops[: min(cut + 1, n)]]
    assert {a.robot for a in h.of(SendGoal)} == {robot}
    assert len(end.stop_distance) == cut
    assert end.outcome == (Outcome.SUCCEEDED if cut == n else Outcome.OPERATOR_CANCELED)


@pytest.mark.parametrize("traffic", ["zones", "spacetime"])
def test_stops_through_the_traffic_gate_with_a_side_step(traffic: str) -> None:
    """A head-on swap of two two-stop tasks: the gate holds or side-steps, stops stay in order."""
    import math

    from devkit.testing.fleet_traffic_driver import BODY, TrafficDrive
    from fleet.core.dispatch import DispatchConfig

    d = TrafficDrive(Harness(robots={"a": (0.0, 0.0, 0.0), "b": (4.0, 0.0, math.pi)},
                             config=DispatchConfig(traffic=traffic)))  # fmt: skip
    d.submit(Task(id="ta", robot="a", stops=(Stop(4.0, 0.0), Stop(4.0, 1.5, 1.5))))
    d.submit(Task(id="tb", robot="b", stops=(Stop(0.0, 0.0, math.pi), Stop(0.0, -1.5, -1.5))))
    d.run()
    assert d.overlaps == [] and d.min_gap > 2 * BODY and not d.h.core.open_tasks
    for task, robot in (("ta", "a"), ("tb", "b")):
        end = d.h.ended[task]
        assert end.outcome == Outcome.SUCCEEDED and end.stop == 1 and len(end.stop_distance) == 2
        own = [(s.x, s.y) for s in d.h.of(SendGoal, robot=robot) if s.task == task]
        stops = [(s.x, s.y) for s in d.h.core._tasks[task].spec.all_stops]
        assert own == stops, (traffic, own)
    assert [e for e in d.h.ended.values() if e.inserted], "no hold or side-step was needed"
