"""The ``fleet`` command line: run, cancel, validate, allocate, plot, schema, servers.

Exit status of ``fleet run`` / ``fleet runner``: 0 every goal succeeded, 1 the mission failed or was
canceled, 2 invalid mission file or usage, 3 a child process (sim, servers) died, 4 the wall-clock
``--timeout`` expired, 130 interrupted with Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path

from rich.console import Console

from fleet.mission import (
    MAX_NAME_LENGTH,
    NAME_PATTERN,
    Mission,
    MissionError,
    full_name_problem,
    json_schema,
    load_mission,
    shown,
)
from fleet.report import Report, load_report, plan_mission, prepare_resume, write_report
from fleet.view import allocation_table, live_table, summary_table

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


def _console() -> Console:
    """Return the stdout console.

    Returns:
        A rich console (plain text when stdout is not a terminal).
    """
    return Console(highlight=False, width=None if sys.stdout.isatty() else 160)


#: Fast DDS derives its ports from the domain id; above this it cannot open them (and aborts).
MAX_DOMAIN_ID = 232


def _load_checked(path: str | Path) -> Mission | None:
    """Load a mission; print every problem (or note) as one ``file: field: message`` line.

    The one place the CLI turns a :class:`~fleet.mission.MissionError` into output: problems go to
    stderr, one line each, nothing else (no traceback, no header).

    Args:
        path: The mission file.

    Returns:
        The mission, or None when it is invalid (the caller exits with ``EXIT_INVALID``).
    """
    try:
        mission = load_mission(path)
    except MissionError as exc:
        print(exc, file=sys.stderr)
        return None
    for loc, message in mission.notes:
        print(f"{path}: {loc}: note: {message}", file=sys.stderr)
    return mission


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line, without rcl's ``, at /path/file.c:123`` suffixes.

    Args:
        exc: The exception.

    Returns:
        The cleaned message.
    """
    text = " ".join(str(exc).split()) or type(exc).__name__
    return re.sub(r", at \S+:\d+", "", text)


def _ros_environment_problem(environ: Mapping[str, str] | None = None) -> str | None:
    """Check the ROS environment variables that would make rclpy fail or abort the process.

    Args:
        environ: The environment (default ``os.environ``).

    Returns:
        What is wrong, or None.
    """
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

    Returns:
        The type function.
    """

    def parse(text: str) -> float:
        """Parse and check one value.

        Args:
            text: The argument.

        Returns:
            The value.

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


def _robot_name(text: str) -> str:
    """Argparse type of a robot name: an identifier, as in mission files.

    Args:
        text: The argument.

    Returns:
        The name.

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

    Args:
        text: The argument.

    Returns:
        The absolute node name.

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


def _plan(args: argparse.Namespace, console: Console) -> tuple[Report, Path] | int:
    """Load and validate the mission, then plan it (or resume its report).

    Args:
        args: Parsed arguments (mission, resume, out, report).
        console: Where the allocation is printed.

    Returns:
        The report and its path, or an exit status on error.
    """
    try:
        mission = load_mission(args.mission)
    except MissionError as exc:
        print(f"fleet: invalid mission file\n{exc}", file=sys.stderr)
        return EXIT_INVALID
    out_dir = Path(args.out or Path("out") / mission.name)
    if args.resume:
        try:
            report = prepare_resume(load_report(args.resume), args.mission)
        except (OSError, ValueError) as exc:
            print(f"fleet: cannot resume from {args.resume}: {exc}", file=sys.stderr)
            return EXIT_INVALID
        path = Path(args.report or args.resume)
        done = sum(g.outcome.value != "pending" for g in report.goals)
        print(f"Resuming {mission.name} from {args.resume}: {done}/{len(report.goals)} goals done")
    else:
        report, allocation = plan_mission(mission, args.mission)
        path = Path(args.report or out_dir / "report.json")
        if allocation is not None:
            console.print(allocation_table(report, allocation))
    n_goals = len(report.goals)
    print(
        f"Mission {mission.name}: {len(report.robots)} robot(s), {n_goals} goal(s); report {path}"
    )
    write_report(report, path)
    return report, path


def cmd_run(args: argparse.Namespace) -> int:
    """``fleet run`` / ``fleet runner``: bring up (optionally) and run a mission.

    Args:
        args: Parsed arguments.

    Returns:
        The exit status.
    """
    console = _console()
    planned = _plan(args, console)
    if isinstance(planned, int):
        return planned
    report, report_path = planned
    out_dir = report_path.parent
    mission = load_mission(args.mission)

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from fleet.bringup import Bringup
    from fleet.plot import plot_report
    from fleet.runner import MissionRunner, spin_until_done

    bringup = Bringup(out_dir)
    status = EXIT_FAILED
    context = Context()
    runner = None
    try:
        if not args.no_sim:
            bringup.start_sim(mission, args.real_time_factor, args.sim_param)
        if not args.no_servers:
            namespaces = [r.namespace for r in report.robots]
            procs = args.server_processes or -(-len(namespaces) // SERVERS_PER_PROCESS)
            bringup.start_servers(namespaces, args.server_param, procs)
        # No rclpy signal handler: Ctrl-C must raise KeyboardInterrupt here so that the goals are
        # canceled (robots stopped) while the context still works.
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        use_sim_time = not args.no_sim or args.use_sim_time
        runner = MissionRunner(
            report,
            report_path,
            server_timeout=args.server_timeout,
            feedback_timeout=args.feedback_timeout,
            context=context,
            parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)],
        )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(runner)
        live_view = sys.stdout.isatty() and not args.no_view
        if live_view and not args.verbose:
            runner.get_logger().set_level(LoggingSeverity.WARN)  # keep the live table readable
        runner.start()
        started = time.monotonic()
        deadline = started + args.timeout if args.timeout else None
        state = {"exit": None, "last": 0.0}

        def watch() -> None:
            """Per spin step: refresh the view, watch the children and the deadline."""
            now = time.monotonic()
            if live is not None and now - state["last"] > 0.25:
                state["last"] = now
                live.update(
                    live_table(runner.snapshot(), f"{report.mission}  {now - started:.0f} s")
                )
            if state["exit"] is None and bringup.dead():
                # No cancel here: the runner sees the servers vanish (lost / no_server) and
                # applies each goal's failure policy, exactly as with a remote server crash.
                runner.get_logger().error(f"child process died: {', '.join(bringup.dead())}")
                state["exit"] = EXIT_CHILD_DIED
            if state["exit"] is None and deadline is not None and now > deadline:
                runner.get_logger().error(f"mission timeout ({args.timeout} s): canceling all")
                state["exit"] = EXIT_TIMEOUT
                runner.cancel_all()

        live = None
        try:
            if live_view:
                from rich.live import Live

                with Live(console=console, auto_refresh=True, refresh_per_second=4) as live:
                    spin_until_done(runner, executor, None, watch)
            else:
                spin_until_done(runner, executor, None, watch)
        except KeyboardInterrupt:
            runner.get_logger().warn("Ctrl-C: canceling every robot's goals")
            runner.cancel_all()
            spin_until_done(runner, executor, 8.0)
            state["exit"] = EXIT_INTERRUPTED
            report.state = "interrupted" if not runner.done else report.state
            write_report(report, report_path)
        status = EXIT_OK if report.succeeded() else state["exit"] or EXIT_FAILED
        executor.shutdown()
    finally:
        if runner is not None:
            runner.destroy_node()
        rclpy.try_shutdown(context=context)
        bringup.stop()
    console.print(summary_table(report))
    png = plot_report(report, args.plot or out_dir / "paths.png")
    print(f"Report: {report_path}\nPlot:   {png}\nResult: {report.state} (exit {status})")
    return status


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

    Problems go to stderr (one ``file: field: message`` line each), the verdict of every valid
    file to stdout.

    Args:
        args: Parsed arguments.

    Returns:
        0 when every file is valid, else 2.
    """
    status = EXIT_OK
    for path in args.missions:
        mission = _load_checked(path)
        if mission is None:
            status = EXIT_INVALID
            continue
        n_goals = sum(len(g) for g in (mission.goals or {}).values()) + len(mission.tasks or [])
        print(f"{path}: OK ({len(mission.robots)} robot(s), {n_goals} goal(s))")
    return status


