"""fleet.core.eta: the controller rollout against closed forms, its bounds, and the Drake sim.

The closed forms follow from the control law sampled at ``CONTROL_RATE_HZ``: a saturated command
gives a ramp at the acceleration limit and a cruise at the velocity limit; below saturation the
proportional law shrinks the error by ``1 - k * T`` per tick of ``T`` seconds. The sim tests close
the loop on the in-process Drake diagram (``devkit.drake_gp2``), on simulation time only.
"""

from __future__ import annotations

import math

import pytest

from devkit.drake_gp2 import gp2_goals, random_goals, simulate_goals
from fleet.core.eta import (
    Prediction,
    RobotModel,
    default_time_limit,
    finish_times,
    predict,
    queue_eta,
)
from group_gp2.controller import CONTROL_RATE_HZ, MAX_ANGULAR, MAX_LINEAR, Gains, Phase
from sim_drake.diagram import SimConfig
from sim_drake.rosbot import SERVO_TIME_CONSTANT, DiffDriveParams, ImuParams

TICK = 1.0 / CONTROL_RATE_HZ
ORBITING = Gains(k_rho=1.0, k_alpha=0.02)
"""Gains under which the robot circles away from a goal behind it and never converges."""
MAX_RELATIVE_ERROR = 0.03
"""The issue's goal: predicted duration within 3 % of the simulated one, per goal."""


def _ramp_cruise_time(distance: float, v_max: float, accel: float) -> float:
    """Time to cover ``distance`` from rest: ramp at ``accel`` to ``v_max``, then cruise."""
    ramp = v_max**2 / (2.0 * accel)
    if distance <= ramp:
        return math.sqrt(2.0 * distance / accel)
    return v_max / accel + (distance - ramp) / v_max


def _decay_ticks(start: float, stop: float, gain: float) -> int:
    """Ticks for an error shrinking by ``1 - gain * TICK`` per tick to fall below ``stop``."""
    return math.ceil(math.log(stop / start) / math.log(1.0 - gain * TICK))


# ---------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize(
    "limits",
    [
        DiffDriveParams(),
        DiffDriveParams(max_linear_velocity=0.3),
        DiffDriveParams(max_linear_acceleration=0.25),
    ],
    ids=["defaults", "slower_robot", "weaker_acceleration"],
)
def test_saturated_straight_line_is_a_ramp_and_a_cruise(limits: DiffDriveParams) -> None:
    """A gain that saturates the command: trapezoid time to the tolerance, within a tick."""
    gains = Gains(k_rho=100.0)
    distance = 3.0
    p = predict((0.0, 0.0, 0.0), (distance, 0.0, 0.0), gains, limits)
    v_max = min(MAX_LINEAR, limits.max_linear_velocity)
    # The wheels' first-order servo follows the ramp SERVO_TIME_CONSTANT late.
    expected = SERVO_TIME_CONSTANT + _ramp_cruise_time(
        distance - gains.goal_tolerance, v_max, limits.max_linear_acceleration
    )
    assert p.reached
    # Success is sampled on the tick grid; the 100 Hz limiter's ramp differs by < one update.
    assert expected - limits.update_period <= p.duration_s <= expected + TICK
    assert p.duration_s == pytest.approx(round(p.duration_s / TICK) * TICK)
    assert p.end_pose[1] == 0.0 and p.end_pose[2] == 0.0  # never turned
    # It brakes from cruise after success: the rest pose lies v^2 / 2a beyond the success sample,
    # plus the v * SERVO_TIME_CONSTANT the lagging wheels cover.
    brake = v_max**2 / (2 * limits.max_linear_acceleration) + v_max * SERVO_TIME_CONSTANT
    assert p.end_pose[0] == pytest.approx(p.samples[-1].x + brake, abs=0.01)


