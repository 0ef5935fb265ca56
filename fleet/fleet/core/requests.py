"""The one request model of a dispatch task, and its one validation (ROS-free, pydantic v2).

Every way a task enters ``fleet serve`` (``/fleet/navigate_to_goal``,
``/fleet/<robot>/navigate_to_goal``, ``/fleet/dispatch_task``, ``fleet submit``, the HTTP API)
builds a plain mapping of the fields below and passes it to :func:`validate_request`, so that all
of them accept and refuse the same requests with the same messages. A refused request raises
:class:`RequestError`, which names the field (``stops[3].x``) and what is wrong with it.

Rules (the limits are module constants, documented in ``fleet/README.md``, "Serve"):

* a task has 1 to :data:`MAX_STOPS` stops, run strictly in order on one robot;
* every number is finite; coordinates lie within the mission files' bound
  (:data:`fleet.core.mission.MAX_ABS_COORDINATE`) and inside the mission's workspace when it
  declares one;
* a tolerance of 0 means the server's default, else it is positive and at most
  :data:`fleet.core.mission.MAX_GOAL_TOLERANCE` / :data:`fleet.core.mission.MAX_YAW_TOLERANCE`;
* ``robot`` is "" or None for any robot, else one of the fleet's robots;
* ``priority`` is an int32 (higher first among queued tasks);
* ``earliest_start`` and ``deadline`` are sim seconds since the serve session started, 0 for none,
  at most :data:`MAX_TIME`; a deadline is not before the earliest start.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, Strict, ValidationError

from fleet.core.mission import (
    MAX_ABS_COORDINATE,
    MAX_GOAL_TOLERANCE,
    MAX_TASK_STOPS,
    MAX_TASK_TIME,
    MAX_YAW_TOLERANCE,
    PRIORITY_RANGE,
    Mission,
    Workspace,
    _loc_to_path,
)
from sim_drake.robot_model import shown

#: Most stops in one task.
MAX_STOPS = MAX_TASK_STOPS
#: ``earliest_start`` and ``deadline`` are at most this (sim s since the session started: a year).
MAX_TIME = MAX_TASK_TIME
#: Most problems a :class:`RequestError` lists in its message (it keeps all of them).
MAX_SHOWN_PROBLEMS = 5

_Number = Annotated[float, Strict(), AllowInfNan(False)]
_Coordinate = Annotated[_Number, Field(ge=-MAX_ABS_COORDINATE, le=MAX_ABS_COORDINATE)]
_Time = Annotated[_Number, Field(ge=0.0, le=MAX_TIME)]


class _Request(BaseModel):
    """Base of the request models: unknown fields are errors, the models are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class StopRequest(_Request):
    """One stop of a task: a GP2 goal with optional tolerances.

    Attributes:
        x: Goal x (m, odom frame), within the mission files' coordinate bound.
        y: Goal y (m, odom frame).
        final_heading: Heading to reach at the stop (rad, any finite value).
        goal_tolerance: Position tolerance (m); 0 keeps the server's default.
        yaw_tolerance: Heading tolerance (rad); 0 keeps the server's default.
    """

    x: _Coordinate
    y: _Coordinate
    final_heading: _Number = 0.0
    goal_tolerance: Annotated[_Number, Field(ge=0.0, le=MAX_GOAL_TOLERANCE)] = 0.0
    yaw_tolerance: Annotated[_Number, Field(ge=0.0, le=MAX_YAW_TOLERANCE)] = 0.0


class TaskRequest(_Request):
    """A task as a client asks for it.

    Attributes:
        stops: The stops, in the order they run (1 to :data:`MAX_STOPS`).
        robot: The robot that must run it, or None for any robot (validation turns "" into None).
        priority: Higher runs first among queued tasks (never preempts a running goal).
        earliest_start: Not started before this sim time (s since the session started; 0: now).
        deadline: Should be done by this sim time (s since the session started; 0: none).
    """

    stops: Annotated[list[StopRequest], Field(min_length=1, max_length=MAX_STOPS)]
    robot: Annotated[str, Strict()] | None = None
    priority: Annotated[int, Strict(), Field(ge=PRIORITY_RANGE[0], le=PRIORITY_RANGE[1])] = 0
    earliest_start: _Time = 0.0
    deadline: _Time = 0.0


@dataclass(frozen=True)
class RequestLimits:
    """What a request is checked against beyond its own fields: the fleet and its workspace.

    Attributes:
        robots: The fleet's robot names (a pinned task must name one); None accepts any name (a
            client that does not know the fleet: the server checks again).
        workspace: The mission's workspace, None when it declares none.
    """

    robots: frozenset[str] | None
    workspace: Workspace | None = None

    @classmethod
    def of(cls, robots: Iterable[str], workspace: Workspace | None = None) -> RequestLimits:
        """Limits from robot names and an optional workspace.

        Args:
            robots: Robot names.
            workspace: The workspace, or None.

        Returns:
            The limits.
        """
        return cls(frozenset(robots), workspace)

    @classmethod
    def from_mission(cls, mission: Mission) -> RequestLimits:
        """The limits of a serve session's mission.

        Args:
            mission: The validated mission.

        Returns:
            Its robots and workspace.
        """
        return cls.of((r.name for r in mission.robots), mission.workspace)


