"""``fleet cancel ROBOT`` / ``fleet cancel --all``: call the runner's cancel services."""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings

from fleet.commands.common import (
    EXIT_FAILED,
    EXIT_INVALID,
    EXIT_OK,
    one_line,
    ros_environment_problem,
)
from fleet.commands.options import positive_seconds, robot_name
from sim_drake.robot_model import full_name_problem, shown


def _start_ros(prog: str) -> tuple[object, object] | str:
    """Initialise rclpy (default context) and create a node for a short-lived CLI command.

    Args:
        prog: Command name, for the node name.

    Returns:
        ``(rclpy module, node)``, or one line saying why ROS could not start (bad
        ``ROS_DOMAIN_ID``, a ``ROS_SECURITY_*`` keystore that is missing or unusable, ...).
    """
    problem = ros_environment_problem()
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
        return f"cannot start ROS: {one_line(exc)}"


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


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet cancel``.

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser("cancel", help="cancel one robot or the whole mission")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("robot", nargs="?", type=robot_name, help="robot name")
    which.add_argument("--all", action="store_true", help="cancel the whole mission")
    p.add_argument(
        "--runner",
        type=_runner_node,
        default="/fleet_runner",
        help="runner node (default /fleet_runner)",
    )
    p.add_argument(
        "--timeout", type=positive_seconds, default=5.0, help="seconds to wait for the runner"
    )
    p.set_defaults(func=cmd_cancel)