def test_default_gains_straight_line_is_ramp_cruise_then_geometric_decay() -> None:
    """Defaults: cruise at MAX_LINEAR while k_rho * rho saturates, then rho shrinks 2 % a tick."""
    gains, limits, distance = Gains(), DiffDriveParams(), 4.0
    knee = MAX_LINEAR / gains.k_rho  # 1.25 m: where the command stops saturating
    expected = _ramp_cruise_time(distance - knee, MAX_LINEAR, limits.max_linear_acceleration)
    expected += _decay_ticks(knee, gains.goal_tolerance, gains.k_rho) * TICK
    p = predict((0.0, 0.0, 0.0), (distance, 0.0, 0.0), gains, limits)
    assert p.reached
    assert p.duration_s == pytest.approx(expected, abs=2 * TICK)
    assert p.path_length_m == pytest.approx(p.end_pose[0])
    assert all(s.phase is Phase.POSITION for s in p.samples[:-1])


@pytest.mark.parametrize("heading", [3.0, -3.0, 3.0 + 2 * math.pi, -1e3 * math.pi + 3.0])
def test_pure_rotation_is_ramp_cruise_then_geometric_decay(heading: float) -> None:
    """In place: phase 2 from the first tick; headings are normalised as the server does."""
    gains, limits = Gains(), DiffDriveParams()
    error = abs(math.remainder(heading, math.tau))
    knee = MAX_ANGULAR / gains.k_yaw
    expected = _ramp_cruise_time(error - knee, MAX_ANGULAR, limits.max_angular_acceleration)
    expected += _decay_ticks(knee, gains.yaw_tolerance, gains.k_yaw) * TICK
    p = predict((1.0, 2.0, 0.0), (1.0, 2.0, heading), gains, limits)
    assert p.reached
    assert p.duration_s == pytest.approx(expected, abs=2 * TICK)
    assert p.path_length_m == 0.0
    assert p.end_pose[:2] == (1.0, 2.0)
    assert abs(math.remainder(p.end_pose[2] - heading, math.tau)) < gains.yaw_tolerance
    assert {s.phase for s in p.samples} == {Phase.ORIENTATION}


def test_the_wheel_servo_lag_carries_the_robot_v_tau_further_after_success() -> None:
    """Without the servo (time constant 0) the robot stops v * tau sooner after the success tick."""
    gains, goal = Gains(k_rho=100.0), (3.0, 0.0, 0.0)
    lagging = predict((0.0, 0.0, 0.0), goal, gains)
    bare = predict((0.0, 0.0, 0.0), goal, gains, model=RobotModel(servo_time_constant=0.0))
    assert bare.reached and lagging.reached
    brake, bare_brake = (p.end_pose[0] - p.samples[-1].x for p in (lagging, bare))
    assert brake - bare_brake == pytest.approx(MAX_LINEAR * SERVO_TIME_CONSTANT, abs=0.002)
    assert 0.0 <= lagging.duration_s - bare.duration_s <= TICK


def test_the_robot_model_defaults_are_the_sims_defaults() -> None:
    """One source: the rollout's servo, physics step and yaw correction are SimConfig's."""
    config = SimConfig()
    assert RobotModel() == RobotModel(
        servo_time_constant=config.servo_time_constant,
        physics_time_step=config.time_step,
        imu_yaw_time_constant=config.imu.yaw_time_constant,
    )


def test_goal_at_the_start_pose_is_reached_on_the_first_tick() -> None:
    """Zero distance and zero yaw error: success at t = 0, nothing moves."""
    p = predict((0.5, -0.5, 1.0), (0.5, -0.5, 1.0))
    assert (p.reached, p.duration_s, p.path_length_m, p.ticks) == (True, 0.0, 0.0, 1)
    assert p.end_pose == pytest.approx((0.5, -0.5, 1.0))


def test_within_tolerance_counts_as_reached_but_the_tolerance_is_strict() -> None:
    """Inside both tolerances: no motion; a yaw error of exactly yaw_tolerance still turns."""
    gains = Gains()
    assert predict((0.0, 0.0, 0.0), (0.09, 0.0, 0.04), gains).duration_s == 0.0
    turn = predict((0.0, 0.0, 0.0), (0.0, 0.0, gains.yaw_tolerance), gains)
    assert turn.reached and turn.duration_s > 0.0


