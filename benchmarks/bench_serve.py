"""Benchmark of `fleet serve`: N robots on the Drake sim fed G client goals to "any robot".

It writes a mission with robots only (N robots on a square grid, the workspace their bounding box
plus a margin) to a temporary folder, starts ``fleet serve`` as a user would (``python -m
fleet.cli serve MISSION --rtf F --out DIR --no-view``) on a ROS domain reserved with
:func:`sim_drake.domain.reserve_domain_id`, localhost discovery, and from this process sends G
seeded random goals (uniform in the workspace, uniform heading) to ``/fleet/navigate_to_goal``,
all at once or at a fixed rate of sim time, then waits (bounded) for every result, stops serve
with SIGINT and reads its task log (``tasks.jsonl``). This process records ``/clock`` with its
wall time, which maps the log's wall stamps to sim time. Printed:

- goals per minute: succeeded goals per minute of wall time and of sim time over the window from
  the first submission to the last end;
- robot utilisation: per robot, the sim time it had a goal running (from each ``sent`` event to
  the task's ``ended`` event) over that window: mean / min / max;
- dispatch gap: sim time between a robot's goal end and its next goal request (median / p90 /
  max) - time a robot with queued work stands idle;
- ETA error: the predicted finish logged at a task's first ``assigned`` event (sim time of the
  assignment plus its ``predicted_finish``, the robot's whole queue) against its ``ended`` event,
  sim time, for the succeeded tasks: median / p90 / max of the absolute error (s) and of the
  error relative to the predicted horizon (from the assignment to the predicted finish), and the
  median signed error (positive: later than predicted), for all tasks, for those assigned to an
  idle robot (the prediction of one goal) and for those queued behind others;
- the real-time factor achieved (sim seconds per wall second over the window), the success
  count, the CPU seconds each process of the fleet used during the window (serve, sim, server
  hosts) and ``/proc/loadavg`` before and after (the machine is shared: the numbers depend on it).

With ``--until placed`` the run stops (SIGINT) once every accepted goal is placed on a robot
(its first ``assigned`` event in the log) instead of waiting for the results, and prints the
burst's figures only: wall s from the first send to the last goal response (accepted or
rejected), the median response latency, wall s from the first send until every accepted goal was
placed, and the longest wait of one goal from its acceptance (logged) to its placement.

Usage (from the repository root, after ``source scripts/env.sh``)::

    python benchmarks/bench_serve.py [--robots 20] [--goals 200] [--rtf 1] [--rate 0]
        [--seed 0] [--timeout 1200] [--keep DIR] [--until done|placed]
"""

from __future__ import annotations

import argparse
import math
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

SPACING = 1.5  # m between robots on the grid
MARGIN = 1.0  # m of workspace around the grid
SETTLE = 5.0  # wall s after every server is on the graph before the first goal


