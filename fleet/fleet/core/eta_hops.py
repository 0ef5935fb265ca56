"""Goals from rest within :data:`HOPS_MAX_DISTANCE_M`, from tables rolled out once (ROS-free).

From rest, what the GP2 controller does depends only on where the goal lies relative to the
robot: the controller, the limiter, the servo and the odometry are all invariant under a rigid
motion of the plane. Two tables are rolled out once, every node at once as a lane of numpy arrays
(:func:`tick_lanes`, the array form of :func:`fleet.core.eta._tick`):

* the *arrivals*: the position phase (which ignores the final heading) from rest, per goal
  distance and bearing, up to its first tick within the goal tolerance: that tick, the pose there
  and the spin (the limited angular command) the robot arrives with;
* the *turns*: the rest of the goal from such an arrival, per final yaw error and arrival spin
  (the speed and the place within the tolerance those of :class:`fleet.core.eta.LongGoals`'
  canonical approach): the ticks to success, and where the robot comes to rest.

The tables are kept between processes in a disk cache (:func:`cache_folder`), named by a
digest of everything they depend on. A goal then costs two bilinear interpolations (mirrored
for goals and turns to the right): a few tens of microseconds instead of a rollout of a few
milliseconds. What it idealises: the ticks are interpolated, not whole, and the turn starts from
the canonical arrival's speed and place.
Measured against :func:`fleet.core.eta.predict` over seeded goals in
``fleet/test/test_fleet_eta_hops.py`` and fleet/README.md "ETA".
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fleet.core import eta as eta_module
from fleet.core.eta import (
    CONTROL_RATE_HZ,
    MAX_ANGULAR,
    MAX_LINEAR,
    Goal,
    LongGoals,
    Pose,
    Shortcut,
    _Rates,
    _State,
    default_long_goals,
    default_time_limit,
)
from group_gp2 import controller
from group_gp2.controller import POSITION_HYSTERESIS, Gains

HOPS_MAX_DISTANCE_M = 10.0
"""Farthest goal (m) of the table; beyond it :func:`fleet.core.eta.predict_fast` rolls out."""

DISTANCE_NODES_M = np.concatenate(
    [np.arange(0.1, 1.0, 0.025), np.arange(1.0, 4.0, 0.05), np.arange(4.0, 10.0001, 0.1)]
)
"""The arrivals' goal distances (m): finest near the goal, where the position phase bends most."""

BEARING_NODES = 49
"""The arrivals' bearings of the goal, from straight ahead (0) to straight behind (pi)."""

TURN_NODES = 316
"""The turns' final yaw errors, from 0 to pi (0.01 rad apart)."""

SPIN_NODES = 41
"""The turns' arrival spins, from ``-MAX_ANGULAR`` to ``MAX_ANGULAR`` (0.05 rad/s apart)."""

CACHE_VARIABLE = "FLEET_ETA_CACHE"
"""Environment variable naming the folder the tables are kept in between processes (``off``: keep
none); by default ``$XDG_CACHE_HOME/gp2-fleet`` (``~/.cache/gp2-fleet``)."""

COMPACT_TICKS = 16
"""Ticks between two removals of the lanes that are done."""

REST_TICKS = 40
"""Control periods of zero command after success before the rest pose is read (the limits need
about 20 to stop the wheels)."""


_FIELDS = ("x", "y", "yaw", "true_yaw", "cv", "cw", "v", "w")


@dataclass
class Lanes:
    """Many robots' rollout states (:class:`fleet.core.eta._State`, one lane per array element).

    All lanes share the physics step's schedule (``step_offset_us``): they start together.
    """

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    true_yaw: np.ndarray
    cv: np.ndarray
    cw: np.ndarray
    v: np.ndarray
    w: np.ndarray
    step_offset_us: int = 0

    @classmethod
    def at_rest(cls, n: int) -> Lanes:
        """``n`` robots at rest at the origin, heading +x.

        Args:
            n: Lanes.

        Returns:
            The lanes.
        """
        return cls(*(np.zeros(n) for _ in range(8)))

    @classmethod
    def of(cls, states: Sequence[_State]) -> Lanes:
        """One lane per scalar rollout state (all of one physics-step schedule, the first's).

        Args:
            states: The states.

        Returns:
            The lanes.
        """
        return cls(*(np.array([getattr(s, k) for s in states]) for k in _FIELDS),
                   states[0].step_offset_us)  # fmt: skip

    def take(self, keep: np.ndarray) -> None:
        """Keep only the lanes ``keep`` (a boolean mask or indices), in place.

        Args:
            keep: The lanes to keep.
        """
        for name in _FIELDS:
            setattr(self, name, getattr(self, name)[keep])


