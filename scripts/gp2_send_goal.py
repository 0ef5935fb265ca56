r"""Stand-in for ``ros2 action send_goal <name> <type> <goal> --feedback`` where ros2cli is missing.

It is not the ROS 2 CLI and does not print the same output. It prints the same kinds of lines
(``Waiting for an action server...``, the goal, ``Goal accepted with ID``, each ``Feedback:``, the
result and the final status) in its own YAML layout. On Ctrl-C it cancels the active goal, waits
for the cancel response and prints ``Goal canceled.`` and then the result; Jazzy's
``ros2 action send_goal`` instead prints ``Canceling goal...`` and ``Exception while canceling
goal: None`` and exits 1 (ros2/rclpy#1390), although its cancel request reaches the server. Used
by ``scripts/gp2_cancel_demo.py`` when ros2cli is not installed.

Usage::

    python scripts/gp2_send_goal.py /navigate_to_goal group_gp2_interfaces/action/NavigateToGoal \\
        "{goal_position: {x: 8.0, y: 0.0, z: 0.0}, final_heading: 0.0}" --feedback
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import rclpy
import yaml
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.signals import SignalHandlerOptions

from group_gp2.scripts.stop_signal import POLL_SEC, StopSignal
from group_gp2_interfaces.action import NavigateToGoal

_STATUS = {
    GoalStatus.STATUS_SUCCEEDED: "SUCCEEDED",
    GoalStatus.STATUS_CANCELED: "CANCELED",
    GoalStatus.STATUS_ABORTED: "ABORTED",
}


def to_yaml(msg: Any, indent: int = 0) -> str:
    """Render a ROS message as YAML (the stand-in's own layout, not the CLI's).

    Args:
        msg: A generated message instance.
        indent: Current indentation (spaces).

    Returns:
        The YAML text.
    """
    lines = []
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            lines.append(" " * indent + f"{name}:")
            lines.append(to_yaml(value, indent + 2))
        else:
            text = str(value).lower() if isinstance(value, bool) else repr(value)
            lines.append(" " * indent + f"{name}: {text}")
    return "\n".join(lines)


def set_fields(msg: Any, values: dict[str, Any]) -> None:
    """Fill a message from a (nested) dict, like ``ros2 action send_goal``.

    Args:
        msg: The message to fill.
        values: Field name -> value or nested dict.
    """
    for name, value in values.items():
        if isinstance(value, dict):
            set_fields(getattr(msg, name), value)
        else:
            current = getattr(msg, name)
            setattr(msg, name, type(current)(value))


def main() -> int:
    """Send one goal, print feedback, cancel on Ctrl-C.

    Returns:
        Exit status (0 on any received result).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action_name")
    parser.add_argument("action_type")
    parser.add_argument("goal")
    parser.add_argument("-f", "--feedback", action="store_true")
    args = parser.parse_args()
    if args.action_type.split("/")[-1] != "NavigateToGoal":
        print(f"only NavigateToGoal is supported, not {args.action_type}", file=sys.stderr)
        return 2
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    # Ctrl-C sets a flag polled between callbacks (a KeyboardInterrupt raised inside rclpy's
    # C++ layer can surface as an unrelated TypeError; see group_gp2.scripts.stop_signal).
    stop = StopSignal()
    node = rclpy.create_node("ros2cli_send_goal_stand_in")
    client = ActionClient(node, NavigateToGoal, args.action_name)
    goal = NavigateToGoal.Goal()
    set_fields(goal, yaml.safe_load(args.goal) or {})
    handle = None
    try:
        print("Waiting for an action server to become available...", flush=True)
        client.wait_for_server()
        print("Sending goal:\n" + to_yaml(goal, 5).replace(" " * 5, "     ", 1) + "\n", flush=True)

        def on_feedback(msg: Any) -> None:
            """Print one feedback message (the stand-in's layout).

            Args:
                msg: The feedback message.
            """
            print("Feedback:\n" + to_yaml(msg.feedback, 4) + "\n", flush=True)

        future = client.send_goal_async(
            goal, feedback_callback=on_feedback if args.feedback else None
        )
        rclpy.spin_until_future_complete(node, future)
        handle = future.result()
        if not handle.accepted:
            print("Goal was rejected.", flush=True)
            return 1
        print(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n", flush=True)
        result_future = handle.get_result_async()
        while not result_future.done() and not stop.requested:
            rclpy.spin_once(node, timeout_sec=POLL_SEC)
        if stop.requested and not result_future.done():
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        if handle is None:
            return 130
        cancel_future = handle.cancel_goal_async()
        rclpy.spin_until_future_complete(node, cancel_future, timeout_sec=5.0)
        if cancel_future.done() and len(cancel_future.result().goals_canceling) == 1:
            print("Goal canceled.", flush=True)
        else:
            print("Failed to cancel goal", flush=True)
        result_future = handle.get_result_async()
        rclpy.spin_until_future_complete(node, result_future, timeout_sec=5.0)
    if not result_future.done():
        print("No result received.", flush=True)
        return 1
    response = result_future.result()
    print("Result:\n" + to_yaml(response.result, 4) + "\n", flush=True)
    print(f"Goal finished with status: {_STATUS.get(response.status, response.status)}", flush=True)
    client.destroy()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
