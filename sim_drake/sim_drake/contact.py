"""Contact between robots' body footprints: vectorised over every pair (numpy only, ROS-free).

Each robot's footprint is the ROSbot body box of DESIGN §3 (0.197 m long along the robot's x,
0.150 m wide), centred on its planar pose and turned by its yaw. :func:`detect` checks every pair
of an (N, 3) pose array at once:

1. Broad phase on the centre distance d: two boxes can only touch when d <= 2 R (R = the box's half
   diagonal, 0.1227 m). Pairs with d <= 2 R + ``margin`` are "near" and measured exactly below;
   for every other pair d - 2 R is kept only as a lower bound of its clearance.
2. Separating-axis test on the four edge normals (two per box). For two convex polygons in the
   plane the smallest overlap of their projections over the edge normals is the exact penetration
   depth (the shortest translation that separates them), and that axis is the contact normal.
3. For separated near pairs the clearance is the exact distance between the boxes: the smallest
   vertex-to-edge distance in either direction (exact for disjoint convex polygons).

What is exact and what is a bound:

- exact (to rounding): whether two footprints overlap, the penetration depth, the contact normal,
  and the clearance of near pairs (gap > 0 when apart, 0 when touching, -penetration when
  overlapping);
- a bound: the clearance of far pairs (d - 2 R <= their true gap, at most 2 R - 0.150 m = 0.095 m
  low), so a minimum clearance over all pairs is exact whenever some pair is near and a lower bound
  otherwise (:attr:`Contacts.min_clearance`, :attr:`Contacts.min_exact`);
- an estimate: the contact point, the centre of the overlap of the two boxes' projections on the
  contact normal and on its perpendicular (the centre of the intersection for boxes with parallel
  edges, e.g. a head-on or side-by-side contact; inside that overlap's bounding box otherwise).

Cost (``benchmarks/bench_sim.py --contact``): the broad phase alone when no two robots are
within 2 R + ``margin`` of each other (tens of microseconds for 20-100 robots); the narrow phase,
a fixed few hundred microseconds of numpy call overhead, only while some are.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sim_drake.rosbot import RosbotGeometry

#: Default broad-phase margin (m): pairs whose boxes' circumscribed circles are at most this far
#: apart get an exact clearance. Small on purpose: the narrow phase costs ~0.3 ms per call on the
#: 2-core machine (numpy's per-call overhead), the broad phase ~15 us for 20 robots.
NEAR_MARGIN = 0.05


@dataclass(frozen=True)
class Footprint:
    """A robot's body box in the plane.

    Attributes:
        length: Extent along the robot's x axis (forward) in m.
        width: Extent along the robot's y axis (left) in m.
    """

    length: float
    width: float

    @classmethod
    def from_geometry(cls, geometry: RosbotGeometry | None = None) -> Footprint:
        """The footprint of the ROSbot body box (DESIGN §3: 0.197 x 0.150 m).

        Args:
            geometry: The robot's geometry; None uses the ROSbot's.

        Returns:
            The footprint.
        """
        size = (geometry or RosbotGeometry()).body_size
        return cls(length=float(size[0]), width=float(size[1]))

    @property
    def half_diagonal(self) -> float:
        """Radius R in m of the circle around the box (the broad phase's bound)."""
        return 0.5 * float(np.hypot(self.length, self.width))


@dataclass(frozen=True)
class Contacts:
    """The result of :func:`detect` for one set of poses.

    The near pairs are listed in the order of ``np.triu_indices`` (first < second).

    Attributes:
        first: Index of the first robot of each near pair, shape (M,).
        second: Index of the second robot of each near pair, shape (M,), first < second.
        clearance: Exact gap between the two footprints in m, shape (M,): > 0 apart, 0 touching,
            -penetration overlapping.
        penetration: Penetration depth in m, shape (M,), 0 where the footprints do not overlap.
        normal: Unit contact normal pointing from first to second, shape (M, 2).
        point: Contact point in the world frame (m), shape (M, 2); meaningful where in contact.
        far_bound: Lower bound of the clearance of every pair that is not near (m); +inf when every
            pair is near (or there are fewer than two robots).
        far_pair: The pair (first, second) of ``far_bound``, (-1, -1) when there is none.
    """

    first: np.ndarray
    second: np.ndarray
    clearance: np.ndarray
    penetration: np.ndarray
    normal: np.ndarray
    point: np.ndarray
    far_bound: float
    far_pair: tuple[int, int]

    @property
    def in_contact(self) -> np.ndarray:
        """Boolean mask over the near pairs: the footprints touch or overlap (clearance <= 0)."""
        return self.clearance <= 0.0

    @property
    def min_clearance(self) -> tuple[float, int, int]:
        """Smallest clearance over all pairs and its pair.

        Returns:
            (clearance in m, first, second); (+inf, -1, -1) with fewer than two robots.
        """
        if len(self.clearance):
            k = int(np.argmin(self.clearance))
            if self.clearance[k] <= self.far_bound:
                return float(self.clearance[k]), int(self.first[k]), int(self.second[k])
        return self.far_bound, *self.far_pair

    @property
    def min_exact(self) -> bool:
        """Whether :attr:`min_clearance` is exact (a near pair) rather than a lower bound."""
        return bool(len(self.clearance)) and float(np.min(self.clearance)) <= self.far_bound


def _axes(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit x and y axes of boxes turned by ``yaw``, each of shape (..., 2)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c, s], axis=-1), np.stack([-s, c], axis=-1)


