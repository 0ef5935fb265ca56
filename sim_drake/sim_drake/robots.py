"""The robots file: which robots to simulate, their namespaces and start poses (pydantic-validated).

Format (docs/CONVENTIONS.md)::

    robots:
      - name: robot1          # unique
        namespace: /robot1    # "" = root namespace (GP2)
        start: {x: 0.0, y: 0.0, yaw: 0.0}

A bad entry raises :class:`RobotsFileError` whose message names the file, the robot entry (index and
name) and the field.
"""

import math
import re
from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_NAMESPACE = re.compile(r"^(/[A-Za-z][A-Za-z0-9_]*)+$")


class RobotsFileError(ValueError):
    """A robots file that cannot be read or does not validate."""


class StartPose(BaseModel):
    """A start pose in the world frame.

    Attributes:
        x: Position x in m.
        y: Position y in m.
        yaw: Heading in rad.
    """

    model_config = ConfigDict(extra="forbid")
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    @field_validator("x", "y", "yaw")
    @classmethod
    def _finite(cls, value: float) -> float:
        """Reject NaN and infinity.

        Args:
            value: The coordinate.

        Returns:
            The coordinate, unchanged.

        Raises:
            ValueError: When the value is not finite.
        """
        if not math.isfinite(value):
            raise ValueError("must be a finite number")
        return value


class RobotEntry(BaseModel):
    """One simulated robot.

    Attributes:
        name: Unique robot name (letters, digits, underscores; starts with a letter).
        namespace: ROS namespace of its topics, "" for the root namespace.
        start: Start pose in the world frame.
    """

    model_config = ConfigDict(extra="forbid")
    name: str
    namespace: str = ""
    start: StartPose = Field(default_factory=StartPose)

    @field_validator("name")
    @classmethod
    def _valid_name(cls, value: str) -> str:
        """Require a ROS-name-like robot name.

        Args:
            value: The name.

        Returns:
            The name, unchanged.

        Raises:
            ValueError: When the name has characters ROS names cannot hold.
        """
        if not _NAME.match(value):
            raise ValueError("must start with a letter and hold only letters, digits and '_'")
        return value

    @field_validator("namespace")
    @classmethod
    def _valid_namespace(cls, value: str) -> str:
        """Require "" or an absolute ROS namespace such as ``/robot1``.

        Args:
            value: The namespace.

        Returns:
            The namespace without a trailing slash.

        Raises:
            ValueError: When the namespace is not a valid absolute ROS namespace.
        """
        value = value.rstrip("/") if value != "/" else ""
        if value and not _NAMESPACE.match(value):
            raise ValueError("must be '' or an absolute ROS namespace like '/robot1'")
        return value


class RobotsFile(BaseModel):
    """The whole robots file.

    Attributes:
        robots: At least one robot; names and namespaces unique.
    """

    model_config = ConfigDict(extra="forbid")
    robots: list[RobotEntry] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> "RobotsFile":
        """Require unique names and namespaces.

        Returns:
            The validated file.

        Raises:
            ValueError: When two robots share a name or a namespace.
        """
        for attribute in ("name", "namespace"):
            seen: set[str] = set()
            for robot in self.robots:
                value = getattr(robot, attribute)
                if value in seen:
                    raise ValueError(f"robot {attribute} {value!r} is used more than once")
                seen.add(value)
        return self


def default_robots() -> RobotsFile:
    """The GP2 world: one robot in the root namespace at the origin, yaw 0.

    Returns:
        The default robots file content.
    """
    return RobotsFile(robots=[RobotEntry(name="rosbot")])


def _describe(error: dict, raw: object) -> str:
    """Turn one pydantic error into "robots[i] (name 'n'): field 'f': message".

    Args:
        error: One entry of ``ValidationError.errors()``.
        raw: The parsed YAML document, used to name the robot entry.

    Returns:
        A one-line description.
    """
    loc = list(error["loc"])
    where = "top level"
    if len(loc) >= 2 and loc[0] == "robots" and isinstance(loc[1], int):
        index = loc[1]
        where = f"robots[{index}]"
        try:
            name = raw["robots"][index].get("name")  # type: ignore[index]
        except (AttributeError, IndexError, KeyError, TypeError):
            name = None
        if name is not None:
            where += f" (name {name!r})"
        loc = loc[2:]
    field = ".".join(str(part) for part in loc) or "<entry>"
    return f"{where}: field '{field}': {error['msg']}"


def load_robots(path: str | Path) -> RobotsFile:
    """Read and validate a robots file.

    Args:
        path: The YAML file.

    Returns:
        The validated robots.

    Raises:
        RobotsFileError: When the file cannot be read, is not YAML, or does not validate; the
            message names the file, the robot entry and the field.
    """
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise RobotsFileError(f"robots file '{path}': cannot be read: {exc}") from exc
    try:
        return RobotsFile.model_validate(raw)
    except ValidationError as exc:
        lines = [_describe(error, raw) for error in exc.errors()]
        raise RobotsFileError(f"robots file '{path}': " + "; ".join(lines)) from exc
