"""Ctrl-C / SIGTERM handling for the executables: a flag, never an exception.

Raising ``KeyboardInterrupt`` from the signal handler is unsafe with rclpy: when the signal lands
while rclpy's C++ layer is converting a message, pybind11 turns the exception into an unrelated
``TypeError`` and the process dies before it can stop the robot. The handler therefore only sets
a flag, and the spin loops poll it between callbacks (at least every ``POLL_SEC``).

Once a main has cleaned up it calls :meth:`StopSignal.ignore_further`: under ``ros2 launch`` a
Ctrl-C arrives twice (from the terminal and forwarded by launch), and one landing in the
interpreter's teardown, where Python has restored the default handlers, would kill the process with
exit status -2 instead of its own. :func:`shut_down` is the one teardown of the mains (the
server's, the client's, and any other program that hosts these nodes).
"""

from __future__ import annotations

import signal
from collections.abc import Iterable
from types import FrameType
from typing import Any

import rclpy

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
            signum: ``SIGINT`` or ``SIGTERM`` (the two signals it is installed for).
            frame: The interrupted stack frame (unused).
        """
        if self.requested and signum == signal.SIGINT:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        self.requested = True
        self.signal_name = signal.Signals(signum).name

    @staticmethod
    def ignore_further() -> None:
        """Ignore SIGINT and SIGTERM from now on (called when the process is about to exit)."""
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def shut_down(nodes: Iterable[Any], executor: Any = None, stop: StopSignal | None = None) -> None:
    """The end of a main: destroy its nodes, shut rclpy down, then ignore further signals.

    Args:
        nodes: The main's nodes; each is removed from ``executor`` first when one is given.
        executor: The executor that spun them (shut down after the nodes), or None for
            rclpy's global one.
        stop: The main's :class:`StopSignal`; when given, SIGINT and SIGTERM are ignored
            afterwards (see the module docstring), so a late Ctrl-C cannot change the exit status.
    """
    for node in nodes:
        if executor is not None:
            executor.remove_node(node)
        node.destroy_node()
    if executor is not None:
        executor.shutdown()
    rclpy.try_shutdown()
    if stop is not None:
        stop.ignore_further()
