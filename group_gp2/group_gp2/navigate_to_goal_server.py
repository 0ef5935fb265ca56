"""NavigateToGoal action server: drives the robot to a goal pose with the two-phase P-controller.

The node keeps the latest ``(x, y, yaw)`` from ``odometry/filtered`` and serves the
``navigate_to_goal`` action. While a goal executes, a 20 Hz control step runs the controller
ported from ``p_controller_demo.py`` (:mod:`group_gp2.controller`) and publishes ``cmd_vel``.
Names are relative, so the node also runs under a namespace.

Spin it on a ``SingleThreadedExecutor``: the execute callback awaits a future that the 20 Hz
control timer (a timer that runs during execution) completes on success, cancel or abort; under
``use_sim_time`` rclpy's MultiThreadedExecutor starved that timer to 1-3 Hz when measured.
:mod:`group_gp2.time_guard` applies the time rules (a paused ``/clock`` holds, stale odometry
aborts).

Extension point: a subclass may take odometry right before each control step instead of the
executor delivering it, by overriding ``create_odometry_subscription`` and ``take_odometry``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from geometry_msgs.msg import Pose, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.task import Future
from scipy.spatial.transform import Rotation

from group_gp2.controller import CONTROL_RATE_HZ, Gains, Phase, compute_command, normalize_heading
from group_gp2.log_format import format_goal, format_pose, format_totals
from group_gp2.time_guard import TimeGuard
from group_gp2.timing import next_feedback
from group_gp2.validation import goal_problem, keep_valid_doubles
from group_gp2_interfaces.action import NavigateToGoal


def described(text: str) -> ParameterDescriptor:
    """Describe a parameter; dynamic typing lets ``goal_tolerance:=1`` in (stored as 1.0).

    Args:
        text: What ``ros2 param describe`` shows.

    Returns:
        The descriptor.
    """
    return ParameterDescriptor(description=text, dynamic_typing=True)


@dataclass
class GoalRun:
    """The goal being executed: target, phase, totals and feedback schedule."""

    handle: ServerGoalHandle
    goal_x: float
    goal_y: float
    goal_yaw: float  # normalised once to [-pi, pi]: the per-tick wrap cannot recover 1e300
    done: Future = field(default_factory=Future)  # its result ends the execute callback
    start_wall: float = field(default_factory=time.monotonic)
    phase: Phase = Phase.POSITION
    total_distance: float = 0.0
    last_xy: tuple[float, float] | None = None
    ticks: int = 0  # control steps that ran the control law
    next_feedback_ns: int | None = None
    last_feedback_wall: float = 0.0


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
        self.goal_pending = False  # accepted, not yet executing: the single slot is taken
        self.pending_since = 0.0
        self._idle_step_ns: int | None = None  # node time of the last step without a goal
        self._guard = TimeGuard(self)

        self._cmd_pub = self.create_publisher(TwistStamped, "cmd_vel", 100)  # a slow recorder
        self._odom_sub = self.create_odometry_subscription()
        self.odom_topic = self._odom_sub.topic_name
        self._action_server = ActionServer(
            self, NavigateToGoal, "navigate_to_goal",
            goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
            handle_accepted_callback=self.handle_accepted_callback,
            execute_callback=self.execute_callback,
        )  # fmt: skip
        # The 20 Hz control loop, on the node clock (it follows /clock under use_sim_time).
        self._control_timer = self.create_timer(1.0 / CONTROL_RATE_HZ, self.control_step)
        g = self.gains
        self.get_logger().info(f"NavigateToGoal server ready. Gains: k_rho={g.k_rho}, "
                               f"k_alpha={g.k_alpha}, k_yaw={g.k_yaw}")  # fmt: skip
        self.get_logger().info(
            f"Tolerances: goal_tolerance={g.goal_tolerance} m, yaw_tolerance={g.yaw_tolerance} "
            f"rad; odometry '{self.odom_topic}', commands '{self._cmd_pub.topic_name}'"
            + ("; use_sim_time: following /clock" if self._guard.sim_time else "")
        )

    @property
    def gains(self) -> Gains:
        """The controller gains and tolerances in force."""
        p = self.params
        return Gains(p["k_rho"], p["k_alpha"], p["k_yaw"], p["goal_tolerance"], p["yaw_tolerance"])

    # ------------------------------------------------------------------ odometry

    def create_odometry_subscription(self) -> Subscription:
        """Subscribe ``odometry/filtered`` (reliable, depth 10) for :meth:`odometry_callback`.

        Returns:
            The subscription.
        """
        return self.create_subscription(Odometry, "odometry/filtered", self.odometry_callback, 10)

    def take_odometry(self) -> None:
        """Called before a control step reads the pose: nothing to do, the executor delivered it."""

    def odometry_callback(self, msg: Odometry) -> None:
        """Keep the latest ``(x, y, yaw)`` and add the step to the active goal's path length.

        Args:
            msg: Odometry in the odom frame; a non-finite position or a non-finite or zero
                quaternion is ignored with a warning.
        """
        pose = msg.pose.pose
        x, y, q = pose.position.x, pose.position.y, pose.orientation
        norm2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(norm2) and norm2 > 0):
            self.get_logger().warn("Ignoring odometry with non-finite pose.",
                                   throttle_duration_sec=1.0)  # fmt: skip
            return
        # geometry_msgs/Quaternion is (x, y, z, w), scipy's scalar-last order; element 2 of the
        # extrinsic "xyz" Euler angles (roll, pitch, yaw) is the heading in the odom plane.
        self.pose = (x, y, float(Rotation.from_quat([q.x, q.y, q.z, q.w]).as_euler("xyz")[2]))
        self._pose_msg = pose
        self.odom_node_ns, self.odom_wall = self.get_clock().now().nanoseconds, time.monotonic()
        run = self.active_goal
        if run is not None:
            if run.last_xy is not None:
                run.total_distance += math.hypot(x - run.last_xy[0], y - run.last_xy[1])
            run.last_xy = (x, y)

    # ------------------------------------------------------------------ action callbacks

    def goal_callback(self, goal: NavigateToGoal.Goal) -> GoalResponse:
        """Accept a valid goal when no other goal is active; log the decision.

        Args:
            goal: ``goal_position`` (m, odom frame; z ignored) and ``final_heading`` (rad).

        Returns:
            ``GoalResponse.ACCEPT`` or ``GoalResponse.REJECT``.
        """
        x, y, heading = goal.goal_position.x, goal.goal_position.y, goal.final_heading
        text = format_goal(x, y, heading)
        problem = goal_problem(x, y, heading, self.params["max_goal_coordinate"])
        if problem is None and self.busy:
            run = self.active_goal
            active = format_goal(*self._target(run)) if run else "a goal being started"
            problem = f"another goal is active ({active}); this server executes one goal at a time"
        if problem is not None:
            self.get_logger().warn(f"Goal rejected: {text}: {problem}.")
            return GoalResponse.REJECT
        self.goal_pending, self.pending_since = True, time.monotonic()
        self._guard.start_watchdog()
        normalized = normalize_heading(heading)
        if normalized != heading:
            text = f"{format_goal(x, y, normalized)} (final_heading {heading!r} rad normalised to "
            text += f"{normalized!r} rad)"
        self.get_logger().info(f"Goal accepted: {text}")
        return GoalResponse.ACCEPT

    def handle_accepted_callback(self, goal_handle: ServerGoalHandle) -> None:
        """Start executing an accepted goal at once.

        Args:
            goal_handle: The accepted goal.
        """
        goal_handle.execute()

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
        """Run one goal: await, without blocking, the control step that ends it.

        Args:
            goal_handle: The accepted goal (rclpy runs this coroutine as an executor task).

        Returns:
            The result: ``success`` and the goal's totals.
        """
        request = goal_handle.request
        run = GoalRun(goal_handle, request.goal_position.x, request.goal_position.y,
                      normalize_heading(request.final_heading))  # fmt: skip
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
        cmd = compute_command(x, y, yaw, *self._target(run), self.gains, run.phase)
        if cmd.phase is Phase.ORIENTATION and run.phase is Phase.POSITION:
            self.get_logger().info(f"Position reached (rho={cmd.rho:.3f} m). Phase 2: orientation"
                                   f" (yaw_error={cmd.yaw_error:.3f} rad).")  # fmt: skip
        elif cmd.phase is not run.phase:
            self.get_logger().warn(f"Robot is {cmd.rho:.3f} m from the goal position. Back to "
                                   "phase 1: position.")  # fmt: skip
        run.phase = cmd.phase
        self.feedback_when_due(run, cmd.rho)
        run.ticks += 1
        if cmd.reached:
            self.finish(run, "succeed")
            return
        self.publish_cmd(cmd.v, cmd.w)
        pose, command = format_pose(x, y, yaw), f"cmd=(v={cmd.v:.2f}, w={cmd.w:.2f})"
        if cmd.phase is Phase.POSITION:
            self.get_logger().info(f"[position] {pose} rho={cmd.rho:.2f} {command}",
                                   throttle_duration_sec=1.0)  # fmt: skip
        else:
            self.get_logger().info(f"[orientation] {pose} yaw_error={cmd.yaw_error:.3f} {command}",
                                   throttle_duration_sec=1.0)  # fmt: skip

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

    def feedback_when_due(self, run: GoalRun, rho: float) -> None:
        """Publish feedback every ``1 / feedback_rate`` s of the node clock (steady in sim time).

        Args:
            run: The active goal.
            rho: Distance to the goal position (m).
        """
        now = self.get_clock().now().nanoseconds
        due = next_feedback(now, run.next_feedback_ns, self.params["feedback_rate"])
        if due is not None:
            run.next_feedback_ns = due
            self.publish_feedback(run, rho)

    def publish_feedback(self, run: GoalRun, rho: float) -> None:
        """Publish the current pose and the straight-line distance remaining.

        Args:
            run: The active goal.
            rho: Distance to the goal position (m).
        """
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
        totals, goal = format_totals(run.total_distance, elapsed), format_goal(*self._target(run))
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
            run.done.set_result(NavigateToGoal.Result(success=end == "succeed",
                total_distance=float(run.total_distance), elapsed_time=float(elapsed)))  # fmt: skip
            if self.active_goal is run:
                self.active_goal = None

    @staticmethod
    def _target(run: GoalRun) -> tuple[float, float, float]:
        """The goal pose of a run.

        Args:
            run: The goal.

        Returns:
            ``(x, y, normalised final heading)``.
        """
        return run.goal_x, run.goal_y, run.goal_yaw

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
