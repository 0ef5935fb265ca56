"""The GP2 server as fleet hosts it: odometry sampled at the control tick, lean wait sets.

:class:`HostedServer` is ``group_gp2``'s ``NavigateToGoalServer`` through its one extension point
(``create_odometry_subscription`` / ``take_odometry``), plus savings that only matter when many
servers share a process (``fleet.ros.servers``, 25 per host by default) or when the sim runs in
lockstep (``sim_drake.lockstep``). Measured reasons, each kept from the server's history:

- **Odometry sampled at the tick.** The odometry subscription's callback group never executes,
  so the executor neither waits on it nor takes its messages; each control tick, the watchdog and
  a goal's start take what has arrived, in order (``take_message``, what rclpy's executor itself
  calls). In lockstep a tick then always runs on the newest sample: rclpy's executor serves ready
  timers before ready subscriptions, so when a boundary's ``/clock`` and odometry arrived
  together about 2 % of ticks ran on the previous sample and two runs of one mission differed.
  It also saves an executor round per odometry message (most of an idle host's time).
- **No QoS event handlers** on ``cmd_vel`` and on rclpy's ``/parameter_events`` publisher: each
  is a waitable that every executor round adds to its wait set (-10 to -20 % of a round's cost
  at 20 nodes).
- **Throttle before the logger** (:class:`CheapThrottleLogger`): rclpy's logger inspects the
  caller's frame (``inspect.getframeinfo``) on every throttled call, also one it then drops:
  12-17 % of a driving host.

``python -m fleet.ros.hosted_server`` runs one such server like ``ros2 run group_gp2
navigate_to_goal_server`` (the GP2 mission harness uses it in lockstep).
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

from nav_msgs.msg import Odometry
from rclpy.callback_groups import CallbackGroup
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.subscription import Subscription

from group_gp2.navigate_to_goal_server import NavigateToGoalServer
from sim_drake.discovery import use_fast_discovery

ODOM_QUEUE_DEPTH = 10
"""Depth of the sampled ``odometry/filtered`` subscription: 0.5 s at 20 Hz."""


class SampledByTheNode(CallbackGroup):
    """Callback group of a subscription the node takes itself: never run by an executor.

    The executor leaves entities whose group cannot execute out of its wait set, so it neither
    wakes up for their messages nor takes them; they wait in the subscription's queue.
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


class Throttle:
    """Rate limit of one log line: the first call is due, then one per ``period`` seconds.

    The rule of rclpy's ``throttle_duration_sec`` filter, checked before the logger is called.

    Attributes:
        period: Seconds between two due calls.
        last: Time (s) of the last due call, None before the first one.
    """

    def __init__(self, period: float) -> None:
        """Start with the first call due.

        Args:
            period: Seconds between two due calls.
        """
        self.period = period
        self.last: float | None = None

    def due(self, now: float) -> bool:
        """Tell whether the line is logged now, and if so, restart the period.

        Args:
            now: The current time (s) on a monotonic clock.

        Returns:
            True on the first call and once ``period`` has passed since the last due call.
        """
        if self.last is not None and now < self.last + self.period:
            return False
        self.last = now
        return True


