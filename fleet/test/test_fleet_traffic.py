"""The ROS-free traffic rules: footprint, swept space, reservations, wait cycles, side-steps."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fleet.core.dispatch import Task
from fleet.core.mission import MissionError, load_mission, load_yaml, parse_mission
from fleet.core.report import load_report, plan_mission
from fleet.core.traffic import (
    Reservations,
    body_radius,
    braking_distance,
    disc,
    find_cycle,
    predicted_path,
    sidestep,
    stopping_distance,
    straight_path,
    swept,
)

R = body_radius()


def test_footprint_is_the_half_diagonal_of_the_rosbot_box_plus_the_margin() -> None:
    """0.197 x 0.150 m box: half diagonal 0.1238 m; default margin 0.10 m."""
    assert body_radius(0.0) == pytest.approx(0.5 * math.hypot(0.197, 0.150))
    assert R == pytest.approx(0.1238 + 0.10, abs=1e-4)
    with pytest.raises(ValueError, match="margin"):
        body_radius(-0.1)


def test_footprint_box_is_the_sims_body() -> None:
    """The box is sim_drake's RosbotGeometry.body_size (when the sim package is there)."""
    rosbot = pytest.importorskip("sim_drake.rosbot")
    from fleet.core.traffic import BODY_SIZE

    assert rosbot.RosbotGeometry().body_size[:2] == BODY_SIZE


@pytest.mark.parametrize(
    ("offset", "overlap"),
    [(0.0, True), (2 * R - 0.01, True), (2 * R + 0.05, False), (5.0, False)],
)
def test_swept_segment_covers_the_whole_tube(offset: float, overlap: bool) -> None:
    """A disc beside a swept segment overlaps it exactly when within two radii (mid-segment)."""
    path = swept([(0.0, 0.0), (4.0, 0.0)], R)
    # between two disc centres: the worst place for sampled discs
    x = float(path.points[3:5, 0].mean())
    assert path.overlaps(disc(x, offset, R)) is overlap


def test_swept_space_needs_a_path() -> None:
    """An empty or non-finite path is refused with a clear error."""
    with pytest.raises(ValueError, match="at least one"):
        swept([], R)
    with pytest.raises(ValueError, match="finite"):
        swept([(0.0, math.nan)], R)


def test_crossing_paths_overlap_parallel_lanes_do_not() -> None:
    """Two crossing segments overlap; two lanes 3 radii apart do not."""
    a = swept([(-2.0, 0.0), (2.0, 0.0)], R)
    assert a.overlaps(swept([(0.0, -2.0), (0.0, 2.0)], R))
    assert not a.overlaps(swept([(-2.0, 3 * R), (2.0, 3 * R)], R))


def test_predicted_path_follows_the_rollout_and_ends_on_the_goal() -> None:
    """The controller rollout's positions, from the pose to the goal."""
    task = Task(id="t", x=3.0, y=1.0)
    pts = predicted_path((0.0, 0.0, 0.0), task)
    assert pts.shape[1] == 2 and len(pts) > 20
    assert tuple(pts[0]) == (0.0, 0.0) and tuple(pts[-1]) == (3.0, 1.0)
    # within a footprint of the straight line (the controller bends it a little)
    line = straight_path((0.0, 0.0, 0.0), task)
    u = (line[1] - line[0]) / np.linalg.norm(line[1] - line[0])
    d = np.abs(u[0] * (pts[:, 1] - line[0, 1]) - u[1] * (pts[:, 0] - line[0, 0]))
    assert d.max() < R


def test_goal_straight_behind_predicts_both_turns() -> None:
    """A goal behind: the controller's arc may swing either way; both arcs are predicted."""
    back = Task(id="t", x=0.0, y=1.0)
    pts = predicted_path((1.5, 1.0, 0.0), back)  # the pose the dispatcher has after (1.5, 1)
    cut = np.flatnonzero(np.isnan(pts).all(axis=1))
    assert len(cut) == 1
    assert np.nanmin(pts[:, 1]) < 0.05 and np.nanmax(pts[:, 1]) > 1.95  # down to y 0, up to 2
    # the real robot stopped at (1.405, 1.00003), yaw -0.00025, and swung down: covered
    real = predicted_path((1.405, 1.00003, -0.00025), back)
    real = real[~np.isnan(real).any(axis=1)]  # both of its branches
    space = swept(pts, R)
    assert space.keep > 0 and all(space.overlaps(disc(x, y, 0.01)) for x, y in real[::5])
    # a goal well off the knife edge keeps one rollout
    assert not np.isnan(predicted_path((1.5, 1.0, 0.6), back)).any()


