"""Unit tests of the ROS-free controller (against the restated reference law) and time rules."""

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
    normalize_heading,
    orientation_command,
    position_command,
    wrap_angle,
)
from group_gp2.quaternion import quaternion_from_yaw, yaw_from_quaternion
from group_gp2.timing import Cause, Limits, TimeState, Verdict, decide
from group_gp2.validation import goal_problem

GAINS = Gains()


def reference_law(
    x: float, y: float, yaw: float, gx: float, gy: float, gyaw: float, g: Gains
) -> tuple[int, float, float]:
    """DESIGN §2's restatement of ``p_controller_demo.py``, written out independently."""

    def sat(v: float, m: float) -> float:
        """Saturate."""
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
    """Angles wrap to [-pi, pi] like atan2(sin, cos)."""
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
    """The scipy yaw extraction inverts the planar quaternion."""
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
    """Non-positive or non-finite gains raise a ValueError that names them."""
    with pytest.raises(ValueError, match=next(iter(bad))):
        Gains(**bad)


# --------------------------------------------------------------------------- goal normalisation


def test_huge_heading_is_normalised_exactly() -> None:
    """final_heading 1e300 is reduced once to [-pi, pi]; the per-tick wrap alone never converges.

    At that magnitude ``goal_yaw - yaw`` rounds to ``goal_yaw``: the wrapped error does not
    depend on the robot's yaw, so turning can never reduce it (the robot spins forever).
    """
    raw = 1.0e300
    stuck = {round(compute_command(0, 0, yaw, 0, 0, raw, GAINS).yaw_error, 12) for yaw in (0, 1, 2)}
    assert len(stuck) == 1, "the raw heading's error ignores the robot's yaw"
    goal_yaw = normalize_heading(raw)
    assert -math.pi <= goal_yaw <= math.pi and goal_yaw == math.remainder(raw, 2 * math.pi)
    # Turn in place on the normalised heading (kinematic integration at 20 Hz): it converges.
    yaw = 0.0
    for _ in range(200):
        cmd = compute_command(0.0, 0.0, yaw, 0.0, 0.0, goal_yaw, GAINS, Phase.ORIENTATION)
        if cmd.reached:
            break
        yaw += cmd.w * 0.05
    assert cmd.reached, "the normalised heading is reached within 10 s"


@pytest.mark.parametrize(
    "heading", [0.0, 0.5, -3.0, math.pi, -math.pi, 3 * math.pi / 2, -7.0, 2.0943951, 1e6]
)
def test_normalize_heading_matches_the_wrap(heading: float) -> None:
    """For ordinary headings the normalisation is the same angle as the reference's wrap."""
    normalized = normalize_heading(heading)
    assert -math.pi <= normalized <= math.pi
    assert abs(wrap_angle(normalized - heading)) < 1e-9


@pytest.mark.parametrize(
    ("goal", "expected"),
    [
        ((5.0, 0.0, 0.0), None),
        ((-2.5, 4.330127, 2.0943951), None),
        ((1.0e6, -1.0e6, 1.0e300), None),  # on the limit; any finite heading is normalised
        ((math.nan, 0.0, 0.0), "must be finite"),
        ((0.0, math.inf, 0.0), "must be finite"),
        ((0.0, 0.0, -math.inf), "must be finite"),
        ((1.0e6 + 1.0, 0.0, 0.0), "x=1e+06 m is beyond max_goal_coordinate=1e+06 m"),
        ((0.0, -1.0e12, 0.0), "y=-1e+12 m is beyond max_goal_coordinate"),
        ((2.0e6, 3.0e6, 0.0), "x=2e+06, y=3e+06 m is beyond"),
    ],
)
def test_goal_problem(goal: tuple[float, float, float], expected: str | None) -> None:
    """Goals are checked for finite fields and coordinates within max_goal_coordinate.

    ``expected`` is a part of the reason, or None for a valid goal.
    """
    problem = goal_problem(*goal, max_coordinate=1.0e6)
    if expected is None:
        assert problem is None
    else:
        assert problem is not None and expected in problem


# --------------------------------------------------------------------------- time rules

LIMITS = Limits(odom_timeout=1.0, odom_wait_timeout=10.0, clock_pause_timeout=30.0)


def _sim(**kwargs: object) -> TimeState:
    """A sim-time state with fresh odometry on a running clock, overridden by ``kwargs``."""
    base: dict[str, object] = {
        "sim_time": True,
        "odom_node_age": 0.05,
        "odom_wall_age": 0.05,
        "clock_stalled_for": 0.01,
        "clock_publishers": 1,
        "goal_started": True,
        "waited": 0.0,
    }
    return TimeState(**{**base, **kwargs})


def _wall(**kwargs: object) -> TimeState:
    """A wall-clock (no sim time) state with fresh odometry, overridden by ``kwargs``."""
    return _sim(**{"sim_time": False, "clock_publishers": None, **kwargs})


