"""NavigateToGoal action server: drives a differential-drive robot with a two-phase P-controller.

The node subscribes ``odometry/filtered`` (nav_msgs/Odometry), publishes ``cmd_vel``
(geometry_msgs/TwistStamped) from a 20 Hz control timer and serves the ``navigate_to_goal`` action
(group_gp2_interfaces/NavigateToGoal). All names are relative, so the same node works in the root
namespace (GP2: ``/odometry/filtered``, ``/cmd_vel``) and under ``/robotN`` (fleet).

Execution model (docs/DESIGN.md §4): the node is meant for a ``SingleThreadedExecutor``. The execute
callback is a coroutine that only awaits a future; every control decision (control law, feedback,
cancel, success, odometry checks) happens in the control timer on the node's clock, which follows
``/clock`` under ``use_sim_time``. A second, low-rate timer on the steady (wall) clock, running only
while a goal is accepted or executing, keeps cancel, feedback, the odometry wait timeout and the
time rules working when the node's clock stops. An idle server does little per wake-up: the
odometry callback stores the pose (its yaw is computed when a tick needs it), and throttled log
lines are checked before rclpy's logger is called.

Time (see :mod:`group_gp2.timing`, which holds the rules): under ``use_sim_time`` a ``/clock``
that stops while it still has a publisher means the simulator is paused or starved, so the robot's
world is frozen too: the goal holds still (zero command; feedback from the last pose continues on
the wall clock, so ``ros2 action send_goal`` and cancel keep working), a throttled warning says so,
and the goal is aborted only after ``clock_pause_timeout`` of wall time. A ``/clock`` that stopped
and has no publisher any more (the simulator is gone) aborts after ``odom_timeout``. Odometry that
is stale while ``/clock`` advances is the real fault and aborts after ``odom_timeout``.

Goals: NaN / infinite fields and coordinates beyond ``max_goal_coordinate`` are rejected with the
reason logged; ``final_heading`` is normalised once to ``[-pi, pi]`` on acceptance (the per-tick
``atan2(sin, cos)`` wrap cannot recover a heading such as ``1e300``). All parameters are doubles:
an integer override (``goal_tolerance:=1``) is stored as ``1.0``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from geometry_msgs.msg import Pose, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rclpy.timer import Timer

from group_gp2.controller import (
    CONTROL_RATE_HZ,
    Gains,
    Phase,
    compute_command,
    format_goal,
    format_pose,
    format_totals,
    goal_problem,
    is_positive_finite,
    normalize_heading,
    parameter_table,
    yaw_from_quaternion,
)
from group_gp2.timing import Cause, Decision, Limits, TimeState, Verdict, decide
from group_gp2_interfaces.action import NavigateToGoal

GAIN_PARAMETERS: dict[str, tuple[float, str]] = parameter_table(Gains)
"""The five controller parameters of the GP2 contract: name -> (default, description).

Derived from :class:`group_gp2.controller.Gains`, where each default is written once.
"""

TIMING_PARAMETERS: dict[str, tuple[float, str]] = {
    **parameter_table(Limits),
    "feedback_rate": (
        2.0,
        "Feedback rate (Hz) on the node clock (on the wall clock while the node clock is "
        "stopped); must be within [1, 5].",
    ),
    "max_goal_coordinate": (
        1.0e6,
        "Largest accepted |x| and |y| of a goal position (m, odom frame); farther goals are "
        "rejected.",
    ),
}
"""Robustness parameters beyond the contract: name -> (default, description).

The time limits come from :class:`group_gp2.timing.Limits`; the feedback rate and the goal range
are used by this node only and are defined here.
"""

POSITIVE_PARAMETERS = (*GAIN_PARAMETERS, *parameter_table(Limits), "max_goal_coordinate")
"""Parameters that must be finite and > 0."""

DOUBLE_PARAMETERS = (*GAIN_PARAMETERS, *TIMING_PARAMETERS)
"""Every parameter of this server: all doubles (an integer value is converted)."""

FEEDBACK_RATE_RANGE = (1.0, 5.0)
"""Allowed feedback rates (Hz), from the assignment ("no faster than 5 Hz, no slower than 1 Hz")."""

WATCHDOG_PERIOD = 0.1
"""Period (s, steady clock) of the watchdog that works without the node clock."""

CONTROL_STALL = 0.25
"""Wall seconds without a control tick after which the watchdog takes over (5 control periods).

