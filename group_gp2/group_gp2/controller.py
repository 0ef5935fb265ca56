"""The two-phase P-controller of the course's ``p_controller_demo.py``, ported (ROS-free).

Each 50 ms tick: phase 1 (position) drives towards the goal while ``rho > goal_tolerance``, phase 2
(orientation) turns in place to the final heading; the goal is reached when ``rho <=
goal_tolerance`` and ``|yaw_error| < yaw_tolerance`` hold on the same sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import Enum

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
    """Gains and tolerances of the controller (the server's parameters of the same names)."""

    k_rho: float = 0.4  # gain on the distance to the goal (phase 1, linear velocity)
    k_alpha: float = 0.8  # gain on the heading error towards the goal (phase 1)
    k_yaw: float = 0.8  # gain on the final yaw error (phase 2)
    goal_tolerance: float = 0.10  # distance (m) at which the position is reached
    yaw_tolerance: float = 0.05  # yaw error (rad) below which the orientation is reached

    def __post_init__(self) -> None:
        """Reject gains and tolerances that are not finite and strictly positive.

        Raises:
            ValueError: Naming every offending field and its value.
        """
        bad = [f"{k}={v!r}" for k, v in self.as_dict().items() if not (math.isfinite(v) and v > 0)]
        if bad:
            raise ValueError("gains and tolerances must be finite and > 0: " + ", ".join(bad))

    def as_dict(self) -> dict[str, float]:
        """Return the gains keyed by their parameter names.

        Returns:
            ``{"k_rho": ..., "yaw_tolerance": ...}`` in declaration order.
        """
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Command:
    """One tick's decision of the controller."""

    phase: Phase  # the phase the command belongs to
    v: float  # linear velocity command (m/s)
    w: float  # angular velocity command (rad/s)
    rho: float  # distance to the goal position (m)
    yaw_error: float  # final yaw error wrap(goal_yaw - yaw) (rad), in either phase
    reached: bool  # both tolerances hold on this sample; v and w are then zero


def clip(value: float, limit: float) -> float:
    """Saturate ``value`` to ``[-limit, limit]`` like the reference.

    Args:
        value: The unsaturated command.
        limit: The (positive) magnitude limit.

    Returns:
        ``max(-limit, min(limit, value))``.
    """
    return max(-limit, min(limit, value))


def wrap_angle(angle: float) -> float:
    """Wrap an angle of moderate size to ``[-pi, pi]`` like the reference: ``atan2(sin, cos)``.

    Args:
        angle: An angle (rad); a huge one (``1e300``) needs :func:`normalize_heading` first.

    Returns:
        The equivalent angle in ``[-pi, pi]``.
    """
    return math.atan2(math.sin(angle), math.cos(angle))


def normalize_heading(heading: float) -> float:
    """Reduce a finite heading to ``[-pi, pi]`` exactly, once per goal (``wrap_angle`` fails 1e300).

    Args:
        heading: A finite angle (rad).

    Returns:
        The equivalent angle in ``[-pi, pi]``.
    """
    return math.remainder(heading, 2.0 * math.pi)


def position_command(dx: float, dy: float, yaw: float, gains: Gains) -> tuple[float, float, float]:
    """Phase 1 of the reference: drive towards the goal position, ``alpha`` the heading error.

    Args:
        dx: Goal x minus robot x (m).
        dy: Goal y minus robot y (m).
        yaw: Robot heading (rad).
        gains: Controller gains.

    Returns:
        ``(v, w, alpha)``.
    """
    alpha = wrap_angle(math.atan2(dy, dx) - yaw)
    v = clip(gains.k_rho * math.hypot(dx, dy), MAX_LINEAR)
    return v, clip(gains.k_alpha * alpha, MAX_ANGULAR), alpha


def orientation_command(yaw: float, goal_yaw: float, gains: Gains) -> tuple[float, float]:
    """Phase 2 of the reference: turn in place to the final heading (``v`` is zero).

    Args:
        yaw: Robot heading (rad).
        goal_yaw: Desired final heading (rad).
        gains: Controller gains.

    Returns:
        ``(w, yaw_error)``.
    """
    yaw_error = wrap_angle(goal_yaw - yaw)
    return clip(gains.k_yaw * yaw_error, MAX_ANGULAR), yaw_error


def next_phase(previous: Phase, rho: float, yaw_error: float, gains: Gains) -> Phase:
    """Decide this tick's phase: phase 2 from ``rho <= goal_tolerance`` on, as in the reference.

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
        # The one change to the reference, hysteresis: phase 2 is kept while rho stays within
        # goal_tolerance * (1 + POSITION_HYSTERESIS), so noise or slip while turning in place
        # does not flip the phase every tick; beyond it, or once the yaw is within tolerance
        # but the position is not, the robot re-approaches in phase 1.
        drifted = rho > gains.goal_tolerance * (1.0 + POSITION_HYSTERESIS)
        aligned_but_off = abs(yaw_error) < gains.yaw_tolerance
        return Phase.POSITION if drifted or aligned_but_off else Phase.ORIENTATION
    return Phase.POSITION


def compute_command(
    x: float, y: float, yaw: float, goal_x: float, goal_y: float, goal_yaw: float,
    gains: Gains, previous_phase: Phase = Phase.POSITION,
) -> Command:  # fmt: skip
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
    dx, dy = goal_x - x, goal_y - y
    rho = math.hypot(dx, dy)
    yaw_error = wrap_angle(goal_yaw - yaw)
    # Success needs both tolerances on the same sample, whatever phase the robot is in.
    if rho <= gains.goal_tolerance and abs(yaw_error) < gains.yaw_tolerance:
        return Command(Phase.ORIENTATION, 0.0, 0.0, rho, yaw_error, True)
    phase = next_phase(previous_phase, rho, yaw_error, gains)
    if phase is Phase.POSITION:
        v, w, _ = position_command(dx, dy, yaw, gains)
        return Command(phase, v, w, rho, yaw_error, False)
    w, _ = orientation_command(yaw, goal_yaw, gains)
    return Command(phase, 0.0, w, rho, yaw_error, False)
