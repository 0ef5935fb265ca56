"""Emulation of ``diff_drive_controller`` (ros2_controllers, Jazzy) as a pydrake LeafSystem.

Semantics reproduced from the real controller (DESIGN §3):

- the command is a TwistStamped; a zero stamp means "now" (see :func:`resolve_stamp`);
- a command older than ``cmd_vel_timeout`` is ignored and the target becomes zero (brake); the
  speed limiter still applies, so braking from 0.5 m/s takes 0.5 s at 1 m/s²;
- the speed limiter clamps the change per update to the acceleration limits and then the value to
  the velocity limits (|v| ≤ 1.0 m/s, |w| ≤ 3.14 rad/s, |dv/dt| ≤ 1.0 m/s², |dw/dt| ≤ 4.0 rad/s²);
- wheel speeds come from the controller's effective kinematics (separation 0.186 × 1.36 m, radius
  0.0425 × 0.95 m) and are held until the next 100 Hz update.

The system is vectorised over N robots: the ``command`` input holds (v, w, stamp) per robot, where a
NaN stamp means "no command received yet".
"""

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from sim_drake.rosbot import DiffDriveParams


def resolve_stamp(stamp_sec: float, now_sec: float) -> float:
    """Apply the controller's rule that a zero header stamp means "now".

    Args:
        stamp_sec: The command's header stamp in seconds.
        now_sec: The current (simulation) time in seconds.

    Returns:
        The stamp the timeout check must use.
    """
    return now_sec if stamp_sec == 0.0 else stamp_sec


def limit_command(
    target: np.ndarray,
    stamps: np.ndarray,
    previous: np.ndarray,
    now: float,
    params: DiffDriveParams,
) -> np.ndarray:
    """One controller update: timeout, acceleration and velocity limits for every robot.

    Args:
        target: Commanded (v, w) per robot, shape (N, 2).
        stamps: Command stamps in seconds per robot, shape (N,); NaN = no command yet.
        previous: The (v, w) the controller output at the previous update, shape (N, 2).
        now: Current time in seconds.
        params: Controller configuration.

    Returns:
        The limited (v, w) per robot, shape (N, 2).
    """
    # A future stamp gives a negative age and is never stale, as in the real controller.
    stale = ~(now - stamps <= params.cmd_vel_timeout)  # NaN (no command) counts as stale.
    wanted = np.where(stale[:, None], 0.0, target)
    dt = params.update_period
    max_step = np.array([params.max_linear_acceleration, params.max_angular_acceleration]) * dt
    limited = previous + np.clip(wanted - previous, -max_step, max_step)
    max_vel = np.array([params.max_linear_velocity, params.max_angular_velocity])
    return np.clip(limited, -max_vel, max_vel)


def wheel_speeds(body: np.ndarray, params: DiffDriveParams) -> np.ndarray:
    """Inverse kinematics of the controller: body (v, w) to wheel speeds (left, right).

    Args:
        body: (v, w) per robot, shape (N, 2).
        params: Controller configuration (its effective separation and radius are used).

    Returns:
        Wheel angular speeds (left, right) in rad/s per robot, shape (N, 2).
    """
    half = 0.5 * params.effective_separation
    v, w = body[:, 0], body[:, 1]
    return np.stack([v - w * half, v + w * half], axis=1) / params.effective_radius


class DiffDriveController(LeafSystem):
    """diff_drive_controller for N robots at 100 Hz.

    Ports:
        command (input, 3N): (v, w, stamp) per robot.
        wheel_speed_command (output, 2N): (left, right) wheel speed set-points in rad/s.
        body_command (output, 2N): the limited (v, w) per robot.
    """

    def __init__(self, num_robots: int, params: DiffDriveParams) -> None:
        """Declare ports, the (v, w) state and the periodic update.

        Args:
            num_robots: Number of robots N.
            params: Controller configuration.
        """
        super().__init__()
        self._n = num_robots
        self._params = params
        self._command = self.DeclareVectorInputPort("command", 3 * num_robots)
        state = self.DeclareDiscreteState(2 * num_robots)
        self.DeclarePeriodicDiscreteUpdateEvent(params.update_period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "wheel_speed_command", 2 * num_robots, self._calc_wheels, {self.xd_ticket()}
        )
        self.DeclareStateOutputPort("body_command", state)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        """Advance the limited command by one controller period.

        Args:
            context: The system's context.
            discrete_state: Where the new (v, w) state is written.
        """
        command = self._command.Eval(context).reshape(self._n, 3)
        previous = context.get_discrete_state_vector().value().reshape(self._n, 2)
        limited = limit_command(
            command[:, :2], command[:, 2], previous, context.get_time(), self._params
        )
        discrete_state.set_value(limited.ravel())

    def _calc_wheels(self, context: Context, output: BasicVector) -> None:
        """Compute the wheel speed set-points from the held (v, w).

        Args:
            context: The system's context.
            output: The output vector to fill.
        """
        body = context.get_discrete_state_vector().value().reshape(self._n, 2)
        output.SetFromVector(wheel_speeds(body, self._params).ravel())
