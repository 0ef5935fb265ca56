"""Zone reservations of a fleet (ROS-free): who holds which space, who blocks whom.

A parked robot holds its footprint. Before it starts a goal a robot must reserve the space its
predicted path sweeps (:func:`fleet.core.traffic.footprint.swept`); the reservation is granted only
when it overlaps no space another robot holds. As feedback poses show progress, the space behind
the robot is released (:meth:`Reservations.advance`); when the goal ends the robot holds its
footprint where it stands (:meth:`Reservations.park`; the goal's pose on success). A goal that ends
any other way (canceled, aborted, failed, lost) leaves a robot that may still be driving: the last
feedback pose is up to a feedback period old, the server stops commanding only on the cancel (or
its command times out) and the robot then brakes. :meth:`Reservations.stop` keeps the held path
ahead of that pose for :func:`stopping_distance`. An alternative branch of a path
(:attr:`Space.keep`) is held until the goal ends. So two robots never hold overlapping space, as
long as they stay on their predicted paths.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from fleet.core.traffic.footprint import Space, disc, swept
from group_gp2.controller import MAX_LINEAR
from sim_drake.rosbot import DiffDriveParams

__all__ = [
    "BRAKING_SLACK",
    "FEEDBACK_PERIOD",
    "Held",
    "Reservations",
    "braking_distance",
    "stopping_distance",
]

#: Period (s) of the GP2 server's feedback at its default ``feedback_rate`` (2 Hz).
FEEDBACK_PERIOD = 0.5


def stopping_distance(
    speed: float = MAX_LINEAR,
    latency: float | None = None,
    deceleration: float | None = None,
) -> float:
    """How far a robot may drive after its last feedback once its goal ends without success.

    ``speed * latency + speed**2 / (2 * deceleration)``: it drives on at ``speed`` for
    ``latency`` (the feedback's age, up to one feedback period, plus the time until the server
    commands zero, bounded by the ``diff_drive_controller``'s command timeout), then brakes at the
    controller's deceleration limit. Defaults: the GP2 controller's speed limit, one
    :data:`FEEDBACK_PERIOD` plus ``DiffDriveParams.cmd_vel_timeout``, and
    ``DiffDriveParams.max_linear_acceleration`` of the sim's robot model: 0.625 m.

    Args:
        speed: Speed at the last feedback (m/s), >= 0.
        latency: Time (s) it keeps driving after the last feedback.
        deceleration: Braking deceleration (m/s²), > 0.

    Returns:
        The distance (m).
    """
    limits = DiffDriveParams()
    latency = FEEDBACK_PERIOD + limits.cmd_vel_timeout if latency is None else latency
    a = limits.max_linear_acceleration if deceleration is None else deceleration
    return speed * latency + speed * speed / (2.0 * a)


#: Braking on the sim beyond ``v**2 / (2 a)``, and the drive between the server's
#: ``total_distance`` and its zero command (m): measured 0.149 m of braking from 0.5 m/s and
#: 0.052 m, 0.201 m in all, against 0.125 m + this.
BRAKING_SLACK = 0.10


def braking_distance() -> float:
    """How far a robot drives after the server ended its goal (the result's ``total_distance``).

    ``stopping_distance(latency=0)`` (0.125 m at 0.5 m/s and 1 m/s²) plus
    :data:`BRAKING_SLACK`: 0.225 m.

    Returns:
        The distance (m).
    """
    return stopping_distance(latency=0.0) + BRAKING_SLACK


@dataclass
class Held:
    """What one robot holds.

    Attributes:
        space: The space held now (footprint when parked; the rest of the path when driving).
        path: The whole reserved path space of the running goal, None when parked.
        progress: Index of the first disc of ``path`` still held.
        stopped: The space is a stop zone (:meth:`Reservations.stop`): the robot is somewhere
            in it, not necessarily at its last known pose.
    """

    space: Space
    path: Space | None = None
    progress: int = 0
    stopped: bool = False


class Reservations:
    """The space each robot holds (one entry per robot, always)."""

    def __init__(
        self,
        poses: Mapping[str, tuple[float, float, float]],
        radius: float,
        step: float | None = None,
    ) -> None:
        """Every robot parked at its pose.

        Args:
            poses: ``(x, y, yaw)`` per robot.
            radius: Footprint radius (m), margin included.
            step: Disc spacing of swept paths (default ``radius / 2``).
        """
        self.radius = radius
        self.step = radius / 2.0 if step is None else step
        self._held = {name: Held(disc(p[0], p[1], radius)) for name, p in poses.items()}

    # ------------------------------------------------------------------ reading
    def held(self, robot: str) -> Space:
        """The space ``robot`` holds now.

        Args:
            robot: Robot name.

        Returns:
            Its space.
        """
        return self._held[robot].space

    def holding(self) -> dict[str, Space]:
        """Every robot's held space.

        Returns:
            Space per robot name.
        """
        return {name: h.space for name, h in self._held.items()}

    def driving(self, robot: str) -> bool:
        """Whether ``robot`` holds a path (a goal of it runs).

        Args:
            robot: Robot name.

        Returns:
            True while it holds a path.
        """
        return self._held[robot].path is not None

    def wanted(self, path: Iterable[tuple[float, float]] | np.ndarray) -> Space:
        """The space a path would need (footprint swept along it).

        Args:
            path: ``(x, y)`` points, the robot's position first.

        Returns:
            The swept space.
        """
        return swept(path, self.radius, self.step)

    def blockers(
        self, robot: str, space: Space, among: Iterable[str] | None = None
    ) -> tuple[str, ...]:
        """The other robots whose held space overlaps ``space``.

        Args:
            robot: The robot that wants ``space`` (its own holding does not count).
            space: The wanted space.
            among: Only these robots (default all).

        Returns:
            Their names, in the fleet's order.
        """
        names = self._held if among is None else among
        return tuple(n for n in names if n != robot and self._held[n].space.overlaps(space))

    def overlapping_pairs(self) -> list[tuple[str, str]]:
        """Pairs of robots whose held spaces overlap (should always be empty).

        Returns:
            ``(a, b)`` pairs, a before b in the fleet's order.
        """
        names = list(self._held)
        return [
            (a, b)
            for i, a in enumerate(names)
            for b in names[i + 1 :]
            if self._held[a].space.overlaps(self._held[b].space)
        ]

    # ------------------------------------------------------------------ changing
    def park(self, robot: str, pose: tuple[float, ...]) -> None:
        """``robot`` holds only its footprint at ``pose``.

        Args:
            robot: Robot name.
            pose: ``(x, y, ...)``.
        """
        self._held[robot] = Held(disc(pose[0], pose[1], self.radius))

    def reserve(self, robot: str, space: Space) -> None:
        """``robot`` holds ``space`` (a path it drives); the caller checked :meth:`blockers`.

        A robot that holds a stop zone keeps it as well until this goal ends (the path was
        predicted from its last known pose; it may stand anywhere in the zone).

        Args:
            robot: Robot name.
            space: The swept space of its path, its position first.
        """
        h = self._held[robot]
        if h.stopped:
            zone = h.space.points
            space = Space.of(np.vstack([space.points, zone]), space.radius, space.keep + len(zone))
        self._held[robot] = Held(space, space, 0)

    def advance(self, robot: str, pose: tuple[float, ...]) -> bool:
        """Release the space behind ``robot`` at ``pose`` (a feedback pose).

        The robot's progress is the path disc nearest ``pose`` at or after the last progress;
        the discs before the one behind it are released. Held space only ever shrinks while a
        path is held (so reservations granted disjoint stay disjoint); a pose farther than a
        footprint radius from the rest of the path releases nothing (the margin absorbs the
        controller's deviation from its predicted path).

        Args:
            robot: Robot name.
            pose: ``(x, y, ...)``.

        Returns:
            True when some space was released.
        """
        h = self._held[robot]
        if h.path is None:
            return False
        pts = h.path.points[h.progress : len(h.path.points) - h.path.keep]  # the main branch
        if not len(pts):
            return False
        d2 = ((pts - np.asarray(pose[:2], dtype=float)) ** 2).sum(axis=1)
        j = int(np.argmin(d2))
        if d2[j] > self.radius**2 or j < 2:
            return False
        h.progress += j - 1
        h.space = Space.of(h.path.points[h.progress :], h.path.radius, h.path.keep)
        return True

    def stop(
        self,
        robot: str,
        pose: tuple[float, ...],
        distance: float,
        travelled: float | None = None,
    ) -> None:
        """``robot``'s goal ended without success: it may still be driving along its path.

        It holds its footprint at ``pose`` (its last feedback pose) and, of the path it held,
        the part ahead of ``pose`` up to ``distance`` along the path; with ``travelled`` (the
        result's ``total_distance``: how far it had driven from the path's start when the server
        ended the goal) up to ``max(travelled, where pose is) + distance`` from the path's start.
        On each branch within a footprint radius of ``pose`` (a path with an alternative
        branch). Only space it held already, plus the footprint, so reservations stay disjoint.
        Without a held path, or off it, it parks at ``pose``.

        Args:
            robot: Robot name.
            pose: ``(x, y, ...)``, the last known pose.
            distance: How far it may still drive (m): :func:`stopping_distance` from the last
                feedback, or :func:`braking_distance` from ``travelled``.
            travelled: Distance (m) driven from the path's start when the goal ended, if known.
        """
        h = self._held[robot]
        if h.path is None or not distance > 0.0:
            self.park(robot, pose)
            return
        at = np.asarray(pose[:2], dtype=float)
        n = len(h.path.points) - h.path.keep
        ahead = [at[None, :]]
        for branch, first in ((h.path.points[:n], h.progress), (h.path.points[n:], 0)):
            if first >= len(branch):
                continue
            d2 = ((branch[first:] - at) ** 2).sum(axis=1)
            j = first + int(np.argmin(d2))
            if d2[j - first] > self.radius**2:
                continue
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(branch, axis=0).T))])
            reach = s[j] + distance if travelled is None else max(travelled, s[j]) + distance
            k = int(np.searchsorted(s, reach, side="right"))  # discs within reach: [j, k)
            ahead.append(branch[j:k])
            if k < len(branch):  # the last disc exactly at ``reach``
                f = (reach - s[k - 1]) / (s[k] - s[k - 1])
                ahead.append(branch[k - 1 : k] + f * (branch[k : k + 1] - branch[k - 1 : k]))
        if len(ahead) == 1:
            self.park(robot, pose)
            return
        self._held[robot] = Held(Space.of(np.vstack(ahead), h.path.radius), stopped=True)