class RequestError(ValueError):
    """A refused request: every problem as a ``(field path, message)`` pair.

    Attributes:
        problems: The problems, at least one, in field order.
        path: The first problem's field path (``stops[3].x``, ``robot``, ``(root)``).
        message: The first problem's message.
    """

    def __init__(self, problems: list[tuple[str, str]]) -> None:
        """Keep the problems; the text lists the first :data:`MAX_SHOWN_PROBLEMS`.

        Args:
            problems: ``(field path, message)`` pairs, at least one.
        """
        self.problems = list(problems) or [("(root)", "invalid request")]
        self.path, self.message = self.problems[0]
        shown = "; ".join(f"{p}: {m}" for p, m in self.problems[:MAX_SHOWN_PROBLEMS])
        more = len(self.problems) - MAX_SHOWN_PROBLEMS
        super().__init__(shown + (f"; and {more} more" if more > 0 else ""))


def _pydantic_problems(error: ValidationError) -> list[tuple[str, str]]:
    """A pydantic error as ``(field path, message)`` pairs."""
    problems = []
    for e in error.errors(include_url=False):
        message, value = e["msg"], e.get("input")
        if isinstance(value, bool | int | float):
            message = f"{message} (got {value!r})"
        elif isinstance(value, str):
            message = f"{message} (got {shown(value)})"
        problems.append((_loc_to_path(e["loc"]), message))
    return problems


def _count_problem(data: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Refuse too many stops before pydantic validates (and reports on) each of them."""
    stops = data.get("stops")
    if isinstance(stops, list | tuple) and len(stops) > MAX_STOPS:
        return [("stops", f"{len(stops)} stops; at most {MAX_STOPS} are allowed")]
    return []


def _context_problems(request: TaskRequest, limits: RequestLimits) -> list[tuple[str, str]]:
    """Checks that need the fleet: the robot, the workspace, the deadline after the start."""
    problems = []
    known_robots = limits.robots
    if request.robot is not None and known_robots is not None and request.robot not in known_robots:
        known = ", ".join(sorted(known_robots)) or "none"
        problems.append(("robot", f"unknown robot {request.robot!r} (robots: {known})"))
    ws = limits.workspace
    if ws is not None:
        for i, s in enumerate(request.stops):
            if not ws.contains(s.x, s.y):
                problems.append(
                    (f"stops[{i}]", f"({s.x:g}, {s.y:g}) is outside the workspace {ws.describe()}")
                )
    if request.deadline > 0.0 and request.deadline < request.earliest_start:
        problems.append(
            (
                "deadline",
                f"{request.deadline:g} s is before earliest_start {request.earliest_start:g} s",
            )
        )
    return problems


def validate_request(
    request: TaskRequest | Mapping[str, Any], limits: RequestLimits
) -> TaskRequest:
    """Validate a task request: the one check every way in uses.

    Args:
        request: The fields as a mapping (``{"stops": [{"x": 1.0, "y": 2.0}], "robot": ""}``:
            what a ROS goal, a command line or a JSON body becomes), or a :class:`TaskRequest`
            (validated again: ``model_construct`` skips pydantic's checks).
        limits: The fleet and workspace it is checked against.

    Returns:
        The validated request, ``robot`` None for any robot.

    Raises:
        RequestError: Naming every field that is wrong (``stops[3].x: ...``).
    """
    data: Any = request.model_dump() if isinstance(request, TaskRequest) else request
    if not isinstance(data, Mapping):
        raise RequestError(
            [("(root)", f"a request is a mapping of fields, got {type(data).__name__}")]
        )
    if data.get("robot") == "":
        data = {**data, "robot": None}
    problems = _count_problem(data)
    if problems:
        raise RequestError(problems)
    try:
        checked = TaskRequest.model_validate(dict(data))
    except ValidationError as exc:
        raise RequestError(_pydantic_problems(exc)) from None
    problems = _context_problems(checked, limits)
    if problems:
        raise RequestError(problems)
    return checked


def one_stop(
    x: float,
    y: float,
    final_heading: float,
    robot: str | None = None,
) -> dict[str, Any]:
    """The request mapping of a one-stop task (a ``NavigateToGoal`` goal).

    Args:
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
        robot: The pinned robot, None for any.

    Returns:
        The mapping :func:`validate_request` takes.
    """
    return {"stops": [{"x": x, "y": y, "final_heading": final_heading}], "robot": robot}
