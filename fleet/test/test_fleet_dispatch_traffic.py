"""Traffic rules of the dispatch core alone: robots drive their predicted paths (no ROS).

Each scenario runs the core with :class:`devkit.testing.fleet_traffic_driver.TrafficDrive`:
goals are accepted at once and driven along the controller rollout with feedback poses every
0.2 s. Checked every event: no two robots hold overlapping space, bodies never overlap.
"""

from __future__ import annotations

import math

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from devkit.testing.fleet_traffic_driver import BODY, TrafficDrive
from fleet.core.dispatch import (
    CancelGoal,
    DispatchConfig,
    GoalStatus,
    Result,
    RobotState,
    SendGoal,
    Task,
    TaskAssigned,
)
from fleet.core.report import Outcome
from fleet.core.traffic import body_radius

ON = DispatchConfig(traffic="zones")
OFF = DispatchConfig(traffic=False)


def drive(robots: dict, tasks: list[Task], config: DispatchConfig = ON) -> TrafficDrive:
    """Submit the tasks and drive until every task ended."""
    d = TrafficDrive(Harness(robots=robots, config=config))
    for t in tasks:
        d.submit(t)
    d.run()
    return d


def drive_noting(
    robots: dict, tasks: list[Task], config: DispatchConfig, prefix: str
) -> tuple[TrafficDrive, tuple[float, float, float] | None]:
    """:func:`drive`, noting where the robot of the first goal ``prefix...`` was when it ended."""
    d = TrafficDrive(Harness(robots=robots, config=config))
    for t in tasks:
        d.submit(t)
    pose = None
    while d.h.core.open_tasks:
        d.tick()
        ended = [e for t, e in d.h.ended.items() if t.startswith(prefix)]
        if ended and pose is None:
            pose = d.poses[ended[0].robot]
    return d, pose


def own(d: TrafficDrive) -> dict[str, Outcome]:
    """Outcomes of the submitted (not inserted) tasks."""
    return {t: e.outcome for t, e in d.h.ended.items() if not e.inserted}


def inserted(d: TrafficDrive) -> list[tuple[str, str]]:
    """``(robot, reason)`` of the inserted side-steps."""
    return [(a.robot, a.reason) for a in d.h.of(TaskAssigned, inserted=True)]


def safe(d: TrafficDrive) -> None:
    """No reservation overlap, no body contact, every task ended once."""
    assert d.overlaps == []
    assert d.min_gap > 2 * BODY
    assert not d.h.core.open_tasks


def swap() -> tuple[dict, list[Task]]:
    """Head-on swap of two robots 4 m apart."""
    robots = {"a": (0.0, 0.0, 0.0), "b": (4.0, 0.0, math.pi)}
    tasks = [Task(id="ta", x=4.0, y=0.0, robot="a"),
             Task(id="tb", x=0.0, y=0.0, final_heading=math.pi, robot="b")]  # fmt: skip
    return robots, tasks


def ring(n: int = 8, radius: float = 2.0) -> tuple[dict, list[Task]]:
    """``n`` robots on a circle, each heading for the next one's place."""
    at = [(radius * math.cos(2 * math.pi * i / n), radius * math.sin(2 * math.pi * i / n))
          for i in range(n)]  # fmt: skip
    robots = {f"r{i}": (*at[i], 0.0) for i in range(n)}
    tasks = [Task(id=f"t{i}", x=at[(i + 1) % n][0], y=at[(i + 1) % n][1], robot=f"r{i}")
             for i in range(n)]  # fmt: skip
    return robots, tasks


def test_crossing_one_waits_then_goes() -> None:
    """Paths crossing at the origin: b waits for a (visible), then goes; both reach."""
    robots = {"a": (0.0, -2.0, math.pi / 2), "b": (-2.0, 0.0, 0.0)}
    tasks = [Task(id="ta", x=0.0, y=2.0, final_heading=math.pi / 2, robot="a"),
             Task(id="tb", x=2.0, y=0.0, robot="b")]  # fmt: skip
    d = drive(robots, tasks)
    safe(d)
    assert own(d) == {"ta": Outcome.SUCCEEDED, "tb": Outcome.SUCCEEDED}
    assert d.blocked_seen("b") == [("a",)] and d.blocked_seen("a") == []
    assert inserted(d) == []
    sends = d.h.of(SendGoal)
    assert [s.robot for s in sends] == ["a", "b"]


