"""Entry point of ``navigate_to_goal_server``: spin the server on a SingleThreadedExecutor.

Ctrl-C (SIGINT) and SIGTERM stop the robot: the active goal is aborted with a zero command, the
result is given a moment to reach the client, then the node is destroyed.
"""

from __future__ import annotations

import signal
import sys
import time
from types import FrameType

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from group_gp2.navigate_to_goal_server import NavigateToGoalServer

SHUTDOWN_FLUSH_SEC = 0.5
"""How long the executor keeps spinning after Ctrl-C so the abort result reaches the client."""


def _raise_keyboard_interrupt(signum: int, frame: FrameType | None) -> None:
    """Turn SIGTERM into the same clean stop as Ctrl-C.

    Args:
        signum: The signal number.
        frame: The interrupted frame.

    Raises:
        KeyboardInterrupt: Always.
    """
    raise KeyboardInterrupt


def main(args: list[str] | None = None) -> int:
    """Run the NavigateToGoal server until Ctrl-C.

    Args:
        args: Command-line arguments (defaults to ``sys.argv``).

    Returns:
        The process exit status: 0 after a clean stop, 1 when the parameters are invalid.
    """
    # rclpy's own SIGINT handler would shut the context down before we could publish the final
    # zero command, so Ctrl-C is handled here as a KeyboardInterrupt instead.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    try:
        node = NavigateToGoalServer()
    except ValueError:
        rclpy.try_shutdown()
        return 1  # the reason was already logged by the node
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except KeyboardInterrupt:
        node.get_logger().warn("Interrupted: stopping the robot and shutting down.")
        if node.abort_active_goal("server interrupted (Ctrl-C / SIGTERM)"):
            deadline = time.monotonic() + SHUTDOWN_FLUSH_SEC
            while time.monotonic() < deadline and rclpy.ok():
                executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        node.publish_stop()
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
