"""Checks of launch/gp2.launch.py: statically (always) and with the real launch tools (when there).

``launch`` and ``launch_ros`` have no PyPI wheels, so without a ROS install the launch description
is checked twice: by parsing the file with ``ast``, and by executing
``generate_launch_description()`` against small recording stand-ins for the launch classes. Where
``launch`` and ``launch_ros`` are importable (a Jazzy install, or an overlay built from their
sources), the real description is checked, the tolerance arguments are evaluated the way launch_ros
hands them to the server, and the launch file is run for real (``ros2launch``'s
``launch_a_launch_file`` when installed, else the ``LaunchService`` it wraps): it must end when the
client ends, with exit status 0 after a completed mission (on the sim) and 1 after a failed one.
"""

import ast
import importlib.util
import os
import re
import signal
import subprocess
import sys
import time
import types
from pathlib import Path
from typing import Any

import pytest
import yaml
from gp2_test_utils import PACKAGE_DIR, sim_available, start_process, stop_process

from group_gp2.controller import Gains

LAUNCH_FILE = PACKAGE_DIR / "launch" / "gp2.launch.py"
LAUNCH_EXIT = PACKAGE_DIR / "group_gp2" / "launch_exit.py"


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    """All calls of a function or class called ``name``."""
    return [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and (getattr(n.func, "id", None) == name or getattr(n.func, "attr", None) == name)
    ]


def _kw(call: ast.Call, key: str) -> ast.expr | None:
    """Keyword argument of a call."""
    return next((k.value for k in call.keywords if k.arg == key), None)


def test_launch_file_static_structure() -> None:
    """Both nodes, screen output + tty, goals.yaml via the share directory, two arguments."""
    tree = ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"))
    funcs = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert "generate_launch_description" in funcs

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

    # The tolerance arguments: declared with literal defaults and descriptions, forwarded to the
    # server as doubles in one loop over their names.
    declared = {
        ast.literal_eval(c.args[0]): ast.literal_eval(_kw(c, "default_value"))
        for c in _calls(tree, "DeclareLaunchArgument")
    }
    assert declared["goal_tolerance"] == "0.10" and declared["yaw_tolerance"] == "0.05"
    loops = {type(n).__name__: ast.dump(n) for n in ast.walk(tree) if isinstance(n, ast.DictComp)}
    assert (
        "func=Name(id='LaunchConfiguration', ctx=Load()), args=[Name(id='name'"
        in (loops["DictComp"])
    )
    assert "keywords=[keyword(arg='value_type', value=Name(id='float'" in loops["DictComp"]
    server_params = ast.dump(_kw(nodes["navigate_to_goal_server"], "parameters"))
    assert "Name(id='tolerances', ctx=Load())" in server_params
    assert not _calls(tree, "IncludeLaunchDescription"), "the simulation is not included"
    # The launch ends with the client: an OnProcessExit handler on the client's Node action.
    (on_exit,) = _calls(tree, "OnProcessExit")
    assert ast.dump(_kw(on_exit, "target_action")) == "Name(id='client', ctx=Load())"
    assert _calls(tree, "RegisterEventHandler")
    assert _calls(ast.parse(LAUNCH_EXIT.read_text(encoding="utf-8")), "Shutdown")


class _Recorder:
    """Stand-in for a launch class: records its constructor arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Record the arguments."""
        self.args = args
        self.kwargs = kwargs


