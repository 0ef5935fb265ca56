"""Table tests of the ROS-free dispatch core (fleet.core.dispatch): one row per scripted sequence.

Each row is a list of steps for :class:`devkit.testing.fleet_dispatch_harness.Harness` (events
with the times and ids filled in) and what the core must have done. The harness also checks on
every action that no robot has two goals in flight and that no task ends twice. Default fleet:
robot ``a`` at the origin, ``b`` at (10, 0); ``ready`` makes servers discoverable and alive
(feedback, probe answers), the first request follows after the 1 s settle.
"""

from __future__ import annotations

import math
import re
from typing import Any

import pytest

from devkit.testing.fleet_dispatch_harness import Harness
from fleet.core.dispatch import (
    CancelGoal,
    DispatchConfig,
    Dispatcher,
    Feedback,
    GetResult,
    GoalAccepted,
    GoalStatus,
    OperatorCancel,
    Policy,
    RobotState,
    SendGoal,
    SetTolerances,
    Task,
    TaskAssigned,
    TaskSubmitted,
    default_timeout,
    travel_time,
)
from fleet.core.mission import (
    MAX_ANGULAR,
    MAX_LINEAR,
    TIMEOUT_FACTOR,
    TIMEOUT_MARGIN,
    FailurePolicy,
    predicted_travel_time,
)
from fleet.core.report import Outcome

OC = Outcome
S = GoalStatus
READY = ("ready", "a", "b")
SETTLE = ("wait", 1.1)
G = "ab" * 16  # a goal id from a previous run


def sub(task: str, robot: str | None = None, **kw: Any) -> tuple:
    """Step: submit ``task`` (for ``robot``, None = any robot) at (1, 0) unless given."""
    return ("submit", task, {"robot": robot, **kw})


def check(h: Harness, expect: dict[str, Any]) -> None:
    """Assert every expectation of a row on what the harness recorded."""
    for key, want in expect.items():
        if key == "outcomes":
            assert {t: h.outcome(t) for t in want} == want
        elif key == "sends":
            assert [(a.robot, a.task) for a in h.of(SendGoal)] == want
        elif key == "assigned":
            assert {t: h.core.task_robot(t) for t in want} == want
        elif key == "moved":
            assert [(a.task, a.previous, a.robot) for a in h.of(TaskAssigned) if a.previous] == want
        elif key == "cancels":
            assert [(a.robot, a.task, a.goal_id) for a in h.of(CancelGoal)] == want
        elif key == "untouched":
            kinds = (SendGoal, CancelGoal, SetTolerances, GetResult)
            for task in want:
                assert not [a for _, a in h.actions if isinstance(a, kinds) and a.task == task]
        elif key == "messages":
            for task, part in want.items():
                assert part in h.ended[task].message, h.ended[task].message
        elif key == "states":
            got = {s.name: s.state for s in h.core.status()}
            assert {r: got[r] for r in want} == want
        elif key == "open":
            assert sorted(h.core.open_tasks) == sorted(want)
        elif key == "tolerances":
            got = [(a.task, a.goal_tolerance, a.yaw_tolerance) for a in h.of(SetTolerances)]
            assert got == want
        elif key == "tries":
            got = {t: [(x.robot, x.outcome) for x in h.ended[t].tries] for t in want}
            assert got == want
        elif key == "attempts":
            assert {t: h.ended[t].attempts for t in want} == want
        else:
            raise AssertionError(f"unknown expectation {key}")


def run(steps: list[tuple], expect: dict[str, Any], **kw: Any) -> Harness:
    """Run a row and check it."""
    h = Harness(**kw).run(steps)
    check(h, expect)
    return h


# ---------------------------------------------------------------------------------- order
ORDER = {
    "fifo_one_at_a_time": (
        [sub("t1", "a"), sub("t2", "a"), sub("t3", "a"), READY, SETTLE,
         ("run", "a"), ("wait", 0.1), ("run", "a"), ("wait", 0.1), ("run", "a")],
        {"sends": [("a", "t1"), ("a", "t2"), ("a", "t3")],
         "outcomes": {"t1": OC.SUCCEEDED, "t2": OC.SUCCEEDED, "t3": OC.SUCCEEDED}},
    ),
    "next_waits_for_result": (
        [sub("t1", "a"), sub("t2", "a"), READY, SETTLE, ("accept", "a"), ("wait", 20.0)],
        {"sends": [("a", "t1")], "states": {"a": RobotState.ACTIVE}, "open": ["t1", "t2"]},
    ),
    "robots_in_parallel": (
        [sub("t1", "a"), sub("t2", "b"), READY, SETTLE],
        {"sends": [("a", "t1"), ("b", "t2")],
         "states": {"a": RobotState.SENDING, "b": RobotState.SENDING}},
    ),
    "robot_failure_leaves_others": (
        [sub("t1", "a", on_failure="continue"), sub("t2", "b"), READY, SETTLE,
         ("reject", "a"), ("run", "b")],
        {"outcomes": {"t1": OC.REJECTED, "t2": OC.SUCCEEDED}},
    ),
    "settle_before_first_request": (
        [sub("t1", "a"), ("ready", "a"), ("wait", 0.9)],
        {"sends": [], "states": {"a": RobotState.WAITING}},
    ),
}


