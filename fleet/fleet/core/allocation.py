"""Task-pool allocation: assign unassigned tasks to robots, minimising total cost (ROS-free).

Problem: robot ``r`` starts at ``s_r``; it drives an open path ``s_r -> t_1 -> ... -> t_k``
through the tasks it gets, in that order, and its cost is the sum of the legs' costs: the
straight-line lengths (:func:`allocate`, ``allocation: distance``) or the durations that the GP2
controller's rollout predicts (:func:`allocate_time`, ``allocation: time``; :mod:`fleet.core.eta`,
each leg from the robot's start pose or the previous task's goal pose). Minimise the sum over the
robots, with each robot taking at most
``capacity = ceil(tasks / robots)`` tasks so that the robots work in parallel
(without a cap, the optimum often sends one robot everywhere).

Methods:
- ``tasks <= robots`` (capacity 1): a rectangular assignment, solved exactly by
  ``scipy.optimize.linear_sum_assignment``.
- ``robots < tasks <= EXACT_LIMIT``: exact dynamic programming. For each robot, Held-Karp over task
  subsets gives the shortest open path through every subset of at most ``capacity`` tasks; a second
  DP over robots partitions the task set (submask enumeration, O(R * 3^n)). Optimal by construction;
  the tests compare it with brute force.
- Larger pools: rounds of ``linear_sum_assignment`` (each robot's next task from where it stands),
  reported as the heuristic it is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

#: Largest pool solved exactly (2^n * n^2 per robot plus R * 3^n; about a second at 12).
EXACT_LIMIT = 12

Point = tuple[float, float]
#: ``(x, y, heading)``: a start pose, or a task's goal pose.
Pose = tuple[float, float, float]
#: Predicted seconds of the leg from a pose to a task's goal pose.
Duration = Callable[[Pose, Pose], float]
#: Cost of a leg the controller is predicted never to finish (keeps the solvers finite).
UNREACHABLE_COST = 1e9


@dataclass(frozen=True)
class Allocation:
    """The result of an allocation.

    Attributes:
        order: For each robot (same order as the starts), the task indices it visits, in order.
        total_travel: Sum of every robot's straight-line path length (m).
        method: ``assignment``, ``exact-dp`` or ``lsa-rounds (heuristic)``.
        optimal: Whether the method guarantees the optimum (of the cost it minimised).
        cost: What was minimised: ``distance`` or ``time``.
        total_time: With ``time``: the sum of every robot's predicted durations (s), else None.
    """

    order: list[list[int]]
    total_travel: float
    method: str
    optimal: bool
    cost: str = "distance"
    total_time: float | None = None


def path_length(start: Point, tasks: list[Point], order: list[int]) -> float:
    """Length of the open path from ``start`` through ``tasks`` in ``order``.

    Args:
        start: Start position.
        tasks: All task positions.
        order: Indices into ``tasks``.

    Returns:
        The path length (m).
    """
    total, here = 0.0, start
    for i in order:
        total += math.dist(here, tasks[i])
        here = tasks[i]
    return total


def capacity(n_robots: int, n_tasks: int) -> int:
    """Maximum tasks per robot.

    Args:
        n_robots: Number of robots.
        n_tasks: Number of tasks.

    Returns:
        ``ceil(n_tasks / n_robots)``.
    """
    return -(-n_tasks // n_robots)


def _best_paths(
    start: list[float], d: list[list[float]], cap: int
) -> tuple[list[float], list[list[int]]]:
    """Held-Karp: the cheapest open path from a start through every task subset of size <= cap.

    ``start[j]`` is the cost from the robot's start to task ``j``, ``d[i][j]`` from task ``i`` to
    task ``j`` (need not be symmetric).

    Returns:
        Per subset mask, its best path cost (inf when larger than ``cap``) and the visiting order.
    """
    n = len(d)
    full = 1 << n
    inf = math.inf
    dp = [[inf] * n for _ in range(full)]
    parent = [[-1] * n for _ in range(full)]
    for j in range(n):
        dp[1 << j][j] = start[j]
    masks = sorted(range(1, full), key=int.bit_count)
    for mask in masks:
        if mask.bit_count() >= cap:
            continue
        row = dp[mask]
        for j in range(n):
            cost = row[j]
            if cost == inf:
                continue
            dj = d[j]
            for k in range(n):
                if mask & (1 << k):
                    continue
                nxt = mask | (1 << k)
                value = cost + dj[k]
                if value < dp[nxt][k]:
                    dp[nxt][k] = value
                    parent[nxt][k] = j
    best = [inf] * full
    orders: list[list[int]] = [[] for _ in range(full)]
    best[0] = 0.0
    for mask in range(1, full):
        if mask.bit_count() > cap:
            continue
        j = min(range(n), key=lambda k, m=mask: dp[m][k])
        best[mask] = dp[mask][j]
        order, m = [], mask
        while j != -1:
            order.append(j)
            j, m = parent[m][j], m & ~(1 << j)
        orders[mask] = order[::-1]
    return best, orders


def _exact(s: list[list[float]], d: list[list[float]], cap: int) -> list[list[int]]:
    """Optimal capacitated allocation by dynamic programming over subsets.

    ``s[r][j]``: cost from robot ``r``'s start to task ``j``; ``d[i][j]``: from task ``i`` to ``j``.

    Returns:
        Per robot, the visiting order of its tasks.
    """
    n = len(d)
    full = (1 << n) - 1
    per_robot = [_best_paths(row, d, cap) for row in s]
    inf = math.inf
    # cost[r][S]: best total travel of robots 0..r covering exactly the tasks in S.
    cost = list(per_robot[0][0])
    choice: list[list[int]] = [list(range(full + 1))]
    for r in range(1, len(s)):
        best_r = per_robot[r][0]
        new_cost, new_choice = [inf] * (full + 1), [0] * (full + 1)
        for mask in range(full + 1):
            sub = mask
            while True:  # enumerate every submask 'sub' of 'mask' given to robot r
                value = cost[mask ^ sub] + best_r[sub]
                if value < new_cost[mask]:
                    new_cost[mask], new_choice[mask] = value, sub
                if sub == 0:
                    break
                sub = (sub - 1) & mask
        cost = new_cost
        choice.append(new_choice)
    result: list[list[int]] = [[] for _ in s]
    mask = full
    for r in range(len(s) - 1, -1, -1):
        sub = choice[r][mask]
        result[r] = per_robot[r][1][sub]
        mask ^= sub
    return result


def _lsa_rounds(s: list[list[float]], d: list[list[float]]) -> list[list[int]]:
    """Heuristic for large pools: repeated assignment rounds from each robot's current place.

    Returns:
        Per robot, the visiting order of its tasks.
    """
    result: list[list[int]] = [[] for _ in s]
    remaining = list(range(len(d)))
    while remaining:
        rows_from = [d[o[-1]] if o else s[r] for r, o in enumerate(result)]
        cost = np.array([[row[t] for t in remaining] for row in rows_from])
        rows, cols = linear_sum_assignment(cost)
        taken = set()
        for r, c in zip(rows, cols, strict=True):
            result[r].append(remaining[c])
            taken.add(remaining[c])
        remaining = [t for t in remaining if t not in taken]
    return result


def _solve(s: list[list[float]], d: list[list[float]]) -> tuple[list[list[int]], str, bool]:
    """Pick the method by pool size and allocate on the cost matrices ``s`` and ``d``.

    Returns:
        ``(order per robot, method, optimal)``.
    """
    n_robots, n_tasks = len(s), len(d)
    if n_tasks <= n_robots:
        rows, cols = linear_sum_assignment(np.array(s))
        order: list[list[int]] = [[] for _ in s]
        for r, c in zip(rows, cols, strict=True):
            order[r] = [int(c)]
        return order, "assignment", True
    if n_tasks <= EXACT_LIMIT:
        return _exact(s, d, capacity(n_robots, n_tasks)), "exact-dp", True
    return _lsa_rounds(s, d), "lsa-rounds (heuristic)", False


def path_cost(start: list[float], d: list[list[float]], order: list[int]) -> float:
    """Cost of one robot's open path through ``order`` on the cost matrices.

    Args:
        start: Cost from the robot's start to each task.
        d: ``d[i][j]``: cost from task ``i`` to task ``j``.
        order: Task indices in visiting order.

    Returns:
        The summed leg costs (0 for no tasks).
    """
    if not order:
        return 0.0
    return start[order[0]] + sum(d[a][b] for a, b in zip(order, order[1:], strict=False))


def allocate(starts: list[Point], tasks: list[Point]) -> Allocation:
    """Allocate a task pool to robots, minimising total travel under the per-robot capacity.

    Args:
        starts: Robot start positions (at least one).
        tasks: Task positions (at least one).

    Returns:
        The allocation.

    Raises:
        ValueError: When there are no robots.
    """
    if not starts:
        raise ValueError("no robots to allocate tasks to")
    s = [[math.dist(a, t) for t in tasks] for a in starts]
    d = [[math.dist(a, b) for b in tasks] for a in tasks]
    order, method, optimal = _solve(s, d)
    total = sum(path_length(a, tasks, o) for a, o in zip(starts, order, strict=True))
    return Allocation(order=order, total_travel=total, method=method, optimal=optimal)


def rollout_duration(start: Pose, goal: Pose) -> float:
    """Predicted seconds of one goal: :func:`fleet.core.eta.predict` (the GP2 controller's rollout).

    The server's default gains and tolerances and the sim's limits, from rest at ``start``.

    Args:
        start: ``(x, y, yaw)`` the goal starts from (odom frame).
        goal: ``(x, y, final_heading)``.

    Returns:
        Seconds of simulated time; inf when the rollout does not reach the goal within its time
        cap (:func:`allocate_time` counts such a leg as :data:`UNREACHABLE_COST`).
    """
    from fleet.core.eta import predict  # the controller model: only for time allocation

    return predict(start, goal, keep_samples=False).duration_s


def allocate_time(
    starts: list[Pose], tasks: list[Pose], duration: Duration = rollout_duration
) -> Allocation:
    """Allocate a task pool minimising the total predicted duration (``allocation: time``).

    The cost of a leg is ``duration(from, task)``: from the robot's start pose for its first
    task, else from the previous task's goal pose (where the GP2 server stops, within its
    tolerance). Unlike distance it counts the turns, towards each goal and to its heading, and the
    controller's acceleration and braking. Same methods and capacity as :func:`allocate`.

    Args:
        starts: Robot start poses ``(x, y, yaw)`` (at least one).
        tasks: Task goal poses ``(x, y, final_heading)`` (at least one).
        duration: Seconds of one leg (default :func:`rollout_duration`, about 3 ms each:
            robots x tasks + tasks x (tasks - 1) of them); a leg that is not finite costs
            :data:`UNREACHABLE_COST`.

    Returns:
        The allocation, with ``cost="time"`` and ``total_time`` (s); ``total_travel`` is still
        the straight-line length of the chosen paths.

    Raises:
        ValueError: When there are no robots.
    """
    if not starts:
        raise ValueError("no robots to allocate tasks to")

    def leg(a: Pose, b: Pose) -> float:
        """One leg's cost, :data:`UNREACHABLE_COST` when not finite."""
        value = duration(a, b)
        return value if math.isfinite(value) else UNREACHABLE_COST

    s = [[leg(a, t) for t in tasks] for a in starts]
    d = [[0.0 if i == j else leg(a, b) for j, b in enumerate(tasks)] for i, a in enumerate(tasks)]
    order, method, optimal = _solve(s, d)
    points = [(t[0], t[1]) for t in tasks]
    travel = sum(path_length((a[0], a[1]), points, o) for a, o in zip(starts, order, strict=True))
    total_time = sum(path_cost(row, d, o) for row, o in zip(s, order, strict=True))
    return Allocation(
        order=order, total_travel=travel, method=method, optimal=optimal, cost="time",
        total_time=total_time,
    )  # fmt: skip
