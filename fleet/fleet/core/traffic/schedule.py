"""A time-consistent plan of who passes where first (ROS-free, numpy): prioritized start delays.

The passing order of a critical section (:mod:`fleet.core.traffic.coordinator`) is best taken from
one plan of the whole fleet, not pair by pair: two robots that each come first at one of their
sections may still have to wait for a third, and orders decided on undelayed predictions then
disagree with each other. The plan here is prioritized planning with waits at the start only:
robots in priority order each get the least *start delay* at which, driving the rest of its route
on its predicted times, none of its stations conflicts with a station of a robot planned before it
while that one is there. A robot stands at its first station until it starts and at its last one
for good, so a robot waiting in another's way, or parking in it, is part of the plan. A robot no
delay can fit (it stands in the way of one planned before it, which in turn must pass it) moves
before that robot in the order and the plan starts again, at most ``tries`` times.

The plan only decides orders: a robot never waits for its delay, it drives as far as its claim
allows (claims keep robots apart, :class:`~fleet.core.traffic.coordinator.Coordinator`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["MARGIN", "Plan", "Timing", "least_delay", "plan"]

#: Seconds kept between two robots' times at conflicting stations (the predictions' slack).
MARGIN = 0.5


@dataclass(frozen=True)
class Timing:
    """When a robot is at each of its remaining stations, if it starts now.

    Attributes:
        lo: ``(m,)`` time (s from now) it reaches station ``p + k``; ``-inf`` for the first (it
            stands there now).
        hi: ``(m,)`` time it leaves station ``p + k``; ``inf`` for the last (it parks there).
    """

    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of(cls, t: np.ndarray) -> Timing:
        """The timing of stations with predicted times ``t`` (the first is where it stands).

        Args:
            t: ``(m,)`` predicted times of the remaining stations (s, any origin).

        Returns:
            The timing, times from the first station.
        """
        t = np.asarray(t, dtype=float) - float(t[0])
        lo = t.copy()
        lo[0] = -np.inf
        hi = np.append(t[1:], np.inf)
        return cls(lo, hi)


@dataclass(frozen=True)
class Plan:
    """Start delays of the robots that fit, in their priority order.

    Attributes:
        delay: Start delay (s) per planned robot.
        order: The priority order that was planned (robots that did not fit are left out).
    """

    delay: dict[str, float]
    order: tuple[str, ...]

    def span(self, robot: str, timing: Timing, i0: int, i1: int) -> tuple[float, float]:
        """When ``robot`` is at its remaining stations ``i0..i1`` in the plan.

        Args:
            robot: A planned robot.
            timing: Its timing.
            i0: First station (index into the timing).
            i1: Last station.

        Returns:
            ``(enters, leaves)`` in seconds from now.
        """
        d = self.delay[robot]
        return float(max(timing.lo[i0] + d, 0.0)), float(timing.hi[i1] + d)


def least_delay(lo: np.ndarray, hi: np.ndarray) -> float:
    """The least delay ``d >= 0`` inside none of the open intervals ``(lo, hi)``.

    Args:
        lo: Interval starts.
        hi: Interval ends.

    Returns:
        The delay; ``inf`` when every ``d >= 0`` is covered.
    """
    keep = (hi > 0.0) & (lo < hi)
    lo, hi = lo[keep], hi[keep]
    if not len(lo):
        return 0.0
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    if lo[0] >= 0.0:
        return 0.0
    reach = np.maximum.accumulate(hi)
    gaps = np.flatnonzero(lo[1:] >= reach[:-1])
    return float(reach[gaps[0]] if len(gaps) else reach[-1])


def plan(
    order: Sequence[str],
    timings: Mapping[str, Timing],
    hits: Mapping[tuple[str, str], np.ndarray],
    margin: float = MARGIN,
    tries: int = 40,
) -> Plan:
    """Start delays in a priority order, the order repaired where a robot does not fit.

    Args:
        order: Robots, first priority first.
        timings: Timing of each robot's remaining stations.
        hits: ``(a, b)`` -> conflicts of a's remaining stations (rows) with b's (columns), for
            pairs that have any; either key order.
        margin: Seconds kept between conflicting stations' times.
        tries: Most re-orderings.

    Returns:
        The plan (robots that never fit are left out of it).
    """
    cells: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}
    for (a, b), hit in hits.items():
        i, j = np.nonzero(hit)
        cells[a, b], cells[b, a] = (i, j), (j, i)
    names = list(order)
    for _ in range(tries + 1):
        delay: dict[str, float] = {}
        culprit: tuple[str, str] | None = None
        for b in names:
            tb = timings[b]
            lo_parts, hi_parts, owners = [], [], []
            for a, da in delay.items():
                ij = cells.get((a, b))
                if ij is None:
                    continue
                ta = timings[a]
                i, j = ij
                # b at j during [d + lo_b, d + hi_b] meets a at i during [da + lo_a, da + hi_a]
                lo_parts.append(da + ta.lo[i] - tb.hi[j] - margin)
                hi_parts.append(da + ta.hi[i] - tb.lo[j] + margin)
                owners.append(np.full(len(i), len(owners)))
            if not lo_parts:
                delay[b] = 0.0
                continue
            lo, hi = np.concatenate(lo_parts), np.concatenate(hi_parts)
            d = least_delay(lo, hi)
            if np.isfinite(d):
                delay[b] = d
                continue
            ahead = [a for a in delay if (a, b) in cells]
            owner = np.concatenate(owners)
            stays = np.flatnonzero(np.isinf(hi))  # a robot parked, or b standing, in the way
            first = owner[stays[np.argmin(lo[stays])]] if len(stays) else 0
            culprit = (b, ahead[int(first)])
            break
        if culprit is None:
            return Plan(delay, tuple(names))
        b, a = culprit
        names.remove(b)
        names.insert(names.index(a), b)
    return Plan(delay, tuple(delay))
