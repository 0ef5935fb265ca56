"""The live scene builder (ROS-free): shapes per robot, colours, traffic layers, trails."""

import math

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from devkit.testing.fleet_traffic_driver import TrafficDrive
from fleet.core.dispatch import DispatchConfig, Task
from fleet.core.states import RobotEnd, RobotState
from fleet.outputs.scene import (
    DISC_HEIGHT,
    GOAL_ARROW_LENGTH,
    MAX_RESERVATIONS,
    SIDESTEP_COLOR,
    UNKNOWN_STATE_COLOR,
    WANTED_COLOR,
    Kind,
    Reservation,
    RobotScene,
    Trail,
    build_scene,
    robot_color,
    split_state,
    state_color,
    state_label,
    traffic_reservations,
    traffic_sections,
)
from sim_drake.rosbot import RosbotGeometry


def _layers(shapes: list, robot: str) -> dict[str, list]:
    """Shapes of one robot by layer."""
    out: dict[str, list] = {}
    for s in shapes:
        if s.robot == robot:
            out.setdefault(s.ns, []).append(s)
    return out


def test_a_working_robot_has_every_layer_at_its_poses() -> None:
    """Footprint (ROSbot box, state colour), label, goal arrow, queue, trail, predicted path."""
    r = RobotScene(
        name="r1", state=RobotState.ACTIVE, pose=(1.0, 2.0, 0.5), goal=(3.0, 2.0, math.pi / 2),
        queued=((4.0, 0.0, 0.0), (5.0, 1.0, 0.0)), trail=((0.0, 0.0), (1.0, 2.0)),
        predicted=((1.0, 2.0), (2.0, 2.0), (3.0, 2.0)),
    )  # fmt: skip
    layers = _layers(build_scene([r]), "r1")
    (box,) = layers["footprint"]
    assert box.kind == Kind.CUBE and box.pose == (1.0, 2.0, 0.5)
    assert box.scale == RosbotGeometry().body_size == (0.197, 0.150, 0.080)
    assert box.z == pytest.approx(0.04) and box.color == state_color(RobotState.ACTIVE)
    (label,) = layers["name"]
    assert label.kind == Kind.TEXT and label.text == "r1 (active)" and label.pose[:2] == (1.0, 2.0)
    (arrow,) = layers["goal"]
    assert arrow.kind == Kind.ARROW and arrow.pose == (3.0, 2.0, math.pi / 2)
    assert arrow.scale[0] == GOAL_ARROW_LENGTH and arrow.color == robot_color(0)
    spheres, line = sorted(layers["queue"], key=lambda s: s.kind != Kind.SPHERE_LIST)
    assert [p[:2] for p in spheres.points] == [(4.0, 0.0), (5.0, 1.0)]
    assert [p[:2] for p in line.points] == [(3.0, 2.0), (4.0, 0.0), (5.0, 1.0)]  # from the goal
    (trail,) = layers["trail"]
    assert [p[:2] for p in trail.points] == [(0.0, 0.0), (1.0, 2.0)]
    assert len(layers["predicted"][0].points) == 3


def test_ids_are_stable_per_layer_and_unique() -> None:
    """Each robot's shapes carry its fleet index, so a marker keeps its id from frame to frame."""
    robots = [
        RobotScene(name=n, state="idle", pose=(float(i), 0.0, 0.0), goal=(5.0, 0.0, 0.0),
                   queued=((6.0, 0.0, 0.0),))
        for i, n in enumerate(("a", "b", "c"))
    ]  # fmt: skip
    shapes = build_scene(robots)
    keys = [(s.ns, s.id) for s in shapes]
    assert len(keys) == len(set(keys))
    assert {s.id for s in shapes if s.ns == "footprint" and s.robot == "b"} == {1}
    assert [(s.ns, s.id) for s in build_scene(robots)] == keys


def test_missing_data_gives_no_shape() -> None:
    """No pose: no footprint or label; no goal, queue or path: none of those layers."""
    shapes = build_scene([RobotScene(name="r", state="idle")])
    assert shapes == []
    only_pose = build_scene([RobotScene(name="r", state="idle", pose=(0.0, 0.0, 0.0),
                                        trail=((0.0, 0.0),))])  # fmt: skip
    assert {s.ns for s in only_pose} == {"footprint", "name"}  # a one-point trail is no line


def test_footprint_colour_follows_the_state() -> None:
    """Active, done, canceled, aborted and an unknown state each get their colour."""
    states = [RobotState.ACTIVE, RobotEnd.DONE, RobotEnd.CANCELED, RobotEnd.ABORTED, "odd"]
    robots = [RobotScene(name=f"r{i}", state=s, pose=(0.0, float(i), 0.0))
              for i, s in enumerate(states)]  # fmt: skip
    colours = [s.color for s in build_scene(robots) if s.ns == "footprint"]
    assert len(set(colours)) == len(states)
    assert colours[0] == (0.1, 0.8, 0.2, 1.0)  # green while it drives