def corners(poses: np.ndarray, footprint: Footprint) -> np.ndarray:
    """The four corners of every footprint, counter-clockwise, in the world frame.

    Args:
        poses: (x, y, yaw) per robot, shape (N, 3).
        footprint: The body box.

    Returns:
        Corners in m, shape (N, 4, 2).
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    ax, ay = _axes(poses[:, 2])
    hx, hy = 0.5 * footprint.length, 0.5 * footprint.width
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    offsets = signs[None, :, 0:1] * hx * ax[:, None, :] + signs[None, :, 1:2] * hy * ay[:, None, :]
    return poses[:, None, 0:2] + offsets


def _radius(ax: np.ndarray, ay: np.ndarray, axis: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """Half extent of boxes with axes (ax, ay) projected on ``axis`` (all shape (..., 2))."""
    return hx * np.abs(np.sum(ax * axis, -1)) + hy * np.abs(np.sum(ay * axis, -1))


def _polygon_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between disjoint convex quadrilaterals: the least vertex-to-edge distance.

    Args:
        a: Corners of the first boxes, shape (M, 4, 2).
        b: Corners of the second boxes, shape (M, 4, 2).

    Returns:
        The distances in m, shape (M,).
    """

    def vertex_to_edges(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
        """Least distance from each of ``points`` (M, 4, 2) to the edges of ``poly`` (M, 4, 2)."""
        start = poly[:, None, :, :]  # (M, 1, 4 edges, 2)
        edge = np.roll(poly, -1, axis=1)[:, None, :, :] - start
        rel = points[:, :, None, :] - start  # (M, 4 points, 4 edges, 2)
        t = np.clip(np.sum(rel * edge, -1) / np.sum(edge * edge, -1), 0.0, 1.0)
        gap = rel - t[..., None] * edge
        return np.sqrt(np.min(np.sum(gap * gap, -1), axis=(1, 2)))

    return np.minimum(vertex_to_edges(a, b), vertex_to_edges(b, a))


def measure_pairs(
    first: np.ndarray, second: np.ndarray, footprint: Footprint
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact clearance, penetration, normal and contact point of given pairs of poses.

    Args:
        first: (x, y, yaw) of the first robot of each pair, shape (M, 3).
        second: (x, y, yaw) of the second robot of each pair, shape (M, 3).
        footprint: The body box of every robot.

    Returns:
        clearance (M,) in m (> 0 apart, -penetration overlapping), penetration (M,) in m (>= 0),
        unit normal from first to second (M, 2), contact point estimate in the world frame (M, 2).
    """
    first = np.asarray(first, dtype=float).reshape(-1, 3)
    second = np.asarray(second, dtype=float).reshape(-1, 3)
    m = len(first)
    hx, hy = 0.5 * footprint.length, 0.5 * footprint.width
    ax_a, ay_a = _axes(first[:, 2])
    ax_b, ay_b = _axes(second[:, 2])
    centre_gap = second[:, 0:2] - first[:, 0:2]
    axes = np.stack([ax_a, ay_a, ax_b, ay_b], axis=1)  # (M, 4 axes, 2)
    ra = _radius(ax_a[:, None], ay_a[:, None], axes, hx, hy)
    rb = _radius(ax_b[:, None], ay_b[:, None], axes, hx, hy)
    along = np.sum(centre_gap[:, None, :] * axes, -1)  # (M, 4)
    # Separating-axis test: the least projection overlap is the penetration depth (< 0: apart).
    overlap = ra + rb - np.abs(along)
    best = np.argmin(overlap, axis=1)
    rows = np.arange(m)
    depth = overlap[rows, best]
    sign = np.where(along[rows, best] < 0.0, -1.0, 1.0)
    normal = axes[rows, best] * sign[:, None]
    clearance = -depth
    apart = depth < 0.0
    if apart.any():
        clearance[apart] = _polygon_distance(
            corners(first[apart], footprint), corners(second[apart], footprint)
        )
    # Contact point: centre of the overlap of the projections on the normal and its perpendicular.
    tangent = np.stack([-normal[:, 1], normal[:, 0]], axis=1)
    point = np.zeros((m, 2))
    for direction in (normal, tangent):
        ca = np.sum(first[:, 0:2] * direction, -1)
        cb = np.sum(second[:, 0:2] * direction, -1)
        ra_d = _radius(ax_a, ay_a, direction, hx, hy)
        rb_d = _radius(ax_b, ay_b, direction, hx, hy)
        low = np.maximum(ca - ra_d, cb - rb_d)
        high = np.minimum(ca + ra_d, cb + rb_d)
        point += (0.5 * (low + high))[:, None] * direction
    return clearance, np.maximum(depth, 0.0), normal, point


@lru_cache(maxsize=8)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i < j) of n robots, in ``np.triu_indices`` order (cached per n)."""
    return np.triu_indices(n, k=1)


def centre_bounds(poses: np.ndarray, footprint: Footprint) -> tuple[np.ndarray, ...]:
    """The broad phase: every pair and the lower bound d - 2 R of its clearance.

    Args:
        poses: (x, y, yaw) per robot, shape (N, 3).
        footprint: The body box of every robot.

    Returns:
        first (P,), second (P,) and the bound in m (P,) for the P = N (N - 1) / 2 pairs; a bound
        > 0 proves the pair apart.
    """
    i, j = _pairs(len(poses))
    x, y = np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1])
    return i, j, np.hypot(x[j] - x[i], y[j] - y[i]) - 2.0 * footprint.half_diagonal


