"""Launch the GP2 NavigateToGoal server and its three-goal client (start the simulation first).

``ros2 launch group_gp2 gp2.launch.py [goal_tolerance:=0.10] [yaw_tolerance:=0.05]``; the launch
ends with the client (exit status 1 when the mission failed: ``group_gp2.launch_exit``).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from group_gp2.launch_exit import end_launch_with_client


def generate_launch_description() -> LaunchDescription:
    """Build the launch description in the assignment's five steps.

    Returns:
        The launch arguments, the server and client nodes, and the end of the launch.
    """
    # 1. Resolve config/goals.yaml in the installed share directory of group_gp2.
    goals_file = os.path.join(get_package_share_directory("group_gp2"), "config", "goals.yaml")

    # 2. Declare the two launch arguments with their defaults and descriptions.
    goal_tolerance = DeclareLaunchArgument(
        "goal_tolerance", default_value="0.10", description="Position tolerance (m) of a goal."
    )
    yaw_tolerance = DeclareLaunchArgument(
        "yaw_tolerance", default_value="0.05", description="Final heading tolerance (rad)."
    )
    use_sim_time = DeclareLaunchArgument(
        "use_sim_time", default_value="true", description="Follow the simulator's /clock."
    )
    sim_time = ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)

    # 3. The action server, with the two arguments as doubles (goal_tolerance:=1 is 1.0).
    tolerances = {
        name: ParameterValue(LaunchConfiguration(name), value_type=float)
        for name in ("goal_tolerance", "yaw_tolerance")
    }
    server = Node(package="group_gp2", executable="navigate_to_goal_server",
                  name="navigate_to_goal_server", output="screen", emulate_tty=True,
                  parameters=[{**tolerances, "use_sim_time": sim_time}])  # fmt: skip

    # 4. The action client, with the nine goal parameters from goals.yaml.
    client = Node(package="group_gp2", executable="navigate_to_goal_client",
                  name="navigate_to_goal_client", output="screen", emulate_tty=True,
                  parameters=[goals_file, {"use_sim_time": sim_time}])  # fmt: skip

    # 5. Register the arguments and both nodes; the launch ends when the client does.
    end_with_client = OnProcessExit(target_action=client, on_exit=end_launch_with_client)
    return LaunchDescription([goal_tolerance, yaw_tolerance, use_sim_time, server, client,
                              RegisterEventHandler(end_with_client)])  # fmt: skip
