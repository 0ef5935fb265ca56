"""The goal the server executes: its target, control phase, path length and feedback schedule."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from rclpy.action.server import ServerGoalHandle
from rclpy.task import Future

from group_gp2.controller import Phase, normalize_heading
from group_gp2.timing import next_feedback
from group_gp2_interfaces.action import NavigateToGoal


@dataclass
class GoalRun:
    """The goal being executed, from its execute callback to its result.

    Attributes:
        handle: The goal's handle (feedback, state transitions).
        goal_x: Goal x (m, odom frame).
        goal_y: Goal y (m, odom frame).
        goal_yaw: Final heading normalised once to ``[-pi, pi]`` (the per-tick wrap cannot
            recover a heading like 1e300).
        done: Completed with the result by the control step that ends the goal; the execute
            callback awaits it.
        start_wall: Steady time (s) the goal started: ``elapsed_time`` counts from it.
        phase: The controller phase of the last control step.
        total_distance: Path length (m) travelled since the goal started.
        last_xy: The last position added to the path, None before the first odometry.
        ticks: Control steps that ran the control law.
        next_feedback_ns: Node-clock time the next feedback is due, None before the first one.
        last_feedback_wall: Steady time (s) of the last feedback.
    """

    handle: ServerGoalHandle
    goal_x: float
    goal_y: float
    goal_yaw: float
    done: Future = field(default_factory=Future)
    start_wall: float = field(default_factory=time.monotonic)
    phase: Phase = Phase.POSITION
    total_distance: float = 0.0
    last_xy: tuple[float, float] | None = None
    ticks: int = 0
    next_feedback_ns: int | None = None
    last_feedback_wall: float = 0.0

    @classmethod
    def of(cls, handle: ServerGoalHandle) -> GoalRun:
        """Start the run of an accepted goal.

        Args:
            handle: The goal's handle; its request holds the goal.

        Returns:
            The run, its heading normalised, started now.
        """
        goal = handle.request
        return cls(handle, goal.goal_position.x, goal.goal_position.y,
                   normalize_heading(goal.final_heading))  # fmt: skip

    @property
    def target(self) -> tuple[float, float, float]:
        """``(x, y, normalised final heading)`` of the goal."""
        return self.goal_x, self.goal_y, self.goal_yaw

    def add_path(self, x: float, y: float) -> None:
        """Add the straight step from the last position to ``(x, y)`` to the path length.

        Args:
            x: Robot x (m, odom frame).
            y: Robot y (m, odom frame).
        """
        if self.last_xy is not None:
            self.total_distance += math.hypot(x - self.last_xy[0], y - self.last_xy[1])
        self.last_xy = (x, y)

    def feedback_due(self, now_ns: int, rate_hz: float, wall_clock: bool = False) -> bool:
        """Tell whether feedback is due now, and if so, schedule the next one on the node clock.

        Args:
            now_ns: The node clock now (ns).
            rate_hz: The feedback rate (Hz).
            wall_clock: Pace on the wall clock instead: due ``1 / rate_hz`` s after the last
                feedback (the node schedule is left as it is).

        Returns:
            True when feedback is to be published now.
        """
        if wall_clock:
            return time.monotonic() - self.last_feedback_wall >= 1.0 / rate_hz
        due = next_feedback(now_ns, self.next_feedback_ns, rate_hz)
        if due is None:
            return False
        self.next_feedback_ns = due
        return True

    def result(self, success: bool, elapsed: float) -> NavigateToGoal.Result:
        """The goal's result with its totals.

        Args:
            success: True only when both tolerances held.
            elapsed: Wall-clock seconds of the goal.

        Returns:
            ``success``, ``total_distance`` and ``elapsed_time``.
        """
        return NavigateToGoal.Result(success=success, total_distance=float(self.total_distance),
                                     elapsed_time=float(elapsed))  # fmt: skip
