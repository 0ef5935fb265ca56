"""The robot's own pose estimate: wheel odometry fused with the IMU's yaw rate and yaw.

This stands in for the ROSbot's ``robot_localization`` EKF (2-D, fusing the wheel odometry's
vx/vyaw and the IMU's yaw/vyaw) that publishes ``odometry/filtered``. At every 100 Hz update:

- the encoders (true wheel speeds) give v and a wheel yaw rate through the controller's effective
  kinematics;
- the gyro reads the true yaw rate plus a constant bias and white noise (DESIGN §3: σ 5.24e-3 rad/s
  per sample, bias 2e-3 rad/s), drawn from a seeded generator so runs are reproducible; with noise
  switched off it reads the truth;
- the fused yaw rate is ``gyro_weight · gyro + (1 − gyro_weight) · wheel`` (default weight 1: the
  EKF trusts the IMU for yaw, as it must on a skid-steer robot), integrated over the step;
- the IMU's absolute yaw corrects that prediction: the fused yaw moves towards it by
  ``dt / yaw_time_constant`` of the wrapped difference each update (a first-order complementary
  filter, the steady-state form of the EKF's yaw update). Gazebo's IMU sensor reports the true
  orientation (its noise model acts on the rates), so this yaw is the ground truth expressed in the
  odom frame; ``yaw_time_constant`` 0 turns the correction off and the yaw then drifts by the
  integrated gyro bias;
- the position integrates v along the fused heading.

With the correction on, the gyro bias costs only ``bias · yaw_time_constant`` of steady yaw error
(4e-4 rad by default), as on the real robot whose EKF holds the heading to the IMU.
"""

import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from sim_drake.plant import body_velocity, integrate_pose
from sim_drake.rosbot import DiffDriveParams, ImuParams

ESTIMATE_SIZE = 5


def fuse_step(
    estimate: np.ndarray,
    wheels: np.ndarray,
    gyro: np.ndarray,
    imu_yaw: np.ndarray,
    controller: DiffDriveParams,
    gyro_weight: float,
    yaw_gain: float,
    dt: float,
) -> np.ndarray:
    """Advance the estimate (x, y, yaw, v, w) of every robot by one update.

    Args:
        estimate: (x, y, yaw, v, w) per robot, shape (N, 5).
        wheels: Measured wheel speeds (left, right) in rad/s, shape (N, 2).
        gyro: Measured yaw rate in rad/s, shape (N,).
        imu_yaw: The IMU's absolute yaw in the odom frame in rad, shape (N,).
        controller: Controller whose effective kinematics convert the wheel speeds.
        gyro_weight: Weight of the gyro in the fused yaw rate, in [0, 1].
        yaw_gain: Fraction of the IMU yaw innovation applied per update, in [0, 1] (0 = none).
        dt: Update period in s.

    Returns:
        The new estimate, shape (N, 5).
    """
    wheel_body = body_velocity(wheels, controller.effective_radius, controller.effective_separation)
    yaw_rate = gyro_weight * gyro + (1.0 - gyro_weight) * wheel_body[:, 1]
    body = np.stack([wheel_body[:, 0], yaw_rate], axis=1)
    pose = integrate_pose(estimate[:, 0:3], body, dt)
    # The innovation is wrapped so the correction takes the short way round at ±pi; the estimated
    # yaw itself stays unwrapped like the plant's.
    innovation = np.arctan2(np.sin(imu_yaw - pose[:, 2]), np.cos(imu_yaw - pose[:, 2]))
    pose[:, 2] += yaw_gain * innovation
    return np.hstack([pose, body])


class OdometryEstimator(LeafSystem):
    """Pose estimate of N robots from encoders and a gyro, updated at 100 Hz.

    Ports:
        wheel_speeds (input, 2N): measured wheel speeds (left, right).
        true_velocity (input, 2N): ground-truth body (v, w); the gyro samples w.
        true_pose (input, 3N): ground-truth (x, y, yaw); the IMU's orientation samples the yaw.
        estimate (output, 5N): (x, y, yaw, v, w) per robot in the odom frame.
    """

    def __init__(
        self,
        start_poses: np.ndarray,
        controller: DiffDriveParams,
        imu: ImuParams,
        gyro_weight: float = 1.0,
        update_period: float = 0.01,
        odom_yaw_offset: np.ndarray | None = None,
    ) -> None:
        """Declare ports, the estimate state and the periodic update.

        Args:
            start_poses: Initial estimate (x, y, yaw) per robot, shape (N, 3).
            controller: Controller whose effective kinematics convert the wheel speeds.
            imu: Gyro noise model and seed.
            gyro_weight: Weight of the gyro in the fused yaw rate, in [0, 1].
            update_period: Update period in s.
            odom_yaw_offset: Yaw of the world frame in each robot's odom frame (rad), shape (N,),
                which turns the IMU's world yaw into odom yaw; zeros when odom is the world frame.
        """
        super().__init__()
        self._n = len(start_poses)
        self._controller = controller
        self._imu = imu
        self._gyro_weight = gyro_weight
        self._dt = update_period
        self._rng = np.random.default_rng(imu.seed)
        self._yaw_gain = (
            min(1.0, update_period / imu.yaw_time_constant) if imu.yaw_time_constant > 0 else 0.0
        )
        self._yaw_offset = (
            np.zeros(self._n) if odom_yaw_offset is None else np.asarray(odom_yaw_offset, float)
        )
        initial = np.zeros((self._n, ESTIMATE_SIZE))
        initial[:, 0:3] = start_poses
        self._wheels = self.DeclareVectorInputPort("wheel_speeds", 2 * self._n)
        self._truth = self.DeclareVectorInputPort("true_velocity", 2 * self._n)
        self._true_pose = self.DeclareVectorInputPort("true_pose", 3 * self._n)
        state = self.DeclareDiscreteState(initial.ravel())
        self.DeclarePeriodicDiscreteUpdateEvent(update_period, 0.0, self._update)
        self.DeclareStateOutputPort("estimate", state)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        """Sample the sensors and advance the estimate.

        Args:
            context: The system's context.
            discrete_state: Where the new estimate is written.
        """
        wheels = self._wheels.Eval(context).reshape(self._n, 2)
        gyro = self._truth.Eval(context).reshape(self._n, 2)[:, 1].copy()
        if self._imu.enabled_noise:
            gyro += self._imu.gyro_bias
            gyro += self._rng.normal(0.0, self._imu.gyro_noise_stddev, self._n)
        estimate = context.get_discrete_state_vector().value().reshape(self._n, ESTIMATE_SIZE)
        true_yaw = self._true_pose.Eval(context).reshape(self._n, 3)[:, 2]
        new = fuse_step(
            estimate,
            wheels,
            gyro,
            true_yaw + self._yaw_offset,
            self._controller,
            self._gyro_weight,
            self._yaw_gain,
            self._dt,
        )
        discrete_state.set_value(new.ravel())