@pytest.mark.parametrize(("steps", "expect"), ORDER.values(), ids=ORDER.keys())
def test_order(steps: list[tuple], expect: dict[str, Any]) -> None:
    """Per-robot FIFO, one goal at a time, robots independent and in parallel."""
    run(steps, expect)


# ---------------------------------------------------------------------------------- choice
CHOICE = {
    "nearest_robot": (
        [sub("t1", x=1.0), sub("t2", x=9.0)],
        {"assigned": {"t1": "a", "t2": "b"}},
        {},
    ),
    "queue_eta_counts": (
        # a holds a 40 s task: a task near a's start is done sooner by b.
        [sub("t1", "a", x=20.0), sub("t2", x=1.0)],
        {"assigned": {"t1": "a", "t2": "b"}},
        {},
    ),
    "busy_robot_still_best": (
        # a: 6 s to (3, 0), then 2 s on; b: 12 s plus a half turn each way
        [sub("t1", "a", x=3.0), sub("t2", x=4.0)],
        {"assigned": {"t2": "a"}},
        {},
    ),
    "injected_eta_ties_go_first": (
        [sub("t1"), sub("t2"), sub("t3")],
        {"assigned": {"t1": "a", "t2": "b", "t3": "a"}},
        {"eta": lambda pose, task: 5.0},
    ),
    "lost_robot_avoided": (
        [READY, ("gone", "b"), ("wait", 2.5), sub("t1", x=9.0)],
        {"assigned": {"t1": "a"}},
        {},
    ),
    "lost_robot_back_in_use": (
        [READY, ("gone", "b"), ("wait", 2.5), ("ready", "b"), sub("t1", x=9.0)],
        {"assigned": {"t1": "b"}},
        {},
    ),
    "out_of_service_avoided": (
        [("cancel_robot", "a"), sub("t1", x=1.0)],
        {"assigned": {"t1": "b"}},
        {},
    ),
    "no_robot_in_service": (
        [("cancel_all",), sub("t1")],
        {"outcomes": {"t1": OC.SKIPPED}, "messages": {"t1": "no robot in service"},
         "untouched": ["t1"]},
        {},
    ),
    "pinned_to_out_of_service": (
        [("cancel_robot", "a"), sub("t1", "a")],
        {"outcomes": {"t1": OC.SKIPPED}, "messages": {"t1": "robot a is out of service"}},
        {},
    ),
}


@pytest.mark.parametrize(("steps", "expect", "kw"), CHOICE.values(), ids=CHOICE.keys())
def test_robot_choice(steps: list[tuple], expect: dict[str, Any], kw: dict[str, Any]) -> None:
    """"Any robot" tasks go to the earliest predicted completion among robots in service."""
    run(steps, expect, **kw)


def test_eta_gets_queue_end_pose() -> None:
    """The injected ETA sees the pose the robot will be in when the task starts."""
    calls: list[tuple] = []

    def eta(pose: tuple, task: Task) -> float:
        """Record the call; 1 s per task."""
        calls.append((pose, task.id))
        return 1.0

    h = Harness(eta=eta).run([sub("t1", "a", x=3.0, y=4.0, final_heading=1.0), sub("t2")])
    assert ((3.0, 4.0, 1.0), "t2") in calls  # a's candidate start for t2: t1's goal
    assert ((10.0, 0.0, 0.0), "t2") in calls  # b's: its start pose
    status = {s.name: s for s in h.core.status()}
    assert status["a"].queue == ()  # t2 went to b: a 1 + 1 s, b 0 + 1 s
    assert status["b"].current == "t2" and status["b"].predicted_finish == 1.0


