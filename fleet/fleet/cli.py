"""The ``fleet`` command line: run, serve, submit, cancel, validate, allocate, plot, schema, ...

Exit status of ``fleet run`` / ``fleet runner``: 0 every goal succeeded, 1 the mission failed or was
canceled, 2 invalid mission file or usage (also: more robots than ``--max-robots``), 3 a child
process (sim, servers) died, 4 the wall-clock ``--timeout`` expired, 5 another fleet runs on the ROS
domain (nothing started), 130 interrupted with Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from rich.console import Console

from fleet.contacts import proximity_warnings
from fleet.mission import Mission, MissionError, json_schema, load_mission
from fleet.report import (
    OPEN,
    Report,
    load_report,
    pending_count,
    plan_mission,
    prepare_resume,
    write_report,
)
from fleet.states import MissionState
from fleet.tasklog import LoggedTask, TaskLogError, open_tasks, read_log
from fleet.view import allocation_table, live_table, summary_table
from sim_drake.robot_model import MAX_NAME_LENGTH, NAME_PATTERN, full_name_problem, shown

#: Default number of GP2 server nodes per host process (see the benchmark in fleet/README.md).
SERVERS_PER_PROCESS = 5
EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_CHILD_DIED, EXIT_TIMEOUT, EXIT_INTERRUPTED = (
    0,
    1,
    2,
    3,
    4,
    130,
)
#: Exit status when another fleet runs on the ROS domain (nothing was started).
EXIT_DOMAIN_BUSY = 5
#: Seconds the run waits for the cancels' results after a stop (timeout, Ctrl-C, SIGTERM).
STOP_GRACE_S = 10.0


def _console() -> Console:
    """Return the stdout console.

    Returns:
        A rich console (plain text when stdout is not a terminal).
    """
    return Console(highlight=False, width=None if sys.stdout.isatty() else 160)


#: Fast DDS derives its ports from the domain id; above this it cannot open them (and aborts).
MAX_DOMAIN_ID = 232


def _load_checked(path: str | Path, work_required: bool = True) -> Mission | None:
    """Load a mission; print every problem (or note) as one ``file: field: message`` line.

    The one place the CLI turns a :class:`~fleet.mission.MissionError` into output: problems go to
    stderr, one line each, nothing else (no traceback, no header). ``work_required=False``
    (``fleet serve``) accepts a mission with robots only.

    Returns:
        The mission, or None when it is invalid (the caller exits with ``EXIT_INVALID``).
    """
    try:
        mission = load_mission(path, work_required=work_required)
    except MissionError as exc:
        print(exc, file=sys.stderr)
        return None
    for loc, message in mission.notes:
        print(f"{path}: {loc}: note: {message}", file=sys.stderr)
    return mission


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line, without rcl's ``, at /path/file.c:123`` suffixes."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return re.sub(r", at \S+:\d+", "", text)


def _ros_environment_problem(environ: Mapping[str, str] | None = None) -> str | None:
    """Check the ROS environment variables that would make rclpy fail or abort the process."""
    env = os.environ if environ is None else environ
    domain = env.get("ROS_DOMAIN_ID", "").strip()
    if domain and not (domain.isdigit() and int(domain) <= MAX_DOMAIN_ID):
        return f"ROS_DOMAIN_ID={shown(domain)} is not an integer from 0 to {MAX_DOMAIN_ID}"
    return None


def _start_ros(prog: str) -> tuple[object, object] | str:
    """Initialise rclpy (default context) and create a node for a short-lived CLI command.

    Args:
        prog: Command name, for the node name.

    Returns:
        ``(rclpy module, node)``, or one line saying why ROS could not start (bad
        ``ROS_DOMAIN_ID``, a ``ROS_SECURITY_*`` keystore that is missing or unusable, ...).
    """
    problem = _ros_environment_problem()
    if problem is not None:
        return problem
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation

    try:
        rclpy.init()
        with warnings.catch_warnings():  # rclpy warns while it cleans up a node it failed to make
            warnings.simplefilter("ignore", RuntimeWarning)
            return rclpy, rclpy.create_node(f"fleet_{prog}_{os.getpid()}")
    except rclpy_implementation.RCLError as exc:
        rclpy.try_shutdown()
        return f"cannot start ROS: {_one_line(exc)}"


def _number(
    kind: Callable[[str], float], minimum: float, *, inclusive: bool, what: str
) -> Callable[[str], float]:
    """Build an argparse type for a finite number with a lower bound.

    Args:
        kind: ``float`` or ``int``.
        minimum: The lower bound.
        inclusive: Whether ``minimum`` itself is allowed.
        what: Description for the error message (``a positive number of seconds``).
    """

    def parse(text: str) -> float:
        """Parse and check one value.

        Raises:
            argparse.ArgumentTypeError: When it is not a finite number within the bound.
        """
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if not math.isfinite(value) or value < minimum or (value == minimum and not inclusive):
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}")
        return value

    return parse


_positive_seconds = _number(float, 0.0, inclusive=False, what="a positive number of seconds")
_optional_seconds = _number(
    float, 0.0, inclusive=True, what="a number of seconds >= 0 (0 = no limit)"
)
_positive_factor = _number(float, 0.0, inclusive=False, what="a positive finite factor")
_process_count = _number(int, 0, inclusive=True, what="a whole number >= 0 (0 = automatic)")
_robot_count = _number(int, 0, inclusive=True, what="a whole number >= 0 (0 = no limit)")
_port_floor = _number(int, 0, inclusive=True, what="a TCP port 0-65535 (0 = any free port)")


def _port(text: str) -> int:
    """Argparse type of ``--foxglove``'s port: 0-65535 (0 = any free port)."""
    if _port_floor(text) > 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a TCP port 0-65535 (0 = any free port)")
    return int(text)


def _robot_name(text: str) -> str:
    """Argparse type of a robot name: an identifier, as in mission files.

    Raises:
        argparse.ArgumentTypeError: When it is not an identifier.
    """
    if len(text) > MAX_NAME_LENGTH or not re.fullmatch(NAME_PATTERN, text):
        raise argparse.ArgumentTypeError(
            f"invalid robot name {shown(text)}: a letter, then letters, digits or '_' "
            f"(at most {MAX_NAME_LENGTH})"
        )
    return text


