"""Fleet benchmark: 1 to 100 robots running one mission together with `fleet run`, per pacing.

For each fleet size and sim pacing it writes a mission (robots on a 1 m grid column, each with two
short goals: ``fleet.outputs.benchmetrics.bench_mission``, lanes far enough apart that traffic
management lets every robot drive at once), runs ``fleet run`` (Drake sim + GP2 server host
processes + recorder + the runner) on a private ROS domain, observes ``/clock`` and every robot's
``cmd_vel`` from this process and samples the CPU time of the ``fleet run`` process tree from
``/proc``.

Pacing (``--pacing``, a row per size and pacing): ``realtime`` is the free-running sim paced to
``--rtf``; ``lockstep`` is the sim waiting at each 50 ms control boundary for every commanding
robot's ``cmd_vel``, paced at most to ``--lockstep-rtf`` (0 = as fast as possible).

The goal window of a row is from the first goal sent to the last goal's result (report
timestamps, wall clock). Columns:

- goals ok, and the row's status (``ok``, ``timeout`` when the row did not finish within its wall
  budget ``--budget``: ``fleet run --timeout`` cancels, and a run still alive after that plus a
  grace is stopped);
- achieved RTF: sim seconds per wall second over the goal window (``/clock`` samples);
- wall/sim: mission wall s per mission sim s (report times): what lockstep at rtf 0 costs;
- control rate per robot: ``cmd_vel`` messages per sim second while its goals ran (target 20 Hz);
- lost control ticks per robot: ``sum(round(gap / 50 ms) - 1)`` over consecutive command stamps
  within each goal (sim time; 0 is the lockstep promise), total and min / median / max. The
  stamps are those in the run's bag (``run.mcap``), merged with those this observer received
  when ``--observe-commands`` is given, so a message one of them dropped under load is not a
  lost tick; ``missed obs/bag`` counts the distinct stamps within goals each did not see
  (non-zero: that source is no witness alone; ``-``: not observed);
- p99 period error per robot: 99th percentile of ``|stamp_k - stamp_{k-1} - 50 ms|`` (sim time)
  over consecutive commands within each goal (the zero command a terminal transition publishes in
  the same tick as the last control command is not counted as a period);
- mission wall time: from the first goal sent to the mission's end;
- CPU share per process kind, as the fraction of one core over the goal window (``utime +
  stime`` of ``/proc/PID/stat``, sampled every 0.2 s and interpolated at the window's ends): the
  sim, all server host processes together and per host (min / median / max), the runner (the
  ``fleet run`` process itself), the recorder, and this benchmark process (the observer: /clock,
  and with ``--observe-commands`` every ``cmd_vel``, load a normal run does not have).

Per-robot numbers are summarised as min / median / max over the robots (``--per-robot`` lists
them all, and every server host). Every number depends on the machine's load: ``os.getloadavg()``
is printed before and after each row and stands in the table; compare rows of one quiet run.

Usage: ``source scripts/env.sh && python benchmarks/bench_fleet.py [--sizes 1 5 10 20 50 100]
[--pacing realtime lockstep] [--rtf 1] [--lockstep-rtf 0] [--budget S]``
"""

from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from fleet.outputs import benchmetrics as bm
from sim_drake import processes

ROOT = Path(__file__).resolve().parents[1]
CLK_TCK = os.sysconf("SC_CLK_TCK")
SAMPLE_PERIOD = 0.2
"""Wall seconds between two CPU samples of the process tree."""
STOP_GRACE = 60.0
"""Wall seconds ``fleet run`` gets after its ``--timeout`` (cancel, stop children, report)."""


def _mission(path: Path, n: int) -> Path:
    """Write the n-robot mission (``benchmetrics.bench_mission``; bench_record.py uses it)."""
    path.write_text(yaml.safe_dump(bm.bench_mission(n), sort_keys=False), encoding="utf-8")
    return path