class CheapThrottleLogger:
    """A node's logger whose ``throttle_duration_sec`` is checked before rclpy's logger is called.

    One :class:`Throttle` per call site (code object and instruction, as rclpy keys its filters);
    every other call and attribute goes to rclpy's logger unchanged.
    """

    def __init__(self, logger: RcutilsLogger) -> None:
        """Wrap a logger.

        Args:
            logger: The node's rclpy logger.
        """
        self._logger = logger
        self._throttles: dict[tuple[object, int], Throttle] = {}

    def _due(self, throttle_duration_sec: float | None) -> bool:
        """Tell whether the calling line (two frames up) is due under its throttle.

        Args:
            throttle_duration_sec: Seconds between two lines of the call site, or None.

        Returns:
            True when the line is to be logged now.
        """
        if throttle_duration_sec is None:
            return True
        caller = sys._getframe(2)
        key = (caller.f_code, caller.f_lasti)
        throttle = self._throttles.get(key)
        if throttle is None:
            throttle = self._throttles[key] = Throttle(throttle_duration_sec)
        return throttle.due(time.monotonic())

    # One rclpy call site per severity: rclpy keys its filter contexts by the calling line.
    def debug(
        self, message: str, throttle_duration_sec: float | None = None, **kwargs: Any
    ) -> bool:
        """Log at debug level unless the call site's throttle says not yet.

        Args:
            message: The message.
            throttle_duration_sec: Seconds between two lines of the call site, or None.
            **kwargs: rclpy's other logging options.

        Returns:
            True when the line was logged.
        """
        return self._due(throttle_duration_sec) and self._logger.debug(message, **kwargs)

    def info(
        self, message: str, throttle_duration_sec: float | None = None, **kwargs: Any
    ) -> bool:
        """Log at info level unless the call site's throttle says not yet.

        Args:
            message: The message.
            throttle_duration_sec: Seconds between two lines of the call site, or None.
            **kwargs: rclpy's other logging options.

        Returns:
            True when the line was logged.
        """
        return self._due(throttle_duration_sec) and self._logger.info(message, **kwargs)

    def warn(
        self, message: str, throttle_duration_sec: float | None = None, **kwargs: Any
    ) -> bool:
        """Log at warning level unless the call site's throttle says not yet.

        Args:
            message: The message.
            throttle_duration_sec: Seconds between two lines of the call site, or None.
            **kwargs: rclpy's other logging options.

        Returns:
            True when the line was logged.
        """
        return self._due(throttle_duration_sec) and self._logger.warning(message, **kwargs)

    warning = warn

    def error(
        self, message: str, throttle_duration_sec: float | None = None, **kwargs: Any
    ) -> bool:
        """Log at error level unless the call site's throttle says not yet.

        Args:
            message: The message.
            throttle_duration_sec: Seconds between two lines of the call site, or None.
            **kwargs: rclpy's other logging options.

        Returns:
            True when the line was logged.
        """
        return self._due(throttle_duration_sec) and self._logger.error(message, **kwargs)

    def __getattr__(self, name: str) -> Any:
        """Everything else is rclpy's logger's.

        Args:
            name: The attribute.

        Returns:
            rclpy's logger's attribute.
        """
        return getattr(self._logger, name)


class HostedServer(NavigateToGoalServer):
    """``NavigateToGoalServer`` with sampled odometry, lean wait sets and the cheap throttle."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Create the server, then drop the QoS event handlers of its publishers.

        Args:
            *args: As for ``NavigateToGoalServer``.
            **kwargs: As for ``NavigateToGoalServer``.
        """
        self._cheap_logger: CheapThrottleLogger | None = None
        super().__init__(*args, **kwargs)
        for publisher in list(self.publishers):  # cmd_vel and rclpy's /parameter_events
            for handler in publisher.event_handlers:
                self.remove_waitable(handler)
                handler.destroy()
            publisher.event_handlers = []

    def get_logger(self) -> CheapThrottleLogger:
        """The node's logger, throttled before rclpy is called.

        Returns:
            The :class:`CheapThrottleLogger` around rclpy's logger.
        """
        if self._cheap_logger is None:
            self._cheap_logger = CheapThrottleLogger(super().get_logger())
        return self._cheap_logger

    def create_odometry_subscription(self) -> Subscription:
        """Subscribe ``odometry/filtered`` in a group no executor runs (see the module).

        Returns:
            The subscription, sampled by :meth:`take_odometry`.
        """
        return self.create_subscription(
            Odometry,
            "odometry/filtered",
            self.odometry_callback,
            ODOM_QUEUE_DEPTH,
            callback_group=SampledByTheNode(),
        )

    def take_odometry(self) -> None:
        """Handle every odometry message that arrived since the last call, in order."""
        sub = self._odom_sub
        for _ in range(ODOM_QUEUE_DEPTH):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self.odometry_callback(taken[0])


def main(args: list[str] | None = None) -> int:
    """Run one hosted server like the ``navigate_to_goal_server`` executable.

    Args:
        args: Command-line arguments (defaults to ``sys.argv``).

    Returns:
        The exit status of ``group_gp2``'s server entry point.
    """
    from group_gp2.scripts import main_navigate_to_goal_server

    use_fast_discovery(os.environ)  # started by hand too, not only by the GP2 harness
    return main_navigate_to_goal_server.main(args, server_type=HostedServer)


if __name__ == "__main__":
    sys.exit(main())
