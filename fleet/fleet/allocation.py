"""Task-pool allocation: assign unassigned tasks to robots, minimising total travel (ROS-free).

Problem: robot ``r`` starts at ``s_r``; it drives an open path ``s_r -> t_1 -> ... -> t_k``
through the tasks it gets, in that order, and its travel is the sum of the straight-line legs.
Minimise the sum of every robot's travel, with each robot taking at most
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
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

#: Largest pool solved exactly (2^n * n^2 per robot plus R * 3^n; about a second at 12).
EXACT_LIMIT = 12

Point = tuple[float, float]


@dataclass(frozen=True)
class Allocation:
    """The result of an allocation.

    Attributes:
        order: For each robot (same order as the starts), the task indices it visits, in order.
        total_travel: Sum of every robot's straight-line path length (m).
        method: ``assignment``, ``exact-dp`` or ``lsa-rounds (heuristic)``.
        optimal: Whether the method guarantees the optimum.
    """

    order: list[list[int]]
    total_travel: float
    method: str
    optimal: bool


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


def _best_paths(start: Point, tasks: list[Point], cap: int) -> tuple[list[float], list[list[int]]]:
    """Held-Karp: the shortest open path from ``start`` through every task subset of size <= cap.

    Returns:
        Per subset mask, its best path length (inf when larger than ``cap``) and the visiting order.
    """
    n = len(tasks)
    full = 1 << n
    d = [[math.dist(a, b) for b in tasks] for a in tasks]
    inf = math.inf
    dp = [[inf] * n for _ in range(full)]
    parent = [[-1] * n for _ in range(full)]
    for j in range(n):
        dp[1 << j][j] = math.dist(start, tasks[j])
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


def _exact(starts: list[Point], tasks: list[Point], cap: int) -> list[list[int]]:
    """Optimal capacitated allocation by dynamic programming over subsets.

    Returns:
        Per robot, the visiting order of its tasks.
    """
    n = len(tasks)
    full = (1 << n) - 1
    per_robot = [_best_paths(s, tasks, cap) for s in starts]
    inf = math.inf
    # cost[r][S]: best total travel of robots 0..r covering exactly the tasks in S.
    cost = list(per_robot[0][0])
    choice: list[list[int]] = [list(range(full + 1))]
    for r in range(1, len(starts)):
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
    result: list[list[int]] = [[] for _ in starts]
    mask = full
    for r in range(len(starts) - 1, -1, -1):
        sub = choice[r][mask]
        result[r] = per_robot[r][1][sub]
        mask ^= sub
    return result


def _lsa_rounds(starts: list[Point], tasks: list[Point]) -> list[list[int]]:
    """Heuristic for large pools: repeated assignment rounds from each robot's current position.

    Returns:
        Per robot, the visiting order of its tasks.
    """
    here = list(starts)
    remaining = list(range(len(tasks)))
    result: list[list[int]] = [[] for _ in starts]
    while remaining:
        cost = np.array([[math.dist(p, tasks[t]) for t in remaining] for p in here])
        rows, cols = linear_sum_assignment(cost)
        taken = []
        for r, c in zip(rows, cols, strict=True):
            task = remaining[c]
            result[r].append(task)
            here[r] = tasks[task]
            taken.append(task)
        remaining = [t for t in remaining if t not in taken]
    return result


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
    cap = capacity(len(starts), len(tasks))
    if len(tasks) <= len(starts):
        cost = np.array([[math.dist(s, t) for t in tasks] for s in starts])
        rows, cols = linear_sum_assignment(cost)
        order: list[list[int]] = [[] for _ in starts]
        for r, c in zip(rows, cols, strict=True):
            order[r] = [int(c)]
        method, optimal = "assignment", True
    elif len(tasks) <= EXACT_LIMIT:
        order, method, optimal = _exact(starts, tasks, cap), "exact-dp", True
    else:
        order, method, optimal = _lsa_rounds(starts, tasks), "lsa-rounds (heuristic)", False
    total = sum(path_length(s, tasks, o) for s, o in zip(starts, order, strict=True))
    return Allocation(order=order, total_travel=total, method=method, optimal=optimal)
