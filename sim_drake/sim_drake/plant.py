"""Reduced ROSbot model: body and wheel dynamics for N robots in one pydrake LeafSystem.

Why a reduced model and not the MultibodyPlant with wheel-ground contact (``multibody.py``, kept
as ``model:=multibody``): measured on the issue's checks, rigid contact rolls on the full 0.0425 m
radius, 1/0.95 faster than the controller's calibrated kinematics assume, so "0.5 m/s for 4 s"
travels 2.105 m (+5.25 %, outside 2.0 m ± 5 %) and the encoder odometry is 5.0 % short of the
truth; its skid-steer yaw rate depends on contact settings (0.89-1.05 rad/s for 1.0 rad/s); and
20 robots run at only ~2x real time. This model gives 2.000 m, odometry within 0.4 % (gyro noise),
1.000 rad/s, and 15-40x real time for 20 robots. Details: the package README ("Model choice").

The model takes the controller's calibrated kinematics (separation 0.186 x 1.36 m, radius
0.0425 x 0.95 m) as the ground truth and keeps the dynamics that matter to the navigation stack:

- each side's wheels follow the controller's wheel-speed set-point through a first-order velocity
  servo (time constant ``servo_time_constant``), saturated at the joint velocity limit (24 rad/s)
  and at the angular acceleration the joint torque limit (2 x 1.5 N·m per side) can give the
  robot's mass (about 1700 rad/s², ~68 m/s², never reached under the 1 m/s² controller limit);
- the body moves without slip with the effective kinematics: v = r (ωR + ωL) / 2,
  w = r (ωR − ωL) / B, integrated exactly along a circular arc over each step.

State per robot: (x, y, yaw, ωL, ωR); world frame, yaw in rad (unwrapped).

Robots bump (:func:`bump_stop`, issue 10): their body boxes (``sim_drake.contact``) may touch and,
in the step where they first meet, overlap by at most one step of travel; a robot whose step would
deepen a contact it is already in keeps its previous pose and its wheel speeds drop to zero (like
hitting a wall), while a robot commanded away from the contact leaves freely. There is no push and
no rebound: the model stands in for a floor where a collision is a failure to be reported.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from sim_drake.contact import Footprint, centre_bounds, detect, measure_pairs
from sim_drake.rosbot import SERVO_TIME_CONSTANT, DiffDriveParams, RosbotGeometry

STATE_SIZE = 5


@dataclass(frozen=True)
class ReducedModelParams:
    """Parameters of the reduced ROSbot model.

    Attributes:
        effective_radius: Rolling radius in m that maps wheel speed to ground speed.
        effective_separation: Track in m that maps the wheel speed difference to yaw rate.
        servo_time_constant: Time constant in s of the wheel velocity servo.
        max_wheel_speed: Wheel speed saturation in rad/s.
        max_wheel_acceleration: Wheel angular acceleration limit in rad/s² (from the torque limit).
        footprint: Body box of every robot for the bump rule; None lets robots pass through each
            other.
    """

    effective_radius: float
    effective_separation: float
    servo_time_constant: float
    max_wheel_speed: float
    max_wheel_acceleration: float
    footprint: Footprint | None = field(default=None)

    @classmethod
    def from_robot(
        cls,
        geometry: RosbotGeometry,
        controller: DiffDriveParams,
        servo_time_constant: float = SERVO_TIME_CONSTANT,
    ) -> "ReducedModelParams":
        """Derive the model from the URDF numbers and the controller calibration.

        Args:
            geometry: The robot's geometry, masses and joint limits.
            controller: The controller whose calibrated kinematics are taken as the truth.
            servo_time_constant: Wheel velocity servo time constant in s.

        Returns:
            The model parameters.
        """
        r = controller.effective_radius
        # Torque of the two wheels of one side against half the robot's mass (translation) plus
        # the two wheels' own spin inertia (solid discs).
        wheel_inertia = 0.5 * geometry.wheel_mass * geometry.wheel_radius**2
        reflected = 0.5 * geometry.total_mass * r**2 + 2.0 * wheel_inertia
        return cls(
            effective_radius=r,
            effective_separation=controller.effective_separation,
            servo_time_constant=servo_time_constant,
            max_wheel_speed=geometry.wheel_max_speed,
            max_wheel_acceleration=2.0 * geometry.wheel_max_torque / reflected,
            footprint=Footprint.from_geometry(geometry),
        )


def body_velocity(wheels: np.ndarray, radius: float, separation: float) -> np.ndarray:
    """Forward kinematics: wheel speeds (left, right) to body (v, w).

    Args:
        wheels: Wheel speeds in rad/s per robot, shape (N, 2).
        radius: Effective wheel radius in m.
        separation: Effective wheel separation in m.

    Returns:
        (v, w) per robot in m/s and rad/s, shape (N, 2).
    """
    left, right = wheels[:, 0], wheels[:, 1]
    return np.stack([0.5 * radius * (right + left), radius * (right - left) / separation], axis=1)


def integrate_pose(pose: np.ndarray, body: np.ndarray, dt: float) -> np.ndarray:
    """Move poses along the circular arcs of constant (v, w) over dt.

    Args:
        pose: (x, y, yaw) per robot, shape (N, 3).
        body: (v, w) per robot, shape (N, 2).
        dt: Time step in s.

    Returns:
        The new (x, y, yaw) per robot, shape (N, 3).
    """
    x, y, yaw = pose[:, 0], pose[:, 1], pose[:, 2]
    v, w = body[:, 0], body[:, 1]
    dyaw = w * dt
    # sinc form of the arc: exact for any w, and equal to the straight line for w → 0.
    chord = v * dt * np.sinc(dyaw / (2.0 * np.pi))
    heading = yaw + 0.5 * dyaw
    return np.stack([x + chord * np.cos(heading), y + chord * np.sin(heading), yaw + dyaw], axis=1)


def reduced_step(
    state: np.ndarray, wheel_command: np.ndarray, params: ReducedModelParams, dt: float
) -> np.ndarray:
    """The reduced model's dynamics: one fixed step for every robot.

    Args:
        state: (x, y, yaw, ωL, ωR) per robot, shape (N, 5).
        wheel_command: Wheel speed set-points (left, right) in rad/s, shape (N, 2).
        params: Model parameters.
        dt: Time step in s.

    Returns:
        The state after dt, shape (N, 5).
    """
    wheels = state[:, 3:5]
    target = np.clip(wheel_command, -params.max_wheel_speed, params.max_wheel_speed)
    # Exact discretisation of the first-order servo, then the torque-limited acceleration.
    change = (1.0 - np.exp(-dt / params.servo_time_constant)) * (target - wheels)
    max_change = params.max_wheel_acceleration * dt
    new_wheels = wheels + np.clip(change, -max_change, max_change)
    # Wheel speeds vary within the step; their mean drives the body (trapezoidal rule).
    body = body_velocity(
        0.5 * (wheels + new_wheels), params.effective_radius, params.effective_separation
    )
    new = np.hstack([integrate_pose(state[:, 0:3], body, dt), new_wheels])
    if params.footprint is None:
        return new
    return bump_stop(state, new, params.footprint)


def bump_stop(
    state: np.ndarray, stepped: np.ndarray, footprint: Footprint, tolerance: float = 1e-9
) -> np.ndarray:
    """The bump rule: robots that would deepen a contact they are in stay put, wheels stopped.

    For each pair whose footprints touch or overlap in ``state`` (clearance c0 <= 0), a robot whose
    own step (the other robot held where it was) makes the pair's clearance smaller than c0 is
    blocked; then, until nothing changes, both robots of a pair that the remaining moves together
    make deeper are blocked. A blocked robot keeps its pose of ``state`` and its wheel speeds become
    0. Pairs that were apart may meet (the first touch); a robot moving out of a contact leaves.

    Args:
        state: (x, y, yaw, ωL, ωR) per robot before the step, shape (N, 5).
        stepped: The same after the step without contact, shape (N, 5).
        footprint: Body box of every robot.
        tolerance: Clearance change (m) below which a move does not count as deepening (rounding).

    Returns:
        The state after the step with the bump rule applied, shape (N, 5) (a new array).
    """
    result = np.array(stepped, dtype=float)
    if len(state) < 2 or not (centre_bounds(state[:, 0:3], footprint)[2] <= 0.0).any():
        return result  # the broad phase proves every pair apart (the common, cheap case)
    before = detect(state[:, 0:3], footprint, margin=0.0)
    touching = before.in_contact
    if not touching.any():
        return result
    i, j, c0 = before.first[touching], before.second[touching], before.clearance[touching]
    old, new = state[:, 0:3], stepped[:, 0:3]
    limit = c0 - tolerance
    blocked = np.zeros(len(state), dtype=bool)
    blocked[i[measure_pairs(new[i], old[j], footprint)[0] < limit]] = True
    blocked[j[measure_pairs(old[i], new[j], footprint)[0] < limit]] = True
    while True:
        pose = np.where(blocked[:, None], old, new)
        deeper = (measure_pairs(pose[i], pose[j], footprint)[0] < limit) & ~(
            blocked[i] & blocked[j]
        )
        if not deeper.any():
            break
        blocked[i[deeper]] = blocked[j[deeper]] = True
    result[blocked, 0:3] = old[blocked]
    result[blocked, 3:5] = 0.0
    return result


class ReducedRosbotPlant(LeafSystem):
    """N ROSbots with the reduced body+wheel model, stepped at a fixed dt.

    Ports:
        wheel_speed_command (input, 2N): wheel speed set-points (left, right) per robot.
        state (output, 5N): (x, y, yaw, ωL, ωR) per robot.
        pose (output, 3N): ground-truth (x, y, yaw) per robot.
        velocity (output, 2N): ground-truth body (v, w) per robot.
        wheel_speeds (output, 2N): measured wheel speeds (left, right), i.e. the encoders.
    """

    def __init__(
        self, start_poses: np.ndarray, params: ReducedModelParams, time_step: float
    ) -> None:
        """Declare ports, the state and the periodic step.

        Args:
            start_poses: (x, y, yaw) per robot, shape (N, 3).
            params: Model parameters.
            time_step: Fixed physics step in s.
        """
        super().__init__()
        self._n = len(start_poses)
        self._params = params
        self._dt = time_step
        initial = np.zeros((self._n, STATE_SIZE))
        initial[:, 0:3] = start_poses
        self._command = self.DeclareVectorInputPort("wheel_speed_command", 2 * self._n)
        state = self.DeclareDiscreteState(initial.ravel())
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        self.DeclareStateOutputPort("state", state)
        deps = {self.xd_ticket()}
        self.DeclareVectorOutputPort("pose", 3 * self._n, self._calc_pose, deps)
        self.DeclareVectorOutputPort("velocity", 2 * self._n, self._calc_velocity, deps)
        self.DeclareVectorOutputPort("wheel_speeds", 2 * self._n, self._calc_wheels, deps)

    def _state(self, context: Context) -> np.ndarray:
        """Read the state as an (N, 5) array.

        Returns:
            The state, one row per robot.
        """
        return context.get_discrete_state_vector().value().reshape(self._n, STATE_SIZE)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        """Step every robot by the fixed dt (Drake's discrete update)."""
        command = self._command.Eval(context).reshape(self._n, 2)
        new = reduced_step(self._state(context), command, self._params, self._dt)
        discrete_state.set_value(new.ravel())

    def _calc_pose(self, context: Context, output: BasicVector) -> None:
        """Output the ground-truth poses."""
        output.SetFromVector(self._state(context)[:, 0:3].ravel())

    def _calc_velocity(self, context: Context, output: BasicVector) -> None:
        """Output the ground-truth body velocities."""
        wheels = self._state(context)[:, 3:5]
        body = body_velocity(
            wheels, self._params.effective_radius, self._params.effective_separation
        )
        output.SetFromVector(body.ravel())

    def _calc_wheels(self, context: Context, output: BasicVector) -> None:
        """Output the wheel speeds the encoders measure."""
        output.SetFromVector(self._state(context)[:, 3:5].ravel())
