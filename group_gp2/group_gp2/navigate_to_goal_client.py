"""NavigateToGoal action client: sends the three GP2 goals from goals.yaml strictly one by one.

The client declares the nine double parameters ``goal1.x`` ... ``goal3.final_heading`` without
defaults, so a goal that is missing from (or mistyped in) the parameters file is an error instead of
a silent ``0.0``. Goal ``i + 1`` is sent from the result callback of goal ``i``; nothing blocks or
spins inside a callback. The mission ends in :attr:`NavigateToGoalClient.mission_done`, whose value
is the process exit status (0 after the mission-complete summary, non-zero on any abort).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from action_msgs.msg import GoalStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from group_gp2.log_format import format_goal, format_pose, format_totals
from group_gp2.quaternion import yaw_from_quaternion
from group_gp2_interfaces.action import NavigateToGoal

GOAL_NAMES = ("goal1", "goal2", "goal3")
"""The three goal blocks of goals.yaml, in mission order."""

GOAL_FIELDS = ("x", "y", "final_heading")
"""The fields of one goal block."""

EXIT_SUCCESS = 0
"""Exit status after the mission-complete summary."""

EXIT_GOAL_FAILED = 1
"""Exit status when a goal was rejected, failed, or the server vanished."""

EXIT_CONFIG_ERROR = 2
"""Exit status when goals.yaml is missing entries or has mistyped ones."""

EXIT_NO_SERVER = 3
"""Exit status when the action server never appeared within ``server_wait_timeout``."""

EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT)."""


class ActionStatus(IntEnum):
    """The ``action_msgs/GoalStatus`` codes by name, as the client's log lines print them."""

    UNKNOWN = GoalStatus.STATUS_UNKNOWN
    ACCEPTED = GoalStatus.STATUS_ACCEPTED
    EXECUTING = GoalStatus.STATUS_EXECUTING
    CANCELING = GoalStatus.STATUS_CANCELING
    SUCCEEDED = GoalStatus.STATUS_SUCCEEDED
    CANCELED = GoalStatus.STATUS_CANCELED
    ABORTED = GoalStatus.STATUS_ABORTED


def status_name(status: int) -> str:
    """Name a goal status code for the log.

    Args:
        status: ``GetResult`` response status (an ``action_msgs/GoalStatus`` code).

    Returns:
        ``"SUCCEEDED"``, ``"ABORTED"``, ...; the number itself for a code the message does not
        define.
    """
    try:
        return ActionStatus(status).name
    except ValueError:
        return str(status)


class GoalsConfigError(ValueError):
    """The goal parameters did not all come, correctly typed, from the parameters file."""


@dataclass(frozen=True)
class YamlGoal:
    """One goal block (``goal1`` ... ``goal3``) of goals.yaml, as the client sends it.

    Attributes:
        x: Goal x in the odom frame (m).
        y: Goal y in the odom frame (m).
        final_heading: Desired yaw at the goal (rad).
    """

    x: float
    y: float
    final_heading: float

    def describe(self, *, named: bool = True) -> str:
        """Format the goal for the client's log lines.

        Args:
            named: Label the heading (``final_heading=h``); False for the "Loaded 3 goals" line.

        Returns:
            The :func:`group_gp2.log_format.format_goal` text, e.g.
            ``"(5.00, 0.00, final_heading=0.00)"``.
        """
        return format_goal(self.x, self.y, self.final_heading, named=named)


@dataclass(frozen=True)
class GoalOutcome:
    """The result of one goal as the client received it.

    Attributes:
        index: 1-based goal number.
        goal: The goal that was sent.
        status: Terminal ``action_msgs/GoalStatus`` code.
        success: ``result.success``.
        total_distance: ``result.total_distance`` (m).
        elapsed_time: ``result.elapsed_time`` (s).
    """

    index: int
    goal: YamlGoal
    status: int
    success: bool
    total_distance: float
    elapsed_time: float


def params_file_from_args(args: list[str] | None) -> str | None:
    """Find the last ``--params-file`` given on a ROS command line.

    Args:
        args: Command-line arguments (``sys.argv`` style), or None.

    Returns:
        The path after the last ``--params-file``, or None.
    """
    found = None
    for i, arg in enumerate(args or []):
        if arg == "--params-file" and i + 1 < len(args):
            found = args[i + 1]
    return found


