"""``fleet serve MISSION``: keep the fleet up and serve goals (node: :mod:`fleet.ros.serve`)."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Any

from fleet.commands.common import (
    EXIT_DOMAIN_BUSY,
    EXIT_INTERRUPTED,
    EXIT_INVALID,
    STOP_GRACE_S,
    Stop,
    StopSignals,
    default_discovery,
    init_ros,
    load_checked,
    ros_environment_problem,
    stdout_console,
)
from fleet.commands.options import fleet_options
from fleet.commands.session import check_domain, start_children, start_foxglove
from fleet.commands.web import WebSession, add_http_options
from fleet.core.tasklog import LoggedTask, TaskLogError, open_tasks, read_log
from fleet.outputs.view import live_table


def cmd_serve(args: argparse.Namespace) -> int:
    """``fleet serve MISSION``: keep the fleet up and serve goals until Ctrl-C or SIGTERM.

    Brings up the sim and the servers as ``fleet run`` does (``--no-sim``: attach to servers that
    already run), queues the mission's goals and tasks (or, with ``--resume LOG``, the open tasks
    of a previous session's task log), serves the action servers, and on Ctrl-C / SIGTERM cancels
    every running goal (the GP2 servers command zero), ends every task ``interrupted``, stops the
    children. ``--http``: the HTTP API and dashboard (:mod:`fleet.commands.web`) run beside the
    node from the start of the serving to after the last task ended.

    Args:
        args: ``fleet serve``'s arguments.

    Returns:
        ``EXIT_INTERRUPTED`` after a stop by signal; ``EXIT_INVALID`` / ``EXIT_DOMAIN_BUSY`` when
        nothing was started.
    """
    default_discovery()
    mission = load_checked(args.mission, work_required=False)
    if mission is None:
        return EXIT_INVALID
    resumed: list[LoggedTask] = []
    events: list[dict[str, Any]] = []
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
    from fleet.core.rules import capacity_problem, robot_limit

    if not args.no_sim and args.pacing == "realtime":
        problem = capacity_problem(len(mission.robots), robot_limit(), args.real_time_factor)
        if problem:
            print(f"fleet serve: {problem}", file=sys.stderr)
            return EXIT_INVALID
    problem = ros_environment_problem()
    if problem is not None:
        print(f"fleet serve: {problem}", file=sys.stderr)
        return EXIT_INVALID

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter

    from fleet.core.dispatch import DispatchConfig
    from fleet.core.eta_cache import CachedEta
    from fleet.core.requests import RequestLimits
    from fleet.core.tasklog import TaskLog
    from fleet.ros.adapter import RobotSpec
    from fleet.ros.bringup import Bringup
    from fleet.ros.domain import domain_id, free_domain, lock_domain
    from fleet.ros.serve import ANY_ROBOT_ACTION, ServeNode, mission_tasks, robot_action

    web = None
    if args.http is not None:
        try:  # the address rules and the port, before anything starts
            web = WebSession(args.http, args.http_token)
        except (ValueError, OSError) as exc:
            print(f"fleet serve: {exc}", file=sys.stderr)
            return EXIT_INVALID
        web.board.seed(events)
    domain = domain_id()
    lock = lock_domain(domain, {"mission": mission.name, "command": "serve"})
    if not lock.held:
        if web is not None:
            web.close()
        print(
            f"fleet serve: another fleet is running on ROS domain {domain} on this host (pid "
            f"{lock.holder.get('pid', '?')}). Nothing was started. Use a free domain, e.g. "
            f"ROS_DOMAIN_ID={free_domain(domain)} fleet serve ...",
            file=sys.stderr,
        )
        return EXIT_DOMAIN_BUSY
    stop_signals = StopSignals()
    previous = {s: signal.signal(s, stop_signals.handle) for s in (signal.SIGTERM, signal.SIGINT)}
    bringup = Bringup(out_dir, append=bool(args.resume))
    context = Context()
    node = live_web = None
    log = None
    console = stdout_console()
    try:
        try:
            if not init_ros(context, "serve"):
                return EXIT_INVALID
            args.no_servers = args.no_sim
            # As in `fleet run`: the children import while the domain is checked (start gate).
            bringup.gated = True
            start_children(bringup, args, mission)  # --no-sim: nothing (no_servers follows)
            refused = check_domain(args, mission, context, None, lock)
            bringup.open_gates(go=refused is None)
            if refused is not None:
                return refused
            log = TaskLog(log_path, on_write=web.on_write if web else None)
            specs = [
                RobotSpec(r.name, r.namespace, (r.start.x, r.start.y, r.start.yaw))
                for r in mission.robots
            ]
            eta = CachedEta()
            eta.warm()  # the table of final turns, before the first goal rather than in it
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
                limits=RequestLimits.from_mission(mission),
                context=context,
                parameter_overrides=[
                    Parameter("use_sim_time", value=not args.no_sim or args.use_sim_time)
                ],
            )
        except (KeyboardInterrupt, Stop):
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
        live_web = start_foxglove(node, args.foxglove)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        if web is not None:
            print(web.start(node, mission), flush=True)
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
            """Spin until a stop signal (raised as ``Stop`` by ``check``)."""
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
        except (KeyboardInterrupt, Stop) as exc:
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
            if web is not None:  # after the ends: the event streams show them
                web.stop(lambda: executor.spin_once(timeout_sec=0.1))
        except (KeyboardInterrupt, Stop):
            pass  # a second Ctrl-C: stop waiting for the cancels
        executor.shutdown()
        return EXIT_INTERRUPTED
    finally:
        for sig in previous:
            signal.signal(sig, signal.SIG_IGN)
        try:
            if web is not None:
                web.close()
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


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet serve`` (the serve node is :mod:`fleet.ros.serve`).

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser(
        "serve",
        help="bring up the fleet and serve /fleet/navigate_to_goal and /fleet/<robot>/"
        "navigate_to_goal until Ctrl-C",
    )
    p.add_argument("mission", help="mission YAML file (robots only is valid)")
    p.add_argument("--resume", metavar="LOG", help="queue again the open tasks of a task log")
    fleet_options(p)
    add_http_options(p)
    p.add_argument(
        "--no-sim", action="store_true", help="start nothing: attach to servers that already run"
    )
    p.add_argument(
        "--on-failure",
        choices=("continue", "reassign"),
        default="continue",
        help="policy of submitted goals that fail (default continue)",
    )
    p.set_defaults(func=cmd_serve, pacing="realtime")
