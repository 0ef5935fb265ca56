"""Task-pool allocation is optimal: compared with brute force on small random cases."""

import itertools
import math
import random

import pytest

from fleet.core.allocation import EXACT_LIMIT, allocate, capacity, path_length


def _brute_force(starts: list[tuple[float, float]], tasks: list[tuple[float, float]]) -> float:
    """Minimum total travel over every assignment and every visiting order, under the capacity.

    Args:
        starts: Robot starts.
        tasks: Task positions.

    Returns:
        The optimal total travel.
    """
    cap = capacity(len(starts), len(tasks))
    best = math.inf
    for owner in itertools.product(range(len(starts)), repeat=len(tasks)):
        groups = [[t for t, o in enumerate(owner) if o == r] for r in range(len(starts))]
        if any(len(g) > cap for g in groups):
            continue
        total = 0.0
        for start, group in zip(starts, groups, strict=True):
            total += min(path_length(start, tasks, list(p)) for p in itertools.permutations(group))
        best = min(best, total)
    return best


def _points(rng: random.Random, n: int) -> list[tuple[float, float]]:
    """Random points in a 10 m square.

    Args:
        rng: Random generator.
        n: Count.

    Returns:
        The points.
    """
    return [(rng.uniform(-5, 5), rng.uniform(-5, 5)) for _ in range(n)]


@pytest.mark.parametrize(
    ("robots", "tasks"), [(1, 1), (3, 2), (3, 3), (1, 4), (2, 3), (2, 4), (2, 5), (3, 5), (3, 6)]
)
def test_allocation_matches_brute_force(robots: int, tasks: int) -> None:
    """On 8 random cases per size, the allocation's total travel equals the brute-force optimum."""
    rng = random.Random(robots * 100 + tasks)
    for _ in range(8):
        starts, points = _points(rng, robots), _points(rng, tasks)
        result = allocate(starts, points)
        assert result.optimal
        assert sorted(t for order in result.order for t in order) == list(range(tasks))
        assert all(len(o) <= capacity(robots, tasks) for o in result.order)
        recomputed = sum(
            path_length(s, points, o) for s, o in zip(starts, result.order, strict=True)
        )
        assert result.total_travel == pytest.approx(recomputed)
        assert result.total_travel == pytest.approx(_brute_force(starts, points), abs=1e-9)
        assert result.method == ("assignment" if tasks <= robots else "exact-dp")


def test_obvious_case_and_heuristic_fallback() -> None:
    """A hand-checked case, and pools above EXACT_LIMIT use the labelled heuristic."""
    result = allocate([(0.0, 0.0), (10.0, 0.0)], [(9.0, 0.0), (1.0, 0.0), (11.0, 0.0), (2.0, 0.0)])
    assert result.order[0] == [1, 3] and sorted(result.order[1]) == [0, 2]
    assert result.total_travel == pytest.approx(2.0 + 3.0)
    rng = random.Random(1)
    big = allocate(_points(rng, 3), _points(rng, EXACT_LIMIT + 1))
    assert not big.optimal and "heuristic" in big.method
    assert sorted(t for o in big.order for t in o) == list(range(EXACT_LIMIT + 1))
    with pytest.raises(ValueError):
        allocate([], [(0.0, 0.0)])
