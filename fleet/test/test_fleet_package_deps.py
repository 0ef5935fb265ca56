"""Every ROS package the fleet code imports is declared in fleet/package.xml (rosdep needs it)."""

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
#: Python modules that are not ROS packages (covered by python3-* keys or the standard library).
_NOT_ROS = {
    "fleet",
    "rich",
    "yaml",
    "pydantic",
    "pydantic_core",
    "scipy",
    "numpy",
    "matplotlib",
    "fastapi",  # python3-fastapi, python3-uvicorn in package.xml (fleet serve --http)
    "uvicorn",
    "launch_ros",
    "foxglove",  # foxglove-sdk: pip only (requirements.txt), no rosdep key
    "mcap",  # pip (requirements.txt), no rosdep key: named in a comment of package.xml
    "mcap_ros2",
}


def _imported_ros_packages() -> set[str]:
    """Top-level names imported by fleet/fleet/**/*.py that are ROS packages.

    Returns:
        Package names such as ``rclpy`` or ``unique_identifier_msgs``.
    """
    import sys

    names: set[str] = set()
    for path in (PACKAGE / "fleet").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in _NOT_ROS}


def test_every_imported_ros_package_is_an_exec_depend() -> None:
    """unique_identifier_msgs, action_msgs, ... : nothing imported is missing from package.xml."""
    deps = {e.text for e in ET.parse(PACKAGE / "package.xml").getroot().findall("exec_depend")}
    imported = _imported_ros_packages()
    assert "unique_identifier_msgs" in imported and "rclpy" in imported
    assert imported - deps == set()
