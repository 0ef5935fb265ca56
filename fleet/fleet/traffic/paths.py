"""Predicted paths of goals for the traffic rules (ROS-free).

:func:`predicted_path` rolls out the GP2 controller (:func:`fleet.eta.predict`) and keeps the
positions of its per-tick samples: the controller turns in place, drives (not exactly straight:
its heading correction bends the path by up to about 2 % of the distance) and turns to the final
heading. :func:`straight_path` is the segment from the pose to the goal (a cheap stand-in).
Both end on the goal itself, where the dispatcher parks a robot that reached it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from fleet.eta import predict

__all__ = ["predicted_path", "straight_path"]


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


def predicted_path(pose: tuple[float, float, float], task: _Goal) -> np.ndarray:
    """The positions the GP2 controller is predicted to drive through.

    Args:
        pose: ``(x, y, yaw)`` the goal starts from.
        task: The goal (``x``, ``y``, ``final_heading``).

    Returns:
        ``(n, 2)`` positions: the pose, one per control tick, the goal.
    """
    key = tuple(round(float(v), 4) for v in pose)
    goal = (round(task.x, 4), round(task.y, 4), round(task.final_heading, 4))
    return _rollout(key, goal)  # type: ignore[arg-type]


def straight_path(pose: tuple[float, float, float], task: _Goal) -> np.ndarray:
    """The segment from the pose to the goal.

    Args:
        pose: ``(x, y, yaw)`` the goal starts from.
        task: The goal (``x``, ``y``).

    Returns:
        ``(2, 2)`` positions.
    """
    return np.array([pose[:2], (task.x, task.y)], dtype=float)