def _towards(
    current: np.ndarray, target: np.ndarray | float, step: float, limit: float
) -> np.ndarray:
    """:func:`fleet.core.eta._towards` per lane."""
    return np.clip(current + np.clip(target - current, -step, step), -limit, limit)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """:func:`group_gp2.controller.wrap_angle` per lane."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def tick_lanes(s: Lanes, cmd_v: np.ndarray, cmd_w: np.ndarray, r: _Rates) -> None:
    """One control period of every lane, the same arithmetic as :func:`fleet.core.eta._tick`.

    Args:
        s: The lanes, advanced in place.
        cmd_v: Commanded linear velocity per lane.
        cmd_w: Commanded angular velocity per lane.
        r: The rollout's fixed numbers.
    """
    x, y, yaw, true_yaw, cv, cw, v, w = s.x, s.y, s.yaw, s.true_yaw, s.cv, s.cw, s.v, s.w
    offset, dt, alpha = s.step_offset_us, r.dt, r.alpha
    for i in range(r.updates):
        target_v, target_w = (cmd_v, cmd_w) if i < r.fresh else (0.0, 0.0)
        half = 0.5 * w * dt
        curved = np.abs(half) > 1e-9
        sinc = np.where(curved, np.sin(half) / np.where(curved, half, 1.0), 1.0 - half * half / 6.0)
        chord = v * dt * sinc
        heading = yaw + half
        x = x + chord * np.cos(heading)
        y = y + chord * np.sin(heading)
        yaw = heading + half
        if r.yaw_gain:
            innovation = true_yaw - yaw
            yaw = yaw + r.yaw_gain * (innovation - math.tau * np.round(innovation / math.tau))
        if offset == 0:
            new_v, new_w = v + alpha * (cv - v), w + alpha * (cw - w)
            true_yaw = true_yaw + r.half_step * (w + new_w)
            v, w = new_v, new_w
            offset = r.step_us
        cv, cw = _towards(cv, target_v, r.dv, r.v_lim), _towards(cw, target_w, r.dw, r.w_lim)
        while offset < r.update_us:
            new_v, new_w = v + alpha * (cv - v), w + alpha * (cw - w)
            true_yaw = true_yaw + r.half_step * (w + new_w)
            v, w = new_v, new_w
            offset += r.step_us
        offset -= r.update_us
    s.x, s.y, s.yaw, s.true_yaw, s.cv, s.cw, s.v, s.w = x, y, yaw, true_yaw, cv, cw, v, w
    s.step_offset_us = offset


def _position_command(
    dx: np.ndarray, dy: np.ndarray, yaw: np.ndarray, gains: Gains
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`group_gp2.controller.position_command` per lane: ``(v, w)``."""
    v = np.minimum(gains.k_rho * np.hypot(dx, dy), MAX_LINEAR)
    return v, np.clip(gains.k_alpha * _wrap(np.arctan2(dy, dx) - yaw), -MAX_ANGULAR, MAX_ANGULAR)


def roll_arrivals(
    distances: np.ndarray, bearings: np.ndarray, gains: Gains, rates: _Rates, time_limit_s: float
) -> np.ndarray:
    """Roll out the position phase from rest for every goal distance and bearing at once.

    Args:
        distances: Goal distances (m, beyond the goal tolerance).
        bearings: Goal bearings from the robot's heading (rad).
        gains: Controller gains and tolerances.
        rates: The rollout's fixed numbers.
        time_limit_s: Simulated time after which a lane that has not arrived is given up.

    Returns:
        Shape ``(distances, bearings, 5)``: per goal the seconds to its first tick within the
        goal tolerance, the pose there in the start's frame (robot at the origin heading +x) and
        the limited angular command then; infinite seconds for a lane given up.
    """
    dist, bear = np.meshgrid(distances, bearings, indexing="ij")
    gx, gy = (dist * np.cos(bear)).ravel(), (dist * np.sin(bear)).ravel()
    out = np.full((gx.size, 5), math.inf)
    lanes, lane = Lanes.at_rest(gx.size), np.arange(gx.size)
    pending = np.ones(gx.size, dtype=bool)  # an arrived lane drives on until the next removal
    for tick in range(math.ceil(time_limit_s * CONTROL_RATE_HZ) + 1):
        dx, dy = gx - lanes.x, gy - lanes.y
        arrived = pending & (np.hypot(dx, dy) <= gains.goal_tolerance)
        columns = (lanes.x, lanes.y, lanes.yaw, lanes.cw)
        out[lane[arrived]] = np.stack(
            [np.full(arrived.sum(), tick / CONTROL_RATE_HZ), *(c[arrived] for c in columns)], axis=1
        )
        pending &= ~arrived
        if tick % COMPACT_TICKS == 0 or not pending.any():
            lanes.take(pending)
            lane, gx, gy, dx, dy = (a[pending] for a in (lane, gx, gy, dx, dy))
            pending = pending[pending]
            if not lane.size:
                break
        tick_lanes(lanes, *_position_command(dx, dy, lanes.yaw, gains), rates)
    return out.reshape(len(distances), len(bearings), 5)