def detect(
    poses: np.ndarray, footprint: Footprint | None = None, margin: float = NEAR_MARGIN
) -> Contacts:
    """Check every pair of robots for contact and measure their clearance (see the module doc).

    Args:
        poses: (x, y, yaw) per robot in the world frame (m, rad), shape (N, 3).
        footprint: The body box of every robot; None uses the ROSbot's.
        margin: Broad-phase margin (m, >= 0): pairs whose circumscribed circles are at most this
            far apart are measured exactly; the others only get the lower bound ``far_bound``.

    Returns:
        The near pairs' contact data and the far pairs' bound.
    """
    footprint = footprint or Footprint.from_geometry()
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    i, j, bound = centre_bounds(poses, footprint)
    near = bound <= margin
    far_bound, far_pair = float("inf"), (-1, -1)
    if not near.all():
        far_k = np.flatnonzero(~near)
        k = far_k[np.argmin(bound[far_k])]
        far_bound, far_pair = float(bound[k]), (int(i[k]), int(j[k]))
    i, j = i[near], j[near]
    if not len(i):
        empty = np.zeros(0)
        return Contacts(i, j, empty, empty, np.zeros((0, 2)), np.zeros((0, 2)), far_bound, far_pair)
    clearance, penetration, normal, point = measure_pairs(poses[i], poses[j], footprint)
    return Contacts(
        first=i,
        second=j,
        clearance=clearance,
        penetration=penetration,
        normal=normal,
        point=point,
        far_bound=far_bound,
        far_pair=far_pair,
    )
