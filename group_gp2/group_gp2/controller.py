"""ROS-free two-phase proportional controller of the GP2 navigation server.

This module is the course's reference ``p_controller_demo.py`` restated as pure functions, so that
it can be unit-tested without ROS and reused by the action server, the benchmark and the tests.

Each 50 ms control tick:

* ``dx, dy`` to the goal, ``rho = hypot(dx, dy)``;
* **phase 1 (position)** while ``rho > goal_tolerance``:
  ``alpha = wrap(atan2(dy, dx) - yaw)``, ``v = clip(k_rho * rho, MAX_LINEAR)``,
  ``w = clip(k_alpha * alpha, MAX_ANGULAR)``;
* **phase 2 (orientation)** otherwise: ``yaw_error = wrap(goal_yaw - yaw)``, ``v = 0``,
  ``w = clip(k_yaw * yaw_error, MAX_ANGULAR)``;
* the goal is reached when ``rho <= goal_tolerance`` and ``|yaw_error| < yaw_tolerance`` hold on the
  same sample; the command is then zero.

The one addition to the reference is hysteresis on the phase decision (see :func:`next_phase`): the
reference re-decides the phase from ``rho`` alone on every tick, which chatters between the phases
when odometry noise or a slight drift while turning in place keeps ``rho`` around the tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from scipy.spatial.transform import Rotation

MAX_LINEAR = 0.5
"""Linear speed limit of the reference controller (m/s)."""

MAX_ANGULAR = 1.0
"""Angular speed limit of the reference controller (rad/s)."""

CONTROL_RATE_HZ = 20.0
"""Rate of the control loop (Hz); one tick every 50 ms."""

POSITION_HYSTERESIS = 0.5
"""Phase 2 falls back to phase 1 once ``rho`` exceeds ``goal_tolerance * (1 + this)``."""


class Phase(Enum):
    """The two phases of the controller."""

    POSITION = 1
    ORIENTATION = 2


@dataclass(frozen=True)
class Gains:
    """Gains and tolerances of the two-phase controller.

    Attributes:
        k_rho: Proportional gain on the distance to the goal (phase 1, linear velocity).
        k_alpha: Proportional gain on the heading error towards the goal (phase 1).
        k_yaw: Proportional gain on the final yaw error (phase 2).
        goal_tolerance: Distance (m) at which the position is reached.
        yaw_tolerance: Yaw error (rad) below which the orientation is reached.
    """

    k_rho: float = 0.4
    k_alpha: float = 0.8
    k_yaw: float = 0.8
    goal_tolerance: float = 0.10
    yaw_tolerance: float = 0.05

    def __post_init__(self) -> None:
        """Reject gains and tolerances that are not finite and strictly positive.

        Raises:
            ValueError: Naming every offending field and its value.
        """
        bad = [
            f"{name}={value!r}"
            for name, value in self.as_dict().items()
            if not is_positive_finite(value)
        ]
        if bad:
            raise ValueError(
                "controller gains and tolerances must be finite and > 0; invalid: " + ", ".join(bad)
            )

    def as_dict(self) -> dict[str, float]:
        """Return the gains as a name -> value mapping (the ROS parameter names).

        Returns:
            The five values keyed by their parameter names.
        """
        return {
            "k_rho": self.k_rho,
            "k_alpha": self.k_alpha,
            "k_yaw": self.k_yaw,
            "goal_tolerance": self.goal_tolerance,
            "yaw_tolerance": self.yaw_tolerance,
        }


@dataclass(frozen=True)
class Command:
    """One tick's decision of the controller.

    Attributes:
        phase: The phase the command belongs to.
        v: Linear velocity command (m/s).
        w: Angular velocity command (rad/s).
        rho: Distance to the goal position (m).
        heading_error: ``alpha`` in phase 1, ``yaw_error`` in phase 2 (rad).
        yaw_error: Final yaw error ``wrap(goal_yaw - yaw)`` (rad), in either phase.
        reached: True when both tolerances hold on this sample; ``v`` and ``w`` are then zero.
    """

    phase: Phase
    v: float
    w: float
    rho: float
    heading_error: float
    yaw_error: float
    reached: bool


def is_positive_finite(value: object) -> bool:
    """Tell whether ``value`` is a real number that is finite and strictly positive.

    Args:
        value: Anything.

    Returns:
        True for an int or float (not bool) that is finite and > 0.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return math.isfinite(value) and value > 0.0


