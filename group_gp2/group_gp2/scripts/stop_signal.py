"""Ctrl-C / SIGTERM handling for the executables: a flag, never an exception.

Raising ``KeyboardInterrupt`` from the signal handler is unsafe with rclpy: when the signal lands
while rclpy's C++ layer is converting a message, pybind11 turns the exception into an unrelated
``TypeError`` and the process dies before it can stop the robot. The handler therefore only sets
a flag, and the spin loops poll it between callbacks (at least every ``POLL_SEC``).
"""

from __future__ import annotations

import signal
from types import FrameType

POLL_SEC = 0.1
"""Longest time a spin loop waits before it looks at the flag again."""


class StopSignal:
    """Set when SIGINT or SIGTERM arrives; the first signal is handled gracefully."""

    def __init__(self) -> None:
        """Install the handlers for SIGINT and SIGTERM."""
        self.requested = False
        self.signal_name = ""
        signal.signal(signal.SIGINT, self._handle)
        signal.signal(signal.SIGTERM, self._handle)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        """Record the request; a second Ctrl-C falls back to the default (immediate) behaviour.

        Args:
            signum: The signal number.
            frame: The interrupted frame.
        """
        if self.requested and signum == signal.SIGINT:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        self.requested = True
        self.signal_name = signal.Signals(signum).name
