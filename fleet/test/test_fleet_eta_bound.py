"""The rollout's lower bound and caps (``fleet.core.eta``): what lets the dispatcher skip rollouts.

Seeded property tests, ROS-free: the controller rollout never predicts less than
:func:`fleet.core.eta.lower_bound` (nor does :class:`fleet.core.eta_cache.CachedEta`), the
bounded choice over cached rollouts picks the robots a full scan picks, and no rollout runs past
its tick cap or its wall-time budget.
"""

from __future__ import annotations

import math
import random

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core import eta as eta_module
from fleet.core.dispatch import Task, TaskAssigned
from fleet.core.eta import lower_bound, predict
from fleet.core.eta_cache import CachedEta


def _case(rng: random.Random) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A random start pose and goal: near (inside the tolerance), short, medium and long hops."""
    d = rng.choice([rng.uniform(0, 0.3), rng.uniform(0, 2), rng.uniform(0, 10), rng.uniform(0, 40)])
    bearing = rng.uniform(-math.pi, math.pi)
    pose = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi))
    goal = (pose[0] + d * math.cos(bearing), pose[1] + d * math.sin(bearing), rng.uniform(-4, 4))
    return pose, goal


def _bound(pose: tuple[float, float, float], goal: tuple[float, float, float]) -> float:
    """:func:`lower_bound` of one start and goal, as the dispatcher computes it."""
    dx, dy = goal[0] - pose[0], goal[1] - pose[1]
    bearing = math.atan2(dy, dx)
    return float(lower_bound(math.hypot(dx, dy), bearing - pose[2], goal[2] - bearing))


@pytest.mark.parametrize("seed", range(4))
def test_rollout_never_predicts_less_than_the_bound(seed: int) -> None:
    """Over seeded starts and goals, every rollout takes at least the bound (and it is useful)."""
    rng = random.Random(seed)
    ratios = []
    for _ in range(100):
        pose, goal = _case(rng)
        prediction = predict(pose, goal, keep_samples=False)
        assert prediction.reached
        bound = _bound(pose, goal)
        assert prediction.duration_s >= bound, (pose, goal, prediction.duration_s, bound)
        if math.hypot(goal[0] - pose[0], goal[1] - pose[1]) > 3.0:
            ratios.append(bound / prediction.duration_s)
    # Not vacuous: on hops beyond 3 m the bound is most of the prediction.
    assert sum(ratios) / len(ratios) > 0.6


def test_bound_is_tight_on_a_straight_hop() -> None:
    """Aligned, no final turn: the bound is within 2 s of the rollout, never above it."""
    for d in (2.0, 5.0, 10.0, 20.0):
        duration = predict((0.0, 0.0, 0.0), (d, 0.0, 0.0), keep_samples=False).duration_s
        assert duration - 2.0 < _bound((0.0, 0.0, 0.0), (d, 0.0, 0.0)) <= duration


def test_cached_eta_never_below_its_bound() -> None:
    """The dispatcher's ETA (cache, fall-backs included) keeps the promise it makes."""
    eta, rng = CachedEta(), random.Random(7)
    for k in range(60):
        pose, goal = _case(rng)
        task = Task(id=f"t{k}", x=goal[0], y=goal[1], final_heading=goal[2])
        dx, dy = goal[0] - pose[0], goal[1] - pose[1]
        b = math.atan2(dy, dx)
        bound = float(eta.lower_bound(math.hypot(dx, dy), b - pose[2], goal[2] - b))
        assert eta(pose, task) >= bound


class _Unbounded:
    """:class:`CachedEta` without its lower bound: the dispatcher then evaluates every robot."""

    def __init__(self) -> None:
        """Wrap a fresh cache."""
        self._eta = CachedEta()

    def __call__(self, pose: tuple[float, float, float], task: Task) -> float:
        """The cache's ETA."""
        return self._eta(pose, task)

    def rest_pose(
        self, pose: tuple[float, float, float], task: Task
    ) -> tuple[float, float, float]:
        """The cache's rest pose, so that both dispatchers chain their queues alike."""
        return self._eta.rest_pose(pose, task)