# ---------------------------------------------------------------------------------- policies
POLICIES = {
    "continue": (
        [sub("t1", "a", on_failure="continue"), sub("t2", "a"), READY, SETTLE,
         ("reject", "a"), ("wait", 0.1), ("run", "a")],
        {"outcomes": {"t1": OC.REJECTED, "t2": OC.SUCCEEDED},
         "sends": [("a", "t1"), ("a", "t2")]},
    ),
    "abort_robot": (
        [sub("t1", "a", on_failure="abort_robot"), sub("t2", "a"), sub("t3", "b"), READY,
         SETTLE, ("reject", "a"), ("run", "b")],
        {"outcomes": {"t1": OC.REJECTED, "t2": OC.SKIPPED, "t3": OC.SUCCEEDED},
         "messages": {"t2": "robot aborted after task t1"}, "untouched": ["t2"],
         "states": {"a": RobotState.OUT_OF_SERVICE, "b": RobotState.IDLE}},
    ),
    "abort_mission": (
        [sub("t1", "a", on_failure=FailurePolicy.ABORT_MISSION), sub("t2", "a"),
         sub("t3", "b"), sub("t4", "b"), READY, SETTLE, ("accept", "b"), ("reject", "a"),
         ("result", "b", S.CANCELED, False), sub("t5")],
        {"outcomes": {"t1": OC.REJECTED, "t2": OC.SKIPPED, "t3": OC.ABORTED, "t4": OC.SKIPPED,
                      "t5": OC.SKIPPED},
         "cancels": [("b", "t3", f"{2:032x}")],
         "messages": {"t4": "mission aborted by a", "t5": "mission aborted by a"},
         "states": {"a": RobotState.OUT_OF_SERVICE, "b": RobotState.OUT_OF_SERVICE}},
    ),
    "abort_mission_waiting_robot": (
        [sub("t1", "a", on_failure="abort_mission"), sub("t2", "b"), ("ready", "a"), SETTLE,
         ("reject", "a")],
        {"outcomes": {"t1": OC.REJECTED, "t2": OC.ABORTED}, "untouched": ["t2"],
         "messages": {"t2": "(before it was sent)"}},
    ),
    "reassign": (
        [sub("t1", "a", on_failure="reassign"), READY, SETTLE, ("reject", "a"), ("wait", 0.1),
         ("run", "b")],
        {"outcomes": {"t1": OC.SUCCEEDED}, "sends": [("a", "t1"), ("b", "t1")],
         "moved": [("t1", "a", "b")], "tries": {"t1": [("a", OC.REJECTED)]},
         "attempts": {"t1": 2}},
    ),
    "reassign_once_per_robot": (
        [sub("t1", "a", on_failure="reassign"), READY, SETTLE, ("reject", "a"), ("wait", 0.1),
         ("reject", "b"), ("wait", 0.1)],
        {"outcomes": {"t1": OC.REJECTED}, "sends": [("a", "t1"), ("b", "t1")],
         "messages": {"t1": "tried a, b"},
         "tries": {"t1": [("a", OC.REJECTED), ("b", OC.REJECTED)]}},
    ),
    "reassign_robot_goes_on": (
        [sub("t1", "a", on_failure="reassign"), sub("t2", "a"), READY, SETTLE,
         ("result", "a", S.ABORTED, False), ("wait", 0.1)],
        {"sends": [("a", "t1"), ("a", "t2"), ("b", "t1")], "open": ["t1", "t2"]},
    ),
    "reassign_after_lost": (
        [sub("t1", "a", on_failure="reassign"), READY, SETTLE, ("accept", "a"), ("exit", "a"),
         ("wait", 0.1), ("run", "b")],
        {"outcomes": {"t1": OC.SUCCEEDED}, "tries": {"t1": [("a", OC.LOST)]}},
    ),
    "operator_cancel_is_no_failure": (
        [sub("t1", "a", on_failure="abort_robot"), sub("t2", "a"), READY, SETTLE,
         ("accept", "a"), ("cancel_task", "t1"), ("result", "a", S.CANCELED, False),
         ("wait", 0.1)],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED}, "sends": [("a", "t1"), ("a", "t2")]},
    ),
    "canceled_elsewhere_is_failure": (
        [sub("t1", "a", on_failure="abort_robot"), sub("t2", "a"), READY, SETTLE,
         ("accept", "a"), ("result", "a", S.CANCELED, False)],
        {"outcomes": {"t1": OC.CANCELED, "t2": OC.SKIPPED},
         "messages": {"t1": "canceled by another client"}},
    ),
    "aborted_by_server_is_failed": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("result", "a", S.ABORTED, False)],
        {"outcomes": {"t1": OC.FAILED}, "messages": {"t1": "status 6, success=False"}},
    ),
    "succeeded_status_without_success_is_failed": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("result", "a", S.SUCCEEDED, False)],
        {"outcomes": {"t1": OC.FAILED}},
    ),
    "request_error_is_lost": (
        [sub("t1", "a"), READY, SETTLE, ("fail_request", "a")],
        {"outcomes": {"t1": OC.LOST}, "messages": {"t1": "request failed: boom"}},
    ),
}


@pytest.mark.parametrize(("steps", "expect"), POLICIES.values(), ids=POLICIES.keys())
def test_failure_policy(steps: list[tuple], expect: dict[str, Any]) -> None:
    """continue, abort_robot, abort_mission (as the runner) and reassign; outcome mapping."""
    run(steps, expect)


