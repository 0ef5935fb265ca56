"""Checks of launch/gp2.launch.py: statically (always) and with launch_ros (when installed).

``launch`` and ``launch_ros`` have no PyPI wheels, so on this machine the launch description is
checked twice without them: by parsing the file with ``ast``, and by executing
``generate_launch_description()`` against small recording stand-ins for the launch classes.
"""

import ast
import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest
import yaml
from gp2_test_utils import PACKAGE_DIR

LAUNCH_FILE = PACKAGE_DIR / "launch" / "gp2.launch.py"


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    """All calls of a function or class called ``name``.

    Args:
        tree: Parsed module.
        name: Callee name.

    Returns:
        The call nodes.
    """
    return [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and (getattr(n.func, "id", None) == name or getattr(n.func, "attr", None) == name)
    ]


def _kw(call: ast.Call, key: str) -> ast.expr | None:
    """Keyword argument of a call.

    Args:
        call: The call node.
        key: Keyword name.

    Returns:
        The value node or None.
    """
    return next((k.value for k in call.keywords if k.arg == key), None)


def test_launch_file_static_structure() -> None:
    """Both nodes, screen output + tty, goals.yaml via the share directory, two arguments."""
    tree = ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"))
    funcs = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert [f.name for f in funcs] == ["generate_launch_description"]

    nodes = {ast.literal_eval(_kw(c, "executable")): c for c in _calls(tree, "Node")}
    assert set(nodes) == {"navigate_to_goal_server", "navigate_to_goal_client"}
    for call in nodes.values():
        assert ast.literal_eval(_kw(call, "package")) == "group_gp2"
        assert ast.literal_eval(_kw(call, "output")) == "screen"
        assert ast.literal_eval(_kw(call, "emulate_tty")) is True

    share = _calls(tree, "get_package_share_directory")
    assert share and ast.literal_eval(share[0].args[0]) == "group_gp2"
    joins = [c for c in _calls(tree, "join") if any(isinstance(a, ast.Call) for a in c.args)]
    assert joins and [ast.literal_eval(a) for a in joins[0].args[1:]] == ["config", "goals.yaml"]
    goals_var = next(
        t.id
        for n in ast.walk(tree)
        if isinstance(n, ast.Assign) and n.value is joins[0]
        for t in n.targets
    )
    client_params = ast.dump(_kw(nodes["navigate_to_goal_client"], "parameters"))
    assert f"id='{goals_var}'" in client_params, "the client must load goals.yaml"

    args = {ast.literal_eval(c.args[0]): c for c in _calls(tree, "DeclareLaunchArgument")}
    assert ast.literal_eval(_kw(args["goal_tolerance"], "default_value")) == "0.10"
    assert ast.literal_eval(_kw(args["yaw_tolerance"], "default_value")) == "0.05"
    for name in ("goal_tolerance", "yaw_tolerance"):
        assert len(ast.literal_eval(_kw(args[name], "description"))) > 10
    server_params = ast.dump(_kw(nodes["navigate_to_goal_server"], "parameters"))
    for name in ("goal_tolerance", "yaw_tolerance"):
        assert f"Constant(value='{name}')" in server_params
        assert (
            f"func=Name(id='LaunchConfiguration', ctx=Load()), args=[Constant(value='{name}')]"
            in (server_params)
        )
    assert not _calls(tree, "IncludeLaunchDescription"), "the simulation is not included"


class _Recorder:
    """Stand-in for a launch class: records its constructor arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Record the arguments.

        Args:
            *args: Positional arguments.
            **kwargs: Keyword arguments.
        """
        self.args = args
        self.kwargs = kwargs


def _load_with_stand_ins(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """Import the launch file with recording stand-ins for launch and launch_ros.

    Args:
        monkeypatch: Pytest's monkeypatch fixture.

    Returns:
        The imported launch module.
    """
    fakes: dict[str, dict[str, type]] = {
        "launch": {"LaunchDescription": type("LaunchDescription", (_Recorder,), {})},
        "launch.actions": {
            "DeclareLaunchArgument": type("DeclareLaunchArgument", (_Recorder,), {})
        },
        "launch.substitutions": {
            "LaunchConfiguration": type("LaunchConfiguration", (_Recorder,), {})
        },
        "launch_ros": {},
        "launch_ros.actions": {"Node": type("Node", (_Recorder,), {})},
        "launch_ros.parameter_descriptions": {
            "ParameterValue": type("ParameterValue", (_Recorder,), {})
        },
    }
    for mod_name, attrs in fakes.items():
        module = types.ModuleType(mod_name)
        for attr, cls in attrs.items():
            setattr(module, attr, cls)
        monkeypatch.setitem(sys.modules, mod_name, module)
    spec = importlib.util.spec_from_file_location("gp2_launch_under_test", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_description_with_stand_ins(monkeypatch: pytest.MonkeyPatch) -> None:
    """Executing generate_launch_description() wires arguments, server and client correctly.

    Args:
        monkeypatch: Pytest's monkeypatch fixture.
    """
    module = _load_with_stand_ins(monkeypatch)
    description = module.generate_launch_description()
    entities = description.args[0]
    kinds = [type(e).__name__ for e in entities]
    assert kinds[:2] == ["DeclareLaunchArgument", "DeclareLaunchArgument"]
    assert kinds.count("Node") == 2
    server, client = (e for e in entities if type(e).__name__ == "Node")
    assert server.kwargs["executable"] == "navigate_to_goal_server"
    forwarded = server.kwargs["parameters"][0]
    for name in ("goal_tolerance", "yaw_tolerance"):
        value = forwarded[name]
        assert value.kwargs["value_type"] is float
        assert value.args[0].args == (name,)
    goals_path = Path(client.kwargs["parameters"][0])
    assert goals_path.name == "goals.yaml" and goals_path.parent.name == "config"
    # The installed file (colcon build) is the package's config/goals.yaml.
    if goals_path.exists():
        assert yaml.safe_load(goals_path.read_text()) == yaml.safe_load(
            (PACKAGE_DIR / "config" / "goals.yaml").read_text()
        )


def test_launch_description_with_launch_ros() -> None:
    """With launch_ros installed, the real launch description has both nodes and arguments."""
    pytest.importorskip(
        "launch_ros",
        reason="launch_ros is not installable here (no PyPI wheel); the static and stand-in "
        "checks above cover the launch file",
    )
    from launch.actions import DeclareLaunchArgument
    from launch_ros.actions import Node

    spec = importlib.util.spec_from_file_location("gp2_launch_real", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    names = [a.name for a in description.entities if isinstance(a, DeclareLaunchArgument)]
    assert {"goal_tolerance", "yaw_tolerance"} <= set(names)
    assert sum(isinstance(e, Node) for e in description.entities) == 2


def test_goals_yaml_is_the_course_template() -> None:
    """config/goals.yaml holds exactly goal1..goal3 with the default triangle, as floats."""
    data = yaml.safe_load((PACKAGE_DIR / "config" / "goals.yaml").read_text())
    params = data["/**"]["ros__parameters"]
    assert params == {
        "goal1": {"x": 5.0, "y": 0.0, "final_heading": 0.0},
        "goal2": {"x": -2.5, "y": 4.330127, "final_heading": 2.0943951},
        "goal3": {"x": -2.5, "y": -4.330127, "final_heading": -2.0943951},
    }
    assert all(isinstance(v, float) for g in params.values() for v in g.values())