def _runner_node(text: str) -> str:
    """Argparse type of the runner's node name (``/fleet_runner``; relative means under ``/``).

    Raises:
        argparse.ArgumentTypeError: When rclpy would refuse it or its service names.
    """
    name = text if text.startswith("/") else f"/{text}"
    problem = full_name_problem(name)
    if problem is None:
        problem = full_name_problem(f"{name}/cancel_all")
    if problem is None and not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name.rsplit("/", 1)[1]):
        problem = "must end with a node name"
    if problem is not None:
        raise argparse.ArgumentTypeError(f"invalid runner node name {shown(text)}: {problem}")
    return name


def _plan(args: argparse.Namespace, console: Console) -> tuple[Mission, Report, Path, Path] | int:
    """Load and validate the mission, then plan it (or resume its report).

    Outputs go to ``--out`` (default ``out/<mission name>``, or the resumed report's folder); the
    report to ``--report``, else ``<out>/report.json`` (a resume without ``--out`` continues in
    the report it resumes). Nothing is written here: a run refused because another fleet uses the
    domain must not touch that fleet's report.

    Args:
        args: Parsed arguments (mission, resume, out, report).
        console: Where the allocation is printed.

    Returns:
        The mission, the report, its path and the output folder, or an exit status on error.
    """
    mission = _load_checked(args.mission)
    if mission is None:
        return EXIT_INVALID
    if args.resume:
        try:
            report = prepare_resume(load_report(args.resume), args.mission)
        except (OSError, ValueError) as exc:
            print(f"fleet: cannot resume from {args.resume}: {exc}", file=sys.stderr)
            return EXIT_INVALID
        out_dir = Path(args.out) if args.out else Path(args.resume).parent
        path = Path(args.report) if args.report else out_dir / "report.json"
        if not args.out and not args.report:
            path = Path(args.resume)
        done = len(report.goals) - pending_count(report)
        print(f"Resuming {mission.name} from {args.resume}: {done}/{len(report.goals)} goals done")
        if not pending_count(report):
            print(f"fleet: nothing to resume: every goal of {args.resume} ended", file=sys.stderr)
    else:
        out_dir = Path(args.out or Path("out") / mission.name)
        if args.report and not args.out:
            out_dir = Path(args.report).parent
        report, allocation = plan_mission(mission, args.mission)
        path = Path(args.report or out_dir / "report.json")
        if allocation is not None:
            console.print(allocation_table(report, allocation))
    n_goals = len(report.goals)
    print(
        f"Mission {mission.name}: {len(report.robots)} robot(s), {n_goals} goal(s); report {path}"
    )
    return mission, report, path, out_dir


class _Stop(Exception):  # noqa: N818 - a signal, not an error
    """Raised in the main thread by SIGTERM or SIGINT: stop the run (cancel, stop, report)."""


class _StopSignals:
    """SIGINT / SIGTERM handling of ``fleet run``: raise during bring-up, poll while spinning.

    An exception raised by a signal handler while rclpy waits inside its C++ layer can surface as
    another exception type and skip the stop, so while the executor spins the handler only records
    the signal and :meth:`check` raises :class:`_Stop` from plain Python between spin steps.

    Attributes:
        polling: Record signals instead of raising.
        pending: Name of a recorded signal not yet acted on.
    """

    def __init__(self) -> None:
        """Start in raising mode with nothing pending."""
        self.polling = False
        self.pending: str | None = None

    def handle(self, signum: int, _frame: object) -> None:
        """Signal handler for SIGINT and SIGTERM.

        Args:
            signum: The signal.
            _frame: Current frame.

        Raises:
            _Stop: When not polling, to unwind to the run's cleanup.
        """
        name = signal.Signals(signum).name
        if not self.polling:
            raise _Stop(name)
        self.pending = name

    def check(self) -> None:
        """Act on a recorded signal.

        Raises:
            _Stop: When a signal arrived since the last check.
        """
        name, self.pending = self.pending, None
        if name is not None:
            raise _Stop(name)


