"""Launch a fleet mission on a standard ROS 2 install: Drake sim, one server per robot, the runner.

Usage::

    ros2 launch fleet fleet.launch.py mission:=/path/to/missions/triangle_3robots.yaml
    ros2 launch fleet fleet.launch.py mission:=$PWD/missions/gp2.yaml use_sim:=false

The same pieces as ``fleet run`` (which needs no ``launch``): the sim gets a robots file written
from the mission's robots and start poses, each robot namespace gets a GP2
``navigate_to_goal_server`` (with ``use_sim_time``), and ``mission_runner`` runs the mission; when
the runner exits, the whole launch shuts down.
"""

import tempfile
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.conditions import IfCondition
from launch.launch_context import LaunchContext
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from fleet.core.mission import load_mission
from fleet.ros.bringup import write_robots_file


def _mission_nodes(context: LaunchContext) -> list[Node]:
    """Create the sim, server and runner nodes for the mission file given on the command line.

    Args:
        context: The launch context holding the resolved arguments.

    Returns:
        The actions to launch.
    """
    mission_file = Path(LaunchConfiguration("mission").perform(context)).resolve()
    mission = load_mission(mission_file)  # raises with file, field path and message if invalid
    rtf = float(LaunchConfiguration("real_time_factor").perform(context))
    lockstep = LaunchConfiguration("lockstep").perform(context).lower() == "true"
    robots_file = write_robots_file(
        mission, Path(tempfile.mkdtemp(prefix="fleet_launch_")) / "robots.yaml"
    )
    use_sim = LaunchConfiguration("use_sim")
    actions: list[Node] = [
        Node(
            package="sim_drake",
            executable="drake_sim",
            output="screen",
            emulate_tty=True,
            parameters=[
                {"robots_file": str(robots_file), "real_time_factor": rtf, "lockstep": lockstep}
            ],
            condition=IfCondition(use_sim),
        )
    ]
    for robot in mission.robots:
        actions.append(
            Node(
                package="group_gp2",
                executable="navigate_to_goal_server",
                namespace=robot.namespace,
                output="screen",
                emulate_tty=True,
                parameters=[{"use_sim_time": True}],
            )
        )
    actions.append(
        Node(
            package="fleet",
            executable="mission_runner",
            name="fleet_runner",
            output="screen",
            emulate_tty=True,
            arguments=[str(mission_file), "--use-sim-time", "--no-view"],
            on_exit=Shutdown(reason="mission finished"),
        )
    )
    return actions


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments and defer node creation until the mission file is known.

    Returns:
        The launch description.
    """
    return LaunchDescription(
        [
            DeclareLaunchArgument("mission", description="Mission YAML file (absolute path)."),
            DeclareLaunchArgument(
                "real_time_factor", default_value="1.0", description="Simulation speed."
            ),
            DeclareLaunchArgument(
                "lockstep",
                default_value="false",
                description="Sim in lockstep with the servers (no lost control tick; "
                "real_time_factor is then an upper bound, 0 = none).",
            ),
            DeclareLaunchArgument(
                "use_sim",
                default_value="true",
                description="Start the Drake simulation (false: robots or another sim exist).",
            ),
            OpaqueFunction(function=_mission_nodes),
        ]
    )
