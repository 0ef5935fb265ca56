"""``fleet run`` / ``fleet runner``: plan (or resume) a mission, bring up, run, report, plot."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from rich.console import Console

from fleet.commands.common import (
    EXIT_CHILD_DIED,
    EXIT_DOMAIN_BUSY,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_INVALID,
    EXIT_OK,
    EXIT_TIMEOUT,
    STOP_GRACE_S,
    Stop,
    StopSignals,
    default_discovery,
    init_ros,
    load_checked,
    ros_environment_problem,
    stdout_console,
)
from fleet.commands.options import fleet_options, optional_seconds, robot_count
from fleet.commands.session import check_domain, start_children, start_foxglove
from fleet.core.mission import Mission
from fleet.core.report import (
    OPEN,
    Report,
    load_report,
    pending_count,
    plan_mission,
    prepare_resume,
    write_report,
)
from fleet.core.states import MissionState
from fleet.outputs.view import allocation_table, live_table, summary_table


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
    mission = load_checked(args.mission)
    if mission is None:
        return EXIT_INVALID
    refused = [(i, t) for i, t in enumerate(mission.tasks or []) if t.dispatch_only]
    for i, task in refused:
        fields = ", ".join(task.dispatch_only)
        print(
            f"{args.mission}: tasks[{i}]: {fields} of task '{task.name}' are run by fleet serve, "
            "not by fleet run (its allocation runs one-stop tasks for any robot)",
            file=sys.stderr,
        )
    if refused:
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


def _shared_names_message(args: argparse.Namespace, conflicts: list[str]) -> str:
    """The refusal of a run whose own sim or server names another entity shares (after bring-up).

    Args:
        args: The command's arguments (``command``).
        conflicts: What :func:`fleet.ros.domain.own_names_shared` found.

    Returns:
        The message for stderr, with a free domain to use instead.
    """
    from fleet.ros.domain import domain_id, free_domain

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
    from fleet.outputs.bag import SUMMARY_LINE, robot_summary
    from fleet.outputs.plot import plot_run

    console.print(summary_table(report))
    png = plot_run(plot_path, report, bag)
    print(f"Report: {report_path}\nPlot:   {png}\nResult: {report.state} (exit {status})")
    if bag is not None and bag.is_file():
        print(f"Bag:    {bag}")
        for row in robot_summary(bag, [(r.name, r.namespace) for r in report.robots]):
            print(SUMMARY_LINE.format(**row))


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
        default_discovery()
    console = stdout_console()
    planned = _plan(args, console)
    if isinstance(planned, int):
        return planned
    mission, report, report_path, out_dir = planned
    if args.resume and not pending_count(report):
        return EXIT_FAILED if not report.succeeded() else EXIT_OK
    from fleet.core.rules import capacity_problem, capacity_warning, robot_limit

    brings_up = not args.no_sim or not args.no_servers
    limit = getattr(args, "max_robots", None)
    limit = robot_limit() if limit is None else limit
    # The robot limit is what the machine carries at real time; lockstep only runs slower.
    if brings_up and args.pacing == "realtime":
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
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter

    from fleet.core.report import Outcome
    from fleet.ros.bringup import Bringup
    from fleet.ros.domain import domain_id, free_domain, lock_domain, own_names_shared
    from fleet.ros.runner import MissionRunner

    problem = ros_environment_problem()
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
    stop_signals = StopSignals()
    previous = {
        sig: signal.signal(sig, stop_signals.handle) for sig in (signal.SIGTERM, signal.SIGINT)
    }
    bringup = Bringup(out_dir, append=bool(args.resume))
    status = EXIT_FAILED
    context = Context()
    runner = live_web = None
    state: dict[str, object] = {
        "exit": None,
        "last": 0.0,
        "stop_by": None,
        "dead": [],
        "own_checked": False,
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
            if not init_ros(context, command):
                return EXIT_INVALID
            # The children start at once and import their libraries while the domain is
            # checked; they join ROS only when it passed (sim_drake.processes, the start gate).
            bringup.gated = True
            start_children(bringup, args, mission)
            refused = check_domain(args, report, context, deadline, lock)
            bringup.open_gates(go=refused is None)
            if refused is not None:
                status = refused
                return status
            write_report(report, report_path)
            use_sim_time = not args.no_sim or args.use_sim_time
            runner = MissionRunner(
                report,
                report_path,
                server_timeout=args.server_timeout,
                feedback_timeout=args.feedback_timeout,
                context=context,
                parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)],
            )
        except (KeyboardInterrupt, Stop) as exc:
            interrupted(type(exc).__name__ if isinstance(exc, KeyboardInterrupt) else str(exc))
            write_report(report, report_path)
            return EXIT_INTERRUPTED
        live_web = start_foxglove(runner, args.foxglove)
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
        except (KeyboardInterrupt, Stop) as exc:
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
            except (KeyboardInterrupt, Stop):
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


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet run`` and ``fleet runner`` (``runner``: servers already up, no bag).

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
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
            "--timeout", type=optional_seconds, default=0.0, help="wall-clock limit (s), 0 = none"
        )
        fleet_options(p)
        p.add_argument("--no-sim", action="store_true", default=name == "runner")
        p.add_argument("--no-servers", action="store_true", default=name == "runner")
        p.add_argument(
            "--max-robots",
            type=robot_count,
            default=None,
            help="most robots a realtime bring-up starts (default 10 per CPU core; 0 = no "
            "limit); lockstep has none",
        )
        p.set_defaults(
            func=cmd_run, pacing="lockstep", **({"no_record": True} if name == "runner" else {})
        )