def _observe(n: int, domain: int, stop: threading.Event, out: dict) -> None:
    """Record /clock (with wall time) and, for ``n`` > 0, every robot's cmd_vel until ``stop``.

    Args:
        n: Number of robots whose commands to observe (0: /clock only; the bag has them).
        domain: ROS domain id.
        stop: Set to end observing.
        out: Filled with ``clock`` [(wall, sim)] and ``cmds`` {ns: [(stamp, v, w)]}.
    """
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_fleet_observer", context=context)
    out["clock"], out["cmds"] = [], {f"/robot{i + 1}": [] for i in range(n)}

    def on_clock(msg: Clock) -> None:
        """Record a clock tick with its wall time."""
        out["clock"].append((time.time(), msg.clock.sec + 1e-9 * msg.clock.nanosec))

    node.create_subscription(Clock, "/clock", on_clock, 10)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)  # 50 s at 20 Hz
    for ns, samples in out["cmds"].items():

        def on_cmd(msg: TwistStamped, samples: list = samples) -> None:
            """Append the command's (stamp, v, w) to this robot's ``samples``."""
            s = msg.header.stamp
            samples.append((s.sec + 1e-9 * s.nanosec, msg.twist.linear.x, msg.twist.angular.z))

        node.create_subscription(TwistStamped, f"{ns}/cmd_vel", on_cmd, qos)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _children(pid: int) -> list[int]:
    """Child pids of ``pid`` (every thread's ``/proc/PID/task/TID/children``; [] once gone)."""
    kids: list[int] = []
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/children", encoding="ascii") as f:
                kids += [int(k) for k in f.read().split()]
    except OSError:
        pass
    return kids


