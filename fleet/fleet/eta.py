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
* the robot is a unicycle that moves along the circular arc of the limited ``(v, w)`` over each
  update period.

All numbers come from :class:`group_gp2.controller.Gains` (gains, tolerances, the controller's own
speed limits and rate) and :class:`sim_drake.rosbot.DiffDriveParams` (velocity and acceleration
limits, update period, command timeout); nothing is copied here. What the model leaves out is the
simulator's wheel servo (a 20 ms lag) and its odometry noise; ``benchmarks/bench_eta.py`` measures
the resulting error against the Drake sim.

The rollout is bounded: it stops after ``time_limit_s`` of simulated time (by default a margin over
the time the distance and the turns need at the controller's speed limits) and then reports
``reached=False`` with an infinite ``duration_s``, so a goal the controller never converges on
(say, gains that make it orbit the goal) cannot hang a caller and always sorts last.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

from group_gp2.controller import (
    CONTROL_RATE_HZ,
    MAX_ANGULAR,
    MAX_LINEAR,
    Gains,
    Phase,
    compute_command,
    normalize_heading,
)
from sim_drake.rosbot import DiffDriveParams

Pose = tuple[float, float, float]
"""``(x, y, yaw)`` in the odom frame (m, m, rad)."""

Goal = tuple[float, float, float]
"""``(x, y, final_heading)`` in the odom frame (m, m, rad), as in a NavigateToGoal goal."""

DEFAULT_TIME_MARGIN_S = 60.0
"""Fixed part (s) of the default cap on simulated time, see :func:`default_time_limit`."""

DEFAULT_TIME_FACTOR = 4.0
"""Multiple of the minimum travel and turning time in the default cap on simulated time."""

BRAKE_STEPS_LIMIT = 10_000
"""Most updates spent braking to rest after success (a bound; real limits need a few dozen)."""


class Sample(NamedTuple):
    """The robot at one control tick of the rollout.

    Attributes:
        t: Time since the goal's first control tick (s).
        x: Position x (m, odom frame).
        y: Position y (m, odom frame).
        yaw: Heading (rad, wrapped to ``[-pi, pi]``).
        v: Linear velocity the robot has at this instant (m/s).
        w: Angular velocity the robot has at this instant (rad/s).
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
        end_pose: Where the robot comes to rest after the success tick's zero command (or the
            pose at the time limit), yaw wrapped to ``[-pi, pi]``; the next goal starts here.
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


def _arc(x: float, y: float, yaw: float, v: float, w: float, dt: float) -> Pose:
    """Move a pose along the circular arc of constant ``(v, w)`` over ``dt`` (exact).

    Args:
        x: Position x (m).
        y: Position y (m).
        yaw: Heading (rad).
        v: Linear velocity (m/s).
        w: Angular velocity (rad/s).
        dt: Duration (s).

    Returns:
        The new ``(x, y, yaw)``; yaw is not wrapped.
    """
    dyaw = w * dt
    half = 0.5 * dyaw
    # Chord of the arc: v dt sin(half) / half, the straight line when the turn vanishes.
    chord = v * dt * (math.sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
    heading = yaw + half
    return x + chord * math.cos(heading), y + chord * math.sin(heading), yaw + dyaw


def predict(
    start_pose: Pose,
    goal: Goal,
    gains: Gains | None = None,
    limits: DiffDriveParams | None = None,
    *,
    start_velocity: tuple[float, float] = (0.0, 0.0),
    time_limit_s: float | None = None,
    keep_samples: bool = True,
) -> Prediction:
    """Predict one goal by rolling out the GP2 controller on the simulated robot's kinematics.

    Args:
        start_pose: ``(x, y, yaw)`` of the robot when the goal starts (odom frame).
        goal: ``(x, y, final_heading)``; the heading is normalised once, as the server does.
        gains: Controller gains and tolerances (the server's defaults when omitted).
        limits: The diff_drive_controller's limits (the sim's defaults when omitted).
        start_velocity: ``(v, w)`` the robot has at the start (at rest by default).
        time_limit_s: Cap on simulated time; ``None`` uses :func:`default_time_limit`.
        keep_samples: Record one :class:`Sample` per control tick (off saves about a tenth of
            the time).

    Returns:
        The prediction; ``reached`` is False (``duration_s`` infinite) when the controller did not
        report success within the cap.

    Raises:
        ValueError: When the pose, goal, start velocity or time limit is not finite (or the limit
            is not positive), or when a limit or period of ``limits`` is not positive; the message
            names the offending value.
    """
    gains = Gains() if gains is None else gains
    limits = DiffDriveParams() if limits is None else limits
    x, y, yaw = _finite("start_pose", start_pose, 3)
    gx, gy, heading = _finite("goal", goal, 3)
    v, w = _finite("start_velocity", start_velocity, 2)
    gyaw = normalize_heading(heading)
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
    if time_limit_s is None:
        time_limit_s = default_time_limit((x, y, yaw), (gx, gy, gyaw), limits)
    elif not (math.isfinite(time_limit_s) and time_limit_s > 0):
        raise ValueError(f"time_limit_s must be finite and > 0, got {time_limit_s!r}")

    period = 1.0 / CONTROL_RATE_HZ
    dt = limits.update_period
    # Updates within one control period, and how many of them still see the command as fresh
    # (an update at age > cmd_vel_timeout brakes to zero; with a 50 ms tick and a 0.5 s timeout,
    # every update does).
    updates = max(1, round(period / dt))
    fresh = min(updates, math.floor(limits.cmd_vel_timeout / dt + 1e-9) + 1)
    dv, dw = limits.max_linear_acceleration * dt, limits.max_angular_acceleration * dt
    v_lim, w_lim = limits.max_linear_velocity, limits.max_angular_velocity
    max_ticks = math.ceil(time_limit_s / period)

    phase = Phase.POSITION
    length = 0.0
    samples: list[Sample] = []
    for tick in range(max_ticks + 1):
        cmd = compute_command(x, y, yaw, gx, gy, gyaw, gains, phase)
        phase = cmd.phase
        if keep_samples:
            t = tick / CONTROL_RATE_HZ
            samples.append(Sample(t, x, y, math.remainder(yaw, math.tau), v, w, phase))
        if cmd.reached:
            x, y, yaw, brake_length = _brake(x, y, yaw, v, w, dv, dw, v_lim, w_lim, dt)
            return Prediction(
                reached=True,
                duration_s=tick / CONTROL_RATE_HZ,
                path_length_m=length + brake_length,
                end_pose=(x, y, math.remainder(yaw, math.tau)),
                simulated_s=tick / CONTROL_RATE_HZ,
                ticks=tick + 1,
                samples=tuple(samples),
            )
        if tick == max_ticks:
            break
        i = 0
        while i < updates:
            target_v, target_w = (cmd.v, cmd.w) if i < fresh else (0.0, 0.0)
            new_v = _towards(v, target_v, dv, v_lim)
            new_w = _towards(w, target_w, dw, w_lim)
            if new_v == v and new_w == w:
                # Steady until the end of the tick (or until the command goes stale): one arc.
                span = (fresh if i < fresh else updates) - i
                x, y, yaw = _arc(x, y, yaw, v, w, span * dt)
                length += abs(v) * span * dt
                i += span
                continue
            v, w = new_v, new_w
            x, y, yaw = _arc(x, y, yaw, v, w, dt)
            length += abs(v) * dt
            i += 1
    return Prediction(
        reached=False,
        duration_s=math.inf,
        path_length_m=length,
        end_pose=(x, y, math.remainder(yaw, math.tau)),
        simulated_s=max_ticks / CONTROL_RATE_HZ,
        ticks=max_ticks + 1,
        samples=tuple(samples),
        reason=(
            f"the controller did not reach goal ({gx:g}, {gy:g}, {gyaw:g}) within "
            f"time_limit_s={time_limit_s:g} s of simulated time (last pose ({x:.3f}, {y:.3f}, "
            f"{math.remainder(yaw, math.tau):.3f}), distance {cmd.rho:.3f} m, yaw error "
            f"{cmd.yaw_error:.3f} rad, phase {phase.name})"
        ),
    )


def _brake(
    x: float,
    y: float,
    yaw: float,
    v: float,
    w: float,
    dv: float,
    dw: float,
    v_lim: float,
    w_lim: float,
    dt: float,
) -> tuple[float, float, float, float]:
    """Roll the robot out under a zero command until it is at rest.

    Args:
        x: Position x (m).
        y: Position y (m).
        yaw: Heading (rad).
        v: Linear velocity (m/s).
        w: Angular velocity (rad/s).
        dv: Largest change of ``v`` per update.
        dw: Largest change of ``w`` per update.
        v_lim: Linear velocity limit.
        w_lim: Angular velocity limit.
        dt: Update period (s).

    Returns:
        ``(x, y, yaw, length)``: the rest pose and the distance covered while braking.
    """
    length = 0.0
    for _ in range(BRAKE_STEPS_LIMIT):
        if v == 0.0 and w == 0.0:
            break
        v = _towards(v, 0.0, dv, v_lim)
        w = _towards(w, 0.0, dw, w_lim)
        x, y, yaw = _arc(x, y, yaw, v, w, dt)
        length += abs(v) * dt
    return x, y, yaw, length


def queue_eta(
    start_pose: Pose,
    goals: Iterable[Goal],
    gains: Gains | None = None,
    limits: DiffDriveParams | None = None,
    *,
    time_limit_s: float | None = None,
    keep_samples: bool = False,
) -> list[Prediction]:
    """Predict a robot's queue of goals, each starting at rest where the previous one ended.

    Args:
        start_pose: ``(x, y, yaw)`` of the robot before its first goal.
        goals: ``(x, y, final_heading)`` in execution order.
        gains: Controller gains and tolerances (the server's defaults when omitted).
        limits: The diff_drive_controller's limits (the sim's defaults when omitted).
        time_limit_s: Cap on simulated time per goal; ``None`` uses the default per goal.
        keep_samples: Record the per-tick samples of every goal.

    Returns:
        One prediction per goal. A goal that is not reached leaves ``duration_s`` infinite, so
        :func:`finish_times` of it and of every later goal is infinite too; the later goals are
        still predicted from the pose where the rollout stopped.

    Raises:
        ValueError: As :func:`predict`, with the goal's index in the message.
    """
    pose = start_pose
    out: list[Prediction] = []
    for index, goal in enumerate(goals):
        try:
            prediction = predict(
                pose, goal, gains, limits, time_limit_s=time_limit_s, keep_samples=keep_samples
            )
        except ValueError as exc:
            raise ValueError(f"goals[{index}]: {exc}") from exc
        out.append(prediction)
        pose = prediction.end_pose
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
