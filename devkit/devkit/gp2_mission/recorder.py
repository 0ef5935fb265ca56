"""A sim-time rclpy node that records the GP2 mission's topics into a :class:`MissionRecord`.

It listens (root namespace) to ``/ground_truth/odom``, ``/odometry/filtered``, ``/cmd_vel`` and the
``/navigate_to_goal`` action's feedback and status topics; it publishes nothing. Yaw is decoded
with ``group_gp2.controller.yaw_from_quaternion``, the server's own conversion.
"""

from __future__ import annotations

import time
from typing import Any

from devkit.gp2_mission.records import GoalWindow, MissionRecord

TERMINAL_STATUS = {4: "SUCCEEDED", 5: "CANCELED", 6: "ABORTED"}
"""``action_msgs/GoalStatus`` codes that end a goal, by name."""


def pose_sample(msg: Any) -> tuple[float, float, float, float]:
    """Turn a ``nav_msgs/Odometry`` message into a ``(stamp, x, y, yaw)`` sample.

    Args:
        msg: The odometry message.

    Returns:
        Header stamp (s), x and y (m) and yaw (rad).
    """
    from group_gp2.controller import yaw_from_quaternion

    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return t, p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)


class MissionRecorder:
    """The recording node (``gp2_mission_recorder``, ``use_sim_time``) and its callbacks.

    Attributes:
        record: The record the callbacks append to.
        node: The rclpy node; the caller adds it to an executor and spins it.
    """

    def __init__(self, context: Any, record: MissionRecord) -> None:
        """Create the node and its subscriptions.

        Args:
            context: An initialised rclpy context on the mission's domain.
            record: Filled while the node spins.
        """
        import rclpy
        from action_msgs.msg import GoalStatusArray
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile

        from group_gp2_interfaces.action import NavigateToGoal

        self.record = record
        self.node = rclpy.create_node(
            "gp2_mission_recorder",
            context=context,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
        )
        n = self.node
        n.create_subscription(Odometry, "/ground_truth/odom", self._on_gt, 50)
        n.create_subscription(Odometry, "/odometry/filtered", self._on_odom, 50)
        n.create_subscription(TwistStamped, "/cmd_vel", self._on_cmd, 100)
        n.create_subscription(
            NavigateToGoal.Impl.FeedbackMessage,
            "/navigate_to_goal/_action/feedback",
            self._on_feedback,
            50,
        )
        status_qos = QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        n.create_subscription(
            GoalStatusArray, "/navigate_to_goal/_action/status", self._on_status, status_qos
        )
        self._windows: dict[str, GoalWindow] = {}

    def now(self) -> float:
        """The recorder's sim time.

        Returns:
            The node clock (``/clock`` once it arrived) in seconds.
        """
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _on_gt(self, msg: Any) -> None:
        """Record a ground-truth sample."""
        self.record.ground_truth.append(pose_sample(msg))

    def _on_odom(self, msg: Any) -> None:
        """Record an odometry sample."""
        self.record.odometry.append(pose_sample(msg))

    def _on_cmd(self, msg: Any) -> None:
        """Record a command and its header stamp."""
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.record.cmd_stamps.append(t)
        self.record.cmds.append((t, msg.twist.linear.x, msg.twist.angular.z))

    def _on_feedback(self, msg: Any) -> None:
        """Record a feedback message with its sim-time arrival."""
        goal_id = bytes(msg.goal_id.uuid).hex()
        self.record.feedback.append((self.now(), goal_id, msg.feedback.distance_remaining))

    def _on_status(self, msg: Any) -> None:
        """Open a goal window on a new goal id, close it on its terminal status."""
        for status in msg.status_list:
            goal_id = bytes(status.goal_info.goal_id.uuid).hex()
            window = self._windows.get(goal_id)
            if window is None:
                stamp = status.goal_info.stamp
                window = GoalWindow(
                    goal_id, stamp.sec + stamp.nanosec * 1e-9, wall_start=time.monotonic()
                )
                self._windows[goal_id] = window
                self.record.goals.append(window)
            if status.status in TERMINAL_STATUS and window.end is None:
                window.end = self.now()
                window.wall_end = time.monotonic()
                window.status = TERMINAL_STATUS[status.status]
