"""How ``gp2.launch.py`` ends: with the client, and as a failure when the mission failed.

``ros2 launch`` exits with what ``LaunchService.run()`` returns: 0, or 1 when an exception reached
the launch service. So a client that ends on its own with a non-zero status raises
:class:`MissionFailedError`; a completed mission (status 0) and a Ctrl-C of the launch end with 0.
"""

from launch import LaunchContext
from launch.actions import LogInfo, Shutdown
from launch.events.process import ProcessExited

from group_gp2.mission_outcome import (
    EXIT_CONFIG_ERROR,
    EXIT_GOAL_FAILED,
    EXIT_INTERRUPTED,
    EXIT_NO_SERVER,
)

CLIENT_STATUS = {
    EXIT_GOAL_FAILED: "a goal was rejected or failed, or the server was lost",
    EXIT_CONFIG_ERROR: "goals.yaml is incomplete or mistyped",
    EXIT_NO_SERVER: "no action server appeared",
    EXIT_INTERRUPTED: "interrupted",
}
"""What the client's exit statuses mean (:mod:`group_gp2.mission_outcome`)."""


class MissionFailedError(RuntimeError):
    """The client ended the mission with a non-zero exit status (``ros2 launch`` exits 1)."""


def end_launch_with_client(event: ProcessExited, context: LaunchContext) -> list:
    """End the launch when the client exits; a failed mission makes the launch fail.

    Args:
        event: The client's exit event (carries its return code).
        context: The launch context; ``is_shutdown`` tells a Ctrl-C of the launch from a client
            that ended on its own.

    Returns:
        The actions that shut the launch down after a completed mission, or nothing when the
        launch is already shutting down (Ctrl-C: the client was stopped, it did not fail).

    Raises:
        MissionFailedError: When the client exited on its own with a non-zero status.
    """
    code = event.returncode
    if code == 0:
        reason = "navigate_to_goal_client completed the mission"
        return [LogInfo(msg=f"{reason} (exit status 0): shutting down."), Shutdown(reason=reason)]
    if context.is_shutdown:
        return []
    meaning = CLIENT_STATUS.get(code, "see its log above")
    raise MissionFailedError(
        f"navigate_to_goal_client exited with status {code} ({meaning}): the mission failed, "
        "shutting down"
    )