# ---------------------------------------------------------------------------------- failover
FAILOVER = {
    "exited_server_moves_queue_at_once": (
        [sub("t1", "a", on_failure="continue"), sub("q1", x=1.5), sub("q2", x=2.0), READY,
         SETTLE, ("accept", "a"), ("exit", "a"), ("wait", 0.1), ("run", "b"), ("wait", 0.1),
         ("run", "b")],
        {"outcomes": {"t1": OC.LOST, "q1": OC.SUCCEEDED, "q2": OC.SUCCEEDED},
         "moved": [("q1", "a", "b"), ("q2", "a", "b")], "assigned": {"q1": "b", "q2": "b"}},
    ),
    "pinned_tasks_stay": (
        [sub("t1", "a", on_failure="continue"), sub("t2", "a"), sub("q1", x=1.5), READY,
         SETTLE, ("accept", "a"), ("exit", "a"), ("gone", "a"), ("wait", 30.5)],
        {"outcomes": {"t1": OC.LOST, "t2": OC.NO_SERVER}, "moved": [("q1", "a", "b")],
         "untouched": ["t2"]},
    ),
    "silent_server_moves_queue": (
        [sub("t1", "a", on_failure="continue"), sub("q1", x=1.5), READY, SETTLE,
         ("accept", "a"), ("mute", "a"), ("wait", 6.0)],
        {"outcomes": {"t1": OC.LOST}, "moved": [("q1", "a", "b")],
         "messages": {"t1": "silent: no feedback"}},
    ),
    "undiscoverable_while_waiting_moves_current": (
        [READY, ("gone", "a"), sub("q1", x=1.0), ("wait", 2.5), SETTLE, ("run", "b")],
        {"outcomes": {"q1": OC.SUCCEEDED}, "moved": [("q1", "a", "b")],
         "states": {"a": RobotState.IDLE}},
    ),
    "out_of_service_moves_queue": (
        [sub("t1", "a", on_failure="abort_robot"), sub("t2", "a"), sub("q1", x=1.5), READY,
         SETTLE, ("reject", "a"), ("wait", 0.1), ("run", "b")],
        {"outcomes": {"t1": OC.REJECTED, "t2": OC.SKIPPED, "q1": OC.SUCCEEDED},
         "moved": [("q1", "a", "b")]},
    ),
    "no_healthy_robot_keeps_queue": (
        [sub("t1", "a", on_failure="continue"), sub("q1", x=1.5), READY, ("gone", "b"),
         ("wait", 2.5), ("accept", "a"), ("exit", "a"), ("gone", "a"), ("wait", 31.0)],
        {"outcomes": {"t1": OC.LOST, "q1": OC.NO_SERVER}, "moved": [],
         "assigned": {"q1": "a"}},
    ),
}


@pytest.mark.parametrize(("steps", "expect"), FAILOVER.values(), ids=FAILOVER.keys())
def test_failover(steps: list[tuple], expect: dict[str, Any]) -> None:
    """A lost or out-of-service robot hands its queued "any robot" tasks to the others."""
    run(steps, expect)


# ---------------------------------------------------------------------------------- cancels
CANCELS = {
    "queued_task_no_server_call": (
        [sub("t1", "a"), sub("t2", "a"), READY, SETTLE, ("cancel_task", "t2"), ("run", "a"),
         ("wait", 0.5)],
        {"outcomes": {"t1": OC.SUCCEEDED, "t2": OC.OPERATOR_CANCELED}, "untouched": ["t2"],
         "messages": {"t2": "(before it was sent)"}},
    ),
    "queued_task_before_any_server": (
        [sub("t1", "a"), sub("t2", "a"), ("cancel_task", "t2")],
        {"outcomes": {"t2": OC.OPERATOR_CANCELED}, "untouched": ["t2"], "open": ["t1"]},
    ),
    "waiting_task_ends_at_once": (
        [sub("t1", "a"), ("cancel_task", "t1")],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED}, "untouched": ["t1"],
         "states": {"a": RobotState.IDLE}},
    ),
    "running_task_canceled_on_server": (
        [sub("t1", "a"), sub("t2", "a"), READY, SETTLE, ("accept", "a"),
         ("cancel_task", "t1"), ("result", "a", S.CANCELED, False), ("wait", 0.1),
         ("run", "a")],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED, "t2": OC.SUCCEEDED},
         "cancels": [("a", "t1", f"{1:032x}")]},
    ),
    "running_task_reaches_goal_first": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("cancel_task", "t1"),
         ("succeed", "a")],
        {"outcomes": {"t1": OC.SUCCEEDED}},
    ),
    "cancel_during_request_sent_on_accept": (
        [sub("t1", "a"), READY, SETTLE, ("cancel_task", "t1"), ("accept", "a"),
         ("result", "a", S.CANCELED, False)],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED}, "cancels": [("a", "t1", f"{1:032x}")]},
    ),
    "cancel_during_request_then_rejected": (
        [sub("t1", "a"), READY, SETTLE, ("cancel_task", "t1"), ("reject", "a")],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED}, "cancels": [],
         "messages": {"t1": "the server rejected the goal"}},
    ),
    "cancel_never_answered_is_bounded": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("cancel_task", "t1"), ("wait", 5.2)],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED},
         "messages": {"t1": "no result after cancel"}},
    ),
    "cancel_robot": (
        [sub("t1", "a"), sub("t2", "a"), sub("q1", x=1.5), sub("t3", "b"), READY, SETTLE,
         ("accept", "a"), ("cancel_robot", "a"), ("result", "a", S.CANCELED, False),
         sub("t4", "a"), ("wait", 0.1), ("run", "b")],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED, "t2": OC.OPERATOR_CANCELED, "t3": OC.SUCCEEDED,
                      "t4": OC.SKIPPED},
         "moved": [("q1", "a", "b")], "untouched": ["t2", "t4"],
         "states": {"a": RobotState.OUT_OF_SERVICE}, "open": ["q1"]},
    ),
    "cancel_all_interrupted": (
        [sub("t1", "a"), sub("t2", "a"), sub("q1", x=9.0), READY, SETTLE, ("accept", "a"),
         ("cancel_all", OC.INTERRUPTED), ("result", "a", S.CANCELED, False), ("wait", 5.2)],
        {"outcomes": {"t1": OC.INTERRUPTED, "t2": OC.INTERRUPTED, "q1": OC.INTERRUPTED},
         # b's request was never answered: canceled by its id once the cancel bound passed
         "moved": [], "cancels": [("a", "t1", f"{1:032x}"), ("b", "q1", f"{2:032x}")],
         "states": {"a": RobotState.OUT_OF_SERVICE, "b": RobotState.OUT_OF_SERVICE}},
    ),
    "cancel_of_ended_task_is_noop": (
        [sub("t1", "a"), READY, SETTLE, ("run", "a"), ("cancel_task", "t1")],
        {"outcomes": {"t1": OC.SUCCEEDED}, "cancels": []},
    ),
    "cancel_of_adopted_goal_by_id": (
        [sub("t1", "a", goal_id=G, attempts=1), READY, SETTLE, ("cancel_task", "t1"),
         ("result", "a", S.CANCELED, False)],
        {"outcomes": {"t1": OC.OPERATOR_CANCELED}, "cancels": [("a", "t1", G)], "sends": []},
    ),
}


