"""Host several GP2 ``NavigateToGoalServer`` nodes (one per namespace) in one process.

One Python process per server would not fit: 20 rclpy processes on the 2 cores of this machine
spend most of their time in DDS discovery and interpreter overhead. Every server node here shares
one ``SingleThreadedExecutor`` (DESIGN §4) and runs with ``use_sim_time``.

Hosting is cheaper than running the nodes side by side (measured with
``benchmarks/bench_idle.py``): the nodes are :class:`fleet.ros.hosted_server.HostedServer` (odometry
sampled at the control tick, no QoS event handlers, throttled lines checked before the logger),
they share one ``/clock`` subscription (:class:`SharedClock`;
each node's ``use_sim_time`` still reads true and its clock follows ``/clock`` as before), and
they run without the type-description service (``start_type_description_service`` false).
Parameter services stay: operators ``ros2 param set`` fleet servers. ``--plain`` hosts plain
``group_gp2`` servers without these savings (for comparisons).

Usage: ``python -m fleet.ros.servers /robot1 /robot2 [--param goal_tolerance=0.1] [--no-sim-time]
[--plain]`` (``""`` or ``/`` is the root namespace).
"""

from __future__ import annotations

import argparse
import os
import sys

import rclpy
from rclpy.clock import ROSClock
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from sim_drake import processes
from sim_drake.discovery import use_fast_discovery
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


class SharedClock:
    """One ``/clock`` subscription that drives the clocks of every hosted node.

    Each rclpy node subscribes ``/clock`` for itself under ``use_sim_time`` (its ``TimeSource``):
    with N nodes in a process, every ``/clock`` message (100 Hz from the sim) was taken and
    handled N times. Here the nodes' own subscriptions are dropped (``TimeSource.detach_node``)
    and one subscription sets the time of every node's clock, as rclpy's ``TimeSource`` does. The
    nodes keep their ``use_sim_time`` parameter and its callback: setting it false makes a node's
    clock follow the system clock again, true makes it follow this subscription.
    """

    def __init__(self, nodes: list[Node]) -> None:
        """Move the ``/clock`` subscription of ``nodes`` to the first of them.

        Call it before spinning: each clock still reads 0 then, so the timers a node created keep
        the grid they started on (sim time 0).

        Args:
            nodes: The hosted nodes (at least one), created with ``use_sim_time`` true.
        """
        self._clocks: list[ROSClock] = []
        for node in nodes:
            # rclpy has no public way to drop it: its TimeSource is the node's _time_source.
            node._time_source.detach_node()
            self._clocks.append(node.get_clock())
        # The QoS of rclpy's TimeSource subscription: only the newest time matters.
        self._subscription = nodes[0].create_subscription(
            Clock,
            "/clock",
            self._on_clock,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
        )

    def _on_clock(self, msg: Clock) -> None:
        """Set every hosted clock to the time of a ``/clock`` message.

        Args:
            msg: The simulator's time.
        """
        now = Time.from_msg(msg.clock)
        for clock in self._clocks:
            clock.set_ros_time_override(now)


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
    parser.add_argument(
        "--plain",
        action="store_true",
        help="plain GP2 servers, one /clock subscription per node and the type-description "
        "service on (comparisons)",
    )
    args = parser.parse_args(argv)
    use_fast_discovery(os.environ)  # started by hand too (fleet servers ...), not only by fleet
    from fleet.ros.hosted_server import HostedServer
    from group_gp2.navigate_to_goal_server import NavigateToGoalServer
    from group_gp2.scripts.stop_signal import shut_down

    server_type = NavigateToGoalServer if args.plain else HostedServer

    overrides = [Parameter("use_sim_time", value=not args.no_sim_time)]
    if not args.plain:
        overrides.append(Parameter("start_type_description_service", value=False))
    for item in args.param:
        name, _, value = item.partition("=")
        overrides.append(Parameter(name, value=_parse_value(value)))
    processes.wait_for_gate()  # held while `fleet run` checks the domain (no-op by hand)
    rclpy.init()
    executor = SingleThreadedExecutor()
    nodes = []
    try:
        for ns in args.namespaces:
            node = server_type(namespace=normalize_namespace(ns), parameter_overrides=overrides)
            nodes.append(node)
            executor.add_node(node)
        if not args.plain and not args.no_sim_time:
            SharedClock(nodes)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        shut_down(nodes, executor)
    return 0


if __name__ == "__main__":
    sys.exit(main())
