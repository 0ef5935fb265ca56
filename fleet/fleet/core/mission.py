"""Mission files: the pydantic schema, loading and validation (ROS-free).

A mission names its robots (name, namespace, start pose) and their work, either as an ordered goal
list per robot (``goals``) or as a pool of unassigned ``tasks`` that the dispatcher allocates. Every
problem in a file is reported before anything moves, as ``<file>: <field path>: <what is wrong>``,
one line each.

Input rules (the limits are module constants, documented in ``fleet/README.md``):

* the file is at most :data:`MAX_FILE_BYTES` of UTF-8 YAML (checked before it is parsed), one
  document of at most :data:`MAX_YAML_NODES` values, no duplicate keys at any level;
* at most :data:`MAX_ROBOTS` robots, :data:`MAX_GOALS` goals and :data:`MAX_TASKS` tasks;
* mission, robot and task names are identifiers (:data:`NAME_PATTERN`, at most
  :data:`MAX_NAME_LENGTH` characters): the mission name becomes a folder, a robot name a service;
* namespaces follow the ROS rules that rclpy applies (the same checks as ``rmw``), and so does every
  name the namespace and the robot name become at run time (:data:`RUNTIME_NAMES`);
* coordinates are finite and within :data:`MAX_ABS_COORDINATE`, and inside the mission's
  ``workspace`` when it declares one; headings are normalised into (-pi, pi];
* every goal gets a finite time bound: its own ``timeout``, else ``defaults.timeout``, else
  :func:`default_timeout` of its predicted travel time.
"""

from __future__ import annotations

import math
import os
import re
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, Literal, Protocol

import yaml
from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    ValidationError,
    model_validator,
)

from sim_drake.robot_model import MAX_ABS_COORDINATE as MAX_ABS_COORDINATE
from sim_drake.robot_model import MAX_NAME_LENGTH as MAX_NAME_LENGTH
from sim_drake.robot_model import NAME_PATTERN as NAME_PATTERN
from sim_drake.robot_model import (
    Coordinate,
    Finite,
    Identifier,
    RobotEntry,
    full_name_problem,
    normalize_namespace,
    repeats,
    shown,
)

#: Mission files larger than this (bytes) are refused before they are parsed (1 MiB; 10 000 goals
#: take about 0.7 MB and parse in about 1 s).
MAX_FILE_BYTES = 1 << 20
#: At most this many YAML nodes (scalars, lists, mappings, aliases), counted on the parser's event
#: stream before the document is built: 1 MiB of ``[1,1,1,...]`` would otherwise take about 4 s
#: and 350 MB to load. A mission of 10 000 goals has about 82 000.
MAX_YAML_NODES = 200_000
#: At most this many robots per mission.
MAX_ROBOTS = 100
#: At most this many goals per mission (all robots' goal lists together).
MAX_GOALS = 10_000
#: ``allocation: time`` makes at most this many controller rollouts (about 3 ms each: ~15 s).
MAX_TIME_ROLLOUTS = 5000
#: At most this many pool tasks (the allocation heuristic is quadratic in the pool size).
MAX_TASKS = 1_000
#: At most this many stops per task (a pool task's own goal and its further ``stops``).
MAX_TASK_STOPS = 1_000
#: ``earliest_start`` and ``deadline`` are at most this (s of ROS time: a year).
MAX_TASK_TIME = 365.0 * 86_400.0
#: The range of a task's ``priority`` (the action's ``int32``).
PRIORITY_RANGE = (-(2**31), 2**31 - 1)
#: Timeouts are at most this (s): one day.
MAX_TIMEOUT = 86_400.0
#: Position tolerances are at most this (m).
MAX_GOAL_TOLERANCE = 10.0
#: Heading tolerances are at most this (rad); pi already accepts every heading.
MAX_YAW_TOLERANCE = math.pi
#: Two robots may not start closer than this (m): the ROSbot body is about 0.2 m long.
MIN_START_SEPARATION = 0.25

#: Speed limits of the GP2 controller (``group_gp2.controller.MAX_LINEAR`` / ``MAX_ANGULAR``; a
#: test keeps them equal) used to predict a goal's travel time.
MAX_LINEAR = 0.5
MAX_ANGULAR = 1.0
#: Default goal time bound = ``TIMEOUT_FACTOR * predicted travel time + TIMEOUT_MARGIN`` (s).
#: The prediction is the time at the speed limits; the factor covers the curved path and the
#: proportional slow-down, the margin the acceleration and the exponential approach of the last
#: metre and of the final heading (about 6 s + 4 s with the default gains and tolerances).
TIMEOUT_FACTOR = 2.0
TIMEOUT_MARGIN = 30.0