def _label(pid: int) -> str | None:
    """A child's label: its kind, a server host named by its first namespace and robot count."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
    except OSError:
        return None
    kind = bm.process_kind(argv)
    if kind == "servers":
        names = [a for a in argv[argv.index("fleet.ros.servers") + 1 :] if a.startswith("/")]
        return f"servers {names[0] if names else '?'} ({len(names)})"
    return kind


class CpuSampler(threading.Thread):
    """Samples the CPU time of a process tree from ``/proc`` every :data:`SAMPLE_PERIOD`.

    Attributes:
        root: The ``fleet run`` process's pid (label ``runner``).
        series: Per pid, ``[label, [(wall time s, CPU time s)]]``; a grandchild is counted
            under its top-level child's label; this process is ``bench``; a child of another
            kind than sim, servers and recorder is ``other``.
    """

    def __init__(self, root: int) -> None:
        """Prepare sampling (call ``start()``, then ``stop()``).

        Args:
            root: Pid of the process whose tree is sampled.
        """
        super().__init__(daemon=True)
        self.root = root
        self.series: dict[int, list] = {}
        self._labels: dict[int, str] = {root: "runner", os.getpid(): "bench"}
        self._done = threading.Event()

    def _sample(self) -> None:
        """One sample of every process of the tree (labels found once per pid)."""
        todo = [(self.root, "runner"), (os.getpid(), "bench")]
        now = time.time()
        while todo:
            pid, parent = todo.pop()
            if pid not in self._labels:
                # Between fork and exec a child still shows fleet run's command line: keep
                # asking until it shows a known kind.
                label = _label(pid) if parent == "runner" else parent
                if label is None:
                    continue
                if label != "other":
                    self._labels[pid] = label
            else:
                label = self._labels[pid]
            try:
                with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
                    cpu = bm.stat_cpu_ticks(f.read()) / CLK_TCK
            except (OSError, ValueError):
                continue
            entry = self.series.setdefault(pid, [label, []])
            entry[0] = label
            entry[1].append((now, cpu))
            if pid != os.getpid():
                todo += [(k, label) for k in _children(pid)]

    def run(self) -> None:
        """Sample until :meth:`stop`."""
        while not self._done.is_set():
            self._sample()
            self._done.wait(SAMPLE_PERIOD)
        self._sample()

    def stop(self) -> None:
        """Take a last sample and end the thread."""
        self._done.set()
        self.join(5.0)

    def shares(self, t0: float, t1: float) -> dict[str, float]:
        """CPU share (fraction of a core) per label over ``[t0, t1]``, its pids summed.

        Args:
            t0: Window start (Unix time).
            t1: Window end.

        Returns:
            Share per label (``runner``, ``sim``, ``recorder``, ``bench``, ``servers ...``).
        """
        out: dict[str, float] = {}
        for label, samples in self.series.values():
            share = bm.cpu_share(samples, t0, t1)
            if not math.isnan(share):
                out[label] = out.get(label, 0.0) + share
        return out


def _bag_stamps(path: Path, namespaces: list[str]) -> dict[str, list[float]] | None:
    """Every robot's recorded ``cmd_vel`` stamps (s) from the run's bag; None without a bag."""
    from fleet.outputs import bag

    if not path.is_file():
        return None
    topics = {bag.topic(ns, "cmd_vel"): ns for ns in namespaces}
    try:
        msgs = bag.messages(path, topics)
    except Exception as exc:  # noqa: BLE001 - any unreadable bag: go on with the observer alone
        print(f"  bag {path} not readable ({exc}): lost ticks from the observer alone")
        return None
    out: dict[str, list[float]] = {ns: [] for ns in namespaces}
    for m in msgs:
        out[topics[m.topic]].append(bag.stamp(m.msg))
    return out


def _load() -> str:
    """The 1, 5 and 15 minute load averages."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def _run(
    n: int, pacing: str, rtf: float, work: Path, domain: int, args: argparse.Namespace
) -> dict:
    """Run the n-robot mission once and compute the metrics.

    Args:
        n: Number of robots.
        pacing: ``realtime`` or ``lockstep`` (passed as ``--pacing``).
        rtf: ``--rtf`` of fleet run.
        work: Scratch folder.
        domain: ROS domain id.
        args: The benchmark's options (``server_processes``, ``budget``).

    Returns:
        Metrics of the row (keys as the table's columns).
    """
    from fleet.commands.common import EXIT_TIMEOUT
    from fleet.core.report import load_report

    tag = f"{n}_{pacing}"
    mission = _mission(work / f"bench{tag}.yaml", n)
    out_dir = work / f"out{tag}"
    budget = args.budget or 120.0 + 3.0 * n
    row: dict = {"n": n, "pacing": pacing, "rtf_target": rtf, "load0": _load()}
    print(f"  load before: {row['load0']}", flush=True)
    stop, data = threading.Event(), {}
    watched = n if args.observe_commands else 0
    observer = threading.Thread(target=_observe, args=(watched, domain, stop, data), daemon=True)
    observer.start()
    time.sleep(1.0)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "fleet.cli", "run", str(mission), "--out", str(out_dir)]
    cmd += ["--rtf", format(rtf, "g"), "--no-view", "--timeout", format(budget, "g")]
    cmd += ["--server-timeout", "120", "--max-robots", str(n)]
    cmd += ["--server-processes", str(args.server_processes), "--pacing", pacing]
    log = work / f"fleet{tag}.log"
    proc = processes.start(cmd, log, env)
    sampler = CpuSampler(proc.pid)
    sampler.start()
    try:
        code: int | None = proc.wait(timeout=budget + STOP_GRACE)
    except subprocess.TimeoutExpired:
        print(f"  fleet run still alive {STOP_GRACE:g} s after its budget: stopping it", flush=True)
        processes.stop(proc)
        code = None
    sampler.stop()
    stop.set()
    observer.join(10)
    row.update(exit=code, load1=_load())
    print(f"  load after:  {row['load1']}", flush=True)
    row["status"] = (
        "ok" if code == 0 else "timeout" if code in (None, EXIT_TIMEOUT) else f"exit {code}"
    )
    if code != 0:
        tail = log.read_text(encoding="utf-8", errors="replace").splitlines()[-8:]
        print(f"  fleet run {row['status']} (budget {budget:g} s), log {log}:", flush=True)
        for line in tail:
            print(f"    {line}")
    try:
        report = load_report(out_dir / "report.json")
    except (OSError, ValueError) as exc:
        print(f"  no report: {exc}", flush=True)
        return row
    ran = [g for g in report.goals if g.started_at is not None and g.finished_at is not None]
    ok = sum(g.outcome.value == "succeeded" for g in report.goals)
    row["ok"] = f"{ok}/{len(report.goals)}"
    if not ran:
        return row
    t0, t1 = min(g.started_at for g in ran), max(g.finished_at for g in ran)
    s0 = min(g.started_ros for g in ran if g.started_ros is not None)
    s1 = max(g.finished_ros for g in ran if g.finished_ros is not None)
    clock = [(w, s) for w, s in data.get("clock", []) if t0 <= w <= t1]
    row["rtf"] = (
        (clock[-1][1] - clock[0][1]) / (clock[-1][0] - clock[0][0]) if len(clock) > 1 else 0.0
    )
    row["wall"], row["wall_per_sim"] = t1 - t0, (t1 - t0) / (s1 - s0) if s1 > s0 else math.nan
    row["rates"], row["p99"], row["lost"] = {}, {}, {}
    recorded = _bag_stamps(out_dir / "run.mcap", [r.namespace for r in report.robots])
    row["missed"] = [0 if args.observe_commands else None, 0 if recorded is not None else None]
    for rec in report.robots:
        windows = [
            (g.started_ros, g.finished_ros)
            for g in report.robot_goals(rec.name)  # per goal: the server is idle between goals
            if g.started_ros is not None and g.finished_ros is not None
        ]

        def in_goals(stamps: list[float], windows: list = windows) -> list[float]:
            """The stamps within one of the robot's goals."""
            return [s for s in stamps if any(a <= s <= b for a, b in windows)]

        live = in_goals([s for s, _, _ in data.get("cmds", {}).get(rec.namespace, [])])
        bag = in_goals(recorded[rec.namespace]) if recorded is not None else []
        stamps, missed = bm.merged_stamps(live, bag) if watched else bm.merged_stamps(bag)
        if watched:
            row["missed"][0] += missed[0]
        missed = missed if watched else [0, *missed]
        if recorded is not None:
            row["missed"][1] += missed[1]
        periods, active, lost = [], 0.0, 0
        for start, end in windows:
            gaps = bm.goal_periods(stamps, start, end)
            periods.extend(gaps)
            active += float(gaps.sum())
            lost += bm.lost_ticks(gaps)
        row["rates"][rec.name] = len(periods) / active if active else 0.0
        row["p99"][rec.name] = bm.period_error_p99(periods) * 1e3
        row["lost"][rec.name] = lost
    row["cpu"] = sampler.shares(t0, t1)
    row["sim_misses"] = _sim_misses(out_dir / "sim.log")
    return row


