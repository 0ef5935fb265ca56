"""Re-planning of queued "any robot" tasks (``fleet.core.dispatch.replan``), as tables (no ROS).

A robot back in service or whose goal ended takes queued tasks from the robots that finish
latest; an overrunning robot gives its queued tasks to the robots that finish earliest; ties of
the choice go to the least-loaded robot; tasks pinned to a robot never move.
"""

from __future__ import annotations

import random

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core.dispatch import OperatorCancel, RobotInService, TaskAssigned
from fleet.core.dispatch.replan import MAX_MOVES
from fleet.core.report import Outcome

#: Goals near the origin (m), where robot ``a`` stands.
NEAR = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 1.0), (-1.0, -1.0)]


def _submit_near(h: Harness, n: int, prefix: str = "t", **fields: object) -> list[str]:
    """Submit ``n`` any-robot tasks near the origin; return their ids."""
    ids = []
    for k in range(n):
        x, y = NEAR[k % len(NEAR)]
        h.step(("submit", f"{prefix}{k}", {"x": x, "y": y, **fields}))
        ids.append(f"{prefix}{k}")
    return ids


def _holder(h: Harness) -> dict[str, str]:
    """Task id -> the robot whose queue (or current slot) holds it now."""
    out = {}
    for s in h.core.status():
        for t in (s.current, *s.queue):
            if t is not None:
                out[t] = s.name
    return out


def _finishes(h: Harness) -> dict[str, float]:
    """Each robot's predicted finish of its whole queue (s from now)."""
    return {s.name: s.predicted_finish for s in h.core.status()}


def test_robot_back_in_service_takes_queued_tasks_that_finish_sooner_there() -> None:
    """Out of service while six tasks arrive (all to ``a``); back: ``b`` takes from ``a``'s tail."""
    h = Harness(robots={"a": (0.0, 0.0, 0.0), "b": (0.5, 0.0, 0.0)})
    h.run([("ready", "a", "b"), ("wait", 1.2)])
    h.ev(OperatorCancel, robot="b", outcome=Outcome.OPERATOR_CANCELED, reason="maintenance")
    ids = _submit_near(h, 6)
    h.step(("submit", "pinned", {"x": 2.0, "y": 0.0, "robot": "a"}))
    assert set(_holder(h).values()) == {"a"}
    before, finish = len(h.actions), _finishes(h)
    h.ev(RobotInService, robot="b")
    moves = [a for _, a in h.actions[before:] if isinstance(a, TaskAssigned)]
    assert len(moves) >= 2 and all(m.robot == "b" and m.previous == "a" for m in moves)
    assert all("back in service" in m.reason and "predicted finish" in m.reason for m in moves)
    assert _finishes(h)["a"] < finish["a"] - 2.0  # the fleet finishes sooner
    assert len(moves) <= MAX_MOVES
    holder = _holder(h)
    assert holder["pinned"] == "a"  # pinned tasks never move
    assert holder[ids[0]] == "a"  # the running one stays


def test_robot_whose_goal_ended_takes_over_from_the_most_loaded() -> None:
    """``b`` on its way back from afar while tasks arrive; once there it shares ``a``'s queue."""
    h = Harness(robots={"a": (0.0, 0.0, 0.0), "b": (20.0, 0.0, 0.0)})
    h.run([("ready", "a", "b"), ("wait", 1.2)])
    h.step(("submit", "far", {"x": 1.5, "y": 1.5, "robot": "b"}))
    h.run([("wait", 0.2), ("accept", "b")])
    _submit_near(h, 6)
    assert {t for t, r in _holder(h).items() if r == "b"} == {"far"}
    before = len(h.actions)
    h.step(("succeed", "b"))
    moves = [a for _, a in h.actions[before:] if isinstance(a, TaskAssigned)]
    assert moves and all(m.robot == "b" and m.previous == "a" for m in moves)
    assert "the goal on b ended" in moves[0].reason


def test_overrunning_robot_gives_its_queue_to_a_robot_that_finishes_sooner() -> None:
    """``a``'s first goal takes far longer than predicted: its queue goes to idle ``c``."""
    h = Harness(robots={"a": (0.0, 0.0, 0.0), "c": (8.0, 0.0, 0.0)})
    h.run([("ready", "a", "c"), ("wait", 1.2)])
    ids = _submit_near(h, 4)
    assert set(_holder(h).values()) == {"a"}
    h.run([("wait", 0.2), ("accept", "a")])
    before = len(h.actions)
    h.wait(2.0)  # not yet 20 % over the first goal's prediction: nothing moves
    assert not [a for _, a in h.actions[before:] if isinstance(a, TaskAssigned)]
    h.wait(30.0)
    moves = [a for _, a in h.actions[before:] if isinstance(a, TaskAssigned)]
    assert moves and all(m.robot == "c" and m.previous == "a" for m in moves)
    assert "overran its prediction" in moves[0].reason
    assert _holder(h)[ids[0]] == "a"  # the running goal itself never moves


def test_choice_ties_go_to_the_least_loaded_robot() -> None:
    """Two robots on one spot, two tasks to one goal: the second goes to the idle robot."""
    h = Harness(robots={"a": (0.0, 0.0, 0.0), "b": (0.0, 0.0, 0.0)})
    h.run([("ready", "a", "b"), ("wait", 1.2)])
    h.step(("submit", "t1", {"x": 1.0, "y": 0.0}))
    h.step(("submit", "t2", {"x": 1.0, "y": 0.0}))
    assert _holder(h) == {"t1": "a", "t2": "b"}


@pytest.mark.parametrize("seed", range(5))
def test_replanning_never_loses_or_duplicates_a_task(seed: int) -> None:
    """Random arrivals, ends, stops and returns: every task ends once; none is held twice."""
    rng = random.Random(seed)
    names = ["a", "b", "c"]
    h = Harness(robots={n: (rng.uniform(-3, 3), rng.uniform(-3, 3), 0.0) for n in names})
    h.run([("ready", *names), ("wait", 1.2)])
    submitted = []
    for k in range(30):
        x, y = rng.uniform(-4, 4), rng.uniform(-4, 4)
        h.step(("submit", f"t{k}", {"x": x, "y": y}))
        submitted.append(f"t{k}")
        robot = rng.choice(names)
        action = rng.random()
        state = {s.name: s for s in h.core.status()}[robot]
        if action < 0.4 and state.state == "sending":
            h.step(("accept", robot))
        elif action < 0.7 and state.state == "active":
            h.step(("succeed", robot))
        elif action < 0.75:
            h.ev(OperatorCancel, robot=robot, outcome=Outcome.OPERATOR_CANCELED, reason="x")
        elif action < 0.85:
            h.ev(RobotInService, robot=robot)
        h.wait(rng.choice([0.1, 1.0, 5.0]))
        held = [t for s in h.core.status() for t in (s.current, *s.queue) if t is not None]
        assert len(held) == len(set(held))
        assert not set(held) & set(h.ended)
    for _ in range(200):  # drain: every server answers until nothing is open
        for s in h.core.status():
            if s.state == "sending":
                h.step(("accept", s.name))
            elif s.state == "active":
                h.step(("succeed", s.name))
            elif s.stopped:
                h.ev(RobotInService, robot=s.name)
        h.wait(0.2)
        if not h.core.open_tasks:
            break
    assert set(h.ended) == set(submitted)
