r"""Stand-in for ``ros2 action send_goal <name> <type> <goal> --feedback`` where ros2cli is missing.

It is not the ROS 2 CLI and does not print the same output. It prints the same kinds of lines
(``Waiting for an action server...``, the goal, ``Goal accepted with ID``, each ``Feedback:``, the
result and the final status) in its own YAML layout. On Ctrl-C it cancels the active goal, waits
for the cancel response and prints ``Goal canceled.`` and then the result; Jazzy's
``ros2 action send_goal`` instead prints ``Canceling goal...`` and ``Exception while canceling
goal: None`` and exits 1 (ros2/rclpy#1390), although its cancel request reaches the server. Run as
``scripts/gp2_send_goal.py`` by :mod:`devkit.cancel_demo` when ros2cli is not installed.
"""

from __future__ import annotations

import sys
from typing import Any

import rclpy
import yaml
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.signals import SignalHandlerOptions

from group_gp2.scripts.stop_signal import POLL_SEC, StopSignal, shut_down
from group_gp2_interfaces.action import NavigateToGoal

_STATUS = {
    GoalStatus.STATUS_SUCCEEDED: "SUCCEEDED",
    GoalStatus.STATUS_CANCELED: "CANCELED",
    GoalStatus.STATUS_ABORTED: "ABORTED",
}


def to_yaml(msg: Any, indent: int = 0) -> str:
    """Render a ROS message as YAML (the stand-in's own layout, not the CLI's).

    Args:
        msg: A generated message instance (nested messages become nested blocks).
        indent: Indentation of this level (spaces).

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


def _say(text: str) -> None:
    """Write one line of the tool's output to stdout and flush it."""
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def send_goal(action_name: str, goal_text: str, feedback: bool) -> int:
    """Send one NavigateToGoal goal, print its feedback and result; cancel it on Ctrl-C / SIGTERM.

    Prints to stdout (this is a command-line tool's body): the lines listed in the module
    docstring, each flushed at once so a reader of the pipe sees them live.

    Args:
        action_name: Action name, e.g. ``/navigate_to_goal``.
        goal_text: The goal as YAML / flow mapping, e.g. ``{goal_position: {x: 8.0}}``.
        feedback: Print every feedback message.

    Returns:
        Exit status: 0 on any received result, 1 when the goal was rejected or no result came,
        130 after Ctrl-C before the goal was accepted.
    """
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    # Ctrl-C sets a flag polled between callbacks (a KeyboardInterrupt raised inside rclpy's
    # C++ layer can surface as an unrelated TypeError; see group_gp2.scripts.stop_signal).
    stop = StopSignal()
    node = rclpy.create_node("ros2cli_send_goal_stand_in")
    client = ActionClient(node, NavigateToGoal, action_name)
    goal = NavigateToGoal.Goal()
    set_fields(goal, yaml.safe_load(goal_text) or {})
    handle = None
    try:
        _say("Waiting for an action server to become available...")
        client.wait_for_server()
        _say("Sending goal:\n" + to_yaml(goal, 5).replace(" " * 5, "     ", 1) + "\n")

        def on_feedback(msg: Any) -> None:
            """Print one feedback message (the stand-in's layout)."""
            _say("Feedback:\n" + to_yaml(msg.feedback, 4) + "\n")

        future = client.send_goal_async(goal, feedback_callback=on_feedback if feedback else None)
        rclpy.spin_until_future_complete(node, future)
        handle = future.result()
        if not handle.accepted:
            _say("Goal was rejected.")
            return 1
        _say(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n")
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
            _say("Goal canceled.")
        else:
            _say("Failed to cancel goal")
        result_future = handle.get_result_async()
        rclpy.spin_until_future_complete(node, result_future, timeout_sec=5.0)
    if not result_future.done():
        _say("No result received.")
        return 1
    response = result_future.result()
    _say("Result:\n" + to_yaml(response.result, 4) + "\n")
    _say(f"Goal finished with status: {_STATUS.get(response.status, response.status)}")
    client.destroy()
    shut_down([node])
    return 0