def test_a_moving_start_arrives_sooner_than_a_start_at_rest() -> None:
    """``start_velocity`` is the robot's state: already cruising saves the ramp."""
    at_rest = predict((0.0, 0.0, 0.0), (3.0, 0.0, 0.0))
    moving = predict((0.0, 0.0, 0.0), (3.0, 0.0, 0.0), start_velocity=(MAX_LINEAR, 0.0))
    # The ramp to MAX_LINEAR costs half of v / a against a cruise from the start.
    saved = 0.5 * MAX_LINEAR / DiffDriveParams().max_linear_acceleration
    # Within a tick (success is sampled) plus the 100 Hz ramp's difference from the continuous one.
    tolerance = TICK + DiffDriveParams().update_period
    assert at_rest.duration_s - moving.duration_s == pytest.approx(saved, abs=tolerance)


def test_every_prediction_ends_on_a_sample_within_both_tolerances() -> None:
    """Seeded random goals: the success sample meets the server's success rule."""
    gains = Gains()
    start = (0.0, 0.0, 0.0)
    for goal in random_goals(seed=3, count=20):
        p = predict(start, goal, gains)
        last = p.samples[-1]
        assert p.reached and last.t == p.duration_s and len(p.samples) == p.ticks
        assert math.hypot(goal[0] - last.x, goal[1] - last.y) <= gains.goal_tolerance
        assert abs(math.remainder(goal[2] - last.yaw, math.tau)) < gains.yaw_tolerance
        straight = math.hypot(goal[0] - start[0], goal[1] - start[1]) - gains.goal_tolerance
        assert p.duration_s >= straight / MAX_LINEAR
        assert p.path_length_m >= straight


def test_samples_can_be_left_out_without_changing_the_prediction() -> None:
    """``keep_samples=False`` gives the same numbers with no samples."""
    goal = (2.0, -1.0, 2.0)
    full, bare = predict((0.0, 0.0, 0.0), goal), predict((0.0, 0.0, 0.0), goal, keep_samples=False)
    assert bare.samples == () and len(full.samples) == full.ticks
    assert (bare.duration_s, bare.path_length_m, bare.end_pose) == (
        full.duration_s,
        full.path_length_m,
        full.end_pose,
    )


# ---------------------------------------------------------------------------- chaining


def test_queue_eta_chains_each_goal_from_the_state_the_previous_one_left() -> None:
    """The first goal is a single prediction; each later one starts where the robot brakes to."""
    goals = gp2_goals()
    queue = queue_eta((0.0, 0.0, 0.0), goals)
    assert queue[0] == predict((0.0, 0.0, 0.0), goals[0], keep_samples=False)
    pose = (0.0, 0.0, 0.0)
    for goal, p in zip(goals, queue, strict=True):
        # One control period after success the robot is still braking, a little short of the
        # rest pose: a single prediction from that rest pose is the same within a tick.
        alone = predict(pose, goal, keep_samples=False)
        assert p.duration_s == pytest.approx(alone.duration_s, abs=TICK)
        assert p.end_pose == pytest.approx(alone.end_pose, abs=0.01)
        assert math.hypot(goal[0] - p.end_pose[0], goal[1] - p.end_pose[1]) <= 0.1
        pose = p.end_pose
    finish = finish_times(queue)
    assert finish == pytest.approx([sum(q.duration_s for q in queue[: i + 1]) for i in range(3)])
    with_gap = finish_times(queue, gap_s=0.5)
    assert with_gap == pytest.approx([finish[0], finish[1] + 0.5, finish[2] + 1.0])


def test_a_goal_that_is_never_reached_makes_the_rest_of_the_queue_infinite() -> None:
    """Finish times stay finite before the failing goal and are infinite from it on."""
    goals = [(1.0, 0.0, 0.0), (-2.0, 0.0, 0.0), (0.0, 0.0, 0.0)]
    queue = queue_eta((0.0, 0.0, 0.0), goals, ORBITING, time_limit_s=60.0)
    assert [p.reached for p in queue][:2] == [True, False]
    finish = finish_times(queue)
    assert math.isfinite(finish[0]) and math.isinf(finish[1]) and math.isinf(finish[2])


