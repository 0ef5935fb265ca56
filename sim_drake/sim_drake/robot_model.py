"""The one model of a robot's name, namespace and start pose (ROS-free, pydantic).

Used by the sim's robots file (:mod:`sim_drake.robots`) and by fleet's mission schema
(``fleet.core.mission.RobotSpec`` extends :class:`RobotEntry`), so that both accept the same robots:

* a name is an identifier (:data:`NAME_PATTERN`, at most :data:`MAX_NAME_LENGTH` characters): it
  becomes a folder, a service and a node name;
* a namespace is "" (the root namespace, as in GP2) or a ROS namespace; it is normalised with
  :func:`normalize_namespace` (``robot1``, ``/robot1`` and ``/robot1/`` all mean ``/robot1``, as a
  namespace in a launch file does) and then checked with the rules of rclpy's
  ``validate_namespace`` (``rmw_validate_namespace``), re-implemented here without ROS
  (https://design.ros2.org/articles/topic_and_service_names.html; fleet's tests compare them with
  rclpy's validators);
* a start pose is finite, strictly numeric (a quoted number is an error), and within
  :data:`MAX_ABS_COORDINATE` of the origin.
"""

from __future__ import annotations

import re
from collections.abc import Hashable, Iterable
from typing import Annotated

from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    ValidationInfo,
    field_validator,
)
from pydantic_core import PydanticCustomError

#: Identifier: what robot (and fleet's mission and task) names must look like.
NAME_PATTERN = r"^[A-Za-z][A-Za-z0-9_]*$"
#: Robot, mission and task names: at most this many characters.
MAX_NAME_LENGTH = 64
#: |x| and |y| of every start (and fleet's goals, tasks, workspace bounds) are at most this (m).
MAX_ABS_COORDINATE = 1_000.0
#: ``rmw``'s limits: a fully qualified topic or service name has at most 255 - 8 characters, a
#: namespace two fewer, a node name 255.
ROS_MAX_NAME_LENGTH = 247
ROS_MAX_NAMESPACE_LENGTH = ROS_MAX_NAME_LENGTH - 2
ROS_MAX_NODE_NAME_LENGTH = 255

#: A finite number; YAML integers are accepted, strings and booleans are not.
Finite = Annotated[float, Strict(), AllowInfNan(False)]
#: A coordinate (m): finite and within :data:`MAX_ABS_COORDINATE`.
Coordinate = Annotated[Finite, Field(ge=-MAX_ABS_COORDINATE, le=MAX_ABS_COORDINATE)]
#: A name that becomes part of a path or a ROS name.
Identifier = Annotated[str, Strict(), Field(pattern=NAME_PATTERN, max_length=MAX_NAME_LENGTH)]

_ROS_CHARS = re.compile(r"[A-Za-z0-9_/]*")
_NODE_CHARS = re.compile(r"[A-Za-z0-9_]*")


def shown(value: str, limit: int = 60) -> str:
    """Quote a user-supplied string for a one-line message (escaped, long ones shortened).

    Args:
        value: The string.
        limit: Longest part shown; beyond it the middle is elided and the length given.

    Returns:
        ``repr(value)``, or its head and tail with the length.
    """
    if len(value) <= limit:
        return repr(value)
    return f"{value[: limit // 2]!r}...{value[-limit // 4 :]!r} ({len(value)} characters)"


def full_name_problem(name: str) -> str | None:
    """Check a fully qualified topic or service name with ``rmw_validate_full_topic_name``'s rules.

    Args:
        name: The name, e.g. ``/robot1/navigate_to_goal/_action/send_goal``.

    Returns:
        What is wrong, or None when rclpy accepts the name.
    """
    if not name:
        return "must not be empty"
    if name[0] != "/":
        return "must be absolute (start with '/')"
    if name[-1] == "/":
        return "must not end with '/'"
    bad = next((i for i, c in enumerate(name) if not _ROS_CHARS.fullmatch(c)), None)
    if bad is not None:
        return f"must contain only letters, digits, '_' and '/' ({name[bad]!r} at index {bad})"
    if "//" in name:
        return "must not contain '//'"
    if re.search(r"/[0-9]", name):
        return "no part may start with a digit"
    if len(name) > ROS_MAX_NAME_LENGTH:
        return f"is {len(name)} characters long; ROS allows {ROS_MAX_NAME_LENGTH}"
    return None


