"""Footprint contact (``sim_drake.contact``) and the reduced model's bump rule, without ROS.

The reference for many robots is a brute force written independently of the module: clearance by
polygon clipping (overlap) and by sampled vertex-edge distances over every pair in a Python loop.
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from sim_drake.contact import Footprint, corners, detect
from sim_drake.diagram import SimConfig, build_fleet_diagram, command_vector
from sim_drake.plant import ReducedModelParams, bump_stop, reduced_step
from sim_drake.rosbot import DiffDriveParams, ImuParams, RosbotGeometry

BOX = Footprint.from_geometry()
L, W = 0.197, 0.150


def test_footprint_is_the_rosbot_body_box() -> None:
    """0.197 x 0.150 m from the geometry, half diagonal ~0.1227 m."""
    assert (BOX.length, BOX.width) == RosbotGeometry().body_size[:2] == (L, W)
    assert BOX.half_diagonal == pytest.approx(0.5 * math.hypot(L, W))


def test_head_on_overlap_gives_depth_normal_and_midpoint() -> None:
    """Two boxes nose to nose, 7 mm overlap: depth, normal +x, point between them."""
    c = detect(np.array([[0.0, 0.0, 0.0], [L - 0.007, 0.0, math.pi]]))
    assert (c.first.tolist(), c.second.tolist()) == ([0], [1])
    assert c.in_contact.tolist() == [True]
    assert c.penetration[0] == pytest.approx(0.007, abs=1e-12)
    assert c.clearance[0] == pytest.approx(-0.007, abs=1e-12)
    assert c.normal[0] == pytest.approx([1.0, 0.0], abs=1e-12)
    assert c.point[0] == pytest.approx([0.5 * (L - 0.007), 0.0], abs=1e-12)
    assert c.min_clearance == pytest.approx((-0.007, 0, 1), abs=1e-12)


def test_side_by_side_touching_is_contact_with_zero_depth() -> None:
    """Boxes exactly touching side to side: clearance 0 (contact), penetration 0."""
    c = detect(np.array([[1.0, 2.0, 0.0], [1.0, 2.0 + W, 0.0]]))
    assert c.clearance[0] == pytest.approx(0.0, abs=1e-12)
    assert c.penetration[0] == pytest.approx(0.0, abs=1e-12)
    assert c.point[0] == pytest.approx([1.0, 2.0 + W / 2], abs=1e-12)


def test_separated_boxes_report_the_exact_gap() -> None:
    """A 5 cm gap along x is 5 cm; a diagonal corner-to-corner gap is the corner distance."""
    c = detect(np.array([[0.0, 0.0, 0.0], [L + 0.05, 0.0, 0.0]]))
    assert not c.in_contact[0] and c.clearance[0] == pytest.approx(0.05, abs=1e-12)
    c = detect(np.array([[0.0, 0.0, 0.0], [L + 0.03, W + 0.04, 0.0]]))
    assert c.clearance[0] == pytest.approx(0.05, abs=1e-12)  # the 3-4-5 corner gap
    assert c.penetration[0] == 0.0


def test_rotated_box_corner_into_a_face() -> None:
    """A box turned 45° with its corner 1 cm into the other's face: depth 1 cm, normal +x."""
    reach = 0.5 * (L + W) / math.sqrt(2.0)  # centre to corner along x at 45°
    c = detect(np.array([[0.0, 0.0, 0.0], [L / 2 + reach - 0.01, 0.0, math.pi / 4]]))
    assert c.penetration[0] == pytest.approx(0.01, abs=1e-12)
    assert c.normal[0] == pytest.approx([1.0, 0.0], abs=1e-12)
    # Turned 45°, the circumscribed circles overlap while the boxes are 2 cm apart.
    c = detect(np.array([[0.0, 0.0, 0.0], [L / 2 + reach + 0.02, 0.0, math.pi / 4]]))
    assert c.clearance[0] == pytest.approx(0.02, abs=1e-12)


def test_far_pairs_give_only_a_lower_bound() -> None:
    """Robots 5 m apart are outside the broad phase: d - 2R bounds their gap from below."""
    c = detect(np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.3]]))
    assert len(c.first) == 0 and not c.min_exact
    value, a, b = c.min_clearance
    assert (a, b) == (0, 1) and value == pytest.approx(5.0 - 2 * BOX.half_diagonal)
    assert value <= 5.0 - L  # the true gap is at least this bound
    assert detect(np.zeros((1, 3))).min_clearance == (math.inf, -1, -1)


def _brute_clearance(a: np.ndarray, b: np.ndarray) -> float:
    """Reference: -(least separating shift over the four normals) if overlapping, else min gap."""
    depth = math.inf
    for poly in (a, b):
        for k in range(4):
            edge = poly[(k + 1) % 4] - poly[k]
            axis = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = a @ axis, b @ axis
            # Shortest shift along this axis that separates them, either way.
            depth = min(depth, pa.max() - pb.min(), pb.max() - pa.min())
    if depth > 0:
        return -depth
    best = math.inf
    for p_poly, q_poly in ((a, b), (b, a)):
        for p in p_poly:
            for k in range(4):
                s, e = q_poly[k], q_poly[(k + 1) % 4]
                t = min(1.0, max(0.0, float(np.dot(p - s, e - s) / np.dot(e - s, e - s))))
                best = min(best, float(np.linalg.norm(p - (s + t * (e - s)))))
    return best