def test_bad_input_is_named() -> None:
    """Duplicate names and non-finite poses raise, naming the robot."""
    with pytest.raises(ValueError, match="'r' appears twice"):
        build_scene([RobotScene(name="r", state="idle"), RobotScene(name="r", state="idle")])
    with pytest.raises(ValueError, match="robot 'q': goal"):
        build_scene([RobotScene(name="q", state="idle", goal=(math.nan, 0.0, 0.0))])


def test_reservations_layer() -> None:
    """Polygons become closed outlines, disc sets one SPHERE_LIST each; owners' colours."""
    robots = [RobotScene(name="a", state="idle"), RobotScene(name="b", state="idle")]
    square = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    res = [
        Reservation("b", square),
        Reservation("b", ((2.0, 2.0),), radius=0.3),
        Reservation("", ((5.0, 5.0), (5.5, 5.0)), radius=0.5),
        Reservation("b", ((2.0, 2.0), (2.1, 2.0), (2.2, 2.0)), radius=0.3, wanted=True),
    ]
    outline, disc, other, wanted = build_scene(robots, res)
    assert outline.kind == Kind.LINE_STRIP and outline.points[0] == outline.points[-1]
    assert len(outline.points) == 5 and outline.color[:3] == robot_color(1)[:3]
    assert disc.kind == Kind.SPHERE_LIST and disc.scale == (0.6, 0.6, DISC_HEIGHT)
    assert [p[:2] for p in disc.points] == [(2.0, 2.0)] and disc.ns == "reservation"
    assert outline.id == MAX_RESERVATIONS and disc.id == MAX_RESERVATIONS + 1
    assert other.id == 2 * MAX_RESERVATIONS and other.color[:3] == (0.5, 0.5, 0.5)
    assert len(other.points) == 2 and other.scale[0] == 1.0
    # wanted space: its own layer (ids restart there), its own colour, above the held discs
    assert wanted.ns == "wanted" and wanted.id == MAX_RESERVATIONS and len(wanted.points) == 3
    assert wanted.color == WANTED_COLOR != disc.color
    assert wanted.points[0][2] > disc.points[0][2]
    with pytest.raises(ValueError, match="3 vertices or more .*, got 2"):
        build_scene(robots, [Reservation("a", ((0.0, 0.0), (1.0, 1.0)))])
    with pytest.raises(ValueError, match="discs need a radius > 0"):
        build_scene(robots, [Reservation("a", ((0.0, 0.0),), radius=-1.0)])
    with pytest.raises(ValueError, match="reservation 0 of 'a': no disc centre"):
        build_scene(robots, [Reservation("a", (), radius=0.3)])


def test_blocked_robot_label_colour_and_sidestep() -> None:
    """Blocked: magenta footprint, "blocked by" label; a side-step: disc and label, queue line."""
    blocked = RobotScene(name="r1", state=RobotState.BLOCKED, pose=(0.0, 0.0, 0.0),
                         goal=(2.0, 0.0, 0.0), waits_for=("r2", "r3"))  # fmt: skip
    stepping = RobotScene(name="r2", state=RobotState.ACTIVE, pose=(1.0, 0.0, 0.0),
                          queued=((0.0, 0.0, 0.0),), sidestep=(1.0, 0.6))  # fmt: skip
    shapes = build_scene([blocked, stepping])
    one, two = _layers(shapes, "r1"), _layers(shapes, "r2")
    assert one["name"][0].text == "r1 (blocked by r2, r3)"
    assert one["footprint"][0].color == state_color(RobotState.BLOCKED) != UNKNOWN_STATE_COLOR
    assert "sidestep" not in one
    disc, label = sorted(two["sidestep"], key=lambda s: s.kind != Kind.CYLINDER)
    assert disc.kind == Kind.CYLINDER and disc.pose[:2] == (1.0, 0.6) and disc.id == 1
    assert label.kind == Kind.TEXT and label.text == "side-step of r2" and label.id == 3
    assert disc.color == SIDESTEP_COLOR and "goal" not in two
    line = next(s for s in two["queue"] if s.kind == Kind.LINE_STRIP)
    assert [p[:2] for p in line.points] == [(1.0, 0.6), (0.0, 0.0)]  # from the side-step
    with pytest.raises(ValueError, match="robot 'q': side-step"):
        build_scene([RobotScene(name="q", state="idle", sidestep=(math.inf, 0.0))])


def test_state_text_of_a_blocked_robot() -> None:
    """The view's "blocked by r2" is the state "blocked" plus whom it waits for, and back."""
    assert split_state("blocked by r2, r3", ("r2", "r3")) == RobotState.BLOCKED
    assert split_state("active", ()) == "active"
    assert split_state("blocked", ()) == "blocked"
    assert state_label("r1", RobotState.BLOCKED, ("r2",)) == "r1 (blocked by r2)"
    assert state_label("r1", "done") == "r1 (done)"


#: Two robots 2 m before a crossing at the origin.
CROSSING = {"a": (0.0, -2.0, math.pi / 2), "b": (-2.0, 0.0, 0.0)}