def clip(value: float, limit: float) -> float:
    """Saturate ``value`` to ``[-limit, limit]`` exactly like the reference.

    Args:
        value: The unsaturated command.
        limit: The (positive) magnitude limit.

    Returns:
        ``max(-limit, min(limit, value))``.
    """
    return max(-limit, min(limit, value))


def wrap_angle(angle: float) -> float:
    """Wrap an angle to ``[-pi, pi]`` the way the reference does, via ``atan2(sin, cos)``.

    Args:
        angle: Any angle (rad).

    Returns:
        The equivalent angle in ``[-pi, pi]``.
    """
    return math.atan2(math.sin(angle), math.cos(angle))


def normalize_heading(heading: float) -> float:
    """Reduce a finite heading to ``[-pi, pi]`` exactly, once, when a goal is accepted.

    ``math.remainder`` is exact for every finite double, whereas the per-tick
    ``atan2(sin, cos)`` wrap loses the angle completely for huge values (``sin(1e300)`` is not
    the sine of any meaningful heading, and the error then never falls below the tolerance).

    Args:
        heading: A finite angle (rad).

    Returns:
        The equivalent angle in ``[-pi, pi]``.
    """
    return math.remainder(heading, 2.0 * math.pi)


def goal_problem(x: float, y: float, heading: float, max_coordinate: float) -> str | None:
    """Tell what is wrong with a goal, if anything.

    Args:
        x: Goal x (m, odom frame).
        y: Goal y (m, odom frame).
        heading: Final heading (rad).
        max_coordinate: Largest accepted ``|x|`` and ``|y|`` (m).

    Returns:
        None for a valid goal, otherwise the reason it must be rejected.
    """
    if not all(math.isfinite(v) for v in (x, y, heading)):
        return "goal_position.x/y and final_heading must be finite"
    far = [
        f"{name}={value:g}" for name, value in (("x", x), ("y", y)) if abs(value) > max_coordinate
    ]
    if far:
        return (
            f"goal_position {', '.join(far)} m is beyond max_goal_coordinate="
            f"{max_coordinate:g} m (|x| and |y| must not exceed it)"
        )
    return None


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Extract the yaw of an orientation quaternion with scipy.

    scipy orders quaternions scalar-last ``[x, y, z, w]``, the same order as
    ``geometry_msgs/Quaternion``; the extrinsic ``"xyz"`` Euler sequence returns (roll, pitch, yaw),
    so element 2 is the rotation about the world z axis, i.e. the heading in the odom plane.

    Args:
        x: Quaternion x component.
        y: Quaternion y component.
        z: Quaternion z component.
        w: Quaternion scalar component.

    Returns:
        Yaw in ``[-pi, pi]`` (rad).
    """
    return float(Rotation.from_quat([x, y, z, w]).as_euler("xyz")[2])


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Build the planar orientation quaternion ``(x, y, z, w)`` for a yaw.

    Args:
        yaw: Heading (rad).

    Returns:
        The quaternion in scipy / ROS order ``(x, y, z, w)``.
    """
    x, y, z, w = Rotation.from_euler("z", yaw).as_quat()
    return float(x), float(y), float(z), float(w)