def _load_with_stand_ins(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """Import the launch file with recording stand-ins for launch and launch_ros."""
    fakes: dict[str, dict[str, type]] = {
        "launch": {
            "LaunchDescription": type("LaunchDescription", (_Recorder,), {}),
            "LaunchContext": type("LaunchContext", (_Recorder,), {}),
        },
        "launch.actions": {
            name: type(name, (_Recorder,), {})
            for name in ("DeclareLaunchArgument", "LogInfo", "RegisterEventHandler", "Shutdown")
        },
        "launch.event_handlers": {"OnProcessExit": type("OnProcessExit", (_Recorder,), {})},
        "launch.events": {},
        "launch.events.process": {"ProcessExited": type("ProcessExited", (_Recorder,), {})},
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
    monkeypatch.delitem(sys.modules, "group_gp2.launch_exit", raising=False)  # on the stand-ins
    spec = importlib.util.spec_from_file_location("gp2_launch_under_test", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_description_with_stand_ins(monkeypatch: pytest.MonkeyPatch) -> None:
    """Executing generate_launch_description() wires arguments, server and client correctly."""
    module = _load_with_stand_ins(monkeypatch)
    description = module.generate_launch_description()
    entities = description.args[0]
    kinds = [type(e).__name__ for e in entities]
    assert kinds[:2] == ["DeclareLaunchArgument", "DeclareLaunchArgument"]
    args = {e.args[0]: e.kwargs for e in entities[:2]}
    assert set(args) == {"goal_tolerance", "yaw_tolerance"}
    # The contract's defaults, written as the assignment writes them, equal to the controller's.
    assert float(args["goal_tolerance"]["default_value"]) == 0.10
    assert float(args["yaw_tolerance"]["default_value"]) == 0.05
    gains = Gains()
    for name in ("goal_tolerance", "yaw_tolerance"):
        assert float(args[name]["default_value"]) == getattr(gains, name)
        assert len(args[name]["description"]) > 10
    assert kinds.count("Node") == 2
    server, client = (e for e in entities if type(e).__name__ == "Node")
    assert server.kwargs["executable"] == "navigate_to_goal_server"
    forwarded = server.kwargs["parameters"][0]
    for name in ("goal_tolerance", "yaw_tolerance"):
        value = forwarded[name]
        assert value.kwargs["value_type"] is float
        assert value.args[0].args == (name,)
    (handler,) = (e for e in entities if type(e).__name__ == "RegisterEventHandler")
    on_exit = handler.args[0]
    assert on_exit.kwargs["target_action"] is client
    assert on_exit.kwargs["on_exit"] is module.end_launch_with_client
    goals_path = Path(client.kwargs["parameters"][0])
    assert goals_path.name == "goals.yaml" and goals_path.parent.name == "config"
    # The installed file (colcon build) is the package's config/goals.yaml.
    if goals_path.exists():
        assert yaml.safe_load(goals_path.read_text()) == yaml.safe_load(
            (PACKAGE_DIR / "config" / "goals.yaml").read_text()
        )


class _Exit:
    """Stand-in for launch's ProcessExited event: only the return code is read."""

    def __init__(self, returncode: int) -> None:
        """Store the return code."""
        self.returncode = returncode


class _Context:
    """Stand-in for the LaunchContext: only ``is_shutdown`` is read."""

    def __init__(self, is_shutdown: bool) -> None:
        """Store the shutdown state.

        Args:
            is_shutdown: Whether the launch is already shutting down.
        """
        self.is_shutdown = is_shutdown


def test_client_exit_decides_the_launch_outcome(monkeypatch: pytest.MonkeyPatch) -> None:
    """Status 0: shut down. Non-zero alone: raise (launch exits 1). During shutdown: nothing."""
    module = sys.modules[_load_with_stand_ins(monkeypatch).end_launch_with_client.__module__]
    actions = module.end_launch_with_client(_Exit(0), _Context(is_shutdown=False))
    assert [type(a).__name__ for a in actions] == ["LogInfo", "Shutdown"]
    for code in (1, 2, 3, 130, -9):
        with pytest.raises(module.MissionFailedError, match=f"exited with status {code} "):
            module.end_launch_with_client(_Exit(code), _Context(is_shutdown=False))
    # Ctrl-C: launch already shuts down and stopped the client; that is not a failed mission.
    assert module.end_launch_with_client(_Exit(130), _Context(is_shutdown=True)) == []


def _real_launch_description() -> tuple[Any, types.ModuleType]:
    """Import the launch file with the real launch / launch_ros and build its description."""
    pytest.importorskip(
        "launch_ros",
        reason="launch_ros is not installable here (no PyPI wheel); the static and stand-in "
        "checks above cover the launch file",
    )
    spec = importlib.util.spec_from_file_location("gp2_launch_real", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description(), module


def test_launch_description_with_launch_ros() -> None:
    """With launch_ros installed, the real launch description has both nodes and arguments."""
    description, _ = _real_launch_description()
    from launch.actions import DeclareLaunchArgument, RegisterEventHandler
    from launch_ros.actions import Node

    names = [a.name for a in description.entities if isinstance(a, DeclareLaunchArgument)]
    assert {"goal_tolerance", "yaw_tolerance"} <= set(names)
    assert sum(isinstance(e, Node) for e in description.entities) == 2
    assert sum(isinstance(e, RegisterEventHandler) for e in description.entities) == 1


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({}, {"goal_tolerance": 0.10, "yaw_tolerance": 0.05}),
        (
            {"goal_tolerance": "1", "yaw_tolerance": "1"},
            {"goal_tolerance": 1.0, "yaw_tolerance": 1.0},
        ),
    ],
    ids=["defaults", "integers"],
)
def test_tolerance_arguments_reach_the_server_as_doubles(
    given: dict[str, str], expected: dict[str, float]
) -> None:
    """``goal_tolerance:=1`` is the double 1.0 in the server's parameters, as are the defaults.

    Evaluated with launch_ros's own parameter evaluation (what ``Node`` writes to the server's
    parameters file), so an integer written on the command line does not change the type.
    """
    description, _ = _real_launch_description()
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument
    from launch_ros.actions import Node
    from launch_ros.utilities import evaluate_parameters, normalize_parameters

    context = LaunchContext()
    for entity in description.entities:
        if isinstance(entity, DeclareLaunchArgument):
            value = given.get(entity.name, "".join(str(s.text) for s in entity.default_value))
            context.launch_configurations[entity.name] = value
    server = next(
        e
        for e in description.entities
        if isinstance(e, Node) and e.node_executable == "navigate_to_goal_server"
    )
    params = evaluate_parameters(context, normalize_parameters(server._Node__parameters))
    (values,) = params
    for name, value in expected.items():
        assert type(values[name]) is float and values[name] == value, (name, values[name])


_RUNNER = """
import sys
args = sys.argv[1:]
try:
    from ros2launch.api import launch_a_launch_file
except ImportError:  # the same two steps, with launch alone
    import launch
    from launch.launch_description_sources import AnyLaunchDescriptionSource

    def launch_a_launch_file(*, launch_file_path, launch_file_arguments):
        service = launch.LaunchService(argv=launch_file_arguments)
        arguments = [tuple(a.split(":=", 1)) for a in launch_file_arguments]
        service.include_launch_description(launch.LaunchDescription([
            launch.actions.IncludeLaunchDescription(
                AnyLaunchDescriptionSource(launch_file_path), launch_arguments=arguments)]))
        return service.run()
sys.exit(launch_a_launch_file(launch_file_path=args[0], launch_file_arguments=args[1:]))
"""


def _installed_launch_file() -> Path:
    """The launch file in the installed share directory (what ``ros2 launch group_gp2`` runs)."""
    pytest.importorskip(
        "launch_ros",
        reason="launch / launch_ros are not installed here (no PyPI wheel): running the launch "
        "file needs a ROS 2 install or an overlay built from their Jazzy sources",
    )
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = Path(get_package_share_directory("group_gp2"))
    except PackageNotFoundError:
        pytest.skip("group_gp2 is not installed (colcon build)")
    return share / "launch" / "gp2.launch.py"


def _run_launch(
    env: dict[str, str], log: Path, *arguments: str, own_group: bool = False
) -> subprocess.Popen:
    """Start the real launch of the installed gp2.launch.py as a subprocess.

    Args:
        env: The test's ROS environment.
        log: Where launch's output goes.
        *arguments: ``name:=value`` launch arguments.
        own_group: Start it in its own process group (a terminal's foreground job), so that a
            Ctrl-C can be sent to launch and its processes at once.
    """
    cmd = [sys.executable, "-c", _RUNNER, str(_installed_launch_file()), *arguments]
    env = {**env, "RCUTILS_COLORIZED_OUTPUT": "0"}
    if not own_group:
        return start_process(cmd, env, log)
    out = open(log, "w", encoding="utf-8")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(
        cmd, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
    )


def _wait_for_goal_accepted(proc: subprocess.Popen, log: Path) -> None:
    """Wait up to 60 s until the launched client logs that the server accepted its goal.

    Args:
        proc: The launch process; the test fails at once if it exits before that.
        log: The launch's output file.
    """
    deadline = time.monotonic() + 60.0
    while "Goal accepted." not in log.read_text() and time.monotonic() < deadline:
        assert proc.poll() is None, log.read_text()
        time.sleep(0.2)
    assert "Goal accepted." in log.read_text(), log.read_text()


def _client_pid(log: Path) -> int | None:
    """The client's pid as launch reported it.

    Returns:
        The pid, or None before launch started the client.
    """
    m = re.search(
        r"\[navigate_to_goal_client-\d+\]: process started with pid \[(\d+)\]", log.read_text()
    )
    return int(m[1]) if m else None


def test_launch_fails_when_the_client_fails(ros_env: dict[str, str], tmp_path: Path) -> None:
    """The client ends on its own with a non-zero status: launch stops the server and exits 1.

    No simulator: the goal waits for odometry until the client is interrupted (SIGINT to the
    client alone, exit status 130, a mission that did not complete).
    """
    log = tmp_path / "launch.log"
    proc = _run_launch(ros_env, log)
    try:
        _wait_for_goal_accepted(proc, log)
        os.kill(_client_pid(log), signal.SIGINT)
        code = proc.wait(30.0)
    finally:
        stop_process(proc)
    text = log.read_text()
    assert code == 1, text
    assert "Caught exception in launch" in text
    assert "navigate_to_goal_client exited with status 130 (interrupted)" in text
    assert re.search(r"\[navigate_to_goal_server-\d+\]: process has finished cleanly", text), text


def test_ctrl_c_of_the_launch_is_a_clean_stop(ros_env: dict[str, str], tmp_path: Path) -> None:
    """Ctrl-C in the launch's terminal (SIGINT to its process group) is a clean stop, exit 0.

    The client cancels its goal, and every process exits by itself: none is killed by the second
    SIGINT that launch forwards right after the terminal's.
    """
    log = tmp_path / "launch.log"
    proc = _run_launch(ros_env, log, own_group=True)
    try:
        _wait_for_goal_accepted(proc, log)
        os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C reaches the whole group
        code = proc.wait(30.0)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    text = log.read_text()
    assert code == 0, text
    assert "user interrupted with ctrl-c (SIGINT)" in text
    assert "Canceling goal 1/3." in text
    assert "Caught exception in launch" not in text, "a Ctrl-C is not a failed mission"
    assert re.search(r"\[navigate_to_goal_server-\d+\]: process has finished cleanly", text), text
    assert "exit code -2" not in text and "Traceback" not in text, text


@pytest.mark.skipif(not sim_available(), reason="sim_drake is not built")
def test_launch_ends_with_the_completed_mission(ros_env: dict[str, str], tmp_path: Path) -> None:
    """On the sim (5x real time) the launch runs the three goals, then exits 0 by itself."""
    from gp2_test_utils import python_module_cmd

    sim = start_process(
        python_module_cmd("sim_drake.node", "-p", "real_time_factor:=5.0"),
        ros_env,
        tmp_path / "sim.log",
    )
    log = tmp_path / "launch.log"
    try:
        proc = _run_launch(ros_env, log, "goal_tolerance:=0.1", "yaw_tolerance:=0.05")
        try:
            code = proc.wait(240.0)
        finally:
            stop_process(proc)
    finally:
        sim_code = stop_process(sim)
    text = log.read_text()
    assert code == 0, text
    assert "Mission complete. All 3 goals reached." in text
    assert "navigate_to_goal_client completed the mission (exit status 0): shutting down." in text
    assert re.search(r"\[navigate_to_goal_server-\d+\]: process has finished cleanly", text), text
    assert sim_code == 0, (tmp_path / "sim.log").read_text()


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
