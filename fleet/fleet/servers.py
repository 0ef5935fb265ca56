"""Host several GP2 ``NavigateToGoalServer`` nodes (one per namespace) in one process.

One Python process per server would not fit: 20 rclpy processes on the 2 cores of this machine
spend most of their time in DDS discovery and interpreter overhead. Every server node here shares
one ``SingleThreadedExecutor`` (DESIGN §4) and runs with ``use_sim_time``.

Usage: ``python -m fleet.servers /robot1 /robot2 [--param goal_tolerance=0.1] [--no-sim-time]``
(``""`` or ``/`` is the root namespace).
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter

from sim_drake.robot_model import normalize_namespace


def _parse_value(text: str) -> bool | int | float | str:
    """Parse a ``--param`` value as bool, int, float or string."""
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main(argv: list[str] | None = None) -> int:
    """Start one server node per namespace and spin them until shutdown.

    Args:
        argv: Command-line arguments (without the program name); defaults to ``sys.argv[1:]``.

    Returns:
        The exit status.
    """
    parser = argparse.ArgumentParser(prog="fleet servers", description=__doc__)
    parser.add_argument("namespaces", nargs="+", help="robot namespaces ('' or / = root)")
    parser.add_argument("--param", action="append", default=[], help="NAME=VALUE for every server")
    parser.add_argument("--no-sim-time", action="store_true", help="do not set use_sim_time")
    args = parser.parse_args(argv)
    from group_gp2.navigate_to_goal_server import NavigateToGoalServer
    from group_gp2.scripts.stop_signal import shut_down

    overrides = [Parameter("use_sim_time", value=not args.no_sim_time)]
    for item in args.param:
        name, _, value = item.partition("=")
        overrides.append(Parameter(name, value=_parse_value(value)))
    rclpy.init()
    executor = SingleThreadedExecutor()
    nodes = []
    try:
        for ns in args.namespaces:
            node = NavigateToGoalServer(
                namespace=normalize_namespace(ns), parameter_overrides=overrides
            )
            nodes.append(node)
            executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        shut_down(nodes, executor)
    return 0


if __name__ == "__main__":
    sys.exit(main())
