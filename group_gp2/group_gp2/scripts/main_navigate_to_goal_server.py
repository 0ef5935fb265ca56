"""Entry point of ``navigate_to_goal_server``: spin the server on a SingleThreadedExecutor.

Ctrl-C (SIGINT) and SIGTERM stop the robot: the active goal is aborted with a zero command, the
result is given a moment to reach the client, then the node is destroyed.
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from group_gp2.navigate_to_goal_server import NavigateToGoalServer
from group_gp2.scripts.stop_signal import POLL_SEC, StopSignal, shut_down

SHUTDOWN_FLUSH_SEC = 0.5
"""How long the executor keeps spinning after Ctrl-C so the abort result reaches the client."""


def main(
    args: list[str] | None = None, server_type: type[NavigateToGoalServer] = NavigateToGoalServer
) -> int:
    """Run the NavigateToGoal server until Ctrl-C / SIGTERM.

    Args:
        args: Command-line arguments (defaults to ``sys.argv``).
        server_type: The server class (a subclass through the server's extension point).

    Returns:
        The process exit status: 0 after a clean stop, 1 when the parameters are invalid.
    """
    # rclpy's own SIGINT handler would shut the context down before the final zero command could
    # be published, so the signals only set a flag that the spin loop below polls.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignal()
    try:
        node = server_type()
    except ValueError:
        rclpy.try_shutdown()
        return 1  # the reason was already logged by the node
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not stop.requested:
            executor.spin_once(timeout_sec=POLL_SEC)
        if stop.requested:
            node.get_logger().warn(
                f"Interrupted ({stop.signal_name}): stopping the robot and shutting down."
            )
            if node.abort_active_goal(f"server interrupted ({stop.signal_name})"):
                deadline = time.monotonic() + SHUTDOWN_FLUSH_SEC
                while time.monotonic() < deadline and rclpy.ok():
                    executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        node.abort_active_goal("server interrupted")
    finally:
        node.publish_stop()
        shut_down([node], executor, stop)
    return 0


if __name__ == "__main__":
    sys.exit(main())
