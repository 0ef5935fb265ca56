"""Launch the GP2 NavigateToGoal action server and its three-goal client.

The simulation is not included: start it in another terminal first. Usage::

    ros2 launch group_gp2 gp2.launch.py
    ros2 launch group_gp2 gp2.launch.py goal_tolerance:=0.05 yaw_tolerance:=0.02
    ros2 launch group_gp2 gp2.launch.py --show-args

The tolerance arguments reach the server as doubles (``goal_tolerance:=1`` is 1.0, not an integer).

The launch ends when the client ends; the server is then stopped with SIGINT. Exit status of
``ros2 launch``: 0 after a completed mission; 1 when the client ended on its own with a non-zero
status (a goal rejected or failed, the server lost, a bad goals.yaml, no server: the client's log
and launch's error line give its status); 0 after Ctrl-C, as for any launch (the client cancels
its goal and says so). ``ros2 launch`` cannot pass the client's own status on: it exits with what
``LaunchService.run()`` returns, which is 0, or 1 when an exception reached the launch service
(launch 3.4, ``launch_service.py``). A failed mission therefore raises one, which launch logs as
``Caught exception in launch (see debug for traceback): navigate_to_goal_client exited with status
N (...)`` before it shuts the server down.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.events.process import ProcessExited
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from group_gp2.controller import Gains, parameter_table

TOLERANCE_ARGUMENTS = ("goal_tolerance", "yaw_tolerance")
"""The server parameters offered as launch arguments (defaults: :class:`Gains`)."""

_CLIENT_STATUS = {
    1: "a goal was rejected or failed, or the server was lost",
    2: "goals.yaml is incomplete or mistyped",
    3: "no action server appeared",
    130: "interrupted",
}
"""What the client's exit statuses mean (its main module's docstring)."""


class MissionFailedError(RuntimeError):
    """The client ended the mission with a non-zero exit status (makes ``ros2 launch`` exit 1)."""


def end_launch_with_client(event: ProcessExited, context: LaunchContext) -> list:
    """End the launch when the client exits; a failed mission makes the launch fail.

    Args:
        event: The client's exit event (carries its return code).
        context: The launch context; ``is_shutdown`` tells a Ctrl-C of the launch from a client
            that ended on its own.

    Returns:
        The actions that shut the launch down after a successful mission, or nothing when the
        launch is already shutting down (Ctrl-C: the client was stopped, it did not fail).

    Raises:
        MissionFailedError: When the client exited on its own with a non-zero status; launch
            logs it, shuts down the server and exits with status 1.
    """
    code = event.returncode
    if code == 0:
        reason = "navigate_to_goal_client completed the mission"
        return [LogInfo(msg=f"{reason} (exit status 0): shutting down."), Shutdown(reason=reason)]
    if context.is_shutdown:
        return []
    meaning = _CLIENT_STATUS.get(code, "see its log above")
    raise MissionFailedError(
        f"navigate_to_goal_client exited with status {code} ({meaning}): the mission failed, "
        "shutting down"
    )


def generate_launch_description() -> LaunchDescription:
    """Build the launch description: the launch arguments, the server and the client.

    Called by ``ros2 launch group_gp2 gp2.launch.py``; importing ``group_gp2.controller`` needs
    the installed package (sourced workspace), as the nodes do.

    Returns:
        ``goal_tolerance``, ``yaw_tolerance`` and ``use_sim_time`` arguments, the server and
        client nodes, and the handler that ends the launch with the client.
    """
    # 1. goals.yaml from the installed share directory, wherever the user launches from.
    goals_file = os.path.join(get_package_share_directory("group_gp2"), "config", "goals.yaml")

    # 2. Launch arguments forwarded to the server (visible with --show-args): defaults and
    #    descriptions are the controller's table (group_gp2.controller.Gains), written once.
    gains = parameter_table(Gains)
    tolerance_args = [
        DeclareLaunchArgument(name, default_value=str(gains[name][0]), description=gains[name][1])
        for name in TOLERANCE_ARGUMENTS
    ]
    use_sim_time_arg = DeclareLaunchArgument(
        "use_sim_time",
        default_value="true",
        description="Use the simulator's /clock (true with the simulation running).",
    )
    use_sim_time = ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)

    # 3. The action server: gains keep their defaults, tolerances come from the arguments (as
    #    doubles: goal_tolerance:=1 is 1.0).
    tolerances = {
        name: ParameterValue(LaunchConfiguration(name), value_type=float)
        for name in TOLERANCE_ARGUMENTS
    }
    server = Node(
        package="group_gp2",
        executable="navigate_to_goal_server",
        name="navigate_to_goal_server",
        output="screen",
        emulate_tty=True,
        parameters=[{**tolerances, "use_sim_time": use_sim_time}],
    )

    # 4. The action client: the nine goal parameters come from goals.yaml.
    client = Node(
        package="group_gp2",
        executable="navigate_to_goal_client",
        name="navigate_to_goal_client",
        output="screen",
        emulate_tty=True,
        parameters=[goals_file, {"use_sim_time": use_sim_time}],
    )

    # 5. The launch ends with the client, successful or not (see the module docstring).
    end_with_client = RegisterEventHandler(
        OnProcessExit(target_action=client, on_exit=end_launch_with_client)
    )

    # 6. Arguments first, then the nodes.
    return LaunchDescription([*tolerance_args, use_sim_time_arg, server, client, end_with_client])
