"""The long-goal shortcut of the ETA (``fleet.core.eta.LongGoals``) against the full rollout.

Seeded, ROS-free: :func:`fleet.core.eta.predict_fast` (the straight run skipped, the
approach and the final turn memoised) stays within a few control periods of
:func:`fleet.core.eta.predict`, and :func:`fleet.core.eta.lower_bound` with the canonical approach
(``approach_s``) is still never above either of them while it is tighter than without it.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from fleet.core.eta import LongGoals, lower_bound, predict, predict_fast

#: Largest difference (s) between the shortcut and the full rollout that the tests accept:
#: 0.32 s (2.2 %) measured over 1500 seeded goals, p99 0.08 s (fleet/README.md "ETA"): the
#: idealised heading error shifts the approach, which a small final turn feels most.
SHORTCUT_ERROR_S = 0.4
#: Largest distance (m) and heading difference (rad) of the rest poses (measured over 300 seeded
#: goals: 2.5 mm and 0.003 rad, from the idealised heading error and the turn table's node).
SHORTCUT_REST_M = 0.02
SHORTCUT_REST_RAD = 0.02


def _case(rng: random.Random) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A random start pose and goal from short hops to 40 m, any start heading and final turn."""
    d = rng.choice([rng.uniform(0, 3), rng.uniform(2, 10), rng.uniform(0, 40)])
    bearing = rng.uniform(-math.pi, math.pi)
    pose = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi))
    goal = (pose[0] + d * math.cos(bearing), pose[1] + d * math.sin(bearing), rng.uniform(-4, 4))
    return pose, goal


@pytest.mark.parametrize("seed", range(3))
def test_shortcut_is_within_a_few_control_periods_of_the_rollout(seed: int) -> None:
    """Every goal: the shortcut's duration and rest pose are the rollout's, within the bounds."""
    rng, long_goals = random.Random(seed), LongGoals()
    shortcuts = 0
    for _ in range(60):
        pose, goal = _case(rng)
        full = predict(pose, goal, keep_samples=False)
        ticks = long_goals.ticks
        fast = predict_fast(pose, goal, long_goals)
        assert abs(fast.duration_s - full.duration_s) <= SHORTCUT_ERROR_S, (pose, goal, full, fast)
        (x, y, yaw), (fx, fy, fyaw) = full.end_pose, fast.end_pose
        assert math.hypot(fx - x, fy - y) <= SHORTCUT_REST_M, (pose, goal, full, fast)
        assert abs(math.remainder(fyaw - yaw, math.tau)) <= SHORTCUT_REST_RAD, (pose, goal)
        shortcuts += long_goals.ticks - ticks < full.duration_s * 20.0 * 0.5
    assert shortcuts >= 20  # not vacuous: most long goals took the shortcut


def test_short_goals_are_the_rollout_exactly() -> None:
    """Within the canonical approach's reach nothing is skipped: the same number, exactly."""
    long_goals = LongGoals()
    for goal in ((0.05, 0.0, 0.0), (1.0, 0.5, 2.0), (2.4, 0.0, -1.0), (0.0, -2.0, 3.0)):
        full = predict((0.0, 0.0, 0.0), goal, keep_samples=False).duration_s
        assert predict_fast((0.0, 0.0, 0.0), goal, long_goals).duration_s == full


@pytest.mark.parametrize("seed", range(6))
def test_bound_with_the_canonical_approach_holds_and_is_tighter(seed: int) -> None:
    """Both bounds with the approach stay below the rollout and the shortcut, and tighter.

    On long goals the table's bound (:meth:`LongGoals.lower_bound`) leaves less than half the
    plain bound's gap.
    """
    rng, long_goals = random.Random(100 + seed), LongGoals()
    plain_gap = tight_gap = 0.0
    for _ in range(60):
        pose, goal = _case(rng)
        dx, dy = goal[0] - pose[0], goal[1] - pose[1]
        bearing = math.atan2(dy, dx)
        args = (math.hypot(dx, dy), bearing - pose[2], goal[2] - bearing)
        tight = float(lower_bound(*args, approach_s=long_goals.approach_s))
        tighter = float(long_goals.lower_bound(*(np.array([a]) for a in args))[0])
        assert tight <= tighter
        full = predict(pose, goal, keep_samples=False).duration_s
        fast = predict_fast(pose, goal, long_goals).duration_s
        assert tighter <= min(full, fast), (pose, goal, full, fast, tighter)
        if args[0] > 5.0:
            plain_gap += full - float(lower_bound(*args))
            tight_gap += full - tighter
    assert tight_gap < 0.5 * plain_gap


def test_final_turn_table_is_mirror_symmetric() -> None:
    """No turn when the approach arrives at the final heading; a half turn either way is one."""
    long_goals = LongGoals()
    assert math.isfinite(long_goals.approach_s)
    assert long_goals.final_turn(0.0) == 0.0
    assert long_goals.final_turn(math.pi) == long_goals.final_turn(-math.pi) > 3.0


def test_warm_fills_the_turn_table_so_a_bound_rolls_nothing_out() -> None:
    """After :meth:`LongGoals.warm` the vectorised bound of any goal needs no rollout."""
    long_goals = LongGoals()
    long_goals.warm()
    ticks = long_goals.ticks
    rng = np.random.default_rng(3)
    long_goals.lower_bound(rng.uniform(0, 40, 50), rng.uniform(-4, 4, 50), rng.uniform(-4, 4, 50))
    assert long_goals.ticks == ticks
