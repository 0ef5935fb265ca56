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
from dataclasses import dataclass, field, fields
from enum import Enum
from typing import Any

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


def parameter_field(default: float, description: str) -> Any:
    """Declare a dataclass field that is also a ROS parameter of the GP2 server.

    Used for the fields of :class:`Gains` and :class:`group_gp2.timing.Limits`;
    :func:`parameter_table` reads them back for the server's ``declare_parameter`` calls.

    Args:
        default: The parameter's default value (the unit is the field's).
        description: The text ``ros2 param describe`` shows (and the launch argument's help).

    Returns:
        A ``dataclasses.field`` with that default and ``metadata={"description": ...}``.
    """
    return field(default=default, metadata={"description": description})


@dataclass(frozen=True)
class Gains:
    """Gains and tolerances of the two-phase controller: the one table of their defaults.

    The field names are the server's ROS parameter names; each field's default and its
    ``metadata["description"]`` are what the server declares (see :func:`parameter_table`) and
    what ``launch/gp2.launch.py`` offers as launch-argument defaults for the two tolerances.

    Attributes:
        k_rho: Proportional gain on the distance to the goal (phase 1, linear velocity).
        k_alpha: Proportional gain on the heading error towards the goal (phase 1).
        k_yaw: Proportional gain on the final yaw error (phase 2).
        goal_tolerance: Distance (m) at which the position is reached.
        yaw_tolerance: Yaw error (rad) below which the orientation is reached.
    """

    k_rho: float = parameter_field(
        0.4, "Proportional gain on distance (linear velocity, phase 1), 1/s."
    )
    k_alpha: float = parameter_field(
        0.8, "Proportional gain on heading error (angular velocity, phase 1), 1/s."
    )
    k_yaw: float = parameter_field(
        0.8, "Proportional gain on yaw error (angular velocity, phase 2), 1/s."
    )
    goal_tolerance: float = parameter_field(
        0.10,
        "Position tolerance (m): the robot turns to the final heading (phase 2) once it is "
        "this close to the goal position.",
    )
    yaw_tolerance: float = parameter_field(
        0.05,
        "Yaw tolerance (rad): the goal succeeds once the final heading error is below this "
        "with the position within goal_tolerance.",
    )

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
        """Return the gains keyed by their ROS parameter names, in declaration order.

        Returns:
            ``{"k_rho": ..., "k_alpha": ..., "k_yaw": ..., "goal_tolerance": ...,
            "yaw_tolerance": ...}``.
        """
        return {f.name: getattr(self, f.name) for f in fields(self)}


def parameter_table(spec: type) -> dict[str, tuple[float, str]]:
    """List the defaults and descriptions of a parameter dataclass such as :class:`Gains`.

    The server declares its ROS parameters from this table and the launch file takes its
    tolerance defaults from it, so each default is written once, in the dataclass.

    Args:
        spec: A dataclass whose fields carry a default and ``metadata["description"]``
            (:class:`Gains`, :class:`group_gp2.timing.Limits`).

    Returns:
        Parameter name -> ``(default, description)``, in field order.
    """
    return {f.name: (f.default, f.metadata["description"]) for f in fields(spec)}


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
        value: A value as a caller or rclpy hands it over (a bool, str or None is possible).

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
        angle: An angle (rad) of moderate size; a huge one (``1e300``) needs
            :func:`normalize_heading` first.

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
        heading: A finite angle (rad), e.g. a goal's ``final_heading`` as requested.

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


def format_goal(x: float, y: float, final_heading: float, *, named: bool = True) -> str:
    """Format a goal the way the course's log shows it (two decimals).

    The one goal formatter of the GP2 logs: the server's accept / reject / reached / aborted
    lines and the client's "Sending goal" and summary lines use it, as do other tools that print
    GP2 goals.

    Args:
        x: Goal x (m, odom frame).
        y: Goal y (m, odom frame).
        final_heading: Final heading (rad).
        named: Label the heading (``final_heading=h``); False gives the bare triple the client
            logs when it loads goals.yaml.

    Returns:
        ``"(5.00, 0.00, final_heading=0.00)"``, or ``"(5.00, 0.00, 0.00)"`` with ``named=False``.
    """
    heading = f"final_heading={final_heading:.2f}" if named else f"{final_heading:.2f}"
    return f"({x:.2f}, {y:.2f}, {heading})"


def format_pose(x: float, y: float, yaw: float) -> str:
    """Format a robot pose for the progress lines of the server and the client (two decimals).

    Args:
        x: Robot x (m, odom frame).
        y: Robot y (m, odom frame).
        yaw: Robot heading (rad).

    Returns:
        ``"pose=(0.50, 0.00, yaw=0.01)"``.
    """
    return f"pose=({x:.2f}, {y:.2f}, yaw={yaw:.2f})"


def format_totals(total_distance: float, elapsed_time: float) -> str:
    """Format the totals of a NavigateToGoal result the way both GP2 nodes log them.

    Args:
        total_distance: Path length travelled during the goal (m).
        elapsed_time: The goal's wall-clock duration (s).

    Returns:
        ``"total_distance=1.50, elapsed_time=0.30s"``.
    """
    return f"total_distance={total_distance:.2f}, elapsed_time={elapsed_time:.2f}s"


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Extract the yaw of an orientation quaternion with scipy: the repository's one yaw helper.

    The GP2 contract's formula (``Rotation.from_quat([x, y, z, w]).as_euler("xyz")[2]``); the
    server applies it to every odometry message and the client to feedback poses, and other
    packages import it rather than writing ``atan2`` variants of their own. scipy orders
    quaternions scalar-last ``[x, y, z, w]``, the same order as ``geometry_msgs/Quaternion``; the
    extrinsic ``"xyz"`` Euler sequence returns (roll, pitch, yaw), so element 2 is the rotation
    about the world z axis, i.e. the heading in the odom plane.

    Args:
        x: Vector part x (``geometry_msgs/Quaternion.x``).
        y: Vector part y.
        z: Vector part z (``sin(yaw / 2)`` for a planar pose).
        w: Scalar part (``cos(yaw / 2)`` for a planar pose).

    Returns:
        Yaw in ``[-pi, pi]`` (rad).

    Raises:
        ValueError: For the all-zero quaternion (no rotation at all), which scipy rejects.
    """
    return float(Rotation.from_quat([x, y, z, w]).as_euler("xyz")[2])


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Build the planar orientation quaternion ``(x, y, z, w)`` for a yaw.

    Args:
        yaw: Heading about the z axis (rad, odom frame).

    Returns:
        The unit quaternion in scipy / ROS order ``(0, 0, sin(yaw / 2), cos(yaw / 2))``.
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
