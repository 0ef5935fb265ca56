"""Benchmark of the dispatch core alone: many simulated robots, many "any robot" tasks, no ROS.

A lean scripted environment drives one :class:`fleet.core.dispatch.Dispatcher`: every server is
ready from the start, accepts each goal 50 ms after the request, sends feedback once a second (pose
interpolated along the straight line) and succeeds after the goal's predicted travel time
(:func:`fleet.core.dispatch.travel_time`); the core gets a ``Tick`` every 100 ms of simulated time.
Tasks (uniform random goals in the square the robots stand in, for any robot) arrive at a fixed
rate. Simulated time advances as fast as the core answers: the figures are the core's cost.

Printed: events handled per second of wall time, the wall time of each "any robot" dispatch
decision (``handle(TaskSubmitted)``: the robot choice, the queue append, the notice), median and
p99, and its CPU time (the thread's, which a shared machine's load inflates far less), per-event
costs, total wall time, peak memory (the process's peak RSS, and its value before the dispatcher
was created; with ``--trace-memory`` also the peak that ``tracemalloc`` traced during the run,
which slows the run about tenfold: take the timings from a run without it), and
the load average (the machine is shared: the numbers depend on it).

Usage (from the repository root, after ``source scripts/env.sh``)::

    python benchmarks/bench_dispatch.py [--robots 1000] [--tasks 10000] [--rate 100] [--seed 0]
        [--trace-memory] [--traffic off|on] [--allocation distance|time] [--bound on|off]

``--allocation time`` gives the core ``fleet serve``'s ETA, the cached controller rollout
(:class:`fleet.core.eta_cache.CachedEta`), instead of the straight-line travel time; ``--bound off``
makes it evaluate the ETA of every robot on every decision (as before issue 22) instead of only
where the lower bound (:func:`fleet.core.eta.lower_bound`) cannot decide. The table then also shows
the ETA evaluations (rollouts or cache hits) per decision. For "1000 queued tasks" use a rate high
enough that the tasks arrive before the first ones end (``--tasks 1000 --rate 1000``).

With ``--traffic on`` the core runs its traffic rules (zone reservations of the predicted paths,
deadlock side-steps; :mod:`fleet.core.traffic`): goals wait for free space, so the per-event costs
of ``Tick``, ``Feedback`` and ``Result`` include the re-checks of the blocked robots.
"""

from __future__ import annotations

import argparse
import heapq
import itertools
import math
import os
import random
import resource
import statistics
import sys
import time
import tracemalloc
from collections import defaultdict

import numpy as np

from fleet.core.dispatch import (
    DispatchConfig,
    Dispatcher,
    Feedback,
    GoalAccepted,
    Result,
    SendGoal,
    ServerReady,
    SetTolerances,
    Task,
    TaskEnded,
    TaskSubmitted,
    Tick,
    TolerancesSet,
    travel_time,
)
from fleet.core.dispatch.states import GoalStatus
from fleet.core.eta_cache import CachedEta
from fleet.core.traffic import predicted_path

TICK = 0.1  # s between Ticks (the adapter's 10 Hz steady tick)
ACCEPT_DELAY = 0.05  # s from a goal request to its acceptance
FEEDBACK_PERIOD = 1.0  # s between feedback messages of a running goal
SPACING = 2.0  # m between robots on the grid


