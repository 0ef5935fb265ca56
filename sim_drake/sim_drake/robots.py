"""The robots file: which robots to simulate, their namespaces and start poses (pydantic-validated).

Format (docs/CONVENTIONS.md)::

    robots:
      - name: robot1          # unique
        namespace: /robot1    # "" = root namespace (GP2)
        start: {x: 0.0, y: 0.0, yaw: 0.0}

An entry is a :class:`sim_drake.robot_model.RobotEntry`, the model fleet's missions share: names
are identifiers, namespaces are normalised (``robot1`` means ``/robot1``) and checked with rclpy's
rules, start poses are finite numbers. A bad entry raises :class:`RobotsFileError` whose message
names the file, the robot entry (index and name) and the field.
"""

from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from sim_drake.robot_model import RobotEntry, StartPose, repeats

__all__ = [
    "RobotEntry",
    "RobotsFile",
    "RobotsFileError",
    "StartPose",
    "default_robots",
    "load_robots",
]


class RobotsFileError(ValueError):
    """A robots file that cannot be read or does not validate."""


class RobotsFile(BaseModel):
    """The whole robots file.

    Attributes:
        robots: At least one robot; names and namespaces unique.
    """

    model_config = ConfigDict(extra="forbid")
    robots: list[RobotEntry] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> "RobotsFile":
        """Require unique names and (normalised) namespaces."""
        for attribute in ("name", "namespace"):
            values = [getattr(robot, attribute) for robot in self.robots]
            found = repeats(values)
            if found:
                value = values[found[0][0]]
                raise ValueError(f"robot {attribute} {value!r} is used more than once")
        return self


def default_robots() -> RobotsFile:
    """The GP2 world: one robot ``rosbot`` in the root namespace at the origin, yaw 0.

    Returns:
        What the sim runs when its ``robots_file`` parameter is "" (equal to the shipped
        ``config/robots.yaml``).
    """
    return RobotsFile(robots=[RobotEntry(name="rosbot")])


def _describe(error: dict, raw: object) -> str:
    """Turn one pydantic error into "robots[i] (name 'n'): field 'f': message"."""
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
