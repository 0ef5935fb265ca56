"""The shared request model (``fleet.core.requests``): what every way into ``fleet serve`` accepts.

Table tests, ROS-free: each bad request is refused with the field path and a message that says
what is wrong; good ones come back normalised (``robot`` "" is None).
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from fleet.core.dispatch import Policy, Task
from fleet.core.mission import MAX_ABS_COORDINATE, Workspace
from fleet.core.requests import (
    MAX_STOPS,
    RequestError,
    RequestLimits,
    StopRequest,
    TaskRequest,
    one_stop,
    validate_request,
)

LIMITS = RequestLimits.of(["r1", "r2"])
BOXED = RequestLimits.of(["r1", "r2"], Workspace(x_min=-10, x_max=10, y_min=-5, y_max=5))


def _stops(n: int) -> list[dict[str, float]]:
    """``n`` valid stops along x."""
    return [{"x": float(i % 10), "y": 0.0} for i in range(n)]


BAD: list[tuple[str, dict[str, Any], RequestLimits, str, str]] = [
    # (case, request, limits, field path, a word of the message)
    ("no stops", {"stops": []}, LIMITS, "stops", "at least 1"),
    ("stops missing", {"robot": "r1"}, LIMITS, "stops", "required"),
    ("too many stops", {"stops": _stops(MAX_STOPS + 1)}, LIMITS, "stops", f"at most {MAX_STOPS}"),
    ("NaN x", {"stops": [*_stops(3), {"x": math.nan, "y": 0.0}]}, LIMITS, "stops[3].x", "finite"),
    ("inf y", {"stops": [{"x": 0.0, "y": math.inf}]}, LIMITS, "stops[0].y", "finite"),
    (
        "NaN heading",
        {"stops": [{"x": 0.0, "y": 0.0, "final_heading": math.nan}]},
        LIMITS,
        "stops[0].final_heading",
        "finite",
    ),
    (
        "beyond the coordinate bound",
        {"stops": [{"x": 1e7, "y": 0.0}]},
        LIMITS,
        "stops[0].x",
        f"{MAX_ABS_COORDINATE:g}",
    ),
    (
        "outside the workspace",
        {"stops": [{"x": 0.0, "y": 0.0}, {"x": 50.0, "y": 0.0}]},
        BOXED,
        "stops[1]",
        "outside the workspace",
    ),
    ("unknown robot", {"stops": _stops(1), "robot": "r9"}, LIMITS, "robot", "unknown robot 'r9'"),
    (
        "deadline before start",
        {"stops": _stops(1), "earliest_start": 20.0, "deadline": 10.0},
        LIMITS,
        "deadline",
        "before earliest_start",
    ),
    (
        "negative deadline",
        {"stops": _stops(1), "deadline": -1.0},
        LIMITS,
        "deadline",
        "greater than or equal to 0",
    ),
    (
        "inf start",
        {"stops": _stops(1), "earliest_start": math.inf},
        LIMITS,
        "earliest_start",
        "finite",
    ),
    (
        "negative tolerance",
        {"stops": [{"x": 0.0, "y": 0.0, "goal_tolerance": -0.1}]},
        LIMITS,
        "stops[0].goal_tolerance",
        "greater than or equal to 0",
    ),
    (
        "huge yaw tolerance",
        {"stops": [{"x": 0.0, "y": 0.0, "yaw_tolerance": 4.0}]},
        LIMITS,
        "stops[0].yaw_tolerance",
        "less than or equal",
    ),
    ("priority out of int32", {"stops": _stops(1), "priority": 2**31}, LIMITS, "priority", "less"),
    ("priority as text", {"stops": _stops(1), "priority": "1"}, LIMITS, "priority", "integer"),
    ("x as text", {"stops": [{"x": "1", "y": 0.0}]}, LIMITS, "stops[0].x", "number"),
    ("x as bool", {"stops": [{"x": True, "y": 0.0}]}, LIMITS, "stops[0].x", "number"),
    ("unknown field", {"stops": _stops(1), "prio": 1}, LIMITS, "prio", "not permitted"),
    (
        "unknown stop field",
        {"stops": [{"x": 0.0, "y": 0.0, "z": 1.0}]},
        LIMITS,
        "stops[0].z",
        "not",
    ),
    ("not a mapping", [1, 2], LIMITS, "(root)", "mapping"),  # type: ignore[list-item]
]


@pytest.mark.parametrize(
    ("request_", "limits", "path", "word"),
    [case[1:] for case in BAD],
    ids=[case[0] for case in BAD],
)
def test_bad_requests_name_the_field(
    request_: dict[str, Any], limits: RequestLimits, path: str, word: str
) -> None:
    """Each bad request is refused; the first problem names the field and says what is wrong."""
    with pytest.raises(RequestError) as caught:
        validate_request(request_, limits)
    err = caught.value
    assert err.path == path, err.problems
    assert word in err.message, err.message
    assert str(err).startswith(f"{path}: ")


def test_every_bad_stop_is_listed_and_the_message_stays_short() -> None:
    """All problems are kept; the text shows the first few and counts the rest."""
    stops = [{"x": math.nan, "y": 0.0} for _ in range(20)]
    with pytest.raises(RequestError) as caught:
        validate_request({"stops": stops}, LIMITS)
    assert [p for p, _ in caught.value.problems] == [f"stops[{i}].x" for i in range(20)]
    assert str(caught.value).endswith("and 15 more")


GOOD: list[tuple[str, dict[str, Any], RequestLimits, TaskRequest]] = [
    (
        "one stop, any robot as empty string",
        one_stop(1.0, 2.0, 0.5, robot=""),
        LIMITS,
        TaskRequest(stops=[StopRequest(x=1.0, y=2.0, final_heading=0.5)]),
    ),
    (
        "integers are numbers",
        {"stops": [{"x": 1, "y": -2}], "robot": "r2", "priority": 5},
        LIMITS,
        TaskRequest(stops=[StopRequest(x=1.0, y=-2.0)], robot="r2", priority=5),
    ),
    (
        "all fields, inside the workspace and on its edge",
        {
            "stops": [
                {"x": 10.0, "y": -5.0, "final_heading": 3.0, "goal_tolerance": 0.2},
                {"x": 0.0, "y": 0.0, "yaw_tolerance": 0.1},
            ],
            "robot": "r1",
            "priority": -3,
            "earliest_start": 5.0,
            "deadline": 5.0,
        },
        BOXED,
        TaskRequest(
            stops=[
                StopRequest(x=10.0, y=-5.0, final_heading=3.0, goal_tolerance=0.2),
                StopRequest(x=0.0, y=0.0, yaw_tolerance=0.1),
            ],
            robot="r1",
            priority=-3,
            earliest_start=5.0,
            deadline=5.0,
        ),
    ),
    (
        "a deadline without a start, the most stops",
        {"stops": _stops(MAX_STOPS), "deadline": 1.0},
        LIMITS,
        TaskRequest(stops=[StopRequest(**s) for s in _stops(MAX_STOPS)], deadline=1.0),
    ),
]


@pytest.mark.parametrize(
    ("request_", "limits", "expected"),
    [case[1:] for case in GOOD],
    ids=[case[0] for case in GOOD],
)
def test_good_requests(
    request_: dict[str, Any], limits: RequestLimits, expected: TaskRequest
) -> None:
    """Good requests come back as the model, ``robot`` "" as None."""
    assert validate_request(request_, limits) == expected


def test_a_constructed_model_is_validated_again() -> None:
    """``model_construct`` skips pydantic; the entry point does not."""
    sneaky = TaskRequest.model_construct(stops=[StopRequest.model_construct(x=math.inf, y=0.0)])
    with pytest.raises(RequestError) as caught:
        validate_request(sneaky, LIMITS)
    assert caught.value.path == "stops[0].x"


def test_mission_limits() -> None:
    """The limits of a mission are its robot names and its workspace."""
    from fleet.core.mission import Mission

    mission = Mission.model_validate(
        {
            "robots": [{"name": "a", "namespace": "a", "start": {"x": 0, "y": 0}}],
            "workspace": {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1},
        }
    )
    limits = RequestLimits.from_mission(mission)
    assert limits.robots == frozenset({"a"})
    assert validate_request(one_stop(1.0, 1.0, 0.0, "a"), limits).robot == "a"
    with pytest.raises(RequestError, match="outside the workspace"):
        validate_request(one_stop(1.5, 0.0, 0.0), limits)


def test_a_task_of_a_request_carries_stops_priority_start_and_deadline() -> None:
    """Several stops become one task at its first stop; priority and times carry over."""
    stops = [{"x": 1.0, "y": 0.0}, {"x": 2.0, "y": 0.5, "final_heading": 1.0, "yaw_tolerance": 0.2}]
    request = validate_request(
        {"stops": stops, "priority": 3, "earliest_start": 5.0, "deadline": 60.0}, LIMITS
    )
    task = Task.of_request(request, "t1", Policy.CONTINUE)
    assert (task.x, task.y, task.stop, len(task.stops)) == (1.0, 0.0, 0, 2)
    assert (task.priority, task.earliest_start, task.deadline) == (3, 5.0, 60.0)
    second = task.at_stop(1)
    assert (second.x, second.y, second.final_heading, second.yaw_tolerance) == (2.0, 0.5, 1.0, 0.2)
    assert second.goal_tolerance is None and second.last_stop and not task.last_stop
    assert task.end_pose == (2.0, 0.5, 1.0) and [t.stop for t in task.remaining()] == [0, 1]


def test_a_task_of_a_one_stop_request_keeps_its_fields() -> None:
    """The stop, the robot and the policy carry over; a tolerance of 0 is the server's own."""
    stop = {"x": 1.5, "y": -2.0, "final_heading": 0.5, "goal_tolerance": 0.2}
    request = validate_request({"stops": [stop], "robot": "r2"}, LIMITS)
    task = Task.of_request(request, "t1", Policy.CONTINUE)
    assert (task.id, task.robot, task.x, task.y, task.final_heading) == ("t1", "r2", 1.5, -2.0, 0.5)
    assert (task.goal_tolerance, task.yaw_tolerance) == (0.2, None)
    assert task.on_failure == Policy.CONTINUE