def _default_discovery() -> None:
    """``fleet run`` keeps DDS discovery on this host unless the user chose a range."""
    if not os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") and not os.environ.get(
        "ROS_LOCALHOST_ONLY"
    ):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def _start_children(bringup: object, args: argparse.Namespace, mission: object) -> None:
    """Start the sim and the GP2 server processes the command asked for (``fleet run`` / serve).

    Args:
        bringup: The command's :class:`fleet.bringup.Bringup`.
        args: ``--no-record``, ``--no-sim``, ``--no-servers``, ``--rtf``, ``--sim-param``,
            ``--server-param``, ``--server-processes``.
        mission: The mission (its robots' namespaces and start poses).
    """
    if not args.no_record:
        bringup.start_recorder([r.namespace for r in mission.robots])
    if not args.no_sim:
        bringup.start_sim(mission, args.real_time_factor, args.sim_param)
    if not args.no_servers:
        namespaces = [r.namespace for r in mission.robots]
        procs = args.server_processes or -(-len(namespaces) // SERVERS_PER_PROCESS)
        bringup.start_servers(namespaces, args.server_param, procs)


def _check_domain(
    args: argparse.Namespace, report: Report, context: object, deadline: float | None, lock: object
) -> int | None:
    """Refuse to start where another fleet runs (see :mod:`fleet.domain`).

    Args:
        args: ``fleet run``'s arguments (``--no-sim``, ``--no-servers``, ``command``).
        report: The plan (its namespaces).
        context: Initialised rclpy context.
        deadline: Monotonic bound of the run, None for none.
        lock: The :class:`fleet.domain.DomainLock` this run holds.

    Returns:
        None to go on, else the exit status.
    """
    from fleet.domain import domain_id, free_domain, look_at_domain

    domain = domain_id()

    def waiting(silent: list[str]) -> None:
        """Tell the user why the start waits."""
        print(
            f"fleet: on ROS domain {domain}, {'; '.join(silent)} did not answer: waiting up to "
            "25 s for stale entries of a process that died to leave the DDS graph",
            file=sys.stderr,
        )

    conflicts, silent = look_at_domain(
        context,
        own_sim=not args.no_sim,
        own_servers=not args.no_servers,
        namespaces=[r.namespace for r in report.robots],
        # We hold this host's lock, so no live `fleet` process here runs a runner on the domain
        # (a stopped one keeps its lock too): a silent runner is a dead one.
        runner_lock_free=lock.held,
        deadline=deadline,
        on_wait=waiting,
    )
    if not conflicts and not silent:
        return None
    what = conflicts or [f"{s} (silent: paused, overloaded or stale)" for s in silent]
    print(
        f"fleet: another fleet is running on ROS domain {domain}: {'; '.join(what)}. Nothing was "
        f"started. Use a free domain, e.g. ROS_DOMAIN_ID={free_domain(domain)} "
        f"fleet {getattr(args, 'command', 'run')} ...",
        file=sys.stderr,
    )
    return EXIT_DOMAIN_BUSY


def _shared_names_message(args: argparse.Namespace, conflicts: list[str]) -> str:
    """The refusal of a run whose own sim or server names another entity shares (after bring-up).

    Args:
        args: The command's arguments (``command``).
        conflicts: What :func:`fleet.domain.own_names_shared` found.

    Returns:
        The message for stderr, with a free domain to use instead.
    """
    from fleet.domain import domain_id, free_domain

    domain = domain_id()
    return (
        f"fleet: another fleet is running on ROS domain {domain}: {'; '.join(conflicts)} (seen "
        "after bring-up). Stopping this run; its goals are left for --resume. Use a free domain, "
        f"e.g. ROS_DOMAIN_ID={free_domain(domain)} fleet {getattr(args, 'command', 'run')} ..."
    )


def _finish_output(
    report: Report,
    report_path: Path,
    plot_path: Path,
    status: int,
    console: Console,
    bag: Path | None = None,
) -> None:
    """Print the summary and draw the plot (paths from the bag when recorded; bounded)."""
    from fleet.bag import SUMMARY_LINE, robot_summary
    from fleet.plot import plot_run

    console.print(summary_table(report))
    png = plot_run(plot_path, report, bag)
    print(f"Report: {report_path}\nPlot:   {png}\nResult: {report.state} (exit {status})")
    if bag is not None and bag.is_file():
        print(f"Bag:    {bag}")
        for row in robot_summary(bag, [(r.name, r.namespace) for r in report.robots]):
            print(SUMMARY_LINE.format(**row))


def _live_view(node: Any, port: int | None) -> Any:
    """Start the Foxglove live view (``--foxglove``) and print its address; None without it.

    A port that cannot be bound is one warning line: the run goes on without the live view.
    """
    from fleet.live import start_live_view

    try:
        live = start_live_view(node, port)
    except RuntimeError as exc:  # FoxgloveError: Failed to bind port ...
        print(f"fleet: warning: --foxglove={port}: {_one_line(exc)}; no live view", file=sys.stderr)
        return None
    if live is not None:
        print(f"Foxglove live view: {live.url} (Foxglove app: open connection)", flush=True)
    return live


def cmd_run(args: argparse.Namespace) -> int:
    """``fleet run`` / ``fleet runner``: bring up (optionally) and run a mission.

    Every phase honours ``--timeout`` (domain check, bring-up, waiting for ``/clock``, the
    mission, the stop): when it expires the robots' goals are canceled (``mission_timeout``),
    the children stopped and the report written. Ctrl-C and SIGTERM do the same with outcome
    ``interrupted`` (sent again by ``--resume``).

    Args:
        args: ``fleet run`` / ``fleet runner``'s arguments (see ``fleet run --help``).

    Returns:
        ``EXIT_OK`` when every goal succeeded; else the stop's ``EXIT_*`` code (``--timeout``,
        interrupt, dead child) or ``EXIT_FAILED``; ``EXIT_INVALID`` or ``EXIT_DOMAIN_BUSY`` when
        nothing was started.
    """
    began = time.monotonic()
    deadline = began + args.timeout if args.timeout and args.timeout > 0 else None
    command = getattr(args, "command", "run")
    if command == "run":
        _default_discovery()
    console = _console()
    planned = _plan(args, console)
    if isinstance(planned, int):
        return planned
    mission, report, report_path, out_dir = planned
    if args.resume and not pending_count(report):
        return EXIT_FAILED if not report.succeeded() else EXIT_OK
    from fleet.rules import capacity_problem, capacity_warning, robot_limit

    brings_up = not args.no_sim or not args.no_servers
    limit = getattr(args, "max_robots", None)
    limit = robot_limit() if limit is None else limit
    if brings_up:
        problem = capacity_problem(len(report.robots), limit, args.real_time_factor)
        if problem:
            print(f"fleet: {problem}", file=sys.stderr)
            return EXIT_INVALID
        warning = capacity_warning(len(report.robots), limit, args.real_time_factor)
        if warning:
            print(f"fleet: warning: {warning}", file=sys.stderr)

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from fleet.bringup import Bringup
    from fleet.domain import domain_id, free_domain, lock_domain, own_names_shared
    from fleet.report import Outcome
    from fleet.runner import MissionRunner

    problem = _ros_environment_problem()
    if problem is not None:
        print(f"fleet {command}: {problem}", file=sys.stderr)
        return EXIT_INVALID
    domain = domain_id()
    lock = lock_domain(domain, {"mission": report.mission, "command": command})
    if not lock.held:
        holder = lock.holder
        print(
            f"fleet: another fleet is running on ROS domain {domain} on this host (pid "
            f"{holder.get('pid', '?')}, mission {holder.get('mission', '?')}). Nothing was "
            "started. Use a free domain, e.g. ROS_DOMAIN_ID="
            f"{free_domain(domain)} fleet {command} ...",
            file=sys.stderr,
        )
        return EXIT_DOMAIN_BUSY
    stop_signals = _StopSignals()
    previous = {
        sig: signal.signal(sig, stop_signals.handle) for sig in (signal.SIGTERM, signal.SIGINT)
    }
    bringup = Bringup(out_dir, append=bool(args.resume))
    status = EXIT_FAILED
    context = Context()
    runner = live_web = None
    state: dict[str, object] = {
        "exit": None, "last": 0.0, "stop_by": None, "dead": [], "own_checked": False
    }

    def interrupted(why: str) -> None:
        """Record an interruption before the mission started (nothing was sent)."""
        state["exit"] = EXIT_INTERRUPTED
        for goal in report.goals:
            if goal.outcome == Outcome.PENDING:
                goal.outcome, goal.message = Outcome.INTERRUPTED, f"{why} before dispatch"
        report.state = MissionState.INTERRUPTED

    try:
        try:
            # No rclpy signal handler: Ctrl-C must raise KeyboardInterrupt here so that the goals
            # are canceled (robots stopped) while the context still works.
            try:
                rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            except rclpy_implementation.RCLError as exc:
                print(f"fleet {command}: cannot start ROS: {_one_line(exc)}", file=sys.stderr)
                return EXIT_INVALID
            refused = _check_domain(args, report, context, deadline, lock)
            if refused is not None:
                status = refused
                return status
            write_report(report, report_path)
            if deadline is None or time.monotonic() < deadline:
                _start_children(bringup, args, mission)
            use_sim_time = not args.no_sim or args.use_sim_time
            runner = MissionRunner(
                report,
                report_path,
                server_timeout=args.server_timeout,
                feedback_timeout=args.feedback_timeout,
                context=context,
                parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)],
            )
        except (KeyboardInterrupt, _Stop) as exc:
            interrupted(type(exc).__name__ if isinstance(exc, KeyboardInterrupt) else str(exc))
            write_report(report, report_path)
            return EXIT_INTERRUPTED
        live_web = _live_view(runner, args.foxglove)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(runner)
        live_view = sys.stdout.isatty() and not args.no_view
        if live_view and not args.verbose:
            runner.get_logger().set_level(LoggingSeverity.WARN)  # keep the live table readable
        runner.start()
        started = time.monotonic()

        def stop_all(outcome: Outcome, reason: str, exit_status: int) -> None:
            """Cancel every robot once with the given outcome.

            Args:
                outcome: Outcome of the canceled and remaining goals.
                reason: Message.
                exit_status: Exit status of the run.
            """
            if state["stop_by"] is None:
                state["stop_by"] = time.monotonic()
                state["exit"] = state["exit"] or exit_status
                runner.cancel_all(outcome, reason)

        def watch() -> None:
            """Per spin step: refresh the view, watch the children, own names and the deadline."""
            now = time.monotonic()
            if not state["own_checked"]:
                # The domain check before bring-up looks for a bounded time; a foreign sim or
                # server it missed on a starved machine shows once the run's own ones are on the
                # graph, before the core's settle time lets the first goal go.
                ready, conflicts = own_names_shared(
                    runner,
                    own_sim=not args.no_sim,
                    own_servers=not args.no_servers,
                    namespaces=[r.namespace for r in report.robots],
                )
                state["own_checked"] = ready
                if ready and conflicts:
                    print(_shared_names_message(args, conflicts), file=sys.stderr)
                    stop_all(Outcome.INTERRUPTED, "another fleet on the domain", EXIT_DOMAIN_BUSY)
            if live is not None and now - state["last"] > 0.25:
                state["last"] = now
                live.update(
                    live_table(runner.snapshot(), f"{report.mission}  {now - started:.0f} s")
                )
            dead = bringup.dead()
            if len(dead) > len(state["dead"]):
                # No cancel here: the runner loses the goals of the dead servers at once and
                # applies each goal's failure policy, exactly as with a remote server crash.
                runner.get_logger().error(f"child process died: {', '.join(dead)}")
                for label, proc in bringup.procs.items():
                    if label in bringup.namespaces and proc.poll() is not None:
                        why = f"server process {label} exited with {proc.returncode}"
                        runner.servers_exited(bringup.namespaces[label], why)
                state["dead"] = dead
                state["exit"] = state["exit"] or EXIT_CHILD_DIED
            if deadline is not None and now > deadline and state["stop_by"] is None:
                runner.get_logger().error(f"mission timeout ({args.timeout:g} s): canceling all")
                stop_all(
                    Outcome.MISSION_TIMEOUT, f"mission timeout ({args.timeout:g} s)", EXIT_TIMEOUT
                )

        def spin(bound: float | None) -> None:
            """Spin until the mission is done, bounded once a stop began.

            Args:
                bound: Extra seconds allowed after a stop (cancel all) began.
            """
            while not runner.done:
                stop_signals.check()
                stop_by = state["stop_by"]
                if stop_by is not None and bound is not None and time.monotonic() > stop_by + bound:
                    runner.get_logger().error(f"goals still open {bound:g} s after the stop")
                    return
                executor.spin_once(timeout_sec=0.1)
                watch()

        live = None
        stop_signals.polling = True
        try:
            if live_view:
                from rich.live import Live

                with Live(console=console, auto_refresh=True, refresh_per_second=4) as live:
                    spin(STOP_GRACE_S)
            else:
                spin(STOP_GRACE_S)
        except (KeyboardInterrupt, _Stop) as exc:
            why = (
                "Ctrl-C" if isinstance(exc, KeyboardInterrupt) or str(exc) == "SIGINT" else str(exc)
            )
            runner.get_logger().warn(f"{why}: canceling every robot's goals")
            state["stop_by"] = None
            stop_all(Outcome.INTERRUPTED, f"interrupted ({why})", EXIT_INTERRUPTED)
            state["exit"] = EXIT_INTERRUPTED
            live = None
            try:
                spin(STOP_GRACE_S)
            except (KeyboardInterrupt, _Stop):
                pass  # a second Ctrl-C: stop waiting for the cancels
        if not runner.done:
            for goal in report.goals:  # bounded wait over: close what is still open
                if goal.outcome in OPEN:
                    goal.outcome = (
                        Outcome.INTERRUPTED
                        if state["exit"] != EXIT_TIMEOUT
                        else Outcome.MISSION_TIMEOUT
                    )
                    goal.message = "still open when the run stopped"
            report.state = (
                MissionState.INTERRUPTED if state["exit"] != EXIT_TIMEOUT else MissionState.TIMEOUT
            )
        write_report(report, report_path)
        status = EXIT_OK if report.succeeded() else state["exit"] or EXIT_FAILED
        executor.shutdown()
    finally:
        for sig in previous:  # a second signal must not cut the stop
            signal.signal(sig, signal.SIG_IGN)
        try:
            if live_web is not None:
                live_web.close()
            if runner is not None:
                runner.destroy_node()
            rclpy.try_shutdown(context=context)
            bringup.stop()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            lock.release()
    plot = Path(args.plot or out_dir / "paths.png")
    _finish_output(report, report_path, plot, status, console, bringup.bag)
    return status


