"""Validation of the robots file: good files load, bad entries name the file, robot and field."""

from pathlib import Path

import pytest

from sim_drake.robots import RobotsFileError, default_robots, load_robots

CONFIG = Path(__file__).resolve().parents[1] / "config"


def write(tmp_path: Path, text: str) -> Path:
    """Write a robots file.

    Args:
        tmp_path: Directory to write into.
        text: YAML content.

    Returns:
        The file's path.
    """
    path = tmp_path / "robots.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_shipped_files_load() -> None:
    """The default robots file is the GP2 world; the three-robot example has namespaces."""
    gp2 = load_robots(CONFIG / "robots.yaml")
    assert gp2 == default_robots()
    assert [(r.namespace, r.start.x, r.start.y, r.start.yaw) for r in gp2.robots] == [
        ("", 0.0, 0.0, 0.0)
    ]
    three = load_robots(CONFIG / "three_robots.yaml")
    assert [r.namespace for r in three.robots] == ["/robot1", "/robot2", "/robot3"]


def test_namespaces_are_normalised_as_in_launch_files(tmp_path: Path) -> None:
    """``robot1``, ``/robot1/`` and ``/`` mean ``/robot1``, ``/robot1`` and the root namespace."""
    text = "robots:\n  - {name: a, namespace: robot1}\n  - {name: b, namespace: /r2/}\n"
    robots = load_robots(write(tmp_path, text + "  - {name: c, namespace: /}\n"))
    assert [r.namespace for r in robots.robots] == ["/robot1", "/r2", ""]


def test_defaults_fill_in_namespace_and_start(tmp_path: Path) -> None:
    """Only the name is required; namespace defaults to root, start to the origin."""
    robots = load_robots(write(tmp_path, "robots:\n  - name: solo\n"))
    assert robots.robots[0].namespace == ""
    assert (robots.robots[0].start.x, robots.robots[0].start.yaw) == (0.0, 0.0)


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        (
            "  - {name: a, namespace: /a}\n  - {name: b, namespace: /b, start: {x: .nan}}\n",
            "robots[1] (name 'b'): field 'start.x': Input should be a finite number",
        ),
        (  # YAML reads a bare nan as text; numbers are strict (the rule fleet's missions apply)
            "  - {name: a, namespace: /a}\n  - {name: b, namespace: /b, start: {x: nan}}\n",
            "robots[1] (name 'b'): field 'start.x': Input should be a valid number",
        ),
        (
            "  - {name: a, namespace: /a}\n  - {name: b, namespace: /a//b}\n",
            "robots[1] (name 'b'): field 'namespace': invalid ROS namespace '/a//b'",
        ),
        ("  - {name: a, namespace: a}\n  - {name: b, namespace: /a/}\n", "namespace '/a' is used"),
        (
            "  - {name: a, namespace: /a}\n  - {name: b, namespace: 'robot b'}\n",
            "robots[1] (name 'b'): field 'namespace'",
        ),
        ("  - {namespace: /a}\n", "robots[0]: field 'name': Field required"),
        ("  - {name: a, start: {x: 1.0, z: 2.0}}\n", "robots[0] (name 'a'): field 'start.z'"),
        ("  - {name: a, start: {yaw: north}}\n", "robots[0] (name 'a'): field 'start.yaw'"),
        ("  - {name: 1robot}\n", "robots[0] (name '1robot'): field 'name'"),
        (
            "  - {name: a, namespace: /x}\n  - {name: a, namespace: /y}\n",
            "robot name 'a' is used more than once",
        ),
        ("  - {name: a}\n  - {name: b}\n", "robot namespace '' is used more than once"),
        ("  []\n", "field 'robots': List should have at least 1 item"),
    ],
)
def test_bad_entries_are_rejected_with_file_robot_and_field(
    tmp_path: Path, body: str, expected: str
) -> None:
    """Every kind of bad entry raises a message naming the file, the entry and the field."""
    path = write(tmp_path, "robots:\n" + body)
    with pytest.raises(RobotsFileError) as info:
        load_robots(path)
    assert f"robots file '{path}'" in str(info.value)
    assert expected in str(info.value)


def test_unreadable_and_non_yaml_files_are_rejected(tmp_path: Path) -> None:
    """A missing file or broken YAML is a RobotsFileError naming the file."""
    with pytest.raises(RobotsFileError, match="cannot be read"):
        load_robots(tmp_path / "missing.yaml")
    with pytest.raises(RobotsFileError, match="cannot be read"):
        load_robots(write(tmp_path, "robots: [unclosed\n"))
    with pytest.raises(RobotsFileError, match="top level"):
        load_robots(write(tmp_path, "- just a list\n"))
