"""Marker benchmark: what building ``/fleet/markers`` costs the fleet node at 20 robots, traffic on.

The real :class:`fleet.ros.markers.MarkerPublisher` hangs off a small rclpy node whose ``status()``
is the real dispatch core's, driven by :class:`devkit.testing.fleet_traffic_driver.TrafficDrive`
(robots drive their controller rollouts, feedback every 0.2 s): 20 robots on a 2 m grid in
10 m x 10 m, one seeded random goal each, so robots hold paths, wait (blocked, wanted space) and
side-step. Every 0.5 s of drive time (the publisher's 2 Hz) its ``tick()`` runs twice and is
timed: once with nobody listening (it only samples the trails: what a ``--no-record`` run without
a viewer pays) and once with a listener (a sink that serializes the array as the DDS publish does:
what a recorded run pays). The difference is the cost of the scene; times 2 Hz it is the share
of one core. The first tick of a goal also computes its predicted path (``fleet.core.eta.predict``,
once per goal), included.

Usage: ``source scripts/env.sh && python benchmarks/bench_markers.py [--robots 20] [--seed 0]``
(prints ``/proc/loadavg`` next to the numbers: the machine is shared).
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import time
from pathlib import Path
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.serialization import serialize_message

from devkit.testing.fleet_dispatch_harness import Harness
from devkit.testing.fleet_traffic_driver import TrafficDrive
from fleet.core.dispatch import DispatchConfig, RobotState, Task, TaskAssigned
from fleet.outputs.view import RobotView
from fleet.ros.markers import MarkerPublisher


class _CoreNode(Node):
    """A node showing the traffic driver's core as a fleet node does (status, snapshot, specs)."""

    def __init__(self, drive: TrafficDrive, tasks: dict[str, Task]) -> None:
        """Wrap ``drive``.

        Args:
            drive: The traffic driver (its harness's core).
            tasks: The submitted tasks by id.
        """
        super().__init__("bench_markers")
        self.drive, self.task_specs = drive, tasks
        self.inserted_goals: dict[str, tuple[float, float]] = {}

    def status(self) -> list[Any]:
        """The core's status.

        Returns:
            One RobotStatus per robot.
        """
        return self.drive.h.core.status()

    def snapshot(self) -> list[RobotView]:
        """A view per robot (``blocked by ...`` as the runner shows it).

        Returns:
            The views.
        """
        out = []
        for s in self.status():
            state = f"{s.state} by {', '.join(s.waits_for)}" if s.waits_for else str(s.state)
            out.append(RobotView(s.name, f"/{s.name}", state, 1, 1, math.nan, s.pose, 0, 0))
        return out


class _Sink:
    """A listener that serializes each array (the DDS publish's work) and keeps its size."""

    def __init__(self) -> None:
        """Not listening yet."""
        self.on = False
        self.sizes: list[int] = []

    def wanted(self) -> bool:
        """Whether it listens.

        Returns:
            ``on``.
        """
        return self.on

    def send(self, msg: Any, _robots: list) -> None:
        """Serialize the array.

        Args:
            msg: The MarkerArray.
            _robots: Unused.
        """
        self.sizes.append(len(serialize_message(msg)))


def main() -> int:
    """Run the benchmark and print the numbers.

    Returns:
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    cols = math.ceil(math.sqrt(args.robots))
    starts = {f"r{i}": (-4.0 + 2.0 * (i % cols), -4.0 + 2.0 * (i // cols), 0.0)
              for i in range(args.robots)}  # fmt: skip
    tasks = {f"t{i}": Task(id=f"t{i}", robot=f"r{i}", x=rng.uniform(-5, 5), y=rng.uniform(-5, 5))
             for i in range(args.robots)}  # fmt: skip
    drive = TrafficDrive(Harness(robots=starts, config=DispatchConfig()))
    for t in tasks.values():
        drive.submit(t)
    rclpy.init()
    node = _CoreNode(drive, tasks)
    pub = MarkerPublisher(node, period_s=3600.0)  # ticked by hand below
    sink = _Sink()
    pub.sinks.append(sink)
    idle, built, blocked = [], [], 0
    next_tick = drive.h.ros
    while drive.h.core.open_tasks and drive.h.ros < 600.0:
        drive.tick()
        if drive.h.ros < next_tick:
            continue
        next_tick += 0.5
        for listening, times in ((False, idle), (True, built)):
            sink.on = listening
            t0 = time.process_time()
            pub.tick()
            times.append(time.process_time() - t0)
        blocked += sum(s.state == RobotState.BLOCKED for s in node.status())
    node.destroy_node()
    rclpy.shutdown()
    extra = statistics.mean(built) - statistics.mean(idle)
    load = Path("/proc/loadavg").read_text().split()[:3]
    print(f"{args.robots} robots, {len(built)} ticks over {drive.h.ros:.0f} s of drive time, "
          f"{blocked} blocked robot-ticks, "
          f"{len(drive.h.of(TaskAssigned, inserted=True))} side-steps")  # fmt: skip
    print(f"tick, nobody listening: {statistics.mean(idle) * 1e3:.2f} ms mean")
    print(
        f"tick, listening:        {statistics.mean(built) * 1e3:.2f} ms mean, "
        f"{max(built) * 1e3:.1f} ms max, array {statistics.mean(sink.sizes) / 1e3:.1f} kB mean"
    )
    print(
        f"extra at 2 Hz: {2 * extra:.4f} core ({2 * extra * 100:.2f} % of one core), "
        f"{2 * statistics.mean(sink.sizes) / 1e3:.0f} kB/s into the bag; load {' '.join(load)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