Under sim time the node clock must have stalled that long too: a slow simulator (say 0.1x real
time) spaces the control ticks far apart in wall time, and that is not a stall.
"""

ODOM_QUEUE_DEPTH = 10
"""Depth of the ``odometry/filtered`` subscription (reliable, keep last)."""

CLOCK_TOPIC = "/clock"
"""The topic the node clock follows under ``use_sim_time``."""

LOG_THROTTLE = 1.0
"""Seconds between two throttled progress lines of the control loop."""

PAUSE_LOG_THROTTLE = 5.0
"""Seconds between two warnings while a goal holds on a paused ``/clock`` (it may last a minute)."""


class Throttle:
    """Rate limit of one log line: the first call is due, then one call per ``period`` seconds.

    The rule of rclpy's ``throttle_duration_sec`` filter (per call site, on the steady clock),
    checked before the logger is called: rclpy looks up the caller's frame on every call, even
    one its throttle then drops, which cost 12 % of a driving server's time.

    Attributes:
        period: Seconds between two due calls.
        last: Time (s) of the last due call, None before the first one.
    """

    def __init__(self, period: float) -> None:
        """Start with the first call due.

        Args:
            period: Seconds between two due calls (``LOG_THROTTLE``, ``PAUSE_LOG_THROTTLE``).
        """
        self.period = period
        self.last: float | None = None

    def due(self, now: float) -> bool:
        """Tell whether the line is logged now, and if so, restart the period.

        Args:
            now: The current time (s) on a monotonic clock (``time.monotonic()``).

        Returns:
            True on the first call and when ``period`` seconds have passed since the last due
            call; False otherwise.
        """
        if self.last is not None and now < self.last + self.period:
            return False
        self.last = now
        return True


def validate_parameter(name: str, value: Any) -> str | None:
    """Check one server parameter value.

    Args:
        name: A parameter name; names without a rule here (``use_sim_time``) always pass.
        value: The value about to be set, of any type (the parameters are dynamically typed).

    Returns:
        None when the value is valid, otherwise a human-readable reason.
    """
    if name in POSITIVE_PARAMETERS:
        if not is_positive_finite(value):
            return f"parameter '{name}' must be a finite number > 0, got {value!r}"
    elif name == "feedback_rate":
        low, high = FEEDBACK_RATE_RANGE
        if not is_positive_finite(value) or not low <= value <= high:
            return f"parameter 'feedback_rate' must be within [{low}, {high}] Hz, got {value!r}"
    return None


def as_double_parameters(parameters: list[Parameter]) -> list[Parameter]:
    """Turn integer values of this server's parameters into doubles (``1`` -> ``1.0``).

    Used as the node's pre-set parameters callback, so ``goal_tolerance:=1`` on the command
    line, from a launch argument or from ``ros2 param set`` keeps the parameter a double.

    Args:
        parameters: The parameters about to be set.

    Returns:
        The same list with integers of the server's parameters replaced by doubles.
    """
    return [
        Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
        if p.name in DOUBLE_PARAMETERS and p.type_ is Parameter.Type.INTEGER
        else p
        for p in parameters
    ]


class SampledByTheNode(CallbackGroup):
    """Callback group of a subscription that the node samples itself: never run by an executor.

    The executor leaves entities whose group cannot execute out of its wait set, so it neither
    wakes up for their messages nor takes them; the messages wait in the subscription's queue
    until the node takes them (``NavigateToGoalServer._take_pending_odometry``).
    """

    def can_execute(self, entity: object) -> bool:
        """Never: the node takes the messages itself.

        Args:
            entity: The subscription.

        Returns:
            False.
        """
        return False

    def beginning_execution(self, entity: object) -> bool:
        """Never: the node takes the messages itself.

        Args:
            entity: The subscription.

        Returns:
            False.
        """
        return False

    def ending_execution(self, entity: object) -> None:
        """Nothing to release (nothing ever began).

        Args:
            entity: The subscription.
        """


class GoalEnd(Enum):
    """The three terminal paths of a goal (the server's ``_finish``).

    Each one stops the robot first; ``result.success`` is true for ``SUCCEED`` only, and the
    result carries the partial totals on the other two.
    """

    SUCCEED = "succeed"
    """Both tolerances held on one odometry sample: ``goal_handle.succeed()``."""
    CANCEL = "cancel"
    """The client's cancel request was seen by a control tick or the watchdog: ``canceled()``."""
    ABORT = "abort"
    """A time rule, an error in the control loop or the node's shutdown ended it: ``abort()``."""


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
        last_feedback_wall: Steady time of the last feedback (paces it while the clock is stopped).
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
    last_feedback_wall: float = 0.0
    waiting_since_wall: float = field(default_factory=time.monotonic)

    def describe(self) -> str:
        """Format the goal for the server's log, with the heading as normalised on acceptance.

        Returns:
            The :func:`group_gp2.controller.format_goal` text, e.g.
            ``"(5.00, 0.00, final_heading=0.00)"``.
        """
        return format_goal(self.goal_x, self.goal_y, self.goal_yaw)


class NavigateToGoalServer(Node):
    """Action server ``navigate_to_goal`` that drives the robot to a pose with a P-controller.

    Goal policy: one goal at a time. A goal that arrives while another one is accepted or
    executing is rejected with a logged reason; so are goals with NaN or infinite fields and
    goals beyond ``max_goal_coordinate``.
    """

    def __init__(self, node_name: str = "navigate_to_goal_server", **node_kwargs: Any) -> None:
        """Create the node, its parameters, topics, timers and the action server.

        Args:
            node_name: ROS node name (the contract's ``navigate_to_goal_server`` by default).
            **node_kwargs: Forwarded to ``rclpy.node.Node`` (``namespace``, ``context``,
                ``parameter_overrides``, ...), so several servers can share a process.

        Raises:
            ValueError: When a gain, tolerance or timing parameter is invalid.
        """
        super().__init__(node_name, **node_kwargs)
        # Every later change of an integer value is turned into a double before it is set.
        self.add_pre_set_parameters_callback(as_double_parameters)
        for name, (default, description) in {**GAIN_PARAMETERS, **TIMING_PARAMETERS}.items():
            # dynamic_typing: "k_rho:=1" (an integer) is accepted like 1.0 and stored as a
            # double just below; anything that is not a number in range is refused by
            # validate_parameter with a clear reason.
            self.declare_parameter(
                name, default, ParameterDescriptor(description=description, dynamic_typing=True)
            )
        # Overrides are applied at declaration, which skips the pre-set callback: convert
        # integers here (set_parameters runs the callback), so the parameter type stays double.
        integers = [
            self.get_parameter(n)
            for n in DOUBLE_PARAMETERS
            if self.get_parameter(n).type_ is Parameter.Type.INTEGER
        ]
        if integers:
            self.set_parameters(integers)
        values = {name: self.get_parameter(name).value for name in DOUBLE_PARAMETERS}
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

        # Latest odometry state, kept independent of any goal. The yaw is computed from
        # _odom_quat only when a tick needs it (see _latest_pose): odometry arrives at 20 Hz per
        # robot whether or not a goal runs.
        self._odom_xy: tuple[float, float] | None = None
        self._odom_quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
        self._pose: tuple[float, float, float] | None = None
        self._odom_pose_msg = Pose()
        # One rate limit per throttled log line, keyed by the line (see _log_due).
        self._throttles: dict[str, Throttle] = {}
        self._odom_node_time_ns: int | None = None
        self._odom_wall: float | None = None
        self._odom_announced = False

        # Advance tracking of the node clock, on the wall clock (see _note_clock).
        self._clock_seen_ns: int | None = None
        self._clock_advanced_wall = time.monotonic()
        self._clock_running_since = self._clock_advanced_wall

        self._run: _GoalRun | None = None
        # True between goal acceptance and the start of execution (reserves the single slot).
        self._goal_pending = False
        self._pending_since = 0.0
        self._last_tick_wall = time.monotonic()
        # Node-clock time of the last control tick that found no goal (see _execute_callback).
        self._idle_tick_ns: int | None = None

        # No QoS event handlers (incompatible QoS / type) on the command publisher: each one is a
        # waitable that every executor round adds to its wait set and polls. The odometry
        # subscription keeps rclpy's default one: a best-effort odometry source is the classic
        # silent mismatch, and its warning names the topic. Depth 100: a recorder that falls
        # behind a lockstep sim running many times faster than real time still gets every command.
        self._cmd_pub = self.create_publisher(
            TwistStamped,
            "cmd_vel",
            100,
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False),
        )
        odom_qos = QoSProfile(depth=ODOM_QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self._odom_sub = self.create_subscription(
            Odometry,
            "odometry/filtered",
            self._on_odometry,
            odom_qos,
            callback_group=SampledByTheNode(),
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
        # The watchdog (see _watchdog_tick) exists only while a goal is accepted or executing:
        # every timer of the node is in every wait set the executor builds. (The control timer
        # stays for the node's life: its 50 ms grid starts at node creation.)
        self._watchdog_timer: Timer | None = None
        # The /parameter_events publisher rclpy made for the node: no QoS event handlers either.
        for publisher in list(self.publishers):
            if publisher.topic_name == "/parameter_events":
                for handler in publisher.event_handlers:
                    self.remove_waitable(handler)
                    handler.destroy()
                publisher.event_handlers = []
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
        self.get_logger().info(
            f"Time limits: odom_timeout={self._params['odom_timeout']} s, "
            f"odom_wait_timeout={self._params['odom_wait_timeout']} s, "
            f"clock_pause_timeout={self._params['clock_pause_timeout']} s"
            + (" (use_sim_time: following /clock)" if self._sim_time else "")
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
        """Keep the latest pose and integrate the path length of the active goal.

        The yaw of the pose is computed when a control tick needs it (:meth:`_latest_pose`).

        Args:
            msg: An ``odometry/filtered`` message (pose in the odom frame); one with a
                non-finite position or an orientation that is not a finite, non-zero quaternion
                is ignored with a throttled warning.
        """
        pose = msg.pose.pose
        position = pose.position
        q = pose.orientation
        px, py, quat = position.x, position.y, (q.x, q.y, q.z, q.w)
        norm2 = quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3]
        # A finite quaternion of finite, non-zero norm has a finite yaw (scipy normalises it).
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(norm2) and norm2 > 0):
            if self._log_due("odometry"):
                self.get_logger().warn("Ignoring odometry with non-finite pose.")
            return
        self._odom_xy = (px, py)
        self._odom_quat = quat
        self._pose = None
        self._odom_pose_msg = pose
        self._odom_node_time_ns = self.get_clock().now().nanoseconds
        self._odom_wall = time.monotonic()
        run = self._run
        if run is not None:
            if run.last_xy is not None:
                run.total_distance += math.hypot(
                    position.x - run.last_xy[0], position.y - run.last_xy[1]
                )
            run.last_xy = (position.x, position.y)

    def _take_pending_odometry(self) -> None:
        """Handle every odometry message that has arrived since the last call, in order.

        The odometry subscription is sampled by the control loop, not by the executor (its
        callback group, :class:`SampledByTheNode`, keeps it out of every wait set): each control
        tick, and the watchdog, take what has arrived first. So a tick always runs on the newest
        sample, also when the ``/clock`` of a boundary and the odometry of that boundary arrive
        together (the executor serves ready timers before ready subscriptions: measured on the
        Drake sim in lockstep, about 2 % of ticks ran on the previous sample), and the executor
        does not wake up once per odometry message (at 25 servers per process those rounds were
        most of the host's time). ``take_message`` on the subscription handle is what rclpy's
        executor itself calls; the queue (``ODOM_QUEUE_DEPTH``) holds 0.5 s at 20 Hz.
        """
        sub = self._odom_sub
        for _ in range(ODOM_QUEUE_DEPTH):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self._on_odometry(taken[0])

    def _latest_pose(self) -> tuple[float, float, float] | None:
        """The latest odometry pose as (x, y, yaw), the yaw computed once per message.

        Returns:
            ``(x, y, yaw)`` in the odom frame (m, m, rad in ``[-pi, pi]``), or None before the
            first valid odometry message.
        """
        if self._pose is None and self._odom_xy is not None:
            # geometry_msgs/Quaternion is (x, y, z, w), the scalar-last order scipy expects; the
            # z component of the extrinsic "xyz" Euler angles is the heading in the odom plane.
            self._pose = (*self._odom_xy, yaw_from_quaternion(*self._odom_quat))
        return self._pose

    def _log_due(self, line: str, period: float = LOG_THROTTLE) -> bool:
        """Throttle one log line, checked before the message is formatted and logged.

        Args:
            line: Which line (one rate limit per line, like rclpy's per call site).
            period: Seconds between two lines (used when the line's limit is created).

        Returns:
            True when the line is to be logged now.
        """
        throttle = self._throttles.get(line)
        if throttle is None:
            throttle = self._throttles[line] = Throttle(period)
        return throttle.due(time.monotonic())

    # ------------------------------------------------------------------ action callbacks

    def _goal_callback(self, goal: NavigateToGoal.Goal) -> GoalResponse:
        """Accept a valid goal when no other goal is active; log the decision.

        Args:
            goal: The request: ``goal_position`` (m, odom frame; z ignored) and
                ``final_heading`` (rad).

        Returns:
            ``GoalResponse.ACCEPT`` or ``GoalResponse.REJECT``.
        """
        x, y, heading = goal.goal_position.x, goal.goal_position.y, goal.final_heading
        text = format_goal(x, y, heading)
        problem = goal_problem(x, y, heading, self._params["max_goal_coordinate"])
        if problem is not None:
            self.get_logger().warn(f"Goal rejected: {text}: {problem}.")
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
        if self._watchdog_timer is None:
            # On the steady clock, so it still fires when /clock stops.
            self._watchdog_timer = self.create_timer(
                WATCHDOG_PERIOD, self._watchdog_tick, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        normalized = normalize_heading(heading)
        if normalized != heading:
            # The goal is executed with the normalised heading (see _execute_callback).
            self.get_logger().info(
                f"Goal accepted: {format_goal(x, y, normalized)} "
                f"(final_heading {heading!r} rad normalised to {normalized!r} rad)"
            )
        else:
            self.get_logger().info(f"Goal accepted: {text}")
        return GoalResponse.ACCEPT

    def _handle_accepted_callback(self, goal_handle: ServerGoalHandle) -> None:
        """Start executing an accepted goal right away.

        Args:
            goal_handle: The goal :meth:`_goal_callback` accepted (it holds the single slot).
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
            goal_handle: The accepted goal; rclpy runs this coroutine as an executor task.

        Returns:
            The result: ``success`` and the totals of this goal.
        """
        goal = goal_handle.request
        run = _GoalRun(
            handle=goal_handle,
            goal_x=goal.goal_position.x,
            goal_y=goal.goal_position.y,
            # Normalised once: the per-tick wrap cannot recover a huge heading (1e300).
            goal_yaw=normalize_heading(goal.final_heading),
            done=Future(),
        )
        self._take_pending_odometry()  # the goal's path starts at the newest pose
        if self._odom_xy is not None:
            run.last_xy = self._odom_xy
        self._run = run
        self._goal_pending = False
        if self._idle_tick_ns == self.get_clock().now().nanoseconds:
            # The control tick of this clock instant already ran, without a goal: run it now.
            # So a goal starts on the first tick at or after its acceptance, whichever way its
            # arrival and the tick's /clock were ordered; a lockstep sim (sim_drake.lockstep)
            # holding this instant for the robot then gets its answer.
            self._control_tick()
        try:
            return await run.done
        finally:
            self.publish_stop()
            if self._run is run:
                self._run = None

    # ------------------------------------------------------------------ control loop

    def _control_tick(self) -> None:
        """One 50 ms control iteration on the node clock.

        Order matters: cancel first (a cancel always wins over success), then the time rules,
        then the control law, feedback and the success test. Any exception stops the robot and
        aborts the goal instead of leaving the last command running.
        """
        self._last_tick_wall = time.monotonic()
        self._note_clock()
        run = self._run
        if run is None or run.done.done():
            self._take_pending_odometry()  # the pose stays fresh for the next goal
            self._idle_tick_ns = self.get_clock().now().nanoseconds
            return
        self._idle_tick_ns = None
        try:
            self._take_pending_odometry()
            self._step(run)
        except Exception as exc:  # any failure must stop the robot
            self._finish(run, GoalEnd.ABORT, f"control loop error: {exc!r}")

    def _step(self, run: _GoalRun) -> None:
        """Advance the active goal by one control tick.

        Args:
            run: The active goal.
        """
        # Cancel handling: checked on every iteration before anything is commanded.
        if run.handle.is_cancel_requested:
            self._finish(run, GoalEnd.CANCEL)
            return
        if self._odom_xy is not None and not self._odom_announced:
            self._odom_announced = True
            self.get_logger().info("First odometry received. Control loop active.")
        # The node clock just advanced (this timer runs on it), so /clock is not counted here.
        decision = decide(self._time_state(run, count_clock=False), self._limits())
        if decision.verdict is not Verdict.RUN:
            self._apply_decision(run, decision, wall_feedback=False)
            return

        # Two-phase transition: phase 1 (drive to the position) until rho <= goal_tolerance, then
        # phase 2 (turn in place to final_heading). The phase is re-decided every tick from the
        # previous one, with hysteresis so it does not chatter at the boundary, and falls back to
        # phase 1 if the robot drifts out (controller.next_phase). Success needs both
        # tolerances on this same odometry sample.
        x, y, yaw = self._latest_pose()
        cmd = compute_command(
            x, y, yaw, run.goal_x, run.goal_y, run.goal_yaw, self._gains, run.phase
        )
        self._log_phase_change(run, cmd.phase, cmd.rho, cmd.yaw_error)
        run.phase = cmd.phase
        self._maybe_publish_feedback(run, cmd.rho)
        run.ticks += 1
        if cmd.reached:
            self._finish(run, GoalEnd.SUCCEED)
            return
        self._publish_cmd(cmd.v, cmd.w)
        if not self._log_due(cmd.phase.name):
            return
        pose_text = format_pose(x, y, yaw)
        cmd_text = f"cmd=(v={cmd.v:.2f}, w={cmd.w:.2f})"
        if cmd.phase is Phase.POSITION:
            self.get_logger().info(f"[position] {pose_text} rho={cmd.rho:.2f} {cmd_text}")
        else:
            self.get_logger().info(
                f"[orientation] {pose_text} yaw_error={cmd.yaw_error:.3f} {cmd_text}"
            )

    def _apply_decision(self, run: _GoalRun, decision: Decision, wall_feedback: bool) -> None:
        """Act on a time decision other than driving: wait, hold still or abort.

        Args:
            run: The active goal.
            decision: The verdict of :func:`group_gp2.timing.decide`.
            wall_feedback: Pace feedback on the wall clock (the node clock is not advancing)
                instead of the node clock.
        """
        if decision.verdict is Verdict.ABORT:
            self._finish(run, GoalEnd.ABORT, decision.message)
        elif decision.verdict is Verdict.WAIT:
            # No usable odometry yet: nothing is commanded, the wait is bounded by decide().
            if self._log_due("wait"):
                self.get_logger().warn(decision.message)
        elif decision.verdict is Verdict.HOLD:
            # Hold still rather than drive on an old pose; feedback goes on (the last pose is
            # still the best known), so clients see progress and `ros2 action send_goal` can
            # still be interrupted and cancel the goal.
            self._publish_cmd(0.0, 0.0)
            self._feedback_from_last_pose(run, wall_feedback)
            if decision.cause is Cause.CLOCK_PAUSED:
                if self._log_due("pause", PAUSE_LOG_THROTTLE):
                    self.get_logger().warn(decision.message)
            elif self._log_due("hold"):
                self.get_logger().warn(decision.message)
        elif wall_feedback:  # RUN seen by the watchdog: the control tick is only late
            self._feedback_from_last_pose(run, wall_feedback)

    def _feedback_from_last_pose(self, run: _GoalRun, wall_clock: bool) -> None:
        """Publish feedback from the last known pose when it is due.

        Args:
            run: The active goal.
            wall_clock: Pace on the wall clock (True) or on the node clock (False).
        """
        if self._odom_xy is None:
            return
        x, y = self._odom_xy
        rho = math.hypot(run.goal_x - x, run.goal_y - y)
        if not wall_clock:
            self._maybe_publish_feedback(run, rho)
        elif time.monotonic() - run.last_feedback_wall >= 1.0 / self._params["feedback_rate"]:
            self._publish_feedback(run, rho)

    def _limits(self) -> Limits:
        """The time limits currently in force.

        Returns:
            The ``odom_timeout``, ``odom_wait_timeout`` and ``clock_pause_timeout`` parameters
            (s) as they are now, so a ``ros2 param set`` applies to the running goal.
        """
        return Limits(**{name: self._params[name] for name in parameter_table(Limits)})

    @property
    def _sim_time(self) -> bool:
        """True when the node clock follows ``/clock`` (``use_sim_time``)."""
        return bool(getattr(self.get_clock(), "ros_time_is_active", False))

    def _note_clock(self) -> None:
        """Record on the wall clock when the node clock last advanced, and when it resumed.

        Called by both timers. Under sim time a gap of more than ``odom_timeout`` between two
        advances is a stop of ``/clock``; the end of one is logged and restarts the wall time
        the clock counts as running.
        """
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == self._clock_seen_ns:
            return
        wall = time.monotonic()
        gap = wall - self._clock_advanced_wall
        # Under sim time the clock reads 0 until the first /clock message: that is no stop.
        if self._sim_time and self._clock_seen_ns and gap > self._params["odom_timeout"]:
            self._clock_running_since = wall
            self.get_logger().info(f"/clock is advancing again after {gap:.1f} s stopped.")
        self._clock_seen_ns = now_ns
        self._clock_advanced_wall = wall

    def _time_state(self, run: _GoalRun, count_clock: bool) -> TimeState:
        """Measure what the time rules need for the active goal.

        Args:
            run: The active goal.
            count_clock: Count the ``/clock`` publishers (only needed while the clock stalls).

        Returns:
            The measurements. Without sim time the node clock is the wall clock: it never
            stalls.
        """
        wall = time.monotonic()
        sim_time = self._sim_time
        node_age = wall_age = None
        if self._odom_node_time_ns is not None and self._odom_wall is not None:
            node_age = (self.get_clock().now().nanoseconds - self._odom_node_time_ns) * 1e-9
            wall_age = wall - self._odom_wall
        return TimeState(
            sim_time=sim_time,
            odom_node_age=node_age,
            odom_wall_age=wall_age,
            clock_stalled_for=wall - self._clock_advanced_wall if sim_time else 0.0,
            clock_running_for=wall - self._clock_running_since if sim_time else math.inf,
            clock_publishers=self.count_publishers(CLOCK_TOPIC)
            if sim_time and count_clock
            else None,
            goal_started=run.ticks > 0,
            waited=wall - run.waiting_since_wall,
            odom_topic=self._odom_sub.topic_name,
        )

    def _watchdog_tick(self) -> None:
        """Steady-clock backstop for when the control loop does not run.

        Under sim time the control timer stops with ``/clock``. When it has not run for more than
        ``CONTROL_STALL`` of wall time and the node clock has not advanced for that long either
        (without sim time: when the loop has not run for ``odom_timeout``), this handles cancel
        requests, feedback (paced on the wall clock, from the last pose) and the time rules:
        hold still while ``/clock`` is paused, abort when it is gone, when a pause outlasts
        ``clock_pause_timeout``, when the odometry wait times out or when odometry is stale. A
        goal can never hang with the robot moving.
        """
        self._note_clock()
        run = self._run
        if run is None and self._goal_pending and time.monotonic() - self._pending_since > 5.0:
            # An accepted goal whose execution never started (rclpy failed to create its handle)
            # must not block the single goal slot forever.
            self.get_logger().warn("Accepted goal never started executing; freeing the goal slot.")
            self._goal_pending = False
        if run is None and not self._goal_pending:
            # Idle: the next accepted goal creates it again.
            if self._watchdog_timer is not None:
                self.destroy_timer(self._watchdog_timer)
                self._watchdog_timer = None
            return
        if run is None or run.done.done():
            return
        now = time.monotonic()
        if self._sim_time:
            if now - self._last_tick_wall <= CONTROL_STALL:
                return  # the control loop is alive and does all of this itself
            if now - self._clock_advanced_wall <= CONTROL_STALL:
                return  # the clock is slow, not stopped: the next tick comes on sim time
        elif now - self._last_tick_wall <= self._params["odom_timeout"]:
            return  # wall clock: only a starved process delays the loop (as before)
        try:
            self._take_pending_odometry()
            if run.handle.is_cancel_requested:
                self._finish(run, GoalEnd.CANCEL)
                return
            decision = decide(self._time_state(run, count_clock=True), self._limits())
            self._apply_decision(run, decision, wall_feedback=True)
        except Exception as exc:  # any failure must stop the robot
            self._finish(run, GoalEnd.ABORT, f"watchdog error: {exc!r}")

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
        run.last_feedback_wall = time.monotonic()

    def _finish(self, run: _GoalRun, end: GoalEnd, reason: str = "") -> None:
        """End the goal on any terminal path: stop the robot, set the state, complete the future.

        Called by the control tick, the watchdog and :meth:`abort_active_goal`; a second call for
        the same goal does nothing, so the first terminal path wins.

        Args:
            run: The goal to end.
            end: How it ends: the goal-handle transition and the log line.
            reason: Why the goal is aborted (logged with ``GoalEnd.ABORT`` only).
        """
        if run.done.done():
            return
        # Zero command first, before anything that could fail.
        self.publish_stop()
        elapsed = time.monotonic() - run.start_wall
        result = NavigateToGoal.Result(
            success=end is GoalEnd.SUCCEED,
            total_distance=float(run.total_distance),
            elapsed_time=float(elapsed),
        )
        totals = format_totals(run.total_distance, elapsed)
        transition: Callable[[], None]
        if end is GoalEnd.SUCCEED:
            transition = run.handle.succeed
            self.get_logger().info(f"Goal reached: {run.describe()} ({totals})")
        elif end is GoalEnd.CANCEL:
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
            reason: Why, for the error line and the goal's abort (e.g. the node shutting down).

        Returns:
            True when a goal was aborted.
        """
        run = self._run
        self.publish_stop()
        if run is None or run.done.done():
            return False
        self._finish(run, GoalEnd.ABORT, reason)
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
