"""The server's time rules in action: hold still, wait or abort, and a watchdog for a stopped clock.

:func:`group_gp2.timing.decide` is the policy; :class:`TimeGuard` measures its inputs for the
server's active goal and acts on the verdict. Under ``use_sim_time`` the control timer stops with
``/clock``, so a watchdog on the steady (wall) clock, alive only while a goal is accepted or
executing, then handles cancel, feedback (from the last pose) and the rules itself.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from rclpy.clock import Clock, ClockType
from rclpy.timer import Timer

from group_gp2.timing import Cause, Decision, Limits, TimeState, Verdict, decide

if TYPE_CHECKING:
    from group_gp2.goal_run import GoalRun
    from group_gp2.navigate_to_goal_server import NavigateToGoalServer

WATCHDOG_PERIOD = 0.1
"""Period (s, steady clock) of the watchdog."""

CONTROL_STALL = 0.25
"""Wall s without a control step, and without a clock advance, before the watchdog acts."""

PENDING_LIMIT = 5.0
"""Wall s after which an accepted goal that never started executing frees the goal slot."""


class TimeGuard:
    """Time rules and watchdog of one GP2 server (``NavigateToGoalServer``).

    Attributes:
        watchdog_timer: The steady-clock timer while a goal is accepted or executing, else None.
        advanced_wall: Steady time (s) when the node clock last advanced.
        last_step_wall: Steady time (s) of the last control step.
    """

    def __init__(self, server: NavigateToGoalServer) -> None:
        """Watch the server's clock from now on.

        Args:
            server: The server whose goal, clock, logger and outputs are used.
        """
        self._server = server
        self._seen_ns: int | None = None
        self.advanced_wall = self.last_step_wall = time.monotonic()
        self._running_since = self.advanced_wall
        self.watchdog_timer: Timer | None = None

    @property
    def sim_time(self) -> bool:
        """True when the node clock follows ``/clock`` (``use_sim_time``)."""
        return bool(getattr(self._server.get_clock(), "ros_time_is_active", False))

    def note_clock(self) -> None:
        """Record whether the node clock advanced since the last call; log the end of a stop."""
        now_ns = self._server.get_clock().now().nanoseconds
        if now_ns == self._seen_ns:
            return
        wall = time.monotonic()
        gap = wall - self.advanced_wall
        # Under sim time the clock reads 0 until the first /clock message: that is no stop.
        if self.sim_time and self._seen_ns and gap > self._server.params["odom_timeout"]:
            self._running_since = wall
            self._server.get_logger().info(f"/clock is advancing again after {gap:.1f} s stopped.")
        self._seen_ns = now_ns
        self.advanced_wall = wall

    def start_watchdog(self) -> None:
        """Create the watchdog timer (a goal was accepted) unless it runs already."""
        if self.watchdog_timer is None:
            steady = Clock(clock_type=ClockType.STEADY_TIME)  # it fires when /clock stops
            self.watchdog_timer = self._server.create_timer(
                WATCHDOG_PERIOD, self._watchdog, clock=steady
            )

    def allows_driving(self, run: GoalRun) -> bool:
        """Apply the time rules in a control step: True when the control law may run.

        Args:
            run: The active goal.

        Returns:
            False when the goal waits for odometry, holds still or was aborted.
        """
        decision = decide(self._state(run, count_clock=False), self._limits())
        if decision.verdict is Verdict.RUN:
            return True
        self._apply(run, decision, wall_feedback=False)
        return False

    def _state(self, run: GoalRun, count_clock: bool) -> TimeState:
        """Measure the inputs of the time rules.

        Args:
            run: The active goal.
            count_clock: Count the ``/clock`` publishers (only needed while the clock stalls).

        Returns:
            The measurements; without sim time the node clock never stalls.
        """
        server, wall, sim = self._server, time.monotonic(), self.sim_time
        node_age = wall_age = None
        if server.odom_node_ns is not None and server.odom_wall is not None:
            node_age = (server.get_clock().now().nanoseconds - server.odom_node_ns) * 1e-9
            wall_age = wall - server.odom_wall
        publishers = server.count_publishers("/clock") if sim and count_clock else None
        return TimeState(
            sim_time=sim,
            odom_node_age=node_age,
            odom_wall_age=wall_age,
            clock_stalled_for=wall - self.advanced_wall if sim else 0.0,
            clock_running_for=wall - self._running_since if sim else math.inf,
            clock_publishers=publishers,
            goal_started=run.ticks > 0,
            waited=wall - run.start_wall,
            odom_topic=server.odom_topic,
        )

    def _limits(self) -> Limits:
        """The time limits in force (a ``ros2 param set`` applies to the running goal).

        Returns:
            ``odom_timeout``, ``odom_wait_timeout`` and ``clock_pause_timeout`` (s).
        """
        p = self._server.params
        return Limits(p["odom_timeout"], p["odom_wait_timeout"], p["clock_pause_timeout"])

    def _apply(self, run: GoalRun, decision: Decision, wall_feedback: bool) -> None:
        """Act on a verdict other than driving: wait, hold still or abort.

        Args:
            run: The active goal.
            decision: The verdict of :func:`group_gp2.timing.decide`.
            wall_feedback: Pace feedback on the wall clock (the node clock stands still).
        """
        server, log = self._server, self._server.get_logger()
        if decision.verdict is Verdict.ABORT:
            server.finish(run, "abort", decision.message)
        elif decision.verdict is Verdict.WAIT:  # no usable odometry yet: command nothing
            log.warn(decision.message, throttle_duration_sec=1.0)
        elif decision.verdict is Verdict.HOLD:
            # Hold still rather than drive on an old pose; feedback from the last pose goes on,
            # so `ros2 action send_goal` can still be interrupted and cancel the goal.
            server.publish_cmd(0.0, 0.0)
            self._feedback_from_last_pose(run, wall_feedback)
            if decision.cause is Cause.CLOCK_PAUSED:  # may last a minute: every 5 s
                log.warn(decision.message, throttle_duration_sec=5.0)
            else:
                log.warn(decision.message, throttle_duration_sec=1.0)
        elif wall_feedback:  # RUN seen by the watchdog: the control step is only late
            self._feedback_from_last_pose(run, wall_feedback)

    def _feedback_from_last_pose(self, run: GoalRun, wall_clock: bool) -> None:
        """Publish feedback from the last known pose when due (node clock or wall clock).

        Args:
            run: The active goal.
            wall_clock: Pace on the wall clock instead of the node clock.
        """
        server = self._server
        if server.pose is None:
            return
        rho = math.hypot(run.goal_x - server.pose[0], run.goal_y - server.pose[1])
        server.publish_feedback(run, rho, wall_clock)

    def _watchdog(self) -> None:
        """Steady-clock backstop for when the control loop does not run.

        Once the control step has not run for ``CONTROL_STALL`` of wall time and the node clock
        has not advanced for that long either (without sim time: for ``odom_timeout``), this
        handles cancel requests, feedback and the time rules: hold still while ``/clock`` is
        paused, abort when it is gone or when odometry is stale. A goal can never hang with the
        robot moving.
        """
        server = self._server
        self.note_clock()
        run, now = server.active_goal, time.monotonic()
        if run is None and server.goal_pending and now - server.pending_since > PENDING_LIMIT:
            # rclpy failed to start executing it: it must not block the single slot forever.
            server.get_logger().warn(
                "Accepted goal never started executing; freeing the goal slot."
            )
            server.goal_pending = False
        if run is None and not server.goal_pending:  # idle: the next goal creates it again
            server.destroy_timer(self.watchdog_timer)
            self.watchdog_timer = None
            return
        if run is None or run.done.done():
            return
        if self.sim_time:
            if now - self.last_step_wall <= CONTROL_STALL:
                return  # the control loop is alive and does all of this itself
            if now - self.advanced_wall <= CONTROL_STALL:
                return  # the clock is slow, not stopped: the next step comes on sim time
        elif now - self.last_step_wall <= server.params["odom_timeout"]:
            return  # wall clock: only a starved process delays the loop
        try:
            server.take_odometry()
            if run.handle.is_cancel_requested:
                server.finish(run, "cancel")
                return
            decision = decide(self._state(run, count_clock=True), self._limits())
            self._apply(run, decision, wall_feedback=True)
        except Exception as exc:  # any failure must stop the robot
            server.finish(run, "abort", f"watchdog error: {exc!r}")