@pytest.mark.parametrize("seed", range(2))
def test_bounded_choice_over_rollouts_equals_full_scan(seed: int) -> None:
    """With :class:`CachedEta` the bound only skips rollouts: the same robots as a full scan."""
    rng = random.Random(seed)
    robots = {
        f"r{i}": (rng.uniform(-8, 8), rng.uniform(-8, 8), rng.uniform(-3, 3)) for i in range(8)
    }
    bounded = Harness(robots=dict(robots), eta=CachedEta())
    full = Harness(robots=dict(robots), eta=_Unbounded())
    steps: list[tuple] = [("ready", *robots), ("wait", 1.2)]
    for k in range(25):
        goal = {
            "x": rng.uniform(-8, 8),
            "y": rng.uniform(-8, 8),
            "final_heading": rng.uniform(-3, 3),
        }
        steps.append(("submit", f"t{k}", goal))
    for harness in (bounded, full):
        for step in steps:
            harness.step(step)
    assignments = [(a.task, a.robot) for a in bounded.of(TaskAssigned)]
    assert assignments == [(a.task, a.robot) for a in full.of(TaskAssigned)]
    assert len({robot for _, robot in assignments}) > 1
    assert bounded.core._choice.evaluations < full.core._choice.evaluations / 2


def test_capped_choice_evaluates_at_most_the_cap() -> None:
    """``max_evaluations``: a bounded number of rollouts per decision; 1 takes the lowest bound."""
    rng = random.Random(3)
    robots = {f"r{i}": (rng.uniform(-8, 8), rng.uniform(-8, 8), 0.0) for i in range(10)}
    capped = Harness(robots=dict(robots), eta=CachedEta())
    capped.core._choice._max_evaluations = 2
    steps: list[tuple] = [("ready", *robots), ("wait", 1.2)]
    steps += [("submit", f"t{k}", {"x": rng.uniform(-8, 8), "y": 0.0}) for k in range(12)]
    before = 0
    for step in steps:
        capped.step(step)
        assert capped.core._choice.evaluations - before <= 2
        before = capped.core._choice.evaluations
    assert len(capped.of(TaskAssigned)) == 12
    # With a cap of 1 the robot is the one of the lowest bound: the nearest idle robot.
    one = Harness(robots={"near": (0.0, 0.0, 0.0), "far": (6.0, 0.0, 0.0)}, eta=CachedEta())
    one.core._choice._max_evaluations = 1
    one.step(("ready", "near", "far"))
    one.step(("wait", 1.2))
    one.step(("submit", "t", {"x": 1.0, "y": 0.0}))
    assert [a.robot for a in one.of(TaskAssigned)] == ["near"]


def test_rollout_tick_cap(monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever the time limit, a rollout runs at most MAX_ROLLOUT_TICKS ticks, and says so."""
    monkeypatch.setattr(eta_module, "MAX_ROLLOUT_TICKS", 500)
    p = predict((0.0, 0.0, 0.0), (900.0, 0.0, 0.0), time_limit_s=1e6, keep_samples=False)
    assert not p.reached and p.ticks == 501 and math.isinf(p.duration_s)
    assert "MAX_ROLLOUT_TICKS=500" in p.reason


def test_rollout_wall_budget() -> None:
    """A goal 1e7 m away (the measured wedge) stops at the budget, not after 8e7 s of sim time."""
    p = predict((0.0, 0.0, 0.0), (1e7, 0.0, 0.0), keep_samples=False, budget_s=0.01)
    assert not p.reached and "wall-time budget" in p.reason
    assert p.ticks < eta_module.MAX_ROLLOUT_TICKS
    # The cache answers such a goal with a finite fall-back, above the bound.
    eta = CachedEta(budget_s=0.01)
    value = eta((0.0, 0.0, 0.0), Task(id="far", x=1e7, y=0.0))
    assert math.isfinite(value) and value >= float(lower_bound(1e7))
