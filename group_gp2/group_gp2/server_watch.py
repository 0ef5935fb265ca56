"""The client's watch on its action server while a goal is in flight (steady clock)."""

from __future__ import annotations

from collections.abc import Callable

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionClient
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

CHECK_PERIOD = 0.5
"""Seconds (steady clock) between two checks."""


class ServerWatch:
    """Reports an action server that stays unreachable for ``server_lost_timeout`` seconds.

    Attributes:
        missing_since: Steady time (s) the server was first seen unreachable, or None.
    """

    def __init__(
        self,
        node: Node,
        action_client: ActionClient,
        on_lost: Callable[[float], None],
        watching: Callable[[], bool],
    ) -> None:
        """Declare ``server_lost_timeout``; check the server every ``CHECK_PERIOD`` s (steady).

        Args:
            node: The client node (the parameter, its logger and timer).
            action_client: The action client whose server is watched.
            on_lost: Called with the seconds the server has been unreachable, at or above the
                limit.
            watching: True while a goal is in flight (the only time the server is checked).
        """
        about = "Abort when the server is unreachable this long during a goal (s)."
        node.declare_parameter("server_lost_timeout", 3.0, ParameterDescriptor(description=about))
        self._node, self._action_client = node, action_client
        self._watching, self._on_lost = watching, on_lost
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.missing_since: float | None = None
        self.timer = node.create_timer(CHECK_PERIOD, self._check, clock=self._steady)

    def _check(self) -> None:
        """Warn when the server is first unreachable; report it once it stayed so too long."""
        if not self._watching():
            return
        if self._action_client.server_is_ready():
            self.missing_since = None
            return
        now = self._steady.now().nanoseconds * 1e-9
        if self.missing_since is None:
            self.missing_since = now
            self._node.get_logger().warn("Action server is not reachable...")
            return
        gone = now - self.missing_since
        if gone >= float(self._node.get_parameter("server_lost_timeout").value):
            self._on_lost(gone)
