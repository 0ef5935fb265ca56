"""NavigateToGoal action client: sends the three GP2 goals from goals.yaml strictly one by one.

The nine goal parameters have no defaults: a goal missing from (or mistyped in) the file is an
error, not a silent ``0.0``. Goal ``i + 1`` is sent from the result callback of goal ``i``; nothing
blocks or spins in a callback. :attr:`NavigateToGoalClient.mission_done` ends with the exit status.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from group_gp2.goals import GOAL_FIELDS, GOAL_NAMES, GoalsConfigError, YamlGoal, goals_error
from group_gp2.log_format import format_pose
from group_gp2.mission_outcome import EXIT_GOAL_FAILED, EXIT_SUCCESS, GoalOutcome, summary_lines
from group_gp2.mission_stop import MissionStop
from group_gp2.quaternion import yaw_from_quaternion
from group_gp2.server_watch import ServerWatch
from group_gp2_interfaces.action import NavigateToGoal


class NavigateToGoalClient(Node):
    """Sends goal1, goal2 and goal3 to ``navigate_to_goal`` one after another."""

    def __init__(self, node_name: str = "navigate_to_goal_client", goals_file: str | None = None,
                 **node_kwargs: Any) -> None:  # fmt: skip
        """Declare and validate the goal parameters and create the action client.

        Args:
            node_name: ROS node name (the contract's ``navigate_to_goal_client`` by default).
            goals_file: Path of the parameters file the goals should come from (named in errors).
            **node_kwargs: Forwarded to ``rclpy.node.Node`` (``namespace``, ``context``, ...).

        Raises:
            GoalsConfigError: A goal parameter is missing or not a finite double (nothing sent).
        """
        super().__init__(node_name, **node_kwargs)
        try:
            self.goals = self.load_goals(goals_file)
        except GoalsConfigError:
            self.destroy_node()  # nothing else exists yet; do not leave the node behind
            raise
        self.declare_parameter("server_wait_timeout", 0.0, ParameterDescriptor(
            description="Give up waiting for the server after this (s); 0 = never."))  # fmt: skip
        loaded = ", ".join(g.describe(named=False) for g in self.goals)
        self.get_logger().info(f"Loaded {len(self.goals)} goals: [{loaded}]")
        self._action_client = ActionClient(self, NavigateToGoal, "navigate_to_goal")
        self._action_name = self.resolve_topic_name("navigate_to_goal")
        self.mission_done = Future()
        self.outcomes: list[GoalOutcome] = []
        self._index = 0
        self._goal_handle: ClientGoalHandle | None = None
        self._in_flight = False
        self._stop = MissionStop(self.get_logger())  # Ctrl-C / SIGTERM: see interrupt()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._server_watch = ServerWatch(self, self._action_client, self._lost,
                                         lambda: self._in_flight and not self.mission_done.done())

    @property
    def goal_label(self) -> str:
        """The current goal's number in the mission, ``"2/3"``."""
        return f"{self._index + 1}/{len(self.goals)}"

    def load_goals(self, goals_file: str | None) -> list[YamlGoal]:
        """Declare the nine double parameters and check that every one came from the file.

        Args:
            goals_file: The parameters file, named in the error.

        Returns:
            The three goals in order.

        Raises:
            GoalsConfigError: Naming every missing or invalid key and the file.
        """
        missing, invalid, values = [], [], {}
        for goal in GOAL_NAMES:
            for fld in GOAL_FIELDS:
                name = f"{goal}.{fld}"
                about = ParameterDescriptor(description=f"{fld} of {goal} (odom frame, m / rad).")
                try:  # no default: a key absent from the file stays NOT_SET instead of 0.0
                    param = self.declare_parameter(name, Parameter.Type.DOUBLE, about)
                except InvalidParameterTypeException as exc:
                    why = exc.args[0] if exc.args else exc
                    invalid.append(f"{name} (not a double: {why})")
                    continue
                if param.type_ == Parameter.Type.NOT_SET or param.value is None:
                    missing.append(name)
                elif not math.isfinite(param.value):
                    invalid.append(f"{name} (not finite: {param.value})")
                else:
                    values[name] = float(param.value)
        if missing or invalid:
            message = goals_error(missing, invalid, goals_file)
            self.get_logger().error(message)
            raise GoalsConfigError(message)
        return [YamlGoal(*(values[f"{g}.{fld}"] for fld in GOAL_FIELDS)) for g in GOAL_NAMES]

    def wait_for_server(self, should_stop: Callable[[], bool] = lambda: False) -> bool:
        """Wait for the action server in 1 s attempts, logging each one (from ``main``).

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
            if self._action_client.wait_for_server(timeout_sec=1.0):  # DDS threads discover it
                return True
            waited = (self._steady.now() - start).nanoseconds * 1e-9
            if limit > 0.0 and waited >= limit:
                self.get_logger().error(f"Action server '{self._action_name}' not available after "
                                        f"{waited:.1f} s (server_wait_timeout={limit}). "
                                        "No goal sent.")  # fmt: skip
                return False
        return False

    def start(self) -> None:
        """Send the first goal; the rest follow from the result callbacks."""
        self.send_goal(0)

    def send_goal(self, index: int) -> None:
        """Send goal ``index`` (0-based) with ``send_goal_async`` and a goal-response callback.

        Args:
            index: Position of the goal in :attr:`goals`.
        """
        self._index, goal = index, self.goals[index]
        self.get_logger().info(f"--- Sending goal {self.goal_label}: {goal.describe()} ---")
        self._in_flight, self._server_watch.missing_since = True, None
        feedback = self.feedback_callback
        future = self._action_client.send_goal_async(goal.to_msg(), feedback_callback=feedback)
        future.add_done_callback(self.goal_response_callback)

    def goal_response_callback(self, future: Future) -> None:
        """Handle the server's accept / reject answer for the current goal.

        Args:
            future: Completed with the ``ClientGoalHandle``.
        """
        if self.mission_done.done():
            return
        error = future.exception()
        handle = future.result() if error is None else None
        if handle is None or not handle.accepted:  # an error: log it and send nothing more
            self._abort(f"Sending goal {self.goal_label} failed: {error!r}." if error is not None
                        else f"Goal {self.goal_label} was rejected by the server.")  # fmt: skip
            self._stop.finish()
            return
        self._goal_handle = handle
        self.get_logger().info("Goal accepted.")
        handle.get_result_async().add_done_callback(self.result_callback)
        if self._stop.requested:
            # Interrupted while this goal's request was in flight: it must not keep running.
            self._stop.cancel(handle, self.goal_label)

    def feedback_callback(self, feedback_msg: NavigateToGoal.Impl.FeedbackMessage) -> None:
        """Log feedback at info level, at most once per second.

        Args:
            feedback_msg: Feedback message wrapper (goal id + feedback).
        """
        fb = feedback_msg.feedback
        p, q = fb.current_pose.position, fb.current_pose.orientation
        # An all-zero quaternion (no odometry yet) has no rotation; scipy would reject it.
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w) if (q.x, q.y, q.z, q.w) != (0.0,) * 4 else 0.0
        text = f"Feedback: {format_pose(p.x, p.y, yaw)} remaining={fb.distance_remaining:.2f}"
        self.get_logger().info(text, throttle_duration_sec=1.0)

    def result_callback(self, future: Future) -> None:
        """Log the result; send the next goal, or abort / finish the mission.

        Args:
            future: Completed with the ``GetResult`` response (status + result).
        """
        if self.mission_done.done():
            return
        self._in_flight, self._goal_handle = False, None
        if self._stop.requested:  # interrupted: the goal ended (canceled or not), no more goals
            self._stop.goal_ended(self.goal_label, future)
            return
        if future.exception() is not None:
            self._abort(f"Goal {self.goal_label}: no result ({future.exception()!r}).")
            return
        outcome = GoalOutcome.of(self._index + 1, self.goals[self._index], future.result())
        self.outcomes.append(outcome)
        if not outcome.succeeded:  # aborted, canceled or success=false: send nothing more
            self._abort(f"Goal {self.goal_label} {outcome.failure}.")
            return
        self.get_logger().info(f"Goal {self.goal_label} succeeded. {outcome.totals}")
        if self._index + 1 < len(self.goals):
            self.send_goal(self._index + 1)
            return
        for line in summary_lines(self.outcomes):  # the mission-complete summary
            self.get_logger().info(line)
        self.mission_done.set_result(EXIT_SUCCESS)

    def _abort(self, reason: str) -> None:
        """Log the failure and end the mission with a non-zero exit status.

        Args:
            reason: The error line's first sentence (``"Goal 1/3 was rejected by the server."``).
        """
        self._in_flight = False
        remaining = len(self.goals) - self._index - 1
        tail = f" {remaining} remaining goal(s) not sent." if remaining > 0 else ""
        self.get_logger().error(f"{reason} Aborting the mission.{tail}")
        if not self.mission_done.done():
            self.mission_done.set_result(EXIT_GOAL_FAILED)

    def _lost(self, gone: float) -> None:
        """Abort the mission: the server stayed unreachable during a goal.

        Args:
            gone: Seconds it has been unreachable.
        """
        self._abort(f"Action server disappeared during goal {self.goal_label} "
                    f"(unreachable for {gone:.1f} s).")  # fmt: skip

    @property
    def awaiting_goal_response(self) -> bool:
        """True between ``send_goal_async`` and the goal-response callback."""
        return self._in_flight and self._goal_handle is None

    def interrupt(self) -> Future:
        """Ctrl-C / SIGTERM: send nothing more, cancel the current goal (also one not accepted).

        Returns:
            A future done when nothing is left to wait for (:class:`MissionStop`); the caller
            spins until then, with its own time bound.
        """
        in_flight = self._in_flight and not self.mission_done.done()
        return self._stop.begin(self.goal_label, in_flight, self._goal_handle)