def grid(n: int) -> list[dict[str, Any]]:
    """Mission robot entries of ``n`` robots on a square grid, ``SPACING`` apart, heading 0.

    Args:
        n: Number of robots.

    Returns:
        Robot entries ``robot1``... at ``((i % side) * SPACING, (i // side) * SPACING)``.
    """
    side = math.ceil(math.sqrt(n))
    return [
        {
            "name": f"robot{i + 1}",
            "namespace": f"/robot{i + 1}",
            "start": {"x": (i % side) * SPACING, "y": (i // side) * SPACING, "yaw": 0.0},
        }
        for i in range(n)
    ]


def workspace(robots: list[dict[str, Any]]) -> dict[str, float]:
    """The robots' bounding box plus ``MARGIN`` (m, odom frame): where the goals are drawn.

    Args:
        robots: Entries of :func:`grid`.

    Returns:
        The mission's ``workspace`` mapping.
    """
    xs = [r["start"]["x"] for r in robots]
    ys = [r["start"]["y"] for r in robots]
    return {
        "x_min": min(xs) - MARGIN, "x_max": max(xs) + MARGIN,
        "y_min": min(ys) - MARGIN, "y_max": max(ys) + MARGIN,
    }  # fmt: skip


def random_goals(count: int, area: dict[str, float], seed: int) -> list[tuple[float, float, float]]:
    """Seeded goals uniform in ``area`` with a uniform heading.

    Args:
        count: Number of goals.
        area: Workspace bounds (m).
        seed: Random seed (the same seed gives the same goals).

    Returns:
        ``(x, y, final_heading)`` per goal (m, m, rad in [-pi, pi)).
    """
    rng = random.Random(seed)
    return [
        (
            rng.uniform(area["x_min"], area["x_max"]),
            rng.uniform(area["y_min"], area["y_max"]),
            rng.uniform(-math.pi, math.pi),
        )
        for _ in range(count)
    ]


def _percentiles(values: list[float]) -> tuple[float, float, float]:
    """Median, 90th percentile and maximum (NaN each for no values)."""
    if not values:
        return (math.nan, math.nan, math.nan)
    return (statistics.median(values), float(np.percentile(values, 90)), max(values))


def analyse(
    events: list[dict[str, Any]],
    clock: list[tuple[float, float]],
    starts: dict[str, tuple[float, float, float]],
) -> dict[str, Any]:
    """The benchmark's figures from serve's task log and the recorded ``/clock``.

    Args:
        events: The task log's events (:func:`fleet.core.tasklog.read_log`), each with its ``wall``
            stamp (Unix time of serve's write).
        clock: ``(wall, sim)`` pairs (Unix time when this process got a ``/clock`` message, its
            sim time in s), in order; wall stamps are mapped to sim time by linear interpolation.
        starts: Start pose ``(x, y, yaw)`` per robot of the mission (robots that never ran a
            goal count as 0 % busy); each goal's own prediction starts from the robot's previous
            goal (or this pose), as the core's queue ETA does.

    Returns:
        ``tasks``, ``succeeded``, ``outcomes`` (count per outcome), ``wall_s`` and ``sim_s`` (the
        window from the first ``accepted`` to the last ``ended``), ``rtf``, ``per_min_wall``,
        ``per_min_sim``, ``utilisation`` (fraction per robot), ``gaps`` (s of sim time between an
        end and the robot's next request), ``eta`` (per group ``all`` / ``idle`` / ``queued``:
        the errors in s and relative to the predicted horizon, actual minus predicted finish, so
        positive is late; group ``goal``: each succeeded goal's sent-to-end time against
        :func:`fleet.core.eta.predict` from its start pose, relative to the predicted duration) and
        ``reassigned`` (tasks assigned more than once) and ``accept_s`` (wall s from the first
        to the last ``accepted`` event).

    Raises:
        ValueError: No ``/clock`` was recorded, or the log has no accepted and ended task.
    """
    from fleet.core.eta import predict

    robots = list(starts)
    if len(clock) < 2:
        raise ValueError("no /clock recorded: cannot map the task log to sim time")
    walls, sims = np.array([c[0] for c in clock]), np.array([c[1] for c in clock])

    def sim_at(wall: float) -> float:
        """Sim time at a wall stamp (interpolated, clamped to the recording)."""
        return float(np.interp(wall, walls, sims))

    accepted = [e for e in events if e["event"] == "accepted"]
    ended = {e["task"]: e for e in events if e["event"] == "ended"}
    if not accepted or not ended:
        raise ValueError("the task log has no accepted and ended task")
    t0_wall = min(e["wall"] for e in accepted)
    t1_wall = max(e["wall"] for e in ended.values())
    t0, t1 = sim_at(t0_wall), sim_at(t1_wall)
    busy = dict.fromkeys(robots, 0.0)
    intervals: dict[str, list[tuple[float, float, str]]] = {r: [] for r in robots}
    first_assigned: dict[str, dict[str, Any]] = {}
    assigned_count: dict[str, int] = {}
    sent: dict[str, tuple[str, float]] = {}
    eta: dict[str, tuple[list[float], list[float]]] = {
        g: ([], []) for g in ("all", "idle", "queued", "goal")
    }
    open_on: dict[str, set[str]] = {r: set() for r in robots}  # assigned, not ended (queue depth)
    depth_at: dict[str, int] = {}
    for e in events:
        task, kind = e["task"], e["event"]
        if kind == "assigned":
            assigned_count[task] = assigned_count.get(task, 0) + 1
            if e.get("previous"):
                open_on[e["previous"]].discard(task)
            if task not in first_assigned:
                first_assigned[task] = e
                depth_at[task] = len(open_on[e["robot"]])
            open_on[e["robot"]].add(task)
        elif kind == "sent":
            sent[task] = (e["robot"], sim_at(e["wall"]))
        elif kind == "ended":
            for queue in open_on.values():
                queue.discard(task)
            if task in sent:
                robot, start = sent[task]
                end = sim_at(e["wall"])
                busy[robot] += end - start
                intervals[robot].append((start, end, task))
    goal_of = {e["task"]: (e["x"], e["y"], e["final_heading"]) for e in accepted}
    gaps = []
    for robot, spans in intervals.items():
        spans.sort()
        gaps += [b[0] - a[1] for a, b in zip(spans, spans[1:], strict=False)]
        pose = starts[robot]
        for start, end, task in spans:
            if ended[task]["outcome"] == "succeeded":
                predicted = predict(pose, goal_of[task], keep_samples=False).duration_s
                eta["goal"][0].append(end - start - predicted)
                eta["goal"][1].append((end - start - predicted) / predicted)
            pose = goal_of[task]
    for task, end in ended.items():
        a = first_assigned.get(task)
        if end["outcome"] != "succeeded" or a is None or a.get("predicted_finish") is None:
            continue
        at = sim_at(a["wall"])
        horizon = a["predicted_finish"]
        error = sim_at(end["wall"]) - (at + horizon)
        for group in ("all", "idle" if depth_at[task] == 0 else "queued"):
            eta[group][0].append(error)
            eta[group][1].append(error / horizon if horizon > 0 else math.inf)
    outcomes: dict[str, int] = {}
    for e in ended.values():
        outcomes[e["outcome"]] = outcomes.get(e["outcome"], 0) + 1
    succeeded = outcomes.get("succeeded", 0)
    wall_s, sim_s = t1_wall - t0_wall, t1 - t0
    return {
        "tasks": len(accepted), "succeeded": succeeded, "outcomes": outcomes,
        "wall_s": wall_s, "sim_s": sim_s, "rtf": sim_s / wall_s if wall_s > 0 else math.nan,
        "per_min_wall": 60.0 * succeeded / wall_s if wall_s > 0 else math.nan,
        "per_min_sim": 60.0 * succeeded / sim_s if sim_s > 0 else math.nan,
        "utilisation": {r: busy[r] / sim_s if sim_s > 0 else math.nan for r in robots},
        "gaps": gaps, "eta": eta,
        "reassigned": sum(1 for n in assigned_count.values() if n > 1),
        "accept_s": max(e["wall"] for e in accepted) - t0_wall,
    }  # fmt: skip


def _descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (from ``/proc/<pid>/task/*/children``)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                todo += [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                pass
    return out


def cpu_seconds(root: int) -> dict[str, float]:
    """CPU seconds (user + system) used so far by ``root`` and its descendants, per process.

    Args:
        root: The serve process's pid.

    Returns:
        ``"<pid> <command>"`` -> CPU seconds; processes that exited meanwhile are left out.
    """
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for pid in _descendants(root):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        args = [a.decode(errors="replace") for a in cmd if a]
        # python -m fleet.cli serve / sim_drake.node / fleet.ros.servers: the module names it.
        name = next((a for a in args[1:] if not a.startswith("-")), args[0] if args else "?")
        out[f"{pid} {Path(name).name}"] = (int(fields[11]) + int(fields[12])) / tick
    return out


def _load() -> str:
    """The first three fields of ``/proc/loadavg``."""
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def _run(args: argparse.Namespace, work: Path, domain: int) -> dict[str, Any]:
    """Start serve, submit the goals, wait for the results, stop serve, analyse its task log.

    Args:
        args: Parsed command line.
        work: Folder for the mission, serve's output and its log.
        domain: The reserved ROS domain id.

    Returns:
        :func:`analyse`'s figures plus ``exit`` (serve's exit status), ``submitted``,
        ``rejected``, ``missing`` (results not received within ``--timeout``), ``cpu`` (CPU
        seconds per process during the window) and ``load`` (before, after).
    """
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from devkit.testing.fleet_system_probe import fleet, log_tail
    from devkit.testing.spin import spin_until
    from fleet.core.tasklog import read_log
    from fleet.ros.serve import ANY_ROBOT_ACTION, REQUEST_QUEUE_DEPTH
    from group_gp2_interfaces.action import NavigateToGoal
    from sim_drake import processes

    robots = grid(args.robots)
    area = workspace(robots)
    mission = work / "bench_serve.yaml"
    doc = {"name": "bench_serve", "workspace": area, "robots": robots}
    mission.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    goals = random_goals(args.goals, area, args.seed)
    out, log = work / "out", work / "serve.log"
    out_dir = out
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)

    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_serve_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    clock: list[tuple[float, float]] = []

    def on_clock(msg: Clock) -> None:
        """Record a clock tick with its wall time."""
        clock.append((time.time(), msg.clock.sec + 1e-9 * msg.clock.nanosec))

    node.create_subscription(Clock, "/clock", on_clock, 10)
    # Deep service queues on this side too: 200 answers at once overflow rclpy's default 10.
    deep = QoSProfile(depth=REQUEST_QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    client = ActionClient(
        node, NavigateToGoal, ANY_ROBOT_ACTION,
        goal_service_qos_profile=deep, result_service_qos_profile=deep,
    )  # fmt: skip
    load_before = _load()
    cmd = ["serve", str(mission), "--out", str(out), "--rtf", str(args.rtf), "--no-view"]
    proc = fleet(cmd, env, log)
    result: dict[str, Any] = {"submitted": 0, "rejected": 0, "missing": 0}
    try:
        # Ready as serve's core sees it: its action server, /clock, every robot's GP2 server on
        # the graph, then more than the core's settle time (1 s): its discovery can lag ours.
        # Goals sent earlier wait for the bring-up, which would count as ETA error and idle time.
        statuses = [f"{r['namespace']}/navigate_to_goal/_action/status" for r in robots]
        up = spin_until(
            executor,
            lambda: (
                proc.poll() is not None
                or (
                    client.server_is_ready()
                    and len(clock) > 1
                    and all(node.count_publishers(t) > 0 for t in statuses)
                )
            ),
            args.startup_timeout,
        )
        if not up or proc.poll() is not None:
            raise RuntimeError(
                f"serve did not come up within {args.startup_timeout} s:\n" + log_tail(log)
            )
        spin_until(executor, lambda: False, SETTLE)
        print(f"serve is up; sending {len(goals)} goal(s)", flush=True)
        cpu0 = cpu_seconds(proc.pid)
        sends = []
        answers: list[float] = []  # wall time of each goal response
        latencies: list[float] = []  # wall s from each send to its response
        period = 60.0 / args.rate if args.rate > 0 else 0.0
        first_sim = clock[-1][1]
        first_send = time.time()
        for k, (x, y, h) in enumerate(goals):
            if period:  # the k-th goal goes at first_sim + k * period (sim time)
                spin_until(executor, lambda k=k: clock[-1][1] >= first_sim + k * period, 600)
            goal = NavigateToGoal.Goal(final_heading=h)
            goal.goal_position.x, goal.goal_position.y = x, y
            sent_at = time.time()
            sends.append(client.send_goal_async(goal))
            sends[-1].add_done_callback(
                lambda _f, t=sent_at: (
                    answers.append(time.time()),
                    latencies.append(time.time() - t),
                )
            )
            executor.spin_once(timeout_sec=0.0)
        result["submitted"] = len(sends)
        deadline = time.monotonic() + args.timeout
        while not all(f.done() for f in sends) and time.monotonic() < deadline:
            if proc.poll() is not None:
                break
            spin_until(executor, lambda: all(f.done() for f in sends), 10.0)
            print(f"  {sum(f.done() for f in sends)}/{len(sends)} goals answered", flush=True)
        handles = [f.result() for f in sends if f.done()]
        accepted = [h for h in handles if h.accepted]
        result["rejected"] = len(handles) - len(accepted)
        result["burst"] = {
            "answered_s": max(answers) - first_send if answers else math.nan,
            "latency_s": statistics.median(latencies) if latencies else math.nan,
        }
        if args.until == "placed":
            ids = {bytes(h.goal_id.uuid).hex() for h in accepted}

            def placements() -> dict[str, float]:
                """First ``assigned`` wall stamp per accepted goal."""
                out: dict[str, float] = {}
                for e in (
                    read_log(out_dir / "tasks.jsonl")[0]
                    if (out_dir / "tasks.jsonl").exists()
                    else []
                ):
                    if e["event"] == "assigned" and e["task"] in ids:
                        out.setdefault(e["task"], e["wall"])
                return out

            spin_until(executor, lambda: len(placements()) == len(ids), min(args.timeout, 120))
            placed = placements()
            events = read_log(out_dir / "tasks.jsonl")[0]
            logged = {e["task"]: e["wall"] for e in events if e["event"] == "accepted"}
            result["burst"].update(
                accepted=len(ids),
                placed=len(placed),
                placed_s=max(placed.values()) - first_send if placed else math.nan,
                wait_s=max((placed[t] - logged[t] for t in placed), default=math.nan),
            )
            return result
        futures = [h.get_result_async() for h in accepted]
        done = 0
        while time.monotonic() < deadline and proc.poll() is None:
            now_done = sum(f.done() for f in futures)
            if now_done == len(futures):
                break
            if now_done // 20 != done // 20:
                print(f"  {now_done}/{len(futures)} results, sim {clock[-1][1]:.0f} s", flush=True)
            done = now_done
            spin_until(executor, lambda: False, 1.0)
        result["missing"] = len(futures) - sum(f.done() for f in futures)
        cpu1 = cpu_seconds(proc.pid)
        result["cpu"] = {k: cpu1[k] - cpu0.get(k, 0.0) for k in cpu1}
    finally:
        status = processes.stop(proc, timeout=30.0)[0]
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        result["exit"] = status
        result["load"] = (load_before, _load())
    if args.until == "placed":
        return result
    result["load"] = (load_before, _load())
    events, _note = read_log(out / "tasks.jsonl")
    starts = {r["name"]: (r["start"]["x"], r["start"]["y"], r["start"]["yaw"]) for r in robots}
    result.update(analyse(events, clock, starts))
    return result


def _spread(values: list[float], fmt: str) -> str:
    """``median / p90 / max`` of ``values``, each formatted with ``fmt``."""
    return " / ".join(format(v, fmt) for v in _percentiles(values))


def report(r: dict[str, Any], args: argparse.Namespace) -> str:
    """The printed table of one run.

    Args:
        r: :func:`_run`'s result.
        args: Parsed command line (the run's settings).

    Returns:
        Lines of text (Markdown tables).
    """
    util = list(r["utilisation"].values())
    mode = "all at once" if args.rate <= 0 else f"{args.rate:g} per sim minute"
    lines = [
        f"fleet serve benchmark: {args.robots} robots, {args.goals} goals ({mode}, seed "
        f"{args.seed}), target RTF {args.rtf:g}; serve exit {r['exit']}",
        "",
        "| goals ok | goals/min wall | goals/min sim | utilisation mean / min / max "
        "| achieved RTF | wall s | sim s | load avg (before / after) |",
        "| ---: | ---: | ---: | --- | ---: | ---: | ---: | --- |",
        f"| {r['succeeded']}/{r['submitted']} | {r['per_min_wall']:.1f} | {r['per_min_sim']:.1f} "
        f"| {statistics.mean(util):.2f} / {min(util):.2f} / {max(util):.2f} | {r['rtf']:.2f} "
        f"| {r['wall_s']:.1f} | {r['sim_s']:.1f} | {r['load'][0]} / {r['load'][1]} |",
        "",
        "| ETA error (sim time) | tasks | \\|error\\| s (median / p90 / max) "
        "| \\|error\\| % of horizon or duration (median / p90 / max) | median error s (+ late) |",
        "| --- | ---: | --- | --- | ---: |",
    ]
    groups = (
        ("all", "finish at assignment: all"),
        ("idle", "finish at assignment: to an idle robot"),
        ("queued", "finish at assignment: queued behind others"),
        ("goal", "one goal: sent to end vs its rollout"),
    )
    for group, label in groups:
        errors, rel = r["eta"][group]
        ab, percent = [abs(v) for v in errors], [100 * abs(v) for v in rel]
        bias = statistics.median(errors) if errors else math.nan
        lines.append(
            f"| {label} | {len(ab)} | {_spread(ab, '.2f')} | {_spread(percent, '.1f')} "
            f"| {bias:+.2f} |"
        )
    lines += [
        "",
        f"outcomes {r['outcomes']}, rejected {r['rejected']}, missing results {r['missing']}, "
        f"reassigned {r['reassigned']}; accepting the goals took {r['accept_s']:.1f} wall s "
        f"({1e3 * r['accept_s'] / max(1, r['tasks'] - 1):.0f} ms per goal)",
        f"dispatch gap end -> next request (sim s, median / p90 / max): {_spread(r['gaps'], '.2f')}"
        f" over {len(r['gaps'])} gaps",
        "CPU s during the run: "
        + ", ".join(f"{k} {v:.1f}" for k, v in sorted(r.get("cpu", {}).items())),
    ]
    return "\n".join(lines)


def burst_report(r: dict[str, Any], args: argparse.Namespace) -> str:
    """The printed table of a ``--until placed`` run.

    Args:
        r: :func:`_run`'s result (its ``burst`` figures).
        args: Parsed command line.

    Returns:
        A Markdown table.
    """
    b = r["burst"]
    return "\n".join(
        [
            f"fleet serve burst: {args.robots} robots, {args.goals} goals at once (seed "
            f"{args.seed}), RTF {args.rtf:g}; serve exit {r['exit']}",
            "",
            "| goals | accepted | rejected | all answered s | median answer latency s "
            "| all placed s | longest accept -> place s | load avg (before / after) |",
            "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
            f"| {r['submitted']} | {b.get('accepted', 0)} | {r['rejected']} "
            f"| {b['answered_s']:.2f} | {b['latency_s']:.2f} | {b.get('placed_s', math.nan):.2f} "
            f"| {b.get('wait_s', math.nan):.2f} | {r['load'][0]} / {r['load'][1]} |",
        ]
    )


def main() -> int:
    """Run the benchmark once and print its tables.

    Returns:
        0 when every goal succeeded and serve stopped with its documented exit (130), else 1.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=20, help="robots on the grid (default 20)")
    parser.add_argument("--goals", type=int, default=200, help="goals to submit (default 200)")
    parser.add_argument("--rtf", type=float, default=1.0, help="sim real-time factor (default 1)")
    parser.add_argument(
        "--rate", type=float, default=0.0,
        help="goals per minute of sim time (default 0: all at once)",
    )  # fmt: skip
    parser.add_argument("--seed", type=int, default=0, help="seed of the random goals")
    parser.add_argument(
        "--timeout",
        type=float,
        default=1200.0,
        help="wall s to wait for the goals' answers, and again for their results",
    )
    parser.add_argument(
        "--startup-timeout", type=float, default=120.0, help="wall s for serve to come up"
    )
    parser.add_argument("--domain", type=int, help="ROS domain id (default: a reserved one)")
    parser.add_argument("--keep", help="keep the mission, serve's output and log in this folder")
    parser.add_argument(
        "--until",
        choices=("done", "placed"),
        default="done",
        help="wait for every result (default), or stop once every accepted goal is placed",
    )
    args = parser.parse_args()
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain, lock_fd = (args.domain, None) if args.domain is not None else reserve_domain_id()
    print(f"ROS_DOMAIN_ID={domain}", flush=True)
    try:
        with tempfile.TemporaryDirectory(prefix="bench_serve_") as tmp:
            work = Path(args.keep or tmp)
            work.mkdir(parents=True, exist_ok=True)
            result = _run(args, work, domain)
    finally:
        if lock_fd is not None:
            os.close(lock_fd)
    print()
    if args.until == "placed":
        print(burst_report(result, args))
        b = result["burst"]
        return 0 if b.get("placed") == b.get("accepted") == args.goals else 1
    print(report(result, args))
    ok = result["succeeded"] == args.goals and result["exit"] == 130
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
