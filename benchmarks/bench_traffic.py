"""Traffic benchmark: missions through the real ``fleet run`` on the Drake sim, per traffic mode.

Each mission file is run as a temporary copy with ``traffic: spacetime`` (space and time, the
default), ``traffic: zones`` (zone blocking) or ``traffic: off`` (the mission's own file is
never edited), each run on a private ROS domain with ``--no-view --no-record``. The ROS-free
counterpart with lower bounds and waiting times is ``benchmarks/bench_traffic_core.py``. From each
run's ``report.json`` it prints one row:

- goals reached / total: the mission's own goals that ended ``succeeded`` (inserted side-steps are
  not counted);
- collisions: contact starts the sim reported (``report.collisions``);
- min clearance: the smallest clearance between two robots' body boxes the sim reported
  (``report.separation.min_clearance``, <= 0 means touched);
- makespan: sim seconds from the first goal sent to the last goal (own or inserted) ended;
- side-steps: goals the dispatcher inserted (``report.inserted``);
- wall: seconds of the whole ``fleet run`` (bring-up included) and of the mission (the first of
  the mission's own goals sent to the last ended, report wall timestamps); achieved RTF: the sim
  seconds over the wall seconds of that same span (inserted goals have no wall timestamps);
- load: the 1-minute load average when the run started (``/proc/loadavg``; the machine has 2
  cores shared with other work).

Missions with at least ``--large`` robots run at ``--rtf-large`` (the sim of 20 robots does not
hold much more than real time on this machine), the others at ``--rtf``.

Usage: ``source scripts/env.sh && python benchmarks/bench_traffic.py [MISSION ...] [--rtf 4]
[--rtf-large 1] [--traffic spacetime zones off] [--keep DIR]`` (default missions: crossing,
head_on_swap, ring8, random20, pool_traffic; ``antipodalN`` is the antipodal swap of N robots and
``random20sS`` seed S of random20's generator, the instances of
``benchmarks/bench_traffic_core.py``, each written as a mission file).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ["crossing", "head_on_swap", "ring8", "random20", "pool_traffic"]


def _load() -> float:
    """The 1-minute load average."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def _mission_copy(src: Path, traffic: str, work: Path) -> Path:
    """A copy of the mission with ``traffic: <mode>``.

    Args:
        src: Mission file.
        traffic: ``on``, ``zones`` or ``off``.
        work: Scratch folder for the copy.

    Returns:
        The file to run.
    """
    doc = yaml.safe_load(src.read_text(encoding="utf-8"))
    doc["traffic"] = traffic
    path = work / f"{src.stem}_traffic_{traffic}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def _instance_mission(name: str, work: Path) -> Path | None:
    """A mission file of a core-benchmark instance named ``name``, or None for other names.

    ``antipodal<N>`` is the antipodal swap of N robots; ``random20s<S>`` is seed S of random20's
    generator (:func:`devkit.testing.fleet_traffic_instances.random20`, the core benchmark's
    seeded instances).

    Args:
        name: Instance name.
        work: Scratch folder for the file.

    Returns:
        The file, or None when ``name`` names no instance.
    """
    from devkit.testing.fleet_traffic_instances import antipodal, random20

    if name.startswith("antipodal") and name[9:].isdigit():
        inst, timeout = antipodal(int(name[9:])), 300.0
        what = "robots on a circle, each to the opposite point"
    elif name.startswith("random20s") and name[9:].isdigit():
        inst, timeout = random20(int(name[9:])), 180.0
        what = "robots, one seeded random goal each"
    else:
        return None
    doc = {
        "name": name,
        "description": f"{len(inst.robots)} {what}.",
        "defaults": {"timeout": timeout, "on_failure": "continue"},
        "robots": [{"name": r, "namespace": f"/{r}", "start": {"x": x, "y": y, "yaw": yaw}}
                   for r, (x, y, yaw) in inst.robots.items()],
        "goals": {t.robot: [{"x": t.x, "y": t.y, "final_heading": t.final_heading}]
                  for t in inst.tasks},
    }  # fmt: skip
    if inst.bounds is not None:
        x0, x1, y0, y1 = inst.bounds
        doc["workspace"] = {"x_min": x0, "x_max": x1, "y_min": y0, "y_max": y1}
    path = work / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def _run(src: Path, traffic: str, rtf: float, work: Path, domain: int) -> dict:
    """Run one mission with ``fleet run`` and read its report.

    Args:
        src: Mission file.
        traffic: Traffic mode.
        rtf: Target real-time factor.
        work: Scratch folder.
        domain: ROS domain id.

    Returns:
        The row's numbers.
    """
    from fleet.core.report import load_report

    mission = _mission_copy(src, traffic, work)
    tag = f"{src.stem}_{traffic}"
    out = work / tag
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "fleet.cli", "run", str(mission), "--out", str(out),
           "--rtf", str(rtf), "--no-view", "--no-record", "--timeout", "900",
           "--server-timeout", "120"]  # fmt: skip
    load = _load()
    t0 = time.monotonic()
    with open(work / f"{tag}.log", "wb") as log:
        code = subprocess.call(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
    wall = time.monotonic() - t0
    report = load_report(out / "report.json")
    ends = [*report.goals, *report.inserted]
    ros0 = min(g.started_ros for g in ends if g.started_ros is not None)
    ros1 = max(g.finished_ros for g in ends if g.finished_ros is not None)
    own = [g for g in report.goals if g.started_at is not None and g.finished_at is not None]
    wall0, wall1 = min(g.started_at for g in own), max(g.finished_at for g in own)
    own_ros = max(g.finished_ros for g in own) - min(g.started_ros for g in own)
    sep = report.separation
    return {
        "mission": src.stem, "robots": len(report.robots), "traffic": traffic,
        "rtf": rtf, "exit": code, "state": report.state.value,
        "reached": sum(g.outcome.value == "succeeded" for g in report.goals),
        "goals": len(report.goals), "collisions": len(report.collisions),
        "clearance": sep.min_clearance if sep is not None else float("nan"),
        "pair": f"{sep.robot_a}/{sep.robot_b}" if sep is not None else "-",
        "makespan": ros1 - ros0, "sidesteps": len(report.inserted), "wall": wall,
        "mission_wall": wall1 - wall0, "achieved": own_ros / (wall1 - wall0), "load": load,
    }  # fmt: skip


def _table(rows: list[dict]) -> str:
    """The results as a Markdown table.

    Args:
        rows: Rows from :func:`_run`.

    Returns:
        The table text.
    """
    head = ("| mission | robots | traffic | rtf | state | goals reached | collisions | "
            "min clearance m (pair) | makespan sim s | side-steps | wall s (run / mission) | "
            "achieved RTF | load |")  # fmt: skip
    lines = [head, "| --- | ---: | --- | ---: | --- |" + " ---: |" * 8]
    for r in rows:
        lines.append(
            f"| {r['mission']} | {r['robots']} | {r['traffic']} | {r['rtf']:g} | {r['state']} | "
            f"{r['reached']} / {r['goals']} | {r['collisions']} | {r['clearance']:.3f} "
            f"({r['pair']}) | {r['makespan']:.1f} | {r['sidesteps']} | {r['wall']:.0f} / "
            f"{r['mission_wall']:.0f} | {r['achieved']:.2f} | {r['load']:.2f} |"
        )
    return "\n".join(lines)


def main() -> int:
    """Run the benchmark and print the table.

    Returns:
        0 when every run with traffic managed reached every goal without a collision.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("missions", nargs="*", default=DEFAULT, help="names in missions/ or files")
    parser.add_argument("--rtf", type=float, default=4.0, help="target RTF (default 4)")
    parser.add_argument("--rtf-large", type=float, default=1.0, help="RTF of large missions")
    parser.add_argument("--large", type=int, default=10, help="robots of a large mission")
    parser.add_argument("--traffic", nargs="+", choices=["spacetime", "zones", "off"],
                        default=["spacetime", "zones", "off"])
    parser.add_argument("--keep", help="keep mission copies, logs and reports in this folder")
    parser.add_argument("--domain", type=int, help="ROS domain id (default: a reserved one)")
    args = parser.parse_args()
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain, lock_fd = (args.domain, None) if args.domain is not None else reserve_domain_id()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_traffic_") as tmp:
        work = Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        for name in args.missions:
            src = Path(name) if name.endswith(".yaml") else ROOT / "missions" / f"{name}.yaml"
            src = _instance_mission(name, work) or src
            n = len(yaml.safe_load(src.read_text(encoding="utf-8"))["robots"])
            rtf = args.rtf_large if n >= args.large else args.rtf
            for mode in args.traffic:
                print(f"{src.stem}: traffic {mode}, rtf {rtf:g}, load {_load():.2f}", flush=True)
                rows.append(_run(src, mode, rtf, work, domain))
                print(_table(rows[-1:]).splitlines()[-1], flush=True)
    if lock_fd is not None:
        os.close(lock_fd)
    print(f"\ntraffic benchmark (ROS_DOMAIN_ID={domain}, 2 shared cores)\n" + _table(rows))
    on = [r for r in rows if r["traffic"] != "off"]
    return 0 if all(r["reached"] == r["goals"] and r["collisions"] == 0 for r in on) else 1


if __name__ == "__main__":
    sys.exit(main())
