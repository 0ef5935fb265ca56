"""Deadlocks of a wait-for graph and side-steps that resolve them (ROS-free).

A waiting robot waits for the robots whose held space its wanted path crosses. A cycle of such
waits among robots that all stand still (the head-on swap, a ring of robots each heading for the
next one's place) never resolves by itself, nor does a wait for a parked robot that has no more
goals. :func:`find_cycle` finds a cycle; :func:`sidestep` finds a position next to a robot that
frees the robots waiting for it, reachable without crossing space anyone else holds;
:func:`detour` a via point that takes a waiting robot round a robot that stays in its way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence

import numpy as np

from fleet.core.traffic.footprint import Space, disc, swept

__all__ = ["DEFAULT_HEADINGS", "describe", "detour", "find_cycle", "sidestep"]

#: Directions tried around a robot for a side-step.
DEFAULT_HEADINGS = 16
#: Side-step distances tried, in footprint radii (the first clears a path through the centre).
DISTANCES = (2.2, 2.6, 3.2, 4.0, 5.0, 6.5)
#: Distances of detour via points from the robot in the way, in footprint radii.
DETOUR_DISTANCES = (2.4, 3.0, 4.0, 5.5)


def find_cycle(waits: Mapping[str, Iterable[str]]) -> list[str] | None:
    """A cycle of the wait-for graph ``waits`` (robot -> robots it waits for), if any.

    Args:
        waits: Edges; nodes missing as keys have no outgoing edge.

    Returns:
        The robots of one cycle in wait order (each waits for the next, the last for the
        first), the cycle reached first from the earliest key; None without a cycle.
    """
    done: set[str] = set()
    for start in waits:
        if start in done:
            continue
        stack: list[tuple[str, list[str]]] = [(start, list(waits.get(start, ())))]
        on_path = {start: 0}
        path = [start]
        while stack:
            node, todo = stack[-1]
            if not todo:
                stack.pop()
                path.pop()
                del on_path[node]
                done.add(node)
                continue
            nxt = todo.pop(0)
            if nxt in on_path:
                return path[on_path[nxt] :]
            if nxt in done:
                continue
            on_path[nxt] = len(path)
            path.append(nxt)
            stack.append((nxt, list(waits.get(nxt, ()))))
    return None


def describe(waits: Mapping[str, Iterable[str]], robots: Sequence[str]) -> str:
    """``a waits for b, b waits for a``: the waits of ``robots``.

    Args:
        waits: The wait-for graph.
        robots: Robots to describe.

    Returns:
        The text.
    """
    return ", ".join(f"{r} waits for {' and '.join(waits.get(r, ()))}" for r in robots)


def sidestep(
    position: tuple[float, float],
    radius: float,
    held: Iterable[Space],
    free: Sequence[Space],
    prefer_free: Sequence[Space] = (),
    bounds: tuple[float, float, float, float] | None = None,
    headings: int = DEFAULT_HEADINGS,
    step: float | None = None,
    path: Callable[[tuple[float, float]], np.ndarray] | None = None,
    slack: float = 0.0,
    yaw: float | None = None,
) -> tuple[float, float] | None:
    """A side-step position for a robot at ``position``.

    A candidate (``headings`` directions at each of :data:`DISTANCES` footprint radii, nearest
    first) is accepted when the straight path to it, and the path ``path`` gives, cross no space
    in ``held`` (the other robots' holdings), the footprint there overlaps none of ``free`` (the
    wanted paths of the robots waiting for this one: the step really frees them) and lies
    inside ``bounds``.
    Candidates that also keep clear of ``prefer_free`` (other waiting robots' wanted paths) win.
    With ``slack`` the robot may stop anywhere within ``slack`` of the candidate (a goal with
    that position tolerance): the footprint checks against ``free``, ``prefer_free`` and
    ``bounds`` then cover every such place (a disc ``slack`` wider). With ``yaw`` (the robot's
    heading) the directions at each distance are tried in the order of the turn they need, the
    least first: the controller turns while it drives, so a step ahead and to the side is
    quicker than one behind.

    Args:
        position: ``(x, y)`` of the robot.
        radius: Footprint radius (m).
        held: Spaces held by every other robot.
        free: Spaces the robot must leave.
        prefer_free: Spaces it should preferably not enter.
        bounds: ``(x_min, x_max, y_min, y_max)`` the footprint must stay inside, or None.
        headings: Directions tried.
        step: Disc spacing of the swept path (default ``radius / 2``).
        path: The positions the robot would drive through to a candidate (e.g. the controller
            rollout), checked last; default the straight segment.
        slack: How far (m) short of the candidate the robot may stop.
        yaw: The robot's heading (rad), or None: directions from 0 counter-clockwise.

    Returns:
        ``(x, y)``, or None when no candidate qualifies.
    """
    held = list(held)
    x0, y0 = position
    fallback = None
    angles = np.arange(headings) * (2.0 * math.pi / headings)
    if yaw is not None:  # the least turn first (ties: the smaller angle)
        turn = np.abs((angles - yaw + math.pi) % (2.0 * math.pi) - math.pi)
        angles = angles[np.lexsort((angles, np.round(turn, 9)))]
    for k in DISTANCES:
        d = k * radius
        for a in angles.tolist():
            c = (x0 + d * math.cos(a), y0 + d * math.sin(a))
            wide = radius + slack
            if bounds is not None and not (
                bounds[0] + wide <= c[0] <= bounds[1] - wide
                and bounds[2] + wide <= c[1] <= bounds[3] - wide
            ):
                continue
            foot = disc(c[0], c[1], wide)
            if any(foot.overlaps(s) for s in free):
                continue
            # The straight segment first (cheap); the rollout bends from it by about 2 %.
            line = swept(np.array([position, c]), radius, step)
            if any(line.overlaps(s) for s in held):
                continue
            if path is not None:
                space = swept(path(c), radius, step)
                if any(space.overlaps(s) for s in held):
                    continue
            if not any(foot.overlaps(s) for s in prefer_free):
                return c
            if fallback is None:
                fallback = c
    return fallback


def detour(
    position: tuple[float, float],
    goal: tuple[float, float],
    radius: float,
    obstacle: Space,
    held: Iterable[Space],
    bounds: tuple[float, float, float, float] | None = None,
    headings: int = DEFAULT_HEADINGS,
    step: float | None = None,
    path: Callable[[tuple[float, float]], np.ndarray] | None = None,
) -> tuple[float, float] | None:
    """A via point that takes a robot at ``position`` round ``obstacle`` to ``goal``.

    Candidates lie round the obstacle's centre (``headings`` directions at each of
    :data:`DETOUR_DISTANCES` footprint radii) and round the robot (at :data:`DISTANCES`: a robot
    close to the obstacle backs away first); one is accepted when its footprint and the path to
    it (straight, then ``path``) cross no space in ``held``, the straight leg from it to ``goal``
    keeps clear of ``obstacle`` and it lies inside ``bounds``. The shortest detour wins.

    Args:
        position: ``(x, y)`` of the waiting robot.
        goal: ``(x, y)`` of its goal.
        radius: Footprint radius (m).
        obstacle: The space of the robot that stays in the way (parked).
        held: Spaces held by every other robot (the obstacle's included).
        bounds: The workspace, as for :func:`sidestep`.
        headings: Directions tried round each centre.
        step: As for :func:`sidestep`.
        path: As for :func:`sidestep` (the rollout to a candidate).

    Returns:
        The via point ``(x, y)``; None without one.
    """
    held = list(held)
    centre = obstacle.points.mean(axis=0)
    angles = np.arange(headings) * (2.0 * math.pi / headings)
    found: list[tuple[float, tuple[float, float]]] = []
    rings = [(centre, k) for k in DETOUR_DISTANCES] + [(position, k) for k in DISTANCES]
    for (cx, cy), k in rings:
        for a in angles.tolist():
            c = (float(cx) + k * radius * math.cos(a), float(cy) + k * radius * math.sin(a))
            if bounds is not None and not (
                bounds[0] + radius <= c[0] <= bounds[1] - radius
                and bounds[2] + radius <= c[1] <= bounds[3] - radius
            ):
                continue
            if swept(np.array([c, goal]), radius, step).overlaps(obstacle):
                continue
            line = swept(np.array([position, c]), radius, step)
            if any(line.overlaps(s) for s in held):
                continue
            found.append((math.dist(position, c) + math.dist(c, goal), c))
    for _, c in sorted(found):
        if path is None or not any(swept(path(c), radius, step).overlaps(s) for s in held):
            return c
    return None
