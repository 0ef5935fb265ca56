"""Entry point of ``navigate_to_goal_client``: run the three-goal mission and exit with its status.

Exit status: 0 after the mission-complete summary, 1 when a goal was rejected / failed or the server
vanished, 2 when goals.yaml is incomplete or mistyped, 3 when no server appeared within
``server_wait_timeout``, 130 after Ctrl-C / SIGTERM. On Ctrl-C / SIGTERM the active goal is canceled
first, also one whose request was sent but not yet answered: the client then waits up to
``STOP_WAIT_SEC`` for the server's answer and cancels the goal if it was accepted.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from group_gp2.goals import GoalsConfigError, params_file_from_args
from group_gp2.mission_outcome import EXIT_CONFIG_ERROR, EXIT_INTERRUPTED, EXIT_NO_SERVER
from group_gp2.navigate_to_goal_client import NavigateToGoalClient
from group_gp2.scripts.stop_signal import POLL_SEC, StopSignal, shut_down

STOP_WAIT_SEC = 4.0
"""Bound of the wait after Ctrl-C: for the answer to a goal request in flight and for the cancel.

Below ``ros2 launch``'s 5 s between its SIGINT and SIGTERM, so a launch never escalates.
"""


def main(args: list[str] | None = None) -> int:
    """Run the GP2 mission: validate goals, wait for the server, send the goals one by one.

    Args:
        args: Command-line arguments (defaults to ``sys.argv``).

    Returns:
        The process exit status (see the module docstring).
    """
    argv = sys.argv if args is None else args
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignal()  # a flag polled below; see stop_signal for why not KeyboardInterrupt
    try:
        node = NavigateToGoalClient(goals_file=params_file_from_args(argv))
    except GoalsConfigError:
        rclpy.try_shutdown()
        return EXIT_CONFIG_ERROR  # the node already logged which keys are missing
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    status = EXIT_INTERRUPTED
    try:
        if not node.wait_for_server(should_stop=lambda: stop.requested):
            status = EXIT_INTERRUPTED if stop.requested else EXIT_NO_SERVER
        else:
            node.start()
            while rclpy.ok() and not stop.requested and not node.mission_done.done():
                executor.spin_once(timeout_sec=POLL_SEC)
            if node.mission_done.done():
                status = int(node.mission_done.result())
        if stop.requested and not node.mission_done.done():
            node.get_logger().warn(
                f"Interrupted ({stop.signal_name}): canceling the active goal and exiting."
            )
            stopped = node.interrupt()
            if rclpy.ok():
                executor.spin_until_future_complete(stopped, timeout_sec=STOP_WAIT_SEC)
            if not stopped.done():
                waiting_for = (
                    "its answer to the goal request"
                    if node.awaiting_goal_response
                    else "the cancel to be acknowledged"
                )
                node.get_logger().error(
                    f"No reply from the server within {STOP_WAIT_SEC:g} s ({waiting_for}): the "
                    "goal may still be running on the server."
                )
            status = EXIT_INTERRUPTED
    except (KeyboardInterrupt, ExternalShutdownException):
        status = EXIT_INTERRUPTED
    finally:
        shut_down([node], executor, stop)
    return status


if __name__ == "__main__":
    sys.exit(main())
