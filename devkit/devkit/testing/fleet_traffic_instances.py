"""Seeded traffic instances for the ROS-free property test and the traffic benchmark.

:func:`random_instance` draws robots and one goal each in a square workspace (starts and goals at
least 0.6 m from each other, as ``missions/random20.yaml`` was drawn), plus each robot's speed
factor (a robot slower than predicted); :func:`random20` an instance of random20's generator
(its start grid, seeded goals); :func:`antipodal` puts N robots evenly on a circle, each
heading for the opposite point, and :func:`pinwheel` the same swap by a via point each.
:func:`line` is the route of a straight segment for the coordinator's table tests.
:func:`drive` runs one through
:class:`~devkit.testing.fleet_traffic_driver.TrafficDrive` in a traffic mode.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np

from devkit.testing.fleet_dispatch_harness import Harness
from devkit.testing.fleet_traffic_driver import TrafficDrive
from fleet.core.dispatch import DispatchConfig, Task
from fleet.core.traffic.sections import Route


@dataclass(frozen=True)
class Instance:
    """Robots, tasks and delays of one traffic instance.

    Attributes:
        robots: Start pose per robot, in the fleet's order.
        tasks: One pinned task per robot.
        bounds: ``(x_min, x_max, y_min, y_max)`` of the workspace (side-steps stay inside).
        slow: Speed factor per robot (1: as predicted).
        seed: The seed it was drawn with (also of the stalls).
    """

    robots: dict[str, tuple[float, float, float]]
    tasks: list[Task]
    bounds: tuple[float, float, float, float] | None
    slow: dict[str, float]
    seed: int


def random_instance(
    seed: int, robots: tuple[int, int] = (4, 30), reach: float | None = None
) -> Instance:
    """A seeded random instance.

    Args:
        seed: Seed of :class:`random.Random`.
        robots: Least and most robots (drawn uniformly).
        reach: Most distance (m) from a robot's start to its goal (None: anywhere).

    Returns:
        The instance: a square workspace of about 3.2 m² per robot.
    """
    rng = random.Random(seed)
    n = rng.randint(*robots)
    half = 0.9 * math.sqrt(n) + 1.0

    def draw(avoid: list[tuple[float, float]], near: tuple[float, float] | None) -> tuple:
        while True:
            p = (rng.uniform(-half, half), rng.uniform(-half, half))
            if near is not None and math.dist(p, near) > reach:
                continue
            if all(math.dist(p, q) > 0.6 for q in avoid):
                return p

    starts: list[tuple[float, float]] = []
    for _ in range(n):
        starts.append(draw(starts, None))
    goals: list[tuple[float, float]] = []
    for i in range(n):
        goals.append(draw(starts + goals, starts[i] if reach else None))
    names = [f"r{i}" for i in range(n)]
    poses = {r: (*starts[i], rng.uniform(-math.pi, math.pi)) for i, r in enumerate(names)}
    tasks = [
        Task(id=f"t{i}", x=goals[i][0], y=goals[i][1], robot=r, on_failure="continue",
             final_heading=rng.uniform(-math.pi, math.pi))
        for i, r in enumerate(names)
    ]  # fmt: skip
    bounds = (-half - 0.5, half + 0.5, -half - 0.5, half + 0.5)
    return Instance(poses, tasks, bounds, {r: rng.uniform(0.5, 1.0) for r in names}, seed)


def antipodal(n: int, radius: float | None = None) -> Instance:
    """N robots evenly on a circle, each heading for the opposite point (facing it).

    Args:
        n: Robots.
        radius: Circle radius (m); default 0.25 m of arc per robot, at least 2 m.

    Returns:
        The instance (no delays, no workspace).
    """
    radius = radius or max(2.0, 0.25 * n * 2.0 / math.pi * 2.0)
    robots, tasks = {}, []
    for i in range(n):
        a = 2.0 * math.pi * i / n
        x, y = radius * math.cos(a), radius * math.sin(a)
        robots[f"r{i}"] = (round(x, 4), round(y, 4), round(a + math.pi, 4))
        tasks.append(
            Task(id=f"t{i}", x=round(-x, 4), y=round(-y, 4), final_heading=round(a + math.pi, 4),
                 robot=f"r{i}", on_failure="continue")
        )  # fmt: skip
    return Instance(robots, tasks, None, {}, 0)


def random20(seed: int) -> Instance:
    """An instance of random20's generator: its 2 m grid of 20 starts, goals drawn with ``seed``.

    Goals uniform in [-4.5, 4.5]², at least 0.6 m from each other and from every start; start
    yaws and final headings uniform in [-π, π]; workspace 10 m x 10 m.

    Args:
        seed: Seed.

    Returns:
        The instance.
    """
    rng = random.Random(seed)
    starts = [(x, y) for y in (-3.0, -1.0, 1.0, 3.0) for x in (-4.0, -2.0, 0.0, 2.0, 4.0)]
    goals: list[tuple[float, float]] = []
    while len(goals) < 20:
        p = (rng.uniform(-4.5, 4.5), rng.uniform(-4.5, 4.5))
        if all(math.dist(p, q) >= 0.6 for q in goals + starts):
            goals.append(p)
    robots = {f"robot{i + 1}": (*starts[i], rng.uniform(-math.pi, math.pi)) for i in range(20)}
    tasks = [Task(id=f"g{i + 1}", x=goals[i][0], y=goals[i][1], robot=f"robot{i + 1}",
                  final_heading=rng.uniform(-math.pi, math.pi), on_failure="continue")
             for i in range(20)]  # fmt: skip
    return Instance(robots, tasks, (-5.0, 5.0, -5.0, 5.0), {}, seed)


def pinwheel(n: int, ring: float = 0.9, tolerance: float = 1.0) -> Instance:
    """The antipodal swap of :func:`antipodal` on pinwheel routes: each robot passes a via point.

    Each robot first drives to a via point on its right of the centre (``ring`` from the centre
    along its right-hand normal: its straight path through the centre offset so, and all routes
    turn the same way round it), a goal of its own with a loose position tolerance (``tolerance``,
    yaw tolerance 0.6 rad) so that it passes without the slow final approach, then its goal.
    Every robot's route is then the one before turned by 2 pi / N: driving at once, two robots
    are never closer than ``2 x ring' x sin(pi / N)`` (``ring'`` the routes' least distance from
    the centre), so the pinwheel's makespan is what a roundabout could reach.

    Args:
        n: Robots.
        ring: Distance (m) of the via points from the centre.
        tolerance: Position tolerance (m) of the via goals.

    Returns:
        The instance: two tasks per robot (``t<i>-via``, then ``t<i>``), no delays.
    """
    base = antipodal(n)
    tasks = []
    for t in base.tasks:
        x, y, _ = base.robots[t.robot]
        a = math.atan2(y, x)
        vx, vy = ring * math.cos(a + math.pi / 2.0), ring * math.sin(a + math.pi / 2.0)
        tasks.append(
            Task(id=f"{t.id}-via", x=round(vx, 4), y=round(vy, 4), robot=t.robot,
                 final_heading=round(math.atan2(t.y - vy, t.x - vx), 4), goal_tolerance=tolerance,
                 yaw_tolerance=0.6, on_failure="continue")
        )  # fmt: skip
        tasks.append(t)
    return Instance(base.robots, tasks, None, {}, 0)


def line(x0: float, y0: float, x1: float, y1: float, step: float, speed: float = 0.5) -> Route:
    """The route of a straight segment: stations at most ``step`` apart, times at ``speed``.

    Args:
        x0: Start x (m).
        y0: Start y (m).
        x1: End x (m).
        y1: End y (m).
        step: Most station spacing (m).
        speed: Speed (m/s) of the stations' predicted times.

    Returns:
        The route.
    """
    n = max(int(math.ceil(math.hypot(x1 - x0, y1 - y0) / step)), 1)
    f = np.linspace(0.0, 1.0, n + 1)
    pts = np.column_stack([x0 + f * (x1 - x0), y0 + f * (y1 - y0)])
    return Route.of_points(pts, Route.of_points(pts).s / speed)


def drive(
    inst: Instance, mode: str, stall: float = 0.0, limit: float = 900.0, delays: bool = True
) -> tuple[TrafficDrive, float]:
    """Run an instance on the core driver until every task ended.

    Args:
        inst: The instance.
        mode: ``DispatchConfig.traffic`` (``"spacetime"``, ``"zones"``, ``"off"``).
        stall: Chance per tick that a driving robot stands still.
        limit: Most sim seconds.
        delays: Apply the instance's speed factors.

    Returns:
        The driver and the makespan (s).
    """
    config = DispatchConfig(traffic=mode, traffic_bounds=inst.bounds)
    d = TrafficDrive(
        Harness(robots=dict(inst.robots), config=config),
        slow=dict(inst.slow) if delays else {},
        stall=stall,
        rng=random.Random(inst.seed),
    )
    for t in inst.tasks:
        d.submit(t)
    return d, d.run(limit=limit)