def test_crossing_traffic_off_both_go_at_once_and_collide() -> None:
    """The old behaviour: both are sent at once and their bodies meet in the middle."""
    robots = {"a": (0.0, -2.0, math.pi / 2), "b": (-2.0, 0.0, 0.0)}
    tasks = [Task(id="ta", x=0.0, y=2.0, final_heading=math.pi / 2, robot="a"),
             Task(id="tb", x=2.0, y=0.0, robot="b")]  # fmt: skip
    d = drive(robots, tasks, OFF)
    assert own(d) == {"ta": Outcome.SUCCEEDED, "tb": Outcome.SUCCEEDED}
    assert d.h.core.reservations is None and d.states and d.blocked_seen("b") == []
    assert d.min_gap < 2 * BODY  # they would have collided


def test_head_on_swap_sidesteps_and_both_reach() -> None:
    """Each waits for the other (a cycle): one side-steps (an inserted goal), both reach."""
    d = drive(*swap())
    safe(d)
    assert own(d) == {"ta": Outcome.SUCCEEDED, "tb": Outcome.SUCCEEDED}
    steps = inserted(d)
    assert len(steps) == 1 and steps[0][1].startswith("traffic side-step to free ")
    stepper = steps[0][0]
    ends = [e for e in d.h.ended.values() if e.inserted]
    assert len(ends) == 1 and ends[0].outcome == Outcome.SUCCEEDED and ends[0].robot == stepper
    # the stepper's own goal comes after its side-step
    order = [s.task for s in d.h.of(SendGoal, robot=stepper)]
    assert order[0].startswith("sidestep-") and order[1] == f"t{stepper}"


def test_ring_of_eight_rotating_one_place() -> None:
    """A ring of waits: one robot side-steps, then they all move up; every goal reached."""
    d = drive(*ring())
    safe(d)
    assert set(own(d).values()) == {Outcome.SUCCEEDED} and len(own(d)) == 8
    assert len(inserted(d)) == 1


def test_parked_idle_robot_on_the_path_sidesteps() -> None:
    """Robot b has no goals and stands on a's path: b side-steps, a reaches its goal."""
    robots = {"a": (0.0, 0.0, 0.0), "b": (2.0, 0.0, 0.0)}
    d = drive(robots, [Task(id="ta", x=4.0, y=0.0, robot="a")])
    safe(d)
    assert own(d) == {"ta": Outcome.SUCCEEDED}
    assert [r for r, _ in inserted(d)] == ["b"]
    assert d.blocked_seen("a") == [("b",)]
    b = next(s for s in d.h.core.status() if s.name == "b")
    assert abs(b.pose[1]) > 2 * BODY  # it stepped off the line


def test_unresolvable_swap_in_a_corridor_fails_both_naming_the_conflict() -> None:
    """A corridor one robot wide: no side-step; both fail naming each other, nobody drives."""
    cfg = DispatchConfig(traffic="zones", traffic_bounds=(-0.5, 4.5, -0.3, 0.3))
    d = drive(*swap(), cfg)
    assert own(d) == {"ta": Outcome.FAILED, "tb": Outcome.FAILED}
    for task in ("ta", "tb"):
        msg = d.h.ended[task].message
        assert "traffic deadlock" in msg and "a waits for b" in msg and "b waits for a" in msg
    assert d.h.of(SendGoal) == []  # never drove into it
    assert all(s.state == RobotState.OUT_OF_SERVICE for s in d.h.core.status())


def past_stopped_b(config: DispatchConfig) -> TrafficDrive:
    """Robot a drives 4 m straight through b, which the operator stopped halfway; run to the end.

    Args:
        config: The dispatch configuration.

    Returns:
        The driver.
    """
    d = TrafficDrive(Harness(robots={"a": (0.0, 0.0, 0.0), "b": (2.0, 0.0, 0.0)}, config=config))
    d.h.step(("cancel_robot", "b"))
    d.submit(Task(id="ta", x=4.0, y=0.0, robot="a"))
    d.run()
    return d


def test_blocked_by_a_robot_out_of_service_fails_the_waiting_robot() -> None:
    """A parked robot that cannot move (out of service) on the path: the waiter fails."""
    d = past_stopped_b(ON)
    assert own(d) == {"ta": Outcome.FAILED}
    assert "blocked by b, which cannot move" in d.h.ended["ta"].message


def test_spacetime_goes_round_a_robot_out_of_service_or_fails_naming_it() -> None:
    """Spacetime: an inserted detour takes a round the stopped b; boxed in by walls, a fails."""
    d = past_stopped_b(DispatchConfig(traffic="spacetime"))
    assert own(d) == {"ta": Outcome.SUCCEEDED}
    (step,) = [t for t in d.h.of(TaskAssigned) if t.inserted]
    assert step.task.startswith("detour-") and "round b" in step.reason
    assert abs(step.y) > 0.4 and d.contacts == 0 and d.min_gap > 2 * BODY
    assert d.overlaps == []
    d = past_stopped_b(DispatchConfig(traffic="spacetime", traffic_bounds=(-0.5, 4.5, -0.3, 0.3)))
    assert own(d) == {"ta": Outcome.FAILED}
    assert "blocked by b, which cannot move" in d.h.ended["ta"].message
    assert "no detour round it is free" in d.h.ended["ta"].message