def _sim_misses(log: Path) -> str:
    """The sim's last reported count of lockstep misses ("-" when free-running or unknown)."""
    found = (
        re.findall(r"lockstep misses (\d+)", log.read_text(errors="replace"))
        if log.exists()
        else []
    )
    return found[-1] if found else "-"


def _mmm(values: list[float], fmt: str) -> str:
    """``min / median / max`` of ``values`` (NaN skipped), each formatted with ``fmt``."""
    return " / ".join(format(v, fmt) for v in bm.spread(values)) if values else "-"


def _print_tables(results: list[dict], args: argparse.Namespace) -> None:
    """Print the control table and the CPU table of every row."""
    from fleet.commands.common import SERVERS_PER_PROCESS

    hosts = args.server_processes or f"1 per {SERVERS_PER_PROCESS} robots"
    print(
        f"\nfleet benchmark: realtime target RTF {args.rtf:g}, lockstep RTF bound "
        f"{args.lockstep_rtf:g} (0 = as fast as possible), server processes: {hosts}; "
        f"{os.cpu_count()} cores; load = 1/5/15 min averages before -> after the row"
    )
    head = (
        f"{'robots':>6} {'pacing':>8} {'status':>8} {'goals ok':>9} {'RTF':>5} {'wall/sim':>8}"
        f" {'control Hz min/med/max':>23} {'lost ticks sum (min/med/max)':>28}"
        f" {'p99 err ms min/med/max':>23} {'wall s':>7} {'missed obs/bag':>14}"
        f" {'sim misses':>10}  load"
    )
    print(head + "\n" + "-" * len(head))
    for r in results:
        if "rates" not in r:
            print(
                f"{r['n']:>6} {r['pacing']:>8} {r['status']:>8} {r.get('ok', '-'):>9}"
                f"  (no goal ran)  {r['load0']} -> {r['load1']}"
            )
            continue
        rates, p99, lost = list(r["rates"].values()), list(r["p99"].values()), r["lost"].values()
        lost_txt = f"{sum(lost)} ({_mmm(list(lost), '.0f')})"
        missed = "/".join("-" if m is None else str(m) for m in r["missed"])
        print(
            f"{r['n']:>6} {r['pacing']:>8} {r['status']:>8} {r['ok']:>9} {r['rtf']:>5.2f}"
            f" {r['wall_per_sim']:>8.2f} {_mmm(rates, '.2f'):>23} {lost_txt:>28}"
            f" {_mmm(p99, '.1f'):>23} {r['wall']:>7.1f} {missed:>14} {r['sim_misses']:>10}"
            f"  {r['load0']} -> {r['load1']}"
        )
        if args.per_robot:
            for name in r["rates"]:
                print(
                    f"{'':>6} {name:>17} rate {r['rates'][name]:.2f} Hz, lost ticks "
                    f"{r['lost'][name]}, p99 {r['p99'][name]:.1f} ms"
                )
    head = (
        f"\nCPU share over the goal window (fraction of one core)\n{'robots':>6} {'pacing':>8}"
        f" {'sim':>6} {'servers':>8} {'hosts':>5} {'per host min/med/max':>21} {'runner':>7}"
        f" {'recorder':>8} {'bench':>6} {'other':>6} {'total':>6}"
    )
    print(head + "\n" + "-" * len(head.splitlines()[-1]))
    for r in [r for r in results if "cpu" in r]:
        cpu = r["cpu"]
        per_host = {k: v for k, v in cpu.items() if k.startswith("servers")}
        kinds = {k: cpu.get(k, math.nan) for k in ("sim", "runner", "recorder", "bench")}
        print(
            f"{r['n']:>6} {r['pacing']:>8} {kinds['sim']:>6.2f} {sum(per_host.values()):>8.2f}"
            f" {len(per_host):>5} {_mmm(list(per_host.values()), '.2f'):>21}"
            f" {kinds['runner']:>7.2f} {kinds['recorder']:>8.2f} {kinds['bench']:>6.2f}"
            f" {cpu.get('other', 0.0):>6.2f} {sum(cpu.values()):>6.2f}"
        )
        if args.per_robot:
            for label, share in sorted(per_host.items()):
                print(f"{'':>15} {label}: {share:.3f}")


