"""The bounded "any robot" choice picks the same robots as a scan of every robot (no ROS)."""

import math
import random

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core.dispatch import Dispatcher, TaskAssigned, travel_time


def _script(seed: int, robots: int, tasks: int) -> list[tuple]:
    """Random steps: tasks near and far, some robots' goals run and succeed, others stay busy."""
    rng = random.Random(seed)
    names = [f"r{i}" for i in range(robots)]
    steps: list[tuple] = [("ready", *names), ("wait", 1.2)]
    for k in range(tasks):
        pose = {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20),
                "final_heading": rng.uniform(-math.pi, math.pi)}  # fmt: skip
        if k % 7 == 3:  # a tie: the same goal as an earlier task
            pose = {"x": 1.0, "y": 0.0}
        steps.append(("submit", f"t{k}", pose))
        if k % 3 == 0:
            steps.append(("wait", 0.2))
            robot = rng.choice(names)
            steps.append(("run", robot))
    return steps


@pytest.mark.parametrize("seed", range(6))
def test_bounded_choice_equals_full_scan(seed: int) -> None:
    """Same assignments, in the same order, with the distance bound and with a full scan."""
    rng = random.Random(seed)
    n = 3 + seed * 7
    robots = {f"r{i}": (rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-3, 3))
              for i in range(n)}  # fmt: skip
    if seed % 2:  # robots on one spot: every cost ties, the less loaded, then earlier robot wins
        robots = {name: (0.0, 0.0, 0.0) for name in robots}
    steps = _script(seed, n, 60)
    bounded = Harness(robots=dict(robots))
    full = Harness(robots=dict(robots), eta=lambda pose, task: travel_time(pose, task))
    for harness in (bounded, full):
        for step in steps:
            try:
                harness.step(step)
            except AssertionError:  # "run" on a robot with nothing to accept: skip it
                continue
    assignments = [(a.task, a.robot, a.previous) for a in bounded.of(TaskAssigned)]
    assert assignments == [(a.task, a.robot, a.previous) for a in full.of(TaskAssigned)]
    assert len(assignments) >= 60  # every task was assigned
    if not seed % 2:
        assert len({robot for _, robot, _ in assignments}) > 1


def test_max_speed_must_be_positive() -> None:
    """A bound of zero or less is refused, naming it."""
    with pytest.raises(ValueError, match="max_speed"):
        Dispatcher({"a": (0.0, 0.0, 0.0)}, max_speed=0.0)
