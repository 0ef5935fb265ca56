"""Assemble the Drake diagram that simulates N ROSbots: controller → plant → odometry.

``build_fleet_diagram`` is the only place the systems are wired. The diagram exports one input,
``command`` ((v, w, stamp) per robot), and the outputs ``ground_truth_pose``,
``ground_truth_velocity``, ``odometry`` ((x, y, yaw, v, w) per robot) and ``body_command``; its
subsystem ``contacts`` (:class:`sim_drake.contact_monitor.ContactMonitor`) checks the robots'
footprints for contact at every physics step.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem

from sim_drake.contact import Footprint
from sim_drake.contact_monitor import ContactMonitor
from sim_drake.controller import DiffDriveController
from sim_drake.odometry import OdometryEstimator
from sim_drake.plant import ReducedModelParams, ReducedRosbotPlant
from sim_drake.rosbot import (
    PHYSICS_TIME_STEP,
    SERVO_TIME_CONSTANT,
    DiffDriveParams,
    ImuParams,
    RosbotGeometry,
)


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

    time_step: float = PHYSICS_TIME_STEP
    geometry: RosbotGeometry = field(default_factory=RosbotGeometry)
    controller: DiffDriveParams = field(default_factory=DiffDriveParams)
    imu: ImuParams = field(default_factory=ImuParams)
    gyro_weight: float = 1.0
    servo_time_constant: float = SERVO_TIME_CONSTANT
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
    builder.Connect(controller.GetOutputPort("wheel_speed_command"), plant.get_input_port())
    return finish_fleet_diagram(builder, controller, plant, start_poses, config, "rosbot_fleet")


def finish_fleet_diagram(
    builder: DiagramBuilder,
    controller: DiffDriveController,
    truth: LeafSystem,
    start_poses: np.ndarray,
    config: SimConfig,
    name: str,
) -> Diagram:
    """Add the odometry estimate, export the common ports and build (shared by both models).

    Args:
        builder: The builder holding the controller and the robot model.
        controller: The diff_drive_controller emulation.
        truth: The system whose ``pose``, ``velocity`` and ``wheel_speeds`` outputs are the
            ground truth (the reduced plant, or the multibody model's truth extractor).
        start_poses: (x, y, yaw) per robot in the world frame, shape (N, 3).
        config: Simulation configuration.
        name: Name of the diagram.

    Returns:
        The diagram, with the exported ports described in the module docstring.
    """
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
    builder.Connect(truth.GetOutputPort("wheel_speeds"), odometry.GetInputPort("wheel_speeds"))
    builder.Connect(truth.GetOutputPort("velocity"), odometry.GetInputPort("true_velocity"))
    builder.Connect(truth.GetOutputPort("pose"), odometry.GetInputPort("true_pose"))
    monitor = builder.AddNamedSystem(
        "contacts",
        ContactMonitor(
            len(start_poses), Footprint.from_geometry(config.geometry), config.time_step
        ),
    )
    builder.Connect(truth.GetOutputPort("pose"), monitor.get_input_port())
    builder.ExportInput(controller.get_input_port(), "command")
    builder.ExportOutput(truth.GetOutputPort("pose"), "ground_truth_pose")
    builder.ExportOutput(truth.GetOutputPort("velocity"), "ground_truth_velocity")
    builder.ExportOutput(odometry.GetOutputPort("estimate"), "odometry")
    builder.ExportOutput(controller.GetOutputPort("body_command"), "body_command")
    diagram = builder.Build()
    diagram.set_name(name)
    return diagram
