"""Launch the GP2 NavigateToGoal action server and its three-goal client.

The simulation is not included: start it in another terminal first. Usage::

    ros2 launch group_gp2 gp2.launch.py
    ros2 launch group_gp2 gp2.launch.py goal_tolerance:=0.05 yaw_tolerance:=0.02
    ros2 launch group_gp2 gp2.launch.py --show-args
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description() -> LaunchDescription:
    """Build the launch description: two launch arguments, the server and the client.

    Returns:
        The launch description.
    """
    # 1. goals.yaml from the installed share directory, wherever the user launches from.
    goals_file = os.path.join(get_package_share_directory("group_gp2"), "config", "goals.yaml")

    # 2. Launch arguments forwarded to the server (visible with --show-args).
    goal_tolerance_arg = DeclareLaunchArgument(
        "goal_tolerance",
        default_value="0.10",
        description="Position tolerance of the NavigateToGoal server (m).",
    )
    yaw_tolerance_arg = DeclareLaunchArgument(
        "yaw_tolerance",
        default_value="0.05",
        description="Yaw tolerance of the NavigateToGoal server (rad).",
    )
    use_sim_time_arg = DeclareLaunchArgument(
        "use_sim_time",
        default_value="true",
        description="Use the simulator's /clock (true with the simulation running).",
    )
    use_sim_time = ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)

    # 3. The action server: gains keep their defaults, tolerances come from the arguments.
    server = Node(
        package="group_gp2",
        executable="navigate_to_goal_server",
        name="navigate_to_goal_server",
        output="screen",
        emulate_tty=True,
        parameters=[
            {
                "goal_tolerance": ParameterValue(
                    LaunchConfiguration("goal_tolerance"), value_type=float
                ),
                "yaw_tolerance": ParameterValue(
                    LaunchConfiguration("yaw_tolerance"), value_type=float
                ),
                "use_sim_time": use_sim_time,
            }
        ],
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

    # 5. Arguments first, then the nodes.
    return LaunchDescription(
        [goal_tolerance_arg, yaw_tolerance_arg, use_sim_time_arg, server, client]
    )