#: The runner's node (its cancel services are ``<runner>/cancel/<robot>``).
RUNNER_NODE = "/fleet_runner"
#: Every name a robot's namespace ``{ns}`` ("" for the root) and name ``{name}`` become at run
#: time: the GP2 server's action and its node's parameter services, the sim's topics, the runner's
#: cancel service. rclpy refuses to create an entity with an invalid one (``invalid topic name``).
RUNTIME_NAMES = (
    *(
        f"{{ns}}/navigate_to_goal/_action/{leaf}"
        for leaf in ("send_goal", "cancel_goal", "get_result", "feedback", "status")
    ),
    *(
        f"{{ns}}/navigate_to_goal_server/{leaf}"
        for leaf in (
            "describe_parameters",
            "get_parameter_types",
            "get_parameters",
            "get_type_description",
            "list_parameters",
            "set_parameters",
            "set_parameters_atomically",
        )
    ),
    "{ns}/cmd_vel",
    "{ns}/odometry/filtered",
    "{ns}/ground_truth/odom",
    "{ns}/tf",
    RUNNER_NODE + "/cancel/{name}",
)

#: A strictly positive finite number (tolerances, timeouts).
Positive = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0.0)]
Timeout = Annotated[Positive, Field(le=MAX_TIMEOUT)]
GoalTolerance = Annotated[Positive, Field(le=MAX_GOAL_TOLERANCE)]
YawTolerance = Annotated[Positive, Field(le=MAX_YAW_TOLERANCE)]


class AllocationCost(StrEnum):
    """What a task pool's allocation minimises (``allocation:``).

    Attributes:
        DISTANCE: The robots' straight-line path lengths (the default).
        TIME: The durations the GP2 controller's rollout predicts (:mod:`fleet.core.eta`): turns,
            acceleration and braking count too; at most :data:`MAX_TIME_ROLLOUTS` predictions.
    """

    DISTANCE = "distance"
    TIME = "time"


class FailurePolicy(StrEnum):
    """What happens when a goal fails (rejected, aborted, timed out, canceled elsewhere, lost).

    Attributes:
        CONTINUE: The robot goes on with its next goal.
        ABORT_ROBOT: The robot's remaining goals are skipped; the other robots carry on.
        ABORT_MISSION: Every robot's current goal is canceled and all remaining goals are skipped.
        REASSIGN: The failed goal is queued on another robot that has not tried it yet (at most
            once per robot, the one predicted to finish it first; the report records each failed
            try); the robot that failed goes on with its next goal. With no robot left the goal
            ends with its last failure.
    """

    CONTINUE = "continue"
    ABORT_ROBOT = "abort_robot"
    ABORT_MISSION = "abort_mission"
    REASSIGN = "reassign"


class _Strict(BaseModel):
    """Base model: unknown keys are errors (they are almost always typos)."""

    model_config = ConfigDict(extra="forbid")


class MissionGoal(_Strict):
    """One navigation goal with optional per-goal overrides.

    Attributes:
        x: Goal position x (m, odom frame).
        y: Goal position y (m, odom frame).
        final_heading: Heading to reach at the goal (rad), normalised into (-pi, pi] on load.
        goal_tolerance: Position tolerance (m) for this goal; None keeps the server's.
        yaw_tolerance: Heading tolerance (rad) for this goal; None keeps the server's.
        timeout: Seconds (ROS time) after which the goal is canceled and counts as failed; None
            uses the mission default, else :func:`default_timeout`.
        on_failure: Failure policy for this goal; None inherits the robot's or the mission's.
    """

    x: Coordinate
    y: Coordinate
    final_heading: Finite = 0.0
    goal_tolerance: GoalTolerance | None = None
    yaw_tolerance: YawTolerance | None = None
    timeout: Timeout | None = None
    on_failure: FailurePolicy | None = None


class TaskStop(_Strict):
    """A further stop of a pool task (after the task's own goal), run on the same robot.

    Attributes:
        x: Goal x (m, odom frame).
        y: Goal y (m, odom frame).
        final_heading: Heading to reach at the stop (rad), normalised into (-pi, pi] on load.
        goal_tolerance: Position tolerance (m); None keeps the task's (or the default).
        yaw_tolerance: Heading tolerance (rad); None keeps the task's (or the default).
    """

    x: Coordinate
    y: Coordinate
    final_heading: Finite = 0.0
    goal_tolerance: GoalTolerance | None = None
    yaw_tolerance: YawTolerance | None = None


