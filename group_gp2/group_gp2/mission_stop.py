"""Ctrl-C / SIGTERM of the client's mission: send nothing more, cancel the current goal."""

from __future__ import annotations

from rclpy.action.client import ClientGoalHandle
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.task import Future

from group_gp2.log_format import format_totals
from group_gp2.mission_outcome import status_name


class MissionStop:
    """The stop of a mission, once asked for: no further goal, the current one canceled.

    A goal whose request is still in flight is canceled as soon as the server accepts it (the
    client's goal-response callback calls :meth:`cancel`), so a Ctrl-C between sending and
    acceptance does not leave it running.

    Attributes:
        done: None until the stop is asked for; then a future done when nothing is left to wait
            for: the cancel was answered, the goal was rejected or ended, or no goal was active.
    """

    def __init__(self, logger: RcutilsLogger) -> None:
        """Nothing stopped yet.

        Args:
            logger: The client node's logger.
        """
        self._logger = logger
        self.done: Future | None = None

    @property
    def requested(self) -> bool:
        """True once the stop was asked for."""
        return self.done is not None

    def begin(self, label: str, in_flight: bool, handle: ClientGoalHandle | None) -> Future:
        """Ask for the stop (again: the same future).

        Args:
            label: The current goal, ``"2/3"``.
            in_flight: A goal was sent and has not ended.
            handle: The current goal once accepted, None while its request is in flight.

        Returns:
            :attr:`done`.
        """
        if self.done is not None:
            return self.done
        self.done = Future()
        if not in_flight:
            self.finish()
        elif handle is not None:
            self.cancel(handle, label)
        else:
            self._logger.warn(
                f"Goal {label} was sent but not answered yet: waiting for the server's response to "
                "cancel it if it is accepted."
            )
        return self.done

    def cancel(self, handle: ClientGoalHandle, label: str) -> None:
        """Request the cancel of an accepted goal; the stop is finished when it is answered.

        Args:
            handle: The current goal, accepted by the server.
            label: The goal, ``"2/3"``.
        """
        self._logger.warn(f"Canceling goal {label}.")
        handle.cancel_goal_async().add_done_callback(lambda _f: self.finish())

    def goal_ended(self, label: str, result: Future) -> None:
        """The current goal ended after the stop was asked for (canceled or not): log how.

        Args:
            label: The goal, ``"2/3"``.
            result: The goal's ``get_result_async`` future (status + result).
        """
        response = result.result() if result.exception() is None else None
        if response is not None:
            totals = format_totals(response.result.total_distance, response.result.elapsed_time)
            self._logger.warn(f"Goal {label} ended with status {status_name(response.status)} "
                              f"after the interrupt. {totals}")  # fmt: skip
        self.finish()

    def finish(self) -> None:
        """Complete :attr:`done` (no-op before the stop was asked for)."""
        if self.done is not None and not self.done.done():
            self.done.set_result(True)
