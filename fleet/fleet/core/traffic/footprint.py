"""Footprint and swept space of a robot, as sampled discs (ROS-free, numpy).

The ROSbot's body box (0.197 m x 0.150 m, ``sim_drake.rosbot.RosbotGeometry.body_size``) is
stood in for by the circle of its half diagonal (0.124 m) plus a margin: a circle does not
change with the heading, so the turns in place of the GP2 controller sweep nothing and the space
a path sweeps is the union of the footprint at every point of the path. A :class:`Space` keeps
that union as discs centred on the path, resampled so that neighbours are at most ``step``
apart; each disc's radius is ``sqrt(R**2 + (step / 2)**2)`` so that the discs cover the whole
tube of radius ``R`` around the path (conservative by at most ``step**2 / (8 R)``).

A predicted path may have an alternative branch after a row of NaN (the other way round a goal
straight behind, :func:`fleet.core.traffic.paths.predicted_path`): its discs come last and
:attr:`Space.keep` counts them (the reservations never release them behind the robot).

Two spaces overlap when some pair of disc centres is closer than the sum of their radii: a
bounding-box test first, then one vectorised distance matrix.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BODY_SIZE",
    "DEFAULT_MARGIN",
    "Space",
    "body_radius",
    "disc",
    "resample",
    "swept",
]

#: The ROSbot body box (length x, width y) in m (``RosbotGeometry.body_size`` of sim_drake).
BODY_SIZE = (0.197, 0.150)
#: Default clearance (m) added around the body.
DEFAULT_MARGIN = 0.10


def body_radius(margin: float = DEFAULT_MARGIN, body: tuple[float, float] = BODY_SIZE) -> float:
    """Radius of the circular footprint: the body box's half diagonal plus ``margin``.

    Args:
        margin: Clearance (m) around the body, >= 0.
        body: Body box (length, width) in m.

    Returns:
        The radius (m).

    Raises:
        ValueError: A negative or non-finite margin or body size.
    """
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"footprint margin must be >= 0 m and finite, got {margin!r}")
    if not all(math.isfinite(b) and b > 0.0 for b in body):
        raise ValueError(f"body size must be positive and finite, got {body!r}")
    return 0.5 * math.hypot(*body) + margin


@dataclass(frozen=True, eq=False)
class Space:
    """Space held or wanted by one robot: discs of one radius along a path.

    Attributes:
        points: Disc centres, shape ``(n, 2)`` (n >= 1), in path order.
        radius: Radius of every disc (m).
        box: Bounding box of the discs ``(x_min, y_min, x_max, y_max)`` (plain floats: the
            first, cheapest test of :meth:`overlaps`).
        keep: How many of the last discs are an alternative branch of the path (held until
            the goal ends, never released behind the robot); 0 for a single path.
    """

    points: np.ndarray
    radius: float
    box: tuple[float, float, float, float]
    keep: int = 0

    @classmethod
    def of(cls, points: np.ndarray, radius: float, keep: int = 0) -> Space:
        """A space of discs (bounding box computed here).

        Args:
            points: Disc centres ``(n, 2)``, n >= 1.
            radius: Disc radius (m).
            keep: Discs at the end that are an alternative branch (see the attribute).

        Returns:
            The space.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        (x0, y0), (x1, y1) = pts.min(axis=0).tolist(), pts.max(axis=0).tolist()
        return cls(pts, radius, (x0 - radius, y0 - radius, x1 + radius, y1 + radius), keep)

    def overlaps(self, other: Space) -> bool:
        """Whether any disc of this space overlaps any disc of ``other`` (touching is free).

        Args:
            other: The other space.

        Returns:
            True on overlap.
        """
        s, o = self.box, other.box
        if s[0] >= o[2] or s[1] >= o[3] or o[0] >= s[2] or o[1] >= s[3]:
            return False
        # Only the discs that reach into the other's bounding box can overlap it.
        a = _reaching(self.points, o, self.radius)
        if not len(a):
            return False
        b = _reaching(other.points, s, other.radius)
        if not len(b):
            return False
        d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)
        return bool(d2.min() < (self.radius + other.radius) ** 2)


def _reaching(points: np.ndarray, box: tuple[float, float, float, float], r: float) -> np.ndarray:
    """The disc centres of ``points`` (radius ``r``) whose disc reaches into ``box``."""
    x, y = points[:, 0], points[:, 1]
    return points[(x > box[0] - r) & (x < box[2] + r) & (y > box[1] - r) & (y < box[3] + r)]


def resample(points: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline ``points`` with neighbours at most ``step`` apart.

    Args:
        points: ``(n, 2)`` positions (repeated ones are dropped).
        step: Most distance (m) between neighbours.

    Returns:
        ``(m, 2)`` positions, evenly spaced along it, the first and last kept.
    """
    if len(points) < 2:
        return points
    seg = np.diff(points, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    keep = np.concatenate([[True], length > 1e-9])
    points = points[keep]
    if len(points) < 2:
        return points
    seg = np.diff(points, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    n = max(int(math.ceil(s[-1] / step)), 1)
    t = np.linspace(0.0, s[-1], n + 1)
    return np.column_stack([np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])])


def swept(
    path: Iterable[tuple[float, float]] | np.ndarray, radius: float, step: float | None = None
) -> Space:
    """The space a circular footprint of ``radius`` sweeps along ``path``.

    Args:
        path: ``(x, y)`` points in the order driven (at least one), e.g. the ``x, y`` of
            :func:`fleet.core.eta.predict` samples; a row of NaN starts an alternative branch (its
            discs are the space's last :attr:`Space.keep`).
        radius: Footprint radius (m).
        step: Most distance between neighbouring discs (default ``radius / 2``).

    Returns:
        The swept space (discs of radius ``sqrt(radius**2 + (step/2)**2)``).

    Raises:
        ValueError: An empty path, a non-finite point, or a non-positive radius or step.
    """
    pts = np.asarray(list(path) if not isinstance(path, np.ndarray) else path, dtype=float)
    pts = pts.reshape(-1, pts.shape[-1] if pts.ndim > 1 else 2)[:, :2]
    if not len(pts):
        raise ValueError("a swept space needs at least one path point")
    cut = np.isnan(pts).all(axis=1)
    if not np.isfinite(pts[~cut]).all():
        raise ValueError("path points must be finite (a row of NaN only between branches)")
    if not radius > 0.0:
        raise ValueError(f"footprint radius must be positive, got {radius!r}")
    step = radius / 2.0 if step is None else step
    if not step > 0.0:
        raise ValueError(f"step must be positive, got {step!r}")
    branches = np.split(pts, np.flatnonzero(cut))
    branches = [branches[0]] + [b[1:] for b in branches[1:]]
    if any(not len(b) for b in branches):
        raise ValueError("every branch of a path needs at least one point")
    main = resample(branches[0], step)
    alt = [resample(b, step) for b in branches[1:]]
    keep = sum(len(a) for a in alt)
    return Space.of(np.vstack([main, *alt]), math.hypot(radius, step / 2.0), keep)


def disc(x: float, y: float, radius: float) -> Space:
    """The footprint of a parked robot.

    Args:
        x: Centre x (m).
        y: Centre y (m).
        radius: Footprint radius (m).

    Returns:
        A one-disc space.
    """
    return Space.of(np.array([[x, y]]), radius)
