"""Traffic benchmark on the ROS-free core driver: modes spacetime, zones and off side by side.

Each instance runs through :class:`devkit.testing.fleet_traffic_driver.TrafficDrive` (the real
dispatch core; robots drive the controller rollout of every goal the core sends, feedback every
0.2 s, a 0.1 s tick) once per traffic mode. Instances: the missions' own goals (``crossing``,
``head_on_swap``, ``ring8``, ``random20``; ``pool_traffic`` has "any robot" tasks and no fixed lower
bound, so it is left out), antipodal swaps (N robots evenly on a circle, each to the opposite
point; ``pinwheel<N>``: the same swap, each robot by a via point 0.9 m right of the centre with a
1 m tolerance, so that the routes turn round each other; its LB is its own, with the via) and
seeded instances of random20's generator (20 robots on the mission's 2 m grid, one goal
each uniform in [-4.5, 4.5]², at least 0.6 m from other goals and starts).

Columns per mode: goals reached; contacts (two body circles, no margin, closer than 2 x 0.124 m at
a tick); min clearance (smallest centre distance minus 2 x 0.124 m); makespan (sim s from the
first goal sent to the last goal ended); makespan / lower bound (the longest time one robot needs
for its goals alone, same driver); sum of goal times / sum of solo times; total waiting (robot
seconds with an own goal open while not driving); inserted goals (holds and side-steps).

``--split`` adds a second table for the first mode: where the robots' time goes, while a robot has
an own goal open: driving own goals, driving hold goals (and how many), driving side-steps and
detours, standing; for the robot that finishes last, and summed over the fleet (robot seconds,
against the sum of solo times).

Usage: ``source scripts/env.sh && python benchmarks/bench_traffic_core.py [--random 20]
[--antipodal 4 8 12 16 20] [--pinwheel 12] [--modes spacetime zones off] [--split]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import yaml

from devkit.testing.fleet_traffic_driver import BODY
from devkit.testing.fleet_traffic_instances import Instance, antipodal, drive, pinwheel, random20
from fleet.core.dispatch import Task
from fleet.core.dispatch.traffic_gate import HOLD_PREFIX

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ["crossing", "head_on_swap", "ring8", "random20"]


def mission_instance(name: str) -> Instance:
    """A mission file's robots and pinned goals as an instance (no delays).

    Args:
        name: Mission name in missions/.

    Returns:
        The instance.
    """
    doc = yaml.safe_load((ROOT / "missions" / f"{name}.yaml").read_text(encoding="utf-8"))
    robots = {r["name"]: (r["start"]["x"], r["start"]["y"], r["start"].get("yaw", 0.0))
              for r in doc["robots"]}  # fmt: skip
    tasks = [
        Task(id=f"{r}-{i}", x=g["x"], y=g["y"], final_heading=g.get("final_heading", 0.0),
             robot=r, on_failure="continue")
        for r, goals in (doc.get("goals") or {}).items() for i, g in enumerate(goals)
    ]  # fmt: skip
    w = doc.get("workspace")
    bounds = (w["x_min"], w["x_max"], w["y_min"], w["y_max"]) if w else None
    return Instance(robots, tasks, bounds, {}, 0)


def solo_times(inst: Instance) -> dict[str, float]:
    """Each robot's time for its goals alone (the same driver, no other robot).

    Args:
        inst: The instance.

    Returns:
        Seconds per robot with goals.
    """
    out = {}
    for r in inst.robots:
        mine = [t for t in inst.tasks if t.robot == r]
        if mine:
            one = Instance({r: inst.robots[r]}, mine, inst.bounds, {}, 0)
            out[r] = drive(one, "off", delays=False)[1]
    return out


def measure(inst: Instance, mode: str, solo: dict[str, float]) -> dict:
    """One run of an instance in one mode.

    Args:
        inst: The instance.
        mode: Traffic mode.
        solo: Solo times per robot.

    Returns:
        The row's numbers.
    """
    t0 = time.monotonic()
    d, makespan = drive(inst, mode, delays=False)
    ends = {t: e for t, e in d.h.ended.items() if not e.inserted}
    reached = sum(e.outcome.value == "succeeded" for e in ends.values())
    done = {}
    for e in ends.values():
        done[e.robot] = max(done.get(e.robot, 0.0), e.finished_ros - 51.01)
    return {
        "reached": reached, "goals": len(ends), "contacts": d.contacts,
        "clearance": d.min_gap - 2 * BODY, "makespan": makespan,
        "ratio": makespan / max(solo.values()),
        "sum_ratio": sum(done.values()) / sum(solo.values()),
        "waiting": d.waiting, "inserted": sum(e.inserted for e in d.h.ended.values()),
        "wall": time.monotonic() - t0, "split": d.split, "done": done,
        "holds": {r: sum(t.startswith(HOLD_PREFIX) and e.robot == r for t, e in d.h.ended.items())
                  for r in inst.robots},
    }  # fmt: skip


def split_row(name: str, r: dict, solo: dict[str, float]) -> str:
    """The ``--split`` table's row of one run: where the last robot's and the fleet's time went.

    Args:
        name: Instance name.
        r: :func:`measure`'s numbers.
        solo: Solo times per robot.

    Returns:
        The Markdown row.
    """
    last = max(r["done"], key=r["done"].get)
    mine = r["split"].get(last, {})
    fleet: dict[str, float] = {}
    for times in r["split"].values():
        for kind, sec in times.items():
            fleet[kind] = fleet.get(kind, 0.0) + sec

    def cells(t: dict[str, float], holds: int) -> str:
        side = t.get("sidestep", 0.0) + t.get("detour", 0.0)
        return (f"{t.get('own', 0.0):.1f} | {t.get('hold', 0.0):.1f} ({holds}) | {side:.1f} | "
                f"{t.get('stand', 0.0):.1f}")  # fmt: skip

    return (f"| {name} | {last} | {solo[last]:.1f} | {r['done'][last]:.1f} | "
            f"{cells(mine, r['holds'][last])} | {sum(solo.values()):.1f} | "
            f"{cells(fleet, sum(r['holds'].values()))} |")  # fmt: skip


def main() -> int:
    """Run the instances and print the table.

    Returns:
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", default=["spacetime", "zones", "off"])
    parser.add_argument("--missions", nargs="*", default=MISSIONS)
    parser.add_argument("--antipodal", nargs="*", type=int, default=[4, 8, 12, 16, 20])
    parser.add_argument("--pinwheel", nargs="*", type=int, default=[])
    parser.add_argument("--random", type=int, default=20, help="seeded random20 instances")
    parser.add_argument("--split", action="store_true", help="where the time goes (first mode)")
    args = parser.parse_args()
    cases = [(m, mission_instance(m)) for m in args.missions]
    cases += [(f"antipodal{n}", antipodal(n)) for n in args.antipodal]
    cases += [(f"pinwheel{n}", pinwheel(n)) for n in args.pinwheel]
    cases += [(f"random20 seed {s}", random20(s)) for s in range(args.random)]
    head = "| instance | robots | " + " | ".join(
        f"{m}: reached, contacts, clearance m, makespan s, ÷LB, Σ÷Σsolo, waiting s, inserted"
        for m in args.modes) + " |"  # fmt: skip
    print(head)
    print("| --- | ---: |" + " --- |" * len(args.modes))
    splits = []
    for name, inst in cases:
        solo = solo_times(inst)
        cells = []
        for mode in args.modes:
            r = measure(inst, mode, solo)
            if mode == args.modes[0]:
                splits.append(split_row(name, r, solo))
            cells.append(
                f"{r['reached']}/{r['goals']}, {r['contacts']}, {r['clearance']:.2f}, "
                f"{r['makespan']:.1f}, {r['ratio']:.2f}, {r['sum_ratio']:.2f}, "
                f"{r['waiting']:.0f}, {r['inserted']}"
            )
        print(f"| {name} | {len(inst.robots)} | " + " | ".join(cells) + " |", flush=True)
    if args.split:
        print(f"\nWhere the time goes ({args.modes[0]}; s while an own goal is open; hold: "
              "driving hold goals (count); side: side-steps and detours):\n")
        print("| instance | last robot | its solo s | it finished s | own | hold | side | stand "
              "| Σ solo robot-s | fleet own | fleet hold | fleet side | fleet stand |")
        print("| --- | --- |" + " ---: |" * 11)
        print("\n".join(splits))
    return 0


if __name__ == "__main__":
    sys.exit(main())