def position_command(dx: float, dy: float, yaw: float, gains: Gains) -> tuple[float, float, float]:
    """Phase 1 of the reference: drive towards the goal position.

    Args:
        dx: Goal x minus robot x (m).
        dy: Goal y minus robot y (m).
        yaw: Robot heading (rad).
        gains: Controller gains.

    Returns:
        ``(v, w, alpha)``: linear and angular commands and the heading error towards the goal.
    """
    rho = math.hypot(dx, dy)
    angle_to_goal = math.atan2(dy, dx)
    alpha = wrap_angle(angle_to_goal - yaw)
    v = clip(gains.k_rho * rho, MAX_LINEAR)
    w = clip(gains.k_alpha * alpha, MAX_ANGULAR)
    return v, w, alpha


def orientation_command(yaw: float, goal_yaw: float, gains: Gains) -> tuple[float, float]:
    """Phase 2 of the reference: turn in place to the final heading.

    Args:
        yaw: Robot heading (rad).
        goal_yaw: Desired final heading (rad).
        gains: Controller gains.

    Returns:
        ``(w, yaw_error)``: angular command and the wrapped yaw error (``v`` is zero).
    """
    yaw_error = wrap_angle(goal_yaw - yaw)
    return clip(gains.k_yaw * yaw_error, MAX_ANGULAR), yaw_error


def next_phase(previous: Phase, rho: float, yaw_error: float, gains: Gains) -> Phase:
    """Decide this tick's phase, with hysteresis at the position tolerance.

    * From phase 1 the controller enters phase 2 exactly where the reference does,
      ``rho <= goal_tolerance``.
    * Phase 2 is kept while ``rho`` stays within ``goal_tolerance * (1 + POSITION_HYSTERESIS)``:
      noise or a little slip while turning in place must not flip the phase on every tick.
    * Phase 2 falls back to phase 1 when the robot has drifted beyond that band, or when the yaw
      is already within tolerance but the position is not (turning more cannot fix the position,
      so the robot re-approaches instead of waiting forever).

    Args:
        previous: The phase of the previous tick (``Phase.POSITION`` at the start of a goal).
        rho: Distance to the goal position (m).
        yaw_error: Final yaw error (rad).
        gains: Controller gains and tolerances.

    Returns:
        The phase for this tick.
    """
    if rho <= gains.goal_tolerance:
        return Phase.ORIENTATION
    if previous is Phase.ORIENTATION:
        drifted = rho > gains.goal_tolerance * (1.0 + POSITION_HYSTERESIS)
        aligned_but_off = abs(yaw_error) < gains.yaw_tolerance
        return Phase.POSITION if drifted or aligned_but_off else Phase.ORIENTATION
    return Phase.POSITION


def compute_command(
    x: float,
    y: float,
    yaw: float,
    goal_x: float,
    goal_y: float,
    goal_yaw: float,
    gains: Gains,
    previous_phase: Phase = Phase.POSITION,
) -> Command:
    """Compute one control tick of the two-phase controller.

    Args:
        x: Robot x in the odom frame (m).
        y: Robot y in the odom frame (m).
        yaw: Robot heading (rad).
        goal_x: Goal x in the odom frame (m).
        goal_y: Goal y in the odom frame (m).
        goal_yaw: Desired final heading (rad).
        gains: Controller gains and tolerances.
        previous_phase: The phase of the previous tick.

    Returns:
        The command; ``reached`` is True (with a zero command) once both tolerances hold.
    """
    dx = goal_x - x
    dy = goal_y - y
    rho = math.hypot(dx, dy)
    yaw_error = wrap_angle(goal_yaw - yaw)
    # Success needs both tolerances on the same sample, whatever phase the robot is in.
    if rho <= gains.goal_tolerance and abs(yaw_error) < gains.yaw_tolerance:
        return Command(Phase.ORIENTATION, 0.0, 0.0, rho, yaw_error, yaw_error, True)
    phase = next_phase(previous_phase, rho, yaw_error, gains)
    if phase is Phase.POSITION:
        v, w, alpha = position_command(dx, dy, yaw, gains)
        return Command(phase, v, w, rho, alpha, yaw_error, False)
    w, _ = orientation_command(yaw, goal_yaw, gains)
    return Command(phase, 0.0, w, rho, yaw_error, yaw_error, False)