def crossing_drive(mode: str, ticks: int) -> TrafficDrive:
    """The real core on the ROS-free driver: a drives through the crossing, b across it.

    Args:
        mode: Traffic mode.
        ticks: Driver ticks (0.1 s) run before returning.

    Returns:
        The driver.
    """
    drive = TrafficDrive(Harness(robots=CROSSING, config=DispatchConfig(traffic=mode)))
    drive.submit(Task(id="ta", x=0.0, y=2.0, final_heading=math.pi / 2, robot="a"))
    drive.submit(Task(id="tb", x=2.0, y=0.0, robot="b"))
    for _ in range(ticks):
        drive.tick()
    return drive


def test_traffic_layers_from_the_dispatch_core() -> None:
    """The real core at a crossing: each robot's held space and b's wanted space, one list each.

    a drives through the crossing, b waits for a (BLOCKED): the scene shows a's held path and
    b's footprint as ``reservation`` SPHERE_LISTs with exactly the core's disc centres and
    radius, and b's wanted path as a ``wanted`` SPHERE_LIST; b's label says whom it waits for.
    """
    drive = crossing_drive("zones", 10)
    a, b = drive.h.core.status()
    assert b.state == RobotState.BLOCKED and b.waits_for == ("a",) and a.wanted is None
    scene = [RobotScene(name=s.name, state=str(s.state), pose=s.pose, waits_for=s.waits_for)
             for s in (a, b)]  # fmt: skip
    shapes = build_scene(scene, traffic_reservations([a, b]))
    held = {s.robot: s for s in shapes if s.ns == "reservation"}
    (wanted,) = [s for s in shapes if s.ns == "wanted"]
    assert set(held) == {"a", "b"} and all(s.kind == Kind.SPHERE_LIST for s in held.values())
    for s, space in ((held["a"], a.held), (held["b"], b.held), (wanted, b.wanted)):
        assert [list(p[:2]) for p in s.points] == space.points.tolist()
        assert s.scale[0] == pytest.approx(2 * space.radius)
    assert len(held["a"].points) > 10 and len(held["b"].points) == 1  # a's path, b's footprint
    assert wanted.robot == "b" and len(wanted.points) > 10
    assert next(s.text for s in shapes if s.ns == "name" and s.robot == "b") == "b (blocked by a)"
    assert len(shapes) == 2 * 2 + 3  # footprint and name each, two held, one wanted
    # traffic off: the core reports no space, the scene has no traffic layer
    off = TrafficDrive(Harness(robots=CROSSING, config=DispatchConfig(traffic=False)))
    assert traffic_reservations(off.h.core.status()) == []


def test_trail_samples_by_distance_and_stays_bounded() -> None:
    """Points closer than min_step are dropped; a full trail halves and keeps its last point."""
    trail = Trail(min_step=0.1, max_points=10)
    assert trail.add(0.0, 0.0) and not trail.add(0.05, 0.0) and trail.add(0.1, 0.0)
    assert not trail.add(math.nan, 0.0)
    for k in range(2, 40):
        trail.add(0.1 * k, 0.0)
    assert len(trail.points) <= 10
    assert trail.points[0] == (0.0, 0.0) and trail.points[-1] == pytest.approx((3.9, 0.0))


def test_sections_and_waits_from_the_spacetime_core() -> None:
    """The real core at a crossing in ``spacetime``: b's section, its order and where b waits.

    a drives through the crossing, b holds before it: the scene has one ``section`` SPHERE_LIST
    (stations near the crossing on both paths) labelled ``section N: a, then b``, and a ``wait``
    disc at b's hold point labelled ``b waits for a at section N``; once a has passed, no section
    is left. The same shapes become ``section``/``wait`` markers of the MarkerArray.
    """
    from builtin_interfaces.msg import Time

    from fleet.ros.markers import marker_array

    drive = crossing_drive("spacetime", 5)
    a, b = drive.h.core.status()
    assert a.sections == () and len(b.sections) == 1 and b.hold_point is not None
    (mark,) = traffic_sections([a, b])
    assert (mark.first, mark.second, mark.hold) == ("a", "b", b.hold_point)
    assert all(math.hypot(*p) < 0.8 for p in mark.points)  # around the crossing
    assert b.hold_point[0] < -0.5 and abs(b.hold_point[1]) < 0.05  # on b's path, short of it
    scene = [RobotScene(name=s.name, state=str(s.state), pose=s.pose) for s in (a, b)]
    shapes = build_scene(scene, traffic_reservations([a, b]), sections=[mark])
    texts = {s.ns: s.text for s in shapes if s.kind == Kind.TEXT and s.ns in ("section", "wait")}
    assert texts == {"section": f"section {mark.id}: a, then b",
                     "wait": f"b waits for a at section {mark.id}"}  # fmt: skip
    (disc,) = [s for s in shapes if s.ns == "wait" and s.kind == Kind.CYLINDER]
    assert disc.pose[:2] == pytest.approx(b.hold_point)
    msg = marker_array(shapes, Time(sec=1))
    assert {m.ns for m in msg.markers} >= {"section", "wait", "reservation"}
    drive.run(limit=60.0)
    assert traffic_sections(drive.h.core.status()) == []
