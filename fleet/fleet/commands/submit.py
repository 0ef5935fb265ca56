"""``fleet submit``: one goal or task to a ``fleet serve`` session.

``fleet submit [X Y HEADING] [--stop X Y H]... [--robot R] [--priority P] [--after T]
[--deadline T]``. A plain ``X Y HEADING`` goes to ``/fleet/navigate_to_goal`` (or
``/fleet/<robot>/...``) as the GP2 client; with ``--stop`` (repeated: the stops, after
``X Y HEADING`` when given), ``--priority``, ``--after`` (earliest start) or ``--deadline`` (sim
seconds since the session started) the task goes to ``/fleet/dispatch_task``.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from typing import Any

from fleet.commands.common import (
    EXIT_FAILED,
    EXIT_INVALID,
    EXIT_OK,
    STOP_GRACE_S,
    Stop,
    StopSignals,
    init_ros,
    ros_environment_problem,
)
from fleet.commands.options import positive_seconds, robot_name


def submit_request(args: argparse.Namespace) -> tuple[dict[str, Any], bool]:
    """The request mapping of ``fleet submit``'s arguments, and which action it needs.

    Args:
        args: ``x``, ``y``, ``heading`` (None when not given), ``stop`` (``[x, y, h]`` lists or
            None), ``robot``, ``priority``, ``after``, ``deadline``.

    Returns:
        The mapping :func:`fleet.core.requests.validate_request` takes, and whether it needs
        ``/fleet/dispatch_task`` (more than the one goal of ``X Y HEADING``).
    """
    stops = [] if args.x is None else [(args.x, args.y, args.heading)]
    stops += [tuple(s) for s in args.stop or []]
    request = {
        "stops": [{"x": x, "y": y, "final_heading": h} for x, y, h in stops],
        "robot": args.robot,
        "priority": args.priority,
        "earliest_start": args.after,
        "deadline": args.deadline,
    }
    dispatch = bool(args.stop) or bool(args.priority) or bool(args.after) or bool(args.deadline)
    return request, dispatch


def cmd_submit(args: argparse.Namespace) -> int:
    """``fleet submit``: one task to a serve session (a plain goal as the GP2 client).

    Prints the acceptance, the feedback (at most once per second) and the result; Ctrl-C or
    SIGTERM cancels the goal and waits (bounded) for its result.

    Args:
        args: ``x``, ``y``, ``heading`` (m, m, rad, odom frame, optional with ``--stop``),
            ``stop`` (further stops), ``robot`` (None: any robot), ``priority``, ``after``,
            ``deadline``, ``server_timeout`` (s to wait for the serve session).

    Returns:
        0 when the task succeeded, 1 otherwise (rejected, aborted, canceled, no server),
        2 when ROS cannot start or the task is invalid.
    """
    from fleet.core.requests import RequestError, RequestLimits, validate_request

    if args.x is not None and (args.y is None or args.heading is None):
        print("fleet submit: give X Y HEADING together (or only --stop)", file=sys.stderr)
        return EXIT_INVALID
    request, dispatch = submit_request(args)
    try:  # the server's own checks, but for the fleet's robots and workspace
        validate_request(request, RequestLimits(robots=None))
    except RequestError as exc:
        print(f"fleet submit: invalid goal: {exc}", file=sys.stderr)
        return EXIT_INVALID
    problem = ros_environment_problem()
    if problem is not None:
        print(f"fleet submit: {problem}", file=sys.stderr)
        return EXIT_INVALID
    import rclpy
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from fleet.ros.serve import ANY_ROBOT_ACTION, DISPATCH_ACTION, robot_action
    from fleet_interfaces.action import DispatchTask
    from fleet_interfaces.msg import Stop as StopMsg
    from group_gp2.log_format import format_goal, format_totals
    from group_gp2.mission_outcome import status_name
    from group_gp2_interfaces.action import NavigateToGoal

    first = request["stops"][0]
    values = (first["x"], first["y"], first["final_heading"])
    if dispatch:
        action, action_type = DISPATCH_ACTION, DispatchTask
        goal: Any = DispatchTask.Goal(
            stops=[StopMsg(**s) for s in request["stops"]],
            robot=args.robot or "",
            priority=args.priority,
            earliest_start=args.after,
            deadline=args.deadline,
        )
        what = f"{len(goal.stops)} stop(s) from {format_goal(*values)}"
    else:
        action = robot_action(args.robot) if args.robot else ANY_ROBOT_ACTION
        action_type = NavigateToGoal
        goal = NavigateToGoal.Goal(final_heading=values[2])
        goal.goal_position.x, goal.goal_position.y = values[0], values[1]
        what = format_goal(*values)
    context = Context()
    if not init_ros(context, "submit"):
        return EXIT_INVALID
    stop_signals = StopSignals()
    stop_signals.polling = True
    previous = {s: signal.signal(s, stop_signals.handle) for s in (signal.SIGTERM, signal.SIGINT)}
    node = rclpy.create_node(f"fleet_submit_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = ActionClient(node, action_type, action)

    def spin_until(done: Any, seconds: float) -> bool:
        """Spin until ``done()`` or ``seconds`` pass (signals raise ``Stop``)."""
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
            last = [0.0]

            def on_feedback(msg: Any) -> None:
                """Print the feedback at most once per second."""
                if time.monotonic() - last[0] >= 1.0:
                    last[0] = time.monotonic()
                    print(feedback_line(msg.feedback), flush=True)

            sent = client.send_goal_async(goal, feedback_callback=on_feedback)
            if not spin_until(sent.done, args.server_timeout):
                print(f"fleet submit: no answer from {action} within {args.server_timeout:g} s")
                return EXIT_FAILED
            handle = sent.result()
            if not handle.accepted:
                print(f"Goal rejected by {action}: {what} (the serve log names the field)")
                return EXIT_FAILED
            print(
                f"Goal accepted by {action}: {what} (id {bytes(handle.goal_id.uuid).hex()})",
                flush=True,
            )
            result = handle.get_result_async()
            spin_until(result.done, math.inf)
        except (KeyboardInterrupt, Stop):
            if handle is None:
                print("fleet submit: interrupted before the goal was accepted")
                return EXIT_FAILED
            print("Interrupted: canceling the goal", flush=True)
            handle.cancel_goal_async()
            result = handle.get_result_async()
            try:
                spin_until(result.done, STOP_GRACE_S)
            except (KeyboardInterrupt, Stop):
                pass
            if not result.done():
                print("fleet submit: no result after the cancel")
                return EXIT_FAILED
        response = result.result()
        r = response.result
        if dispatch:
            totals = format_totals(sum(r.stop_distance), sum(r.stop_elapsed))
            print(
                f"Result: {status_name(response.status)}, success={r.success}, outcome="
                f"{r.outcome} on {r.robot or 'no robot'}: {len(r.stop_distance)}/"
                f"{len(goal.stops)} stops reached ({totals}); {r.message}"
            )
        else:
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


def feedback_line(feedback: Any) -> str:
    """One line of a goal's feedback (NavigateToGoal or DispatchTask).

    Args:
        feedback: The feedback message.

    Returns:
        The pose and the distance remaining, or the task's stop, state, ETA and risk.
    """
    p = feedback.current_pose.position
    if not hasattr(feedback, "stop_index"):
        return f"feedback: at ({p.x:.2f}, {p.y:.2f}), {feedback.distance_remaining:.2f} m remaining"
    risk = ", AT RISK of missing its deadline" if feedback.at_risk else ""
    return (
        f"feedback: {feedback.state} on {feedback.robot}, stop {feedback.stop_index}, at "
        f"({p.x:.2f}, {p.y:.2f}), predicted finish {feedback.eta:.1f} s{risk}"
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet submit`` (a client of :mod:`fleet.ros.serve`'s actions).

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser("submit", help="send one goal or task to a running fleet serve")
    for name, what in (("x", "m"), ("y", "m"), ("heading", "rad")):
        p.add_argument(name, type=float, nargs="?", help=f"goal {name} ({what}, odom frame)")
    p.add_argument(
        "--stop",
        type=float,
        nargs=3,
        action="append",
        metavar=("X", "Y", "H"),
        help="a (further) stop, repeated: stops run in order on one robot (/fleet/dispatch_task)",
    )
    p.add_argument("--robot", type=robot_name, help="this robot only (default: any robot)")
    p.add_argument(
        "--priority", type=int, default=0, help="higher runs first among queued tasks (default 0)"
    )
    times = (
        ("--after", "earliest start: not sent before this sim time (s since the session started)"),
        ("--deadline", "should be done by this sim time (s since the session started; feedback "
         "at_risk when it will be missed)"),
    )  # fmt: skip
    for flag, text in times:
        p.add_argument(flag, type=float, default=0.0, metavar="T", help=text)
    p.add_argument(
        "--server-timeout",
        type=positive_seconds,
        default=10.0,
        help="seconds to wait for the serve session",
    )
    p.set_defaults(func=cmd_submit)