@pytest.mark.parametrize(("steps", "expect"), CANCELS.values(), ids=CANCELS.keys())
def test_cancel(steps: list[tuple], expect: dict[str, Any]) -> None:
    """Operator cancels: queued ends without a server call, running is canceled on the server."""
    run(steps, expect)


# ---------------------------------------------------------------------------------- bounds
BOUNDS = {
    # state reached, then: (earliest, latest) seconds to the end, outcome, message part
    "waiting_no_server": (
        [sub("t1", "a")], RobotState.WAITING, (29.9, 30.2), OC.NO_SERVER, "within 30 s",
    ),
    "configuring_no_answer": (
        [sub("t1", "a", goal_tolerance=0.1), READY, SETTLE], RobotState.CONFIGURING,
        (29.9, 30.2), OC.REJECTED, "could not set the goal's tolerances",
    ),
    "sending_no_answer": (
        # 3 requests 5 s apart, 1 s hold (+ one tick) before each resend
        [sub("t1", "a"), READY, SETTLE], RobotState.SENDING, (17.0, 17.6), OC.NO_SERVER,
        "no answer to 3 goal requests",
    ),
    "active_silent": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("mute", "a")], RobotState.ACTIVE,
        (4.9, 5.5), OC.LOST, "silent",
    ),
    "active_undiscoverable": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("gone", "a")], RobotState.ACTIVE,
        (1.9, 2.2), OC.LOST, "undiscoverable for 2 s",
    ),
    "active_dead_under_paused_clock": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("pause",), ("mute", "a")],
        RobotState.ACTIVE, (29.9, 30.2), OC.LOST, "stood still",
    ),
    "active_timeout_cancel_unanswered": (
        [sub("t1", "a", timeout=10.0), READY, SETTLE, ("accept", "a")], RobotState.ACTIVE,
        (14.9, 15.3), OC.TIMEOUT, "timed out after 10 s: no result after cancel",
    ),
    "adopting_silent": (
        [sub("t1", "a", goal_id=G, attempts=1), READY, SETTLE, ("mute", "a")],
        RobotState.ADOPTING, (4.9, 5.5), OC.LOST, "silent",
    ),
    "canceling_no_result": (
        [sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("cancel_task", "t1")],
        RobotState.CANCELING, (4.9, 5.2), OC.OPERATOR_CANCELED, "no result after cancel",
    ),
    "resyncing_no_answer": (
        [sub("t1", "a", resumed=True, attempts=1), READY, SETTLE], RobotState.RESYNCING,
        (4.9, 5.2), OC.NO_SERVER, "no answer within 5 s to the cancel",
    ),
}


@pytest.mark.parametrize(
    ("steps", "state", "window", "outcome", "part"), BOUNDS.values(), ids=BOUNDS.keys()
)
def test_bounded_exit(
    steps: list[tuple], state: RobotState, window: tuple, outcome: Outcome, part: str
) -> None:
    """Every state with a task ends within its bound when the server never answers."""
    h = Harness().run(steps)
    assert {s.name: s.state for s in h.core.status()}["a"] == state
    t0 = h.now
    h.wait(window[1] - 0.05 + 0.3)
    end = h.ended["t1"]
    ended_at = next(t for t, a in h.actions if a is end)
    assert window[0] <= ended_at - t0 <= window[1]
    assert end.outcome == outcome
    assert part in end.message


