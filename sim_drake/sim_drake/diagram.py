"""Assemble the Drake diagram that simulates N ROSbots: controller → plant → odometry.

``build_fleet_diagram`` is the only place the systems are wired. The diagram exports one input,
``command`` ((v, w, stamp) per robot), and the outputs ``ground_truth_pose``,
``ground_truth_velocity``, ``odometry`` ((x, y, yaw, v, w) per robot) and ``body_command``.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder

from sim_drake.controller import DiffDriveController
from sim_drake.odometry import OdometryEstimator
from sim_drake.plant import ReducedModelParams, ReducedRosbotPlant
from sim_drake.rosbot import DiffDriveParams, ImuParams, RosbotGeometry


@dataclass(frozen=True)
class SimConfig:
    """Everything that configures the simulated robots (identical for every robot).

    Attributes:
        time_step: Fixed physics step in s (Gazebo's world uses 4 ms).
        geometry: Robot geometry, masses and joint limits.
        controller: diff_drive_controller configuration.
        imu: Gyro noise model and seed.
        gyro_weight: Weight of the gyro in the fused yaw rate.
        servo_time_constant: Wheel velocity servo time constant in s.
        odom_in_world_frame: True: every robot's odom frame is the world frame, so the estimate
            starts at the start pose. False: the estimate starts at (0, 0, 0) like a plain EKF.
    """

    time_step: float = 0.004
    geometry: RosbotGeometry = field(default_factory=RosbotGeometry)
    controller: DiffDriveParams = field(default_factory=DiffDriveParams)
    imu: ImuParams = field(default_factory=ImuParams)
    gyro_weight: float = 1.0
    servo_time_constant: float = 0.02
    odom_in_world_frame: bool = True


def command_vector(v: np.ndarray, w: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    """Pack per-robot commands into the diagram's ``command`` input layout.

    Args:
        v: Linear velocity command per robot in m/s.
        w: Angular velocity command per robot in rad/s.
        stamps: Command stamp per robot in s (NaN = no command yet).

    Returns:
        The flat (v, w, stamp) vector of length 3N.
    """
    return np.stack([v, w, stamps], axis=1).ravel()


def build_fleet_diagram(start_poses: np.ndarray, config: SimConfig) -> Diagram:
    """Build one diagram that simulates every robot.

    Args:
        start_poses: (x, y, yaw) per robot in the world frame, shape (N, 3).
        config: Simulation configuration.

    Returns:
        The diagram, with the exported ports described in the module docstring.
    """
    start_poses = np.asarray(start_poses, dtype=float).reshape(-1, 3)
    builder = DiagramBuilder()
    controller = builder.AddNamedSystem(
        "diff_drive_controller", DiffDriveController(len(start_poses), config.controller)
    )
    model = ReducedModelParams.from_robot(
        config.geometry, config.controller, config.servo_time_constant
    )
    plant = builder.AddNamedSystem(
        "rosbots", ReducedRosbotPlant(start_poses, model, config.time_step)
    )
    odom_start = start_poses if config.odom_in_world_frame else np.zeros_like(start_poses)
    odometry = builder.AddNamedSystem(
        "odometry",
        OdometryEstimator(
            odom_start,
            config.controller,
            config.imu,
            config.gyro_weight,
            config.controller.update_period,
            odom_start[:, 2] - start_poses[:, 2],
        ),
    )
    builder.Connect(controller.GetOutputPort("wheel_speed_command"), plant.get_input_port())
    builder.Connect(plant.GetOutputPort("wheel_speeds"), odometry.GetInputPort("wheel_speeds"))
    builder.Connect(plant.GetOutputPort("velocity"), odometry.GetInputPort("true_velocity"))
    builder.Connect(plant.GetOutputPort("pose"), odometry.GetInputPort("true_pose"))
    builder.ExportInput(controller.get_input_port(), "command")
    builder.ExportOutput(plant.GetOutputPort("pose"), "ground_truth_pose")
    builder.ExportOutput(plant.GetOutputPort("velocity"), "ground_truth_velocity")
    builder.ExportOutput(odometry.GetOutputPort("estimate"), "odometry")
    builder.ExportOutput(controller.GetOutputPort("body_command"), "body_command")
    diagram = builder.Build()
    diagram.set_name("rosbot_fleet")
    return diagram