class NavigateToGoalClient(Node):
    """Sends goal1, goal2 and goal3 to ``navigate_to_goal`` one after another.

    Raises:
        GoalsConfigError: From the constructor when any of the nine goal parameters is missing or
            not a finite double; no goal is ever sent then.
    """

    def __init__(
        self,
        node_name: str = "navigate_to_goal_client",
        goals_file: str | None = None,
        **node_kwargs: Any,
    ) -> None:
        """Declare and validate the goal parameters and create the action client.

        Args:
            node_name: ROS node name (the contract's ``navigate_to_goal_client`` by default).
            goals_file: Path of the parameters file the goals should come from (named in errors).
            **node_kwargs: Forwarded to ``rclpy.node.Node`` (``namespace``, ``context``,
                ``parameter_overrides``, ...).

        Raises:
            GoalsConfigError: When the goals are not all present and valid.
        """
        super().__init__(node_name, **node_kwargs)
        self._goals_file = goals_file
        try:
            self.goals = self._load_goals()
        except GoalsConfigError:
            self.destroy_node()  # nothing else exists yet; do not leave the node behind
            raise
        self.declare_parameter(
            "server_wait_timeout",
            0.0,
            ParameterDescriptor(
                description="Give up waiting for the server after this (s); 0 = never."
            ),
        )
        self.declare_parameter(
            "server_lost_timeout",
            3.0,
            ParameterDescriptor(
                description="Abort when the server is unreachable this long during a goal (s)."
            ),
        )
        self.get_logger().info(
            f"Loaded {len(self.goals)} goals: ["
            + ", ".join(g.describe(named=False) for g in self.goals)
            + "]"
        )
        self._action_client = ActionClient(self, NavigateToGoal, "navigate_to_goal")
        self._action_name = self.resolve_topic_name("navigate_to_goal")
        self.mission_done = Future()
        self.outcomes: list[GoalOutcome] = []
        self._index = 0
        self._goal_handle: ClientGoalHandle | None = None
        self._in_flight = False
        self._stopped: Future | None = None
        self._server_missing_since: float | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Liveness of the server while a goal is in flight, on the steady clock.
        self._liveness_timer = self.create_timer(0.5, self._check_server, clock=self._steady)

    # ------------------------------------------------------------------ configuration

    def _load_goals(self) -> list[YamlGoal]:
        """Declare the nine double parameters and check that every one came from the file.

        Returns:
            The three goals in order.

        Raises:
            GoalsConfigError: Naming every missing or invalid key and the file.
        """
        missing: list[str] = []
        invalid: list[str] = []
        values: dict[str, float] = {}
        for goal in GOAL_NAMES:
            for fld in GOAL_FIELDS:
                name = f"{goal}.{fld}"
                try:
                    # No default: a key absent from the file stays NOT_SET instead of 0.0.
                    param = self.declare_parameter(
                        name,
                        Parameter.Type.DOUBLE,
                        ParameterDescriptor(description=f"{fld} of {goal} (odom frame, m / rad)."),
                    )
                except InvalidParameterTypeException as exc:
                    invalid.append(f"{name} (not a double: {exc.args[0] if exc.args else exc})")
                    continue
                if param.type_ == Parameter.Type.NOT_SET or param.value is None:
                    missing.append(name)
                elif not math.isfinite(param.value):
                    invalid.append(f"{name} (not finite: {param.value})")
                else:
                    values[name] = float(param.value)
        if missing or invalid:
            source = self._goals_file or "the parameters file (none was given with --params-file)"
            problems = []
            if missing:
                problems.append("missing: " + ", ".join(missing))
            if invalid:
                problems.append("invalid: " + ", ".join(invalid))
            message = (
                f"Goals not loaded from {source}: {'; '.join(problems)}. Expected blocks "
                "goal1..goal3 under '/**: ros__parameters:', each with x, y and final_heading "
                "written as floats (e.g. 5.0, not 5). No goal will be sent."
            )
            self.get_logger().error(message)
            raise GoalsConfigError(message)
        return [
            YamlGoal(values[f"{g}.x"], values[f"{g}.y"], values[f"{g}.final_heading"])
            for g in GOAL_NAMES
        ]

    # ------------------------------------------------------------------ mission

    def wait_for_server(self, should_stop: Callable[[], bool] = lambda: False) -> bool:
        """Wait for the action server with bounded attempts, logging each one.

        Called from ``main`` before spinning, never from a callback. Discovery runs in the DDS
        threads, so the waits need no spinning.

        Args:
            should_stop: Polled between attempts (Ctrl-C); True ends the wait.

        Returns:
            True once the server is available; False when ``server_wait_timeout`` (> 0) passed,
            ``should_stop()`` became true or the context was shut down.
        """
        limit = float(self.get_parameter("server_wait_timeout").value)
        start = self._steady.now()
        while self.context.ok() and not should_stop():
            self.get_logger().info("Waiting for action server...")
            if self._action_client.wait_for_server(timeout_sec=1.0):
                return True
            waited = (self._steady.now() - start).nanoseconds * 1e-9
            if limit > 0.0 and waited >= limit:
                self.get_logger().error(
                    f"Action server '{self._action_name}' not available after "
                    f"{waited:.1f} s (server_wait_timeout={limit}). No goal sent."
                )
                return False
        return False

    def start(self) -> None:
        """Send the first goal; the rest follow from the result callbacks."""
        self._send_goal(0)

    def _send_goal(self, index: int) -> None:
        """Send goal ``index`` (0-based) with ``send_goal_async``.

        Args:
            index: Position of the goal in :attr:`goals`.
        """
        self._index = index
        goal = self.goals[index]
        msg = NavigateToGoal.Goal()
        msg.goal_position.x = goal.x
        msg.goal_position.y = goal.y
        msg.goal_position.z = 0.0
        msg.final_heading = goal.final_heading
        self.get_logger().info(
            f"--- Sending goal {index + 1}/{len(self.goals)}: {goal.describe()} ---"
        )
        self._in_flight = True
        self._server_missing_since = None
        future = self._action_client.send_goal_async(msg, feedback_callback=self._feedback_callback)
        future.add_done_callback(self._goal_response_callback)

    def _goal_response_callback(self, future: Future) -> None:
        """Handle the server's accept / reject answer for the current goal.

        Args:
            future: Completed with the ``ClientGoalHandle``.
        """
        if self.mission_done.done():
            return
        n = self._index + 1
        if future.exception() is not None:
            self._abort(f"Sending goal {n}/{len(self.goals)} failed: {future.exception()!r}.")
            self._stop_finished()
            return
        handle: ClientGoalHandle | None = future.result()
        if handle is None or not handle.accepted:
            self._abort(f"Goal {n}/{len(self.goals)} was rejected by the server.")
            self._stop_finished()
            return
        self._goal_handle = handle
        self.get_logger().info("Goal accepted.")
        handle.get_result_async().add_done_callback(self._result_callback)
        if self._stopped is not None:
            # Interrupted while this goal's request was in flight: it must not keep running.
            self._cancel(handle)

    def _feedback_callback(self, feedback_msg: NavigateToGoal.Impl.FeedbackMessage) -> None:
        """Log feedback at info level, at most once per second.

        Args:
            feedback_msg: Feedback message wrapper (goal id + feedback).
        """
        fb = feedback_msg.feedback
        p = fb.current_pose.position
        q = fb.current_pose.orientation
        # An all-zero quaternion (no odometry yet) has no rotation; scipy would reject it.
        has_rotation = (q.x, q.y, q.z, q.w) != (0.0, 0.0, 0.0, 0.0)
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w) if has_rotation else 0.0
        self.get_logger().info(
            f"Feedback: {format_pose(p.x, p.y, yaw)} remaining={fb.distance_remaining:.2f}",
            throttle_duration_sec=1.0,
        )

    def _result_callback(self, future: Future) -> None:
        """Log the result; send the next goal, or abort / finish the mission.

        Args:
            future: Completed with the ``GetResult`` response (status + result).
        """
        if self.mission_done.done():
            return
        self._in_flight = False
        self._goal_handle = None
        if self._stopped is not None:
            # Interrupted: the goal ended (canceled or not); no further goal is sent.
            response = future.result() if future.exception() is None else None
            if response is not None:
                status = status_name(response.status)
                self.get_logger().warn(
                    f"Goal {self._index + 1}/{len(self.goals)} ended with status {status} "
                    "after the interrupt. "
                    + format_totals(response.result.total_distance, response.result.elapsed_time)
                )
            self._stop_finished()
            return
        if future.exception() is not None:
            self._abort(
                f"Goal {self._index + 1}/{len(self.goals)}: no result ({future.exception()!r})."
            )
            return
        response = future.result()
        result = response.result
        index = self._index
        n, total = index + 1, len(self.goals)
        outcome = GoalOutcome(
            index=n,
            goal=self.goals[index],
            status=response.status,
            success=bool(result.success),
            total_distance=result.total_distance,
            elapsed_time=result.elapsed_time,
        )
        self.outcomes.append(outcome)
        totals = format_totals(result.total_distance, result.elapsed_time)
        if not (result.success and response.status == GoalStatus.STATUS_SUCCEEDED):
            status = status_name(response.status)
            self._abort(
                f"Goal {n}/{total} failed (status {status}, success={result.success}). {totals}."
            )
            return
        self.get_logger().info(f"Goal {n}/{total} succeeded. {totals}")
        if n < total:
            self._send_goal(index + 1)
            return
        self.get_logger().info(f"Mission complete. All {total} goals reached.")
        for o in self.outcomes:
            totals = format_totals(o.total_distance, o.elapsed_time)
            self.get_logger().info(f"  Goal {o.index}: {o.goal.describe()} {totals}")
        distance = sum(o.total_distance for o in self.outcomes)
        elapsed = sum(o.elapsed_time for o in self.outcomes)
        self.get_logger().info(f"  Total: {format_totals(distance, elapsed)}")
        self.mission_done.set_result(EXIT_SUCCESS)

    def _check_server(self) -> None:
        """Abort the mission if the server stays unreachable while a goal is in flight."""
        if not self._in_flight or self.mission_done.done():
            return
        if self._action_client.server_is_ready():
            self._server_missing_since = None
            return
        now = self._steady.now()
        if self._server_missing_since is None:
            self._server_missing_since = now.nanoseconds * 1e-9
            self.get_logger().warn("Action server is not reachable...")
            return
        gone = now.nanoseconds * 1e-9 - self._server_missing_since
        limit = float(self.get_parameter("server_lost_timeout").value)
        if gone >= limit:
            self._abort(
                f"Action server disappeared during goal {self._index + 1}/{len(self.goals)} "
                f"(unreachable for {gone:.1f} s)."
            )

    def _abort(self, reason: str) -> None:
        """Log the failure and end the mission with a non-zero exit status.

        Args:
            reason: The error line's first sentence, e.g. ``"Goal 1/3 was rejected by the
                server."``.
        """
        self._in_flight = False
        remaining = len(self.goals) - self._index - 1
        tail = f" {remaining} remaining goal(s) not sent." if remaining > 0 else ""
        self.get_logger().error(f"{reason} Aborting the mission.{tail}")
        if not self.mission_done.done():
            self.mission_done.set_result(EXIT_GOAL_FAILED)

    @property
    def awaiting_goal_response(self) -> bool:
        """Whether the current goal was sent and the server has not answered accept / reject yet.

        Returns:
            True between ``send_goal_async`` and the goal-response callback.
        """
        return self._in_flight and self._goal_handle is None

    def interrupt(self) -> Future:
        """Stop the mission on Ctrl-C / SIGTERM without leaving a goal running on the server.

        No further goal is sent. An accepted goal is canceled. A goal whose request is still in
        flight is canceled as soon as the server accepts it (the goal-response callback does it),
        so a Ctrl-C between sending and acceptance does not leave it running. The caller spins
        until the returned future is done, with its own time bound.

        Returns:
            A future done when nothing is left to wait for: the cancel was answered, the goal was
            rejected or ended, or no goal was active.
        """
        if self._stopped is not None:
            return self._stopped
        self._stopped = Future()
        n = f"{self._index + 1}/{len(self.goals)}"
        if not self._in_flight or self.mission_done.done():
            self._stop_finished()
        elif self._goal_handle is not None:
            self._cancel(self._goal_handle)
        else:
            self.get_logger().warn(
                f"Goal {n} was sent but not answered yet: waiting for the server's response to "
                "cancel it if it is accepted."
            )
        return self._stopped

    def _cancel(self, handle: ClientGoalHandle) -> None:
        """Request the cancel of an accepted goal; the stop is finished when it is answered.

        Args:
            handle: The current goal, accepted by the server.
        """
        self.get_logger().warn(f"Canceling goal {self._index + 1}/{len(self.goals)}.")
        handle.cancel_goal_async().add_done_callback(lambda _f: self._stop_finished())

    def _stop_finished(self) -> None:
        """Complete the future returned by :meth:`interrupt` (no-op without an interrupt)."""
        if self._stopped is not None and not self._stopped.done():
            self._stopped.set_result(True)