def test_paused_clock_live_server_holds() -> None:
    """A paused /clock with a server that answers probes is not a lost server (runner rule)."""
    h = Harness().run([sub("t1", "a", timeout=10.0), READY, SETTLE, ("accept", "a"),
                       ("pause",), ("wait", 60.0)])  # fmt: skip
    assert h.core.open_tasks == ("t1",)
    assert h.of(GetResult, probe=True)  # it was probed


def test_timeout_starts_at_first_clock() -> None:
    """A goal sent before ROS time is known times out ``timeout`` s after the first clock."""
    h = Harness(ros=0.0).run([("pause",), sub("t1", "a", timeout=10.0), READY, SETTLE,
                              ("accept", "a"), ("wait", 20.0)])  # fmt: skip
    assert h.core.open_tasks == ("t1",)
    h.ros, h.rtf = 500.0, 1.0
    h.run([("wait", 9.8)])
    assert not h.of(CancelGoal)
    h.run([("wait", 0.4), ("result", "a", S.CANCELED, False)])
    assert h.outcome("t1") == OC.TIMEOUT


def test_timeout_on_ros_time_not_steady() -> None:
    """At half real time a 10 s goal timeout takes 20 s of steady time."""
    h = Harness(rtf=0.5).run([sub("t1", "a", timeout=10.0), READY, SETTLE, ("accept", "a"),
                              ("wait", 19.7)])  # fmt: skip
    assert not h.of(CancelGoal)
    h.run([("wait", 0.6), ("result", "a", S.CANCELED, False)])
    assert h.outcome("t1") == OC.TIMEOUT


def test_default_timeout_from_travel() -> None:
    """A task without a timeout gets ``2 * travel + 30`` s from the robot's pose."""
    h = Harness().run([sub("t1", "a", x=5.0), READY, SETTLE])
    assert h.last(SendGoal).timeout == pytest.approx(2.0 * 10.0 + 30.0)


# ---------------------------------------------------------------------------------- requests
def test_unanswered_request_resent_with_new_id() -> None:
    """No answer in 5 s: cancel the old id, resend after 1 s with a new id; late answers ignored."""
    h = Harness().run([sub("t1", "a"), READY, SETTLE])
    first = h.goal("a")
    h.run([("wait", 5.1)])
    assert h.of(CancelGoal) and h.last(CancelGoal).goal_id == first
    assert {s.name: s.state for s in h.core.status()}["a"] == RobotState.WAITING
    h.run([("wait", 0.8)])
    assert len(h.of(SendGoal)) == 1  # held for 1 s
    h.run([("wait", 0.3)])
    second = h.goal("a")
    assert second != first and h.last(SendGoal).attempt == 2
    h.core.handle(GoalAccepted(now=h.now, ros_now=h.ros, robot="a", request_id=first))
    assert {s.name: s.state for s in h.core.status()}["a"] == RobotState.SENDING
    h.run([("run", "a")])
    assert h.outcome("t1") == OC.SUCCEEDED


def test_hold_after_lost_goal() -> None:
    """After a lost goal the next goal waits 1 s (a late cancel lands first)."""
    h = Harness().run([sub("t1", "a", on_failure="continue"), sub("t2", "a"), READY, SETTLE,
                       ("accept", "a"), ("exit", "a"), ("wait", 0.85)])  # fmt: skip
    assert h.outcome("t1") == OC.LOST
    assert [a.task for a in h.of(SendGoal)] == ["t1"]
    h.run([("wait", 0.3)])
    assert [a.task for a in h.of(SendGoal)] == ["t1", "t2"]


# ---------------------------------------------------------------------------------- tolerances
TOLERANCES = {
    "set_then_restore": (
        [sub("t1", "a", goal_tolerance=0.1), sub("t2", "a"), sub("t3", "a"), READY, SETTLE,
         ("tolerances", "a", True), ("run", "a"), ("wait", 0.1), ("tolerances", "a", True),
         ("run", "a"), ("wait", 0.1), ("run", "a")],
        {"tolerances": [("t1", 0.1, None), ("t2", None, None)],
         "outcomes": {"t1": OC.SUCCEEDED, "t2": OC.SUCCEEDED, "t3": OC.SUCCEEDED}},
    ),
    "same_tolerances_set_once": (
        [sub("t1", "a", yaw_tolerance=0.2), sub("t2", "a", yaw_tolerance=0.2), READY, SETTLE,
         ("tolerances", "a", True), ("run", "a"), ("wait", 0.1), ("run", "a")],
        {"tolerances": [("t1", None, 0.2)], "sends": [("a", "t1"), ("a", "t2")]},
    ),
    "refused": (
        [sub("t1", "a", goal_tolerance=0.1, on_failure="continue"), sub("t2", "a",
         goal_tolerance=0.1), READY, SETTLE, ("tolerances", "a", False), ("wait", 0.1)],
        {"outcomes": {"t1": OC.REJECTED}, "sends": [],
         "messages": {"t1": "server refused tolerances"},
         "tolerances": [("t1", 0.1, None), ("t2", 0.1, None)]},
    ),
}


