"""Complete ROS 2 message definitions as ``ros2 bag record`` writes them (``ros2msg``, ROS-free).

An MCAP schema of encoding ``ros2msg`` is the ``.msg`` text of the topic's type followed by the
text of every type it uses, recursively, each preceded by a line of 80 ``=`` and a line
``MSG: <pkg>/<Type>`` (rosbag2's ``LocalMessageDefinitionSource`` and
``docs/message_definition_encoding.md`` of ros2/rosbag2): dependencies in sorted order of their
names as written in the field (a type without a package is in the package of the message using
it), each type once, depth first.

The ``.msg`` / ``.action`` files are the installed ones (``share/<pkg>/msg|action/``, found by the
caller, e.g. through the ament index). Types generated from an ``.action`` file, which have no
file of their own, are built here the way ``rosidl`` generates them: ``X_Goal``, ``X_Result``,
``X_Feedback`` are the three sections of ``X.action``; ``X_FeedbackMessage`` is
``unique_identifier_msgs/UUID goal_id`` + ``X_Feedback feedback`` (rosbag2 on Jazzy leaves these
schemas empty; this text lets Foxglove and ``mcap_ros2`` decode the action feedback topic).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

DELIMITER = "=" * 80
"""The line before each dependency's ``MSG:`` line."""

PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string".split()
)
"""Field types that are not messages (as rosbag2 lists them)."""

_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
"""rosbag2's ``MSG_FIELD_TYPE_REGEX``: the type at the start of a field line."""

_ACTION_PARTS = ("Goal", "Result", "Feedback")
ShareDir = Callable[[str], Path]
"""Maps a package name to its ``share`` folder (raises when it is not installed)."""


class DefinitionNotFoundError(LookupError):
    """No installed ``.msg`` / ``.action`` file defines a type."""


def split_type(name: str) -> tuple[str, str, str]:
    """Split a type name into package, interface kind and type.

    Args:
        name: ``pkg/Type`` (a message) or ``pkg/msg|action|srv/Type``.

    Returns:
        ``(pkg, kind, Type)``; ``kind`` is ``msg`` for a two-part name.

    Raises:
        ValueError: When ``name`` has another shape.
    """
    parts = name.split("/")
    if len(parts) == 2 and all(parts):
        return parts[0], "msg", parts[1]
    if len(parts) == 3 and all(parts):
        return parts[0], parts[1], parts[2]
    raise ValueError(f"not a ROS type name: {name!r} (expected pkg/Type or pkg/msg/Type)")


def dependencies(text: str, package: str) -> list[str]:
    """The message types a ``.msg`` text uses, as rosbag2 finds them.

    Args:
        text: The ``.msg`` text.
        package: Its package (for types written without one).

    Returns:
        Sorted ``pkg/Type`` names, primitives left out.
    """
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        kind = match[1]
        if kind in PRIMITIVES:
            continue
        found.add(kind if "/" in kind else f"{package}/{kind}")
    return sorted(found)


def _action_sections(path: Path) -> list[str]:
    """The goal, result and feedback sections of an ``.action`` file."""
    sections: list[list[str]] = [[]]
    for line in path.read_text(encoding="utf-8").splitlines(keepends=True):
        if line.strip() == "---":
            sections.append([])
        else:
            sections[-1].append(line)
    if len(sections) != 3:
        raise DefinitionNotFoundError(f"{path}: expected 3 sections separated by '---'")
    return ["".join(s) for s in sections]


def definition(name: str, share_dir: ShareDir) -> str:
    """The text of one type (no dependencies).

    Args:
        name: ``pkg/Type`` or ``pkg/kind/Type``.
        share_dir: Finds a package's share folder.

    Returns:
        The ``.msg`` file, the section of the ``.action`` file, or the generated
        ``FeedbackMessage`` text.

    Raises:
        DefinitionNotFoundError: When no installed file defines it.
    """
    package, kind, short = split_type(name)
    try:
        share = Path(share_dir(package))
    except LookupError as exc:
        raise DefinitionNotFoundError(f"{name}: package {package!r} is not installed") from exc
    msg = share / "msg" / f"{short}.msg"
    if kind == "msg" and msg.is_file():
        return msg.read_text(encoding="utf-8")
    base, _, part = short.rpartition("_")
    action = share / "action" / f"{base}.action"
    if kind in ("msg", "action") and base and action.is_file():
        if part in _ACTION_PARTS:
            return _action_sections(action)[_ACTION_PARTS.index(part)]
        if part == "FeedbackMessage":
            return f"unique_identifier_msgs/UUID goal_id\n{package}/{base}_Feedback feedback\n"
    raise DefinitionNotFoundError(f"{name}: no {msg} (nor an action part in {share / 'action'})")


def full_text(name: str, share_dir: ShareDir) -> str:
    r"""The complete ``ros2msg`` definition of a type, byte for byte as rosbag2 builds it.

    Args:
        name: The topic's type as the ROS graph names it, e.g. ``nav_msgs/msg/Odometry``.
        share_dir: Finds a package's share folder (e.g.
            ``ament_index_python.packages.get_package_share_directory``).

    Returns:
        The root text, then for each dependency ``"\n" + 80 "=" + "\nMSG: pkg/Type\n" + text``.

    Raises:
        DefinitionNotFoundError: When the type or a dependency has no installed definition.
    """
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        """The text of ``type_name`` followed by its not yet written dependencies."""
        if depth <= 0:
            raise DefinitionNotFoundError(f"{name}: dependencies nest too deeply")
        text = definition(type_name, share_dir)
        out = text
        for dep in dependencies(text, split_type(type_name)[0]):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{DELIMITER}\nMSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(name, 50)
