"""Unit tests of the ROS-free two-phase controller against the restated reference law."""

import math
import random

import pytest

from group_gp2.controller import (
    MAX_ANGULAR,
    MAX_LINEAR,
    POSITION_HYSTERESIS,
    Gains,
    Phase,
    clip,
    compute_command,
    next_phase,
    orientation_command,
    position_command,
    quaternion_from_yaw,
    wrap_angle,
    yaw_from_quaternion,
)

GAINS = Gains()


def reference_law(
    x: float, y: float, yaw: float, gx: float, gy: float, gyaw: float, g: Gains
) -> tuple[int, float, float]:
    """The SPEC's restatement of ``p_controller_demo.py``, written out independently.

    Args:
        x: Robot x.
        y: Robot y.
        yaw: Robot yaw.
        gx: Goal x.
        gy: Goal y.
        gyaw: Goal yaw.
        g: Gains.

    Returns:
        (phase, v, w).
    """

    def sat(v: float, m: float) -> float:
        """Saturate.

        Args:
            v: Value.
            m: Limit.

        Returns:
            The clipped value.
        """
        return max(-m, min(m, v))

    dx, dy = gx - x, gy - y
    rho = math.hypot(dx, dy)
    if rho > g.goal_tolerance:
        angle_to_goal = math.atan2(dy, dx)
        alpha = math.atan2(math.sin(angle_to_goal - yaw), math.cos(angle_to_goal - yaw))
        return 1, sat(g.k_rho * rho, 0.5), sat(g.k_alpha * alpha, 1.0)
    yaw_error = math.atan2(math.sin(gyaw - yaw), math.cos(gyaw - yaw))
    return 2, 0.0, sat(g.k_yaw * yaw_error, 1.0)


def test_constants_match_the_reference() -> None:
    """The speed limits and default gains are the reference's."""
    assert (MAX_LINEAR, MAX_ANGULAR) == (0.5, 1.0)
    assert GAINS.as_dict() == {
        "k_rho": 0.4,
        "k_alpha": 0.8,
        "k_yaw": 0.8,
        "goal_tolerance": 0.10,
        "yaw_tolerance": 0.05,
    }


def test_random_states_match_the_reference_law() -> None:
    """Over many random states the command equals the restated law (fresh decision per tick)."""
    rng = random.Random(605)
    for _ in range(5000):
        x, y, gx, gy = (rng.uniform(-10, 10) for _ in range(4))
        if rng.random() < 0.3:  # many samples near the goal, both sides of the tolerance
            gx, gy = x + rng.uniform(-0.2, 0.2), y + rng.uniform(-0.2, 0.2)
        yaw, gyaw = rng.uniform(-4, 4), rng.uniform(-4, 4)
        gains = Gains(*(rng.uniform(0.1, 2.0) for _ in range(3)), 0.1, 0.05)
        phase, v, w = reference_law(x, y, yaw, gx, gy, gyaw, gains)
        cmd = compute_command(x, y, yaw, gx, gy, gyaw, gains, Phase.POSITION)
        if cmd.reached:
            assert phase == 2 and abs(wrap_angle(gyaw - yaw)) < gains.yaw_tolerance
            assert (cmd.v, cmd.w) == (0.0, 0.0)
            continue
        assert cmd.phase.value == phase
        assert cmd.v == pytest.approx(v, abs=1e-12)
        assert cmd.w == pytest.approx(w, abs=1e-12)
        assert cmd.v >= 0.0, "the reference never reverses"
        assert abs(cmd.v) <= MAX_LINEAR and abs(cmd.w) <= MAX_ANGULAR


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (math.pi + 0.1, -math.pi + 0.1),
        (-math.pi - 0.1, math.pi - 0.1),
        (3 * math.pi, math.pi),
        (2 * math.pi, 0.0),
        (0.25, 0.25),
    ],
)
def test_wrap_angle(angle: float, expected: float) -> None:
    """Angles wrap to [-pi, pi] like atan2(sin, cos).

    Args:
        angle: Input angle.
        expected: Wrapped value.
    """
    assert abs(wrap_angle(angle) - expected) < 1e-9 or abs(abs(expected) - math.pi) < 1e-9


def test_heading_error_takes_the_short_way_across_pi() -> None:
    """Goal yaw just across +-pi gives a small error, so the robot turns the short way."""
    w, err = orientation_command(math.pi - 0.05, -math.pi + 0.05, GAINS)
    assert err == pytest.approx(0.1)
    assert w == pytest.approx(0.08)
    w, err = orientation_command(-math.pi + 0.05, math.pi - 0.05, GAINS)
    assert err == pytest.approx(-0.1) and w == pytest.approx(-0.08)
    # Goal straight behind-left across the wrap: alpha is small positive, not ~ -2 pi.
    _, _, alpha = position_command(-1.0, 0.01, math.pi - 0.02, GAINS)
    assert 0.0 < alpha < 0.1


