"""Benchmark and accuracy check of the sim_drake models (reduced and MultibodyPlant contact).

Usage (from the repository root, after ``source scripts/env.sh``)::

    python benchmarks/bench_sim.py              # speed table: 1, 5, 10, 20 robots, both models
    python benchmarks/bench_sim.py --accuracy   # the issue's checks on both models (no ROS)
    python benchmarks/bench_sim.py --node       # also time the full ROS node (publishing, no subs)
    python benchmarks/bench_sim.py --contact    # only the contact check's cost: 20, 50, 100 robots

"sim alone" steps the Drake diagram the way the node does (one command refresh and one
``AdvanceTo`` per 10 ms clock tick) as fast as possible. "node" adds the ROS publishing of the
``drake_sim`` node (/clock every tick, odometry + ground truth + TF at 20 Hz per robot) and one
``spin_once`` per tick. Each row shows the best of ``--repeat`` runs; numbers still depend on the
machine's load, which the script prints: note it with the results.
"""

import argparse
import math
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram

from sim_drake.contact import Footprint, detect
from sim_drake.diagram import SimConfig, build_fleet_diagram, command_vector
from sim_drake.multibody import build_multibody_fleet
from sim_drake.plant import bump_stop
from sim_drake.rosbot import ImuParams

TICK = 0.01
_FOOTPRINT = Footprint.from_geometry()
BUILDERS: dict[str, Callable[[np.ndarray, SimConfig], Diagram]] = {
    "reduced": build_fleet_diagram,
    "multibody": build_multibody_fleet,
}


def starts_for(n: int) -> np.ndarray:
    """Start poses of n robots on a line 1 m apart.

    Args:
        n: Number of robots.

    Returns:
        (x, y, yaw) per robot.
    """
    return np.array([[0.0, float(i), 0.0] for i in range(n)])


class Run:
    """A diagram stepped the way the node steps it."""

    def __init__(self, model: str, n: int, config: SimConfig) -> None:
        """Build the diagram and its simulator.

        Args:
            model: "reduced" or "multibody".
            n: Number of robots.
            config: Simulation configuration.
        """
        self.n = n
        self.diagram = BUILDERS[model](starts_for(n), config)
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.simulator.Initialize()
        self.port = self.diagram.GetInputPort("command")

    def tick(self, v: float, w: float, fresh: bool = True) -> None:
        """Refresh every robot's command (when ``fresh``) and advance one clock tick.

        Args:
            v: Linear command in m/s.
            w: Angular command in rad/s.
            fresh: Stamp the command now; otherwise leave the last command as it was.
        """
        t = self.context.get_time()
        if fresh:
            full = np.full(self.n, 1.0)
            self.port.FixValue(self.context, command_vector(v * full, w * full, t * full))
        self.simulator.AdvanceTo(t + TICK)

    def out(self, name: str) -> np.ndarray:
        """Robot 0's values of an exported output.

        Args:
            name: Output port name.

        Returns:
            The values of the first robot.
        """
        width = {"ground_truth_pose": 3, "ground_truth_velocity": 2, "odometry": 5}[name]
        return self.diagram.GetOutputPort(name).Eval(self.context)[:width]


def accuracy(model: str) -> dict[str, float]:
    """Run the issue's checks on one model without ROS.

    Args:
        model: "reduced" or "multibody".

    Returns:
        Measured values by check name.
    """
    result: dict[str, float] = {}
    run = Run(model, 1, SimConfig())
    for _ in range(400):
        run.tick(0.5, 0.0)
    for _ in range(100):
        run.tick(0.0, 0.0)
    truth, odom = run.out("ground_truth_pose"), run.out("odometry")
    result["straight_m"] = math.hypot(truth[0], truth[1])
    result["odom_err_pct"] = 100 * math.hypot(*(odom[:2] - truth[:2])) / result["straight_m"]
    run = Run(model, 1, SimConfig(imu=ImuParams(enabled_noise=False)))
    rates = []
    for k in range(400):
        run.tick(0.0, 1.0)
        if k >= 50:
            rates.append(run.out("ground_truth_velocity")[1])
    result["spin_rate"] = float(np.mean(rates))
    result["spin_drift_m"] = float(np.hypot(*run.out("ground_truth_pose")[:2]))
    run = Run(model, 1, SimConfig(imu=ImuParams(enabled_noise=False)))
    speeds = []
    for _ in range(200):
        run.tick(0.5, 0.0)
        speeds.append(run.out("ground_truth_velocity")[0])
    result["ramp_s"] = TICK * (1 + next(i for i, v in enumerate(speeds) if v >= 0.49))
    speeds = []
    for _ in range(150):
        run.tick(0.5, 0.0, fresh=False)
        speeds.append(run.out("ground_truth_velocity")[0])
    result["stop_after_last_cmd_s"] = TICK * (1 + next(i for i, v in enumerate(speeds) if v < 0.01))
    return result


def time_sim(model: str, n: int, sim_seconds: float) -> tuple[float, float]:
    """Step the diagram as fast as possible.

    Args:
        model: "reduced" or "multibody".
        n: Number of robots.
        sim_seconds: Simulated time to run.

    Returns:
        Achieved real-time factor and wall cost per 10 ms tick in ms.
    """
    run = Run(model, n, SimConfig())
    ticks = round(sim_seconds / TICK)
    start = time.perf_counter()
    for _ in range(ticks):
        run.tick(0.3, 0.5)
    wall = time.perf_counter() - start
    return sim_seconds / wall, 1e3 * wall / ticks


