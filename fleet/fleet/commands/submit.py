"""``fleet submit X Y HEADING [--robot R]``: one goal to a ``fleet serve`` session."""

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
    from fleet.core.requests import RequestError, RequestLimits, one_stop, validate_request

    values = (args.x, args.y, args.heading)
    try:  # the server's own checks, but for the fleet's robots and workspace
        validate_request(one_stop(*values, args.robot), RequestLimits(robots=None))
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

    from fleet.ros.serve import ANY_ROBOT_ACTION, robot_action
    from group_gp2.log_format import format_goal, format_totals
    from group_gp2.mission_outcome import status_name
    from group_gp2_interfaces.action import NavigateToGoal

    action = robot_action(args.robot) if args.robot else ANY_ROBOT_ACTION
    context = Context()
    if not init_ros(context, "submit"):
        return EXIT_INVALID
    stop_signals = StopSignals()
    stop_signals.polling = True
    previous = {s: signal.signal(s, stop_signals.handle) for s in (signal.SIGTERM, signal.SIGINT)}
    node = rclpy.create_node(f"fleet_submit_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = ActionClient(node, NavigateToGoal, action)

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


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet submit`` (a client of :mod:`fleet.ros.serve`'s actions).

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser("submit", help="send one goal to a running fleet serve")
    for name, what in (("x", "m"), ("y", "m"), ("heading", "rad")):
        p.add_argument(name, type=float, help=f"goal {name} ({what}, odom frame)")
    p.add_argument("--robot", type=robot_name, help="this robot only (default: any robot)")
    p.add_argument(
        "--server-timeout",
        type=positive_seconds,
        default=10.0,
        help="seconds to wait for the serve session",
    )
    p.set_defaults(func=cmd_submit)
