"""NavigateToGoal action server: drives the robot to a goal pose with the two-phase P-controller.

The node keeps the latest ``(x, y, yaw)`` from ``odometry/filtered`` and serves the
``navigate_to_goal`` action: a 20 Hz control step runs the controller ported from
``p_controller_demo.py`` (:mod:`group_gp2.controller`) and publishes ``cmd_vel`` (relative names:
the node also runs under a namespace). Spin it on a ``SingleThreadedExecutor``: the execute
callback awaits a future that the control timer completes on success, cancel or abort (under
``use_sim_time`` rclpy's MultiThreadedExecutor starved that timer to 1-3 Hz).
:mod:`group_gp2.time_guard` applies the time rules (a paused ``/clock`` holds, stale odometry
aborts).

Extension point: a subclass may take odometry right before each control step instead of the
executor delivering it, by overriding ``create_odometry_subscription`` and ``take_odometry``.
"""

from __future__ import annotations

import time
from typing import Any

from geometry_msgs.msg import Pose, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.node import Node
from rclpy.subscription import Subscription
from scipy.spatial.transform import Rotation

from group_gp2.controller import CONTROL_RATE_HZ, Gains, Phase, compute_command, normalize_heading
from group_gp2.goal_run import GoalRun
from group_gp2.log_format import (
    format_accepted,
    format_goal,
    format_progress,
    format_setup,
    format_totals,
)  # fmt: skip
from group_gp2.time_guard import TimeGuard
from group_gp2.validation import described, goal_problem, keep_valid_doubles, usable_pose
from group_gp2_interfaces.action import NavigateToGoal


