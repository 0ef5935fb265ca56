"""Traffic in space and time, ROS-free: routes, critical sections, orders, holds, releases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from devkit.testing.fleet_traffic_instances import line as straight_route
from fleet.core.traffic import body_radius, predicted_path
from fleet.core.traffic.coordinator import ROOM, Coordinator
from fleet.core.traffic.sections import Route, Section, conflicts, find_sections

R = body_radius()  # 0.224 m
STEP = R / 4.0


class _Goal:
    """A goal for :func:`predicted_path`."""

    def __init__(self, x: float, y: float, h: float = 0.0) -> None:
        self.x, self.y, self.final_heading = x, y, h


def line(x0: float, y0: float, x1: float, y1: float) -> Route:
    """The route of a straight segment, stations at most STEP apart, times at 0.5 m/s."""
    return straight_route(x0, y0, x1, y1, STEP)


def test_route_of_a_rollout_keeps_stations_within_a_step_and_times_increase() -> None:
    """Stations of the controller rollout: at most ``step`` apart, first the pose, last the goal."""
    path = predicted_path((0.0, 0.0, 0.0), _Goal(3.0, 1.0))
    r = Route.of_path(path, STEP)
    gaps = np.hypot(*np.diff(r.points[:, 0, :], axis=0).T)
    assert gaps.max() <= STEP + 1e-9
    assert np.all(np.diff(r.t) >= 0.0) and r.t[-1] > 6.0
    assert r.xy(0) == (0.0, 0.0) and math.dist(r.xy(r.n - 1), (3.0, 1.0)) < 1e-9


def test_route_of_a_goal_behind_keeps_both_turns_tick_for_tick() -> None:
    """A goal straight behind: each station holds both arcs (two branches)."""
    r = Route.of_path(predicted_path((0.0, 0.0, 0.0), _Goal(-3.0, 0.0)), STEP)
    assert r.points.shape[1] == 2
    ys = r.points[: r.n // 3, :, 1]
    assert ys[:, 0].max() > 0.3 and ys[:, 1].min() < -0.3  # one swings left, one right


@pytest.mark.parametrize(
    ("a", "b", "count"),
    [
        (line(0.0, -2.0, 0.0, 2.0), line(-2.0, 0.0, 2.0, 0.0), 1),  # a crossing: one section
        (line(-2.0, 0.0, 2.0, 0.0), line(-2.0, 1.0, 2.0, 1.0), 0),  # a lane 1 m away: none
        (line(-2.0, 0.0, 2.0, 0.0), line(-2.0, 0.4, 2.0, 0.4), 1),  # 0.4 m away: one, all along
    ],
)
def test_sections_of_two_lines(a: Route, b: Route, count: int) -> None:
    """Crossing lines meet in one section around the crossing; far parallel lanes never meet."""
    assert len(find_sections(conflicts(a, b, R, STEP))) == count


def test_crossing_section_spans_two_footprints_around_the_crossing() -> None:
    """On both routes the section covers the stations within about 2 R of the crossing."""
    a, b = line(0.0, -2.0, 0.0, 2.0), line(-2.0, 0.0, 2.0, 0.0)
    (s,) = find_sections(conflicts(a, b, R, STEP))
    reach = 2 * math.hypot(R, STEP / 2)
    assert a.s[s.a0] == pytest.approx(2.0 - reach, abs=STEP)
    assert a.s[s.a1] == pytest.approx(2.0 + reach, abs=STEP)
    assert b.s[s.b0] == pytest.approx(2.0 - reach, abs=STEP)


def test_sections_in_crossed_order_are_merged() -> None:
    """Two regions first on one route and second on the other become one section."""
    hit = np.zeros((20, 20), dtype=bool)
    hit[2:4, 15:17] = True
    hit[12:14, 3:5] = True
    assert find_sections(hit) == [Section(2, 13, 3, 16)]
    hit2 = np.zeros((20, 20), dtype=bool)
    hit2[2:4, 2:4] = True
    hit2[12:14, 12:14] = True
    assert find_sections(hit2) == [Section(2, 3, 2, 3), Section(12, 13, 12, 13)]


def crossing() -> Coordinator:
    """Two robots 2 m from a crossing, b planned second."""
    co = Coordinator({"a": (0.0, -2.0), "b": (-2.0, 0.0)}, R)
    co.plan("a", line(0.0, -2.0, 0.0, 2.0), "ta")
    co.plan("b", line(-2.0, 0.0, 2.0, 0.0), "tb")
    return co


def test_crossing_first_goes_whole_second_holds_before_the_section() -> None:
    """The first robot gets its goal; the second a hold point just short of the section.

    a only passes the crossing (its goal is 2 m on): no stand-off from its route there.
    """
    co = crossing()
    assert co.grant("a").kind == "goal"
    g = co.grant("b")
    (sec,) = co.sections()
    assert sec.first == "a" and g.kind == "hold" and g.waits == (("a", sec.id),)
    b0 = sec.interval("b")[0]
    assert g.station < b0 and co.tracks["b"].route.s[b0] - co.tracks["b"].route.s[g.station] < 0.1
    assert g.heading == pytest.approx(0.0) and g.x == pytest.approx(-0.5, abs=0.06)


def test_crossing_release_follows_observed_progress_not_predicted_time() -> None:
    """The second goes on only as the first's feedback shows it passing: behind it, then past.

    Until the first is at the crossing the second waits; while it leaves, the second may follow
    over the stations the first no longer needs (never one its remaining route conflicts with);
    its goal only once the first has left the section.
    """
    co = crossing()
    co.grant("a")
    co.grant("b")
    co.arrive("b")
    for y in np.arange(-2.0, 0.05, 0.25):  # a crawls up to the crossing
        co.advance("a", (0.0, float(y)))
        assert co.grant("b").kind == "wait"
    hit = conflicts(co.tracks["b"].route, co.tracks["a"].route, R, STEP)
    for y in (0.25, 0.5):
        co.advance("a", (0.0, y))
        assert co.grant("b").kind in ("hold", "wait")
        co.arrive("b")
        (b0, b1), pa = co.tracks["b"].claim, co.tracks["a"].p
        assert not hit[b0 : b1 + 1, pa:].any()
    co.advance("a", (0.0, 0.75))
    assert co.grant("b").kind == "goal"
    assert co.conflicting_claims() == []


def test_hold_is_lifted_once_the_first_has_left_and_claims_never_meet() -> None:
    """A robot driving to its hold point takes the rest of its route as soon as it is free.

    While the first robot has not left the section, :meth:`Coordinator.lift` says no and the
    second's claim stays where its hold ends; once the first's progress is past the section,
    the second claims its whole route (its hold goal may end early).
    """
    co = crossing()
    co.grant("a")
    hold = co.grant("b")
    assert hold.kind == "hold"
    for y in np.arange(-2.0, 0.55, 0.25):  # a drives up to and into the crossing
        co.advance("a", (0.0, float(y)))
        assert not co.lift("b")
        assert co.tracks["b"].claim[1] == hold.station
    co.advance("a", (0.0, 0.75))
    assert co.lift("b")
    assert co.tracks["b"].claim == (0, co.tracks["b"].route.n - 1)
    assert co.conflicting_claims() == []
    assert not co.lift("b")  # nothing left to lift
    co.arrive("b")
    assert co.grant("b").kind == "goal"


def test_order_goes_to_the_robot_predicted_first() -> None:
    """The robot nearer the crossing (earlier by its route's times) passes first."""
    co = Coordinator({"a": (0.0, -3.0), "b": (-1.0, 0.0)}, R)
    co.plan("a", line(0.0, -3.0, 0.0, 2.0), "ta")
    co.plan("b", line(-1.0, 0.0, 2.0, 0.0), "tb")
    assert co.sections()[0].first == "b"
    assert co.grant("a").kind == "hold" and co.grant("b").kind == "goal"


def test_tie_goes_to_the_fleet_order() -> None:
    """Equal predicted arrival: the earlier robot of the fleet passes first."""
    co = Coordinator({"b": (-2.0, 0.0), "a": (0.0, -2.0)}, R)
    co.plan("a", line(0.0, -2.0, 0.0, 2.0), "ta")
    co.plan("b", line(-2.0, 0.0, 2.0, 0.0), "tb")
    assert co.sections()[0].first == "b"


def test_robot_parking_in_a_section_passes_second() -> None:
    """A goal inside another robot's path: that robot passes first (the other would park there)."""
    co = Coordinator({"a": (0.0, -1.0), "b": (-3.0, 0.0)}, R)
    co.plan("a", line(0.0, -1.0, 0.0, 0.0), "ta")  # parks on b's lane, and would arrive first
    co.plan("b", line(-3.0, 0.0, 3.0, 0.0), "tb")
    assert co.sections()[0].first == "b"


def test_parked_robot_is_waited_for_with_room_to_step_aside() -> None:
    """A robot standing on the path: the other stops ``ROOM`` earlier than the footprints allow."""
    co = Coordinator({"a": (0.0, 0.0), "b": (-3.0, 0.0)}, R)
    co.plan("b", line(-3.0, 0.0, 3.0, 0.0), "tb")
    g = co.grant("b")
    assert g.kind == "hold" and g.waits[0][0] == "a" and co.waits("b") == ("a",)
    reach = 2 * math.hypot(R, STEP / 2)
    assert -g.x == pytest.approx(reach + ROOM + 0.05, abs=2 * STEP)


def test_order_of_a_first_robot_that_stands_still_is_handed_over() -> None:
    """The first robot waits elsewhere short of the section: the second passes first instead."""
    co = Coordinator({"a": (0.0, -2.0), "b": (-2.0, 0.0), "c": (0.0, -1.0)}, R)
    co.plan("a", line(0.0, -2.0, 0.0, 2.0), "ta")  # c stands in its way
    co.plan("b", line(-2.0, 0.0, 2.0, 0.0), "tb")
    first = next(s for s in co.sections() if set(s.robots) == {"a", "b"})
    assert first.first == "a" and co.grant("b").kind == "hold"  # a has not asked yet
    co.arrive("b")
    assert co.grant("a").kind == "wait" and co.grant("b").kind == "goal"  # a asked, in vain
    assert co.flips == 1 and first.flipped and first.first == "b"


def test_second_inside_a_section_does_not_extend_until_the_first_has_left() -> None:
    """Claims alone would let it creep on; the order keeps it where it is."""
    co = Coordinator({"a": (0.0, -2.0), "b": (-2.0, 0.0)}, R)
    co.plan("a", line(0.0, -2.0, 0.0, 2.0), "ta")
    co.plan("b", line(-2.0, 0.0, 2.0, 0.0), "tb")
    assert co.grant("a").kind == "goal"
    tr = co.tracks["b"]
    (sec,) = co.sections()
    tr.c = sec.interval("b")[0]  # as if it had been granted into the section before
    assert co.grant("b").kind == "wait"


def test_second_follows_the_first_into_a_section_over_what_it_no_longer_needs() -> None:
    """On a shared lane the second claims into the section behind the first, never up to it.

    Its claim (and hold point) ends inside the section, on stations that none of the first's
    remaining stations conflicts with; it goes on as the first's progress releases more.
    """
    co = Coordinator({"a": (0.0, 0.0), "b": (-1.5, 0.0)}, R)
    co.plan("a", line(0.0, 0.0, 4.0, 0.0), "ta")
    co.plan("b", line(-1.5, 0.0, 3.0, 0.0), "tb")
    (sec,) = co.sections()
    assert sec.first == "a" and co.grant("a").kind == "goal"
    g = co.grant("b")
    b0, _ = sec.interval("b")
    assert g.kind == "hold" and g.station < b0  # a still needs the whole section
    hit = conflicts(co.tracks["b"].route, co.tracks["a"].route, R, STEP)
    last = g.station
    for x in (1.0, 2.0, 3.0):
        co.advance("a", (x, 0.0))
        co.arrive("b")
        g = co.grant("b")
        assert g.kind == "hold" and g.station > last and g.station >= b0
        assert g.waits == (("a", sec.id),) and g.x < x - 2 * R
        (c0, c1), pa = co.tracks["b"].claim, co.tracks["a"].p
        assert not hit[c0 : c1 + 1, pa:].any() and co.conflicting_claims() == []
        last = g.station


def test_hold_may_lie_on_the_route_of_a_robot_that_passes_after_it_everywhere() -> None:
    """Robot c passes second at its only section with b (in c's lane): b may hold there.

    c waits for b there anyway; b waits for a, further on, and stands in no section a passes.
    """
    co = Coordinator({"a": (1.5, -2.0), "c": (-3.0, 0.0), "b": (-1.0, 0.0)}, R)
    co.plan("a", line(1.5, -2.0, 1.5, 2.0), "ta")
    co.plan("c", line(-3.0, 0.0, 3.5, 0.0), "tc")
    co.plan("b", line(-1.0, 0.0, 3.0, 0.0), "tb")
    (lane,) = [s for s in co.sections() if set(s.robots) == {"b", "c"}]
    assert lane.first == "b" and co.grant("a").kind == "goal"
    g = co.grant("b")
    assert g.kind == "hold" and g.waits[0][0] == "a" and g.x == pytest.approx(1.0, abs=0.06)
    assert co.conflicting_claims() == []


def test_stop_keeps_the_claimed_path_ahead_for_the_braking_distance() -> None:
    """A goal that ended without success: fixed, claiming its footprint and the path ahead."""
    co = crossing()
    co.grant("a")
    co.advance("a", (0.0, -1.0))
    co.stop("a", (0.0, -1.0), 0.6)
    claimed = co.claimed("a").points
    assert co.tracks["a"].fixed
    assert claimed[:, 1].min() == pytest.approx(-1.0 - STEP, abs=STEP)
    assert claimed[:, 1].max() == pytest.approx(-0.45, abs=STEP)


def test_stop_on_route_claims_only_what_it_claimed_from_its_nearest_station() -> None:
    """A loose stop that succeeded a few cm off its predicted route: no space claimed anew.

    Its last pose lies 0.05 m beside the route (the route was predicted from a pose off the
    robot's by up to the margin); the stop zone starts at the claimed station nearest to it,
    so every disc of the fixed claim is one it claimed already, and no other claim can meet it.
    """
    co = crossing()
    co.grant("a")
    co.advance("a", (0.0, -1.0))
    before = co.claimed("a").points
    co.stop("a", (0.05, -0.9), 0.3, on_route=True)
    after = co.claimed("a").points
    assert co.tracks["a"].fixed
    assert co.stop_zone("a")[0] == pytest.approx((0.0, -0.9), abs=STEP)
    near = np.hypot(*(after[:, None, :] - before[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    assert near.max() < 1e-9  # each disc is one of the claim before
    assert after[:, 1].max() == pytest.approx(-0.6, abs=STEP)
    co.stop("b", (-2.0, 0.05), 0.3)  # a stop that failed: its zone starts at the pose itself
    assert co.tracks["b"].route.xy(0) == (-2.0, 0.05)


def test_claims_never_conflict_in_a_ring() -> None:
    """Eight robots rotating one place: each holds before the next one's start, all move."""
    n, rad = 8, 2.0
    at = [(rad * math.cos(2 * math.pi * i / n), rad * math.sin(2 * math.pi * i / n))
          for i in range(n)]  # fmt: skip
    co = Coordinator({f"r{i}": at[i] for i in range(n)}, R)
    kinds = []
    for i in range(n):
        co.plan(f"r{i}", line(*at[i], *at[(i + 1) % n]), f"t{i}")
    for i in range(n):
        kinds.append(co.grant(f"r{i}").kind)
        assert co.conflicting_claims() == []
    assert set(kinds) == {"hold"}
