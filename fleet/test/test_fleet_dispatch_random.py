"""Property test of the dispatch core: random event orders (seeded, bounded) keep its promises.

For every seed a random fleet gets a random mix of submissions, server answers (current, stale
and unknown ids), server losses, clock pauses and operator cancels, then a drain in which no
server answers any more. Promises checked:

- no robot ever has two goals in flight (checked by the harness on every request);
- every open task is held by exactly one robot, once, at every step;
- every task ends exactly once, and once the servers fall silent everything ends in bounded
  time with every robot idle or out of service;
- with traffic management on (feedback poses along the robots' reserved paths, no adopted
  goals): no two robots ever hold overlapping space, and every inserted side-step ends once too.
"""

from __future__ import annotations

import math
import random

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core.dispatch import (
    CancelGoal,
    DispatchConfig,
    Feedback,
    GoalAccepted,
    GoalStatus,
    Policy,
    Result,
    RobotState,
    SendGoal,
    SetTolerances,
    Task,
    TaskAssigned,
    TaskSubmitted,
)
from fleet.core.traffic import body_radius

SEEDS = range(150)
#: Steady seconds the drain may take at most (a task needs at most about a minute per robot).
DRAIN_BOUND = 20_000.0


def _held(h: Harness) -> None:
    """Every open task is held by exactly one robot, once; no ended task is held."""
    held = []
    for s in h.core.status():
        held += ([s.current] if s.current else []) + list(s.queue)
    assert len(held) == len(set(held)), held
    assert sorted(held) == sorted(h.core.open_tasks)


def _random_task(rng: random.Random, h: Harness, n: int) -> Task:
    """A random task; some pinned, some with resume fields or tolerances."""
    robot = rng.choice([None, None, *h.robots])
    kwargs: dict = {}
    # An adopted goal already drives: its path is held whatever it overlaps (not with traffic).
    if robot is not None and rng.random() < 0.1 and h.core.traffic_mode == "off":
        kwargs = {"goal_id": f"{rng.getrandbits(128):032x}", "attempts": 1}
    elif rng.random() < 0.1:
        kwargs = {"resumed": True, "attempts": 1}
    if rng.random() < 0.3:
        kwargs["goal_tolerance"] = rng.choice([0.05, 0.1])
    if rng.random() < 0.5:
        kwargs["timeout"] = rng.uniform(2.0, 40.0)
    return Task(
        id=f"t{n}",
        x=rng.uniform(-10, 10),
        y=rng.uniform(-10, 10),
        final_heading=rng.uniform(-3, 3),
        robot=robot,
        on_failure=rng.choices(list(Policy), weights=[4, 1, 0.3, 4])[0],
        **kwargs,
    )


#: Weights of the random steps.
STEPS = {
    "submit": 12, "server": 6, "wait": 18, "clock": 3, "answer": 22, "result": 12,
    "feedback": 4, "stale": 4, "tolerances": 8, "cancel_answer": 4, "cancel_task": 6,
    "cancel_robot": 0.6, "cancel_all": 0.2,
}  # fmt: skip