_TaskTime = Annotated[Finite, Field(ge=0.0, le=MAX_TASK_TIME)]


class TaskSpec(MissionGoal):
    """A pool task: a goal with a unique name that the dispatcher assigns to one robot.

    ``fleet serve`` runs every field; ``fleet run`` (the up-front allocation) runs one-stop pool
    tasks for any robot in pool order and refuses the others.

    Attributes:
        name: Unique task name (an identifier).
        stops: Further stops after the task's own goal (``x``, ``y``, ``final_heading``), run
            strictly in order on the same robot; None for a one-stop task.
        robot: The robot that must run it; None for any robot.
        priority: Higher runs first among a robot's queued tasks (never preempts a running one).
        earliest_start: Not sent before this sim time (s since the session started; 0: now).
        deadline: Should be done by this sim time (s since the session started; 0: none); not
            before ``earliest_start``.
    """

    name: Identifier
    stops: Annotated[list[TaskStop], Field(min_length=1, max_length=MAX_TASK_STOPS - 1)] | None = (
        None
    )
    robot: Identifier | None = None
    priority: Annotated[int, Strict(), Field(ge=PRIORITY_RANGE[0], le=PRIORITY_RANGE[1])] = 0
    earliest_start: _TaskTime = 0.0
    deadline: _TaskTime = 0.0

    @property
    def dispatch_only(self) -> list[str]:
        """The fields set that only ``fleet serve`` runs (``fleet run`` refuses them).

        Returns:
            Their names, empty for a plain one-stop task for any robot.
        """
        fields = ("stops", "robot", "priority", "earliest_start", "deadline")
        return [f for f in fields if getattr(self, f)]


class RobotSpec(RobotEntry):
    """One robot of the mission: the sim's robot model plus its failure policy.

    Name, namespace and start follow :class:`sim_drake.robot_model.RobotEntry` (the sim's robots
    file reads the same entries); a mission also requires every run-time name of the robot
    (:data:`RUNTIME_NAMES`) to be a valid ROS name.

    Attributes:
        on_failure: Failure policy for this robot's goals; None inherits the mission's.
    """

    on_failure: FailurePolicy | None = None

    @classmethod
    def _name_problem(cls, namespace: str, name: str) -> str | None:
        """Check the run-time names (the base model calls this for a valid namespace)."""
        return runtime_name_problem(namespace, name)


class Defaults(_Strict):
    """Mission-wide defaults for every goal.

    Attributes:
        timeout: Per-goal timeout (s, ROS time); None derives one per goal from its predicted
            travel time (:func:`default_timeout`). No goal runs unbounded.
        on_failure: Failure policy used when neither the goal nor the robot sets one.
        goal_tolerance: Position tolerance (m); None keeps the server's parameter.
        yaw_tolerance: Heading tolerance (rad); None keeps the server's parameter.
    """

    timeout: Timeout | None = None
    on_failure: FailurePolicy = FailurePolicy.ABORT_ROBOT
    goal_tolerance: GoalTolerance | None = None
    yaw_tolerance: YawTolerance | None = None


class Workspace(_Strict):
    """The rectangle (odom frame) every start, goal and task of the mission must lie in.

    Attributes:
        x_min: Smallest x (m).
        x_max: Largest x (m).
        y_min: Smallest y (m).
        y_max: Largest y (m).
    """

    x_min: Coordinate
    x_max: Coordinate
    y_min: Coordinate
    y_max: Coordinate

    @model_validator(mode="after")
    def _ordered(self) -> Workspace:
        """Reject empty rectangles.

        Raises:
            ValueError: When a minimum is not below its maximum.
        """
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError("x_min must be below x_max and y_min below y_max")
        return self

    def contains(self, x: float, y: float) -> bool:
        """Whether a point lies in the rectangle (bounds included).

        Args:
            x: Point x (m).
            y: Point y (m).

        Returns:
            True when inside.
        """
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max

    def describe(self) -> str:
        """Human-readable bounds.

        Returns:
            ``x [a, b] m, y [c, d] m``.
        """
        return f"x [{self.x_min:g}, {self.x_max:g}] m, y [{self.y_min:g}, {self.y_max:g}] m"


