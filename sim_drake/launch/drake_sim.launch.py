"""Launch the headless Drake ROSbot simulation (``drake_sim``) on a standard ROS 2 install.

Usage::

    ros2 launch sim_drake drake_sim.launch.py
    ros2 launch sim_drake drake_sim.launch.py robots_file:=/path/robots.yaml real_time_factor:=5.0
    ros2 launch sim_drake drake_sim.launch.py lockstep:=true real_time_factor:=0.0
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description() -> LaunchDescription:
    """Declare the sim's main arguments and start the ``drake_sim`` node.

    Returns:
        The launch description.
    """
    default_robots = os.path.join(get_package_share_directory("sim_drake"), "config", "robots.yaml")
    arguments = [
        DeclareLaunchArgument(
            "robots_file",
            default_value=default_robots,
            description="YAML file with the robots, their namespaces and start poses",
        ),
        DeclareLaunchArgument(
            "real_time_factor",
            default_value="1.0",
            description="Simulation pace relative to the wall clock (<= 0: as fast as possible)",
        ),
        DeclareLaunchArgument(
            "lockstep",
            default_value="false",
            description="Wait at every control boundary for the commanding robots' cmd_vel (no "
            "lost control tick, the same run every time; real_time_factor is then an upper bound)",
        ),
        DeclareLaunchArgument(
            "seed", default_value="0", description="Seed of the IMU noise (reproducible runs)"
        ),
        DeclareLaunchArgument(
            "imu_noise", default_value="true", description="Gyro noise and bias on (true) or off"
        ),
    ]
    sim = Node(
        package="sim_drake",
        executable="drake_sim",
        name="drake_sim",
        output="screen",
        emulate_tty=True,
        parameters=[
            {
                "robots_file": LaunchConfiguration("robots_file"),
                "real_time_factor": ParameterValue(
                    LaunchConfiguration("real_time_factor"), value_type=float
                ),
                "lockstep": ParameterValue(LaunchConfiguration("lockstep"), value_type=bool),
                "seed": ParameterValue(LaunchConfiguration("seed"), value_type=int),
                "imu_noise": ParameterValue(LaunchConfiguration("imu_noise"), value_type=bool),
            }
        ],
    )
    return LaunchDescription([*arguments, sim])