def time_node(model: str, n: int, sim_seconds: float, domain_id: int) -> tuple[float, float]:
    """Step the full ROS node in-process as fast as possible (nobody subscribed).

    Args:
        model: "reduced" or "multibody".
        n: Number of robots.
        sim_seconds: Simulated time to run.
        domain_id: ROS domain id (reserved by the caller).

    Returns:
        Achieved real-time factor and wall cost per 10 ms tick in ms.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from sim_drake.node import DrakeSimNode

    with tempfile.TemporaryDirectory() as tmp:
        robots = Path(tmp) / "robots.yaml"
        lines = ["robots:"] + [
            f"  - {{name: robot{i}, namespace: /robot{i}, start: {{x: 0.0, y: {i}.0}}}}"
            for i in range(n)
        ]
        robots.write_text("\n".join(lines) + "\n", encoding="utf-8")
        context = Context()
        rclpy.init(context=context, domain_id=domain_id)
        rclpy.logging.set_logger_level("drake_sim", rclpy.logging.LoggingSeverity.ERROR)
        try:
            node = DrakeSimNode(
                context=context,
                parameter_overrides=[
                    Parameter("robots_file", value=str(robots)),
                    Parameter("model", value=model),
                ],
            )
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            ticks = round(sim_seconds / TICK)
            start = time.perf_counter()
            for _ in range(ticks):
                node.step()
                executor.spin_once(timeout_sec=0.0)
            wall = time.perf_counter() - start
            executor.shutdown()
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
    return sim_seconds / wall, 1e3 * wall / ticks


def time_contact(n: int, touching: bool, repeat: int = 200) -> tuple[float, float]:
    """Cost of the contact work of one physics step for n robots on a 1 m grid (10 per row).

    Args:
        n: Number of robots (random headings, seed 0).
        touching: Move robot 1 into contact with robot 0 (the narrow phase and the bump rule run).
        repeat: Calls timed per measurement (the best of five measurements is returned).

    Returns:
        Microseconds per call of the monitor's ``detect`` and of the reduced model's ``bump_stop``
        (which runs ``detect`` with no margin, and more only when robots touch).
    """
    rng = np.random.default_rng(0)
    grid = np.column_stack([np.arange(n) % 10, np.arange(n) // 10]).astype(float)
    poses = np.column_stack([grid, rng.uniform(-math.pi, math.pi, n)])
    if touching:
        poses[1] = (0.19, 0.0, poses[0, 2])
    state = np.column_stack([poses, np.zeros((n, 2))])
    stepped = state + 1e-3
    costs = []
    for call in (lambda: detect(poses), lambda: bump_stop(state, stepped, _FOOTPRINT)):
        best = math.inf
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(repeat):
                call()
            best = min(best, (time.perf_counter() - start) / repeat)
        costs.append(1e6 * best)
    return costs[0], costs[1]


def main() -> None:
    """Parse the arguments and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accuracy", action="store_true", help="run the accuracy checks")
    parser.add_argument("--node", action="store_true", help="also time the full ROS node")
    parser.add_argument("--contact", action="store_true", help="only time the contact check")
    parser.add_argument("--sim-seconds", type=float, default=10.0, help="sim time per row")
    parser.add_argument("--models", default="reduced,multibody", help="comma-separated models")
    parser.add_argument("--repeat", type=int, default=3, help="runs per row; the best is shown")
    args = parser.parse_args()
    models = args.models.split(",")
    domain_id = None
    if args.node:
        from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

        domain_id, _lock_fd = reserve_domain_id()  # held until the process exits
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (shared)")
    print("\ncontact check per physics step (4 ms of sim time), robots on a 1 m grid")
    print(f"  {'robots':>6s} {'pair touching':>13s} {'detect us':>10s} {'bump us':>8s}")
    for n in (20, 50, 100):
        for touching in (False, True):
            monitor, bump = time_contact(n, touching)
            print(f"  {n:6d} {str(touching):>13s} {monitor:10.1f} {bump:8.1f}", flush=True)
    if args.contact:
        return
    if args.accuracy:
        print(
            "\naccuracy (issue checks; targets: straight 2.0 m ±5 %, odom err <5 %, spin 1.0 ±5 %,"
        )
        print("          drift <0.05 m, ramp ≈0.5 s, stop ≤1.0 s after the last command)")
        for model in models:
            values = ", ".join(f"{k}={v:.4f}" for k, v in accuracy(model).items())
            print(f"  {model:9s} {values}")
    print(f"\nspeed ({args.sim_seconds:g} s of sim time per row, as fast as possible)")
    header = f"  {'model':9s} {'robots':>6s} {'sim RTF':>8s} {'ms/tick':>8s}"
    print(header + (f" {'node RTF':>9s} {'ms/tick':>8s}" if args.node else ""))
    for model in models:
        for n in (1, 5, 10, 20):
            # Best of several runs: on a shared machine the fastest run is the least disturbed.
            rtf, cost = max(time_sim(model, n, args.sim_seconds) for _ in range(args.repeat))
            row = f"  {model:9s} {n:6d} {rtf:8.2f} {cost:8.3f}"
            if args.node:
                node_rtf, node_cost = max(
                    time_node(model, n, args.sim_seconds, domain_id) for _ in range(args.repeat)
                )
                row += f" {node_rtf:9.2f} {node_cost:8.3f}"
            print(row, flush=True)


if __name__ == "__main__":
    main()