class Mission(_Strict):
    """A whole mission file.

    Attributes:
        name: Mission name (an identifier: it names the output folder ``out/<name>``).
        description: Free text.
        workspace: Optional rectangle every start, goal and task must lie in.
        defaults: Mission-wide goal defaults.
        robots: The robots, at least one.
        goals: Ordered goals per robot name (robots without an entry stay idle), or None.
        tasks: A pool of unassigned tasks allocated by the dispatcher, or None.
        allocation: What the pool's allocation minimises (``distance`` or ``time``).
        traffic: Traffic management by the dispatcher (:mod:`fleet.core.traffic`): ``spacetime``
            (the default, also ``on`` and YAML ``true``: robots wait only before the critical
            sections where their predicted paths meet, and only until the other robot has
            passed), ``zones`` (zone blocking, a goal starts only once its whole swept path is
            free) or ``off`` (YAML ``false``: every robot drives as if alone, to measure the
            overhead).
    """

    name: Identifier = "mission"
    description: Annotated[str, Strict()] = ""
    workspace: Workspace | None = None
    defaults: Defaults = Defaults()
    robots: Annotated[list[RobotSpec], Field(min_length=1, max_length=MAX_ROBOTS)]
    goals: (
        dict[str, Annotated[list[MissionGoal], Field(min_length=1, max_length=MAX_GOALS)]] | None
    ) = None
    tasks: Annotated[list[TaskSpec], Field(min_length=1, max_length=MAX_TASKS)] | None = None
    allocation: AllocationCost = AllocationCost.DISTANCE
    traffic: Annotated[
        bool | Literal["on", "zones", "spacetime", "off"],
        Field(
            description="Traffic management by the dispatcher: spacetime (default, also on/true: "
            "robots wait only where and when their paths meet), zones (a goal starts once its "
            "whole path is free) or off (robots drive as if alone)."
        ),
    ] = True
    _notes: list[tuple[str, str]] = PrivateAttr(default_factory=list)

    @property
    def workspace_bounds(self) -> tuple[float, float, float, float] | None:
        """The workspace as ``(x_min, x_max, y_min, y_max)`` (traffic side-steps stay in it).

        Returns:
            The bounds, or None without a workspace.
        """
        w = self.workspace
        return None if w is None else (w.x_min, w.x_max, w.y_min, w.y_max)

    @property
    def notes(self) -> list[tuple[str, str]]:
        """Values the loader changed (headings normalised), as ``(field path, message)`` pairs.

        Returns:
            The notes, empty when the file was used as written.
        """
        return self._notes

    def robot(self, name: str) -> RobotSpec:
        """Return the robot called ``name``.

        Args:
            name: Robot name, as in ``robots[i].name``.

        Returns:
            The robot's entry.

        Raises:
            KeyError: When no robot has that name.
        """
        for robot in self.robots:
            if robot.name == name:
                return robot
        raise KeyError(name)

    def policy_for(self, robot: str, goal: MissionGoal) -> FailurePolicy:
        """Resolve the failure policy of one goal (goal, then robot, then mission default).

        Args:
            robot: Robot name.
            goal: The goal.

        Returns:
            The effective policy.
        """
        return goal.on_failure or self.robot(robot).on_failure or self.defaults.on_failure

    def timeout_for(self, goal: MissionGoal, start: tuple[float, float, float]) -> float:
        """Resolve the time bound of one goal (goal, then mission default, then predicted).

        Args:
            goal: The goal.
            start: ``(x, y, yaw)`` the robot starts the goal from (its start pose or the previous
                goal's position and heading).

        Returns:
            The timeout (s, ROS time), always finite.
        """
        return goal.timeout or self.defaults.timeout or default_timeout(start, goal)


class MissionError(ValueError):
    """A mission file is invalid; ``str()`` lists every problem as ``file: path: message``.

    Attributes:
        path: The offending file.
        problems: ``(field path, message)`` pairs.
    """

    def __init__(self, path: str | Path, problems: list[tuple[str, str]]) -> None:
        """Build the error.

        Args:
            path: The offending file.
            problems: ``(field path, message)`` pairs.
        """
        self.path = str(path)
        self.problems = problems
        super().__init__("\n".join(f"{self.path}: {loc}: {msg}" for loc, msg in problems))


# ---------------------------------------------------------------------------------- values
def normalize_angle(angle: float) -> float:
    """Map an angle into (-pi, pi] with ``math.remainder`` (exact, also for huge magnitudes).

    Args:
        angle: A finite angle (rad).

    Returns:
        The equivalent angle in (-pi, pi].
    """
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped <= -math.pi else wrapped


class GoalPose(Protocol):
    """What the travel prediction reads of a goal (a mission goal or a dispatch task).

    Attributes:
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
    """

    x: float
    y: float
    final_heading: float