def cmd_allocate(args: argparse.Namespace) -> int:
    """``fleet allocate FILE``: print the plan (and a pool's allocation) without moving anything.

    Args:
        args: Parsed arguments.

    Returns:
        The exit status.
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
    """``fleet plot REPORT``: (re)draw the path plot of a report.

    Args:
        args: Parsed arguments.

    Returns:
        The exit status: 2 when the report cannot be read or the plot not written.
    """
    from fleet.plot import plot_report

    try:
        report = load_report(args.report)
    except (OSError, ValueError) as exc:  # missing, not JSON, not a report (pydantic)
        print(f"fleet plot: cannot read report {args.report}: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INVALID
    out = args.output or Path(args.report).with_suffix(".png")
    try:
        print(plot_report(report, out))
    except OSError as exc:
        print(f"fleet plot: cannot write {out}: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INVALID
    return EXIT_OK


def cmd_schema(args: argparse.Namespace) -> int:
    """``fleet schema``: print or write the mission JSON Schema.

    Args:
        args: Parsed arguments.

    Returns:
        The exit status.
    """
    text = json.dumps(json_schema(), indent=2) + "\n"
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _parser() -> argparse.ArgumentParser:
    """Build the argument parser.

    Returns:
        The parser.
    """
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
        p.add_argument("--out", help="output folder (default out/<mission name>)")
        p.add_argument("--report", help="report path (default <out>/report.json)")
        p.add_argument("--plot", help="plot path (default <out>/paths.png)")
        p.add_argument(
            "--timeout", type=_optional_seconds, default=0.0, help="wall-clock limit (s), 0 = none"
        )
        p.add_argument(
            "--server-timeout", type=_positive_seconds, default=30.0, help="wait per server (s)"
        )
        p.add_argument(
            "--feedback-timeout",
            type=_positive_seconds,
            default=20.0,
            help="silent server is lost after (s)",
        )
        p.add_argument("--no-view", action="store_true", help="no live terminal view")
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
        p.add_argument("--no-sim", action="store_true", default=name == "runner")
        p.add_argument("--no-servers", action="store_true", default=name == "runner")
        p.set_defaults(func=cmd_run)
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
    p = sub.add_parser("plot", help="draw a report's paths")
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
        The exit status.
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
        The exit status.
    """
    from rclpy.utilities import remove_ros_args

    return main(["runner", *remove_ros_args(sys.argv)[1:]])


if __name__ == "__main__":
    sys.exit(main())
