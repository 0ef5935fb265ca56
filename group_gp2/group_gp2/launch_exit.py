"""How ``gp2.launch.py`` ends: with the client, and as a failure when the mission failed.

``ros2 launch`` exits with what ``LaunchService.run()`` returns: 0, or 1 when an exception reached
the launch service. So a client that ends on its own with a non-zero status raises
:class:`MissionFailedError`; a completed mission (status 0) and a Ctrl-C of the launch end with 0.
"""

from launch import LaunchContext
from launch.actions import LogInfo, Shutdown
from launch.events.process import ProcessExited

CLIENT_STATUS = {
    1: "a goal was rejected or failed, or the server was lost",
    2: "goals.yaml is incomplete or mistyped",
    3: "no action server appeared",
    130: "interrupted",
}
"""What the client's exit statuses mean (see ``scripts/main_navigate_to_goal_client.py``)."""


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