# ---------------------------------------------------------------------------- bounds


def test_a_controller_that_never_converges_stops_at_the_time_limit() -> None:
    """Orbiting gains: a bounded rollout with a clear result instead of a hang."""
    p = predict((0.0, 0.0, 0.0), (-2.0, 0.0, 0.0), ORBITING, time_limit_s=100.0)
    assert not p.reached and math.isinf(p.duration_s)
    assert p.simulated_s == pytest.approx(100.0) and p.ticks == 2001 == len(p.samples)
    assert "did not reach goal (-2, 0, 0)" in p.reason and "time_limit_s=100 s" in p.reason
    # It really diverges: far from the goal at the end, not merely slow.
    assert math.hypot(p.end_pose[0] + 2.0, p.end_pose[1]) > 5.0


def test_the_default_time_limit_bounds_a_diverging_rollout_and_admits_a_long_goal() -> None:
    """Default cap: a margin over the travel and turning time at the controller's limits."""
    limits = DiffDriveParams()
    start, behind = (0.0, 0.0, 0.0), (-2.0, 0.0, 0.0)
    cap = default_time_limit(start, behind, limits)
    assert cap == pytest.approx(60.0 + 4.0 * (2.0 / MAX_LINEAR + 2 * math.pi / MAX_ANGULAR))
    p = predict(start, behind, ORBITING, limits)
    assert not p.reached and p.simulated_s == pytest.approx(math.ceil(cap / TICK) * TICK)
    far = predict(start, (100.0, 0.0, 0.0), keep_samples=False)
    assert far.reached and far.duration_s == pytest.approx(
        _ramp_cruise_time(100.0 - 1.25, MAX_LINEAR, limits.max_linear_acceleration)
        + _decay_ticks(1.25, 0.1, 0.4) * TICK,
        abs=2 * TICK,
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"start_pose": (0.0, math.nan, 0.0)}, r"start_pose must be finite; invalid: \[1\]=nan"),
        ({"goal": (1.0, 2.0)}, "goal must be 3 numbers, got 2"),
        ({"goal": (1.0, "x", 0.0)}, "goal must be 3 numbers"),
        ({"goal": (1.0, 0.0, math.inf)}, r"goal must be finite; invalid: \[2\]=inf"),
        ({"start_velocity": (0.0,)}, "start_velocity must be 2 numbers"),
        ({"time_limit_s": 0.0}, "time_limit_s must be finite and > 0, got 0.0"),
        ({"time_limit_s": math.inf}, "time_limit_s must be finite and > 0, got inf"),
        (
            {"limits": DiffDriveParams(max_linear_acceleration=-1.0, update_period=0.0)},
            "invalid: max_linear_acceleration=-1.0, update_period=0.0",
        ),
        (
            {"model": RobotModel(physics_time_step=0.0, servo_time_constant=-1.0)},
            r"model must be finite \(time step > 0, time constants >= 0\); invalid: "
            r"physics_time_step=0.0, servo_time_constant=-1.0",
        ),
    ],
)
def test_bad_input_is_refused_with_the_offending_value(kwargs: dict, message: str) -> None:
    """Every invalid argument raises ValueError naming it."""
    args = {"start_pose": (0.0, 0.0, 0.0), "goal": (1.0, 0.0, 0.0), **kwargs}
    with pytest.raises(ValueError, match=message):
        predict(**args)


def test_a_bad_goal_in_a_queue_is_named_by_its_index() -> None:
    """queue_eta prefixes the goal's index."""
    with pytest.raises(ValueError, match=r"goals\[1\]: goal must be finite"):
        queue_eta((0.0, 0.0, 0.0), [(1.0, 0.0, 0.0), (math.nan, 0.0, 0.0)])


# ---------------------------------------------------------------------------- the Drake sim