def test_blocked_robot_status_says_whom_it_waits_for() -> None:
    """While b waits, its status is BLOCKED with waits_for, held and wanted spaces."""
    robots = {"a": (0.0, -2.0, math.pi / 2), "b": (-2.0, 0.0, 0.0)}
    d = TrafficDrive(Harness(robots=robots, config=ON))
    d.submit(Task(id="ta", x=0.0, y=2.0, final_heading=math.pi / 2, robot="a"))
    d.submit(Task(id="tb", x=2.0, y=0.0, robot="b"))
    d.tick()
    status = {s.name: s for s in d.h.core.status()}
    assert status["b"].state == RobotState.BLOCKED and status["b"].waits_for == ("a",)
    assert status["b"].wanted is not None and status["a"].held is not None
    assert status["a"].held.points.shape[0] > 10  # a holds its path
    d.h.step(("cancel_task", "tb"))  # a blocked task cancels at once, nothing sent
    assert d.h.outcome("tb") == Outcome.OPERATOR_CANCELED
    assert d.h.of(SendGoal, robot="b") == []


def test_traffic_off_is_the_old_behaviour() -> None:
    """Traffic off: the swap is sent to both at once, no side-step, no BLOCKED state."""
    d = drive(*swap(), OFF)
    assert own(d) == {"ta": Outcome.SUCCEEDED, "tb": Outcome.SUCCEEDED}
    assert inserted(d) == [] and all(s != RobotState.BLOCKED for _, s, _ in d.states)
    assert [s.robot for s in d.h.of(SendGoal)] == ["a", "b"]
    assert d.min_gap < 2 * BODY


def test_unresolvable_conflict_waits_while_another_robot_drives() -> None:
    """No side-step now, but a third robot drives elsewhere: the pair fails only once it parks."""
    robots, tasks = swap()
    robots["c"] = (0.0, 3.0, 0.0)
    cfg = DispatchConfig(traffic="zones", traffic_bounds=(-0.5, 4.5, -0.3, 0.3))  # side-steps only
    d = drive(robots, [*tasks, Task(id="tc", x=6.0, y=3.0, robot="c")], cfg)
    assert own(d) == {"ta": Outcome.FAILED, "tb": Outcome.FAILED, "tc": Outcome.SUCCEEDED}
    assert d.h.ended["ta"].finished_ros >= d.h.ended["tc"].finished_ros
    assert "traffic deadlock" in d.h.ended["ta"].message


def test_canceled_robot_holds_where_it_really_stops() -> None:
    """Robot a, canceled while driving, brakes ~0.3 m past its last feedback; b may not go there.

    The numbers of a run on the sim: last feedback at x = 0.584, the result's total_distance
    0.684, at rest at x = 0.885. b's path crosses the line 0.48 m past the last feedback, clear of
    a footprint there, through a's body at rest.
    """
    robots = {"a": (0.0, 0.0, 0.0), "b": (3.0, 1.5, -math.pi / 2)}
    d = TrafficDrive(Harness(robots=robots, config=ON))
    d.submit(Task(id="ta", x=8.0, y=0.0, robot="a"))
    core = d.h.core
    while next(s for s in core.status() if s.name == "a").pose[0] < 0.55:
        d.tick()
    last = next(s for s in core.status() if s.name == "a").pose[0]
    d.h.step(("cancel_robot", "a"))
    run = d.runs.pop("a")
    d.poses["a"] = (last + 0.30, 0.0, 0.0)  # where it comes to rest
    d.h.ev(Result, robot="a", goal_id=run.goal_id, status=GoalStatus.CANCELED,
           total_distance=last + 0.10)  # fmt: skip
    assert d.h.outcome("ta") == Outcome.OPERATOR_CANCELED
    x = last + 0.48
    d.submit(Task(id="tb0", x=x, y=1.5, final_heading=-math.pi / 2, robot="b"))
    d.submit(Task(id="tb", x=x, y=-1.5, final_heading=-math.pi / 2, robot="b"))
    d.run()
    # b drives to the start of its crossing, then may not cross a, which cannot move
    assert own(d)["tb"] == Outcome.FAILED and own(d)["tb0"] == Outcome.SUCCEEDED
    assert "blocked by a, which cannot move" in d.h.ended["tb"].message
    assert [s.task for s in d.h.of(SendGoal, robot="b")] == ["tb0"]
    assert d.min_gap > 2 * BODY and d.overlaps == []