def predicted_travel_time(start: tuple[float, float, float], goal: GoalPose) -> float:
    """Time the GP2 controller needs for a goal at its speed limits (a lower bound, s).

    Distance over :data:`MAX_LINEAR` plus the turns over :data:`MAX_ANGULAR`: towards the goal,
    then to the final heading (only the latter when the robot already stands on the goal).

    Args:
        start: ``(x, y, yaw)`` the goal starts from.
        goal: The goal (a :class:`MissionGoal`, or a dispatch task: only its pose is read).

    Returns:
        The predicted time (s).
    """
    x0, y0, yaw0 = start
    dx, dy = goal.x - x0, goal.y - y0
    distance = math.hypot(dx, dy)
    if distance > 0.0:
        bearing = math.atan2(dy, dx)
        to_goal = normalize_angle(bearing - yaw0)
        turn = abs(to_goal) + abs(normalize_angle(goal.final_heading - bearing))
    else:
        turn = abs(normalize_angle(goal.final_heading - yaw0))
    return distance / MAX_LINEAR + turn / MAX_ANGULAR


def default_timeout(start: tuple[float, float, float], goal: GoalPose) -> float:
    """The time bound of a goal that neither the goal nor the mission defaults give.

    ``TIMEOUT_FACTOR * predicted_travel_time + TIMEOUT_MARGIN``; e.g. 50 s for the first 5 m goal
    of the GP2 triangle (predicted 10 s).

    Args:
        start: ``(x, y, yaw)`` the goal starts from.
        goal: The goal.

    Returns:
        The timeout (s), finite and positive.
    """
    return TIMEOUT_FACTOR * predicted_travel_time(start, goal) + TIMEOUT_MARGIN


# ---------------------------------------------------------------------------------- ROS names
def runtime_name_problem(namespace: str, robot: str) -> str | None:
    """Check every name a robot becomes at run time (:data:`RUNTIME_NAMES`).

    Args:
        namespace: Normalised namespace ("" for the root).
        robot: Robot name.

    Returns:
        What is wrong with the first invalid name, or None when all are valid.
    """
    for template in RUNTIME_NAMES:
        problem = full_name_problem(template.format(ns=namespace, name=robot))
        if problem is not None:
            shown = template.format(ns="<ns>" if namespace else "", name=robot)
            return f"the run-time name '{shown}' {problem}"
    return None


# ---------------------------------------------------------------------------------- checks
_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _loc_to_path(loc: tuple[Any, ...]) -> str:
    """Format a pydantic error location as ``robots[1].start.x``.

    Keys that are not plain words (a dict key with spaces or a newline) are shown quoted in
    brackets, so that a message always stays on one line.

    Returns:
        A dotted path with list indices in brackets; ``(root)`` for the empty location.
    """
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif not _PLAIN_KEY.fullmatch(str(part)):
            out += f"[{str(part)!r}]"
        else:
            out += f".{part}" if out else str(part)
    return out or "(root)"


def _message(error: Any) -> str:
    """A pydantic error's message, with a hint for numbers that YAML read as text."""
    value = error.get("input")
    if error["type"] != "float_type" or not isinstance(value, str):
        return error["msg"]
    try:
        float(value)
    except ValueError:
        return error["msg"]
    exponent = re.fullmatch(r"([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+))[eE]([-+]?)([0-9]+)", value)
    if exponent:
        mantissa = exponent[1] if "." in exponent[1] else f"{exponent[1]}.0"
        fix = f"{mantissa}e{exponent[2] or '+'}{exponent[3]}"
        hint = f"YAML 1.1 needs a decimal point and a signed exponent; write {fix}"
    else:
        hint = "write numbers without quotes"
    return f"{error['msg']} (got the string {shown(value)}: {hint})"


def _count_problems(data: dict[str, Any]) -> list[tuple[str, str]]:
    """Refuse oversized lists before pydantic validates (and reports on) every item.

    Returns:
        ``(field path, message)`` pairs; empty when the counts are within the limits.
    """
    problems: list[tuple[str, str]] = []
    robots, goals, tasks = data.get("robots"), data.get("goals"), data.get("tasks")
    if isinstance(robots, list) and len(robots) > MAX_ROBOTS:
        problems.append(("robots", f"{len(robots)} robots; at most {MAX_ROBOTS} are allowed"))
    if isinstance(goals, dict):
        total = sum(len(v) for v in goals.values() if isinstance(v, list))
        if total > MAX_GOALS:
            problems.append(("goals", f"{total} goals; at most {MAX_GOALS} are allowed"))
    if isinstance(tasks, list) and len(tasks) > MAX_TASKS:
        problems.append(("tasks", f"{len(tasks)} tasks; at most {MAX_TASKS} are allowed"))
    return problems


