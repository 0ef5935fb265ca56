"""Static checks of the launch file and the package metadata, plus a launch_ros check if present."""

import ast
import importlib.util
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory

from devkit.testing.launch_files import calls, load_launch_file

PACKAGE_DIR = Path(__file__).resolve().parents[1]
LAUNCH_FILE = PACKAGE_DIR / "launch" / "drake_sim.launch.py"


def test_launch_file_starts_drake_sim_with_its_arguments() -> None:
    """Parsed without launch_ros: one drake_sim node, five arguments, default robots file."""
    tree = ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"))
    assert [f.name for f in tree.body if isinstance(f, ast.FunctionDef)] == [
        "generate_launch_description"
    ]
    (node,) = calls(tree, "Node")
    keywords = {k.arg: k.value for k in node.keywords}
    assert ast.literal_eval(keywords["package"]) == "sim_drake"
    assert ast.literal_eval(keywords["executable"]) == "drake_sim"
    assert ast.literal_eval(keywords["output"]) == "screen"
    arguments = [ast.literal_eval(c.args[0]) for c in calls(tree, "DeclareLaunchArgument")]
    assert arguments == ["robots_file", "real_time_factor", "lockstep", "seed", "imu_noise"]
    for call in calls(tree, "DeclareLaunchArgument"):
        assert {k.arg for k in call.keywords} >= {"default_value", "description"}
    share = calls(tree, "get_package_share_directory")
    assert [ast.literal_eval(c.args[0]) for c in share] == ["sim_drake"]
    assert "drake_sim = sim_drake.node:main" in (PACKAGE_DIR / "setup.py").read_text()


def test_launch_and_config_are_installed() -> None:
    """setup.py installs the launch file and the robots files into the package's share."""
    share = Path(get_package_share_directory("sim_drake"))
    assert (share / "launch" / "drake_sim.launch.py").is_file()
    assert (share / "config" / "robots.yaml").is_file()
    assert (share / "config" / "three_robots.yaml").is_file()


@pytest.mark.skipif(
    importlib.util.find_spec("launch_ros") is None,
    reason="launch_ros is not installed (no PyPI wheel); the static launch test covers the file",
)
def test_launch_description_builds_with_launch_ros() -> None:
    """On a standard ROS install: the description holds the five arguments and the node."""
    from launch.actions import DeclareLaunchArgument
    from launch_ros.actions import Node

    entities = (
        load_launch_file(LAUNCH_FILE, "drake_sim_launch").generate_launch_description().entities
    )
    names = [e.name for e in entities if isinstance(e, DeclareLaunchArgument)]
    assert names == ["robots_file", "real_time_factor", "lockstep", "seed", "imu_noise"]
    assert len([e for e in entities if isinstance(e, Node)]) == 1


def test_package_xml_has_license_maintainer_and_rosdep_keys() -> None:
    """Apache-2.0, a maintainer with e-mail, the runtime rosdep keys, and the drake note."""
    text = (PACKAGE_DIR / "package.xml").read_text(encoding="utf-8")
    root = ET.fromstring(text)
    assert root.findtext("name") == "sim_drake"
    assert root.findtext("license") == "Apache-2.0"
    assert root.find("maintainer").get("email") == "gp2.team@example.com"
    depends = {e.text for e in root.findall("exec_depend")}
    assert depends >= {
        "rclpy",
        "geometry_msgs",
        "nav_msgs",
        "rosgraph_msgs",
        "std_msgs",
        "tf2_msgs",
        "python3-numpy",
        "python3-yaml",
        "python3-pydantic",
    }
    assert {e.text for e in root.findall("test_depend")} >= {"python3-pytest", "python3-scipy"}
    assert "Drake (pydrake) has no rosdep key" in text
    assert (PACKAGE_DIR / "resource" / "sim_drake").is_file()
