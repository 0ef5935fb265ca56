"""The fleet's plan (ROS-free): start delays in a priority order and the orders of sections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from devkit.testing.fleet_traffic_driver import BODY, TrafficDrive
from devkit.testing.fleet_traffic_instances import line as straight_route
from fleet.core.dispatch import DispatchConfig, SendGoal, Task
from fleet.core.traffic import body_radius
from fleet.core.traffic.coordinator import Coordinator
from fleet.core.traffic.schedule import MARGIN, Timing, least_delay, plan
from fleet.core.traffic.sections import Route, conflicts

R = body_radius()
STEP = R / 4.0
INF = math.inf


def line(x0: float, y0: float, x1: float, y1: float) -> Route:
    """The route of a straight segment, stations at most STEP apart, times at 0.5 m/s."""
    return straight_route(x0, y0, x1, y1, STEP)


@pytest.mark.parametrize(
    ("lo", "hi", "want"),
    [
        ([], [], 0.0),  # nothing to avoid
        ([0.5], [1.0], 0.0),  # a later interval: start now
        ([-1.0], [2.0], 2.0),  # now is inside: after it
        ([-1.0, 2.0], [2.0, 3.0], 2.0),  # open intervals that touch leave the point between
        ([-1.0, 1.0], [2.0, 3.0], 3.0),  # overlapping: after both
        ([-3.0], [-1.0], 0.0),  # over before now
        ([-1.0], [INF], INF),  # for good: no delay fits
    ],
)
def test_least_delay_is_the_first_free_point_from_now(lo: list, hi: list, want: float) -> None:
    """Open intervals of forbidden delays; the answer is the least delay >= 0 outside all."""
    assert least_delay(np.array(lo, dtype=float), np.array(hi, dtype=float)) == want


def _hits(routes: dict[str, Route]) -> dict[tuple[str, str], np.ndarray]:
    """Conflict matrices of every pair of routes that has one."""
    names = list(routes)
    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            hit = conflicts(routes[a], routes[b], R, STEP)
            if hit is not None:
                out[a, b] = hit
    return out


def _separated(routes: dict[str, Route], delay: dict[str, float]) -> bool:
    """No two robots at conflicting stations at overlapping times (margin kept), as planned."""
    timing = {n: Timing.of(r.t) for n, r in routes.items()}
    for (a, b), hit in _hits(routes).items():
        for i, j in zip(*np.nonzero(hit), strict=True):
            ta, tb = timing[a], timing[b]
            a_in, a_out = ta.lo[i] + delay[a], ta.hi[i] + delay[a]
            b_in, b_out = tb.lo[j] + delay[b], tb.hi[j] + delay[b]
            if a_in < b_out + MARGIN and b_in < a_out + MARGIN:
                return False
    return True


def test_plan_delays_the_second_robot_of_a_crossing_until_the_first_has_passed() -> None:
    """Both would be at the crossing together: the one after it in the order starts later."""
    routes = {"a": line(0.0, -2.0, 0.0, 2.0), "b": line(-2.0, 0.0, 2.0, 0.0)}
    p = plan(["a", "b"], {n: Timing.of(r.t) for n, r in routes.items()}, _hits(routes))
    assert p.order == ("a", "b") and p.delay["a"] == 0.0
    assert 1.0 < p.delay["b"] < 3.0  # a needs about 1.8 s past b's first conflict
    assert _separated(routes, p.delay)
    assert not _separated(routes, {"a": 0.0, "b": p.delay["b"] - 0.2})  # least: no less fits


def test_plan_moves_a_robot_that_no_delay_fits_before_the_one_it_meets() -> None:
    """Robot a parks on b's lane before b can pass: b goes first in the order, a waits for it."""
    routes = {"a": line(0.0, -1.0, 0.0, 0.0), "b": line(-3.0, 0.0, 3.0, 0.0)}
    p = plan(["a", "b"], {n: Timing.of(r.t) for n, r in routes.items()}, _hits(routes))
    assert p.order == ("b", "a") and p.delay["b"] == 0.0 and p.delay["a"] > 3.0
    assert _separated(routes, p.delay)


def test_the_longer_route_passes_first_where_the_other_has_time_to_wait() -> None:
    """Robot c would reach the section first, but a's route is the fleet's longest: a goes first.

    Without the plan the robot predicted at the section first passes first, and a, whose goal
    decides the makespan, would wait for c.
    """
    co = Coordinator({"a": (-2.0, 1.0), "c": (0.0, 3.0)}, R)
    co.plan("a", line(-2.0, 1.0, 3.0, 3.0), "ta")
    co.plan("c", line(0.0, 3.0, 0.0, 0.0), "tc")
    (sec,) = co.sections()
    assert sec.first == "c"  # the rule without a plan: c is nearer
    assert co.grant("a", now=0.0).kind == "goal"
    assert sec.first == "a" and co.grant("c", now=0.0).kind == "hold"
    assert co.conflicting_claims() == []


def test_plan_is_not_followed_while_a_route_meets_a_parked_robot() -> None:
    """A robot standing in a's way may have to step aside first: the orders stay as they were."""
    co = Coordinator({"a": (-2.0, 1.0), "c": (0.0, 3.0), "p": (2.0, 2.6)}, R)
    co.plan("a", line(-2.0, 1.0, 3.0, 3.0), "ta")  # passes through p
    co.plan("c", line(0.0, 3.0, 0.0, 0.0), "tc")
    co.grant("a", now=0.0)
    (sec,) = [s for s in co.sections() if set(s.robots) == {"a", "c"}]
    assert sec.first == "c"


def test_goals_submitted_together_are_granted_from_one_plan() -> None:
    """Robot c is gated before a but gets nothing at that moment; the plan then lets a go first.

    Granted at once, c would have taken its whole goal (a's route was not known yet) and a,
    whose route is the longest, would have waited for it.
    """
    robots = {"x": (-4.0, -4.0, 0.0), "c": (0.0, 3.0, -math.pi / 2), "a": (-2.0, 1.0, 0.38)}
    tasks = [Task(id="tx", x=-3.0, y=-4.0, robot="x"),
             Task(id="tc", x=0.0, y=0.0, final_heading=-math.pi / 2, robot="c"),
             Task(id="ta", x=3.0, y=3.0, final_heading=0.38, robot="a")]  # fmt: skip
    d = TrafficDrive(Harness(robots=robots, config=DispatchConfig(traffic="spacetime")))
    for t in tasks:
        d.submit(t)
    d.run()
    assert [g.task for g in d.h.of(SendGoal, robot="a")] == ["ta"]
    first_c = d.h.of(SendGoal, robot="c")[0]
    assert first_c.task.startswith("hold-")
    assert d.min_gap > 2 * BODY and not d.h.core.open_tasks