def _robot_problems(mission: Mission) -> list[tuple[str, str]]:
    """Duplicate names and namespaces, and starts too close together, in robot order."""
    robots = mission.robots
    found: list[tuple[int, int, str, str]] = []  # (robot, kind, field path, message)
    for i, first in repeats(r.name for r in robots):
        message = f"duplicate robot name '{robots[i].name}' (also robots[{first}])"
        found.append((i, 0, f"robots[{i}].name", message))
    namespaces = [normalize_namespace(r.namespace) for r in robots]
    for i, first in repeats(namespaces):
        message = f"duplicate namespace '{namespaces[i] or '/'}' (also robots[{first}])"
        found.append((i, 1, f"robots[{i}].namespace", message))
    for i, robot in enumerate(robots):
        for j in range(i):
            other = robots[j].start
            if math.hypot(robot.start.x - other.x, robot.start.y - other.y) < MIN_START_SEPARATION:
                message = (
                    f"closer than {MIN_START_SEPARATION} m to the start "
                    f"of robots[{j}] '{robots[j].name}'"
                )
                found.append((i, 2, f"robots[{i}].start", message))
    found.sort(key=lambda item: item[:2])  # per robot: name, namespace, starts (stable)
    return [(where, message) for _, _, where, message in found]


def _workspace_problems(mission: Mission) -> list[tuple[str, str]]:
    """Starts, goals and tasks outside the declared workspace.

    Returns:
        ``(field path, message)`` pairs; empty without a workspace.
    """
    ws = mission.workspace
    if ws is None:
        return []
    problems: list[tuple[str, str]] = []
    where = f"is outside the workspace {ws.describe()}"
    for i, robot in enumerate(mission.robots):
        if not ws.contains(robot.start.x, robot.start.y):
            problems.append(
                (
                    f"robots[{i}].start",
                    f"start ({robot.start.x:g}, {robot.start.y:g}) of robot '{robot.name}' {where}",
                )
            )
    for robot_name, goals in (mission.goals or {}).items():
        for k, goal in enumerate(goals):
            if not ws.contains(goal.x, goal.y):
                problems.append(
                    (
                        _loc_to_path(("goals", robot_name, k)),
                        f"goal {k} ({goal.x:g}, {goal.y:g}) of robot {robot_name!r} {where}",
                    )
                )
    for i, task in enumerate(mission.tasks or []):
        if not ws.contains(task.x, task.y):
            problems.append((f"tasks[{i}]", f"task '{task.name}' ({task.x:g}, {task.y:g}) {where}"))
        for k, stop in enumerate(task.stops or []):
            if not ws.contains(stop.x, stop.y):
                problems.append(
                    (
                        f"tasks[{i}].stops[{k}]",
                        f"stop {k} ({stop.x:g}, {stop.y:g}) of task '{task.name}' {where}",
                    )
                )
    return problems


def _semantic_problems(mission: Mission, work_required: bool = True) -> list[tuple[str, str]]:
    """Cross-field checks pydantic cannot express per field (``work_required``: goals or tasks).

    Returns:
        ``(field path, message)`` pairs; empty when the mission is consistent.
    """
    problems = _robot_problems(mission)
    names = {r.name for r in mission.robots}
    if mission.goals is None and mission.tasks is None and work_required:
        problems.append(("(root)", "no work: give either 'goals' (per robot) or 'tasks' (a pool)"))
    if mission.goals is not None and mission.tasks is not None:
        problems.append(("(root)", "give either 'goals' or 'tasks', not both"))
    if mission.goals is not None:
        if not mission.goals:
            problems.append(("goals", "must name at least one robot"))
        known = ", ".join(r.name for r in mission.robots)
        for robot_name in mission.goals:
            if robot_name not in names:
                problems.append(
                    (
                        _loc_to_path(("goals", robot_name)),
                        f"unknown robot {robot_name!r} (robots: {known})",
                    )
                )
    if mission.tasks is not None:
        tasks = mission.tasks
        for i, first in repeats(t.name for t in tasks):
            problems.append(
                (f"tasks[{i}].name", f"duplicate task name '{tasks[i].name}' (also tasks[{first}])")
            )
        known = ", ".join(r.name for r in mission.robots)
        for i, task in enumerate(tasks):
            if task.robot is not None and task.robot not in names:
                problems.append(
                    (f"tasks[{i}].robot", f"unknown robot {task.robot!r} (robots: {known})")
                )
            if task.deadline > 0.0 and task.deadline < task.earliest_start:
                problems.append(
                    (
                        f"tasks[{i}].deadline",
                        f"{task.deadline:g} s is before earliest_start {task.earliest_start:g} s",
                    )
                )
        rollouts = len(mission.robots) * len(tasks) + len(tasks) * (len(tasks) - 1)
        if mission.allocation == AllocationCost.TIME and rollouts > MAX_TIME_ROLLOUTS:
            problems.append(
                (
                    "allocation",
                    f"'time' needs {rollouts} controller rollouts for {len(mission.robots)} "
                    f"robots and {len(tasks)} tasks (robots x tasks + tasks x (tasks - 1)), at "
                    f"most {MAX_TIME_ROLLOUTS}; use 'distance' or a smaller pool",
                )
            )
    return problems + _workspace_problems(mission)