def test_goal_behind_waits_for_a_parked_robot_on_either_arc() -> None:
    """robot1 heads back to (0, 1) from (1.5, 1): its arc may swing down onto parked robot2.

    The case of a fleet run: the dispatcher predicted the left turn from the goal pose, the robot
    (stopped within tolerance, yaw -0.00025) turned right and hit robot2, stopped by the operator.
    """
    robots = {"r1": (0.0, 1.0, 0.0), "r2": (0.885, 0.0, 0.0)}
    d = TrafficDrive(Harness(robots=robots, config=ON))
    d.h.step(("cancel_robot", "r2"))
    d.submit(Task(id="go", x=1.5, y=1.0, robot="r1"))
    d.submit(Task(id="back", x=0.0, y=1.0, robot="r1"))
    d.run()
    assert own(d) == {"go": Outcome.SUCCEEDED, "back": Outcome.FAILED}
    assert "blocked by r2, which cannot move" in d.h.ended["back"].message
    assert [s.task for s in d.h.of(SendGoal)] == ["go"]


def test_a_failed_hold_reassigns_a_goal_whose_policy_is_reassign() -> None:
    """Robot b's hold before a crossing is aborted by its server: its own goal (reassign) moves on.

    The hold carries its goal's failure policy; for ``reassign`` it used to carry ``continue``
    and the goal ended with its hold. Now the goal is tried on another robot (here c, idle).
    """
    robots = {"a": (0.0, -2.0, math.pi / 2), "b": (-2.0, 0.0, 0.0), "c": (-2.0, -3.5, 0.0)}
    d = TrafficDrive(Harness(robots=robots, config=DispatchConfig(traffic="spacetime")))
    d.submit(Task(id="ta", x=0.0, y=2.0, final_heading=math.pi / 2, robot="a"))
    d.submit(Task(id="tc", x=-2.0, y=-3.0, robot="c"))
    d.submit(Task(id="tb", x=2.0, y=0.0, on_failure="reassign"))
    while not any(s.task.startswith("hold-") for s in d.h.of(SendGoal, robot="b")):
        d.tick()
    assert d.h.last(TaskAssigned, robot="b", task="tb") is not None
    hold = next(s for s in d.h.of(SendGoal, robot="b") if s.task.startswith("hold-"))
    run = d.runs.pop("b")
    d.h.ev(Result, robot="b", goal_id=run.goal_id, status=GoalStatus.ABORTED)
    assert d.h.outcome(hold.task) == Outcome.FAILED
    assert d.h.outcome("tb") is None  # not ended: tried again elsewhere
    d.run()
    assert own(d) == {"ta": Outcome.SUCCEEDED, "tc": Outcome.SUCCEEDED, "tb": Outcome.SUCCEEDED}
    moved = [a for a in d.h.of(TaskAssigned, task="tb") if a.previous == "b"]
    assert len(moved) == 1 and moved[0].reason.startswith("reassigned after failed on b")
    assert d.h.ended["tb"].robot != "b" and [t.robot for t in d.h.ended["tb"].tries] == ["b"]
    safe(d)


def test_next_route_after_a_failed_goal_starts_wherever_the_robot_braked_to() -> None:
    """A goal aborted at speed: the robot's next route is claimed from all of its stop zone.

    The robot may come to rest up to the braking distance past its last feedback pose (the
    dispatcher's pose of it). Its next goal's route used to start at that pose only, so its claim
    was up to about 0.2 m behind its body; now every point of the zone starts a branch.
    """
    config = DispatchConfig(traffic="spacetime")
    d = TrafficDrive(Harness(robots={"a": (0.0, 0.0, 0.0)}, config=config))
    d.submit(Task(id="t1", x=4.0, y=0.0, robot="a", on_failure="continue"))
    d.submit(Task(id="t2", x=0.0, y=2.0, robot="a"))
    core, co = d.h.core, d.h.core.coordinator
    while next(s for s in core.status() if s.name == "a").pose[0] < 1.0:
        d.tick()
    seen = next(s for s in core.status() if s.name == "a").pose[0]
    run = d.runs.pop("a")
    rest = (seen + 0.2, 0.0)  # braked on past its last feedback pose
    d.poses["a"] = (*rest, 0.0)
    d.h.ev(Result, robot="a", goal_id=run.goal_id, status=GoalStatus.ABORTED)
    assert d.h.outcome("t1") == Outcome.FAILED
    for _ in range(50):
        if co.planned("a", "t2"):
            break
        d.tick()
    starts = co.tracks["a"].route.points[0]  # the first station, claimed from the start
    assert min(math.dist(rest, p) for p in starts) < 0.06
    d.run()
    assert own(d) == {"t1": Outcome.FAILED, "t2": Outcome.SUCCEEDED}


