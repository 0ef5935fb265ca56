"""Mission files: the pydantic schema, loading and validation (ROS-free).

A mission names its robots (name, namespace, start pose) and their work, either as an ordered goal
list per robot (``goals``) or as a pool of unassigned ``tasks`` that the dispatcher allocates. Every
problem in a file is reported before anything moves, as ``<file>: <field path>: <what is wrong>``.
"""

from __future__ import annotations

import math
import re
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, Strict, ValidationError

#: A finite number; YAML integers are accepted, strings and booleans are not.
Finite = Annotated[float, Strict(), AllowInfNan(False)]
#: A strictly positive finite number (tolerances, timeouts).
Positive = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0.0)]
#: ROS name token: what a robot name must look like (it becomes part of service names).
NAME_PATTERN = r"^[A-Za-z][A-Za-z0-9_]*$"
_NAMESPACE_RE = re.compile(r"^(/[A-Za-z][A-Za-z0-9_]*)+$")
#: Two robots may not start closer than this (m): the ROSbot body is about 0.2 m long.
MIN_START_SEPARATION = 0.25


class FailurePolicy(StrEnum):
    """What happens when a goal fails (rejected, aborted, timed out, canceled elsewhere, lost).

    Attributes:
        CONTINUE: The robot goes on with its next goal.
        ABORT_ROBOT: The robot's remaining goals are skipped; the other robots carry on.
        ABORT_MISSION: Every robot's current goal is canceled and all remaining goals are skipped.
    """

    CONTINUE = "continue"
    ABORT_ROBOT = "abort_robot"
    ABORT_MISSION = "abort_mission"


class _Strict(BaseModel):
    """Base model: unknown keys are errors (they are almost always typos)."""

    model_config = ConfigDict(extra="forbid")


class Pose2D(_Strict):
    """A planar pose in the ``odom`` frame.

    Attributes:
        x: Position x (m).
        y: Position y (m).
        yaw: Heading (rad).
    """

    x: Finite
    y: Finite
    yaw: Finite = 0.0


class GoalSpec(_Strict):
    """One navigation goal with optional per-goal overrides.

    Attributes:
        x: Goal position x (m, odom frame).
        y: Goal position y (m, odom frame).
        final_heading: Heading to reach at the goal (rad).
        goal_tolerance: Position tolerance (m) for this goal; None keeps the server's.
        yaw_tolerance: Heading tolerance (rad) for this goal; None keeps the server's.
        timeout: Seconds (ROS time) after which the goal is canceled and counts as failed.
        on_failure: Failure policy for this goal; None inherits the robot's or the mission's.
    """

    x: Finite
    y: Finite
    final_heading: Finite = 0.0
    goal_tolerance: Positive | None = None
    yaw_tolerance: Positive | None = None
    timeout: Positive | None = None
    on_failure: FailurePolicy | None = None


class TaskSpec(GoalSpec):
    """A pool task: a goal with a unique name that the dispatcher assigns to one robot.

    Attributes:
        name: Unique task name.
    """

    name: Annotated[str, Field(pattern=NAME_PATTERN)]


class RobotSpec(_Strict):
    """One robot of the mission.

    Attributes:
        name: Unique robot name (a ROS name token, e.g. ``robot2``).
        namespace: ROS namespace of its topics and action server; "" is the root namespace (GP2).
        start: Start pose given to the simulation.
        on_failure: Failure policy for this robot's goals; None inherits the mission's.
    """

    name: Annotated[str, Field(pattern=NAME_PATTERN)]
    namespace: Annotated[str, Strict()] = ""
    start: Pose2D = Pose2D(x=0.0, y=0.0, yaw=0.0)
    on_failure: FailurePolicy | None = None


class Defaults(_Strict):
    """Mission-wide defaults for every goal.

    Attributes:
        timeout: Per-goal timeout (s, ROS time); None disables it.
        on_failure: Failure policy used when neither the goal nor the robot sets one.
        goal_tolerance: Position tolerance (m); None keeps the server's parameter.
        yaw_tolerance: Heading tolerance (rad); None keeps the server's parameter.
    """

    timeout: Positive | None = None
    on_failure: FailurePolicy = FailurePolicy.ABORT_ROBOT
    goal_tolerance: Positive | None = None
    yaw_tolerance: Positive | None = None


class Mission(_Strict):
    """A whole mission file.

    Attributes:
        name: Mission name (used in reports and plots).
        description: Free text.
        defaults: Mission-wide goal defaults.
        robots: The robots, at least one.
        goals: Ordered goals per robot name (robots without an entry stay idle), or None.
        tasks: A pool of unassigned tasks allocated by the dispatcher, or None.
    """

    name: Annotated[str, Strict(), Field(min_length=1)] = "mission"
    description: Annotated[str, Strict()] = ""
    defaults: Defaults = Defaults()
    robots: Annotated[list[RobotSpec], Field(min_length=1)]
    goals: dict[str, Annotated[list[GoalSpec], Field(min_length=1)]] | None = None
    tasks: Annotated[list[TaskSpec], Field(min_length=1)] | None = None

    def robot(self, name: str) -> RobotSpec:
        """Return the robot called ``name``.

        Args:
            name: Robot name.

        Returns:
            The robot's spec.

        Raises:
            KeyError: When no robot has that name.
        """
        for robot in self.robots:
            if robot.name == name:
                return robot
        raise KeyError(name)

    def policy_for(self, robot: str, goal: GoalSpec) -> FailurePolicy:
        """Resolve the failure policy of one goal (goal, then robot, then mission default).

        Args:
            robot: Robot name.
            goal: The goal.

        Returns:
            The effective policy.
        """
        return goal.on_failure or self.robot(robot).on_failure or self.defaults.on_failure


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


