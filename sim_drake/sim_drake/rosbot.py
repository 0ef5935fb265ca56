"""ROSbot numbers (DESIGN §3) shared by the controller, the plant and the odometry estimate.

Everything here is plain data: no Drake, no ROS. The values are the Husarion ROSbot URDF and the
``diff_drive_controller`` / IMU configuration of the course's Gazebo world.
"""

from dataclasses import dataclass

SERVO_TIME_CONSTANT = 0.02
"""Time constant (s) of the simulated wheels' first-order velocity servo (``sim_drake.plant``)."""

PHYSICS_TIME_STEP = 0.004
"""Fixed physics step (s) of the simulated robots (Gazebo's world uses 4 ms)."""


@dataclass(frozen=True)
class RosbotGeometry:
    """Physical ROSbot geometry and inertia (the URDF of the robot being stood in for).

    Attributes:
        wheel_radius: Wheel radius in m.
        track: Lateral distance between left and right wheel centres in m.
        wheelbase: Longitudinal distance between front and rear axles in m.
        wheel_mass: Mass of one wheel in kg.
        wheel_width: Wheel width in m.
        wheel_max_torque: Joint effort limit of one wheel in N·m.
        wheel_max_speed: Joint velocity limit of one wheel in rad/s.
        body_mass: Body mass in kg.
        body_size: Body box (x, y, z) in m.
        body_inertia: Body principal inertia (ixx, iyy, izz) in kg·m².
    """

    wheel_radius: float = 0.0425
    track: float = 0.192
    wheelbase: float = 0.106
    wheel_mass: float = 0.074
    wheel_width: float = 0.036
    wheel_max_torque: float = 1.5
    wheel_max_speed: float = 24.0
    body_mass: float = 1.728
    body_size: tuple[float, float, float] = (0.197, 0.150, 0.080)
    body_inertia: tuple[float, float, float] = (0.004162, 0.00651, 0.008828)

    @property
    def total_mass(self) -> float:
        """Mass of body plus four wheels in kg."""
        return self.body_mass + 4.0 * self.wheel_mass


@dataclass(frozen=True)
class DiffDriveParams:
    """The ``diff_drive_controller`` configuration of the ROSbot (update rate 100 Hz).

    Attributes:
        wheel_separation: Nominal wheel separation in m (before the multiplier).
        wheel_separation_multiplier: Skid-steer correction applied to the separation.
        wheel_radius: Nominal wheel radius in m (before the multiplier).
        wheel_radius_multiplier: Correction applied to the radius.
        cmd_vel_timeout: Commands older than this (s) are ignored and the robot brakes to zero.
        max_linear_velocity: |v| limit in m/s.
        max_angular_velocity: |w| limit in rad/s.
        max_linear_acceleration: |dv/dt| limit in m/s².
        max_angular_acceleration: |dw/dt| limit in rad/s².
        update_period: Controller update period in s.
    """

    wheel_separation: float = 0.186
    wheel_separation_multiplier: float = 1.36
    wheel_radius: float = 0.0425
    wheel_radius_multiplier: float = 0.95
    cmd_vel_timeout: float = 0.5
    max_linear_velocity: float = 1.0
    max_angular_velocity: float = 3.14
    max_linear_acceleration: float = 1.0
    max_angular_acceleration: float = 4.0
    update_period: float = 0.01

    @property
    def effective_separation(self) -> float:
        """Separation the controller's kinematics use (0.186 × 1.36 m)."""
        return self.wheel_separation * self.wheel_separation_multiplier

    @property
    def effective_radius(self) -> float:
        """Radius the controller's kinematics use (0.0425 × 0.95 m)."""
        return self.wheel_radius * self.wheel_radius_multiplier


@dataclass(frozen=True)
class ImuParams:
    """IMU model of the ROSbot used by the odometry estimate.

    Attributes:
        gyro_noise_stddev: White-noise standard deviation of one yaw-rate sample in rad/s.
        gyro_bias: Constant yaw-rate bias in rad/s.
        enabled_noise: When False, the gyro reads the true yaw rate (no noise, no bias).
        seed: Seed of the noise generator (runs with the same seed are identical).
        yaw_time_constant: Time constant in s with which the fused yaw follows the IMU's absolute
            yaw (Gazebo's IMU reports the true orientation; its noise acts on the rates); 0 turns
            the correction off, and the estimate's yaw then drifts by the integrated gyro bias.
    """

    gyro_noise_stddev: float = 5.24e-3
    gyro_bias: float = 2e-3
    enabled_noise: bool = True
    seed: int = 0
    yaw_time_constant: float = 0.2