@pytest.mark.parametrize(("steps", "expect"), TOLERANCES.values(), ids=TOLERANCES.keys())
def test_tolerances(steps: list[tuple], expect: dict[str, Any]) -> None:
    """Tolerances are set before the goal; "none" restores the server's own; refusal rejects."""
    run(steps, expect)


# ---------------------------------------------------------------------------------- resume
RESUME = {
    "adopted_goal_finishes": (
        [sub("t1", "a", goal_id=G, attempts=1, started_ros=40.0), READY, SETTLE,
         ("wait", 3.0), ("succeed", "a")],
        {"outcomes": {"t1": OC.SUCCEEDED}, "sends": [], "attempts": {"t1": 1}},
    ),
    "adopted_goal_unknown_is_resent": (
        [sub("t1", "a", goal_id=G, attempts=1), READY, SETTLE, ("result", "a", S.UNKNOWN, False),
         ("wait", 0.1), ("run", "a")],
        {"outcomes": {"t1": OC.SUCCEEDED}, "sends": [("a", "t1")], "attempts": {"t1": 2}},
    ),
    "adopted_timeout_counts_from_first_send": (
        # sent at ROS 42 with a 10 s timeout: canceled at 52, not 10 s after the adoption (51)
        [sub("t1", "a", goal_id=G, timeout=10.0, started_ros=42.0), READY, SETTLE,
         ("wait", 4.0), ("result", "a", S.CANCELED, False)],
        {"outcomes": {"t1": OC.TIMEOUT}, "cancels": [("a", "t1", G)]},
    ),
    "resync_then_send_after_hold": (
        [sub("t1", "a", resumed=True, attempts=1), READY, SETTLE, ("cancel_answer", "a", 1),
         ("wait", 0.9)],
        {"sends": [], "cancels": [("a", "t1", None)], "states": {"a": RobotState.WAITING}},
    ),
    "resync_nothing_canceled_sends_at_once": (
        [sub("t1", "a", resumed=True, attempts=1), READY, SETTLE, ("cancel_answer", "a", 0),
         ("wait", 0.1), ("run", "a")],
        {"sends": [("a", "t1")], "outcomes": {"t1": OC.SUCCEEDED}, "attempts": {"t1": 2}},
    ),
}


@pytest.mark.parametrize(("steps", "expect"), RESUME.values(), ids=RESUME.keys())
def test_resume(steps: list[tuple], expect: dict[str, Any]) -> None:
    """Resume: adopt a goal by id before sending; resync a server without one."""
    h = run(steps, expect)
    first = next(a for _, a in h.actions if isinstance(a, SendGoal | GetResult | CancelGoal))
    assert not isinstance(first, SendGoal)  # nothing is sent before the adoption / resync


def test_resync_send_after_hold() -> None:
    """After the resync canceled a goal the send follows 1 s later."""
    h = Harness().run([sub("t1", "a", resumed=True), READY, SETTLE, ("cancel_answer", "a", 1),
                       ("wait", 1.2)])  # fmt: skip
    assert [a.task for a in h.of(SendGoal)] == ["t1"]


# ---------------------------------------------------------------------------------- inputs
BAD = {
    "unknown_robot": (lambda d: d.handle(TaskSubmitted(now=0, ros_now=0, task=Task(
        id="t", x=0, y=0, robot="zz"))), "unknown robot 'zz'"),  # fmt: skip
    "duplicate_task": (lambda d: [d.handle(TaskSubmitted(now=0, ros_now=0, task=Task(
        id="t", x=0, y=0))) for _ in range(2)], "task 't' was already submitted"),  # fmt: skip
    "unknown_task_cancel": (lambda d: d.handle(OperatorCancel(now=0, ros_now=0, task="nope")),
                            "unknown task 'nope'"),  # fmt: skip
    "bad_policy": (lambda d: Task(id="t", x=0, y=0, on_failure="retry"),
                   "task 't': on_failure must be one of continue, abort_robot"),  # fmt: skip
    "nan_goal": (lambda d: Task(id="t", x=math.nan, y=0), "task 't': x must be finite"),
    "bad_timeout": (lambda d: Task(id="t", x=0, y=0, timeout=0.0),
                    "task 't': timeout must be positive"),  # fmt: skip
    "bad_goal_id": (lambda d: Task(id="t", x=0, y=0, robot="a", goal_id="xyz"),
                    "goal_id must be 32 hex digits"),  # fmt: skip
    "adoption_without_robot": (lambda d: Task(id="t", x=0, y=0, goal_id=G),
                               "needs the robot that ran it"),  # fmt: skip
    "cancel_both": (lambda d: OperatorCancel(now=0, ros_now=0, task="t", robot="a"),
                    "a task or a robot, not both"),  # fmt: skip
    "no_robots": (lambda d: Dispatcher({}), "at least one robot"),
}