def test_alternative_branch_is_held_until_the_goal_ends() -> None:
    """Progress on the main branch never releases the other branch."""
    res = Reservations({"a": (1.5, 1.0, 0.0)}, R)
    res.reserve("a", res.wanted(predicted_path((1.5, 1.0, 0.0), Task(id="t", x=0.0, y=1.0))))
    up = disc(1.5, 2.0, R)  # on the branch turning left
    down = disc(1.5, 0.0, R)  # on the branch turning right
    assert res.held("a").overlaps(up) and res.held("a").overlaps(down)
    assert res.advance("a", (2.0, 1.5, 0.0))  # it turned left, on the main branch
    assert res.held("a").overlaps(down)
    res.park("a", (0.0, 1.0, 0.0))
    assert not res.held("a").overlaps(down)


def test_stop_holds_the_path_ahead_for_the_stopping_distance() -> None:
    """A goal that ends without success: the path ahead of the last feedback stays held."""
    assert stopping_distance() == pytest.approx(0.5 * (0.5 + 0.5) + 0.5**2 / 2.0)
    assert braking_distance() == pytest.approx(0.5**2 / 2.0 + 0.10)
    res = Reservations({"a": (0.0, 0.0, 0.0)}, R)
    res.reserve("a", res.wanted([(0.0, 0.0), (8.0, 0.0)]))
    res.advance("a", (0.584, 0.0, 0.0))
    res.stop("a", (0.584, 0.0, 0.0), stopping_distance())
    assert not res.driving("a")
    assert res.held("a").overlaps(disc(0.885 + R, 0.0, R))  # the real rest, 0.30 m on
    assert not res.held("a").overlaps(disc(0.584 + 0.625 + 2.1 * R, 0.0, R))  # not farther
    rest = disc(0.885 + R, 0.0, R)
    res.reserve("a", res.wanted([(0.584, 0.0), (0.584, 2.0)]))  # next goal, from the old pose
    assert res.held("a").overlaps(rest)  # the stop zone stays held while it drives
    assert res.advance("a", (0.584, 1.5, 0.0)) and res.held("a").overlaps(rest)
    res.park("a", (0.584, 2.0, 0.0))  # reached: only the footprint
    assert not res.held("a").overlaps(rest) and res.overlapping_pairs() == []
    # with the result's total_distance (0.684 m from the start): the braking distance on
    res.park("a", (0.0, 0.0, 0.0))
    res.reserve("a", res.wanted([(0.0, 0.0), (8.0, 0.0)]))
    res.advance("a", (0.584, 0.0, 0.0))
    res.stop("a", (0.584, 0.0, 0.0), braking_distance(), travelled=0.684)
    assert res.held("a").overlaps(rest)
    assert not res.held("a").overlaps(disc(0.684 + 0.225 + 2.1 * R, 0.0, R))


def test_reservations_release_behind_and_park() -> None:
    """A driving robot's held space shrinks behind it; parked it holds its footprint."""
    res = Reservations({"a": (0.0, 0.0, 0.0), "b": (0.0, 1.0, 0.0)}, R)
    want = res.wanted([(0.0, 0.0), (4.0, 0.0)])
    assert res.blockers("a", want) == ()
    res.reserve("a", want)
    behind = res.wanted([(0.0, 0.5), (0.0, -0.5)])  # crosses a's path at x = 0
    assert res.blockers("b", behind) == ("a",)
    assert res.advance("a", (1.0, 0.0, 0.0))
    assert res.blockers("b", behind) == ()
    assert res.blockers("b", res.wanted([(2.0, 0.5), (2.0, -0.5)])) == ("a",)
    assert not res.advance("a", (1.0, 3.0, 0.0))  # far off its path: nothing released
    res.park("a", (4.0, 0.0, 0.0))
    assert not res.driving("a") and res.blockers("b", res.wanted([(2.0, 0.5), (2.0, -0.5)])) == ()
    assert res.overlapping_pairs() == []