class NavigateToGoalServer(Node):
    """Action server ``navigate_to_goal``: one goal at a time, a second one is rejected."""

    def __init__(self, node_name: str = "navigate_to_goal_server", **node_kwargs: Any) -> None:
        """Declare the parameters, subscribe odometry, create the publisher, timer and server.

        Args:
            node_name: ROS node name.
            **node_kwargs: Forwarded to ``rclpy.node.Node`` (``namespace``, ``context``, ...).

        Raises:
            ValueError: When a parameter is invalid (the reason is logged).
        """
        super().__init__(node_name, **node_kwargs)
        declared = self.declare_parameters("", [
            ("k_rho", 0.4, described("Proportional gain on distance (linear velocity), 1/s.")),
            ("k_alpha", 0.8, described("Proportional gain on heading error (phase 1), 1/s.")),
            ("k_yaw", 0.8, described("Proportional gain on yaw error (phase 2), 1/s.")),
            ("goal_tolerance", 0.10, described("Distance (m) at which the position is reached.")),
            ("yaw_tolerance", 0.05, described("Yaw error (rad) at which the heading is reached.")),
            ("feedback_rate", 2.0, described("Feedback rate (Hz), within [1, 5].")),
            ("odom_timeout", 1.0, described(
                "Seconds of stale odometry (node and wall clock) that abort a goal; also the wall "
                "time without a /clock advance after which /clock counts as stopped.")),
            ("odom_wait_timeout", 10.0, described("Wall s a goal waits for its first odometry.")),
            ("clock_pause_timeout", 60.0, described(
                "Wall s a goal holds while /clock is stopped but still has a publisher (simulator "
                "paused or starved) before it is aborted.")),
            ("max_goal_coordinate", 1.0e6, described("Largest accepted goal |x| and |y| (m).")),
        ])  # fmt: skip
        try:
            self.params = keep_valid_doubles(self, declared)  # integers become doubles
        except ValueError:
            super().destroy_node()  # nothing else exists yet
            raise

        # The latest odometry, kept whether or not a goal runs.
        self.pose: tuple[float, float, float] | None = None  # (x, y, yaw), odom frame
        self._pose_msg = Pose()
        self.odom_node_ns: int | None = None  # node-clock time of its arrival
        self.odom_wall: float | None = None  # steady time of its arrival
        self._odom_announced = False
        self.active_goal: GoalRun | None = None
        self.goal_pending, self.pending_since = False, 0.0  # accepted, not yet executing
        self._idle_step_ns: int | None = None  # node time of the last step without a goal
        self._guard = TimeGuard(self)

        self._cmd_pub = self.create_publisher(TwistStamped, "cmd_vel", 100)  # a slow recorder
        self._odom_sub = self.create_odometry_subscription()
        self.odom_topic = self._odom_sub.topic_name
        self._action_server = ActionServer(self, NavigateToGoal, "navigate_to_goal",
            goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
            execute_callback=self.execute_callback)  # fmt: skip
        # The 20 Hz control loop, on the node clock (it follows /clock under use_sim_time).
        self._control_timer = self.create_timer(1.0 / CONTROL_RATE_HZ, self.control_step)
        g = self.gains
        self.get_logger().info(f"NavigateToGoal server ready. Gains: k_rho={g.k_rho}, "
                               f"k_alpha={g.k_alpha}, k_yaw={g.k_yaw}")  # fmt: skip
        self.get_logger().info(format_setup(g, self.odom_topic, self._cmd_pub.topic_name,
                                            self._guard.sim_time))  # fmt: skip

    @property
    def gains(self) -> Gains:
        """The controller gains and tolerances in force."""
        p = self.params
        return Gains(p["k_rho"], p["k_alpha"], p["k_yaw"], p["goal_tolerance"], p["yaw_tolerance"])

    # ------------------------------------------------------------------ odometry

    def odometry_callback(self, msg: Odometry) -> None:
        """Keep the latest ``(x, y, yaw)`` and add the step to the active goal's path length.

        Args:
            msg: Odometry in the odom frame (a non-finite pose is ignored with a warning).
        """
        pose = msg.pose.pose
        x, y, q = pose.position.x, pose.position.y, pose.orientation
        if not usable_pose(x, y, q.x, q.y, q.z, q.w):  # NaN / inf, or a zero quaternion
            self.get_logger().warn("Ignoring odometry with non-finite pose.",
                                   throttle_duration_sec=1.0)  # fmt: skip
            return
        # geometry_msgs/Quaternion is (x, y, z, w), scipy's scalar-last order; element 2 of the
        # extrinsic "xyz" Euler angles (roll, pitch, yaw) is the heading in the odom plane.
        self.pose = (x, y, float(Rotation.from_quat([q.x, q.y, q.z, q.w]).as_euler("xyz")[2]))
        self._pose_msg = pose
        self.odom_node_ns, self.odom_wall = self.get_clock().now().nanoseconds, time.monotonic()
        if self.active_goal is not None:
            self.active_goal.add_path(x, y)

    def create_odometry_subscription(self) -> Subscription:
        """Subscribe ``odometry/filtered`` (reliable, depth 10) for :meth:`odometry_callback`.

        Returns:
            The subscription.
        """
        return self.create_subscription(Odometry, "odometry/filtered", self.odometry_callback, 10)

    def take_odometry(self) -> None:
        """Called before a control step reads the pose: nothing to do, the executor delivered it."""

    # ------------------------------------------------------------------ action callbacks

    def goal_callback(self, goal: NavigateToGoal.Goal) -> GoalResponse:
        """Accept a valid goal when no other goal is active; log the decision.

        Args:
            goal: ``goal_position`` (m, odom frame; z ignored) and ``final_heading`` (rad).

        Returns:
            ``GoalResponse.ACCEPT`` or ``GoalResponse.REJECT``.
        """
        x, y, heading = goal.goal_position.x, goal.goal_position.y, goal.final_heading
        problem = goal_problem(x, y, heading, self.params["max_goal_coordinate"])
        if problem is None and self.busy:
            run = self.active_goal
            active = format_goal(*run.target) if run else "a goal being started"
            problem = f"another goal is active ({active}); this server executes one goal at a time"
        if problem is not None:
            self.get_logger().warn(f"Goal rejected: {format_goal(x, y, heading)}: {problem}.")
            return GoalResponse.REJECT
        self.goal_pending, self.pending_since = True, time.monotonic()
        self._guard.start_watchdog()
        text = format_accepted(x, y, heading, normalize_heading(heading))
        self.get_logger().info(f"Goal accepted: {text}")
        return GoalResponse.ACCEPT

    def cancel_callback(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        """Accept every cancel (rclpy's default rejects); the next control step ends the goal.

        Args:
            goal_handle: The goal to cancel.

        Returns:
            ``CancelResponse.ACCEPT``.
        """
        self.get_logger().warn("Cancel requested. Stopping the robot and finalizing the goal.")
        return CancelResponse.ACCEPT

    async def execute_callback(self, goal_handle: ServerGoalHandle) -> NavigateToGoal.Result:
        """Run one goal (rclpy starts it once accepted): await the control step that ends it.

        Args:
            goal_handle: The accepted goal (rclpy runs this coroutine as an executor task).

        Returns:
            The result: ``success`` and the goal's totals.
        """
        run = GoalRun.of(goal_handle)  # the goal, its final heading normalised to [-pi, pi]
        self.take_odometry()  # the goal's path starts at the newest pose
        run.last_xy = self.pose[:2] if self.pose else None
        self.active_goal, self.goal_pending = run, False
        if self._idle_step_ns == self.get_clock().now().nanoseconds:
            self.control_step()  # this instant's step ran without the goal: start it now
        try:
            return await run.done
        finally:  # whatever happened, the robot stops
            self.publish_stop()
            if self.active_goal is run:
                self.active_goal = None

    # ------------------------------------------------------------------ 20 Hz control loop

    def control_step(self) -> None:
        """One 50 ms control iteration on the node clock; an error stops the robot and aborts."""
        self._guard.last_step_wall = time.monotonic()
        self._guard.note_clock()
        run = self.active_goal
        if run is None or run.done.done():
            self.take_odometry()  # the pose stays fresh for the next goal
            self._idle_step_ns = self.get_clock().now().nanoseconds
            return
        self._idle_step_ns = None
        try:
            self.take_odometry()
            self._drive(run)
        except Exception as exc:  # any failure must stop the robot
            self.finish(run, "abort", f"control loop error: {exc!r}")

    def _drive(self, run: GoalRun) -> None:
        """Cancel first (it wins over success), then the time rules, the control law, feedback.

        Args:
            run: The active goal.
        """
        if run.handle.is_cancel_requested:  # checked every iteration, before any command
            self.finish(run, "cancel")
            return
        if self.pose is not None and not self._odom_announced:
            self._odom_announced = True
            self.get_logger().info("First odometry received. Control loop active.")
        if not self._guard.allows_driving(run):
            return  # waiting for odometry, holding still or aborted
        # Phase 1 (position) until rho <= goal_tolerance, then phase 2 (turn to final_heading),
        # re-decided every tick from the previous phase; success needs both tolerances.
        x, y, yaw = self.pose
        cmd = compute_command(x, y, yaw, *run.target, self.gains, run.phase)
        if cmd.phase is Phase.ORIENTATION and run.phase is Phase.POSITION:
            self.get_logger().info(f"Position reached (rho={cmd.rho:.3f} m). Phase 2: orientation"
                                   f" (yaw_error={cmd.yaw_error:.3f} rad).")  # fmt: skip
        elif cmd.phase is not run.phase:
            self.get_logger().warn(f"Robot is {cmd.rho:.3f} m from the goal position. Back to "
                                   "phase 1: position.")  # fmt: skip
        run.phase = cmd.phase
        self.publish_feedback(run, cmd.rho)
        run.ticks += 1
        if cmd.reached:
            self.finish(run, "succeed")
            return
        self.publish_cmd(cmd.v, cmd.w)
        log = self.get_logger()  # one call site per phase: rclpy throttles each on its own
        if cmd.phase is Phase.POSITION:
            text = format_progress(x, y, yaw, f"rho={cmd.rho:.2f}", cmd.v, cmd.w)
            log.info(f"[position] {text}", throttle_duration_sec=1.0)
        else:
            text = format_progress(x, y, yaw, f"yaw_error={cmd.yaw_error:.3f}", cmd.v, cmd.w)
            log.info(f"[orientation] {text}", throttle_duration_sec=1.0)

    def publish_cmd(self, v: float, w: float) -> None:
        """Publish a velocity command stamped with the node clock.

        Args:
            v: Linear velocity (m/s).
            w: Angular velocity (rad/s).
        """
        msg = TwistStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "base_link"
        msg.twist.linear.x, msg.twist.angular.z = float(v), float(w)
        self._cmd_pub.publish(msg)

    def publish_stop(self) -> None:
        """Publish a zero-velocity command (no-op once the context is shut down)."""
        if self.context.ok():
            self.publish_cmd(0.0, 0.0)

    # ------------------------------------------------------------------ feedback, result

    def publish_feedback(self, run: GoalRun, rho: float, wall_clock: bool = False) -> None:
        """Publish the pose and the straight-line distance remaining, every 1 / feedback_rate s.

        Args:
            run: The active goal.
            rho: Distance to the goal position (m).
            wall_clock: Pace on the wall clock (the watchdog's, while the node clock stands still).
        """
        now_ns = self.get_clock().now().nanoseconds
        if run.feedback_due(now_ns, self.params["feedback_rate"], wall_clock):
            fb = NavigateToGoal.Feedback(current_pose=self._pose_msg, distance_remaining=float(rho))
            run.handle.publish_feedback(fb)
            run.last_feedback_wall = time.monotonic()

    def finish(self, run: GoalRun, end: str, reason: str = "") -> None:
        """End the goal on a terminal path (the first one wins): stop, set the state, result.

        Args:
            run: The goal to end.
            end: ``"succeed"``, ``"cancel"`` or ``"abort"``.
            reason: Why the goal is aborted.
        """
        if run.done.done():
            return
        self.publish_stop()  # zero command first, before anything that could fail
        elapsed = time.monotonic() - run.start_wall
        totals, goal = format_totals(run.total_distance, elapsed), format_goal(*run.target)
        log = self.get_logger()
        if end == "succeed":
            transition = run.handle.succeed
            log.info(f"Goal reached: {goal} ({totals})")
        elif end == "cancel":
            transition = run.handle.canceled
            log.info(f"Goal canceled: {totals}")
        else:
            transition = run.handle.abort
            log.error(f"Goal aborted: {goal}: {reason} ({totals})")
        try:
            if run.handle.is_active:
                transition()
        finally:
            run.done.set_result(run.result(end == "succeed", elapsed))
            if self.active_goal is run:
                self.active_goal = None

    @property
    def busy(self) -> bool:
        """True while a goal is accepted or executing."""
        return self.active_goal is not None or self.goal_pending

    def abort_active_goal(self, reason: str) -> bool:
        """Stop the robot and abort the active goal, if any (at shutdown).

        Args:
            reason: Why, for the error line.

        Returns:
            True when a goal was aborted.
        """
        run = self.active_goal
        self.publish_stop()
        if run is None or run.done.done():
            return False
        self.finish(run, "abort", reason)
        return True

    def destroy_node(self) -> None:
        """Stop the robot and abort any active goal before the node goes away."""
        self.abort_active_goal("server node shutting down")
        self._action_server.destroy()
        super().destroy_node()
