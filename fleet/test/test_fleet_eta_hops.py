"""The tabulated goals from rest (``fleet.core.eta_hops``) against the scalar rollout (no ROS).

The lanes must be the rollout's own arithmetic (tick for tick), the tables' predictions must stay
within a few control periods of :func:`fleet.core.eta.predict` over seeded goals of every
distance, bearing and final heading, and the dispatcher's lower bound must stay below them, since
the choice skips robots by it.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from fleet.core import eta as eta_module
from fleet.core.eta import LongGoals, _start_state, _tick, predict
from fleet.core.eta_hops import (
    CACHE_VARIABLE,
    HOPS_MAX_DISTANCE_M,
    Lanes,
    ShortHops,
    _load,
    cache_folder,
    default_short_hops,
    roll_arrivals,
    tick_lanes,
)
from group_gp2.controller import Gains

#: Largest difference (s) between the tables and the rollout the tests accept: measured 0.064 s
#: (0.95 %) over 3600 seeded goals of 0.1-10 m (fleet/README.md "ETA").
HOPS_ERROR_S = 0.15
#: The same as a fraction of the rollout's duration (the issue's bound on short hops is 3 %).
HOPS_ERROR = 0.03
#: Largest distance (m) and heading difference (rad) of the rest poses (measured: 6 mm, 0.013 rad).
HOPS_REST_M = 0.02
HOPS_REST_RAD = 0.03


def _goal(rng: random.Random) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A random pose and a goal 0.1-10 m from it (half of them within 1.5 m), any headings."""
    d = rng.choice([rng.uniform(0.1, 1.5), rng.uniform(0.1, HOPS_MAX_DISTANCE_M)])
    bearing = rng.uniform(-math.pi, math.pi)
    pose = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4))
    goal = (pose[0] + d * math.cos(bearing), pose[1] + d * math.sin(bearing), rng.uniform(-4, 4))
    return pose, goal


def test_lanes_are_the_rollouts_arithmetic() -> None:
    """Random states and commands: every lane ends each tick where :func:`_tick` puts it."""
    rng = random.Random(11)
    rates = LongGoals().rates
    states = [
        eta_module._State(
            rng.uniform(-3, 3),
            rng.uniform(-3, 3),
            rng.uniform(-4, 4),
            rng.uniform(-4, 4),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-1, 1),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-1, 1),
            0,
        )  # fmt: skip
        for _ in range(40)
    ]
    states[0] = _start_state((0.0, 0.0, 0.0), (0.0, 0.0))  # at rest: the straight-line branch
    lanes = Lanes.of(states)
    for _ in range(30):
        cmd_v = [rng.uniform(-0.5, 0.5) for _ in states]
        cmd_w = [rng.uniform(-1.0, 1.0) for _ in states]
        for s, v, w in zip(states, cmd_v, cmd_w, strict=True):
            _tick(s, v, w, rates.fresh, rates)
        tick_lanes(lanes, np.array(cmd_v), np.array(cmd_w), rates)
        for k in ("x", "y", "yaw", "true_yaw", "cv", "cw", "v", "w"):
            assert np.allclose(getattr(lanes, k), [getattr(s, k) for s in states], atol=1e-12)
        assert lanes.step_offset_us == states[0].step_offset_us


def test_arrivals_are_the_rollouts_first_tick_within_the_tolerance() -> None:
    """A few nodes: the same tick of arrival and the same pose as the scalar position phase."""
    lg = LongGoals()
    distances, bearings = np.array([0.3, 1.7, 6.0]), np.array([0.0, 1.0, 3.0])
    table = roll_arrivals(distances, bearings, lg.gains, lg.rates, 120.0)
    for i, d in enumerate(distances):
        for j, b in enumerate(bearings):
            goal = (d * math.cos(b), d * math.sin(b), 0.0)
            samples = predict((0.0, 0.0, 0.0), goal, keep_samples=True).samples
            first = next(s for s in samples if math.hypot(goal[0] - s.x, goal[1] - s.y) <= 0.1)
            t, x, y, yaw, _ = table[i, j]
            assert t == pytest.approx(first.t, abs=1e-9)
            assert (x, y) == pytest.approx((first.x, first.y), abs=1e-9)
            assert math.remainder(yaw - first.yaw, math.tau) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_tables_are_within_a_few_control_periods_of_the_rollout(seed: int) -> None:
    """Seeded goals of 0.1-10 m: duration within the bounds, rest pose within the bounds."""
    rng, hops = random.Random(seed), default_short_hops()
    answered = 0
    for _ in range(70):
        pose, goal = _goal(rng)
        fast = hops.predict(pose, goal)
        if fast is None:  # within the first node (0.125 m): the rollout answers
            assert math.hypot(goal[0] - pose[0], goal[1] - pose[1]) < 0.125
            continue
        answered += 1
        full = predict(pose, goal, keep_samples=False)
        error = abs(fast.duration_s - full.duration_s)
        assert error <= HOPS_ERROR_S and error <= HOPS_ERROR * full.duration_s, (pose, goal)
        (x, y, yaw), (fx, fy, fyaw) = full.end_pose, fast.end_pose
        assert math.hypot(fx - x, fy - y) <= HOPS_REST_M, (pose, goal, full, fast)
        assert abs(math.remainder(fyaw - yaw, math.tau)) <= HOPS_REST_RAD, (pose, goal)
    assert answered >= 60