def namespace_problem(namespace: str) -> str | None:
    """Check an absolute namespace with ``rmw_validate_namespace``'s rules (``/`` is the root).

    Args:
        namespace: The namespace, absolute (normalise a written one first).

    Returns:
        What is wrong, or None when rclpy accepts it.
    """
    if namespace == "/":  # the root namespace; the only name that may end with '/'
        return None
    problem = full_name_problem(namespace)
    if problem is None and len(namespace) > ROS_MAX_NAMESPACE_LENGTH:
        problem = f"is {len(namespace)} characters long; ROS allows {ROS_MAX_NAMESPACE_LENGTH}"
    return problem


def node_name_problem(name: str) -> str | None:
    """Check a node name with ``rmw_validate_node_name``'s rules.

    Args:
        name: The node name (no namespace).

    Returns:
        What is wrong, or None when rclpy accepts it.
    """
    if not name:
        return "must not be empty"
    bad = next((i for i, c in enumerate(name) if not _NODE_CHARS.fullmatch(c)), None)
    if bad is not None:
        return f"must contain only letters, digits and '_' ({name[bad]!r} at index {bad})"
    if name[0].isdigit():
        return "must not start with a digit"
    if len(name) > ROS_MAX_NODE_NAME_LENGTH:
        return f"is {len(name)} characters long; ROS allows {ROS_MAX_NODE_NAME_LENGTH}"
    return None


def normalize_namespace(namespace: str) -> str:
    """Return the canonical namespace: "" for the root, else ``/a/b`` without a trailing slash.

    Only the slashes at either end are removed (``robot1`` and ``/robot1/`` become ``/robot1``,
    ``/`` becomes ""); whitespace is kept (and then rejected as an invalid character).

    Args:
        namespace: Namespace as written in the file.

    Returns:
        The canonical namespace.
    """
    stripped = namespace.strip("/")
    return f"/{stripped}" if stripped else ""


def repeats(values: Iterable[Hashable]) -> list[tuple[int, int]]:
    """Find the values that occur more than once (the uniqueness check of names and namespaces).

    Args:
        values: The values in file order.

    Returns:
        ``(index, index of the first occurrence)`` for every repeated value after its first.
    """
    first: dict[Hashable, int] = {}
    found: list[tuple[int, int]] = []
    for i, value in enumerate(values):
        if value in first:
            found.append((i, first[value]))
        first.setdefault(value, i)
    return found


class StartPose(BaseModel):
    """A start pose in the world (= ``odom``) frame; omitted fields are 0.

    Attributes:
        x: Position x (m).
        y: Position y (m).
        yaw: Heading (rad); fleet normalises it into (-pi, pi] when a mission is loaded.
    """

    model_config = ConfigDict(extra="forbid")
    x: Coordinate = 0.0
    y: Coordinate = 0.0
    yaw: Finite = 0.0


class RobotEntry(BaseModel):
    """One robot: its name, namespace and start pose (the sim's robots file, fleet's missions).

    Attributes:
        name: Unique robot name (an identifier, e.g. ``robot2``; it becomes a service name).
        namespace: ROS namespace of its topics and action server, normalised ("" is the root
            namespace, as in GP2; ``robot1`` becomes ``/robot1``).
        start: Start pose given to the simulation.
    """

    model_config = ConfigDict(extra="forbid")
    name: Identifier
    namespace: Annotated[str, Strict()] = ""
    start: StartPose = Field(default_factory=StartPose)

    @field_validator("namespace")
    @classmethod
    def _ros_namespace(cls, namespace: str, info: ValidationInfo) -> str:
        """Normalise the namespace and apply rclpy's namespace rules (and :meth:`_name_problem`)."""
        ns = normalize_namespace(namespace)
        problem = namespace_problem(ns or "/")
        if problem is None:
            problem = cls._name_problem(ns, info.data.get("name", "robot"))
        if problem is not None:
            raise PydanticCustomError(
                "ros_namespace",
                "invalid ROS namespace {namespace}: {problem}",
                {"namespace": shown(namespace), "problem": problem},
            )
        return ns

    @classmethod
    def _name_problem(cls, namespace: str, name: str) -> str | None:
        """Hook for the names a user builds from a valid namespace (fleet's run-time names).

        Args:
            namespace: The normalised namespace ("" for the root).
            name: The robot's name ("robot" when the name itself is invalid).

        Returns:
            What is wrong, or None; the base model adds no rule.
        """
        return None