def test_saturation() -> None:
    """Far goals and large heading errors saturate at exactly the limits."""
    v, w, _ = position_command(100.0, 100.0, -math.pi / 2, GAINS)
    assert v == MAX_LINEAR and w == MAX_ANGULAR
    v, w, _ = position_command(100.0, -100.0, math.pi / 2, GAINS)
    assert v == MAX_LINEAR and w == -MAX_ANGULAR
    w, _ = orientation_command(0.0, 3.0, GAINS)
    assert w == MAX_ANGULAR
    assert clip(2.0, 1.0) == 1.0 and clip(-2.0, 1.0) == -1.0 and clip(0.3, 1.0) == 0.3
    # Below the limit the law is linear.
    v, w, alpha = position_command(1.0, 0.0, 0.1, GAINS)
    assert v == pytest.approx(0.4) and w == pytest.approx(-0.08) and alpha == pytest.approx(-0.1)


def test_rho_exactly_at_tolerance_is_phase_two() -> None:
    """A distance of exactly goal_tolerance is within tolerance (phase 1 needs rho > tol)."""
    gains = Gains(goal_tolerance=0.25)  # exactly representable distance
    cmd = compute_command(0.0, 0.0, 0.0, 0.25, 0.0, 1.0, gains)
    assert cmd.rho == 0.25 and cmd.phase is Phase.ORIENTATION and cmd.v == 0.0
    cmd = compute_command(0.0, 0.0, 0.0, 0.25 + 1e-9, 0.0, 1.0, gains)
    assert cmd.phase is Phase.POSITION


def test_success_needs_both_tolerances_on_one_sample() -> None:
    """Reached only when rho <= goal_tolerance and |yaw_error| < yaw_tolerance together."""
    assert compute_command(0.0, 0.0, 0.0, 0.05, 0.0, 0.04, GAINS).reached
    assert not compute_command(0.0, 0.0, 0.0, 0.05, 0.0, 0.05, GAINS).reached  # strict <
    assert not compute_command(0.0, 0.0, 0.0, 0.15, 0.0, 0.0, GAINS).reached
    far = compute_command(0.0, 0.0, 0.0, 0.15, 0.0, 0.0, GAINS)
    assert far.phase is Phase.POSITION and far.v > 0.0


def test_hysteresis_keeps_phase_two_near_the_boundary() -> None:
    """Noise just beyond the tolerance does not flip phase 2 back to phase 1."""
    tol = GAINS.goal_tolerance
    rho_just_out = tol * (1.0 + POSITION_HYSTERESIS / 2)
    assert next_phase(Phase.ORIENTATION, rho_just_out, 0.5, GAINS) is Phase.ORIENTATION
    # The reference alone would be in phase 1 there.
    assert next_phase(Phase.POSITION, rho_just_out, 0.5, GAINS) is Phase.POSITION
    # Drift beyond the band returns to phase 1.
    rho_drifted = tol * (1.0 + POSITION_HYSTERESIS) + 1e-6
    assert next_phase(Phase.ORIENTATION, rho_drifted, 0.5, GAINS) is Phase.POSITION
    # Yaw aligned but position slightly out: re-approach instead of waiting forever.
    assert next_phase(Phase.ORIENTATION, rho_just_out, 0.01, GAINS) is Phase.POSITION


def test_alternating_noise_does_not_chatter() -> None:
    """A distance alternating around the tolerance gives at most one phase change."""
    phase = Phase.POSITION
    changes = 0
    for i in range(200):
        rho_offset = 0.004 if i % 2 else -0.004
        cmd = compute_command(
            0.0, 0.0, 0.0, GAINS.goal_tolerance + rho_offset, 0.0, 1.0, GAINS, phase
        )
        changes += cmd.phase is not phase
        phase = cmd.phase
    assert changes == 1


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, math.pi - 1e-6, -math.pi + 1e-6, 2.0943951])
def test_quaternion_round_trip(yaw: float) -> None:
    """The scipy yaw extraction inverts the planar quaternion.

    Args:
        yaw: Heading to round-trip.
    """
    assert wrap_angle(yaw_from_quaternion(*quaternion_from_yaw(yaw)) - yaw) == pytest.approx(
        0.0, abs=1e-9
    )
    # (x, y, z, w) order: a pure yaw has only z and w.
    x, y, z, w = quaternion_from_yaw(yaw)
    assert x == 0.0 and y == 0.0 and z == pytest.approx(math.sin(yaw / 2))


@pytest.mark.parametrize(
    "bad",
    [{"k_rho": 0.0}, {"k_alpha": -1.0}, {"k_yaw": math.nan}, {"goal_tolerance": math.inf}],
)
def test_invalid_gains_are_rejected(bad: dict[str, float]) -> None:
    """Non-positive or non-finite gains raise a ValueError that names them.

    Args:
        bad: The offending override.
    """
    with pytest.raises(ValueError, match=next(iter(bad))):
        Gains(**bad)
