"""Traffic in space and time (ROS-free): robots wait only where and when their paths meet.

Each robot with a goal has a :class:`~fleet.core.traffic.sections.Route` (its predicted path as
stations), a *progress* ``p`` (the station it is at, from feedback poses; only ever forward) and a
*claim* ``[p, c]``: the stations it may drive through before it stops. A robot without a goal
(parked, or stopped after a goal that did not succeed) is *fixed*: it claims its footprint, or the
stop zone it may still brake through, and never progresses.

Safety is one invariant: **no two claims conflict** (no footprint at a claimed station of one robot
overlaps a footprint at a claimed station of another). A robot drives only within its claim: its
goal goes out whole when the rest of its route is claimed, otherwise as an inserted *hold* goal
to the end of its claim (same path, heading the travel direction), where it stops by itself, with
no cancel that could arrive late. Claims shrink only from behind (progress) and grow only when
:meth:`Coordinator.grant` finds the stations free, so delays of any robot only make others wait
longer. A robot still driving to its hold point takes the rest of its route as soon as it is
free (:meth:`Coordinator.lift`); the caller then ends the hold goal early (a cancel that, late,
changes nothing: the robot stops at its hold point by itself).

Efficiency is the passing order. The routes of every two robots are cut into critical sections
(:func:`~fleet.core.traffic.sections.find_sections`); each gets a first robot when it appears: a
fixed one; else the only one that can drive through it without touching the other's claim; else
the one the fleet's plan lets pass first, while that plan is followed (below); else one whose
claim reaches into it; else one that does not park in it; else the one predicted to reach it
first (ties: fleet order). The second may claim into the section only the stations that
none of the first's remaining stations (from its progress on) conflicts with, even where the
claims would allow more: it follows the first over what the first no longer needs and never
stands in its way. A claim never ends inside a section, except behind a first robot so
followed: a robot that cannot claim through one holds before it. An order whose first robot
stands still (its last grant was a wait) while the second could pass through is handed over
(:attr:`SectionState.flipped`), which breaks cycles of orders. What remains is a cycle of claims
(robots in each other's way, as in a head-on swap) or a robot waiting for a fixed one: the
caller resolves those (side-steps, :mod:`fleet.core.traffic.deadlock`) from
:meth:`Coordinator.waits`.

The fleet's plan (:mod:`fleet.core.traffic.schedule`) is made again after every new route and
every :data:`REPLAN` seconds: start delays in a priority order (robots already driving first,
then the longest remaining routes), so that orders of all pairs fit one timeline instead of
being decided pair by pair. It is followed when every robot with a route fits it, no such route
meets a robot without one, and it ends within :data:`GOOD_PLAN` times the longest route's own
time; then sections nobody entered get the plan's order, their orders are not handed over
(above), and a hold may lie anywhere (not only where :meth:`Coordinator._safe_hold` allows: in a
plan that fits one timeline, a robot that waits blocks only robots the plan has pass after it).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from fleet.core.traffic.footprint import Space
from fleet.core.traffic.schedule import Plan, Timing, plan
from fleet.core.traffic.sections import Route, Section, conflicts, find_sections

__all__ = ["Coordinator", "Grant", "SectionState", "SectionView", "Track"]

#: A hold closer than this (m) is not worth a goal (more than the hold goal's tolerance, 0.25 m,
#: so that the robot moves at all): the robot waits where it is.
MIN_HOLD = 0.4
#: Extra distance (m) a robot waits short of a robot that stays in its way (parked, or parking at
#: its goal there), so that a side-step of that robot has room.
ROOM = 0.8
#: How far (m) before the first station it may not claim a hold point lies.
HOLD_BACK = 0.05
#: How far (m) short of its hold point a robot may stop (the hold goal's tolerance, 0.25 m, and
#: a little): the stretch that must lie in nobody's way (:meth:`Coordinator._safe_hold`).
STOP_SPAN = 0.3
#: Clearance (m) a hold point keeps from other robots' remaining routes beyond the footprints:
#: the controller creeps forward while it turns, so a robot that stands closer has no way out.
STAND_OFF = 0.15
#: The last stretch (m) of another robot's route where it will park: the stand-off applies there
#: only (a robot that passes by does not stay).
PARK_ZONE = 0.5
#: Seconds (robot clock) after which the fleet's plan is made again while robots ask for grants.
REPLAN = 1.0
#: A plan is followed only when its predicted end is at most this many times the longest
#: remaining route's own time (a worse plan, such as the serial one of an antipodal swap, is not).
GOOD_PLAN = 1.5


@dataclass
class Track:
    """One robot's traffic state.

    Attributes:
        route: Its route (a goal's stations, or where it stands when fixed).
        task: The task the route belongs to ("" when fixed).
        p: Progress: the station it is at.
        c: End of its claim (inclusive); ``[p, c]`` when moving, every station when fixed.
        fixed: It has no goal (parked, or stopped): claims its whole route, never progresses.
        moving: A granted segment is being driven (it will not ask for more until it ends).
        waiting: Its last grant was a wait: it stands still until it gets more.
        waits: ``(robot, section id)`` it waited for at its last :meth:`Coordinator.grant`.
        index: Fleet order (ties of the passing order).
        memo: ``((version, hold), grant)`` of its last wait: asked again before anything changed,
            :meth:`Coordinator.grant` answers the same.
        unlifted: The :attr:`Coordinator.version` at which :meth:`Coordinator.lift` last said no.
    """

    route: Route
    task: str = ""
    p: int = 0
    c: int = 0
    fixed: bool = True
    moving: bool = False
    waiting: bool = False
    waits: tuple[tuple[str, int], ...] = ()
    index: int = 0
    memo: tuple[tuple[int, bool], Grant] | None = None
    unlifted: int = -1

    @property
    def claim(self) -> tuple[int, int]:
        """First and last claimed station."""
        return (0, self.route.n - 1) if self.fixed else (self.p, self.c)


@dataclass
class SectionState:
    """A critical section of two robots' routes and its passing order.

    Attributes:
        id: Number shown to people ("section 3"), unique in a run.
        robots: The two robots ``(a, b)``; :attr:`sec` is on a's route first.
        sec: Station intervals on both routes.
        first: The robot that passes first.
        flipped: The order was handed over (the first stood still while the second could pass).
        stuck: Neither robot can drive through it while the other stays where it is (a head-on
            swap): neither claims into it; one of them must step aside.
    """

    id: int
    robots: tuple[str, str]
    sec: Section
    first: str
    flipped: bool = False
    stuck: bool = False

    def interval(self, robot: str) -> tuple[int, int]:
        """The section's stations on ``robot``'s route.

        Args:
            robot: One of :attr:`robots`.

        Returns:
            ``(first, last)`` station.
        """
        s = self.sec
        return (s.a0, s.a1) if robot == self.robots[0] else (s.b0, s.b1)

    def other(self, robot: str) -> str:
        """The other robot of the section.

        Args:
            robot: One of :attr:`robots`.

        Returns:
            Its name.
        """
        return self.robots[1] if robot == self.robots[0] else self.robots[0]


@dataclass(frozen=True)
class SectionView:
    """A critical section for people (markers, bag): where it is and who passes it first.

    Attributes:
        id: The section's number ("section 3").
        first: The robot that passes first.
        second: The robot that passes after it.
        points: Station positions of the section on both routes (``(x, y)``, thinned).
        waiting: ``second`` waits for ``first`` at it now (its last grant stopped it short).
    """

    id: int
    first: str
    second: str
    points: tuple[tuple[float, float], ...]
    waiting: bool


@dataclass(frozen=True)
class Grant:
    """What :meth:`Coordinator.grant` allows a robot to drive now.

    Attributes:
        kind: ``"goal"`` (the rest of its route: send the goal itself), ``"hold"`` (up to a hold
            point: insert a hold goal) or ``"wait"`` (nothing: stand still).
        station: The last claimed station.
        x: Hold point x (m), for ``"hold"``.
        y: Hold point y (m).
        heading: Travel direction at the hold point (rad).
        waits: ``(robot, section id)`` that stop it short of its goal.
    """

    kind: str
    station: int
    x: float = math.nan
    y: float = math.nan
    heading: float = 0.0
    waits: tuple[tuple[str, int], ...] = ()


@dataclass
class _Pair:
    """Conflicts and sections of two robots' routes (a before b in the dict key)."""

    hit: np.ndarray | None
    sections: list[SectionState] = field(default_factory=list)
    near: np.ndarray | None = None


class Coordinator:
    """Claims, critical sections and passing orders of a fleet (one track per robot, always)."""

    def __init__(
        self,
        poses: Mapping[str, tuple[float, ...]],
        radius: float,
        step: float | None = None,
        min_hold: float = MIN_HOLD,
        room: float = ROOM,
    ) -> None:
        """Every robot fixed at its pose.

        Args:
            poses: ``(x, y, ...)`` per robot, in the fleet's order.
            radius: Footprint radius (m), margin included.
            step: Station spacing of routes (default ``radius / 4``).
            min_hold: Shortest hold worth a goal (m).
            room: Extra distance (m) a robot keeps from a robot that stays in its way.
        """
        self.radius = radius
        self.step = radius / 4.0 if step is None else step
        self.min_hold = min_hold
        self.room = room
        self.tracks: dict[str, Track] = {}
        self._pairs: dict[tuple[str, str], _Pair] = {}
        self._ids = itertools.count(1)
        self.flips = 0
        self.version = 0
        self._near: dict[str, set[str]] = {n: set() for n in poses}
        self._hits: set[tuple[str, str]] = set()  # pairs with a conflict matrix
        self._remaining: dict[str, tuple[tuple[Route, int], Space]] = {}
        self._routes = 0  # routes planned so far: the fleet's plan is made again after each
        self._scheduled = -1
        self._plan: Plan | None = None
        self._follow = False  # the plan is followed
        self._timed: dict[str, tuple[Route, int, Timing]] = {}  # route, progress, timing
        self._clock = 0.0
        self._plan_at = -math.inf
        for i, (name, pose) in enumerate(poses.items()):
            self.tracks[name] = Track(Route.at(pose[0], pose[1]), index=i)
        for name in self.tracks:
            self._pair_up(name)

    # ------------------------------------------------------------------ routes
    def route(self, path: np.ndarray) -> Route:
        """Stations of a predicted path at this coordinator's spacing.

        Args:
            path: A predicted path (:func:`fleet.core.traffic.paths.predicted_path`).

        Returns:
            The route.
        """
        return Route.of_path(path, self.step)

    def plan(self, robot: str, route: Route, task: str) -> None:
        """``robot`` is about to drive ``route`` (its current task's goal, from where it is).

        It claims the route's first station (where it stands) and nothing more until
        :meth:`grant`; its sections with every other robot get their orders now.

        Args:
            robot: Robot name.
            route: Its route.
            task: The task id.
        """
        tr = self.tracks[robot]
        self.tracks[robot] = Track(route, task, 0, 0, False, index=tr.index)
        self._pair_up(robot)

    def claim_whole(self, robot: str) -> None:
        """``robot`` drives its whole route from now (an adopted goal, a side-step): claim it all.

        Args:
            robot: Robot name (with a route: :meth:`plan`).
        """
        tr = self.tracks[robot]
        tr.c, tr.moving = tr.route.n - 1, True
        self.version += 1

    def planned(self, robot: str, task: str) -> bool:
        """Whether ``robot`` has a route for ``task``.

        Args:
            robot: Robot name.
            task: Task id.

        Returns:
            True when :meth:`plan` ran for it and the robot was not fixed since.
        """
        tr = self.tracks[robot]
        return not tr.fixed and tr.task == task

    def park(self, robot: str, pose: tuple[float, ...]) -> None:
        """``robot`` has no goal: fixed at ``pose``.

        Args:
            robot: Robot name.
            pose: ``(x, y, ...)``.
        """
        tr = self.tracks[robot]
        self.tracks[robot] = Track(Route.at(pose[0], pose[1]), index=tr.index)
        self._pair_up(robot)

    def stop(
        self, robot: str, pose: tuple[float, ...], distance: float, on_route: bool = False
    ) -> None:
        """``robot``'s goal ended without success: fixed where it may still brake to.

        It claims its footprint at ``pose`` and its claimed stations ahead of its progress up to
        ``distance`` along its route (only space it claimed already, so claims stay apart).

        Args:
            robot: Robot name.
            pose: Its last known ``(x, y, ...)``.
            distance: How far (m) it may still drive.
            on_route: It drove its route to the end of its goal (a loose stop that succeeded):
                it stands at its claimed station nearest to ``pose``, which is within the
                margin of its body as for any robot on its route (a pose the route was not
                predicted from may lie a few cm off it, outside the claim); its stations from
                there on are claimed instead of the pose itself.
        """
        tr = self.tracks[robot]
        if tr.fixed:
            self.park(robot, pose)
            return
        r = tr.route
        here = np.asarray(pose[:2], dtype=float)
        start = tr.p
        on_route = on_route and r.points.shape[1] == 1  # a route of one branch: no turn open
        if on_route:
            d2 = ((r.points[tr.p : tr.c + 1, 0, :] - here) ** 2).sum(axis=1)
            start = tr.p + int(np.nanargmin(d2))
        k = int(np.searchsorted(r.s, r.s[start] + distance, side="right"))
        ahead = r.points[start : min(max(k, start + 1), tr.c + 1), 0, :]
        pts = ahead if on_route else np.vstack([here[None, :], ahead])
        self.tracks[robot] = Track(Route.of_points(pts), index=tr.index)
        self._pair_up(robot)

    def stop_zone(self, robot: str) -> np.ndarray | None:
        """Where a robot held by :meth:`stop` may have come to rest.

        Args:
            robot: Robot name.

        Returns:
            ``(n, 2)`` positions (its last known pose first, then along its path), or None when
            it is not fixed or stands at one point (parked).
        """
        tr = self.tracks[robot]
        if not tr.fixed or tr.route.n < 2:
            return None
        return tr.route.points[:, 0, :]

    # ------------------------------------------------------------------ progress
    def advance(self, robot: str, pose: tuple[float, ...]) -> bool:
        """Progress of ``robot`` from a feedback pose: release the stations behind it.

        The nearest claimed station (either branch) within a footprint radius of ``pose``; the
        progress moves to the station before it, never back.

        Args:
            robot: Robot name.
            pose: ``(x, y, ...)``.

        Returns:
            True when the progress moved.
        """
        tr = self.tracks[robot]
        if tr.fixed:
            return False
        pts = tr.route.points[tr.p : tr.c + 1]
        d2 = ((pts - np.asarray(pose[:2], dtype=float)) ** 2).sum(axis=-1).min(axis=1)
        j = int(np.argmin(d2))
        if d2[j] > self.radius**2 or j < 2:
            return False
        tr.p += j - 1
        self.version += 1
        return True

    def arrive(self, robot: str) -> None:
        """``robot``'s granted segment ended (its hold goal succeeded): it stands still.

        Args:
            robot: Robot name.
        """
        self.tracks[robot].moving = False
        self.version += 1

    # ------------------------------------------------------------------ grants
    def grant(self, robot: str, hold: bool = True, now: float | None = None) -> Grant:
        """Claim as much of ``robot``'s route as the other claims and the orders allow.

        Args:
            robot: Robot name (with a route: :meth:`plan`).
            hold: A hold may be granted; False: only the whole rest of the route, else a wait
                (the routes of robots planned at the same moment are not all known yet, and a
                hold point must lie in none of them).
            now: The robots' clock (s, sim time): the fleet's plan is made again when
                :data:`REPLAN` seconds passed since the last one (None: only after new routes).

        Returns:
            The grant; ``"hold"`` and ``"goal"`` extend its claim, ``"wait"`` leaves it.
        """
        tr = self.tracks[robot]
        if tr.fixed:
            raise RuntimeError(f"{robot} has no route to grant")
        if now is not None:
            self._clock = now
        if self._scheduled != self._routes or self._clock - self._plan_at >= REPLAN:
            self._schedule()
        if tr.memo is not None and tr.memo[0] == (self.version, hold):
            return tr.memo[1]  # nothing changed since it was told to wait
        r = tr.route
        limit, waits = self._limit(robot)
        tr.waits = tuple(dict.fromkeys(waits))
        was, tr.waiting = tr.waiting, False
        if limit >= r.n - 1:
            tr.c, tr.moving = r.n - 1, True
            self.version += 1
            return Grant("goal", tr.c)
        c = limit
        if limit >= tr.p:
            c = int(np.searchsorted(r.s, r.s[limit + 1] - HOLD_BACK, side="right")) - 1
        if hold and c > tr.c and not self._follow:  # a followed plan orders every wait
            c = self._safe_hold(robot, c)
        if not hold or c <= tr.c or r.s[c] - r.s[tr.p] < self.min_hold:
            tr.waiting = True
            self.version += not was  # the others' hand-over rule reads it
            tr.memo = ((self.version, hold), Grant("wait", tr.c, waits=tr.waits))
            return tr.memo[1]
        tr.c, tr.moving = c, True
        self.version += 1
        x, y = r.xy(tr.c)
        return Grant("hold", tr.c, x, y, r.heading(tr.c), tr.waits)

    def lift(self, robot: str) -> bool:
        """Whether ``robot``, driving to a hold point, may have the rest of its route now.

        When the other claims and the orders let it claim every station to its goal, it claims
        them (they are its own from now, as for a goal granted whole) and the caller ends its
        hold goal early, so that it drives on without stopping at the hold point. A hold that
        is not lifted stays what it was: the robot stops there by itself.

        Args:
            robot: Robot name.

        Returns:
            True when the rest of its route is claimed now.
        """
        tr = self.tracks[robot]
        if tr.fixed or not tr.moving or tr.c >= tr.route.n - 1:
            return False
        if tr.unlifted == self.version:
            return False  # nothing changed since the last look
        if self._limit(robot)[0] < tr.route.n - 1:
            tr.unlifted = self.version
            return False
        tr.c, tr.waits = tr.route.n - 1, ()
        self.version += 1
        return True

    def _limit(self, robot: str) -> tuple[int, list[tuple[str, int]]]:
        """The last station ``robot`` may claim now, and the ``(robot, section)`` that stop it.

        The other robots' claims, the passing orders (the follow rule; an order whose first
        robot stands still is handed over here) and the sections it may not stop in.
        """
        tr = self.tracks[robot]
        r = tr.route
        limit, waits = r.n - 1, []
        behind: dict[int, int] = {}  # section id -> last station it may stop at, behind the first
        for other in self._neighbours(robot):
            ot = self.tracks[other]
            pair = self._pairs[_key(robot, other, self.tracks)]
            if pair.hit is None:
                continue
            hit = pair.hit if _key(robot, other, self.tracks)[0] == robot else pair.hit.T
            lo, hi = ot.claim
            rows = hit[:, lo : hi + 1].any(axis=1)
            rows[: tr.p] = False
            blocked = np.flatnonzero(rows)
            if len(blocked) and blocked[0] - 1 < limit:
                limit = int(blocked[0]) - 1
                if ot.fixed:  # it stays: keep room for it to step aside
                    limit = self._back(tr, limit, self.room)
                sid = next((s.id for s in pair.sections
                            if s.interval(robot)[0] <= blocked[0] <= s.interval(robot)[1]), 0)
                waits.append((other, sid))  # fmt: skip
            for s in pair.sections:
                i0, i1 = s.interval(robot)
                if s.stuck and not self._left(other, s) and i1 >= tr.p:
                    stop = tr.c if tr.c >= i0 else self._back(tr, i0 - 1, self.room)
                    if stop < limit:
                        limit = stop
                        waits.append((other, s.id))
                    continue
                if s.first != other or i1 < tr.p or self._left(other, s):
                    continue
                parks_here = i1 == r.n - 1 and s.interval(other)[1] < ot.route.n - 1
                if (not parks_here and ot.waiting and ot.claim[1] < s.interval(other)[0]
                        and not hit[tr.p : i1 + 1, lo : hi + 1].any()
                        and self._planned_first(*s.robots, s.sec) is None):
                    # The first stands still short of the section: the second may pass first.
                    s.first, s.flipped = robot, True
                    self.flips += 1
                    self.version += 1
                    continue
                # Follow rule: it may claim the section's stations up to the first one that one
                # of the first robot's remaining stations conflicts with (the first never needs
                # the others again); a fixed first robot needs all of them.
                k = i0
                if not ot.fixed:
                    needs = hit[i0 : i1 + 1, ot.p :].any(axis=1)
                    if not needs.any():
                        continue
                    k = i0 + int(np.argmax(needs))
                stop = max(k - 1, tr.c)
                if stop > tr.c and s.interval(other)[1] == ot.route.n - 1:
                    stop = self._back(tr, stop, self.room)  # it parks there: keep room
                if stop >= i0:
                    behind[s.id] = stop
                if stop < limit:
                    limit = stop
                    waits.append((other, s.id))
        return self._outside(robot, limit, behind), waits

    # ------------------------------------------------------------------ reading
    def waits(self, robot: str) -> tuple[str, ...]:
        """The robots ``robot`` waited for at its last grant, in the fleet's order.

        Args:
            robot: Robot name.

        Returns:
            Names.
        """
        names = {w for w, _ in self.tracks[robot].waits}
        return tuple(n for n in self.tracks if n in names)

    def why(self, robot: str) -> str:
        """``waiting for r3 at section 2``: the waits of ``robot``'s last grant, for people.

        Args:
            robot: Robot name.

        Returns:
            The text ("" without waits).
        """
        parts = [f"{w} at section {s}" if s else w for w, s in self.tracks[robot].waits]
        return f"waiting for {', '.join(parts)}" if parts else ""

    def sections(self) -> list[SectionState]:
        """Every critical section still ahead of both robots, by id.

        Returns:
            The sections.
        """
        out = []
        for (a, b), pair in self._pairs.items():
            for s in pair.sections:
                if not (self._left(a, s) or self._left(b, s)):
                    out.append(s)
        return sorted(out, key=lambda s: s.id)

    def views(self, robot: str, every: int = 4) -> tuple[SectionView, ...]:
        """The sections still ahead where ``robot`` passes second, for drawing.

        Args:
            robot: Robot name.
            every: Keep every n-th station of each interval.

        Returns:
            One view per section, by id.
        """
        waits = {sid for _, sid in self.tracks[robot].waits}
        out = []
        for s in self.sections():
            if robot not in s.robots or s.first == robot:
                continue
            pts = []
            for name in s.robots:
                i0, i1 = s.interval(name)
                route = self.tracks[name].route
                pts += [route.xy(k) for k in range(i0, i1 + 1, every)]
            out.append(SectionView(s.id, s.first, robot, tuple(pts), s.id in waits))
        return tuple(out)

    def claimed(self, robot: str) -> Space:
        """The space ``robot`` claims (for drawing and side-steps).

        Args:
            robot: Robot name.

        Returns:
            Discs at its claimed stations (both branches).
        """
        tr = self.tracks[robot]
        lo, hi = tr.claim
        pts = tr.route.points[lo : hi + 1].reshape(-1, 2)
        return Space.of(pts, math.hypot(self.radius, self.step / 2.0))

    def remaining(self, robot: str) -> Space:
        """The space of ``robot``'s route from its progress on (what it still wants).

        Args:
            robot: Robot name.

        Returns:
            Discs at those stations.
        """
        tr = self.tracks[robot]
        key = (tr.route, tr.claim[0])
        cached = self._remaining.get(robot)
        if cached is None or cached[0] != key:  # the space changes with the progress only
            pts = tr.route.points[tr.claim[0] :].reshape(-1, 2)
            cached = (key, Space.of(pts, math.hypot(self.radius, self.step / 2.0)))
            self._remaining[robot] = cached
        return cached[1]

    def hold_points(self) -> dict[str, tuple[float, float]]:
        """Where each moving robot short of its goal will stop (the end of its claim).

        Returns:
            ``(x, y)`` per robot.
        """
        return {
            n: t.route.xy(t.c)
            for n, t in self.tracks.items()
            if not t.fixed and t.c < t.route.n - 1
        }

    def conflicting_claims(self) -> list[tuple[str, str]]:
        """Pairs of robots whose claims conflict (must always be empty).

        Returns:
            ``(a, b)`` pairs in the fleet's order.
        """
        out = []
        order = {n: t.index for n, t in self.tracks.items()}
        for a, b in sorted(self._hits, key=lambda k: (order[k[0]], order[k[1]])):
            pair = self._pairs[a, b]
            (a0, a1), (b0, b1) = self.tracks[a].claim, self.tracks[b].claim
            if pair.hit[a0 : a1 + 1, b0 : b1 + 1].any():
                out.append((a, b))
        return out

    # ------------------------------------------------------------------ internals
    def _outside(self, robot: str, limit: int, behind: Mapping[int, int]) -> int:
        """``limit`` moved back before any section it would end inside (never stop in one).

        A robot that stopped inside a critical section would stand in the other robot's way
        (the other may need the whole section): it holds before a section it cannot claim
        through. Sections it is in already, and those with robots that have left, do not count;
        nor does a section it follows the first robot into, up to ``behind[id]`` (stations the
        first no longer needs).
        """
        tr = self.tracks[robot]
        if limit >= tr.route.n - 1:
            return limit
        spans = []
        for other in self._neighbours(robot):
            pair = self._pairs[_key(robot, other, self.tracks)]
            for s in pair.sections:
                i0, i1 = s.interval(robot)
                if i0 > tr.c and not self._left(other, s):
                    spans.append((i0, i1, behind.get(s.id, -1)))
        moved = True
        while moved:
            moved = False
            for i0, i1, ok in spans:
                if i0 <= limit < i1 and i0 - 1 < limit and limit > ok:
                    limit, moved = i0 - 1, True
        return limit

    def _safe_hold(self, robot: str, c: int) -> int:
        """The last station up to ``c`` where ``robot`` may stand without being in anyone's way.

        A robot that holds must not stand where another robot's remaining route (from its
        progress on) passes, nor within :data:`STAND_OFF` of where that robot will park (the
        last :data:`PARK_ZONE` of its route): it would block that robot, or have no room to go
        round it once it is parked, and robots that wait in each other's routes are the
        deadlocks side-steps cannot undo (no room among them). The route of a robot that passes
        after it at every section of the two still ahead does not count (that robot waits for
        it there anyway; where the order changes between two sections, standing in the first
        would be a deadlock of the two). The robot stops up to
        :data:`STOP_SPAN` short of its hold point, so that whole stretch must be clear.

        Args:
            robot: Robot name (with a route).
            c: The hold station the claims and orders allow.

        Returns:
            A station ``<= c``; ``<= tr.c`` when there is no such place ahead (it waits).
        """
        tr = self.tracks[robot]
        r = tr.route
        unsafe = np.zeros(r.n, dtype=bool)
        for other in self._neighbours(robot):
            ot = self.tracks[other]
            if ot.fixed:
                continue
            key = _key(robot, other, self.tracks)
            pair = self._pairs[key]
            if pair.near is None:
                continue
            near = pair.near if key[0] == robot else pair.near.T
            if pair.hit is not None:
                hit = pair.hit if key[0] == robot else pair.hit.T
                rows = hit[:, ot.p :].any(axis=1)
                ahead = [s for s in pair.sections if s.interval(robot)[1] >= tr.p]
                if all(s.first == robot and not s.stuck for s in ahead):
                    for s in ahead:  # the other waits for it there anyway, and nowhere else
                        rows[s.interval(robot)[0] : s.interval(robot)[1] + 1] = False
                unsafe |= rows
            s_o = ot.route.s
            park = max(ot.p, int(np.searchsorted(s_o, s_o[-1] - PARK_ZONE, side="left")))
            unsafe |= near[:, park:].any(axis=1)
        ks = np.arange(tr.c + 1, c + 1)
        if not len(ks):
            return tr.c
        bad = np.concatenate([[0], np.cumsum(unsafe)])  # unsafe stations before each index
        los = np.searchsorted(r.s, r.s[ks] - STOP_SPAN, side="left")
        ok = ks[bad[ks + 1] - bad[los] == 0]
        return int(ok[-1]) if len(ok) else tr.c

    @staticmethod
    def _back(tr: Track, limit: int, distance: float) -> int:
        """The last station at least ``distance`` before station ``limit`` (at least ``p - 1``)."""
        r = tr.route
        k = int(np.searchsorted(r.s, r.s[limit] - distance, side="right")) - 1
        return max(k, tr.p - 1, tr.c)

    def _neighbours(self, robot: str) -> list[str]:
        """The robots whose routes come near ``robot``'s (a ``near`` matrix), in fleet order."""
        return sorted(self._near[robot], key=lambda n: self.tracks[n].index)

    def _left(self, robot: str, s: SectionState) -> bool:
        """Whether ``robot`` has left section ``s`` (progress past its last station)."""
        tr = self.tracks[robot]
        return not tr.fixed and tr.p > s.interval(robot)[1]

    def _schedule(self) -> None:
        """The fleet's plan of the remaining routes; followed, it orders the sections not entered.

        Priority order: robots whose claims reach past where they stand (they drive already),
        then the longest remaining routes. The plan is followed when every robot with a route
        fits it, none of their remaining routes meets a robot without one (parked or stopped:
        the plan cannot wait for it to step aside), and its predicted end is at most
        :data:`GOOD_PLAN` times the longest remaining route's time. Then a section's order is
        re-decided (:meth:`_first`) while neither robot's claim reaches into it and it was
        not handed over.
        """
        self._scheduled, self._plan_at = self._routes, self._clock
        live = {n: t for n, t in self.tracks.items() if not t.fixed}
        self._timed = {n: (t.route, t.p, Timing.of(t.route.t[t.p :])) for n, t in live.items()}
        hits, meets_fixed = {}, False
        for a, b in self._hits:
            hit = self._pairs[a, b].hit
            if a in live and b in live:
                if hit[live[a].p :, live[b].p :].any():
                    hits[a, b] = hit[live[a].p :, live[b].p :]
            elif a in live:
                meets_fixed |= bool(hit[live[a].p :].any())
            elif b in live:
                meets_fixed |= bool(hit[:, live[b].p :].any())
        order = sorted(live, key=lambda n: (live[n].c <= live[n].p,
                                            live[n].route.t[live[n].p] - live[n].route.t[-1],
                                            live[n].index))  # fmt: skip
        self._plan = plan(order, {n: v[2] for n, v in self._timed.items()}, hits)
        self._follow = False
        if live and len(self._plan.delay) == len(live) and not meets_fixed:
            own = max(v[2].lo[-1] for v in self._timed.values())
            end = max(self._plan.delay[n] + self._timed[n][2].lo[-1] for n in live)
            self._follow = end <= GOOD_PLAN * max(own, 1e-9)
        if not self._follow:
            return
        for a, b in hits:
            ta, tb = live[a], live[b]
            for s in self._pairs[a, b].sections:
                if s.flipped or ta.c >= s.sec.a0 or tb.c >= s.sec.b0:
                    continue
                if self._left(a, s) or self._left(b, s):
                    continue
                first, stuck = self._first(a, b, s.sec, self._pairs[a, b].hit)
                if (first, stuck) != (s.first, s.stuck):
                    s.first, s.stuck = first, stuck
                    self.version += 1

    def _planned_first(self, a: str, b: str, sec: Section) -> str | None:
        """Who passes ``sec`` (a's stations first) first in the followed plan, or None.

        None: the plan is not followed, one of the two is not in it (a route planned since),
        or they would enter at the same time.
        """
        spans = []
        for name, i0, i1 in ((a, sec.a0, sec.a1), (b, sec.b0, sec.b1)):
            timed = self._timed.get(name)
            if not self._follow or timed is None or timed[0] is not self.tracks[name].route:
                return None
            p = timed[1]
            spans.append(self._plan.span(name, timed[2], max(i0 - p, 0), max(i1 - p, 0)))
        (ea, la), (eb, lb) = spans
        if la <= eb or ea < eb:
            return a
        if lb <= ea or eb < ea:
            return b
        return None

    def _pair_up(self, robot: str) -> None:
        """Conflicts, sections and orders of ``robot``'s route with every other robot's."""
        self.version += 1
        self._routes += 1
        for other in self.tracks:
            if other == robot:
                continue
            key = _key(robot, other, self.tracks)
            a, b = key
            ta, tb = self.tracks[a], self.tracks[b]
            hit = conflicts(ta.route, tb.route, self.radius, self.step)
            near = conflicts(ta.route, tb.route, self.radius + STAND_OFF / 2.0, self.step)
            pair = _Pair(hit, near=near)
            if hit is None:
                self._hits.discard(key)
            else:
                self._hits.add(key)
            if near is None:
                self._near[robot].discard(other)
                self._near[other].discard(robot)
            else:
                self._near[robot].add(other)
                self._near[other].add(robot)
            if hit is not None and not (ta.fixed and tb.fixed):
                for sec in find_sections(hit):
                    first, stuck = self._first(a, b, sec, hit)
                    pair.sections.append(
                        SectionState(next(self._ids), key, sec, first, stuck=stuck)
                    )
            self._pairs[key] = pair

    def _first(self, a: str, b: str, sec: Section, hit: np.ndarray) -> tuple[str, bool]:
        """Who passes section ``sec`` (on a's route first; conflicts ``hit``) first; stuck or not.

        A fixed robot; else the only one that can drive through the section without touching
        the other's claim (neither: stuck); else one whose claim reaches into it; else a robot
        that does not park in it; else the one predicted to reach it first (ties: fleet order).
        """
        ta, tb = self.tracks[a], self.tracks[b]
        if ta.fixed or tb.fixed:
            return (a if ta.fixed else b), False
        (a_lo, a_hi), (b_lo, b_hi) = ta.claim, tb.claim
        pass_a = not hit[ta.p : sec.a1 + 1, b_lo : b_hi + 1].any()
        pass_b = not hit[a_lo : a_hi + 1, tb.p : sec.b1 + 1].any()
        if pass_a != pass_b:
            return (a if pass_a else b), False
        stuck = not pass_a
        planned = self._planned_first(a, b, sec)
        if planned is not None:
            return planned, stuck
        for t, name, i0 in ((ta, a, sec.a0), (tb, b, sec.b0)):
            if t.claim[1] >= i0:
                return name, stuck
        # A robot whose goal lies in the section would stand in it for good: the other passes first.
        ends_a, ends_b = sec.a1 == ta.route.n - 1, sec.b1 == tb.route.n - 1
        if ends_a != ends_b:
            return (b if ends_a else a), stuck
        eta_a = ta.route.t[sec.a0] - ta.route.t[ta.p]
        eta_b = tb.route.t[sec.b0] - tb.route.t[tb.p]
        if abs(eta_a - eta_b) < 1e-9:
            return (a if ta.index < tb.index else b), stuck
        return (a if eta_a < eta_b else b), stuck


def _key(x: str, y: str, tracks: Mapping[str, Track]) -> tuple[str, str]:
    """The pair key: the two robots in the fleet's order."""
    return (x, y) if tracks[x].index < tracks[y].index else (y, x)


def overlapping(spaces: Iterable[Space]) -> bool:
    """Whether any two of ``spaces`` overlap (a test helper).

    Args:
        spaces: Spaces.

    Returns:
        True on any overlap.
    """
    sp = list(spaces)
    return any(a.overlaps(b) for i, a in enumerate(sp) for b in sp[i + 1 :])