TIME_TABLE = [
    # (case, state, verdict, cause, part of the message)
    ("wall: fresh", _wall(), Verdict.RUN, Cause.OK, ""),
    ("wall: at the limit", _wall(odom_node_age=1.0, odom_wall_age=1.0), Verdict.RUN, Cause.OK, ""),
    (
        "wall: stale",
        _wall(odom_node_age=1.2, odom_wall_age=1.2),
        Verdict.ABORT,
        Cause.ODOMETRY_STALE,
        "is stale (1.20 s old on the node clock, 1.20 s of wall time > odom_timeout=1 s)",
    ),
    (
        "wall: the wall clock never pauses",
        _wall(clock_stalled_for=100.0, clock_publishers=0),
        Verdict.RUN,
        Cause.OK,
        "",
    ),
    (
        "no odometry yet",
        _sim(odom_node_age=None, odom_wall_age=None, waited=5.0),
        Verdict.WAIT,
        Cause.NO_ODOMETRY,
        "Waiting for odometry on 'odometry/filtered'",
    ),
    (
        "no odometry within odom_wait_timeout",
        _sim(odom_node_age=None, odom_wall_age=None, waited=10.5, goal_started=False),
        Verdict.ABORT,
        Cause.NO_ODOMETRY,
        "no odometry on 'odometry/filtered' within odom_wait_timeout=10 s",
    ),
    (
        "stale before the goal started: bounded wait",
        _wall(odom_node_age=5.0, odom_wall_age=5.0, goal_started=False, waited=2.0),
        Verdict.WAIT,
        Cause.NO_ODOMETRY,
        "Waiting",
    ),
    (
        "slow sim (0.1x): odometry 3 s old on the wall clock is fresh in sim time",
        _sim(odom_node_age=0.3, odom_wall_age=3.0, clock_stalled_for=0.1),
        Verdict.RUN,
        Cause.OK,
        "",
    ),
    (
        "fast sim, starved process: old on the node clock only",
        _sim(odom_node_age=2.0, odom_wall_age=0.2),
        Verdict.HOLD,
        Cause.ODOMETRY_LAG,
        "holding still until it catches up",
    ),
    (
        "stale while /clock runs: the real fault",
        _sim(odom_node_age=1.5, odom_wall_age=1.5),
        Verdict.ABORT,
        Cause.ODOMETRY_STALE,
        "odometry on 'odometry/filtered' is stale",
    ),
    (
        "clock stopped for less than odom_timeout: a hiccup",
        _sim(odom_wall_age=0.9, clock_stalled_for=0.9),
        Verdict.RUN,
        Cause.OK,
        "",
    ),
    (
        "clock paused 4 s (SIGSTOP of the sim)",
        _sim(odom_wall_age=4.0, clock_stalled_for=4.0),
        Verdict.HOLD,
        Cause.CLOCK_PAUSED,
        "/clock has not advanced for 4.0 s of wall time (simulator paused, or starved of CPU)",
    ),
    (
        "clock paused, publishers not counted: still a pause",
        _sim(odom_wall_age=4.0, clock_stalled_for=4.0, clock_publishers=None),
        Verdict.HOLD,
        Cause.CLOCK_PAUSED,
        "holding still",
    ),
    (
        "clock paused longer than clock_pause_timeout",
        _sim(odom_wall_age=31.0, clock_stalled_for=30.5),
        Verdict.ABORT,
        Cause.CLOCK_PAUSED,
        "(> clock_pause_timeout=30 s) although it still has a publisher: the simulator is "
        "paused or starved",
    ),
    (
        "clock paused before the goal started: hold, not the odometry wait",
        _sim(odom_wall_age=8.0, clock_stalled_for=8.0, goal_started=False, waited=5.0),
        Verdict.HOLD,
        Cause.CLOCK_PAUSED,
        "paused",
    ),
    (
        "clock gone (no publisher)",
        _sim(odom_wall_age=1.5, clock_stalled_for=1.5, clock_publishers=0),
        Verdict.ABORT,
        Cause.CLOCK_GONE,
        "/clock stopped 1.5 s ago and has no publisher any more: the simulator is gone",
    ),
    (
        "clock gone before the goal started: wait for a restarting simulator",
        _sim(clock_stalled_for=5.0, clock_publishers=0, goal_started=False, waited=3.0),
        Verdict.WAIT,
        Cause.NO_ODOMETRY,
        "has no publisher: is the simulator running?",
    ),
    (
        "clock gone before the goal started, wait expired",
        _sim(clock_stalled_for=12.0, clock_publishers=0, goal_started=False, waited=10.5),
        Verdict.ABORT,
        Cause.NO_ODOMETRY,
        "within odom_wait_timeout=10 s (/clock stopped 12.0 s ago and has no publisher",
    ),
    (
        "just resumed after a pause: the pause's wall time is not staleness",
        _sim(odom_node_age=1.2, odom_wall_age=5.2, clock_running_for=0.3),
        Verdict.HOLD,
        Cause.ODOMETRY_LAG,
        "0.30 s of wall time with the clock running",
    ),
    (
        "resumed, then odometry stayed stale",
        _sim(odom_node_age=1.6, odom_wall_age=5.6, clock_running_for=1.6),
        Verdict.ABORT,
        Cause.ODOMETRY_STALE,
        "is stale",
    ),
]


@pytest.mark.parametrize(
    ("state", "verdict", "cause", "message"),
    [row[1:] for row in TIME_TABLE],
    ids=[row[0] for row in TIME_TABLE],
)
def test_time_rules(state: TimeState, verdict: Verdict, cause: Cause, message: str) -> None:
    """Slow, paused, gone and stale are told apart and handled as documented."""
    decision = decide(state, LIMITS)
    assert (decision.verdict, decision.cause) == (verdict, cause), decision.message
    assert message in decision.message
    if verdict is not Verdict.RUN:
        assert decision.message, "every non-run verdict explains itself"


def test_pause_is_held_until_clock_pause_timeout_then_aborted() -> None:
    """Sweeping the stall: run below odom_timeout, hold up to clock_pause_timeout, then abort."""
    verdicts = []
    for tenth in range(0, 400, 5):
        stall = tenth / 10
        verdicts.append((stall, decide(_sim(clock_stalled_for=stall), LIMITS).verdict))
    assert all(v is Verdict.RUN for s, v in verdicts if s <= 1.0)
    assert all(v is Verdict.HOLD for s, v in verdicts if 1.0 < s <= 30.0)
    assert all(v is Verdict.ABORT for s, v in verdicts if s > 30.0)