def cmd_serve(args: argparse.Namespace) -> int:
    """``fleet serve MISSION``: keep the fleet up and serve goals until Ctrl-C or SIGTERM.

    Brings up the sim and the servers as ``fleet run`` does (``--no-sim``: attach to servers that
    already run), queues the mission's goals and tasks (or, with ``--resume LOG``, the open tasks
    of a previous session's task log), serves the action servers, and on Ctrl-C / SIGTERM cancels
    every running goal (the GP2 servers command zero), ends every task ``interrupted``, stops the
    children.

    Args:
        args: ``fleet serve``'s arguments.

    Returns:
        ``EXIT_INTERRUPTED`` after a stop by signal; ``EXIT_INVALID`` / ``EXIT_DOMAIN_BUSY`` when
        nothing was started.
    """
    _default_discovery()
    mission = _load_checked(args.mission, work_required=False)
    if mission is None:
        return EXIT_INVALID
    resumed: list[LoggedTask] = []
    if args.resume:
        try:
            events, note = read_log(args.resume)
            resumed = open_tasks(events)
        except (OSError, TaskLogError) as exc:
            print(f"fleet serve: cannot resume from {args.resume}: {exc}", file=sys.stderr)
            return EXIT_INVALID
        if note:
            print(f"fleet serve: note: {note}", file=sys.stderr)
        unknown = sorted({t.robot for t in resumed if t.robot} - {r.name for r in mission.robots})
        if unknown:
            print(
                f"fleet serve: {args.resume}: tasks of robots not in {args.mission}: "
                f"{', '.join(unknown)}",
                file=sys.stderr,
            )
            return EXIT_INVALID
        log_path = Path(args.resume)
        out_dir = Path(args.out) if args.out else log_path.parent
    else:
        out_dir = Path(args.out or Path("out") / mission.name)
        log_path = out_dir / "tasks.jsonl"
        if log_path.exists() and log_path.stat().st_size:
            print(
                f"fleet serve: {log_path} exists: continue it with --resume {log_path}, or "
                "choose another --out",
                file=sys.stderr,
            )
            return EXIT_INVALID
    from fleet.rules import capacity_problem, robot_limit

    if not args.no_sim:
        problem = capacity_problem(len(mission.robots), robot_limit(), args.real_time_factor)
        if problem:
            print(f"fleet serve: {problem}", file=sys.stderr)
            return EXIT_INVALID
    problem = _ros_environment_problem()
    if problem is not None:
        print(f"fleet serve: {problem}", file=sys.stderr)
        return EXIT_INVALID

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from fleet.adapter import RobotSpec
    from fleet.bringup import Bringup
    from fleet.dispatch import DispatchConfig
    from fleet.domain import domain_id, free_domain, lock_domain
    from fleet.eta_cache import CachedEta
    from fleet.serve import ANY_ROBOT_ACTION, ServeNode, mission_tasks, robot_action
    from fleet.tasklog import TaskLog

    domain = domain_id()
    lock = lock_domain(domain, {"mission": mission.name, "command": "serve"})
    if not lock.held:
        print(
            f"fleet serve: another fleet is running on ROS domain {domain} on this host (pid "
            f"{lock.holder.get('pid', '?')}). Nothing was started. Use a free domain, e.g. "
            f"ROS_DOMAIN_ID={free_domain(domain)} fleet serve ...",
            file=sys.stderr,
        )
        return EXIT_DOMAIN_BUSY
    stop_signals = _StopSignals()
    previous = {s: signal.signal(s, stop_signals.handle) for s in (signal.SIGTERM, signal.SIGINT)}
    bringup = Bringup(out_dir, append=bool(args.resume))
    context = Context()
    node = live_web = None
    log = None
    console = _console()
    try:
        try:
            try:
                rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            except rclpy_implementation.RCLError as exc:
                print(f"fleet serve: cannot start ROS: {_one_line(exc)}", file=sys.stderr)
                return EXIT_INVALID
            args.no_servers = args.no_sim
            refused = _check_domain(args, mission, context, None, lock)
            if refused is not None:
                return refused
            _start_children(bringup, args, mission)  # --no-sim: nothing (no_servers follows)
            log = TaskLog(log_path)
            specs = [
                RobotSpec(r.name, r.namespace, (r.start.x, r.start.y, r.start.yaw))
                for r in mission.robots
            ]
            eta = CachedEta()
            node = ServeNode(
                specs,
                log,
                config=DispatchConfig(
                    server_timeout=args.server_timeout,
                    feedback_timeout=args.feedback_timeout,
                    traffic=mission.traffic,
                    traffic_bounds=mission.workspace_bounds,
                ),
                eta=eta,
                on_failure=args.on_failure,
                context=context,
                parameter_overrides=[
                    Parameter("use_sim_time", value=not args.no_sim or args.use_sim_time)
                ],
            )
        except (KeyboardInterrupt, _Stop):
            return EXIT_INTERRUPTED
        if args.resume:
            node.resume(resumed)
            print(f"Resuming {len(resumed)} open task(s) of {log_path}")
        else:
            for task in mission_tasks(mission):
                node.submit_logged(task, "mission", None)
        print(
            f"fleet serve {mission.name}: {len(specs)} robot(s); actions {ANY_ROBOT_ACTION}, "
            f"{robot_action('<robot>')}; task log {log_path}",
            flush=True,
        )
        live_web = _live_view(node, args.foxglove)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        live_view = sys.stdout.isatty() and not args.no_view
        if live_view and not args.verbose:
            node.get_logger().set_level(LoggingSeverity.WARN)
        state: dict[str, Any] = {"last": 0.0, "dead": [], "began": time.monotonic()}

        def watch(live: Any) -> None:
            """Per spin step: refresh the view, lose the robots of a dead server process."""
            now = time.monotonic()
            if live is not None and now - state["last"] > 0.25:
                state["last"] = now
                live.update(
                    live_table(
                        node.snapshot(), f"serve {mission.name}  {now - state['began']:.0f} s"
                    )
                )
            dead = bringup.dead()
            if len(dead) > len(state["dead"]):
                node.get_logger().error(f"child process died: {', '.join(dead)}")
                names = {r.namespace: r.name for r in mission.robots}
                for label, proc in bringup.procs.items():
                    if label in bringup.namespaces and proc.poll() is not None:
                        why = f"server process {label} exited with {proc.returncode}"
                        for ns in bringup.namespaces[label]:
                            node.server_exited(names[ns], why)
                state["dead"] = dead

        def spin(live: Any = None) -> None:
            """Spin until a stop signal (raised as ``_Stop`` by ``check``)."""
            while True:
                stop_signals.check()
                executor.spin_once(timeout_sec=0.1)
                watch(live)

        stop_signals.polling = True
        why = "SIGTERM"
        try:
            if live_view:
                from rich.live import Live

                with Live(console=console, auto_refresh=True, refresh_per_second=4) as live:
                    spin(live)
            else:
                spin()
        except (KeyboardInterrupt, _Stop) as exc:
            why = (
                "Ctrl-C" if isinstance(exc, KeyboardInterrupt) or str(exc) == "SIGINT" else str(exc)
            )
        node.get_logger().warn(f"{why}: canceling every robot's goal and ending every task")
        node.get_logger().info(f"ETA cache: {eta.misses} rollouts, {eta.hits} hits")
        node.close(f"interrupted ({why})")
        bound = time.monotonic() + STOP_GRACE_S
        try:
            # Until every task ended, then a little longer for the execute callbacks to answer.
            settle = None
            while time.monotonic() < bound and (settle is None or time.monotonic() < settle):
                executor.spin_once(timeout_sec=0.1)
                if settle is None and not node.core.open_tasks:
                    settle = time.monotonic() + 0.5
        except (KeyboardInterrupt, _Stop):
            pass  # a second Ctrl-C: stop waiting for the cancels
        executor.shutdown()
        return EXIT_INTERRUPTED
    finally:
        for sig in previous:
            signal.signal(sig, signal.SIG_IGN)
        try:
            if live_web is not None:
                live_web.close()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
            bringup.stop()
            if log is not None:
                log.close()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            lock.release()


