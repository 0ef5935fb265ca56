"""Unit tests of the fleet benchmark's metrics (``fleet.outputs.benchmetrics``): stamps, /proc."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from fleet.core.mission import Mission
from fleet.core.traffic import body_radius
from fleet.core.traffic.paths import predicted_path
from fleet.core.traffic.reservations import Reservations
from fleet.outputs.benchmetrics import (
    CONTROL_PERIOD,
    bench_mission,
    cpu_share,
    goal_periods,
    lost_ticks,
    merged_stamps,
    period_error_p99,
    process_kind,
    spread,
    stat_cpu_ticks,
)


def test_goal_periods_keep_the_goal_window_and_drop_same_tick_zero_commands() -> None:
    """Stamps outside the goal are ignored, the terminal zero command's 0 s gap is no period."""
    stamps = [0.95, 1.0, 1.05, 1.10, 1.20, 1.20, 3.0]  # 1.20 twice: last command + zero command
    periods = goal_periods(list(reversed(stamps)), start=0.99, end=1.2)
    assert periods == pytest.approx([0.05, 0.05, 0.10])


def test_the_previous_goals_stop_at_the_send_instant_is_not_a_period() -> None:
    """Goal 2 sent at 8.10, where goal 1's stop is stamped; its first tick at 8.25: no period."""
    stamps = [8.0, 8.05, 8.10, 8.25, 8.30, 8.35]
    assert goal_periods(stamps, start=8.10, end=9.0) == pytest.approx([0.05, 0.05])


def test_goal_periods_need_three_stamps() -> None:
    """Fewer than three stamps inside the goal give no periods."""
    assert len(goal_periods([1.0, 1.05], 0.0, 2.0)) == 0


def test_merged_stamps_count_what_each_source_missed() -> None:
    """A tick missed by one source but seen by the other is not lost; duplicates count once."""
    live = [1.0, 1.05, 1.15, 1.15]  # 1.10 dropped by the observer; 1.15 twice (zero command)
    bag = [1.10, 1.0, 1.05, 1.15 + 1e-12]  # the same stamps, decoded from the bag
    merged, missed = merged_stamps(live, bag)
    assert merged == pytest.approx([1.0, 1.05, 1.10, 1.15])
    assert missed == [1, 0]
    assert lost_ticks(goal_periods(merged, 1.0, 1.15)) == 0
    assert lost_ticks(goal_periods(live, 1.0, 1.15)) == 1
    assert merged_stamps([], [])[1] == [0, 0]


def test_lost_ticks_count_missing_boundaries() -> None:
    """One period loses nothing, two periods one, 3.9 periods three; jitter rounds away."""
    assert lost_ticks([0.05, 0.051, 0.049]) == 0
    assert lost_ticks([0.10]) == 1
    assert lost_ticks([0.05, 0.195]) == 3
    assert lost_ticks([0.05, 0.195, 0.10]) == 4
    assert lost_ticks([]) == 0


def test_lost_ticks_never_negative_for_two_commands_in_one_tick() -> None:
    """A gap well under a period (two commands in one tick) counts 0, not -1."""
    assert lost_ticks([0.01, 0.04, 0.05]) == 0


def test_lost_ticks_of_a_regular_20_hz_loop_with_dropped_ticks() -> None:
    """A 20 Hz stamp train on sim time with 7 boundaries removed loses exactly 7 ticks."""
    stamps = np.round(np.arange(0, 201) * CONTROL_PERIOD, 9)
    kept = np.delete(stamps, [10, 11, 50, 120, 121, 122, 180])
    assert lost_ticks(goal_periods(kept, 0.0, 10.0)) == 7


def test_period_error_p99() -> None:
    """p99 of |gap - 50 ms|, NaN without gaps."""
    gaps = [0.05] * 99 + [0.15]
    assert period_error_p99(gaps) == pytest.approx(0.001, abs=1e-9)
    assert period_error_p99([0.05] * 50 + [0.15] * 50) == pytest.approx(0.1)
    assert math.isnan(period_error_p99([]))


def test_stat_cpu_ticks_counts_from_the_last_parenthesis() -> None:
    """The sum utime + stime (fields 14, 15), also when the command name holds ') ' itself."""
    rest = "S 1 2 3 0 -1 4194560 100 0 0 0 250 40 7 9 20 0 3 0 12345 1000 200"
    assert stat_cpu_ticks(f"4242 (python3) {rest}") == 290
    assert stat_cpu_ticks(f"4242 (odd) name (x) {rest}") == 290
    with pytest.raises(ValueError, match="stat"):
        stat_cpu_ticks("not a stat line")