def _random_step(rng: random.Random, h: Harness, submitted: list[str]) -> None:
    """Feed one random event (answers mostly to the current ids, some stale or unknown)."""
    robot = rng.choice(list(h.robots))
    kind = rng.choices(list(STEPS), weights=list(STEPS.values()))[0]
    sent = h.in_flight.get(robot) is not None or h.last(SendGoal, robot) is not None
    if kind == "submit":
        submitted.append(f"t{len(submitted)}")
        h.ev(TaskSubmitted, task=_random_task(rng, h, len(submitted) - 1))
    elif kind == "server":
        h.step((rng.choice(["ready", "ready", "ready", "gone", "exit", "mute"]), robot))
    elif kind == "wait":
        h.wait(rng.choice([0.1, 0.5, 1.2, 3.0, 6.0]))
    elif kind == "clock":
        h.rtf = rng.choice([0.0, 0.5, 1.0, 1.0])
    elif kind == "answer" and sent:
        h.step((rng.choice(["accept", "accept", "accept", "reject", "fail_request"]), robot))
    elif kind == "result" and sent:
        status = rng.choice([GoalStatus.SUCCEEDED] * 4 + list(GoalStatus))
        h.step(("result", robot, status, rng.random() < 0.8))
    elif kind == "feedback" and sent:
        pose = (rng.uniform(-10, 10), rng.uniform(-10, 10), 0.0)
        held = h.core.status()[h.core.robots.index(robot)].held
        if held is not None:  # along the path it holds (zones) or claims (on), as it drives
            pose = (*held.points[rng.randrange(len(held.points))], 0.0)
        h.ev(Feedback, robot=robot, goal_id=h.goal(robot), pose=pose, distance_remaining=1.0)
    elif kind == "stale":
        stale = f"{rng.getrandbits(128):032x}"
        event = rng.choice([GoalAccepted, Result])
        extra = {"request_id": stale} if event is GoalAccepted else {"goal_id": stale, "status": 4}
        h.ev(event, robot=robot, **extra)
    elif kind == "tolerances" and h.last(SetTolerances, robot) is not None:
        h.step(("tolerances", robot, rng.random() < 0.8))
    elif kind == "cancel_answer" and h.last(CancelGoal, robot, goal_id=None) is not None:
        h.step(("cancel_answer", robot, rng.randint(0, 1)))
    elif kind == "cancel_task" and submitted:
        h.step(("cancel_task", rng.choice(submitted)))
    elif kind == "cancel_robot":
        h.step(("cancel_robot", robot))
    elif kind == "cancel_all":
        h.step(("cancel_all",))


def _apart(rng: random.Random, n: int, gap: float) -> dict[str, tuple[float, float, float]]:
    """``n`` random start poses at least ``gap`` apart."""
    robots: dict[str, tuple[float, float, float]] = {}
    while len(robots) < n:
        p = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3))
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) > gap for q in robots.values()):
            robots[f"r{len(robots)}"] = p
    return robots


@pytest.mark.parametrize(
    "traffic",
    [False, "zones", "spacetime"],
    ids=["traffic_off", "traffic_zones", "traffic_spacetime"],
)
@pytest.mark.parametrize("seed", SEEDS)
def test_random_event_orders(seed: int, traffic: bool | str) -> None:
    """One goal in flight per robot, every task held once and ended exactly once."""
    rng = random.Random(seed)
    if traffic:
        robots = _apart(rng, rng.randint(1, 4), 2 * body_radius() + 0.01)
    else:
        robots = {
            f"r{i}": (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3))
            for i in range(rng.randint(1, 4))
        }
    h = Harness(robots=robots, config=DispatchConfig(traffic=traffic))
    h.run([("ready", r) for r in robots if rng.random() < 0.8])
    submitted: list[str] = []
    for _ in range(rng.randint(20, 200)):
        _random_step(rng, h, submitted)
        _held(h)
        if traffic == "zones":
            assert h.core.reservations.overlapping_pairs() == []
        elif traffic == "spacetime":
            assert h.core.coordinator.conflicting_claims() == []
    # Drain: the servers fall silent, the clock runs; every task must end within the bound.
    h.alive.clear()
    h.rtf = 1.0
    start = h.now
    while h.core.open_tasks and h.now - start < DRAIN_BOUND:
        h.wait(10.0, step=0.5)
    assert not h.core.open_tasks, f"still open after {DRAIN_BOUND:g} s: {h.core.open_tasks}"
    assert sorted(t for t, e in h.ended.items() if not e.inserted) == sorted(submitted)
    inserted = [a.task for a in h.of(TaskAssigned, inserted=True)]
    assert sorted(t for t, e in h.ended.items() if e.inserted) == sorted(inserted)
    assert traffic or not inserted
    for s in h.core.status():
        assert s.state in (RobotState.IDLE, RobotState.OUT_OF_SERVICE), s
        assert s.current is None and s.queue == ()
