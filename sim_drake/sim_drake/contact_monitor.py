"""A Drake system that watches every pair of robots for contact at every physics tick.

:class:`ContactMonitor` reads the fleet's ground-truth poses through a periodic publish event (a
Drake side-effect event, like a logger) at the physics step, runs :func:`sim_drake.contact.detect`
on them, and records each contact *start* (a pair that touches now and did not at the previous
tick) and the minimum clearance between any two robots. The sim node drains both after each step
(:meth:`ContactMonitor.drain`) and publishes them. Both robot models use it
(:func:`sim_drake.diagram.finish_fleet_diagram`).

What it records lives in the system object, not in the Drake context (a publish event has no state
to write): one monitor serves one simulator run; building a new diagram starts afresh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Context, LeafSystem

from sim_drake.contact import NEAR_MARGIN, Footprint, centre_bounds, detect


@dataclass(frozen=True)
class ContactStart:
    """A pair of robots whose footprints started touching.

    Attributes:
        time: Simulation time in s of the physics tick at which the contact was first seen.
        first: Index of the first robot (in the robots file's order).
        second: Index of the second robot, first < second.
        x: Contact point x in the world frame (m).
        y: Contact point y in the world frame (m).
        penetration: Penetration depth at that tick (m, >= 0).
    """

    time: float
    first: int
    second: int
    x: float
    y: float
    penetration: float


@dataclass(frozen=True)
class Closest:
    """The minimum clearance over some ticks and the pair where it occurred.

    Attributes:
        clearance: Gap between the two footprints in m (<= 0 in contact; +inf: no pair).
        first: Index of the first robot, -1 when there is no pair.
        second: Index of the second robot, -1 when there is no pair.
    """

    clearance: float = float("inf")
    first: int = -1
    second: int = -1

    def lower(self, clearance: float, first: int, second: int) -> Closest:
        """The smaller of this and another measurement.

        Args:
            clearance: Another clearance in m.
            first: Its first robot.
            second: Its second robot.

        Returns:
            Whichever has the smaller clearance (this one on a tie).
        """
        return Closest(clearance, first, second) if clearance < self.clearance else self


class ContactMonitor(LeafSystem):
    """Detects contact starts and the minimum clearance of N robots every ``period`` seconds.

    Ports:
        pose (input, 3N): ground-truth (x, y, yaw) per robot.
    """

    def __init__(self, num_robots: int, footprint: Footprint, period: float) -> None:
        """Declare the input and the periodic check.

        Args:
            num_robots: Number of robots N.
            footprint: Body box of every robot.
            period: Check period in s (the physics step).
        """
        super().__init__()
        self._n = num_robots
        self._footprint = footprint
        self._pose = self.DeclareVectorInputPort("pose", 3 * num_robots)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._check)
        self._touching: set[tuple[int, int]] = set()
        self._starts: list[ContactStart] = []
        self._window = Closest()
        self.overall = Closest()
        """The minimum clearance since the simulation started."""
        self.count = 0
        """Number of contact starts since the simulation started."""

    def _check(self, context: Context) -> None:
        """Run the contact check on the current poses and record what changed."""
        if self._n < 2:
            return
        poses = self._pose.Eval(context).reshape(self._n, 3)
        first, second, bound = centre_bounds(poses, self._footprint)
        k = int(np.argmin(bound))
        if bound[k] > NEAR_MARGIN:  # the cheap, common case: every pair far apart
            closest = (float(bound[k]), int(first[k]), int(second[k]))
            self._window = self._window.lower(*closest)
            self.overall = self.overall.lower(*closest)
            self._touching = set()
            return
        contacts = detect(poses, self._footprint)
        self._window = self._window.lower(*contacts.min_clearance)
        self.overall = self.overall.lower(*contacts.min_clearance)
        mask = contacts.in_contact
        now = set()
        for k in np.flatnonzero(mask):
            pair = (int(contacts.first[k]), int(contacts.second[k]))
            now.add(pair)
            if pair not in self._touching:
                self._starts.append(
                    ContactStart(
                        time=context.get_time(),
                        first=pair[0],
                        second=pair[1],
                        x=float(contacts.point[k, 0]),
                        y=float(contacts.point[k, 1]),
                        penetration=float(contacts.penetration[k]),
                    )
                )
                self.count += 1
        self._touching = now

    def drain(self) -> list[ContactStart]:
        """The contact starts recorded since the previous call (and forget them).

        Returns:
            The contact starts in time order.
        """
        starts, self._starts = self._starts, []
        return starts

    def take_window(self) -> Closest:
        """The minimum clearance since the previous call (and start a new window).

        Returns:
            The window's minimum; +inf / (-1, -1) when no tick was checked.
        """
        window, self._window = self._window, Closest()
        return window