def _normalise(mission: Mission) -> None:
    """Canonical namespaces; headings into (-pi, pi], noting those that were really wrapped.

    Args:
        mission: A valid mission, changed in place.
    """
    notes = mission.notes

    def wrap(obj: BaseModel, field: str, where: str) -> None:
        """Normalise one angle field.

        Args:
            obj: The model holding it.
            field: Its name.
            where: Its field path (for the note).
        """
        value = getattr(obj, field)
        wrapped = normalize_angle(value)
        if abs(value) > 2.0 * math.pi:  # not just +-pi written with a few digits
            notes.append((where, f"heading {value:g} rad normalised to {wrapped:.6f} rad"))
        setattr(obj, field, wrapped)

    for i, robot in enumerate(mission.robots):
        robot.namespace = normalize_namespace(robot.namespace)
        wrap(robot.start, "yaw", f"robots[{i}].start.yaw")
    for robot_name, goals in (mission.goals or {}).items():
        for k, goal in enumerate(goals):
            wrap(goal, "final_heading", _loc_to_path(("goals", robot_name, k, "final_heading")))
    for i, task in enumerate(mission.tasks or []):
        wrap(task, "final_heading", f"tasks[{i}].final_heading")
        for k, stop in enumerate(task.stops or []):
            wrap(stop, "final_heading", f"tasks[{i}].stops[{k}].final_heading")


def parse_mission(
    data: Any, source: str | Path = "<mission>", *, work_required: bool = True
) -> Mission:
    """Validate already-parsed YAML/JSON data as a mission.

    Args:
        data: The parsed document.
        source: File name used in error messages.
        work_required: A mission without ``goals`` and ``tasks`` is an error (``fleet serve``
            passes False: robots only is a valid fleet to serve).

    Returns:
        The validated mission with namespaces and headings normalised (see ``Mission.notes``).

    Raises:
        MissionError: Listing every problem found.
    """
    if data is None:
        raise MissionError(source, [("(root)", "mission file is empty")])
    if not isinstance(data, dict):
        raise MissionError(source, [("(root)", f"expected a mapping, got {type(data).__name__}")])
    problems = _count_problems(data)
    if problems:
        raise MissionError(source, problems)
    try:
        mission = Mission.model_validate(data)
    except ValidationError as exc:
        problems = [(_loc_to_path(e["loc"]), _message(e)) for e in exc.errors()]
        raise MissionError(source, problems) from None
    problems = _semantic_problems(mission, work_required)
    if problems:
        raise MissionError(source, problems)
    _normalise(mission)
    return mission


# ---------------------------------------------------------------------------------- files
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MERGE_TAG = "tag:yaml.org,2002:merge"


def _duplicate_keys(root: yaml.Node) -> list[tuple[str, str]]:
    """Find duplicate mapping keys at any depth of a composed YAML document.

    PyYAML silently keeps the last of two equal keys (a second ``robot1:`` under ``goals`` drops
    the first goal list). Each node is visited once, so aliases cannot make this walk explode.

    Returns:
        ``(field path, message)`` pairs, one per repeated key.
    """
    found: list[tuple[int, str, str]] = []  # (line, field path, message)
    stack: list[tuple[yaml.Node, tuple[Any, ...]]] = [(root, ())]
    seen: set[int] = set()
    while stack:
        node, loc = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.SequenceNode):
            stack.extend((child, (*loc, i)) for i, child in enumerate(node.value))
        elif isinstance(node, yaml.MappingNode):
            first: dict[tuple[str, str], int] = {}
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode) and key.tag != _MERGE_TAG:
                    line = key.start_mark.line + 1
                    ident = (key.tag, key.value)
                    if ident in first:
                        message = (
                            f"duplicate key {shown(key.value)} at line {line} "
                            f"(first at line {first[ident]})"
                        )
                        found.append((line, _loc_to_path(loc), message))
                    first.setdefault(ident, line)
                    stack.append((value, (*loc, key.value)))
                else:
                    stack.append((value, loc))
    return [(loc, message) for _, loc, message in sorted(found)]