def roll_turns(
    errors: np.ndarray, spins: np.ndarray, arrival: _State, gains: Gains, rates: _Rates
) -> np.ndarray:
    """Roll out the rest of a goal from an arrival, for every final yaw error and spin at once.

    Each lane starts in the state of ``arrival`` (the canonical arrival, the goal at the
    origin) with its limited and servo angular velocity set to the spin, and the goal's
    final heading the arrival's heading plus the error; it runs the controller (both phases,
    the hysteresis included) to success, then :data:`REST_TICKS` of zero command.

    Args:
        errors: Final heading minus arrival heading (rad).
        spins: Angular velocities at the arrival (rad/s).
        arrival: The arrival state.
        gains: Controller gains and tolerances.
        rates: The rollout's fixed numbers.

    Returns:
        Shape ``(errors, spins, 4)``: seconds from the arrival tick to success, and the rest
        pose in the arrival's frame (the arrival at the origin heading +x), its yaw less the
        final heading (wrapped); infinite seconds for a lane that did not succeed within 600 s.
    """
    err, spin = np.meshgrid(errors, spins, indexing="ij")
    n = err.size
    lanes = Lanes.of([arrival] * n)
    lanes.cw, lanes.w = spin.ravel().copy(), spin.ravel().copy()
    x0, y0, yaw0 = arrival.x, arrival.y, arrival.yaw
    goal_yaw = yaw0 + err.ravel()
    out = np.full((n, 4), math.inf)
    lane = np.arange(n)
    success = np.full(n, -1)  # the tick of success, -1 before it
    pending = np.ones(n, dtype=bool)  # a lane at rest stands on until the next removal
    orienting = np.zeros(n, dtype=bool)
    tol, hysteresis = gains.goal_tolerance, gains.goal_tolerance * (1.0 + POSITION_HYSTERESIS)
    c, s = math.cos(yaw0), math.sin(yaw0)
    for tick in range(math.ceil(600.0 * CONTROL_RATE_HZ) + REST_TICKS):
        dx, dy = -lanes.x, -lanes.y
        rho, yaw_error = np.hypot(dx, dy), _wrap(goal_yaw - lanes.yaw)
        aligned = np.abs(yaw_error) < gains.yaw_tolerance
        success = np.where((success < 0) & (rho <= tol) & aligned, tick, success)
        rested = pending & (success >= 0) & (tick - success == REST_TICKS)
        ex, ey = lanes.x[rested] - x0, lanes.y[rested] - y0
        out[lane[rested]] = np.stack(
            [success[rested] / CONTROL_RATE_HZ, ex * c + ey * s, -ex * s + ey * c,
             np.remainder(lanes.yaw[rested] - goal_yaw[rested] + math.pi, math.tau) - math.pi],
            axis=1,
        )  # fmt: skip
        pending &= ~rested
        if tick % COMPACT_TICKS == 0 or not pending.any():
            lanes.take(pending)
            lane, goal_yaw, success, orienting, dx, dy, rho, yaw_error, aligned = (
                a[pending] for a in (lane, goal_yaw, success, orienting, dx, dy, rho, yaw_error,
                                     aligned)
            )  # fmt: skip
            pending = pending[pending]
            if not lane.size:
                break
        orienting = (rho <= tol) | (orienting & ~((rho > hysteresis) | aligned))
        v, w = _position_command(dx, dy, lanes.yaw, gains)
        turn = np.clip(gains.k_yaw * yaw_error, -MAX_ANGULAR, MAX_ANGULAR)
        moving = success < 0
        tick_lanes(lanes, np.where(orienting | ~moving, 0.0, v) * moving,
                   np.where(orienting, turn, w) * moving, rates)  # fmt: skip
    return out.reshape(len(errors), len(spins), 4)


