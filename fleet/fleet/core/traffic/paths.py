"""Predicted paths of goals for the traffic rules (ROS-free).

:func:`predicted_path` rolls out the GP2 controller (:func:`fleet.core.eta.predict`) and keeps the
positions of its per-tick samples: the controller turns in place, drives (not exactly straight:
its heading correction bends the path by up to about 2 % of the distance) and turns to the final
heading. :func:`straight_path` is the segment from the pose to the goal (a cheap stand-in).
Both end on the goal itself, where the dispatcher parks a robot that reached it.

A goal (nearly) behind the robot is a knife edge: the controller drives and turns at once
(``v = 0.5``, ``w = +-1``: an arc of radius 0.5 m), and which way it turns is the sign of the
heading error near +-pi, decided by odometry noise and by where within the tolerances the robot
stopped after its previous goal (the dispatcher starts the prediction from that goal's pose). When
the heading error is within :func:`behind_margin` of pi, :func:`predicted_path` returns both arcs:
the rollout from the pose, a row of NaN (:data:`BRANCH`), then the rollout that turns the other way
(:func:`fleet.core.traffic.footprint.swept` sweeps both; the reservations hold the second until the
goal ends).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from fleet.core.eta import predict
from group_gp2.controller import Gains, normalize_heading, wrap_angle

__all__ = ["BRANCH", "behind_margin", "predicted_path", "straight_path"]

#: The row that separates the alternative branch of a predicted path (both coordinates NaN).
BRANCH = (math.nan, math.nan)


class _Goal:
    """Anything with ``x``, ``y`` and ``final_heading`` (a task or a mission goal)."""

    x: float
    y: float
    final_heading: float


@lru_cache(maxsize=4096)
def _rollout(pose: tuple[float, float, float], goal: tuple[float, float, float]) -> np.ndarray:
    """Positions of the controller rollout from ``pose`` to ``goal`` (cached, read-only)."""
    p = predict(pose, goal)
    pts = np.array([pose[:2], *((s.x, s.y) for s in p.samples), goal[:2]], dtype=float)
    pts.setflags(write=False)
    return pts


def behind_margin(distance: float, gains: Gains | None = None) -> float:
    """How far (rad) from pi a heading error leaves the controller's turn direction open.

    The pose a prediction starts from may be off the robot's by up to the goal tolerance (the
    dispatcher starts from the previous goal's pose) and its yaw by up to the yaw tolerance: the
    bearing to a goal ``distance`` away is then uncertain by ``asin(goal_tolerance / distance)``,
    the heading by ``yaw_tolerance``.

    Args:
        distance: Distance (m) from the pose to the goal.
        gains: The controller's tolerances (default :class:`group_gp2.controller.Gains`).

    Returns:
        The margin (rad); pi when the goal lies within the goal tolerance.
    """
    g = gains or Gains()
    if distance <= g.goal_tolerance:
        return math.pi
    return g.yaw_tolerance + math.asin(g.goal_tolerance / distance)


@lru_cache(maxsize=4096)
def _paths(pose: tuple[float, float, float], goal: tuple[float, float, float]) -> np.ndarray:
    """The rollout from ``pose``, and the one turning the other way when the goal is behind."""
    main = _rollout(pose, goal)
    dx, dy = goal[0] - pose[0], goal[1] - pose[1]
    bearing = math.atan2(dy, dx)
    alpha = wrap_angle(bearing - pose[2])  # as the controller does
    if abs(alpha) < math.pi - behind_margin(math.hypot(dx, dy)):
        return main
    # The same arc mirrored: a heading error just past pi on the other side.
    other = -math.copysign(math.pi - 1e-3, alpha if alpha != 0.0 else 1.0)
    alt = _rollout((pose[0], pose[1], round(normalize_heading(bearing - other), 6)), goal)
    pts = np.vstack([main, [BRANCH], alt])
    pts.setflags(write=False)
    return pts


def predicted_path(pose: tuple[float, float, float], task: _Goal) -> np.ndarray:
    """The positions the GP2 controller is predicted to drive through.

    Args:
        pose: ``(x, y, yaw)`` the goal starts from.
        task: The goal (``x``, ``y``, ``final_heading``).

    Returns:
        ``(n, 2)`` positions: the pose, one per control tick, the goal; for a goal within
        :func:`behind_margin` of straight behind, then a :data:`BRANCH` row and the positions of
        the arc that turns the other way (pose first, goal last).
    """
    key = tuple(round(float(v), 4) for v in pose)
    goal = (round(task.x, 4), round(task.y, 4), round(task.final_heading, 4))
    return _paths(key, goal)  # type: ignore[arg-type]


def straight_path(pose: tuple[float, float, float], task: _Goal) -> np.ndarray:
    """The segment from the pose to the goal.

    Args:
        pose: ``(x, y, yaw)`` the goal starts from.
        task: The goal (``x``, ``y``).

    Returns:
        ``(2, 2)`` positions.
    """
    return np.array([pose[:2], (task.x, task.y)], dtype=float)
