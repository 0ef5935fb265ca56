"""Benchmark of the controller-rollout ETA (``fleet.core.eta``) against the Drake sim.

For the GP2 triangle and for N seeded random goals (each set chained from the origin, the way a
robot's queue runs) it prints one row per goal: the predicted duration (``queue_eta``, chained from
the predicted rest poses), the duration on the in-process Drake sim (``devkit.drake_gp2``: the
GP2 control law at 20 Hz on the diagram's odometry, simulation time), the error, the error of a
prediction started from the pose the sim actually started the goal at, and both path lengths.
Then the time one prediction takes (wall clock, this process), which depends on the machine:
the load average is printed with it.

Usage (from the repository root, after ``source scripts/env.sh``)::

    python benchmarks/bench_eta.py [--random 20] [--seed 0] [--hops 0] [--repeat 20]
        [--no-gyro-noise]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from devkit.drake_gp2 import SimulatedGoal, gp2_goals, random_goals, simulate_goals
from fleet.core.eta import Prediction, predict, queue_eta
from sim_drake.diagram import SimConfig
from sim_drake.rosbot import ImuParams

Goal = tuple[float, float, float]


def compare(
    name: str, goals: list[Goal], config: SimConfig
) -> list[tuple[Prediction, Prediction, SimulatedGoal]]:
    """Predict and simulate one chained set of goals and print its table.

    Args:
        name: Label of the set (the first column).
        goals: The goals, chained from the origin.
        config: The simulation's configuration.

    Returns:
        Per goal: the chained prediction, the prediction from the sim's start pose, the sim.
    """
    start = (0.0, 0.0, 0.0)
    chained = queue_eta(start, goals)
    simulated = simulate_goals(start, goals, config=config)
    rows = []
    for index, (p, s) in enumerate(zip(chained, simulated, strict=True)):
        own = predict(s.start_odometry, s.goal, keep_samples=False)
        rows.append((p, own, s))
        x, y, h = s.goal
        print(
            f"| {name} {index + 1} | ({x:.2f}, {y:.2f}, {h:+.2f}) | {p.duration_s:.2f} | "
            f"{s.duration_s:.2f} | {error(p, s):+.2f} | {error(own, s):+.2f} | "
            f"{p.path_length_m:.2f} | {s.odometry_path_m:.2f} |"
        )
    return rows


def error(prediction: Prediction, sim: SimulatedGoal) -> float:
    """Relative error of a predicted duration in percent (``nan`` for a zero-length sim goal).

    Args:
        prediction: The prediction.
        sim: The simulated goal.

    Returns:
        ``100 * (predicted - simulated) / simulated``.
    """
    if sim.duration_s == 0.0:
        return 0.0 if prediction.duration_s == 0.0 else float("nan")
    return 100.0 * (prediction.duration_s - sim.duration_s) / sim.duration_s


def summarise(label: str, rows: list[tuple[Prediction, Prediction, SimulatedGoal]]) -> None:
    """Print the largest and mean errors and the whole queue's error of one set.

    Args:
        label: Name of the set.
        rows: As :func:`compare` returns them.
    """
    chained = [error(p, s) for p, _, s in rows]
    own = [error(o, s) for _, o, s in rows]
    total = 100.0 * (
        sum(p.duration_s for p, _, _ in rows) / sum(s.duration_s for *_, s in rows) - 1
    )
    print(
        f"{label}: {len(rows)} goals, chained error max |{max(map(abs, chained)):.2f}| % "
        f"mean {statistics.fmean(chained):+.2f} %; from the sim's start pose max "
        f"|{max(map(abs, own)):.2f}| % mean {statistics.fmean(own):+.2f} %; "
        f"whole queue {total:+.2f} %; sim not reached: {sum(not s.reached for *_, s in rows)}"
    )


def time_predictions(goals: list[Goal], repeat: int, keep_samples: bool) -> tuple[float, float]:
    """Wall time of one prediction, averaged over the goals of a chained queue.

    Args:
        goals: The goals.
        repeat: How many times the queue is predicted.
        keep_samples: Record the per-tick samples.

    Returns:
        ``(median, best)`` milliseconds per goal over the repeats.
    """
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        queue_eta((0.0, 0.0, 0.0), goals, keep_samples=keep_samples)
        times.append((time.perf_counter() - t0) * 1e3 / len(goals))
    return statistics.median(times), min(times)


def main() -> int:
    """Run the comparison and the timing and print the tables.

    Returns:
        0 when every goal was reached in both the prediction and the sim.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=20, help="random goals (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random goals")
    parser.add_argument(
        "--hops", type=int, default=0, help="also this many short hops (0-0.5 m, turns in place)"
    )
    parser.add_argument("--repeat", type=int, default=20, help="repeats of the timing")
    parser.add_argument(
        "--no-gyro-noise", action="store_true", help="simulate without the gyro's noise and bias"
    )
    args = parser.parse_args()
    load_before = os.getloadavg()
    print(
        "| goal | (x, y, heading) | predicted s | simulated s | error % | from sim start % "
        "| predicted m | simulated m |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    sets = {"triangle": gp2_goals(), "random": random_goals(args.seed, args.random)}
    if args.hops:
        sets["hop"] = random_goals(args.seed, args.hops, hop=0.5)
    t0 = time.perf_counter()
    config = SimConfig(imu=ImuParams(enabled_noise=not args.no_gyro_noise))
    results = {name: compare(name, goals, config) for name, goals in sets.items()}
    sim_wall = time.perf_counter() - t0
    print()
    for name, rows in results.items():
        summarise(name, rows)
    everything = [g for goals in sets.values() for g in goals]
    print()
    print(f"prediction time per goal ({len(everything)} goals, {args.repeat} repeats, wall clock):")
    for keep in (False, True):
        median, best = time_predictions(everything, args.repeat, keep)
        print(f"  keep_samples={keep}: median {median:.2f} ms, best {best:.2f} ms")
    sim_s = sum(s.duration_s for rows in results.values() for *_, s in rows)
    load_after = os.getloadavg()
    print(
        f"Drake sim: {sim_s:.0f} s of sim time in {sim_wall:.1f} s wall. Load average "
        f"{load_before[0]:.2f} before, {load_after[0]:.2f} after, on {os.cpu_count()} CPUs "
        "(shared machine)"
    )
    unreached = sum(not (p.reached and s.reached) for rows in results.values() for p, _, s in rows)
    return 0 if unreached == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