def cmd_submit(args: argparse.Namespace) -> int:
    """``fleet submit X Y HEADING [--robot R]``: one goal to a serve session, as the GP2 client.

    Prints the acceptance, the feedback (at most once per second) and the result; Ctrl-C or
    SIGTERM cancels the goal and waits (bounded) for its result.

    Args:
        args: ``x``, ``y``, ``heading`` (m, m, rad, odom frame), ``robot`` (None: any robot),
            ``server_timeout`` (s to wait for the serve session).

    Returns:
        0 when the goal succeeded, 1 otherwise (rejected, aborted, canceled, no server),
        2 when ROS cannot start.
    """
    values = (args.x, args.y, args.heading)
    if not all(math.isfinite(v) for v in values):
        print(f"fleet submit: the goal must be finite, got {values}", file=sys.stderr)
        return EXIT_INVALID
    problem = _ros_environment_problem()
    if problem is not None:
        print(f"fleet submit: {problem}", file=sys.stderr)
        return EXIT_INVALID
    import rclpy
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.signals import SignalHandlerOptions

    from fleet.serve import ANY_ROBOT_ACTION, robot_action
    from group_gp2.controller import format_goal, format_totals
    from group_gp2.navigate_to_goal_client import status_name
    from group_gp2_interfaces.action import NavigateToGoal

    action = robot_action(args.robot) if args.robot else ANY_ROBOT_ACTION
    context = Context()
    try:
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy_implementation.RCLError as exc:
        print(f"fleet submit: cannot start ROS: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INVALID
    stop_signals = _StopSignals()
    stop_signals.polling = True
    previous = {s: signal.signal(s, stop_signals.handle) for s in (signal.SIGTERM, signal.SIGINT)}
    node = rclpy.create_node(f"fleet_submit_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = ActionClient(node, NavigateToGoal, action)

    def spin_until(done: Any, seconds: float) -> bool:
        """Spin until ``done()`` or ``seconds`` pass (signals raise ``_Stop``)."""
        end = time.monotonic() + seconds
        while not done() and time.monotonic() < end:
            stop_signals.check()
            executor.spin_once(timeout_sec=0.1)
        return done()

    handle = None
    try:
        try:
            if not spin_until(client.server_is_ready, args.server_timeout):
                print(
                    f"fleet submit: no action server {action} within {args.server_timeout:g} s "
                    "(is fleet serve running on this ROS domain?)"
                )
                return EXIT_FAILED
            goal = NavigateToGoal.Goal(final_heading=args.heading)
            goal.goal_position.x, goal.goal_position.y = args.x, args.y
            last = [0.0]

            def on_feedback(msg: Any) -> None:
                """Print the feedback at most once per second."""
                if time.monotonic() - last[0] >= 1.0:
                    last[0] = time.monotonic()
                    p = msg.feedback.current_pose.position
                    print(
                        f"feedback: at ({p.x:.2f}, {p.y:.2f}), "
                        f"{msg.feedback.distance_remaining:.2f} m remaining",
                        flush=True,
                    )

            sent = client.send_goal_async(goal, feedback_callback=on_feedback)
            if not spin_until(sent.done, args.server_timeout):
                print(f"fleet submit: no answer from {action} within {args.server_timeout:g} s")
                return EXIT_FAILED
            handle = sent.result()
            if not handle.accepted:
                print(f"Goal rejected by {action}: {format_goal(*values)}")
                return EXIT_FAILED
            print(
                f"Goal accepted by {action}: {format_goal(*values)} "
                f"(id {bytes(handle.goal_id.uuid).hex()})",
                flush=True,
            )
            result = handle.get_result_async()
            spin_until(result.done, math.inf)
        except (KeyboardInterrupt, _Stop):
            if handle is None:
                print("fleet submit: interrupted before the goal was accepted")
                return EXIT_FAILED
            print("Interrupted: canceling the goal", flush=True)
            handle.cancel_goal_async()
            result = handle.get_result_async()
            try:
                spin_until(result.done, STOP_GRACE_S)
            except (KeyboardInterrupt, _Stop):
                pass
            if not result.done():
                print("fleet submit: no result after the cancel")
                return EXIT_FAILED
        response = result.result()
        r = response.result
        print(
            f"Result: {status_name(response.status)}, success={r.success} "
            f"({format_totals(r.total_distance, r.elapsed_time)})"
        )
        ok = response.status == GoalStatus.STATUS_SUCCEEDED and r.success
        return EXIT_OK if ok else EXIT_FAILED
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def cmd_cancel(args: argparse.Namespace) -> int:
    """``fleet cancel ROBOT`` / ``fleet cancel --all``: call the runner's Trigger services.

    Args:
        args: Parsed arguments (``robot`` and ``all`` are mutually exclusive, one is required).

    Returns:
        0 when the runner accepted the cancel, 1 when it had nothing to cancel, 2 when unreachable
        or ROS cannot start.
    """
    service = f"{args.runner}/cancel_all" if args.all else f"{args.runner}/cancel/{args.robot}"
    problem = full_name_problem(service)
    if problem is not None:
        print(f"fleet cancel: invalid service name {shown(service)}: {problem}", file=sys.stderr)
        return EXIT_INVALID
    started = _start_ros("cancel")
    if isinstance(started, str):
        print(f"fleet cancel: {started}", file=sys.stderr)
        return EXIT_INVALID
    rclpy, node = started
    from std_srvs.srv import Trigger

    try:
        client = node.create_client(Trigger, service)
        if not client.wait_for_service(timeout_sec=args.timeout):
            print(f"fleet cancel: service {service} not available (unknown robot or no runner)")
            return EXIT_INVALID
        future = client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
        if not future.done():
            print(f"fleet cancel: no answer from {service} within {args.timeout} s")
            return EXIT_INVALID
        response = future.result()
        print(response.message)
        return EXIT_OK if response.success else EXIT_FAILED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def cmd_validate(args: argparse.Namespace) -> int:
    """``fleet validate FILE...``: check mission files without moving anything.

    Problems go to stderr (one ``file: field: message`` line each), and so do warnings
    (``file: field: warning: message``; goals within a footprint of another robot's start or goal,
    :func:`fleet.contacts.proximity_warnings`), which do not change the exit status; the verdict
    of every valid file goes to stdout.

    Args:
        args: ``missions``: the files to check.

    Returns:
        0 when every file is valid, else 2.
    """
    status = EXIT_OK
    for path in args.missions:
        mission = _load_checked(path)
        if mission is None:
            status = EXIT_INVALID
            continue
        for where, message in proximity_warnings(mission):
            print(f"{path}: {where}: warning: {message}", file=sys.stderr)
        n_goals = sum(len(g) for g in (mission.goals or {}).values()) + len(mission.tasks or [])
        print(f"{path}: OK ({len(mission.robots)} robot(s), {n_goals} goal(s))")
    return status


def cmd_allocate(args: argparse.Namespace) -> int:
    """``fleet allocate FILE``: print the plan (and a pool's allocation) without moving anything.

    Args:
        args: ``mission``: the file to plan.

    Returns:
        ``EXIT_OK``, or ``EXIT_INVALID`` when the mission does not validate.
    """
    mission = _load_checked(args.mission)
    if mission is None:
        return EXIT_INVALID
    report, allocation = plan_mission(mission, args.mission)
    console = _console()
    if allocation is not None:
        console.print(allocation_table(report, allocation))
    for robot in report.robots:
        goals = ", ".join(
            f"({g.x:.2f}, {g.y:.2f}; {g.timeout:.0f} s)" for g in report.robot_goals(robot.name)
        )
        print(f"{robot.name} [{robot.namespace or '/'}]: {goals or '(idle)'}")
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    """``fleet plot REPORT|BAG``: (re)draw the path plot of a report or a bag (``run.mcap``).

    Args:
        args: ``report`` (a report JSON, drawn with the ``run.mcap`` next to it, or a bag) and
            ``output`` (PNG path; default next to the input).

    Returns:
        The exit status: 2 when the input cannot be read or the plot not written.
    """
    from fleet.plot import plot_target

    try:
        print(plot_target(args.report, args.output))
    except (OSError, ValueError) as exc:  # missing, not JSON, not a report (pydantic), no PNG
        what = "bag" if str(args.report).endswith(".mcap") else "report"
        print(f"fleet plot: cannot read {what} {args.report}: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INVALID
    return EXIT_OK


def cmd_schema(args: argparse.Namespace) -> int:
    """``fleet schema``: print or write the mission JSON Schema.

    Args:
        args: ``output``: the file to write, or None for stdout.

    Returns:
        ``EXIT_OK``.
    """
    text = json.dumps(json_schema(), indent=2) + "\n"
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _fleet_options(p: argparse.ArgumentParser) -> None:
    """Options ``fleet run`` / ``fleet runner`` and ``fleet serve`` share (outputs, bring-up)."""
    p.add_argument("--out", help="output folder (default out/<mission name>)")
    p.add_argument(
        "--server-timeout", type=_positive_seconds, default=30.0, help="wait per server (s)"
    )
    p.add_argument(
        "--feedback-timeout",
        type=_positive_seconds,
        default=5.0,
        help="a server that shows no sign of life for this long (s), on the wall clock and "
        "on ROS time, is lost",
    )
    p.add_argument("--no-view", action="store_true", help="no live terminal view")
    p.add_argument(
        "--foxglove",
        nargs="?",
        const=8765,
        type=_port,
        metavar="PORT",
        help="Foxglove WebSocket live view on ws://127.0.0.1:PORT (default 8765; 0 = any free "
        "port): /fleet/markers, /fleet/status, cancel services",
    )
    p.add_argument("--no-record", action="store_true", help="no bag (<out>/run.mcap) of the run")
    p.add_argument("--verbose", action="store_true", help="runner info logs with the view")
    p.add_argument("--use-sim-time", action="store_true", help="runner on /clock")
    p.add_argument(
        "--real-time-factor",
        "--rtf",
        type=_positive_factor,
        default=1.0,
        help="sim speed, > 0 (1 = real time)",
    )
    p.add_argument("--sim-param", action="append", default=[], help="NAME:=VALUE for the sim")
    p.add_argument("--server-param", action="append", default=[], help="NAME=VALUE, servers")
    p.add_argument(
        "--server-processes",
        type=_process_count,
        default=0,
        help=f"server host processes (default: one per {SERVERS_PER_PROCESS} robots)",
    )


def _serve_parsers(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet serve`` and ``fleet submit`` (the serve node is :mod:`fleet.serve`)."""
    p = sub.add_parser(
        "serve",
        help="bring up the fleet and serve /fleet/navigate_to_goal and /fleet/<robot>/"
        "navigate_to_goal until Ctrl-C",
    )
    p.add_argument("mission", help="mission YAML file (robots only is valid)")
    p.add_argument("--resume", metavar="LOG", help="queue again the open tasks of a task log")
    _fleet_options(p)
    p.add_argument(
        "--no-sim", action="store_true", help="start nothing: attach to servers that already run"
    )
    p.add_argument(
        "--on-failure",
        choices=("continue", "reassign"),
        default="continue",
        help="policy of submitted goals that fail (default continue)",
    )
    p.set_defaults(func=cmd_serve)
    p = sub.add_parser("submit", help="send one goal to a running fleet serve")
    for name, what in (("x", "m"), ("y", "m"), ("heading", "rad")):
        p.add_argument(name, type=float, help=f"goal {name} ({what}, odom frame)")
    p.add_argument("--robot", type=_robot_name, help="this robot only (default: any robot)")
    p.add_argument(
        "--server-timeout",
        type=_positive_seconds,
        default=10.0,
        help="seconds to wait for the serve session",
    )
    p.set_defaults(func=cmd_submit)


def _parser() -> argparse.ArgumentParser:
    """Build the argument parser."""
    parser = argparse.ArgumentParser(prog="fleet", description="GP2 fleet mission runner")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("run", "runner"):
        p = sub.add_parser(
            name,
            help="bring up sim + servers and run a mission"
            if name == "run"
            else "run a mission against servers that are already up (launch files)",
        )
        p.add_argument("mission", help="mission YAML file")
        p.add_argument("--resume", metavar="REPORT", help="continue an interrupted run's report")
        p.add_argument("--report", help="report path (default <out>/report.json)")
        p.add_argument("--plot", help="plot path (default <out>/paths.png)")
        p.add_argument(
            "--timeout", type=_optional_seconds, default=0.0, help="wall-clock limit (s), 0 = none"
        )
        _fleet_options(p)
        p.add_argument("--no-sim", action="store_true", default=name == "runner")
        p.add_argument("--no-servers", action="store_true", default=name == "runner")
        p.add_argument(
            "--max-robots",
            type=_robot_count,
            default=None,
            help="most robots a bring-up starts (default 10 per CPU core; 0 = no limit)",
        )
        p.set_defaults(func=cmd_run, **({"no_record": True} if name == "runner" else {}))
    _serve_parsers(sub)
    p = sub.add_parser("cancel", help="cancel one robot or the whole mission")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("robot", nargs="?", type=_robot_name, help="robot name")
    which.add_argument("--all", action="store_true", help="cancel the whole mission")
    p.add_argument(
        "--runner",
        type=_runner_node,
        default="/fleet_runner",
        help="runner node (default /fleet_runner)",
    )
    p.add_argument(
        "--timeout", type=_positive_seconds, default=5.0, help="seconds to wait for the runner"
    )
    p.set_defaults(func=cmd_cancel)
    p = sub.add_parser("validate", help="check mission files")
    p.add_argument("missions", nargs="+")
    p.set_defaults(func=cmd_validate)
    p = sub.add_parser("allocate", help="print a mission's plan / pool allocation")
    p.add_argument("mission")
    p.set_defaults(func=cmd_allocate)
    p = sub.add_parser("plot", help="draw a report's or a bag's (run.mcap) paths")
    p.add_argument("report")
    p.add_argument("-o", "--output")
    p.set_defaults(func=cmd_plot)
    p = sub.add_parser("schema", help="print the mission JSON Schema")
    p.add_argument("-o", "--output")
    p.set_defaults(func=cmd_schema)
    sub.add_parser("servers", help="host GP2 servers: fleet servers NS... (see fleet.servers)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``fleet`` console script.

    Args:
        argv: Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns:
        The subcommand's exit status (``EXIT_*``).
    """
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["servers"]:
        from fleet import servers

        return servers.main(argv[1:])
    args = _parser().parse_args(argv)
    return args.func(args)


def runner_main() -> int:
    """Entry point of ``mission_runner`` (launch files): ``fleet runner`` without ROS arguments.

    Returns:
        The exit status of ``fleet runner``.
    """
    from rclpy.utilities import remove_ros_args

    return main(["runner", *remove_ros_args(sys.argv)[1:]])


if __name__ == "__main__":
    sys.exit(main())