def _bilinear(grid: list, i: int, fi: float, j: int, fj: float) -> list[float]:
    """Interpolate the rows of ``grid[i:i+2][j:j+2]`` (each a list of floats) bilinearly."""
    a, b = grid[i][j], grid[i][j + 1]
    c, d = grid[i + 1][j], grid[i + 1][j + 1]
    wa, wb, wc, wd = (1 - fi) * (1 - fj), (1 - fi) * fj, fi * (1 - fj), fi * fj
    return [wa * p + wb * q + wc * r + wd * t for p, q, r, t in zip(a, b, c, d, strict=True)]


class ShortHops:
    """The tables of arrivals and turns, and goals predicted from them.

    One instance per gains, limits and model (those of its :class:`~fleet.core.eta.LongGoals`);
    the tables are read from the disk cache (:func:`cache_folder`; a file named by a digest of
    the parameters and of the code that computes them) or rolled out on first use (about 1.6 s
    of CPU) and stored there, or by :meth:`warm`. Not thread-safe (the dispatcher is one
    thread).

    Attributes:
        long_goals: The gains, limits, model and canonical arrival of the predictions.
        distances: The arrivals' distance nodes (m).
    """

    def __init__(self, long_goals: LongGoals) -> None:
        """Keep the parameters; roll nothing out yet.

        Args:
            long_goals: The shortcut whose gains, limits, model and canonical arrival are used.
        """
        self.long_goals = long_goals
        self.distances = DISTANCE_NODES_M[DISTANCE_NODES_M > long_goals.gains.goal_tolerance]
        self._nodes = self.distances.tolist()
        self._arrivals: list | None = None
        self._turns: list | None = None

    def warm(self) -> None:
        """Roll both tables out now, not in a first prediction."""
        self._tables()

    def _tables(self) -> tuple[list, list]:
        """The arrivals and the turns as nested lists (from the disk cache, else rolled out)."""
        if self._arrivals is None or self._turns is None:
            path = self._cache_path()
            arrivals, turns = _load(path) or self._roll_out(path)
            self._arrivals, self._turns = arrivals.tolist(), turns.tolist()
        return self._arrivals, self._turns

    def _roll_out(self, path: Path | None) -> tuple[np.ndarray, np.ndarray]:
        """Roll both tables out (about 1.6 s of CPU) and store them at ``path`` (None: nowhere)."""
        lg = self.long_goals
        limit = default_time_limit((0.0, 0.0, 0.0), (self._nodes[-1], 0.0, 0.0), lg.limits)
        bearings = np.linspace(0.0, math.pi, BEARING_NODES)
        arrivals = roll_arrivals(self.distances, bearings, lg.gains, lg.rates, limit)
        arrival = lg.arrival
        if arrival is None:  # gains that never arrive: every prediction falls back
            turns = np.full((TURN_NODES, SPIN_NODES, 4), math.inf)
        else:
            errors = np.linspace(0.0, (TURN_NODES - 1) * 0.01, TURN_NODES)
            spins = np.linspace(-MAX_ANGULAR, MAX_ANGULAR, SPIN_NODES)
            turns = roll_turns(errors, spins, arrival, lg.gains, lg.rates)
        _store(path, arrivals, turns)
        return arrivals, turns

    def _cache_path(self) -> Path | None:
        """The tables' file in the disk cache, named by everything they depend on (or None)."""
        folder = cache_folder()
        if folder is None:
            return None
        lg = self.long_goals
        key = {
            "gains": lg.gains.as_dict(),
            "limits": dataclasses.asdict(lg.limits),
            "rates": lg.rates._asdict(),
            "distances": self._nodes,
            "nodes": [BEARING_NODES, TURN_NODES, SPIN_NODES, REST_TICKS],
            "code": _code_digest(),
        }
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]
        return folder / f"eta_hops-{digest}.npz"

    def predict(self, pose: Pose, goal: Goal) -> Shortcut | None:
        """Seconds and rest pose of a goal from rest at ``pose``, from the tables.

        Args:
            pose: ``(x, y, yaw)`` of the robot at rest (odom frame), finite.
            goal: ``(x, y, final_heading)``, finite.

        Returns:
            The prediction, or None where the tables do not answer: the robot within the goal
            tolerance already (only a turn is left), a goal beyond the farthest node, or a node
            that did not succeed.
        """
        x0, y0, yaw0 = pose
        dx, dy = goal[0] - x0, goal[1] - y0
        distance = math.hypot(dx, dy)
        nodes = self._nodes
        if not nodes[0] <= distance <= nodes[-1]:
            return None
        arrivals, turns = self._tables()
        bearing = math.remainder(math.atan2(dy, dx) - yaw0, math.tau)
        side = 1.0 if bearing >= 0.0 else -1.0  # the arrivals are of goals to the left: mirror
        i = min(bisect.bisect_right(nodes, distance) - 1, len(nodes) - 2)
        u = abs(bearing) / math.pi * (BEARING_NODES - 1)
        j = min(math.floor(u), BEARING_NODES - 2)
        t, ax, ay, ayaw, spin = _bilinear(
            arrivals, i, (distance - nodes[i]) / (nodes[i + 1] - nodes[i]), j, u - j
        )
        ay, ayaw, spin = side * ay, side * ayaw, side * spin
        error = math.remainder(goal[2] - (yaw0 + ayaw), math.tau)
        turn_side = 1.0 if error >= 0.0 else -1.0  # the turns are of left turns: mirror
        u = abs(error) / 0.01
        k = min(math.floor(u), TURN_NODES - 2)
        s = (turn_side * spin + MAX_ANGULAR) / (2.0 * MAX_ANGULAR) * (SPIN_NODES - 1)
        m = min(max(math.floor(s), 0), SPIN_NODES - 2)
        turn_s, rx, ry, ryaw = _bilinear(turns, k, u - k, m, min(max(s - m, 0.0), 1.0))
        if not math.isfinite(t + turn_s):
            return None
        c, sn = math.cos(yaw0), math.sin(yaw0)
        arrival_x, arrival_y = x0 + ax * c - ay * sn, y0 + ax * sn + ay * c
        heading = yaw0 + ayaw
        ry *= turn_side
        c, sn = math.cos(heading), math.sin(heading)
        rest = (
            arrival_x + rx * c - ry * sn,
            arrival_y + rx * sn + ry * c,
            math.remainder(heading + error + turn_side * ryaw, math.tau),
        )
        return Shortcut(t + turn_s, rest)