def _yaml_problem(exc: yaml.YAMLError, text: str) -> tuple[str, str]:
    """Describe a YAML error as one ``(location, message)`` pair.

    Args:
        exc: The error (scanner, parser, composer, constructor or reader error).
        text: The document (to turn a reader error's offset into a line).

    Returns:
        ``("line L, column C", "YAML syntax error: ...")``.
    """
    mark = getattr(exc, "problem_mark", None)
    if isinstance(exc, yaml.reader.ReaderError):
        line = text.count("\n", 0, exc.position) + 1
        return f"line {line}", f"YAML error: unacceptable character {chr(exc.character)!r}"
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(file)"
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    context = getattr(exc, "context", None)
    detail = f"{problem} ({context})" if context and mark else problem
    return where, f"YAML syntax error: {' '.join(detail.split())}"


_NODE_EVENTS = (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent, yaml.AliasEvent)


def _check_node_count(text: str, source: str | Path) -> None:
    """Refuse documents with more than :data:`MAX_YAML_NODES` nodes, streaming (no tree is built).

    Args:
        text: The document.
        source: File name used in error messages.

    Raises:
        MissionError: When the budget is exceeded, or on a syntax error.
    """
    loader = _Loader(text)
    count = 0
    try:
        while loader.check_event():
            if isinstance(loader.get_event(), _NODE_EVENTS):
                count += 1
                if count > MAX_YAML_NODES:
                    raise MissionError(
                        source,
                        [("(file)", f"more than {MAX_YAML_NODES:,} YAML values; not a mission")],
                    )
    except yaml.YAMLError as exc:
        raise MissionError(source, [_yaml_problem(exc, text)]) from None
    finally:
        loader.dispose()


def load_yaml(text: str, source: str | Path = "<mission>") -> Any:
    """Parse one YAML document, refusing duplicate keys.

    Args:
        text: The document.
        source: File name used in error messages.

    Returns:
        The parsed data.

    Raises:
        MissionError: On a syntax error, several documents, or duplicate keys (all of them).
    """
    _check_node_count(text, source)
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        duplicates = _duplicate_keys(node)
        if duplicates:
            raise MissionError(source, duplicates)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise MissionError(source, [_yaml_problem(exc, text)]) from None
    except RecursionError:  # the pure-Python loader; libyaml bounds the nesting itself
        raise MissionError(source, [("(file)", "YAML nested too deeply")]) from None
    finally:
        loader.dispose()


def read_mission_text(path: str | Path) -> str:
    """Read a mission file as UTF-8 text, refusing files above :data:`MAX_FILE_BYTES` unread.

    Args:
        path: The file.

    Returns:
        The text.

    Raises:
        MissionError: When the file cannot be read, is too large, or is not UTF-8.
    """
    limit = f"mission files are limited to {MAX_FILE_BYTES:,} bytes"
    try:
        size = os.stat(path).st_size
        if size > MAX_FILE_BYTES:
            raise MissionError(path, [("(file)", f"too large: {size:,} bytes; {limit}")])
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)  # a FIFO or /proc file may not report its size
    except OSError as exc:
        raise MissionError(path, [("(file)", f"cannot read: {exc.strerror or exc}")]) from None
    if len(raw) > MAX_FILE_BYTES:
        raise MissionError(path, [("(file)", f"too large: more than {limit}")])
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise MissionError(
            path,
            [
                (
                    f"line {line}, column {column}",
                    f"not UTF-8 text: byte 0x{raw[exc.start]:02x} (save the file as UTF-8)",
                )
            ],
        ) from None


def load_mission(path: str | Path, *, work_required: bool = True) -> Mission:
    """Read and validate a mission file (YAML or JSON).

    Args:
        path: The file.
        work_required: See :func:`parse_mission` (False for ``fleet serve``).

    Returns:
        The validated mission.

    Raises:
        MissionError: When the file is missing, too large, not UTF-8, not YAML, has duplicate keys,
            or is not a valid mission; every problem is listed.
    """
    text = read_mission_text(path)
    return parse_mission(load_yaml(text, path), path, work_required=work_required)


def json_schema() -> dict[str, Any]:
    """Return the JSON Schema of mission files.

    Returns:
        The schema as a dict (draft 2020-12, as produced by pydantic).
    """
    return Mission.model_json_schema()
