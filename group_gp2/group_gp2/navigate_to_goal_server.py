"""NavigateToGoal action server: drives a differential-drive robot with a two-phase P-controller.

The node subscribes ``odometry/filtered`` (nav_msgs/Odometry), publishes ``cmd_vel``
(geometry_msgs/TwistStamped) from a 20 Hz control timer and serves the ``navigate_to_goal`` action
(group_gp2_interfaces/NavigateToGoal). All names are relative, so the same node works in the root
namespace (GP2: ``/odometry/filtered``, ``/cmd_vel``) and under ``/robotN`` (fleet).

Execution model (see SPEC §4): the node is meant for a ``SingleThreadedExecutor``. The execute
callback is a coroutine that only awaits a future; every control decision (control law, feedback,
cancel, success, odometry checks) happens in the control timer on the node's clock, which follows
``/clock`` under ``use_sim_time``. A second, low-rate timer on the steady (wall) clock keeps cancel,
the odometry wait timeout and the stale-odometry abort working if the node's clock stops (for
example when the simulator dies and ``/clock`` freezes).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from geometry_msgs.msg import Pose, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from group_gp2.controller import (
    CONTROL_RATE_HZ,
    Gains,
    Phase,
    compute_command,
    is_positive_finite,
    yaw_from_quaternion,
)
from group_gp2_interfaces.action import NavigateToGoal

GAIN_PARAMETERS: dict[str, tuple[float, str]] = {
    "k_rho": (0.4, "Proportional gain on distance (linear velocity, phase 1)."),
    "k_alpha": (0.8, "Proportional gain on heading error (angular velocity, phase 1)."),
    "k_yaw": (0.8, "Proportional gain on yaw error (angular velocity, phase 2)."),
    "goal_tolerance": (0.10, "Position tolerance (m)."),
    "yaw_tolerance": (0.05, "Yaw tolerance (rad)."),
}
"""The five controller parameters of the GP2 contract: name -> (default, description)."""

TIMING_PARAMETERS: dict[str, tuple[float, str]] = {
    "odom_wait_timeout": (
        10.0,
        "Seconds (wall clock) a goal waits for the first odometry message before it is aborted.",
    ),
    "odom_timeout": (
        1.0,
        "Seconds without odometry during a goal after which the goal is aborted (with a stop); "
        "under sim time the odometry must be this old on both the node clock and the wall "
        "clock, and the robot holds still while it is old on the node clock only.",
    ),
    "feedback_rate": (2.0, "Feedback rate (Hz) on the node clock; must be within [1, 5]."),
}
"""Robustness parameters beyond the contract: name -> (default, description)."""

FEEDBACK_RATE_RANGE = (1.0, 5.0)
"""Allowed feedback rates (Hz), from the assignment ("no faster than 5 Hz, no slower than 1 Hz")."""

WATCHDOG_PERIOD = 0.1
"""Period (s, steady clock) of the watchdog that works without the node clock."""

LOG_THROTTLE = 1.0
"""Seconds between two throttled progress lines of the control loop."""


def validate_parameter(name: str, value: Any) -> str | None:
    """Check one server parameter value.

    Args:
        name: Parameter name.
        value: Proposed value.

    Returns:
        None when the value is valid, otherwise a human-readable reason.
    """
    if name in GAIN_PARAMETERS or name in ("odom_wait_timeout", "odom_timeout"):
        if not is_positive_finite(value):
            return f"parameter '{name}' must be a finite number > 0, got {value!r}"
    elif name == "feedback_rate":
        low, high = FEEDBACK_RATE_RANGE
        if not is_positive_finite(value) or not low <= value <= high:
            return f"parameter 'feedback_rate' must be within [{low}, {high}] Hz, got {value!r}"
    return None


@dataclass
class _GoalRun:
    """Book-keeping of the goal being executed.

    Attributes:
        handle: The rclpy goal handle.
        goal_x: Goal x (m, odom frame).
        goal_y: Goal y (m, odom frame).
        goal_yaw: Desired final heading (rad).
        done: Completed with the result by whichever path ends the goal.
        start_wall: ``time.monotonic()`` at the start of execution.
        phase: Phase of the previous control tick.
        total_distance: Path length integrated from odometry during the goal (m).
        last_xy: Last odometry position used for the path integration.
        ticks: Control ticks that ran the control law for this goal (0 = no fresh odometry yet).
        next_feedback_ns: Node-clock time (ns) at or after which the next feedback is due.
        waiting_since_wall: Steady time when waiting for odometry started.
    """

    handle: ServerGoalHandle
    goal_x: float
    goal_y: float
    goal_yaw: float
    done: Future
    start_wall: float = field(default_factory=time.monotonic)
    phase: Phase = Phase.POSITION
    total_distance: float = 0.0
    last_xy: tuple[float, float] | None = None
    ticks: int = 0
    next_feedback_ns: int | None = None
    waiting_since_wall: float = field(default_factory=time.monotonic)

    def describe(self) -> str:
        """Format the goal the way the course's log shows it.

        Returns:
            ``"(x, y, final_heading=h)"`` with two decimals.
        """
        return _describe_goal(self.goal_x, self.goal_y, self.goal_yaw)


def _describe_goal(x: float, y: float, heading: float) -> str:
    """Format a goal the way the course's log shows it.

    Args:
        x: Goal x (m).
        y: Goal y (m).
        heading: Final heading (rad).

    Returns:
        ``"(x, y, final_heading=h)"`` with two decimals.
    """
    return f"({x:.2f}, {y:.2f}, final_heading={heading:.2f})"


class NavigateToGoalServer(Node):
    """Action server ``navigate_to_goal`` that drives the robot to a pose with a P-controller.

    Goal policy: one goal at a time. A goal that arrives while another one is accepted or
    executing is rejected with a logged reason; so are goals with NaN or infinite fields.
    """

    def __init__(self, node_name: str = "navigate_to_goal_server", **node_kwargs: Any) -> None:
        """Create the node, its parameters, topics, timers and the action server.

        Args:
            node_name: ROS node name.
            **node_kwargs: Forwarded to ``rclpy.node.Node`` (``namespace``, ``context``,
                ``parameter_overrides``, ...), so several servers can share a process.

        Raises:
            ValueError: When a gain, tolerance or timing parameter is invalid.
        """
        super().__init__(node_name, **node_kwargs)
        for name, (default, description) in {**GAIN_PARAMETERS, **TIMING_PARAMETERS}.items():
            # dynamic_typing: "k_rho:=1" (an integer) is accepted like 1.0; anything that is not
            # a finite positive number is refused by validate_parameter with a clear reason.
            self.declare_parameter(
                name, default, ParameterDescriptor(description=description, dynamic_typing=True)
            )
        names = [*GAIN_PARAMETERS, *TIMING_PARAMETERS]
        values = {name: self.get_parameter(name).value for name in names}
        errors = [r for r in (validate_parameter(n, v) for n, v in values.items()) if r]
        if errors:
            message = "Invalid server parameters: " + "; ".join(errors)
            self.get_logger().error(message)
            # Nothing else exists yet: release the bare node so it does not linger in the context.
            Node.destroy_node(self)
            raise ValueError(message)
        self._params: dict[str, float] = {k: float(v) for k, v in values.items()}
        self._gains = Gains(**{k: self._params[k] for k in GAIN_PARAMETERS})
        # Validated again on every change; an invalid value is refused with the reason.
        self.add_on_set_parameters_callback(self._on_set_parameters)

        # Latest odometry state, kept independent of any goal.
        self._pose: tuple[float, float, float] | None = None
        self._odom_pose_msg = Pose()
        self._odom_node_time_ns: int | None = None
        self._odom_wall: float | None = None
        self._odom_announced = False

        self._run: _GoalRun | None = None
        # True between goal acceptance and the start of execution (reserves the single slot).
        self._goal_pending = False
        self._pending_since = 0.0
        self._last_tick_wall = time.monotonic()

        self._cmd_pub = self.create_publisher(TwistStamped, "cmd_vel", 10)
        odom_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._odom_sub = self.create_subscription(
            Odometry, "odometry/filtered", self._on_odometry, odom_qos
        )
        self._action_server = ActionServer(
            self,
            NavigateToGoal,
            "navigate_to_goal",
            execute_callback=self._execute_callback,
            goal_callback=self._goal_callback,
            handle_accepted_callback=self._handle_accepted_callback,
            cancel_callback=self._cancel_callback,
        )
        # The control loop runs on the node clock: under use_sim_time it follows /clock.
        self._control_timer = self.create_timer(1.0 / CONTROL_RATE_HZ, self._control_tick)
        # The watchdog runs on the steady clock so it still fires when /clock stops.
        self._watchdog_timer = self.create_timer(
            WATCHDOG_PERIOD, self._watchdog_tick, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        g = self._gains
        self.get_logger().info(
            f"NavigateToGoal server ready. Gains: k_rho={g.k_rho}, k_alpha={g.k_alpha}, "
            f"k_yaw={g.k_yaw}"
        )
        self.get_logger().info(
            f"Tolerances: goal_tolerance={g.goal_tolerance} m, "
            f"yaw_tolerance={g.yaw_tolerance} rad; "
            f"odometry '{self._odom_sub.topic_name}', commands '{self._cmd_pub.topic_name}', "
            f"feedback {self._params['feedback_rate']} Hz"
        )

    # ------------------------------------------------------------------ parameters

    @property
    def gains(self) -> Gains:
        """The controller gains and tolerances currently in force."""
        return self._gains

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate a parameter change before rclpy applies it.

        Args:
            parameters: The parameters about to be set.

        Returns:
            ``successful=False`` with the reason when any value is invalid; the whole change is
            then refused and the previous values stay in force.
        """
        updates: dict[str, float] = {}
        errors: list[str] = []
        for param in parameters:
            if param.name not in self._params:
                continue
            reason = validate_parameter(param.name, param.value)
            if reason:
                errors.append(reason)
            else:
                updates[param.name] = float(param.value)
        if errors:
            reason = "; ".join(errors)
            self.get_logger().error(f"Rejected parameter change: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self._params.update(updates)
        self._gains = Gains(**{k: self._params[k] for k in GAIN_PARAMETERS})
        if updates:
            self.get_logger().info(f"Parameters updated: {updates}")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ odometry

    def _on_odometry(self, msg: Odometry) -> None:
        """Keep the latest (x, y, yaw) and integrate the path length of the active goal.

        Args:
            msg: The odometry message.
        """
        position = msg.pose.pose.position
        q = msg.pose.pose.orientation
        # geometry_msgs/Quaternion is (x, y, z, w), the scalar-last order scipy expects; the
        # z component of the extrinsic "xyz" Euler angles is the heading in the odom plane.
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in (position.x, position.y, yaw)):
            self.get_logger().warn(
                "Ignoring odometry with non-finite pose.", throttle_duration_sec=LOG_THROTTLE
            )
            return
        self._pose = (position.x, position.y, yaw)
        self._odom_pose_msg = msg.pose.pose
        self._odom_node_time_ns = self.get_clock().now().nanoseconds
        self._odom_wall = time.monotonic()
        run = self._run
        if run is not None:
            if run.last_xy is not None:
                run.total_distance += math.hypot(
                    position.x - run.last_xy[0], position.y - run.last_xy[1]
                )
            run.last_xy = (position.x, position.y)

    # ------------------------------------------------------------------ action callbacks

    def _goal_callback(self, goal: NavigateToGoal.Goal) -> GoalResponse:
        """Accept a valid goal when no other goal is active; log the decision.

        Args:
            goal: The requested goal.

        Returns:
            ``GoalResponse.ACCEPT`` or ``GoalResponse.REJECT``.
        """
        x, y, heading = goal.goal_position.x, goal.goal_position.y, goal.final_heading
        text = _describe_goal(x, y, heading)
        if not all(math.isfinite(v) for v in (x, y, heading)):
            self.get_logger().warn(
                f"Goal rejected: {text}: goal_position.x/y and final_heading must be finite."
            )
            return GoalResponse.REJECT
        if self._run is not None or self._goal_pending:
            active = self._run.describe() if self._run is not None else "a goal being started"
            self.get_logger().warn(
                f"Goal rejected: {text}: another goal is active ({active}); "
                "this server executes one goal at a time."
            )
            return GoalResponse.REJECT
        # Reserve the single slot now: execution starts only after the response is sent.
        self._goal_pending = True
        self._pending_since = time.monotonic()
        self.get_logger().info(f"Goal accepted: {text}")
        return GoalResponse.ACCEPT

    def _handle_accepted_callback(self, goal_handle: ServerGoalHandle) -> None:
        """Start executing an accepted goal right away.

        Args:
            goal_handle: The accepted goal.
        """
        goal_handle.execute()

    def _cancel_callback(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        """Accept every cancel request (rclpy's default rejects them).

        The goal is not stopped here: the next control tick (within 50 ms) sees the request,
        stops the robot and finalises the goal as canceled.

        Args:
            goal_handle: The goal to cancel.

        Returns:
            ``CancelResponse.ACCEPT``.
        """
        self.get_logger().warn("Cancel requested. Stopping the robot and finalizing the goal.")
        return CancelResponse.ACCEPT

    async def _execute_callback(self, goal_handle: ServerGoalHandle) -> NavigateToGoal.Result:
        """Run one goal: wait, without blocking, until a control tick finalises it.

        The coroutine only awaits ``run.done``; the control timer (and the watchdog) complete that
        future on every terminal path. The robot is stopped again on the way out, whatever
        happened, including an exception or the task being dropped at shutdown.

        Args:
            goal_handle: The goal to execute.

        Returns:
            The result: ``success`` and the totals of this goal.
        """
        goal = goal_handle.request
        run = _GoalRun(
            handle=goal_handle,
            goal_x=goal.goal_position.x,
            goal_y=goal.goal_position.y,
            goal_yaw=goal.final_heading,
            done=Future(),
        )
        if self._pose is not None:
            run.last_xy = (self._pose[0], self._pose[1])
        self._run = run
        self._goal_pending = False
        try:
            return await run.done
        finally:
            self.publish_stop()
            if self._run is run:
                self._run = None

    # ------------------------------------------------------------------ control loop

    def _control_tick(self) -> None:
        """One 50 ms control iteration on the node clock.

        Order matters: cancel first (a cancel always wins over success), then the odometry checks,
        then the control law, feedback and the success test. Any exception stops the robot and
        aborts the goal instead of leaving the last command running.
        """
        self._last_tick_wall = time.monotonic()
        run = self._run
        if run is None or run.done.done():
            return
        try:
            self._step(run)
        except Exception as exc:  # any failure must stop the robot
            self._finish(run, "abort", f"control loop error: {exc!r}")

    def _step(self, run: _GoalRun) -> None:
        """Advance the active goal by one control tick.

        Args:
            run: The active goal.
        """
        # Cancel handling: checked on every iteration before anything is commanded.
        if run.handle.is_cancel_requested:
            self._finish(run, "cancel")
            return
        if self._pose is None or self._odom_node_time_ns is None:
            self._wait_for_odometry(run)
            return
        if not self._odom_announced:
            self._odom_announced = True
            self.get_logger().info("First odometry received. Control loop active.")
        age = (self.get_clock().now().nanoseconds - self._odom_node_time_ns) * 1e-9
        if age > self._params["odom_timeout"] and run.ticks == 0:
            # Odometry was stale before this goal started (e.g. the simulator restarts): that is
            # the bounded wait for odometry, not a dropout during the goal.
            self._wait_for_odometry(run)
            return
        if age > self._params["odom_timeout"]:
            # Old on the node clock. Under a simulator faster than real time a starved process
            # sees that after a short stall (the /clock backlog is read before the odometry
            # backlog), so abort only when the odometry is old on the wall clock as well, and
            # hold still meanwhile rather than drive on an old pose.
            wall_age = time.monotonic() - (self._odom_wall or 0.0)
            if wall_age > self._params["odom_timeout"]:
                self._finish(
                    run,
                    "abort",
                    f"odometry on '{self._odom_sub.topic_name}' is stale ({age:.2f} s old on "
                    f"the node clock, {wall_age:.2f} s of wall time > "
                    f"odom_timeout={self._params['odom_timeout']} s)",
                )
                return
            self._publish_cmd(0.0, 0.0)
            x, y, _ = self._pose
            # Feedback goes on (the last pose is still the best known), so clients see progress.
            self._maybe_publish_feedback(run, math.hypot(run.goal_x - x, run.goal_y - y))
            self.get_logger().warn(
                f"Odometry is {age:.2f} s old on the node clock but {wall_age:.2f} s of wall "
                "time: holding still until it catches up.",
                throttle_duration_sec=LOG_THROTTLE,
            )
            return

        # Two-phase transition: phase 1 (drive to the position) until rho <= goal_tolerance, then
        # phase 2 (turn in place to final_heading). The phase is re-decided every tick from the
        # previous one, with hysteresis so it does not chatter at the boundary, and falls back to
        # phase 1 if the robot drifts out (controller.next_phase). Success needs both
        # tolerances on this same odometry sample.
        x, y, yaw = self._pose
        cmd = compute_command(
            x, y, yaw, run.goal_x, run.goal_y, run.goal_yaw, self._gains, run.phase
        )
        self._log_phase_change(run, cmd.phase, cmd.rho, cmd.yaw_error)
        run.phase = cmd.phase
        self._maybe_publish_feedback(run, cmd.rho)
        run.ticks += 1
        if cmd.reached:
            self._finish(run, "succeed")
            return
        self._publish_cmd(cmd.v, cmd.w)
        pose_text = f"pose=({x:.2f}, {y:.2f}, yaw={yaw:.2f})"
        cmd_text = f"cmd=(v={cmd.v:.2f}, w={cmd.w:.2f})"
        if cmd.phase is Phase.POSITION:
            self.get_logger().info(
                f"[position] {pose_text} rho={cmd.rho:.2f} {cmd_text}",
                throttle_duration_sec=LOG_THROTTLE,
            )
        else:
            self.get_logger().info(
                f"[orientation] {pose_text} yaw_error={cmd.yaw_error:.3f} {cmd_text}",
                throttle_duration_sec=LOG_THROTTLE,
            )

    def _wait_for_odometry(self, run: _GoalRun) -> None:
        """Handle a tick of a goal that has no odometry yet: hold still, bounded wait.

        Args:
            run: The active goal.
        """
        waited = time.monotonic() - run.waiting_since_wall
        if waited > self._params["odom_wait_timeout"]:
            self._finish(
                run,
                "abort",
                f"no odometry on '{self._odom_sub.topic_name}' within "
                f"odom_wait_timeout={self._params['odom_wait_timeout']} s",
            )
            return
        self.get_logger().warn(
            f"Waiting for odometry on '{self._odom_sub.topic_name}'...",
            throttle_duration_sec=LOG_THROTTLE,
        )

    def _watchdog_tick(self) -> None:
        """Steady-clock backstop for when the node clock stops advancing.

        When the control timer has not run for longer than ``odom_timeout`` of wall time (for
        example ``/clock`` froze because the simulator died), this handles cancel requests, the
        odometry wait timeout and stale odometry, so a goal can never hang with the robot moving.
        """
        run = self._run
        if run is None and self._goal_pending and time.monotonic() - self._pending_since > 5.0:
            # An accepted goal whose execution never started (rclpy failed to create its handle)
            # must not block the single goal slot forever.
            self.get_logger().warn("Accepted goal never started executing; freeing the goal slot.")
            self._goal_pending = False
        if run is None or run.done.done():
            return
        if time.monotonic() - self._last_tick_wall <= self._params["odom_timeout"]:
            return  # the control loop is alive and does all of this itself
        try:
            if run.handle.is_cancel_requested:
                self._finish(run, "cancel")
            elif self._odom_wall is None or run.ticks == 0:
                self._wait_for_odometry(run)
            elif time.monotonic() - self._odom_wall > self._params["odom_timeout"]:
                self._finish(
                    run,
                    "abort",
                    f"odometry on '{self._odom_sub.topic_name}' is stale and the node clock "
                    "stopped (is the simulator / /clock still running?)",
                )
        except Exception as exc:  # any failure must stop the robot
            self._finish(run, "abort", f"watchdog error: {exc!r}")

    def _maybe_publish_feedback(self, run: _GoalRun, rho: float) -> None:
        """Publish feedback when it is due: every ``1 / feedback_rate`` s of the node clock.

        The schedule is kept on the node clock rather than by counting ticks, so feedback stays
        steady in sim time even when a starved process skips a control tick; it never bursts to
        catch up.

        Args:
            run: The active goal.
            rho: Distance to the goal position (m).
        """
        now = self.get_clock().now().nanoseconds
        # Half a control period of slack: ticks jitter around the grid the schedule started on.
        half_tick = round(0.5e9 / CONTROL_RATE_HZ)
        if run.next_feedback_ns is not None and now + half_tick < run.next_feedback_ns:
            return
        period = round(1e9 / self._params["feedback_rate"])
        # A tick lands up to one period late; keep the grid instead of drifting by that much.
        base = now if run.next_feedback_ns is None else run.next_feedback_ns
        run.next_feedback_ns = base + period if base + period > now else now + period
        self._publish_feedback(run, rho)

    def _log_phase_change(self, run: _GoalRun, phase: Phase, rho: float, yaw_error: float) -> None:
        """Log a phase transition (they are rare thanks to the hysteresis).

        Args:
            run: The active goal.
            phase: The phase decided for this tick.
            rho: Distance to the goal position (m).
            yaw_error: Final yaw error (rad).
        """
        if phase is run.phase:
            return
        if phase is Phase.ORIENTATION:
            self.get_logger().info(
                f"Position reached (rho={rho:.3f} m). Phase 2: orientation "
                f"(yaw_error={yaw_error:.3f} rad)."
            )
        else:
            self.get_logger().warn(
                f"Robot is {rho:.3f} m from the goal position. Back to phase 1: position."
            )

    # ------------------------------------------------------------------ outputs

    def _publish_cmd(self, v: float, w: float) -> None:
        """Publish a velocity command stamped with the node clock.

        Args:
            v: Linear velocity (m/s).
            w: Angular velocity (rad/s).
        """
        msg = TwistStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "base_link"
        msg.twist.linear.x = float(v)
        msg.twist.angular.z = float(w)
        self._cmd_pub.publish(msg)

    def publish_stop(self) -> None:
        """Publish a zero-velocity command (no-op once the context is shut down)."""
        if self.context.ok():
            self._publish_cmd(0.0, 0.0)

    def _publish_feedback(self, run: _GoalRun, rho: float) -> None:
        """Publish the current pose and the straight-line distance remaining.

        Args:
            run: The active goal.
            rho: Distance to the goal position (m).
        """
        feedback = NavigateToGoal.Feedback()
        feedback.current_pose = self._odom_pose_msg
        feedback.distance_remaining = float(rho)
        run.handle.publish_feedback(feedback)

    def _finish(self, run: _GoalRun, outcome: str, reason: str = "") -> None:
        """End the goal on any terminal path: stop the robot, set the state, complete the future.

        Args:
            run: The goal to end.
            outcome: ``"succeed"``, ``"cancel"`` or ``"abort"``.
            reason: Why the goal is aborted (for ``"abort"``).
        """
        if run.done.done():
            return
        # Zero command first, before anything that could fail.
        self.publish_stop()
        elapsed = time.monotonic() - run.start_wall
        result = NavigateToGoal.Result(
            success=outcome == "succeed",
            total_distance=float(run.total_distance),
            elapsed_time=float(elapsed),
        )
        totals = f"total_distance={run.total_distance:.2f}, elapsed_time={elapsed:.2f}s"
        transition: Callable[[], None]
        if outcome == "succeed":
            transition = run.handle.succeed
            self.get_logger().info(f"Goal reached: {run.describe()} ({totals})")
        elif outcome == "cancel":
            transition = run.handle.canceled
            self.get_logger().info(f"Goal canceled: {totals}")
        else:
            transition = run.handle.abort
            self.get_logger().error(f"Goal aborted: {run.describe()}: {reason} ({totals})")
        try:
            if run.handle.is_active:
                transition()
        finally:
            run.done.set_result(result)
            if self._run is run:
                self._run = None

    def abort_active_goal(self, reason: str) -> bool:
        """Stop the robot and abort the active goal, if any (used at shutdown).

        Args:
            reason: Logged with the abort.

        Returns:
            True when a goal was aborted.
        """
        run = self._run
        self.publish_stop()
        if run is None or run.done.done():
            return False
        self._finish(run, "abort", reason)
        return True

    @property
    def busy(self) -> bool:
        """True while a goal is accepted or executing."""
        return self._run is not None or self._goal_pending

    def destroy_node(self) -> None:
        """Stop the robot and abort any active goal before the node goes away."""
        self.abort_active_goal("server node shutting down")
        self._action_server.destroy()
        super().destroy_node()