def test_driver_splits_each_robots_time_by_what_it_drove() -> None:
    """The benchmark's split: a robot's seconds until its goal ended, by own / side-step / stand.

    In the head-on swap one robot side-steps (its ``sidestep`` seconds) while the other stands;
    each robot's split adds up to the time from submission to its own goal's end.
    """
    d = TrafficDrive(Harness(robots=swap()[0], config=ON))
    start = d.h.ros
    for t in swap()[1]:
        d.submit(t)
    d.run()
    stepper = inserted(d)[0][0]
    other = "b" if stepper == "a" else "a"
    assert d.split[stepper]["sidestep"] > 1.0 and "sidestep" not in d.split[other]
    assert d.split[other]["stand"] > 1.0
    for robot in ("a", "b"):
        assert d.split[robot]["own"] > 3.0  # 4 m at 0.5 m/s at most
        assert "hold" not in d.split[robot]  # zones insert no holds
        ended = d.h.ended[f"t{robot}"].finished_ros - start
        assert abs(sum(d.split[robot].values()) - ended) <= d.dt + 1e-9


def test_spacetime_lifts_a_hold_once_the_way_is_free() -> None:
    """The second robot at a crossing drives to its hold point; its hold is canceled early.

    Once the first robot has left the crossing the dispatcher cancels the hold goal (a
    ``CancelGoal`` with the reason) while the robot is still well short of its hold point (a
    hold it reached would end within its 0.25 m tolerance); the hold ends as reached with the
    lift in its message, the robot's own goal goes out next, both reach and the bodies never
    touch.
    """
    robots = {"a": (0.0, -2.0, math.pi / 2), "b": (-4.0, 0.0, 0.0)}
    tasks = [Task(id="ta", x=0.0, y=2.0, final_heading=math.pi / 2, robot="a"),
             Task(id="tb", x=2.0, y=0.0, robot="b")]  # fmt: skip
    d, at_end = drive_noting(robots, tasks, DispatchConfig(traffic="spacetime"), "hold-")
    safe(d)
    assert own(d) == {"ta": Outcome.SUCCEEDED, "tb": Outcome.SUCCEEDED}
    (hold,) = [e for t, e in d.h.ended.items() if t.startswith("hold-")]
    assert hold.outcome == Outcome.SUCCEEDED
    assert hold.message == "traffic hold lifted: the way to its goal is free"
    (cancel,) = d.h.of(CancelGoal, robot="b")
    assert cancel.task == hold.task and cancel.reason == hold.message
    assert [s.task for s in d.h.of(SendGoal, robot="b")] == [hold.task, "tb"]
    point = d.h.core._tasks[hold.task].spec
    assert at_end is not None and point.x - at_end[0] > 0.3


@pytest.mark.parametrize(("mode", "quick"), [("spacetime", True), ("zones", False)])
def test_sidestep_of_a_head_on_swap_is_a_quick_yield(mode: str, quick: bool) -> None:
    """Spacetime: the robot that steps aside does so with the quick tolerances, in at most 4.5 s.

    With the server's 0.10 m tolerance the controller crept through its final approach: the
    same step takes 8.3 s (zones keeps it: its stop zones would hold the footprint at the last
    pose, off the held path). Every place within the 0.25 m tolerance of the step frees the
    other robot's path: where the stepper stopped, its body is clear of that path (two
    footprint radii from the line between the two starts).
    """
    d, stopped = drive_noting(*swap(), DispatchConfig(traffic=mode), "sidestep-")
    safe(d)
    assert own(d) == {"ta": Outcome.SUCCEEDED, "tb": Outcome.SUCCEEDED}
    (step,) = [t for t in d.h.core._tasks.values() if t.spec.id.startswith("sidestep-")]
    tolerances = (step.spec.goal_tolerance, step.spec.yaw_tolerance)
    assert tolerances == ((0.25, 0.6) if quick else (None, None))
    end = d.h.ended[step.spec.id]
    assert end.outcome == Outcome.SUCCEEDED
    assert (end.finished_ros - end.started_ros <= 4.5) == quick
    assert stopped is not None
    if quick:  # an exact step ends within the server's 0.10 m of its spot, inside the margin
        assert abs(stopped[1]) >= 2 * body_radius()