@pytest.mark.parametrize("seed", range(2))
def test_the_dispatch_bound_stays_below_the_tables(seed: int) -> None:
    """The choice prunes robots by :meth:`LongGoals.lower_bound`: it must not exceed the tables."""
    rng, hops = random.Random(50 + seed), default_short_hops()
    poses, goals, values = [], [], []
    for _ in range(400):
        pose, goal = _goal(rng)
        fast = hops.predict(pose, goal)
        if fast is not None:
            poses.append(pose)
            goals.append(goal)
            values.append(fast.duration_s)
    p, g = np.array(poses), np.array(goals)
    bearing = np.arctan2(g[:, 1] - p[:, 1], g[:, 0] - p[:, 0])
    bound = hops.long_goals.lower_bound(
        np.hypot(g[:, 0] - p[:, 0], g[:, 1] - p[:, 1]), bearing - p[:, 2], g[:, 2] - bearing
    )
    assert (bound <= np.array(values)).all()


def test_where_the_tables_do_not_answer() -> None:
    """Within the tolerance, beyond the farthest node, or not finite: None, the rollout's job."""
    hops = default_short_hops()
    assert hops.predict((0.0, 0.0, 0.0), (0.05, 0.0, 2.0)) is None
    assert hops.predict((0.0, 0.0, 0.0), (HOPS_MAX_DISTANCE_M + 0.5, 0.0, 0.0)) is None
    assert hops.predict((0.0, 0.0, 0.0), (math.nan, 0.0, 0.0)) is None
    assert hops.predict((0.0, 0.0, 0.0), (HOPS_MAX_DISTANCE_M - 0.5, 0.0, 0.0)) is not None


def test_mirror_images_are_predicted_alike() -> None:
    """A goal to the left and its mirror image to the right: one duration, mirrored rest poses."""
    hops = ShortHops(LongGoals())
    left = hops.predict((0.0, 0.0, 0.0), (0.8, 0.6, 2.0))
    right = hops.predict((0.0, 0.0, 0.0), (0.8, -0.6, -2.0))
    assert left is not None and right is not None
    assert left.duration_s == pytest.approx(right.duration_s, abs=1e-9)
    assert left.end_pose == pytest.approx(
        (right.end_pose[0], -right.end_pose[1], -right.end_pose[2]), abs=1e-9
    )


def test_tables_are_kept_in_the_disk_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A second instance reads the tables back; other gains, other file; ``off`` keeps none.

    A file that is not a table (torn, foreign) is never trusted: the tables are rolled out.
    """
    monkeypatch.setenv(CACHE_VARIABLE, "off")
    assert cache_folder() is None and ShortHops(LongGoals())._cache_path() is None
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "cache"))
    first = ShortHops(LongGoals())
    first.warm()
    (path,) = (tmp_path / "cache").iterdir()
    assert path == first._cache_path() and path.suffix == ".npz"
    loaded = _load(path)
    assert loaded is not None
    assert loaded[0].tolist() == first._arrivals and loaded[1].tolist() == first._turns
    second = ShortHops(LongGoals())
    assert second.predict((0.0, 0.0, 0.0), (1.0, 2.0, 3.0)) == first.predict(
        (0.0, 0.0, 0.0), (1.0, 2.0, 3.0)
    )
    assert ShortHops(LongGoals(Gains(goal_tolerance=0.2)))._cache_path() != path
    path.write_bytes(b"not a table")
    assert _load(path) is None  # a torn or foreign file: rolled out again, never trusted
    assert _load(tmp_path / "missing.npz") is None
