"""Critical sections of two robots' predicted paths (ROS-free, numpy, scipy).

A goal's predicted path (:func:`fleet.core.traffic.paths.predicted_path`, the controller rollout at
one sample per 50 ms control tick) becomes a :class:`Route`: *stations* at most ``step`` apart in
the order driven, each with the predicted time the robot gets there. For a goal (nearly) straight
behind, the rollout that turns the other way is kept beside it, tick for tick: station ``k`` is
then two positions (where the robot is after ``k`` ticks either way), and a footprint at the
station means a footprint at both.

Two routes *conflict* at stations ``(i, j)`` when footprints (circles of radius ``R``, margin
included) at station ``i`` of one and ``j`` of the other would overlap; the disc radius is widened
to ``hypot(R, step / 2)`` as in :func:`fleet.core.traffic.footprint.swept`, so a footprint between
two stations is covered. A *critical section* (:class:`Section`) is a connected region of the
conflict matrix, reduced to one interval of stations on each route; regions whose intervals
overlap on either route are merged, and so are regions in crossed order (first on one route, second
on the other), so that the sections of a pair are disjoint and in the same order on both routes.
Every conflicting pair of stations then lies inside one section's two intervals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["CONTROL_DT", "Route", "Section", "conflicts", "find_sections"]

#: Seconds between two rollout samples (the GP2 control period).
CONTROL_DT = 0.05


@dataclass(frozen=True, eq=False)
class Route:
    """Stations of one goal's predicted path.

    Attributes:
        points: ``(n, k, 2)`` positions: station, branch (k = 1; 2 for a goal behind; more for
            a robot that may stand anywhere on a stop zone), x/y.
        s: ``(n,)`` distance along the main branch from the start (m).
        t: ``(n,)`` predicted time from the goal's start (s).
        box: Bounding box ``(x_min, y_min, x_max, y_max)`` of every position.
    """

    points: np.ndarray
    s: np.ndarray
    t: np.ndarray
    box: tuple[float, float, float, float]

    @property
    def n(self) -> int:
        """Number of stations."""
        return len(self.points)

    def xy(self, k: int) -> tuple[float, float]:
        """Position of station ``k`` on the main branch.

        Args:
            k: Station index.

        Returns:
            ``(x, y)``.
        """
        return float(self.points[k, 0, 0]), float(self.points[k, 0, 1])

    def heading(self, k: int) -> float:
        """Direction of travel at station ``k`` (of the main branch; 0 on a one-station route).

        Args:
            k: Station index.

        Returns:
            Radians.
        """
        pts = self.points[:, 0, :]
        for a, b in ((max(k - 1, 0), k), (k, min(k + 1, self.n - 1))):
            d = pts[b] - pts[a]
            if math.hypot(*d) > 1e-6:
                return math.atan2(d[1], d[0])
        d = pts[-1] - pts[0]
        return math.atan2(d[1], d[0]) if math.hypot(*d) > 1e-6 else 0.0

    @classmethod
    def at(cls, x: float, y: float) -> Route:
        """A one-station route: a robot standing at ``(x, y)``.

        Args:
            x: Position x (m).
            y: Position y (m).

        Returns:
            The route.
        """
        return cls.of_points(np.array([[x, y]], dtype=float))

    @classmethod
    def of_points(cls, pts: np.ndarray, t: np.ndarray | None = None) -> Route:
        """A route through ``pts`` (``(n, 2)`` or ``(n, k, 2)``), times ``t`` (default 0).

        Args:
            pts: Positions.
            t: Times (s), one per station.

        Returns:
            The route.
        """
        pts = np.asarray(pts, dtype=float)
        if pts.ndim == 2:
            pts = pts[:, None, :]
        main = pts[:, 0, :]
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(main, axis=0).T))])
        flat = pts.reshape(-1, 2)
        lo, hi = flat.min(axis=0), flat.max(axis=0)
        times = np.zeros(len(pts)) if t is None else np.asarray(t, dtype=float)
        return cls(pts, s, times, (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))

    @classmethod
    def of_path(cls, path: np.ndarray, step: float) -> Route:
        """Stations of a predicted path, at most ``step`` apart.

        Args:
            path: ``(m, 2)`` positions one control tick apart (pose first, goal last), optionally
                further branches, tick for tick, each after a
                :data:`~fleet.core.traffic.paths.BRANCH` row.
            step: Most distance (m) between neighbouring stations (on every branch).

        Returns:
            The route; station times are the ticks' times (``CONTROL_DT`` each).
        """
        pts = np.asarray(path, dtype=float).reshape(-1, 2)
        cut = np.flatnonzero(np.isnan(pts).all(axis=1))
        bounds = zip(np.concatenate([[-1], cut]), np.concatenate([cut, [len(pts)]]), strict=True)
        branches = [pts[a + 1 : b] for a, b in bounds]
        m = max(len(b) for b in branches)
        # Equal lengths: a branch that is done stands at its end.
        pad = [np.vstack([b, np.repeat(b[-1:], m - len(b), axis=0)]) for b in branches]
        tick = np.stack(pad, 1)
        keep = [0]
        for k in range(1, m):
            if np.hypot(*(tick[k] - tick[keep[-1]]).T).max() >= step:
                keep.append(k)
        if keep[-1] != m - 1:
            keep.append(m - 1)
        idx = np.array(keep)
        # Kept ticks may be up to one tick's travel more than ``step`` apart: fill in.
        out_pts, out_t = [tick[idx[0]]], [idx[0] * CONTROL_DT]
        for a, b in zip(idx[:-1], idx[1:], strict=True):
            d = np.hypot(*(tick[b] - tick[a]).T).max()
            parts = max(int(math.ceil(d / step - 1e-9)), 1)
            for f in range(1, parts + 1):
                out_pts.append(tick[a] + (tick[b] - tick[a]) * (f / parts))
                out_t.append((a + (b - a) * f / parts) * CONTROL_DT)
        return cls.of_points(np.array(out_pts), np.array(out_t))


@dataclass(frozen=True)
class Section:
    """A critical section of two routes: station intervals on each where footprints meet.

    Attributes:
        a0: First station on route A.
        a1: Last station on route A.
        b0: First station on route B.
        b1: Last station on route B.
    """

    a0: int
    a1: int
    b0: int
    b1: int

    def swapped(self) -> Section:
        """The same section seen from route B.

        Returns:
            The section with the routes' roles exchanged.
        """
        return Section(self.b0, self.b1, self.a0, self.a1)


def conflicts(a: Route, b: Route, radius: float, step: float) -> np.ndarray | None:
    """Which stations of ``a`` and ``b`` conflict (footprints of ``radius`` would overlap).

    Args:
        a: One route.
        b: The other route.
        radius: Footprint radius (m), margin included.
        step: The routes' station spacing (m): the discs are widened to cover the gaps.

    Returns:
        ``(a.n, b.n)`` booleans, or None when nothing conflicts.
    """
    reach = 2.0 * math.hypot(radius, step / 2.0)
    sa, sb = a.box, b.box
    if sa[0] - reach >= sb[2] or sb[0] - reach >= sa[2] or sa[1] - reach >= sb[3]:
        return None
    if sb[1] - reach >= sa[3]:
        return None
    pa, pb = a.points, b.points
    d2 = ((pa[:, None, :, None, :] - pb[None, :, None, :, :]) ** 2).sum(axis=-1)
    hit = (d2 < reach * reach).any(axis=(2, 3))
    return hit if hit.any() else None


def find_sections(hit: np.ndarray | None) -> list[Section]:
    """The critical sections of a conflict matrix, disjoint and ordered alike on both routes.

    Args:
        hit: ``(n_a, n_b)`` booleans from :func:`conflicts`, or None.

    Returns:
        Sections in route order (empty without a conflict).
    """
    if hit is None:
        return []
    labels, count = ndimage.label(hit, structure=np.ones((3, 3), dtype=bool))
    boxes = ndimage.find_objects(labels)
    found = [Section(ra.start, ra.stop - 1, rb.start, rb.stop - 1) for ra, rb in boxes[:count]]
    found.sort(key=lambda s: (s.a0, s.b0))
    merged = True
    while merged:
        merged = False
        for i in range(len(found)):
            for j in range(i + 1, len(found)):
                x, y = found[i], found[j]
                overlap_a = x.a0 <= y.a1 and y.a0 <= x.a1
                overlap_b = x.b0 <= y.b1 and y.b0 <= x.b1
                crossed = (x.a0 < y.a0) != (x.b0 < y.b0)
                if overlap_a or overlap_b or crossed:
                    found[i] = Section(
                        min(x.a0, y.a0), max(x.a1, y.a1), min(x.b0, y.b0), max(x.b1, y.b1)
                    )
                    del found[j]
                    merged = True
                    break
            if merged:
                break
    found.sort(key=lambda s: s.a0)
    return found