def test_find_cycle() -> None:
    """Head-on pair, ring, chain without a cycle."""
    assert find_cycle({"a": ["b"], "b": ["a"]}) == ["a", "b"]
    ring = {f"r{i}": [f"r{(i + 1) % 8}"] for i in range(8)}
    assert sorted(find_cycle(ring)) == sorted(ring)
    assert find_cycle({"a": ["b"], "b": ["c"], "c": []}) is None
    assert find_cycle({"x": ["a"], "a": ["b"], "b": ["a"]}) == ["a", "b"]


def test_sidestep_frees_the_waiting_path_and_avoids_held_space() -> None:
    """The step leaves the waiting robot's path and crosses nothing another robot holds."""
    want = swept([(-3.0, 0.0), (3.0, 0.0)], R)  # a robot waits to drive through the origin
    held = [disc(0.0, -0.6, R)]  # someone parked just below
    spot = sidestep((0.0, 0.0), R, held=held, free=[want])
    assert spot is not None
    assert not disc(*spot, R).overlaps(want)
    assert not swept([(0.0, 0.0), spot], R).overlaps(held[0])
    assert spot[1] > 0.0


def test_sidestep_with_slack_frees_the_path_wherever_the_robot_stops_short() -> None:
    """With a position tolerance, every place within it of the step frees the waiting path."""
    want = swept([(-3.0, 0.0), (3.0, 0.0)], R)
    exact = sidestep((0.0, 0.0), R, held=[], free=[want])
    spot = sidestep((0.0, 0.0), R, held=[], free=[want], slack=0.25)
    assert exact is not None and spot is not None
    assert math.hypot(*spot) > math.hypot(*exact)  # further out, by the slack at least
    for a in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
        stop = (spot[0] + 0.25 * math.cos(a), spot[1] + 0.25 * math.sin(a))
        assert not disc(*stop, R).overlaps(want)
    # a corridor with room above the path for the exact step only: no step with slack
    assert exact[1] > 0.0
    bounds = (-3.5, 3.5, -0.3, exact[1] + R + 0.01)
    assert sidestep((0.0, 0.0), R, held=[], free=[want], bounds=bounds) is not None
    assert sidestep((0.0, 0.0), R, held=[], free=[want], bounds=bounds, slack=0.25) is None


def test_sidestep_none_in_a_corridor() -> None:
    """In a corridor one robot wide there is no place beside the path."""
    want = swept([(-3.0, 0.0), (3.0, 0.0)], R)
    spot = sidestep((0.0, 0.0), R, held=[], free=[want], bounds=(-3.5, 3.5, -0.3, 0.3))
    assert spot is None


MISSION = """
name: crossing
robots:
  - {name: a, namespace: /a, start: {x: 0.0, y: -2.0, yaw: 1.5708}}
  - {name: b, namespace: /b, start: {x: -2.0, y: 0.0, yaw: 0.0}}
goals:
  a: [{x: 0.0, y: 2.0}]
  b: [{x: 2.0, y: 0.0}]
"""


@pytest.mark.parametrize(
    ("line", "traffic"), [("", True), ("traffic: on\n", True), ("traffic: off\n", False)]
)
def test_mission_traffic_switch(line: str, traffic: bool) -> None:
    """``traffic: on|off`` (YAML booleans), default on; the plan's report records it."""
    mission = parse_mission(load_yaml(MISSION + line))
    assert mission.traffic is traffic


def test_mission_traffic_must_be_on_or_off() -> None:
    """Another value is refused naming the field."""
    with pytest.raises(MissionError, match="traffic"):
        parse_mission(load_yaml(MISSION + "traffic: sometimes\n"))


def test_report_records_traffic_and_old_reports_still_load(tmp_path: Path) -> None:
    """The plan records the switch; a report without the new fields loads (traffic None)."""
    path = tmp_path / "m.yaml"
    path.write_text(MISSION + "traffic: off\n", encoding="utf-8")
    report, _ = plan_mission(load_mission(path), path)
    assert report.traffic is False and report.inserted == [] and report.traffic_bounds is None
    path.write_text(MISSION + "workspace: {x_min: -3, x_max: 3, y_min: -2.5, y_max: 2.5}\n")
    assert plan_mission(load_mission(path), path)[0].traffic_bounds == (-3, 3, -2.5, 2.5)
    data = json.loads(report.model_dump_json())
    del data["traffic"], data["inserted"], data["traffic_bounds"]
    (tmp_path / "old.json").write_text(json.dumps(data), encoding="utf-8")
    old = load_report(tmp_path / "old.json")
    assert old.traffic is None and old.inserted == [] and old.traffic_bounds is None