def grid(n: int) -> dict[str, tuple[float, float, float]]:
    """Start poses of ``n`` robots on a square grid, ``SPACING`` apart, heading 0.

    Args:
        n: Number of robots.

    Returns:
        Pose per robot name ``r0000``, ``r0001``, ...
    """
    side = math.ceil(math.sqrt(n))
    return {f"r{i:04d}": ((i % side) * SPACING, (i // side) * SPACING, 0.0) for i in range(n)}


class Fleet:
    """The scripted servers: a time-ordered agenda of the events they answer with.

    Attributes:
        core: The dispatcher under test.
        now: Simulated time (steady and ROS time are the same here).
        agenda: ``(time, seq, kind, args)`` heap of scheduled answers.
        counts: Events handled per event type.
        seconds: Wall seconds in ``handle`` per event type.
        decisions: Wall seconds of each "any robot" ``TaskSubmitted``.
        ended: Tasks that ended, by outcome.
    """

    def __init__(
        self,
        robots: dict[str, tuple[float, float, float]],
        traffic: bool = False,
        eta: CachedEta | None = None,
        bound: bool = True,
        max_evaluations: int | None = None,
    ) -> None:
        """Create the dispatcher (sequential request ids) and the empty agenda.

        Args:
            robots: Start poses.
            traffic: Traffic management on.
            eta: The core's ETA (default the straight-line travel time).
            bound: Let the core skip ETAs by the ETA's lower bound (off: evaluate every robot).
            max_evaluations: Cap on ETAs per decision (None: the exact choice).
        """
        ids = itertools.count(1)
        self.path_s: list[float] = []  # wall s of each path prediction (traffic)
        no_bound = (lambda d, *_: np.zeros_like(d)) if not bound else None  # never prunes
        self.core = Dispatcher(
            robots, new_id=lambda: f"{next(ids):032x}", config=DispatchConfig(traffic=traffic),
            path=self._path, eta=eta or travel_time, lower_bound=no_bound,
            max_evaluations=max_evaluations,
        )  # fmt: skip
        self.evaluations: list[int] = []
        self.now = 1.0
        self.agenda: list[tuple[float, int, str, tuple]] = []
        self._seq = itertools.count()
        self._running: dict[str, tuple[str, tuple[float, float, float], Task, float, float]] = {}
        self._tasks: dict[str, Task] = {}
        self.counts: dict[str, int] = defaultdict(int)
        self.seconds: dict[str, float] = defaultdict(float)
        self.decisions: list[float] = []
        self.decisions_cpu: list[float] = []
        self.ended: dict[str, int] = defaultdict(int)
        self._pose = dict(robots)

    def _path(self, pose: tuple[float, float, float], task: Task) -> np.ndarray:
        """The core's default path prediction, timed.

        Args:
            pose: Start pose.
            task: The task.

        Returns:
            The predicted positions.
        """
        t0 = time.perf_counter()
        out = predicted_path(pose, task)
        self.path_s.append(time.perf_counter() - t0)
        return out

    def at(self, t: float, kind: str, *args: object) -> None:
        """Schedule one scripted event.

        Args:
            t: Simulated time it happens.
            kind: ``submit``, ``accept``, ``feedback``, ``result`` or ``tick``.
            *args: Its arguments.
        """
        heapq.heappush(self.agenda, (t, next(self._seq), kind, args))

    def feed(self, event: object) -> None:
        """Hand one event to the core, time it, and answer the actions it returns.

        Args:
            event: The event.
        """
        name = type(event).__name__
        before = self.core._choice.evaluations
        t0, c0 = time.perf_counter(), time.thread_time()
        out = self.core.handle(event)
        dt, cpu = time.perf_counter() - t0, time.thread_time() - c0
        self.counts[name] += 1
        self.seconds[name] += dt
        if isinstance(event, TaskSubmitted) and event.task.robot is None:
            self.decisions.append(dt)
            self.decisions_cpu.append(cpu)
            self.evaluations.append(self.core._choice.evaluations - before)
        for action in out:
            if isinstance(action, SendGoal):
                self._tasks.setdefault(
                    action.task,
                    Task(
                        id=action.task, x=action.x, y=action.y, final_heading=action.final_heading
                    ),
                )
                self.at(self.now + ACCEPT_DELAY, "accept", action.robot, action.request_id,
                        action.task)  # fmt: skip
            elif isinstance(action, SetTolerances):  # a traffic hold's tolerances: applied
                self.at(self.now + ACCEPT_DELAY, "tolerances", action.robot, action.request_id)
            elif isinstance(action, TaskEnded):
                if action.inserted:  # a traffic side-step, not one of the tasks
                    self.ended[f"inserted {action.outcome.value}"] += 1
                else:
                    self.ended[action.outcome.value] += 1

    def _accept(self, robot: str, goal_id: str, task_id: str) -> None:
        """Accept a goal; schedule its feedback and its success after the predicted travel."""
        self.feed(GoalAccepted(now=self.now, ros_now=self.now, robot=robot, request_id=goal_id))
        task = self._tasks[task_id]
        start = self._pose[robot]
        duration = travel_time(start, task)
        self._running[robot] = (goal_id, start, task, self.now, duration)
        self.at(self.now + min(FEEDBACK_PERIOD, duration), "feedback", robot, goal_id)
        self.at(self.now + duration, "result", robot, goal_id)

    def _feedback(self, robot: str, goal_id: str) -> None:
        """Feedback on the straight line from the start to the goal; the next one a second on."""
        held = self._running.get(robot)
        if held is None or held[0] != goal_id:
            return
        _, (x0, y0, yaw0), task, t0, duration = held
        f = min(1.0, (self.now - t0) / duration) if duration > 0 else 1.0
        pose = (x0 + f * (task.x - x0), y0 + f * (task.y - y0), yaw0)
        left = math.hypot(task.x - pose[0], task.y - pose[1])
        self.feed(Feedback(now=self.now, ros_now=self.now, robot=robot, goal_id=goal_id,
                           pose=pose, distance_remaining=left))  # fmt: skip
        if self.now + FEEDBACK_PERIOD < t0 + duration:
            self.at(self.now + FEEDBACK_PERIOD, "feedback", robot, goal_id)

    def _result(self, robot: str, goal_id: str) -> None:
        """The goal succeeded: the robot rests on it."""
        _, _, task, _, _ = self._running.pop(robot)
        self._pose[robot] = (task.x, task.y, task.final_heading)
        self.feed(Result(now=self.now, ros_now=self.now, robot=robot, goal_id=goal_id,
                         status=GoalStatus.SUCCEEDED, success=True, total_distance=1.0,
                         elapsed_time=1.0))  # fmt: skip

    def run(self, tasks: list[Task], rate: float) -> None:
        """Submit ``tasks`` at ``rate`` per second and run until every task has ended.

        Args:
            tasks: "Any robot" tasks, in arrival order.
            rate: Arrivals per simulated second.
        """
        for name in self.core.robots:
            self.feed(ServerReady(now=self.now, ros_now=self.now, robot=name))
        start = self.now + 1.5  # the servers have settled
        for k, task in enumerate(tasks):
            self.at(start + k / rate, "submit", task)
        next_tick = self.now + TICK
        total = len(tasks)
        while sum(n for k, n in self.ended.items() if not k.startswith("inserted")) < total:
            if not self.agenda or self.agenda[0][0] >= next_tick:
                self.now = next_tick
                next_tick += TICK
                self.feed(Tick(now=self.now, ros_now=self.now))
                continue
            self.now, _, kind, args = heapq.heappop(self.agenda)
            if kind == "submit":
                self.feed(TaskSubmitted(now=self.now, ros_now=self.now, task=args[0]))
            elif kind == "accept":
                self._accept(*args)
            elif kind == "feedback":
                self._feedback(*args)
            elif kind == "tolerances":
                robot, request_id = args
                self.feed(TolerancesSet(now=self.now, ros_now=self.now, robot=robot,
                                        request_id=request_id, ok=True))  # fmt: skip
            else:
                self._result(*args)


def main() -> int:
    """Run the benchmark and print its table.

    Returns:
        0 when every task succeeded, else 1.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=1000)
    parser.add_argument("--tasks", type=int, default=10_000)
    parser.add_argument("--rate", type=float, default=100.0, help="task arrivals per sim second")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--trace-memory", action="store_true", help="tracemalloc peak (slows the run)"
    )
    parser.add_argument("--traffic", choices=["off", "on"], default="off")
    parser.add_argument("--allocation", choices=["distance", "time"], default="distance")
    parser.add_argument("--bound", choices=["on", "off"], default="on")
    parser.add_argument(
        "--max-evaluations", type=int, help="cap on ETAs per decision (fleet serve: 3)"
    )
    args = parser.parse_args()
    robots = grid(args.robots)
    side = math.ceil(math.sqrt(args.robots)) * SPACING
    rng = random.Random(args.seed)
    tasks = [
        Task(id=f"t{k:05d}", x=rng.uniform(0, side), y=rng.uniform(0, side),
             final_heading=rng.uniform(-math.pi, math.pi))
        for k in range(args.tasks)
    ]  # fmt: skip
    eta = CachedEta() if args.allocation == "time" else None
    if eta is not None:
        eta.warm()  # as fleet serve does at start-up: the ETA tables, not in the first decisions
    load_before = os.getloadavg()
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    if args.trace_memory:
        tracemalloc.start()
    t0 = time.perf_counter()
    fleet = Fleet(
        robots,
        traffic=args.traffic == "on",
        eta=eta,
        bound=args.bound == "on",
        max_evaluations=args.max_evaluations,
    )
    fleet.run(tasks, args.rate)
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] if args.trace_memory else math.nan
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    load_after = os.getloadavg()
    events = sum(fleet.counts.values())
    ms = sorted(d * 1e3 for d in fleet.decisions)
    cpu = sorted(d * 1e3 for d in fleet.decisions_cpu)
    p99 = ms[min(len(ms) - 1, math.ceil(0.99 * len(ms)) - 1)]
    cpu_p99 = cpu[min(len(cpu) - 1, math.ceil(0.99 * len(cpu)) - 1)]
    print(f"dispatch core: {args.robots} robots, {args.tasks} any-robot tasks at {args.rate:g}/s "
          f"(seed {args.seed}, traffic {args.traffic}, allocation {args.allocation}, bound "
          f"{args.bound}, max evaluations {args.max_evaluations}), "
          f"simulated {fleet.now:.0f} s")  # fmt: skip
    print()
    print(
        "| robots | tasks | events | events/s | decision ms (median / p99 / max) "
        "| decision CPU ms (median / p99 / max) | wall s "
        "| ETAs per decision (mean / max) | peak traced MiB | peak RSS MiB (before) "
        "| load avg (before / after) |"
    )
    print("| ---: | ---: | ---: | ---: | --- | --- | ---: | --- | ---: | ---: | --- |")
    trace = "-" if math.isnan(peak) else f"{peak / 2**20:.0f}"
    print(
        f"| {args.robots} | {args.tasks} | {events} | {events / wall:,.0f} | "
        f"{statistics.median(ms):.3f} / {p99:.3f} / {ms[-1]:.3f} | "
        f"{statistics.median(cpu):.3f} / {cpu_p99:.3f} / {cpu[-1]:.3f} | {wall:.1f} | "
        f"{statistics.mean(fleet.evaluations):.1f} / {max(fleet.evaluations)} | {trace} | "
        f"{rss:.0f} ({rss_before:.0f}) | {load_before[0]:.2f} / {load_after[0]:.2f} |"
    )
    print()
    print("| event | count | total s | us per event |")
    print("| --- | ---: | ---: | ---: |")
    for name in sorted(fleet.counts, key=lambda n: -fleet.seconds[n]):
        n, s = fleet.counts[name], fleet.seconds[name]
        print(f"| {name} | {n} | {s:.2f} | {s / n * 1e6:.1f} |")
    if fleet.path_s:
        total = sum(fleet.path_s)
        print()
        rest = (sum(fleet.seconds.values()) - total) / events * 1e6
        print(f"path predictions (controller rollouts, in the events above): {len(fleet.path_s)}, "
              f"{total:.2f} s, {total / len(fleet.path_s) * 1e3:.2f} ms each; events without "
              f"them: {rest:.1f} us on average")  # fmt: skip
    print()
    print("outcomes:", dict(fleet.ended))
    return 0 if fleet.ended.get("succeeded", 0) == args.tasks else 1


if __name__ == "__main__":
    sys.exit(main())
