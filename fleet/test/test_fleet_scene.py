"""The live scene builder (ROS-free): shapes per robot, colours, reservations, trails."""

import math

import pytest

from fleet.scene import (
    GOAL_ARROW_LENGTH,
    MAX_RESERVATIONS,
    Kind,
    Reservation,
    RobotScene,
    Trail,
    build_scene,
    robot_color,
    state_color,
)
from fleet.states import RobotEnd, RobotState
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
    """Polygons become closed outlines, points discs; owners' colours; bad shapes raise."""
    robots = [RobotScene(name="a", state="idle"), RobotScene(name="b", state="idle")]
    square = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    res = [
        Reservation("b", square),
        Reservation("b", ((2.0, 2.0),), radius=0.3),
        Reservation("", ((5.0, 5.0),), radius=0.5),
    ]
    outline, disc, other = build_scene(robots, res)
    assert outline.kind == Kind.LINE_STRIP and outline.points[0] == outline.points[-1]
    assert len(outline.points) == 5 and outline.color[:3] == robot_color(1)[:3]
    assert disc.kind == Kind.CYLINDER and disc.scale[:2] == (0.6, 0.6)
    assert outline.id == MAX_RESERVATIONS and disc.id == MAX_RESERVATIONS + 1
    assert other.id == 2 * MAX_RESERVATIONS and other.color[:3] == (0.5, 0.5, 0.5)
    with pytest.raises(ValueError, match="3 vertices or more, got 2"):
        build_scene(robots, [Reservation("a", ((0.0, 0.0), (1.0, 1.0)))])
    with pytest.raises(ValueError, match="needs a radius > 0"):
        build_scene(robots, [Reservation("a", ((0.0, 0.0),))])


def test_trail_samples_by_distance_and_stays_bounded() -> None:
    """Points closer than min_step are dropped; a full trail halves and keeps its last point."""
    trail = Trail(min_step=0.1, max_points=10)
    assert trail.add(0.0, 0.0) and not trail.add(0.05, 0.0) and trail.add(0.1, 0.0)
    assert not trail.add(math.nan, 0.0)
    for k in range(2, 40):
        trail.add(0.1 * k, 0.0)
    assert len(trail.points) <= 10
    assert trail.points[0] == (0.0, 0.0) and trail.points[-1] == pytest.approx((3.9, 0.0))
