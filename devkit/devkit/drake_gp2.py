"""GP2 goals driven on the in-process Drake diagram by the server's own control law (no ROS).

The loop does what ``drake_sim`` and the GP2 server do together, on simulation time and without
any transport latency: every control period (``1 / CONTROL_RATE_HZ``) it reads the diagram's
``odometry`` output (what ``drake_sim`` publishes on ``odometry/filtered``), calls
:func:`group_gp2.controller.compute_command` with the previous tick's phase, and fixes the command,
stamped with the tick's simulation time, on the diagram's ``command`` input (what ``drake_sim``
does with each ``cmd_vel`` message); the simulator then advances one control period (to 1 ns
before the next tick, so every update of the tick's instant sees the tick's command). A goal
succeeds on the first tick whose command says ``reached``; that tick commands zero, and the next
goal's first tick comes one control period later (the earliest the server's timer can start it).

Used by the ETA tests and ``benchmarks/bench_eta.py`` to measure :mod:`fleet.core.eta` against the
sim.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from ament_index_python.packages import get_package_share_directory
from pydrake.systems.analysis import Simulator

from group_gp2.controller import CONTROL_RATE_HZ, Gains, Phase, compute_command, normalize_heading
from sim_drake.diagram import SimConfig, build_fleet_diagram, command_vector

EARLY_STOP_NS = 1
"""How far before each control tick's instant the simulator stops (ns), see ``advance``."""


@dataclass(frozen=True)
class SimulatedGoal:
    """One goal as the Drake sim executed it.

    Attributes:
        goal: ``(x, y, final_heading)`` as given.
        reached: True when the controller reported success within the time limit.
        duration_s: Simulation time from the goal's first control tick to its success tick
            (or to the time limit when not reached).
        start_odometry: Odometry ``(x, y, yaw)`` at the first tick (what the server started from).
        end_odometry: Odometry ``(x, y, yaw)`` at the success tick.
        end_truth: Ground-truth ``(x, y, yaw)`` at the success tick.
        odometry_path_m: Path length summed over the odometry samples of the control ticks (how
            the server computes ``total_distance``).
        truth_path_m: Path length of the ground truth, summed over the same ticks.
    """

    goal: tuple[float, float, float]
    reached: bool
    duration_s: float
    start_odometry: tuple[float, float, float]
    end_odometry: tuple[float, float, float]
    end_truth: tuple[float, float, float]
    odometry_path_m: float
    truth_path_m: float


def gp2_goals() -> list[tuple[float, float, float]]:
    """The GP2 triangle: ``goal1`` .. ``goal3`` of the installed ``group_gp2/config/goals.yaml``.

    Returns:
        ``[(x, y, final_heading), ...]`` in the client's order.
    """
    path = Path(get_package_share_directory("group_gp2")) / "config" / "goals.yaml"
    params = yaml.safe_load(path.read_text(encoding="utf-8"))["/**"]["ros__parameters"]
    return [(params[g]["x"], params[g]["y"], params[g]["final_heading"]) for g in sorted(params)]


def random_goals(
    seed: int, count: int, hop: float | None = None, half_width: float = 5.0
) -> list[tuple[float, float, float]]:
    """Seeded goals with uniform headings, for a chained run from the origin.

    Args:
        seed: Seed of the generator (the same seed gives the same goals).
        count: Number of goals.
        hop: None: positions uniform in the square ``[-half_width, half_width]^2``. Otherwise each
            goal lies at a uniform direction from the previous one (the origin for the first), at
            distance 0 (a turn in place) or uniform in ``[0, hop]``, with equal odds.
        half_width: Half the side of the square (m).

    Returns:
        ``[(x, y, final_heading), ...]``.
    """
    rng = random.Random(seed)
    goals = []
    x = y = 0.0
    for _ in range(count):
        if hop is None:
            x, y = rng.uniform(-half_width, half_width), rng.uniform(-half_width, half_width)
        else:
            angle, distance = rng.uniform(-math.pi, math.pi), rng.choice([0.0, rng.uniform(0, hop)])
            x, y = x + distance * math.cos(angle), y + distance * math.sin(angle)
        goals.append((x, y, rng.uniform(-math.pi, math.pi)))
    return goals