def test_many_robots_match_a_brute_force_reference() -> None:
    """60 random robots in 2 m x 2 m: every near pair's clearance equals the brute force."""
    rng = np.random.default_rng(7)
    poses = np.column_stack([rng.uniform(0, 2, (60, 2)), rng.uniform(-math.pi, math.pi, 60)])
    c = detect(poses, margin=0.5)
    box = corners(poses, BOX)
    got = {(int(i), int(j)): v for i, j, v in zip(c.first, c.second, c.clearance, strict=True)}
    touching = 0
    for i in range(60):
        for j in range(i + 1, 60):
            ref = _brute_clearance(box[i], box[j])
            if (i, j) in got:
                assert got[(i, j)] == pytest.approx(ref, abs=1e-12), (i, j)
                touching += ref <= 0
            else:
                assert ref > 0.5  # a pair outside the broad phase is far apart
    assert touching >= 5  # the sample really has contacts
    assert c.min_clearance[0] == pytest.approx(min(got.values()))


def _two_robots(gap: float) -> np.ndarray:
    """State of two robots nose to nose along x with ``gap`` (m) between their boxes, at rest."""
    return np.array([[0.0, 0.0, 0.0, 0.0, 0.0], [L + gap, 0.0, math.pi, 0.0, 0.0]])


def test_bump_stop_blocks_a_deepening_step_and_lets_a_retreat_go() -> None:
    """In contact: the robot pushing in keeps its pose with wheels 0; the one backing off leaves."""
    state = _two_robots(-0.002)
    stepped = state.copy()
    stepped[0, 0] += 0.002  # robot 0 pushes further in
    stepped[1, 0] += 0.002  # robot 1 (facing -x) backs away
    stepped[:, 3:5] = [[10.0, 10.0], [-10.0, -10.0]]
    result = bump_stop(state, stepped, BOX)
    assert result[0].tolist() == [0.0, 0.0, 0.0, 0.0, 0.0]
    assert result[1].tolist() == stepped[1].tolist()


def test_bump_stop_allows_the_first_touch_and_ignores_separate_robots() -> None:
    """Apart before the step: the step that meets is taken; no contact: nothing changes."""
    state = _two_robots(0.001)
    stepped = state.copy()
    stepped[0, 0] += 0.002
    assert bump_stop(state, stepped, BOX).tolist() == stepped.tolist()
    far = _two_robots(1.0)
    assert bump_stop(far, far + 0.01, BOX).tolist() == (far + 0.01).tolist()


def test_bump_stop_blocks_two_robots_that_deepen_only_together() -> None:
    """Touching side by side, both sliding toward each other by half the move each: both stop."""
    state = np.array([[0.0, 0.0, 0.0, 1, 1], [0.0, W, 0.0, 1, 1]])
    stepped = state.copy()
    stepped[0, 1] += 0.001
    stepped[1, 1] -= 0.001
    result = bump_stop(state, stepped, BOX)
    assert result[:, 0:3].tolist() == state[:, 0:3].tolist()
    assert not result[:, 3:5].any()


def test_reduced_step_head_on_robots_stop_at_contact() -> None:
    """Two robots driven head-on at full wheel speed: they meet, stop within a step's travel."""
    params = ReducedModelParams.from_robot(RosbotGeometry(), DiffDriveParams())
    state = _two_robots(0.3)
    command = np.full((2, 2), 0.5 / params.effective_radius)
    for _ in range(1000):  # 4 s
        state = reduced_step(state, command, params, 0.004)
    c = detect(state[:, 0:3])
    assert c.in_contact[0]
    assert c.penetration[0] <= 2 * 0.5 * 0.004 + 1e-9  # at most one step of both robots
    assert np.abs(state[:, 3:5]).max() < command.max()  # the wheels keep being stopped


def test_diagram_monitor_reports_one_contact_start_with_time_and_place() -> None:
    """The fleet diagram's monitor: one start for a head-on meeting, at x = 0.5, sim time ~1.1 s."""
    diagram = build_fleet_diagram(
        np.array([[0.0, 0.0, 0.0], [1.0, 0.0, math.pi]]),
        SimConfig(imu=ImuParams(enabled_noise=False)),
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    monitor = diagram.GetSubsystemByName("contacts")
    starts = []
    for k in range(300):
        t = k * 0.01
        diagram.GetInputPort("command").FixValue(
            context, command_vector(np.full(2, 0.5), np.zeros(2), np.full(2, t))
        )
        simulator.AdvanceTo(t + 0.01)
        starts += monitor.drain()
    assert len(starts) == 1 and monitor.count == 1
    start = starts[0]
    assert (start.first, start.second) == (0, 1)
    assert (start.x, start.y) == pytest.approx((0.5, 0.0), abs=1e-6)
    assert 0.0 < start.penetration <= 0.004
    # 0.4015 m each at 0.5 m/s after the 0.5 s ramp: about 1.05 s of sim time.
    assert 0.9 < start.time < 1.3
    assert monitor.overall.clearance == pytest.approx(-start.penetration)