def test_stat_cpu_ticks_of_this_process_grow_with_work() -> None:
    """On the real /proc/self/stat: a number of ticks that does not decrease after busy work."""
    with open("/proc/self/stat", encoding="ascii") as f:
        before = stat_cpu_ticks(f.read())
    total = 0
    for i in range(2_000_000):
        total += i
    with open("/proc/self/stat", encoding="ascii") as f:
        after = stat_cpu_ticks(f.read())
    assert 0 <= before <= after
    assert total > 0


def test_process_kind_from_the_command_line() -> None:
    """The three children of fleet run by their -m module; anything else is other."""
    py = "/venv/bin/python"
    assert process_kind([py, "-m", "sim_drake.node", "--ros-args", "-p", "x:=1"]) == "sim"
    assert process_kind([py, "-m", "fleet.ros.servers", "/robot1", "/robot2"]) == "servers"
    assert process_kind([py, "-m", "fleet.ros.recorder", "run.mcap"]) == "recorder"
    assert process_kind([py, "-m", "fleet.cli", "run", "m.yaml"]) == "other"
    assert process_kind([]) == "other"


def test_cpu_share_interpolates_at_the_window_edges() -> None:
    """Half a core between samples 1 s apart; a window inside the samples is interpolated."""
    samples = [(100.0, 10.0), (101.0, 10.5), (102.0, 11.0), (103.0, 11.0)]
    assert cpu_share(samples, 100.0, 102.0) == pytest.approx(0.5)
    assert cpu_share(samples, 100.5, 101.5) == pytest.approx(0.5)
    assert cpu_share(samples, 101.0, 103.0) == pytest.approx(0.25)


def test_cpu_share_of_a_process_that_exited_or_started_inside_the_window() -> None:
    """Outside the sampled span the CPU time is the edge sample's (no CPU after the exit)."""
    assert cpu_share([(100.0, 1.0), (101.0, 2.0)], 100.0, 104.0) == pytest.approx(0.25)
    assert cpu_share([(102.0, 1.0), (103.0, 2.0)], 100.0, 104.0) == pytest.approx(0.25)
    assert math.isnan(cpu_share([], 0.0, 1.0))
    assert math.isnan(cpu_share([(0.0, 0.0)], 1.0, 1.0))


def test_spread_ignores_nan() -> None:
    """Min / median / max of the numbers; all NaN when there are none."""
    assert spread([3.0, math.nan, 1.0, 2.0]) == (1.0, 2.0, 3.0)
    assert all(math.isnan(v) for v in spread([math.nan]))


@pytest.mark.parametrize("n", [1, 5, 100])
def test_bench_mission_is_a_valid_mission(n: int) -> None:
    """The benchmark mission loads as a fleet mission with n robots and 2 goals each."""
    mission = Mission.model_validate(bench_mission(n))
    assert len(mission.robots) == n
    assert sum(len(goals) for goals in mission.goals.values()) == 2 * n
    with pytest.raises(ValueError, match="at least 1 robot"):
        bench_mission(0)


def test_bench_mission_is_not_serialised_by_traffic() -> None:
    """No goal's predicted swept path reaches a neighbour wherever it is in the mission.

    For each robot and goal, every other robot may be at its start, at either goal, or driving
    its first or second goal (full path held): none of those blocks it, so all robots drive at
    once (what the benchmark means to measure).
    """
    doc = bench_mission(4)
    radius = body_radius()
    goals = {r: [SimpleNamespace(**g) for g in gs] for r, gs in doc["goals"].items()}
    starts = {r["name"]: (r["start"]["x"], r["start"]["y"], 0.0) for r in doc["robots"]}
    # Pose each goal starts from (the dispatcher predicts from the previous goal's pose).
    origin = {r: [starts[r], (g[0].x, g[0].y, g[0].final_heading)] for r, g in goals.items()}
    paths = {r: [predicted_path(origin[r][k], goals[r][k]) for k in (0, 1)] for r in goals}
    parked = {r: [starts[r], *((g.x, g.y, g.final_heading) for g in goals[r])] for r in goals}
    names = list(goals)
    for me in names:
        for k in (0, 1):
            for other in names:
                if other == me:
                    continue
                for pose in parked[other]:
                    res = Reservations({me: origin[me][k], other: pose}, radius)
                    assert res.blockers(me, res.wanted(paths[me][k])) == (), (me, k, other, pose)
                for j in (0, 1):
                    res = Reservations({me: origin[me][k], other: origin[other][j]}, radius)
                    res.reserve(other, res.wanted(paths[other][j]))
                    assert res.blockers(me, res.wanted(paths[me][k])) == (), (me, k, other, j)