def _pose(values: np.ndarray) -> tuple[float, float, float]:
    """Take ``(x, y, yaw)`` of a robot's row, yaw wrapped to ``[-pi, pi]``.

    Args:
        values: ``(x, y, yaw, ...)``.

    Returns:
        The planar pose.
    """
    return float(values[0]), float(values[1]), math.remainder(float(values[2]), math.tau)


def simulate_goals(
    start_pose: tuple[float, float, float],
    goals: Iterable[tuple[float, float, float]],
    gains: Gains | None = None,
    config: SimConfig | None = None,
    time_limit_s: float = 300.0,
) -> list[SimulatedGoal]:
    """Drive one simulated robot through ``goals`` in order, closing the loop on its odometry.

    Args:
        start_pose: ``(x, y, yaw)`` where the robot (and its odometry) starts.
        goals: ``(x, y, final_heading)`` in order; headings are normalised as the server does.
        gains: Controller gains and tolerances (the server's defaults when omitted).
        config: Simulation configuration (``SimConfig()``, the node's defaults, when omitted).
        time_limit_s: Give up on a goal after this much simulation time; the goal is then
            recorded as not reached and the next one starts.

    Returns:
        One record per goal.
    """
    gains = Gains() if gains is None else gains
    config = SimConfig() if config is None else config
    diagram = build_fleet_diagram(np.array([start_pose], dtype=float), config)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    command = diagram.GetInputPort("command")
    odometry = diagram.GetOutputPort("odometry")
    truth = diagram.GetOutputPort("ground_truth_pose")
    # No command yet (NaN stamp), as before the node's first cmd_vel.
    command.FixValue(context, command_vector(np.zeros(1), np.zeros(1), np.full(1, np.nan)))
    period_ns = round(1e9 / CONTROL_RATE_HZ)
    max_ticks = math.ceil(time_limit_s * CONTROL_RATE_HZ)
    tick = 0  # control ticks since the start; simulation time is tick * period (integer ns)
    records = []

    def fix(v: float, w: float) -> None:
        """Fix a command stamped with the tick's simulation time."""
        now = tick * period_ns * 1e-9
        command.FixValue(context, command_vector(np.array([v]), np.array([w]), np.array([now])))

    def advance() -> None:
        """Advance the simulation by one control period, up to just before the next tick.

        Stopping 1 ns short leaves every event of the tick's instant pending until the tick's
        command is fixed. Advancing to ``tick * period`` itself handles some of them first: the
        100 Hz updates' float times (``k * 0.01``) fall just below it at about one tick in five,
        so the limiter's first update of that tick read the previous command.
        """
        nonlocal tick
        tick += 1
        simulator.AdvanceTo((tick * period_ns - EARLY_STOP_NS) * 1e-9)

    for gx, gy, heading in goals:
        goal_yaw = normalize_heading(heading)
        phase = Phase.POSITION
        first = tick
        odom = odometry.Eval(context)
        start_odom = _pose(odom)
        last_odom, last_truth = start_odom[:2], tuple(truth.Eval(context)[:2])
        odom_path = truth_path = 0.0
        reached = False
        while True:
            odom = odometry.Eval(context)
            gt = truth.Eval(context)
            odom_path += math.hypot(odom[0] - last_odom[0], odom[1] - last_odom[1])
            truth_path += math.hypot(gt[0] - last_truth[0], gt[1] - last_truth[1])
            last_odom, last_truth = (odom[0], odom[1]), (gt[0], gt[1])
            cmd = compute_command(odom[0], odom[1], odom[2], gx, gy, goal_yaw, gains, phase)
            phase = cmd.phase
            if cmd.reached or tick - first >= max_ticks:
                reached = cmd.reached
                fix(0.0, 0.0)
                break
            fix(cmd.v, cmd.w)
            advance()
        records.append(
            SimulatedGoal(
                goal=(gx, gy, heading),
                reached=reached,
                duration_s=(tick - first) * period_ns / 1e9,
                start_odometry=start_odom,
                end_odometry=_pose(odom),
                end_truth=_pose(gt),
                odometry_path_m=odom_path,
                truth_path_m=truth_path,
            )
        )
        advance()  # the success tick's zero command holds for one control period
    return records
