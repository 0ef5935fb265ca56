"""Tests that the built NavigateToGoal interface matches the GP2 contract and works over DDS."""

import math
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import rclpy
from geometry_msgs.msg import Point, Pose
from rclpy.action import ActionClient, ActionServer, CancelResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from group_gp2_interfaces.action import NavigateToGoal

PACKAGE_DIR = Path(__file__).resolve().parents[1]

EXPECTED_ACTION_TEXT = """# Goal
geometry_msgs/Point goal_position
float64 final_heading
---
# Result
bool success
float64 total_distance
float64 elapsed_time
---
# Feedback
geometry_msgs/Pose current_pose
float64 distance_remaining
"""


def test_action_file_is_exactly_the_spec() -> None:
    """The .action text is byte-for-byte the one in the GP2 contract."""
    text = (PACKAGE_DIR / "action" / "NavigateToGoal.action").read_text(encoding="utf-8")
    assert text == EXPECTED_ACTION_TEXT


def test_generated_fields_and_types() -> None:
    """The generated Goal, Result and Feedback classes carry the specified fields and types."""
    assert NavigateToGoal.Goal.get_fields_and_field_types() == {
        "goal_position": "geometry_msgs/Point",
        "final_heading": "double",
    }
    assert NavigateToGoal.Result.get_fields_and_field_types() == {
        "success": "boolean",
        "total_distance": "double",
        "elapsed_time": "double",
    }
    assert NavigateToGoal.Feedback.get_fields_and_field_types() == {
        "current_pose": "geometry_msgs/Pose",
        "distance_remaining": "double",
    }
    goal = NavigateToGoal.Goal()
    assert isinstance(goal.goal_position, Point)
    assert isinstance(NavigateToGoal.Feedback().current_pose, Pose)


def test_cmake_and_package_xml_entries() -> None:
    """CMakeLists.txt and package.xml carry every entry the rubric checks."""
    cmake = (PACKAGE_DIR / "CMakeLists.txt").read_text(encoding="utf-8")
    assert "rosidl_generate_interfaces(" in cmake
    assert '"action/NavigateToGoal.action"' in cmake
    assert "DEPENDENCIES geometry_msgs" in cmake
    assert "ament_lint_auto" not in cmake

    root = ET.parse(PACKAGE_DIR / "package.xml").getroot()
    assert root.findtext("name") == "group_gp2_interfaces"
    assert [e.text for e in root.findall("buildtool_depend")] == [
        "ament_cmake",
        "rosidl_default_generators",
    ]
    assert [e.text for e in root.findall("exec_depend")] == ["rosidl_default_runtime"]
    assert [e.text for e in root.findall("member_of_group")] == ["rosidl_interface_packages"]
    # action_msgs: rosidl_generate_interfaces fails without it for an action (rosidl_cmake).
    assert [e.text for e in root.findall("depend")] == ["geometry_msgs", "action_msgs"]
    assert root.findtext("license") == "Apache-2.0"
    assert len(" ".join(root.findtext("description").split())) > 40
    maintainers = root.findall("maintainer")
    assert maintainers and all("@" in m.get("email", "") for m in maintainers)


def _spin_until(executor: SingleThreadedExecutor, done: threading.Event, timeout: float) -> None:
    """Spin an executor until ``done`` is set or ``timeout`` seconds pass.

    Args:
        executor: The executor to spin.
        done: Set when the caller's condition holds.
        timeout: Upper bound in seconds.
    """
    deadline = time.monotonic() + timeout
    while not done.is_set() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def test_goal_feedback_result_round_trip(ros_context: Context) -> None:
    """A goal crosses Fast DDS, feedback comes back, and the result carries the server's values."""
    server_node = rclpy.create_node("interface_test_server", context=ros_context)
    client_node = rclpy.create_node("interface_test_client", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(server_node)
    executor.add_node(client_node)
    received_goals: list[tuple[float, float, float]] = []

    async def execute(goal_handle: ServerGoalHandle) -> NavigateToGoal.Result:
        goal = goal_handle.request
        received_goals.append((goal.goal_position.x, goal.goal_position.y, goal.final_heading))
        feedback = NavigateToGoal.Feedback()
        feedback.current_pose.position.x = 1.5
        feedback.current_pose.orientation.w = 1.0
        feedback.distance_remaining = math.hypot(goal.goal_position.x - 1.5, goal.goal_position.y)
        goal_handle.publish_feedback(feedback)
        goal_handle.succeed()
        return NavigateToGoal.Result(success=True, total_distance=2.25, elapsed_time=0.5)

    server = ActionServer(
        server_node,
        NavigateToGoal,
        "navigate_to_goal",
        execute_callback=execute,
        cancel_callback=lambda _request: CancelResponse.ACCEPT,
    )
    client = ActionClient(client_node, NavigateToGoal, "navigate_to_goal")
    feedbacks: list[NavigateToGoal.Feedback] = []
    results: list[NavigateToGoal.Result] = []
    done = threading.Event()
    try:
        feedback_topic = "/navigate_to_goal/_action/feedback"
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not (
            client.server_is_ready() and server_node.count_subscribers(feedback_topic) > 0
        ):
            executor.spin_once(timeout_sec=0.1)
        assert client.server_is_ready(), "action server not discovered within 10 s"
        assert server_node.count_subscribers(feedback_topic) > 0, "feedback never matched"

        goal = NavigateToGoal.Goal(final_heading=0.25)
        goal.goal_position.x = 4.0
        goal.goal_position.y = 0.0
        send_future = client.send_goal_async(
            goal, feedback_callback=lambda msg: feedbacks.append(msg.feedback)
        )

        def on_response(future: rclpy.task.Future) -> None:
            handle = future.result()
            assert handle.accepted
            handle.get_result_async().add_done_callback(
                lambda f: (results.append(f.result().result), done.set())
            )

        send_future.add_done_callback(on_response)
        _spin_until(executor, done, timeout=10.0)
    finally:
        server.destroy()
        client.destroy()
        executor.shutdown()
        server_node.destroy_node()
        client_node.destroy_node()

    assert received_goals == [(4.0, 0.0, 0.25)]
    assert results and results[0].success is True
    assert results[0].total_distance == 2.25 and results[0].elapsed_time == 0.5
    # Feedback was matched before the goal was sent, and on one host it arrives before the result.
    assert feedbacks and math.isclose(feedbacks[0].distance_remaining, 2.5)
    assert feedbacks[0].current_pose.position.x == 1.5