@pytest.mark.parametrize(("call", "message"), BAD.values(), ids=BAD.keys())
def test_bad_input(call: Any, message: str) -> None:
    """Bad input gets a ValueError naming what is wrong."""
    with pytest.raises(ValueError, match=re.escape(message)):
        call(Dispatcher(dict(a=(0.0, 0.0, 0.0))))


def test_not_an_event() -> None:
    """Anything but an event is a TypeError."""
    with pytest.raises(TypeError, match="not a dispatch event"):
        Dispatcher({"a": (0.0, 0.0, 0.0)}).handle("tick")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------- shared facts
def test_policies_extend_failure_policy() -> None:
    """Every mission failure policy is a dispatch policy with the same value, plus reassign."""
    assert {p.value for p in FailurePolicy} | {"reassign"} == {p.value for p in Policy}
    assert Task(id="t", x=0, y=0, on_failure=FailurePolicy.CONTINUE).on_failure == Policy.CONTINUE


@pytest.mark.parametrize(
    ("pose", "goal"),
    [((0, 0, 0), (5, 0, 0)), ((0, 0, 0), (0, 0, 3)), ((1, 2, 3), (-4, 5, -1)), ((0, 0, 0),
     (-5, 0, 0))],  # fmt: skip
)
def test_eta_matches_mission(pose: tuple, goal: tuple) -> None:
    """The default ETA and timeout equal fleet.core.mission's prediction and default timeout."""
    task = Task(id="t", x=goal[0], y=goal[1], final_heading=goal[2])
    assert (MAX_LINEAR, MAX_ANGULAR) == (0.5, 1.0)
    assert travel_time(pose, task) == pytest.approx(predicted_travel_time(pose, task))
    want = TIMEOUT_FACTOR * predicted_travel_time(pose, task) + TIMEOUT_MARGIN
    assert default_timeout(pose, task) == pytest.approx(want)


def test_status_shows_queue_and_finish() -> None:
    """The status gives each robot's state, queue and predicted finish (default ETA)."""
    h = Harness().run([sub("t1", "a", x=5.0), sub("t2", "a", x=5.0, y=5.0)])
    a = {s.name: s for s in h.core.status()}["a"]
    assert (a.state, a.current, a.queue) == (RobotState.WAITING, "t1", ("t2",))
    assert a.predicted_finish == pytest.approx(10.0 + (math.pi / 2 + 10.0 + math.pi / 2))
    cfg = DispatchConfig()
    assert (cfg.server_timeout, cfg.request_timeout, cfg.request_retries) == (30.0, 5.0, 2)


def test_success_moves_predicted_pose() -> None:
    """After a success the robot's pose (the next ETA's start) is the goal, feedback or not."""
    h = Harness().run([sub("t1", "a", x=3.0, y=4.0, final_heading=1.0), READY, SETTLE,
                       ("run", "a")])  # fmt: skip
    a = {s.name: s for s in h.core.status()}["a"]
    assert a.pose == (3.0, 4.0, 1.0) and a.predicted_finish == 0.0


def test_stale_feedback_is_no_sign_of_life() -> None:
    """Feedback naming another goal id does not keep a silent server alive."""
    h = Harness().run([sub("t1", "a"), READY, SETTLE, ("accept", "a"), ("mute", "a")])
    for _ in range(60):
        h.ev(Feedback, robot="a", goal_id="cd" * 16, pose=(0.0, 0.0, 0.0), distance_remaining=1.0)
        h.wait(0.1)
    assert h.outcome("t1") == OC.LOST


def test_queue_eta_chains_goals() -> None:
    """The queue's ETA chains each task from the previous task's goal, also after the head ends."""
    h = Harness().run([sub("t1", "a", x=2.0), sub("t2", "a", x=4.0), sub("t3", "a", x=6.0),
                       READY, SETTLE])  # fmt: skip
    a = {s.name: s for s in h.core.status()}["a"]
    assert a.predicted_finish == pytest.approx(4.0 + 4.0 + 4.0)
    h.run([("run", "a")])  # t1 done: pose (2, 0); t2 current, t3 from t2's goal
    a = {s.name: s for s in h.core.status()}["a"]
    assert (a.current, a.queue) == ("t2", ("t3",))
    assert a.predicted_finish == pytest.approx(4.0 + 4.0)


def test_unanswered_requests_all_canceled() -> None:
    """After 3 unanswered requests (``no_server``) every request id was canceled by id."""
    h = Harness().run([sub("t1", "a"), READY, SETTLE, ("mute", "a"), ("wait", 18.0)])
    assert h.outcome("t1") == OC.NO_SERVER
    sent = [a.request_id for a in h.of(SendGoal)]
    assert len(sent) == 3
    assert [a.goal_id for a in h.of(CancelGoal)] == sent
