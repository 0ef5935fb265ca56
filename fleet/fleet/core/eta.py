"""Predict how long a GP2 goal takes by rolling out the server's own controller (ROS-free).

The prediction replays, tick by tick, what the GP2 server and the simulated robot do with a goal:

* every control tick (``1 / CONTROL_RATE_HZ`` s, 50 ms) the server calls
  :func:`group_gp2.controller.compute_command` on the latest pose, with the previous tick's phase;
  the goal succeeds on the first tick whose command says ``reached`` (both tolerances on the same
  sample), and the server then commands zero;
* the command is held until the next tick; the ``diff_drive_controller`` updates every
  ``update_period`` (10 ms): a command older than ``cmd_vel_timeout`` counts as zero, the change
  per update is clamped to the acceleration limits, then the value to the velocity limits
  (the order of :func:`sim_drake.controller.limit_command`);
* the wheels follow the limited ``(v, w)`` through the sim's first-order velocity servo
  (``servo_time_constant``, 20 ms), stepped exactly at the sim's physics step (4 ms); a step at the
  instant of a controller update still sees the previous limited command, as in the Drake diagram,
  and the body's yaw integrates the wheels' yaw rate by the trapezoidal rule of the plant;
* the pose the controller sees is the sim's odometry, not the body: every ``update_period`` it
  integrates the wheels' ``(v, w)`` sampled at that instant along a circular arc over the coming
  period (one update behind the body while the speed changes), then moves its yaw towards the
  body's by ``update_period / imu_yaw_time_constant`` of the difference (the IMU correction).

So the rollout is the noise-free Drake diagram (``sim_drake.diagram``, reduced model) replayed in
plain Python. All numbers come from :class:`group_gp2.controller.Gains` (gains, tolerances, the
controller's own speed limits and rate), :class:`sim_drake.rosbot.DiffDriveParams` (velocity and
acceleration limits, update period, command timeout) and :class:`RobotModel` (servo time constant,
physics step, IMU yaw time constant, whose defaults are the sim's, from :mod:`sim_drake.rosbot`);
nothing is copied here. What it leaves out: the gyro's noise and bias, the wheels' speed and
torque saturation (never reached under the controller's limits: at most about 15.5 of 24 rad/s),
and the multibody model's contact. ``benchmarks/bench_eta.py`` measures the error against the sim.

The rollout is bounded: it stops after ``time_limit_s`` of simulated time (by default a margin over
the time the distance and the turns need at the controller's speed limits), after at most
:data:`MAX_ROLLOUT_TICKS` control ticks whatever the limit, and, when the caller gives one, after
``budget_s`` of wall time; it then reports ``reached=False`` with an infinite ``duration_s``, so a
goal the controller never converges on (say, gains that make it orbit the goal), or one absurdly
far away (a goal at x = 1e7 m once held ``fleet serve`` for minutes, issue 22), cannot hang a
caller and always sorts last.

:func:`lower_bound` is what the dispatcher uses to skip rollouts: a time the rollout can never
beat (a test compares it with rollouts), computed from the distance alone.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from group_gp2.controller import (
    CONTROL_RATE_HZ,
    MAX_ANGULAR,
    MAX_LINEAR,
    Command,
    Gains,
    Phase,
    compute_command,
    normalize_heading,
)
from sim_drake.rosbot import (
    PHYSICS_TIME_STEP,
    SERVO_TIME_CONSTANT,
    DiffDriveParams,
    ImuParams,
)

Pose = tuple[float, float, float]
"""``(x, y, yaw)`` in the odom frame (m, m, rad)."""

Goal = tuple[float, float, float]
"""``(x, y, final_heading)`` in the odom frame (m, m, rad), as in a NavigateToGoal goal."""

DEFAULT_TIME_MARGIN_S = 60.0
"""Fixed part (s) of the default cap on simulated time, see :func:`default_time_limit`."""

DEFAULT_TIME_FACTOR = 4.0
"""Multiple of the minimum travel and turning time in the default cap on simulated time."""

MAX_ROLLOUT_TICKS = 200_000
"""Most control ticks of one rollout whatever its time limit (10 000 s of sim time at 20 Hz: a
straight drive across the mission files' whole coordinate range takes about 5 700 s)."""

BUDGET_CHECK_TICKS = 256
"""Ticks between two looks at the wall clock when a rollout has a wall-time budget."""

LOWER_BOUND_LAG_S = 0.2
"""Delay (s) :func:`lower_bound` allows between a position and the speed the robot has there
(the control period, the servo and the odometry together are about 0.08 s)."""

TURN_BOUND_MARGIN_M = 1.0
""":func:`lower_bound` counts the start's losses only this far (m) beyond its knee: the turn
covers at most ``MAX_LINEAR * pi / 2`` (0.79 m) on the way, so it ends before the approach does."""

ARRIVAL_DEVIATION_M = 3.0
"""Scale (rad m) of :func:`arrival_deviation`."""

SETTLE_DISTANCE_M = 2.5
"""Where :class:`LongGoals` puts a robot that drives straight at full speed (m from the goal)."""

SETTLE_HEADING_RAD = 0.05
"""Largest heading error towards the goal (rad) at which :class:`LongGoals` counts the drive as
straight; its rollout-measured cost is in ``fleet/test/test_fleet_eta_long.py``."""

APPROACH_BOUND_SLACK_S = 0.25
"""What :func:`lower_bound` takes off :class:`LongGoals`' approach: the shortcut's own error (a
few control periods, measured) and the control period by which a rollout may be earlier."""

HEAD_LOSS_S_PER_RAD = 0.45
"""What :meth:`LongGoals.lower_bound` counts per radian of the start's heading error to the
goal, beyond the straight run (measured over seeded rollouts: at least 0.51 s/rad)."""

HEAD_LOSS_MIN_S = 0.2
"""What :meth:`LongGoals.lower_bound` counts for starting from rest (measured: at least 0.28 s)."""

TURN_GRID_RAD = 0.01
"""Spacing (rad) of :class:`LongGoals`' table of final turns, interpolated linearly."""


BRAKE_TICKS_LIMIT = 2_000
"""Most control periods spent braking to rest after success (a bound; the limits need about 20)."""

REST_SPEED = 1e-6
"""Wheel speed (m/s, rad/s) below which the servo, decaying towards zero, counts as at rest."""


class Sample(NamedTuple):
    """The robot at one control tick of the rollout.

    Attributes:
        t: Time since the goal's first control tick (s).
        x: Position x (m, odom frame).
        y: Position y (m, odom frame).
        yaw: Heading (rad, wrapped to ``[-pi, pi]``).
        v: Linear velocity of the wheels (the servo's output) at this instant (m/s).
        w: Angular velocity of the wheels at this instant (rad/s).
        phase: The phase the controller decided on this tick.
    """

    t: float
    x: float
    y: float
    yaw: float
    v: float
    w: float
    phase: Phase


@dataclass(frozen=True)
class Prediction:
    """The predicted execution of one goal.

    Attributes:
        reached: True when the controller reports success within the time limit.
        duration_s: Time from the goal's first control tick to the tick that reports success, a
            multiple of the control period; ``math.inf`` when not reached.
        path_length_m: Distance the robot travels until success (or until the time limit).
        end_pose: Where the odometry comes to rest after the success tick's zero command (or the
            pose at the time limit), yaw wrapped to ``[-pi, pi]``.
        simulated_s: Time the rollout covered (the duration, or the time limit).
        ticks: Control ticks rolled out (the success tick included).
        samples: One :class:`Sample` per control tick (empty when not kept).
        reason: Empty when reached, otherwise why the prediction gave up.
    """

    reached: bool
    duration_s: float
    path_length_m: float
    end_pose: Pose
    simulated_s: float
    ticks: int
    samples: tuple[Sample, ...] = ()
    reason: str = ""


class Shortcut(NamedTuple):
    """What :class:`LongGoals` predicts for a goal: its duration and where the robot comes to rest.

    Attributes:
        duration_s: As :attr:`Prediction.duration_s`.
        end_pose: As :attr:`Prediction.end_pose`.
    """

    duration_s: float
    end_pose: Pose


def _finite(name: str, values: Sequence[float], size: int) -> tuple[float, ...]:
    """Check a pose or goal tuple: the right length and every element finite.

    Args:
        name: What the values are, for the error message.
        values: The tuple to check.
        size: Its required length.

    Returns:
        The values as floats.

    Raises:
        ValueError: Naming ``name`` and the offending element.
    """
    try:
        items = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be {size} numbers, got {values!r}") from exc
    if len(items) != size:
        raise ValueError(f"{name} must be {size} numbers, got {len(items)}: {values!r}")
    bad = [f"[{i}]={v!r}" for i, v in enumerate(items) if not math.isfinite(v)]
    if bad:
        raise ValueError(f"{name} must be finite; invalid: {', '.join(bad)}")
    return items


def default_time_limit(start_pose: Pose, goal: Goal, limits: DiffDriveParams) -> float:
    """The default cap on simulated time for one goal.

    ``DEFAULT_TIME_MARGIN_S`` plus ``DEFAULT_TIME_FACTOR`` times the time the straight-line
    distance takes at the lower of the controller's and the robot's speed limit, plus two half
    turns at the angular limit. A converging goal needs a small fraction of it.

    Args:
        start_pose: ``(x, y, yaw)`` of the robot.
        goal: ``(x, y, final_heading)``.
        limits: The robot's velocity limits.

    Returns:
        The cap in seconds.
    """
    v_max = min(MAX_LINEAR, limits.max_linear_velocity)
    w_max = min(MAX_ANGULAR, limits.max_angular_velocity)
    distance = math.hypot(goal[0] - start_pose[0], goal[1] - start_pose[1])
    return DEFAULT_TIME_MARGIN_S + DEFAULT_TIME_FACTOR * (distance / v_max + 2.0 * math.pi / w_max)


def _towards(current: float, target: float, max_step: float, limit: float) -> float:
    """One limiter update: clamp the change to ``max_step``, then the value to ``limit``.

    Args:
        current: The velocity after the previous update.
        target: The commanded velocity.
        max_step: Largest change in one update (acceleration limit times the period).
        limit: Velocity limit.

    Returns:
        The limited velocity.
    """
    step = target - current
    if step > max_step:
        step = max_step
    elif step < -max_step:
        step = -max_step
    value = current + step
    return limit if value > limit else -limit if value < -limit else value


@dataclass(frozen=True)
class RobotModel:
    """The simulated robot's dynamics beyond the ``diff_drive_controller`` limits.

    The defaults are the sim's own numbers (:mod:`sim_drake.rosbot`, which ``SimConfig`` uses as
    its defaults too), so a rollout with ``RobotModel()`` follows the Drake sim's defaults.

    Attributes:
        servo_time_constant: Time constant (s) of the wheels' first-order velocity servo; 0 makes
            the wheels follow the limited command at once (the bare unicycle).
        physics_time_step: The sim's physics step (s): the servo is stepped at this period and
            sees a new limited command from its first step after the controller update.
        imu_yaw_time_constant: Time constant (s) with which the odometry's yaw follows the IMU's
            absolute yaw (:class:`sim_drake.rosbot.ImuParams`); 0 turns the correction off.
    """

    servo_time_constant: float = SERVO_TIME_CONSTANT
    physics_time_step: float = PHYSICS_TIME_STEP
    imu_yaw_time_constant: float = ImuParams().yaw_time_constant


@dataclass
class _State:
    """Everything the rollout carries from one update to the next (one robot)."""

    x: float  # odometry pose: what the controller sees
    y: float
    yaw: float
    true_yaw: float  # the body's yaw, towards which the odometry's yaw is corrected
    cv: float  # diff_drive_controller's limited command
    cw: float
    v: float  # the wheels' (servo) body velocity, what the encoders and the gyro measure
    w: float
    step_offset_us: int  # time from the current controller update to the next physics step


class _Rates(NamedTuple):
    """The fixed numbers of one rollout, derived once from the limits and the model."""

    dt: float  # controller and odometry update period (s)
    updates: int  # controller updates per control tick
    fresh: int  # of those, how many still see the tick's command as fresh
    dv: float  # largest change of v per update
    dw: float
    v_lim: float
    w_lim: float
    update_us: int  # dt in integer microseconds (the event schedule)
    step_us: int  # physics step in integer microseconds
    alpha: float  # servo: fraction of the error removed per physics step
    half_step: float  # half the physics step (s), for the trapezoidal yaw
    yaw_gain: float  # odometry: fraction of the IMU yaw innovation applied per update


def _rates(limits: DiffDriveParams, model: RobotModel) -> _Rates:
    """Check the limits and the model and derive the rollout's fixed numbers.

    Args:
        limits: The diff_drive_controller's limits.
        model: The robot's servo, physics step and odometry.

    Returns:
        The derived numbers.

    Raises:
        ValueError: Naming every limit, period or time constant that is not finite and positive
            (the time constants may be 0).
    """
    positive = {
        name: getattr(limits, name)
        for name in (
            "max_linear_velocity",
            "max_angular_velocity",
            "max_linear_acceleration",
            "max_angular_acceleration",
            "update_period",
            "cmd_vel_timeout",
        )
    }
    bad = [f"{k}={val!r}" for k, val in positive.items() if not (math.isfinite(val) and val > 0)]
    if bad:
        raise ValueError("limits must be finite and > 0; invalid: " + ", ".join(bad))
    bad = [
        f"{name}={val!r}"
        for name, val, floor_ok in (
            ("physics_time_step", model.physics_time_step, False),
            ("servo_time_constant", model.servo_time_constant, True),
            ("imu_yaw_time_constant", model.imu_yaw_time_constant, True),
        )
        if not (math.isfinite(val) and (val > 0 or (floor_ok and val == 0)))
    ]
    if bad:
        raise ValueError(
            "model must be finite (time step > 0, time constants >= 0); invalid: " + ", ".join(bad)
        )
    dt = limits.update_period
    # Updates within one control period, and how many of them still see the command as fresh
    # (an update at age > cmd_vel_timeout brakes to zero; with a 50 ms tick and a 0.5 s timeout,
    # every update does).
    updates = max(1, round(1.0 / CONTROL_RATE_HZ / dt))
    tau, step = model.servo_time_constant, model.physics_time_step
    return _Rates(
        dt=dt,
        updates=updates,
        fresh=min(updates, math.floor(limits.cmd_vel_timeout / dt + 1e-9) + 1),
        dv=limits.max_linear_acceleration * dt,
        dw=limits.max_angular_acceleration * dt,
        v_lim=limits.max_linear_velocity,
        w_lim=limits.max_angular_velocity,
        update_us=max(1, round(dt * 1e6)),
        step_us=max(1, round(step * 1e6)),
        alpha=1.0 - math.exp(-step / tau) if tau > 0 else 1.0,
        half_step=0.5 * step,
        yaw_gain=(
            min(1.0, dt / model.imu_yaw_time_constant) if model.imu_yaw_time_constant > 0 else 0.0
        ),
    )


def _tick(s: _State, cmd_v: float, cmd_w: float, fresh: int, r: _Rates) -> float:
    """One control period: per controller update, odometry, physics steps, limiter (sim order).

    All three run at the same instant in the sim and read each other's state from before it:
    the odometry integrates the wheels' velocity sampled now over the coming period, a physics
    step at this instant still sees the previous limited command, and the later steps within the
    period see the new one.

    Args:
        s: The state, advanced in place by one control period.
        cmd_v: Commanded linear velocity of this tick.
        cmd_w: Commanded angular velocity of this tick.
        fresh: Updates that still see the command as fresh; the later ones brake to zero.
        r: The rollout's fixed numbers.

    Returns:
        The distance the odometry moved.
    """
    # Locals, not attributes, in the loop: this is the rollout's hot path.
    x, y, yaw, true_yaw, cv, cw, v, w, offset = (
        s.x, s.y, s.yaw, s.true_yaw, s.cv, s.cw, s.v, s.w, s.step_offset_us
    )  # fmt: skip
    dt, alpha, half_step, yaw_gain = r.dt, r.alpha, r.half_step, r.yaw_gain
    update_us, step_us, dv, dw, v_lim, w_lim = r.update_us, r.step_us, r.dv, r.dw, r.v_lim, r.w_lim
    sin, cos, remainder, tau = math.sin, math.cos, math.remainder, math.tau
    moved = 0.0
    for i in range(r.updates):
        target_v, target_w = (cmd_v, cmd_w) if i < fresh else (0.0, 0.0)
        # Odometry: the exact arc of the sampled (v, w) over dt, then the IMU yaw correction.
        half = 0.5 * w * dt
        chord = v * dt * (sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
        heading = yaw + half
        x += chord * cos(heading)
        y += chord * sin(heading)
        yaw = heading + half
        if yaw_gain:
            yaw += yaw_gain * remainder(true_yaw - yaw, tau)
        moved += abs(v) * dt
        if offset == 0:  # a physics step at this very instant: the previous limited command
            new_v, new_w = v + alpha * (cv - v), w + alpha * (cw - w)
            true_yaw += half_step * (w + new_w)
            v, w = new_v, new_w
            offset = step_us
        cv, cw = _towards(cv, target_v, dv, v_lim), _towards(cw, target_w, dw, w_lim)
        while offset < update_us:
            new_v, new_w = v + alpha * (cv - v), w + alpha * (cw - w)
            true_yaw += half_step * (w + new_w)
            v, w = new_v, new_w
            offset += step_us
        offset -= update_us
    s.x, s.y, s.yaw, s.true_yaw, s.cv, s.cw, s.v, s.w, s.step_offset_us = (
        x, y, yaw, true_yaw, cv, cw, v, w, offset
    )  # fmt: skip
    return moved


def _rollout(
    s: _State,
    goal: Goal,
    gains: Gains,
    r: _Rates,
    time_limit_s: float,
    keep_samples: bool,
    budget_s: float | None = None,
    settle: Callable[[_State, Command, int, float], Shortcut | None] | None = None,
) -> Prediction | Shortcut:
    """Roll one goal out from state ``s`` (advanced in place to one control period after the end).

    Args:
        s: The robot's state at the goal's first control tick.
        goal: ``(x, y, yaw)`` with the yaw already normalised.
        gains: Controller gains and tolerances.
        r: The rollout's fixed numbers.
        time_limit_s: Cap on simulated time (at most :data:`MAX_ROLLOUT_TICKS` ticks are run).
        keep_samples: Record one :class:`Sample` per control tick.
        budget_s: Cap on wall time (s), None for none.
        settle: Called before each tick's step with the state, the tick's command, the tick and
            the distance so far; a :class:`Shortcut` it returns ends the rollout with it (the
            shortcut of :class:`LongGoals`), None goes on. None (the default) never shortcuts.

    Returns:
        The prediction, or the shortcut ``settle`` returned (``s`` then stays at that tick).
        Otherwise ``s`` is left where the next goal's first tick finds the robot: the end
        tick's zero command held for one control period.
    """
    gx, gy, gyaw = goal
    max_ticks = min(math.ceil(time_limit_s * CONTROL_RATE_HZ - 1e-9), MAX_ROLLOUT_TICKS)
    give_up = math.inf if budget_s is None else time.perf_counter() + budget_s
    out_of_time = False
    phase = Phase.POSITION
    length = 0.0
    samples: list[Sample] = []
    reached = False
    tick = 0
    for tick in range(max_ticks + 1):
        cmd = compute_command(s.x, s.y, s.yaw, gx, gy, gyaw, gains, phase)
        phase = cmd.phase
        if keep_samples:
            samples.append(
                Sample(
                    tick / CONTROL_RATE_HZ,
                    s.x,
                    s.y,
                    math.remainder(s.yaw, math.tau),
                    s.v,
                    s.w,
                    phase,
                )
            )
        if cmd.reached:
            reached = True
            break
        if tick == max_ticks:
            break
        if tick % BUDGET_CHECK_TICKS == BUDGET_CHECK_TICKS - 1 and time.perf_counter() > give_up:
            out_of_time = True
            break
        if settle is not None:
            shortcut = settle(s, cmd, tick, length)
            if shortcut is not None:
                return shortcut
        length += _tick(s, cmd.v, cmd.w, r.fresh, r)
    if reached:
        end_x, end_y, end_yaw, brake_length = _brake(_State(**vars(s)), r)
    else:
        end_x, end_y, end_yaw, brake_length = s.x, s.y, s.yaw, 0.0
    _tick(s, 0.0, 0.0, 0, r)  # the end tick's zero command, until the next goal's first tick
    simulated = tick / CONTROL_RATE_HZ
    if reached:
        return Prediction(
            reached=True,
            duration_s=simulated,
            path_length_m=length + brake_length,
            end_pose=(end_x, end_y, math.remainder(end_yaw, math.tau)),
            simulated_s=simulated,
            ticks=tick + 1,
            samples=tuple(samples),
        )
    return Prediction(
        reached=False,
        duration_s=math.inf,
        path_length_m=length,
        end_pose=(end_x, end_y, math.remainder(end_yaw, math.tau)),
        simulated_s=simulated,
        ticks=tick + 1,
        samples=tuple(samples),
        reason=(
            f"the controller did not reach goal ({gx:g}, {gy:g}, {gyaw:g}) within "
            + (
                f"the wall-time budget of {budget_s:g} s ({simulated:g} s simulated)"
                if out_of_time
                else f"time_limit_s={time_limit_s:g} s of simulated time"
                if tick < MAX_ROLLOUT_TICKS
                else f"MAX_ROLLOUT_TICKS={MAX_ROLLOUT_TICKS} control ticks"
            )
            + f" (last pose ({end_x:.3f}, "
            f"{end_y:.3f}, {math.remainder(end_yaw, math.tau):.3f}), distance {cmd.rho:.3f} m, "
            f"yaw error {cmd.yaw_error:.3f} rad, phase {phase.name})"
        ),
    )


def _brake(s: _State, r: _Rates) -> tuple[float, float, float, float]:
    """Roll the robot out under a zero command until the wheels are at rest.

    Args:
        s: A copy of the state at the success tick (consumed).
        r: The rollout's fixed numbers.

    Returns:
        ``(x, y, yaw, length)``: the odometry's rest pose and the distance covered while braking.
    """
    length = 0.0
    for _ in range(BRAKE_TICKS_LIMIT):
        if s.cv == 0.0 and s.cw == 0.0 and abs(s.v) < REST_SPEED and abs(s.w) < REST_SPEED:
            break
        length += _tick(s, 0.0, 0.0, 0, r)
    return s.x, s.y, s.yaw, length


def _start_state(pose: Pose, velocity: tuple[float, float]) -> _State:
    """A robot in steady motion (or at rest) at ``pose``, its odometry agreeing with the body."""
    x, y, yaw = pose
    v, w = velocity
    return _State(x, y, yaw, yaw, v, w, v, w, 0)


def _check(
    start_pose: Pose,
    goal: Goal,
    start_velocity: tuple[float, float],
    time_limit_s: float | None,
    limits: DiffDriveParams,
) -> tuple[Pose, Goal, tuple[float, float], float]:
    """Validate one goal's inputs; normalise the heading and fill in the default time limit."""
    x, y, yaw = _finite("start_pose", start_pose, 3)
    gx, gy, heading = _finite("goal", goal, 3)
    v, w = _finite("start_velocity", start_velocity, 2)
    gyaw = normalize_heading(heading)
    if time_limit_s is None:
        time_limit_s = default_time_limit((x, y, yaw), (gx, gy, gyaw), limits)
    elif not (math.isfinite(time_limit_s) and time_limit_s > 0):
        raise ValueError(f"time_limit_s must be finite and > 0, got {time_limit_s!r}")
    return (x, y, yaw), (gx, gy, gyaw), (v, w), time_limit_s


def predict(
    start_pose: Pose,
    goal: Goal,
    gains: Gains | None = None,
    limits: DiffDriveParams | None = None,
    *,
    model: RobotModel | None = None,
    start_velocity: tuple[float, float] = (0.0, 0.0),
    time_limit_s: float | None = None,
    keep_samples: bool = True,
    budget_s: float | None = None,
) -> Prediction:
    """Predict one goal by rolling out the GP2 controller on the simulated robot.

    Args:
        start_pose: ``(x, y, yaw)`` of the robot when the goal starts (odom frame).
        goal: ``(x, y, final_heading)``; the heading is normalised once, as the server does.
        gains: Controller gains and tolerances (the server's defaults when omitted).
        limits: The diff_drive_controller's limits (the sim's defaults when omitted).
        model: The wheels' servo, the physics step and the odometry's yaw correction (the sim's
            defaults when omitted).
        start_velocity: ``(v, w)`` the robot holds steadily at the start (at rest by default).
        time_limit_s: Cap on simulated time; ``None`` uses :func:`default_time_limit`.
        keep_samples: Record one :class:`Sample` per control tick.
        budget_s: Cap on wall time (s; checked every :data:`BUDGET_CHECK_TICKS` ticks), None
            for none. A rollout stopped by it depends on the machine's speed: only for callers
            that must stay responsive (the dispatcher's ETAs).

    Returns:
        The prediction; ``reached`` is False (``duration_s`` infinite) when the controller did not
        report success within the caps.

    Raises:
        ValueError: When the pose, goal, start velocity or time limit is not finite (or the limit
            is not positive), or when a limit, period or time constant of ``limits`` or ``model``
            is invalid; the message names the offending value.
    """
    gains = Gains() if gains is None else gains
    limits = DiffDriveParams() if limits is None else limits
    rates = _rates(limits, RobotModel() if model is None else model)
    pose, goal, velocity, cap = _check(start_pose, goal, start_velocity, time_limit_s, limits)
    return _rollout(_start_state(pose, velocity), goal, gains, rates, cap, keep_samples, budget_s)


def _abs_angle(angle: np.ndarray | float) -> np.ndarray:
    """``|angle|`` wrapped to ``[0, pi]`` (vectorised), as the bounds need it.

    Args:
        angle: Angle(s) in rad, any value.

    Returns:
        The magnitude(s) of the wrapped angle(s).
    """
    return np.abs(np.remainder(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi)


class LongGoals:
    """Shortcut of :func:`predict` for goals far away: the straight run and the end, memoised.

    A rollout from rest first turns towards the goal while it speeds up; once the robot drives
    at the controller's full speed (``k_rho * rho`` saturated), heading at the goal within
    :data:`SETTLE_HEADING_RAD`, with settled wheels and odometry, nothing the controller does
    depends on where it is until it slows down: the rest of the goal is the same as for a
    robot that starts :data:`SETTLE_DISTANCE_M` from the goal in that state (the *canonical*
    approach), plus the straight run to it at full speed. The approach up to the tick at which
    the position is reached does not depend on the final heading either (the position phase
    ignores it), so it is rolled out once; the final turn from there is a function of the final
    heading relative to the approach, rolled out once per :data:`TURN_GRID_RAD` (mirror
    symmetric) and interpolated. So a long goal costs its start only. What it idealises: the
    remaining heading error (at most :data:`SETTLE_HEADING_RAD`) is taken as zero, the straight
    run as a real (not whole-tick) time, and the physics step's phase as that of the canonical
    approach; the error against :func:`predict` is measured by a seeded test (at most a few
    control periods).

    One instance per gains, limits and model; not thread-safe (the dispatcher is one thread).
    """

    def __init__(
        self,
        gains: Gains | None = None,
        limits: DiffDriveParams | None = None,
        model: RobotModel | None = None,
    ) -> None:
        """Roll out the canonical approach.

        Args:
            gains: Controller gains and tolerances (the server's defaults when omitted).
            limits: The diff_drive_controller's limits (the sim's defaults when omitted).
            model: The robot's servo, physics step and odometry (the sim's defaults when omitted).
        """
        self.gains = Gains() if gains is None else gains
        self.limits = DiffDriveParams() if limits is None else limits
        self.rates = _rates(self.limits, RobotModel() if model is None else model)
        self.speed = min(MAX_LINEAR, self.limits.max_linear_velocity)
        self._turns: dict[int, Shortcut] = {}
        self._floor: np.ndarray | None = None
        #: Ticks of :func:`predict`'s loop run (the starts, the approach and the turns).
        self.ticks = 0
        approach = _State(-SETTLE_DISTANCE_M, 0.0, 0.0, 0.0, self.speed, 0.0, self.speed, 0.0, 0)
        #: Seconds from the canonical approach's start to its first tick of the final turn.
        self.approach_s = math.inf
        self._arrival: _State | None = None
        # Any final heading outside the tolerance: the approach stops at the turn's first tick.
        _rollout(approach, (0.0, 0.0, math.pi / 2.0), self.gains, self.rates, 600.0, False,
                 settle=self._arrive)  # fmt: skip

    @property
    def arrival(self) -> _State | None:
        """The canonical approach's state at its first tick within the goal tolerance.

        Returns:
            A copy of the state, None when the approach never arrives (gains that orbit).
        """
        return None if self._arrival is None else _State(**vars(self._arrival))

    def _arrive(self, s: _State, cmd: Command, tick: int, length: float) -> Shortcut | None:
        """``settle`` of the canonical approach: stop it at the first tick of the turn."""
        del length
        self.ticks += 1
        if cmd.phase is Phase.POSITION:
            return None
        self.approach_s, self._arrival = tick / CONTROL_RATE_HZ, _State(**vars(s))
        return Shortcut(0.0, (s.x, s.y, s.yaw))

    def _turn(self, k: int) -> Shortcut:
        """From the canonical arrival to rest, final heading ``k * TURN_GRID_RAD`` (memoised).

        Args:
            k: The node of the turn table.

        Returns:
            Seconds from the arrival to success, and the rest pose in the approach's frame
            (the goal at the origin, the approach along +x).
        """
        value = self._turns.get(k)
        if value is None:
            assert self._arrival is not None
            prediction = _rollout(
                _State(**vars(self._arrival)), (0.0, 0.0, k * TURN_GRID_RAD), self.gains,
                self.rates, 600.0, False,
            )  # fmt: skip
            assert isinstance(prediction, Prediction)
            self.ticks += prediction.ticks
            value = Shortcut(prediction.duration_s, prediction.end_pose)
            self._turns[k] = value
        return value

    def final_turn(self, relative_heading: float) -> float:
        """Seconds from the canonical arrival to success (interpolated over the turn table).

        Args:
            relative_heading: The goal's final heading minus the approach's direction (rad).

        Returns:
            Seconds; infinite when the canonical approach never arrives (gains that orbit).
        """
        if self._arrival is None:
            return math.inf
        u = abs(math.remainder(relative_heading, math.tau)) / TURN_GRID_RAD
        k = math.floor(u)
        low, high = self._turn(k).duration_s, self._turn(k + 1).duration_s
        return low + (u - k) * (high - low)

    def rest_pose(self, goal: Goal, approach: float) -> Pose:
        """Where the robot comes to rest after the canonical approach (the nearest table node).

        Args:
            goal: ``(x, y, final_heading)``.
            approach: Direction of the approach (rad).

        Returns:
            The rest pose in the odom frame.
        """
        relative = math.remainder(goal[2] - approach, math.tau)
        k = round(abs(relative) / TURN_GRID_RAD)
        ex, ey, eyaw = self._turn(k).end_pose
        side = 1.0 if relative >= 0.0 else -1.0  # the table is of left turns: mirror right ones
        ey, eyaw = side * ey, relative + side * (eyaw - k * TURN_GRID_RAD)
        c, s = math.cos(approach), math.sin(approach)
        return (
            goal[0] + ex * c - ey * s,
            goal[1] + ex * s + ey * c,
            math.remainder(approach + eyaw, math.tau),
        )

    def warm(self) -> None:
        """Roll out the whole table of final turns now (about 0.4 s), not in a first decision."""
        self._turn_floor()

    def _turn_floor(self) -> np.ndarray:
        """Per node of the turn table, the least final turn from it on (the whole table)."""
        if self._floor is None:
            nodes = math.ceil(math.pi / TURN_GRID_RAD) + 2
            turns = np.array([self._turn(k).duration_s for k in range(nodes)])
            self._floor = np.minimum.accumulate(turns[::-1])[::-1]
        return self._floor

    def lower_bound(
        self, distance: np.ndarray, bearing: np.ndarray, final_turn: np.ndarray
    ) -> np.ndarray:
        """A tighter :func:`lower_bound` for goals beyond the canonical approach (vectorised).

        Beyond :data:`SETTLE_DISTANCE_M` + :data:`TURN_BOUND_MARGIN_M`: the run at full speed
        down to the canonical approach, the approach, the least final turn of the table from
        ``|final_turn| - arrival_deviation`` on, and the start's loss (at least
        :data:`HEAD_LOSS_MIN_S`, and :data:`HEAD_LOSS_S_PER_RAD` per radian of heading error),
        less :data:`APPROACH_BOUND_SLACK_S`; elsewhere, and where it is higher,
        :func:`lower_bound` with the approach. The first use rolls out the whole turn table
        (about 320 short rollouts). Measured, not derived: a seeded property test over
        rollouts keeps it below both :func:`predict` and :func:`predict_fast`.

        Args:
            distance: Distances from the robot to goals (m).
            bearing: Heading errors of the robot towards the goals (rad).
            final_turn: Final headings minus the goals' bearings (rad).

        Returns:
            Seconds, the shape of ``distance``.
        """
        rho = np.asarray(distance, dtype=float)
        plain = lower_bound(rho, bearing, final_turn, self.gains, approach_s=self.approach_s)
        if self._arrival is None:
            return plain
        alpha, turn = _abs_angle(bearing), _abs_angle(final_turn)
        node = np.floor(np.maximum(turn - arrival_deviation(rho), 0.0) / TURN_GRID_RAD)
        tight = (
            (rho - SETTLE_DISTANCE_M) / self.speed
            + self.approach_s
            + self._turn_floor()[node.astype(int)]
            + np.maximum(HEAD_LOSS_MIN_S, HEAD_LOSS_S_PER_RAD * alpha)
            - APPROACH_BOUND_SLACK_S
        )
        far = rho > SETTLE_DISTANCE_M + TURN_BOUND_MARGIN_M
        return np.where(far, np.maximum(plain, tight), plain)

    def settle(self, goal: Goal) -> Callable[[_State, Command, int, float], Shortcut | None]:
        """The ``settle`` callback of :func:`_rollout` for one goal.

        Args:
            goal: ``(x, y, final_heading)``, the heading normalised.

        Returns:
            A callback that, at the first tick the robot drives straight at full speed at
            least one control period's run beyond :data:`SETTLE_DISTANCE_M`, returns the
            goal's duration (the ticks so far, the straight run at full speed down to the
            canonical approach, its arrival and the final turn) and its rest pose.
        """
        gx, gy, gyaw = goal
        speed, beyond = self.speed, SETTLE_DISTANCE_M + self.speed / CONTROL_RATE_HZ
        heading_w = SETTLE_HEADING_RAD * self.gains.k_alpha

        def settle(s: _State, cmd: Command, tick: int, length: float) -> Shortcut | None:
            del length
            self.ticks += 1
            if (
                cmd.v != speed
                or cmd.rho < beyond
                or abs(cmd.w) > heading_w
                or s.cv != speed
                or abs(s.v - speed) > 1e-6
                or abs(s.w) > heading_w
                or abs(math.remainder(s.true_yaw - s.yaw, math.tau)) > 1e-3
            ):
                return None
            bearing = math.atan2(gy - s.y, gx - s.x)
            duration = (
                tick / CONTROL_RATE_HZ
                + (cmd.rho - SETTLE_DISTANCE_M) / speed
                + self.approach_s
                + self.final_turn(gyaw - bearing)
            )
            return Shortcut(duration, self.rest_pose(goal, bearing))

        return settle


@functools.cache
def default_long_goals() -> LongGoals:
    """The :class:`LongGoals` of the default gains, limits and model, one per process.

    Returns:
        The shared instance (its tables fill as they are used).
    """
    return LongGoals()


def predict_fast(
    start_pose: Pose,
    goal: Goal,
    long_goals: LongGoals,
    *,
    budget_s: float | None = None,
) -> Shortcut:
    """:func:`predict`'s duration and rest pose from rest, with the shortcut of :class:`LongGoals`.

    Args:
        start_pose: ``(x, y, yaw)`` of the robot at rest when the goal starts (odom frame).
        goal: ``(x, y, final_heading)``.
        long_goals: The shortcut, with the gains, limits and model of the prediction.
        budget_s: Cap on wall time (s), None for none.

    Returns:
        Seconds (infinite when the controller does not reach the goal within the caps) and
        the rest pose (where the rollout stopped when it does not).

    Raises:
        ValueError: As :func:`predict`.
    """
    pose, checked, _, cap = _check(start_pose, goal, (0.0, 0.0), None, long_goals.limits)
    result = _rollout(
        _start_state(pose, (0.0, 0.0)), checked, long_goals.gains, long_goals.rates, cap, False,
        budget_s, settle=long_goals.settle(checked),
    )  # fmt: skip
    if isinstance(result, Prediction):
        return Shortcut(result.duration_s, result.end_pose)
    return result


def queue_eta(
    start_pose: Pose,
    goals: Iterable[Goal],
    gains: Gains | None = None,
    limits: DiffDriveParams | None = None,
    *,
    model: RobotModel | None = None,
    time_limit_s: float | None = None,
    keep_samples: bool = False,
) -> list[Prediction]:
    """Predict a robot's queue of goals, each starting one control period after the previous end.

    The robot starts at rest at ``start_pose``. Each later goal starts from the whole state the
    previous one left (pose, odometry, velocities, limiter), one control period after its end
    tick: the earliest the server's timer can start the next goal, as in ``devkit.drake_gp2``.

    Args:
        start_pose: ``(x, y, yaw)`` of the robot before its first goal.
        goals: ``(x, y, final_heading)`` in execution order.
        gains: Controller gains and tolerances (the server's defaults when omitted).
        limits: The diff_drive_controller's limits (the sim's defaults when omitted).
        model: The robot's servo, physics step and odometry (the sim's defaults when omitted).
        time_limit_s: Cap on simulated time per goal; ``None`` uses the default per goal.
        keep_samples: Record the per-tick samples of every goal.

    Returns:
        One prediction per goal. A goal that is not reached leaves ``duration_s`` infinite, so
        :func:`finish_times` of it and of every later goal is infinite too; the later goals are
        still predicted from where the rollout stopped.

    Raises:
        ValueError: As :func:`predict`, with the goal's index in the message.
    """
    gains = Gains() if gains is None else gains
    limits = DiffDriveParams() if limits is None else limits
    rates = _rates(limits, RobotModel() if model is None else model)
    state = _start_state(_finite("start_pose", start_pose, 3), (0.0, 0.0))
    out: list[Prediction] = []
    for index, goal in enumerate(goals):
        try:
            pose = (state.x, state.y, state.yaw)
            _, checked, _, cap = _check(pose, goal, (0.0, 0.0), time_limit_s, limits)
        except ValueError as exc:
            raise ValueError(f"goals[{index}]: {exc}") from exc
        out.append(_rollout(state, checked, gains, rates, cap, keep_samples))
    return out


def finish_times(predictions: Iterable[Prediction], gap_s: float = 0.0) -> list[float]:
    """Cumulative finish time of each goal of a queue, from the start of the first one.

    Args:
        predictions: Predictions in queue order (as :func:`queue_eta` returns them).
        gap_s: Time between one goal's success and the next goal's first control tick
            (dispatch latency), added once per goal after the first.

    Returns:
        The finish time of each goal (s); infinite from the first goal that is not reached on.
    """
    total = 0.0
    out = []
    for index, prediction in enumerate(predictions):
        total += prediction.duration_s + (gap_s if index else 0.0)
        out.append(total)
    return out


def lower_bound(
    distance: np.ndarray | float,
    bearing: np.ndarray | float | None = None,
    final_turn: np.ndarray | float | None = None,
    gains: Gains | None = None,
    approach_s: float | None = None,
) -> np.ndarray:
    """A time no rollout from rest to a goal ``distance`` away can beat (s), without rolling out.

    The controller commands ``v = min(MAX_LINEAR, k_rho * rho)`` and the position is reached at
    ``rho <= goal_tolerance``. Allowing the robot the speed it was commanded
    :data:`LOWER_BOUND_LAG_S` earlier (at most ``lag = MAX_LINEAR * LOWER_BOUND_LAG_S`` more
    distance), ``d rho / dt >= -min(MAX_LINEAR, k_rho * (rho + lag))``, so reaching the tolerance
    takes at least the straight run at ``MAX_LINEAR`` down to the knee
    ``MAX_LINEAR / k_rho - lag`` plus ``ln((knee + lag) / (tol + lag)) / k_rho`` for the
    exponential approach.

    Far from the goal (more than :data:`TURN_BOUND_MARGIN_M` beyond the knee) the start adds a
    loss that the straight run does not have, the larger of two: the acceleration from rest at
    the diff_drive_controller's limit (``MAX_LINEAR / (2 a)``), and the turn towards the goal.
    With the heading error ``alpha`` to the goal's bearing, progress is at most
    ``MAX_LINEAR * cos(alpha)`` and ``|alpha|`` falls at most at ``omega = MAX_ANGULAR +
    MAX_LINEAR / rho`` (the turn plus the bearing's own change), so the turn loses
    ``(|alpha| - pi/2) / omega`` (no progress while facing away) plus ``(a - sin a) / omega``
    with ``a = min(|alpha|, pi/2)``.

    Then the turn to the final heading, in place at ``w = min(MAX_ANGULAR, k_yaw * e)`` (with the
    same lag) from the heading the robot arrives with. That heading is the bearing of the goal
    from the start within :func:`arrival_deviation` (measured, not derived: a seeded property
    test over rollouts keeps it a bound), so the turn is at least from
    ``|final_turn| - arrival_deviation(distance)`` down to the yaw tolerance.

    Args:
        distance: Straight-line distance(s) from the start to the goal (m).
        bearing: Heading error(s) ``atan2(dy, dx) - yaw`` of the start towards the goal (rad,
            any value; wrapped here), None to ignore the turn.
        final_turn: ``final_heading - atan2(dy, dx)`` (rad, any value), None to ignore the
            final turn.
        gains: The controller's gains and tolerances (the server's defaults when omitted).
        approach_s: :attr:`LongGoals.approach_s` of the same gains, None to ignore it. Goals
            more than :data:`TURN_BOUND_MARGIN_M` beyond :data:`SETTLE_DISTANCE_M` then take at
            least the run at full speed down to it plus that canonical approach (less
            :data:`APPROACH_BOUND_SLACK_S`), instead of the bound's own, looser approach: no
            robot crosses that distance faster, and none approaches from it faster than one
            that crosses it at full speed, heading at the goal.

    Returns:
        The bound(s) in seconds, the shape of ``distance`` (0 within the tolerance).
    """
    g = Gains() if gains is None else gains
    rho = np.asarray(distance, dtype=float)
    lag = MAX_LINEAR * LOWER_BOUND_LAG_S
    knee = max(MAX_LINEAR / g.k_rho - lag, g.goal_tolerance)
    near = np.clip(rho, g.goal_tolerance, knee)
    bound = (
        np.maximum(rho - knee, 0.0) / MAX_LINEAR
        + np.log((near + lag) / (g.goal_tolerance + lag)) / g.k_rho
    )
    if approach_s is not None:
        canonical = (rho - SETTLE_DISTANCE_M) / MAX_LINEAR + approach_s - APPROACH_BOUND_SLACK_S
        bound = np.where(
            rho > SETTLE_DISTANCE_M + TURN_BOUND_MARGIN_M, np.maximum(bound, canonical), bound
        )
    far = rho > knee + TURN_BOUND_MARGIN_M
    loss = np.full(rho.shape, MAX_LINEAR / (2.0 * DiffDriveParams().max_linear_acceleration))
    if bearing is not None:
        alpha = _abs_angle(bearing)
        omega = MAX_ANGULAR + MAX_LINEAR / np.maximum(rho - TURN_BOUND_MARGIN_M, g.goal_tolerance)
        a = np.minimum(alpha, np.pi / 2.0)
        turn = (np.maximum(alpha - np.pi / 2.0, 0.0) + a - np.sin(a)) / omega
        loss = np.maximum(loss, turn)
    bound = bound + np.where(far, loss, 0.0)
    if final_turn is not None:
        error = _abs_angle(final_turn)
        error = np.maximum(error - arrival_deviation(rho), 0.0)
        w_lag = MAX_ANGULAR * LOWER_BOUND_LAG_S
        w_knee = max(MAX_ANGULAR / g.k_yaw - w_lag, g.yaw_tolerance)
        w_near = np.clip(error, g.yaw_tolerance, w_knee)
        bound = bound + (
            np.maximum(error - w_knee, 0.0) / MAX_ANGULAR
            + np.log((w_near + w_lag) / (g.yaw_tolerance + w_lag)) / g.k_yaw
        )
    return bound


def arrival_deviation(distance: np.ndarray | float) -> np.ndarray:
    """How far (rad) the heading at the end of the position phase may be from the start's bearing.

    ``ARRIVAL_DEVIATION_M / (distance - 1 m)``, at most pi: the controller turns towards the
    goal on the way, so the longer the drive, the closer it arrives along the start's bearing.
    Measured over seeded rollouts from every start heading (at 4 to 8 m at most 0.36 rad, at 8 to
    15 m 0.16 rad), with a margin; ``fleet/test/test_fleet_eta_bound.py`` keeps it a bound.

    Args:
        distance: Distance(s) from the start to the goal (m).

    Returns:
        The deviation(s) (rad).
    """
    rho = np.asarray(distance, dtype=float)
    return np.minimum(np.pi, ARRIVAL_DEVIATION_M / np.maximum(rho - 1.0, 1e-9))