def main() -> int:
    """Run the benchmark and print the tables.

    Returns:
        0 when every row succeeded, else 1.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 5, 10, 20, 50, 100])
    parser.add_argument(
        "--pacing", nargs="+", choices=("realtime", "lockstep"), default=["realtime", "lockstep"]
    )
    parser.add_argument("--rtf", type=float, default=1.0, help="realtime rows' target RTF (> 0)")
    parser.add_argument(
        "--lockstep-rtf", type=float, default=0.0, help="lockstep rows' RTF bound (0 = none)"
    )
    parser.add_argument(
        "--budget", type=float, default=0.0, help="wall s per row (0: 120 + 3 per robot)"
    )
    parser.add_argument(
        "--domain", type=int, help="ROS domain id (default: one reserved like the tests' own)"
    )
    parser.add_argument("--per-robot", action="store_true", help="print every robot's numbers")
    parser.add_argument("--keep", help="keep missions, logs and reports in this folder")
    parser.add_argument(
        "--server-processes", type=int, default=0, help="server hosts (0: fleet run's default)"
    )
    parser.add_argument(
        "--observe-commands",
        action="store_true",
        help="also subscribe every robot's cmd_vel here (a second source for lost ticks; "
        "costs this process ~0.3 core at 20 robots, so by default the bag is the only source)",
    )
    args = parser.parse_args()
    if not args.rtf > 0 or args.lockstep_rtf < 0 or min(args.sizes) < 1 or args.budget < 0:
        parser.error("--rtf must be > 0, --lockstep-rtf and --budget >= 0, --sizes >= 1")
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain, lock_fd = (args.domain, None) if args.domain is not None else reserve_domain_id()
    print(f"ROS_DOMAIN_ID={domain}", flush=True)
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_fleet_") as tmp:
        work = Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        for n in args.sizes:
            for pacing in args.pacing:
                rtf = args.rtf if pacing == "realtime" else args.lockstep_rtf
                print(f"running {n} robot(s), {pacing} pacing, --rtf {rtf:g} ...", flush=True)
                results.append(_run(n, pacing, rtf, work, domain, args))
    if lock_fd is not None:
        os.close(lock_fd)
    _print_tables(results, args)
    return 0 if all(r.get("exit") == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
