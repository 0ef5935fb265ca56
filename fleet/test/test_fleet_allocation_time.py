"""``allocation: time``: task pools allocated on the controller rollout's durations (no ROS)."""

import itertools
import math
from pathlib import Path

import pytest

from fleet.core.allocation import allocate, allocate_time, capacity, path_cost, rollout_duration
from fleet.core.eta import predict
from fleet.core.mission import MAX_TIME_ROLLOUTS, MissionError, load_mission, predicted_travel_time
from fleet.core.report import plan_mission


class _Pose:
    """A goal pose for ``predicted_travel_time``."""

    def __init__(self, pose: tuple[float, float, float]) -> None:
        """Hold ``(x, y, final_heading)``."""
        self.x, self.y, self.final_heading = pose


def _formula(start: tuple[float, float, float], goal: tuple[float, float, float]) -> float:
    """A cheap asymmetric leg cost: the speed-limit formula, turns included."""
    return predicted_travel_time(start, _Pose(goal))


def _brute_force(starts: list, tasks: list) -> float:
    """Cheapest total over every ordering of all tasks cut into one segment per robot (2 robots)."""
    cap, n, best = capacity(len(starts), len(tasks)), len(tasks), math.inf
    s = [[_formula(start, t) for t in tasks] for start in starts]
    d = [[_formula(a, b) for b in tasks] for a in tasks]
    for perm in itertools.permutations(range(n)):
        for cut in range(n + 1):  # robot 0 takes perm[:cut], robot 1 the rest
            first, second = list(perm[:cut]), list(perm[cut:])
            if len(first) <= cap and len(second) <= cap:
                best = min(best, path_cost(s[0], d, first) + path_cost(s[1], d, second))
    return best


def test_time_prefers_the_robot_that_faces_the_task_over_the_nearer_one() -> None:
    """Distance picks the nearer robot facing away; time the one facing the goal (no U-turn)."""
    starts = [(0.0, 0.0, 0.0), (0.3, 0.0, math.pi)]  # the second is nearer, turned away
    task = [(2.0, 0.0, 0.0)]
    assert allocate([s[:2] for s in starts], [t[:2] for t in task]).order == [[], [0]]
    timed = allocate_time(starts, task)
    assert timed.order == [[0], []] and timed.cost == "time" and timed.optimal
    assert timed.total_time == pytest.approx(predict(starts[0], task[0]).duration_s, abs=1e-12)
    assert timed.total_time < predict(starts[1], task[0]).duration_s - 2.0  # the U-turn
    assert timed.total_travel == pytest.approx(2.0)


@pytest.mark.parametrize("n_tasks", [3, 5, 6])
def test_exact_time_allocation_matches_brute_force(n_tasks: int) -> None:
    """Exact DP on asymmetric leg costs (headings) gives the brute-force optimum."""
    starts = [(0.0, 0.0, 0.0), (3.0, 1.0, math.pi / 2)]
    tasks = [
        (math.cos(k * 2.1) * 3, math.sin(k * 1.3) * 3, ((k * 1.7) % (2 * math.pi)) - math.pi)
        for k in range(n_tasks)
    ]
    got = allocate_time(starts, tasks, duration=_formula)
    assert got.method == "exact-dp" and got.optimal
    assert sorted(t for o in got.order for t in o) == list(range(n_tasks))
    assert got.total_time == pytest.approx(_brute_force(starts, tasks), abs=1e-9)


def test_large_time_pool_is_covered_by_rounds() -> None:
    """Above the exact limit: every task once, within the capacity, labelled a heuristic."""
    starts = [(0.0, 0.0, 0.0), (5.0, 0.0, 0.0), (0.0, 5.0, 1.0)]
    tasks = [(k % 5 * 1.1, k // 5 * 1.3, 0.1 * k) for k in range(20)]
    got = allocate_time(starts, tasks, duration=_formula)
    assert not got.optimal and "heuristic" in got.method
    assert sorted(t for o in got.order for t in o) == list(range(20))
    assert max(len(o) for o in got.order) <= capacity(3, 20)


def test_unreachable_legs_stay_finite() -> None:
    """A goal the rollout never reaches costs a large finite amount, not inf."""
    assert rollout_duration((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)) > 2.0  # 1 m at <= 0.5 m/s
    got = allocate_time([(0.0, 0.0, 0.0)], [(1.0, 0.0, 0.0)], duration=lambda a, b: math.inf)
    assert got.order == [[0]]  # linear_sum_assignment refuses inf; the cost was capped


def _mission(tmp_path: Path, allocation: str, tasks: int, robots: int = 2) -> Path:
    """A pool mission file with ``allocation: ALLOCATION``."""
    lines = [f"name: pool\nallocation: {allocation}\nrobots:"]
    lines += [f"  - {{name: r{i}, namespace: /r{i}, start: {{x: {i}.0, y: 0.0, yaw: 3.14}}}}"
              for i in range(robots)]  # fmt: skip
    lines.append("tasks:")
    lines += [f"  - {{name: t{k}, x: {k % 7}.5, y: {k // 7}.0}}" for k in range(tasks)]
    path = tmp_path / "pool.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_mission_allocation_time_plans_on_durations(tmp_path: Path) -> None:
    """``allocation: time`` reaches the plan and the report; ``distance`` stays the default."""
    path = _mission(tmp_path, "time", 4)
    mission = load_mission(path)
    report, allocation = plan_mission(mission, path)
    assert allocation.cost == "time" and allocation.total_time > 0
    assert report.allocation["cost"] == "time"
    assert report.allocation["total_time"] == allocation.total_time
    assert len(report.goals) == 4
    default = _mission(tmp_path, "distance", 4)
    assert plan_mission(load_mission(default), default)[1].cost == "distance"


def test_mission_allocation_errors_name_the_field(tmp_path: Path) -> None:
    """An unknown cost, and a pool too large for rollouts, are errors on ``allocation``."""
    with pytest.raises(MissionError, match=r"allocation: Input should be 'distance' or 'time'"):
        load_mission(_mission(tmp_path, "speed", 2))
    n = 71  # 2 * 71 + 71 * 70 rollouts > MAX_TIME_ROLLOUTS
    assert 2 * n + n * (n - 1) > MAX_TIME_ROLLOUTS
    with pytest.raises(MissionError, match=r"allocation: 'time' needs 5112 controller rollouts"):
        load_mission(_mission(tmp_path, "time", n))
    load_mission(_mission(tmp_path, "distance", n))  # the same pool by distance is fine