def _relative_errors(
    goals: list[tuple[float, ...]], start: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> list[tuple[Prediction, float, float]]:
    """Predict the queue from ``start`` and simulate it: (prediction, simulated s, error)."""
    predicted = queue_eta(start, goals)
    simulated = simulate_goals(start, goals)
    out = []
    for p, s in zip(predicted, simulated, strict=True):
        assert s.reached, f"the sim did not reach {s.goal}"
        out.append((p, s.duration_s, (p.duration_s - s.duration_s) / s.duration_s))
    return out


def test_without_gyro_noise_the_prediction_is_the_drake_sim_tick_for_tick() -> None:
    """The rollout replays the noise-free diagram: same success ticks, same odometry poses."""
    goals = gp2_goals()[:2] + random_goals(13, count=6, hop=0.5)
    quiet = SimConfig(imu=ImuParams(enabled_noise=False))
    predicted = queue_eta((0.0, 0.0, 0.0), goals, keep_samples=True)
    simulated = simulate_goals((0.0, 0.0, 0.0), goals, config=quiet)
    for p, s in zip(predicted, simulated, strict=True):
        assert p.reached and s.reached
        assert p.ticks - 1 == round(s.duration_s * CONTROL_RATE_HZ), s.goal
        last = p.samples[-1]
        assert (last.x, last.y, last.yaw) == pytest.approx(s.end_odometry, abs=1e-9), s.goal
        assert (p.samples[0].x, p.samples[0].y) == pytest.approx(s.start_odometry[:2], abs=1e-9)


def test_prediction_matches_the_drake_sim_on_the_gp2gp2_goals() -> None:
    """The GP2 triangle from the origin, chained: every goal within 3 % of the sim."""
    goals = gp2_goals()
    assert len(goals) == 3 and goals[0] == (5.0, 0.0, 0.0)
    results = _relative_errors(goals)
    errors = [f"{e:+.2%}" for _, _, e in results]
    assert all(abs(e) <= MAX_RELATIVE_ERROR for _, _, e in results), errors


@pytest.mark.parametrize("seed", [11, 12])
def test_prediction_matches_the_drake_sim_onrandom_goals(seed: int) -> None:
    """Seeded chained goals anywhere in 10 m x 10 m: every goal within 3 % of the sim."""
    results = _relative_errors(random_goals(seed, count=6))
    errors = [f"{sim:.2f} s {e:+.2%}" for _, sim, e in results]
    assert all(abs(e) <= MAX_RELATIVE_ERROR for _, _, e in results), errors


def test_prediction_matches_the_drake_sim_on_short_hops_and_turns_in_place() -> None:
    """Hops of 0 to 0.5 m with turns, each predicted from the pose the sim started it at."""
    goals = random_goals(13, count=6, hop=0.5)
    simulated = simulate_goals((0.0, 0.0, 0.0), goals)
    errors = []
    for s in simulated:
        p = predict(s.start_odometry, s.goal)
        assert s.reached and p.reached
        errors.append((p.duration_s - s.duration_s) / s.duration_s)
    # Turns in place included: goals at the previous goal's position.
    assert sum(g[:2] == prev[:2] for g, prev in zip(goals[1:], goals, strict=False)) >= 2
    assert all(abs(e) <= MAX_RELATIVE_ERROR for e in errors), [f"{e:+.2%}" for e in errors]


def test_chained_hops_with_gyro_noise_are_off_by_at_most_one_tick() -> None:
    """Short hops chained from the origin (the queue-ETA use): each within one control tick.

    3 % of a goal under 1 / (0.03 * 20 Hz) = 1.67 s is less than one 50 ms tick, the resolution of
    any goal's duration; the sim's white gyro noise can end such a goal one tick early (seed 13,
    goal 4: 1.60 s in the noisy sim, 1.65 s predicted and in the noise-free sim, +3.1 %). The
    tick-for-tick test shows the prediction itself is exact.
    """
    for p, sim, _ in _relative_errors(random_goals(13, count=6, hop=0.5)):
        assert abs(p.duration_s - sim) <= TICK + 1e-9, (p.duration_s, sim)
