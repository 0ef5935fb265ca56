"""The fleet's live scene as plain shapes (ROS-free): one builder, several renderers.

:func:`build_scene` turns what the fleet knows about each robot (:class:`RobotScene`: state, pose,
current and queued goals, an inserted side-step, the path travelled, the predicted path, whom it
waits for), the space the traffic rules reserve (:class:`Reservation`: held, or wanted by a
blocked robot; :func:`traffic_reservations` reads them off the dispatch core's status) and the
critical sections of traffic ``spacetime`` with their passing order and the places robots wait
(:class:`SectionMark`, :func:`traffic_sections`) into a
list of :class:`Shape` primitives in the ``odom`` frame. :mod:`fleet.ros.markers` turns them into a
``visualization_msgs/MarkerArray`` (``/fleet/markers``, the Foxglove live view,
:mod:`fleet.ros.live`); ``devkit.live_snapshot`` draws such an array with matplotlib (the README's
picture).

Colours: a robot's footprint is coloured by its state (:data:`STATE_COLORS`, magenta while
blocked); its goals, paths and held space by the robot's own colour (:func:`robot_color`), so
robots stay apart; the space a blocked robot waits for in :data:`WANTED_COLOR`, side-step goals
in :data:`SIDESTEP_COLOR`. Every shape has a stable ``(ns, id)``: ``id`` is the robot's index in
the fleet (times :data:`MAX_RESERVATIONS` for reservations), so a viewer that replaces markers by
id sees the same marker move. The number of shapes is bounded by the number of robots: a
reserved space of any number of discs is one SPHERE_LIST.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from fleet.core.states import RobotEnd, RobotState
from sim_drake.rosbot import RosbotGeometry

XY = tuple[float, float]
"""A point ``(x, y)`` in the odom frame (m)."""

Pose = tuple[float, float, float]
"""``(x, y, yaw)`` in the odom frame (m, m, rad)."""

RGBA = tuple[float, float, float, float]
"""A colour, each channel in ``[0, 1]``."""

#: Footprint colour per robot state (RobotState while it works, RobotEnd once done).
STATE_COLORS: dict[str, RGBA] = {
    RobotState.IDLE: (0.6, 0.6, 0.6, 1.0),
    RobotState.WAITING: (0.0, 0.75, 0.85, 1.0),
    RobotState.BLOCKED: (0.85, 0.15, 0.85, 1.0),
    RobotState.CONFIGURING: (0.0, 0.75, 0.85, 1.0),
    RobotState.SENDING: (0.0, 0.75, 0.85, 1.0),
    RobotState.ACTIVE: (0.1, 0.8, 0.2, 1.0),
    RobotState.ADOPTING: (0.1, 0.8, 0.2, 1.0),
    RobotState.CANCELING: (1.0, 0.8, 0.0, 1.0),
    RobotState.RESYNCING: (1.0, 0.8, 0.0, 1.0),
    RobotState.OUT_OF_SERVICE: (0.9, 0.1, 0.1, 1.0),
    RobotEnd.DONE: (0.1, 0.45, 1.0, 1.0),
    RobotEnd.ABORTED: (0.9, 0.1, 0.1, 1.0),
    RobotEnd.CANCELED: (1.0, 0.55, 0.0, 1.0),
    RobotEnd.TIMEOUT: (0.9, 0.1, 0.1, 1.0),
    RobotEnd.INTERRUPTED: (1.0, 0.55, 0.0, 1.0),
}
#: Footprint colour of a state not in :data:`STATE_COLORS` (e.g. ``waiting for /clock``).
UNKNOWN_STATE_COLOR: RGBA = (0.8, 0.8, 0.8, 1.0)

#: Robot colours (goals, paths, reservations), by the robot's index in the fleet (tab10).
PALETTE: tuple[RGBA, ...] = (
    (0.12, 0.47, 0.71, 1.0),
    (1.0, 0.50, 0.05, 1.0),
    (0.17, 0.63, 0.17, 1.0),
    (0.84, 0.15, 0.16, 1.0),
    (0.58, 0.40, 0.74, 1.0),
    (0.55, 0.34, 0.29, 1.0),
    (0.89, 0.47, 0.76, 1.0),
    (0.50, 0.50, 0.50, 1.0),
    (0.74, 0.74, 0.13, 1.0),
    (0.09, 0.75, 0.81, 1.0),
)

#: Colour of the space a blocked robot waits for (``wanted`` layer).
WANTED_COLOR: RGBA = (0.85, 0.15, 0.85, 0.2)
#: Colour of an inserted side-step goal (``sidestep`` layer).
SIDESTEP_COLOR: RGBA = (1.0, 0.85, 0.0, 0.9)
#: Diameter (m) of a side-step goal's disc.
SIDESTEP_DIAMETER = 0.25
#: Colour of a critical section's stations (``section`` layer, traffic ``spacetime``).
SECTION_COLOR: RGBA = (1.0, 0.45, 0.0, 0.35)
#: Colour of the place where a robot waits before a section (``wait`` layer).
WAIT_COLOR: RGBA = (0.85, 0.15, 0.85, 0.9)
#: Diameter (m) of a wait place's disc.
WAIT_DIAMETER = 0.3
#: Height (m) of a reserved disc (a SPHERE_LIST of flat spheres).
DISC_HEIGHT = 0.01

#: Most reservations drawn per robot (their ids are ``index * MAX_RESERVATIONS + k``).
MAX_RESERVATIONS = 1000
#: Length (m) of a goal arrow (it points along the goal's final heading).
GOAL_ARROW_LENGTH = 0.4
#: Height (m) of the name label above the ground.
LABEL_HEIGHT = 0.35


class Kind(StrEnum):
    """Primitive kinds (the ``visualization_msgs/Marker`` types they become).

    Attributes:
        CUBE: A box at a pose (``scale`` = size).
        ARROW: An arrow at a pose along its yaw (``scale`` = length, shaft width, head width).
        TEXT: A label facing the viewer at a position (``scale[2]`` = text height).
        LINE_STRIP: A polyline through ``points`` (``scale[0]`` = line width).
        SPHERE_LIST: Spheres at ``points`` (``scale`` = diameters).
        CYLINDER: An upright cylinder at a position (``scale`` = diameters, height).
    """

    CUBE = "cube"
    ARROW = "arrow"
    TEXT = "text"
    LINE_STRIP = "line_strip"
    SPHERE_LIST = "sphere_list"
    CYLINDER = "cylinder"


@dataclass(frozen=True)
class Shape:
    """One primitive of the scene (odom frame).

    Attributes:
        ns: Layer: ``footprint``, ``name``, ``goal``, ``sidestep``, ``queue``, ``trail``,
            ``predicted``, ``reservation`` (held space), ``wanted`` (space a blocked robot
            waits for), ``section`` (a critical section and its order) or ``wait`` (where a
            robot waits for one).
        id: Stable id within the layer.
        kind: What to draw.
        robot: The robot it belongs to ("" for none).
        pose: ``(x, y, yaw)`` of the shape (identity for point lists).
        z: Height (m) of the shape's centre.
        scale: Size, by :class:`Kind`.
        color: Colour.
        points: Vertices ``(x, y, z)`` for LINE_STRIP and SPHERE_LIST.
        text: Label of a TEXT shape.
    """

    ns: str
    id: int
    kind: Kind
    robot: str
    pose: Pose = (0.0, 0.0, 0.0)
    z: float = 0.0
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: RGBA = (1.0, 1.0, 1.0, 1.0)
    points: tuple[tuple[float, float, float], ...] = ()
    text: str = ""


@dataclass(frozen=True)
class RobotScene:
    """What the scene shows of one robot.

    Attributes:
        name: Robot name.
        state: Its state text (a :class:`fleet.core.states.RobotState` or :class:`RobotEnd` value).
        pose: Last known pose, None when unknown (nothing but its goals is drawn).
        goal: The current goal ``(x, y, final_heading)``, None without one.
        queued: Queued goals in execution order.
        trail: The path travelled, oldest first.
        predicted: The predicted path to the current goal (e.g. :mod:`fleet.core.eta` rollout
            samples).
        waits_for: Traffic: the robots it waits for (state ``blocked``; the label names them).
        sidestep: Traffic: the current goal is a side-step the dispatcher inserted, to this
            point (``goal`` is then None: a side-step has no submitted heading).
        inserted_label: Text at the inserted goal (default ``side-step of <robot>``; a traffic
            hold: ``hold of r2: waiting for r1 at section 1``).
    """

    name: str
    state: str
    pose: Pose | None = None
    goal: Pose | None = None
    queued: tuple[Pose, ...] = ()
    trail: tuple[XY, ...] = ()
    predicted: tuple[XY, ...] = ()
    waits_for: tuple[str, ...] = ()
    sidestep: XY | None = None
    inserted_label: str = ""


@dataclass(frozen=True)
class Reservation:
    """Space reserved for (or wanted by) a robot: discs of one radius, or a polygon.

    Attributes:
        robot: The robot holding it ("" for none; drawn grey).
        polygon: With ``radius`` > 0 the disc centres ``(x, y)`` (odom frame; e.g. the
            ``points`` of a :class:`fleet.core.traffic.Space`), drawn as one SPHERE_LIST of flat
            discs; with ``radius`` 0 the vertices of a polygon (3 or more), drawn as a closed
            outline.
        radius: Disc radius (m), 0 for a polygon.
        wanted: The space a blocked robot waits for (layer ``wanted``, :data:`WANTED_COLOR`),
            not space it holds (layer ``reservation``, the robot's colour).
    """

    robot: str
    polygon: tuple[XY, ...]
    radius: float = 0.0
    wanted: bool = False


@dataclass(frozen=True)
class SectionMark:
    """A critical section of two robots' predicted paths and its passing order (``spacetime``).

    Attributes:
        id: The section's number (``section 3``; unique in a run).
        first: The robot that passes first.
        second: The robot that passes after it.
        points: Station positions of the section on both paths.
        hold: Where ``second`` waits for ``first`` at it now, or None when it does not wait.
    """

    id: int
    first: str
    second: str
    points: tuple[XY, ...]
    hold: XY | None = None


def traffic_sections(statuses: Sequence[Any]) -> list[SectionMark]:
    """The critical sections ahead and where robots wait for them, from the core's status.

    Args:
        statuses: :class:`fleet.core.dispatch.RobotStatus` per robot (``sections``: the
            sections where it passes second, ``hold_point``: where it waits).

    Returns:
        One mark per section, by id (none with traffic ``zones`` or off).
    """
    out = []
    for s in statuses:
        for v in getattr(s, "sections", ()):
            hold = s.hold_point if v.waiting else None
            out.append(SectionMark(v.id, v.first, v.second, tuple(v.points), hold))
    return sorted(out, key=lambda m: m.id)


def section_shapes(marks: Sequence[SectionMark]) -> list[Shape]:
    """The ``section`` and ``wait`` layers: each section's stations and order, each wait place.

    A section is a SPHERE_LIST of its stations in :data:`SECTION_COLOR` and a label
    ``section 3: r1, then r2`` at its centre (ids ``2 * id`` and ``2 * id + 1``); a robot that
    waits for it gets a disc at its wait place and ``r2 waits for r1 at section 3`` (layer
    ``wait``, same ids).

    Args:
        marks: The sections (:func:`traffic_sections`).

    Returns:
        The shapes.

    Raises:
        ValueError: A section without a station, or a point that is not finite.
    """
    shapes = []
    for m in marks:
        pts = [*m.points, *([m.hold] if m.hold is not None else [])]
        if not m.points or not all(math.isfinite(v) for p in pts for v in p):
            raise ValueError(f"section {m.id}: no station, or a point that is not finite")
        cx = sum(p[0] for p in m.points) / len(m.points)
        cy = sum(p[1] for p in m.points) / len(m.points)
        shapes.append(Shape("section", 2 * m.id, Kind.SPHERE_LIST, m.second,
                            points=_line(m.points, 0.02), scale=(0.1, 0.1, DISC_HEIGHT),
                            color=SECTION_COLOR))  # fmt: skip
        shapes.append(Shape("section", 2 * m.id + 1, Kind.TEXT, m.second, (cx, cy, 0.0), 0.25,
                            (0.0, 0.0, 0.14), SECTION_COLOR[:3] + (1.0,),
                            text=f"section {m.id}: {m.first}, then {m.second}"))  # fmt: skip
        if m.hold is not None:
            hx, hy = float(m.hold[0]), float(m.hold[1])
            shapes.append(Shape("wait", 2 * m.id, Kind.CYLINDER, m.second, (hx, hy, 0.0), 0.01,
                                (WAIT_DIAMETER, WAIT_DIAMETER, 0.02), WAIT_COLOR))  # fmt: skip
            why = f"{m.second} waits for {m.first} at section {m.id}"
            shapes.append(Shape("wait", 2 * m.id + 1, Kind.TEXT, m.second, (hx, hy, 0.0), 0.5,
                                (0.0, 0.0, 0.14), WAIT_COLOR, text=why))  # fmt: skip
    return shapes


def traffic_reservations(statuses: Sequence[Any]) -> list[Reservation]:
    """The traffic state of the dispatch core as reservations: held space, and wanted space.

    Args:
        statuses: :class:`fleet.core.dispatch.RobotStatus` per robot (``name``, ``held`` and
            ``wanted``: a :class:`fleet.core.traffic.Space` or None; both None with traffic off).

    Returns:
        Per robot its held space, then (while it is blocked) the space it waits for.
    """
    out = []
    for s in statuses:
        for space, wanted in ((s.held, False), (s.wanted, True)):
            if space is not None:
                pts = tuple((float(x), float(y)) for x, y in space.points.tolist())
                out.append(Reservation(s.name, pts, float(space.radius), wanted))
    return out


def split_state(state: str, waits_for: Sequence[str]) -> str:
    """A robot's state text without the `` by r2`` a view adds to ``blocked``.

    Args:
        state: The view's state text (``blocked by r2, r3``, ``active``, ...).
        waits_for: The robots it waits for (the core's ``RobotStatus.waits_for``).

    Returns:
        ``blocked`` for a blocked robot that waits for someone, else ``state`` unchanged.
    """
    if waits_for and state.startswith(f"{RobotState.BLOCKED} by "):
        return RobotState.BLOCKED
    return state


def state_label(name: str, state: str, waits_for: Sequence[str] = ()) -> str:
    """The label above a robot: ``r1 (active)``, ``r1 (blocked by r2)``.

    Args:
        name: Robot name.
        state: Its state text.
        waits_for: The robots it waits for (named after ``blocked``).

    Returns:
        The label.
    """
    if state == RobotState.BLOCKED and waits_for:
        state = f"{RobotState.BLOCKED} by {', '.join(waits_for)}"
    return f"{name} ({state})"


def robot_color(index: int) -> RGBA:
    """The colour of the robot at ``index`` in the fleet (cycles through :data:`PALETTE`).

    Args:
        index: 0-based position of the robot in the fleet.

    Returns:
        Its colour.
    """
    return PALETTE[index % len(PALETTE)]


def state_color(state: str) -> RGBA:
    """The footprint colour of a robot state.

    Args:
        state: State text.

    Returns:
        Its colour (:data:`UNKNOWN_STATE_COLOR` for a state without one).
    """
    return STATE_COLORS.get(state, UNKNOWN_STATE_COLOR)


def _faded(color: RGBA, alpha: float) -> RGBA:
    """``color`` with alpha ``alpha``."""
    return (color[0], color[1], color[2], alpha)


def _line(points: Sequence[XY], z: float) -> tuple[tuple[float, float, float], ...]:
    """2-D points lifted to height ``z``."""
    return tuple((float(x), float(y), z) for x, y in points)


def build_scene(
    robots: Sequence[RobotScene],
    reservations: Sequence[Reservation] = (),
    geometry: RosbotGeometry | None = None,
    sections: Sequence[SectionMark] = (),
) -> list[Shape]:
    """Build the fleet's scene: per robot its footprint, name, goals and paths; then reservations.

    Per robot (index ``i`` in ``robots`` is the id of each of its shapes): ``footprint`` (a box
    of the ROSbot body at its pose, coloured by state), ``name`` (name and state above it,
    ``r1 (blocked by r2)`` while blocked), ``goal`` (an arrow at the current goal along its final
    heading), ``sidestep`` (a disc and a ``side-step`` label at an inserted side-step goal),
    ``queue`` (spheres at the queued goals and a line from the current goal through them),
    ``trail`` (the path travelled) and ``predicted`` (the predicted path). A layer without data
    (no pose, no goal, an empty path) has no shape, so a viewer that is told to delete
    everything first shows no stale one.

    Args:
        robots: The robots in the fleet's order.
        reservations: Reserved space (the traffic layer, :func:`traffic_reservations`); a
            reservation of a robot not in ``robots`` is drawn grey.
        geometry: The robot's body (default :class:`sim_drake.rosbot.RosbotGeometry`).
        sections: Critical sections and waits (traffic ``spacetime``, :func:`traffic_sections`),
            drawn last (:func:`section_shapes`).

    Returns:
        The shapes, robots first, in the order above.

    Raises:
        ValueError: Two robots with one name, a pose or goal that is not finite, or a polygon
            reservation with fewer than three vertices (or a disc without a positive radius).
    """
    geometry = geometry or RosbotGeometry()
    length, width, height = geometry.body_size
    index = {}
    shapes: list[Shape] = []
    for i, r in enumerate(robots):
        if r.name in index:
            raise ValueError(f"robot {r.name!r} appears twice in the scene")
        index[r.name] = i
        color = robot_color(i)
        for what, pose in (("pose", r.pose), ("goal", r.goal)):
            if pose is not None and not all(math.isfinite(v) for v in pose):
                raise ValueError(f"robot {r.name!r}: {what} {pose!r} is not finite")
        if r.pose is not None:
            shapes.append(Shape("footprint", i, Kind.CUBE, r.name, r.pose, height / 2,
                                (length, width, height), state_color(r.state)))  # fmt: skip
            shapes.append(Shape("name", i, Kind.TEXT, r.name, (r.pose[0], r.pose[1], 0.0),
                                LABEL_HEIGHT, (0.0, 0.0, 0.18), (1.0, 1.0, 1.0, 1.0),
                                text=state_label(r.name, r.state, r.waits_for)))  # fmt: skip
        if r.goal is not None:
            shapes.append(Shape("goal", i, Kind.ARROW, r.name, r.goal, 0.02,
                                (GOAL_ARROW_LENGTH, 0.05, 0.1), color))  # fmt: skip
        current = r.goal[:2] if r.goal is not None else r.sidestep
        if r.sidestep is not None:
            if not all(math.isfinite(v) for v in r.sidestep):
                raise ValueError(f"robot {r.name!r}: side-step {r.sidestep!r} is not finite")
            step = (float(r.sidestep[0]), float(r.sidestep[1]), 0.0)
            shapes.append(Shape("sidestep", i, Kind.CYLINDER, r.name, step, 0.01,
                                (SIDESTEP_DIAMETER, SIDESTEP_DIAMETER, 0.02),
                                SIDESTEP_COLOR))  # fmt: skip
            shapes.append(Shape("sidestep", len(robots) + i, Kind.TEXT, r.name, step, 0.2,
                                (0.0, 0.0, 0.14), SIDESTEP_COLOR,
                                text=r.inserted_label or f"side-step of {r.name}"))  # fmt: skip
        if r.queued:
            spheres = _line([q[:2] for q in r.queued], 0.05)
            shapes.append(Shape("queue", i, Kind.SPHERE_LIST, r.name, points=spheres,
                                scale=(0.15, 0.15, 0.15), color=_faded(color, 0.6)))  # fmt: skip
            if current is not None:
                spheres = ((float(current[0]), float(current[1]), 0.05), *spheres)
            if len(spheres) > 1:
                shapes.append(Shape("queue", len(robots) + i, Kind.LINE_STRIP, r.name,
                                    points=spheres, scale=(0.02, 0.0, 0.0),
                                    color=_faded(color, 0.4)))  # fmt: skip
        if len(r.trail) > 1:
            shapes.append(Shape("trail", i, Kind.LINE_STRIP, r.name, points=_line(r.trail, 0.01),
                                scale=(0.04, 0.0, 0.0), color=_faded(color, 0.9)))  # fmt: skip
        if len(r.predicted) > 1:
            shapes.append(Shape("predicted", i, Kind.LINE_STRIP, r.name,
                                points=_line(r.predicted, 0.015), scale=(0.02, 0.0, 0.0),
                                color=_faded(color, 0.45)))  # fmt: skip
    shapes += reservation_shapes(reservations, index)
    shapes += section_shapes(sections)
    return shapes


def reservation_shapes(
    reservations: Sequence[Reservation], index: dict[str, int] | None = None
) -> list[Shape]:
    """The ``reservation`` and ``wanted`` layers: one SPHERE_LIST per disc set, outlines.

    Discs (a reservation with a radius) become one SPHERE_LIST of flat discs (diameter
    ``2 * radius``, height :data:`DISC_HEIGHT`) whatever their number; held space in the robot's
    colour, wanted space (``wanted``, a blocked robot's path) in :data:`WANTED_COLOR` slightly
    above it. A polygon becomes a closed LINE_STRIP.

    Args:
        reservations: Reserved space.
        index: Robot name to fleet index (colour and id block); a robot not in it is grey, in
            the block after the last robot.

    Returns:
        One shape per reservation (at most :data:`MAX_RESERVATIONS` per robot and layer; more
        raise).

    Raises:
        ValueError: A polygon with fewer than three vertices, discs without a positive finite
            radius, no disc, a non-finite vertex, or too many reservations for one robot.
    """
    index = index or {}
    spare = max(index.values(), default=-1) + 1
    counts: dict[tuple[int, bool], int] = {}
    shapes = []
    for k, res in enumerate(reservations):
        owner = index.get(res.robot, spare)
        color = robot_color(owner) if res.robot in index else (0.5, 0.5, 0.5, 1.0)
        n = counts[owner, res.wanted] = counts.get((owner, res.wanted), -1) + 1
        if n >= MAX_RESERVATIONS:
            raise ValueError(f"more than {MAX_RESERVATIONS} reservations of {res.robot!r}")
        sid = owner * MAX_RESERVATIONS + n
        ns = "wanted" if res.wanted else "reservation"
        where = f"reservation {k} of {res.robot!r}"
        if not all(math.isfinite(v) for p in res.polygon for v in p):
            raise ValueError(f"{where}: vertex not finite")
        if res.radius != 0.0:
            if not (math.isfinite(res.radius) and res.radius > 0.0):
                raise ValueError(f"{where}: discs need a radius > 0, got {res.radius!r}")
            if not res.polygon:
                raise ValueError(f"{where}: no disc centre")
            d = 2.0 * res.radius
            z, fill = (0.01, WANTED_COLOR) if res.wanted else (0.005, _faded(color, 0.25))
            shapes.append(Shape(ns, sid, Kind.SPHERE_LIST, res.robot, scale=(d, d, DISC_HEIGHT),
                                points=_line(res.polygon, z), color=fill))  # fmt: skip
        elif len(res.polygon) >= 3:
            ring = _line([*res.polygon, res.polygon[0]], 0.005)
            shapes.append(Shape(ns, sid, Kind.LINE_STRIP, res.robot, points=ring,
                                scale=(0.03, 0.0, 0.0), color=_faded(color, 0.7)))  # fmt: skip
        else:
            raise ValueError(
                f"{where}: a polygon needs 3 vertices or more (or discs a radius > 0), "
                f"got {len(res.polygon)}"
            )
    return shapes


@dataclass
class Trail:
    """The path a robot travelled, sampled every ``min_step`` metres, at most ``max_points``.

    When full, every other point is dropped (the trail keeps its whole extent, coarser).

    Attributes:
        min_step: Distance (m) from the last point below which a pose is not kept.
        max_points: Most points kept.
        points: The kept points, oldest first.
    """

    min_step: float = 0.05
    max_points: int = 2000
    points: list[XY] = field(default_factory=list)

    def add(self, x: float, y: float) -> bool:
        """Keep a position if it is finite and far enough from the last one kept.

        Args:
            x: Position x (m, odom).
            y: Position y (m, odom).

        Returns:
            True when it was kept.
        """
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        if self.points:
            lx, ly = self.points[-1]
            if math.hypot(x - lx, y - ly) < self.min_step:
                return False
        self.points.append((x, y))
        if len(self.points) > self.max_points:
            last = self.points[-1]
            self.points = self.points[::2]
            if self.points[-1] != last:
                self.points.append(last)
        return True
