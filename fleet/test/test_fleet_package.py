"""Package metadata and launch file checks (static; the launch test itself needs launch_ros)."""

import ast
import importlib.util
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from devkit.testing.launch_files import load_launch_file

PACKAGE = Path(__file__).resolve().parents[1]


def test_package_xml() -> None:
    """package.xml: ament_python, Apache-2.0, team maintainer, the rosdep keys the code imports."""
    root = ET.parse(PACKAGE / "package.xml").getroot()
    assert root.findtext("name") == "fleet"
    assert root.findtext("license") == "Apache-2.0"
    maintainer = root.find("maintainer")
    assert maintainer.text == "GP2 Team" and maintainer.get("email") == "gp2.team@example.com"
    assert root.find("export/build_type").text == "ament_python"
    deps = {e.text for e in root.findall("exec_depend")}
    assert deps >= {
        "rclpy", "std_srvs", "diagnostic_msgs", "action_msgs", "rcl_interfaces",
        "group_gp2_interfaces", "group_gp2", "sim_drake", "python3-pydantic", "python3-scipy",
        "python3-yaml", "python3-rich", "python3-matplotlib",
    }  # fmt: skip


def test_setup_py_entry_points_and_launch_install() -> None:
    """setup.py declares the console scripts and installs launch/."""
    text = (PACKAGE / "setup.py").read_text(encoding="utf-8")
    assert '"fleet = fleet.cli:main"' in text
    assert "mission_runner = fleet.cli:runner_main" in text
    assert 'glob("launch/*.launch.py")' in text
    assert (PACKAGE / "resource" / "fleet").exists()


def test_launch_file_parses_and_declares_arguments() -> None:
    """The launch file is valid Python with generate_launch_description and its arguments."""
    source = (PACKAGE / "launch" / "fleet.launch.py").read_text(encoding="utf-8")
    tree = ast.parse(source)
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    for arg in ("mission", "real_time_factor", "lockstep", "use_sim"):
        assert f'"{arg}"' in source
    for executable in ("drake_sim", "navigate_to_goal_server", "mission_runner"):
        assert f'"{executable}"' in source


@pytest.mark.skipif(
    importlib.util.find_spec("launch_ros") is None,
    reason="launch_ros is not installed here (PyPI ROS wheels); needs a standard ROS 2 install",
)
def test_launch_description_builds(tmp_path: Path) -> None:
    """On a ROS install: the description builds and expands to sim, servers and runner."""
    from launch import LaunchContext

    module = load_launch_file(PACKAGE / "launch" / "fleet.launch.py", "fleet_launch")
    description = module.generate_launch_description()
    context = LaunchContext()
    mission = PACKAGE.parent / "missions" / "triangle_3robots.yaml"
    context.launch_configurations.update(
        {"mission": str(mission), "real_time_factor": "1.0", "lockstep": "true", "use_sim": "true"}
    )
    nodes = module._mission_nodes(context)
    assert len(nodes) == 1 + 3 + 1
    assert description.entities