def normalize_namespace(namespace: str) -> str:
    """Return the canonical namespace: "" for the root, else ``/a/b`` without a trailing slash.

    Args:
        namespace: Namespace as written in the file.

    Returns:
        The canonical namespace.
    """
    stripped = namespace.strip().strip("/")
    return f"/{stripped}" if stripped else ""


def _loc_to_path(loc: tuple[Any, ...]) -> str:
    """Format a pydantic error location as ``robots[1].start.x``.

    Args:
        loc: The location tuple.

    Returns:
        A dotted path with list indices in brackets; ``(root)`` for the empty location.
    """
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out or "(root)"


def _semantic_problems(mission: Mission) -> list[tuple[str, str]]:
    """Cross-field checks pydantic cannot express per field.

    Args:
        mission: A structurally valid mission.

    Returns:
        ``(field path, message)`` pairs; empty when the mission is consistent.
    """
    problems: list[tuple[str, str]] = []
    names: dict[str, int] = {}
    namespaces: dict[str, int] = {}
    for i, robot in enumerate(mission.robots):
        if robot.name in names:
            problems.append(
                (
                    f"robots[{i}].name",
                    f"duplicate robot name '{robot.name}' (also robots[{names[robot.name]}])",
                )
            )
        names.setdefault(robot.name, i)
        ns = normalize_namespace(robot.namespace)
        if ns and not _NAMESPACE_RE.match(ns):
            problems.append(
                (f"robots[{i}].namespace", f"invalid ROS namespace '{robot.namespace}'")
            )
        elif ns in namespaces:
            problems.append(
                (
                    f"robots[{i}].namespace",
                    f"duplicate namespace '{ns or '/'}' (also robots[{namespaces[ns]}])",
                )
            )
        namespaces.setdefault(ns, i)
        for j in range(i):
            other = mission.robots[j].start
            if math.hypot(robot.start.x - other.x, robot.start.y - other.y) < MIN_START_SEPARATION:
                problems.append(
                    (
                        f"robots[{i}].start",
                        f"closer than {MIN_START_SEPARATION} m to the start "
                        f"of robots[{j}] '{mission.robots[j].name}'",
                    )
                )
    if mission.goals is None and mission.tasks is None:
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
                    (f"goals.{robot_name}", f"unknown robot '{robot_name}' (robots: {known})")
                )
    if mission.tasks is not None:
        seen: dict[str, int] = {}
        for i, task in enumerate(mission.tasks):
            if task.name in seen:
                problems.append(
                    (
                        f"tasks[{i}].name",
                        f"duplicate task name '{task.name}' (also tasks[{seen[task.name]}])",
                    )
                )
            seen.setdefault(task.name, i)
    return problems


def parse_mission(data: Any, source: str | Path = "<mission>") -> Mission:
    """Validate already-parsed YAML/JSON data as a mission.

    Args:
        data: The parsed document.
        source: File name used in error messages.

    Returns:
        The validated mission with namespaces normalised.

    Raises:
        MissionError: Listing every problem found.
    """
    if data is None:
        raise MissionError(source, [("(root)", "mission file is empty")])
    if not isinstance(data, dict):
        raise MissionError(source, [("(root)", f"expected a mapping, got {type(data).__name__}")])
    try:
        mission = Mission.model_validate(data)
    except ValidationError as exc:
        problems = [(_loc_to_path(e["loc"]), e["msg"]) for e in exc.errors()]
        raise MissionError(source, problems) from None
    problems = _semantic_problems(mission)
    if problems:
        raise MissionError(source, problems)
    for robot in mission.robots:
        robot.namespace = normalize_namespace(robot.namespace)
    return mission


def load_mission(path: str | Path) -> Mission:
    """Read and validate a mission file (YAML or JSON).

    Args:
        path: The file.

    Returns:
        The validated mission.

    Raises:
        MissionError: When the file is missing, is not YAML, or is not a valid mission.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionError(path, [("(file)", f"cannot read: {exc.strerror or exc}")]) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(file)"
        problem = getattr(exc, "problem", None) or str(exc)
        raise MissionError(path, [(where, f"YAML syntax error: {problem}")]) from None
    return parse_mission(data, path)


def json_schema() -> dict[str, Any]:
    """Return the JSON Schema of mission files.

    Returns:
        The schema as a dict (draft 2020-12, as produced by pydantic).
    """
    return Mission.model_json_schema()