def cache_folder() -> Path | None:
    """Where the tables are kept between processes (:data:`CACHE_VARIABLE`, else the user's cache).

    Returns:
        The folder, or None when :data:`CACHE_VARIABLE` is ``off``.
    """
    chosen = os.environ.get(CACHE_VARIABLE)
    if chosen == "off":
        return None
    if chosen:
        return Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gp2-fleet"


@functools.cache
def _code_digest() -> str:
    """A digest of the source files the tables are computed by (a change rolls them out anew)."""
    digest = hashlib.sha256()
    for source in (controller.__file__, eta_module.__file__, __file__):
        digest.update(Path(source).read_bytes())
    return digest.hexdigest()


def _load(path: Path | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The tables of a cache file, or None (no file, an unreadable one, or the wrong shapes)."""
    if path is None:
        return None
    try:
        with np.load(path) as data:
            arrivals, turns = data["arrivals"], data["turns"]
    except (OSError, KeyError, ValueError):
        return None
    if arrivals.ndim != 3 or arrivals.shape[1:] != (BEARING_NODES, 5):
        return None
    if turns.shape != (TURN_NODES, SPIN_NODES, 4):
        return None
    return arrivals, turns


def _store(path: Path | None, arrivals: np.ndarray, turns: np.ndarray) -> None:
    """Write the tables to the cache atomically (a reader sees no file or a whole one).

    A folder that cannot be written only costs the next process the roll-out.
    """
    if path is None:
        return
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, arrivals=arrivals, turns=turns)
        os.replace(tmp, path)
    except OSError:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


@functools.cache
def default_short_hops() -> ShortHops:
    """The :class:`ShortHops` of :func:`fleet.core.eta.default_long_goals`, one per process.

    Returns:
        The shared instance (rolled out on first use).
    """
    return ShortHops(default_long_goals())
