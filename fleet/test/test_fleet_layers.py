"""The layers of ``fleet/fleet/`` (see ``fleet/__init__.py``): the ROS-free ones load no ROS.

``fleet.core`` (the rules), ``fleet.outputs`` (bag reader, plot, tables, scene) and ``fleet.http``
(the HTTP API, its models and the dashboard; it reaches the node only through
``fleet.ros.http_bridge``) are ROS-free:
importing any of their modules in a fresh interpreter loads neither rclpy nor rosidl nor a ROS
message / service / action package, directly or through another module (``sim_drake``,
``group_gp2``, ...). One subprocess imports them all; on a failure every module is imported again
in its own process, so the message names each offender and the chain of imports that got there.
A static pass reads every import statement of those modules, also the ones inside functions that
an import never runs: no ROS package, and no ``fleet`` layer above their own. The ``fleet``
command's modules load no ROS when imported either (``fleet --help``, ``fleet validate``).
"""

import ast
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "fleet" / "fleet"
#: The ROS-free layers and the ``fleet`` subpackages each of them may import.
ROS_FREE = {
    "core": {"core"},
    "outputs": {"core", "outputs"},
    "http": {"core", "outputs", "http"},
}
#: The layers and entry modules of ``fleet/fleet/``: nothing else sits at its top.
TOP = {"__init__.py", "cli.py", "commands", "core", "http", "outputs", "ros"}



def _ros_import(name: str) -> bool:
    """Whether a module name is rclpy, rosidl or a ROS interface package (``X_msgs``, ``X.msg``)."""
    top, _, rest = name.partition(".")
    return (
        top == "rclpy"
        or top.startswith("rosidl")
        or top.endswith(("_msgs", "_interfaces"))
        or rest.split(".")[0] in ("msg", "srv", "action")
    )


#: Imports each named module in this fresh interpreter and prints, as JSON, the ROS modules each
#: one loaded (``loaded``) and the chain of module bodies that ran the first such import
#: (``_ros_import`` is prepended: one rule for both tests).
_PROBE = r"""
import importlib, json, sys

class Watch:
    chain = None

    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if cls.chain is None and _ros_import(name):
            chain, frame = [name], sys._getframe(1)
            while frame is not None:
                module = frame.f_globals.get("__name__")
                if frame.f_code.co_name == "<module>" and module != "__main__":
                    chain.append(module)
                frame = frame.f_back
            cls.chain = chain[::-1]
        return None

sys.meta_path.insert(0, Watch)
found = {}
for module in sys.argv[1:]:
    Watch.chain, before = None, set(sys.modules)
    try:
        importlib.import_module(module)
    except Exception as error:
        found[module] = {"error": f"{type(error).__name__}: {error}"}
        continue
    loaded = sorted(m for m in set(sys.modules) - before if _ros_import(m))
    if loaded:
        found[module] = {"loaded": loaded, "chain": Watch.chain}
print(json.dumps(found))
"""


def _modules(*layers: str) -> list[str]:
    """Dotted names of every module and package of the given layers, from the source tree."""
    names = []
    for layer in layers:
        for path in sorted((PACKAGE / layer).rglob("*.py")):
            parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def _probe(modules: list[str], extra_path: Path | None = None) -> dict[str, dict]:
    """Import ``modules`` in one fresh interpreter; what each one that loaded ROS loaded."""
    code = inspect.getsource(_ros_import) + _PROBE
    env = dict(os.environ)
    if extra_path is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(extra_path), env.get("PYTHONPATH")]))
    cmd = [sys.executable, "-c", code, *modules]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _offenders(modules: list[str], extra_path: Path | None = None) -> list[str]:
    """One line per module that loads ROS: what, and through which imports (empty when clean)."""
    if not _probe(modules, extra_path):
        return []
    lines = []
    for module in modules:  # again one by one: a shared process shows only the first offender
        for name, found in _probe([module], extra_path).items():
            how = found.get("error") or " -> ".join(found["chain"] or [name])
            packages = sorted({m.split(".")[0] for m in found.get("loaded", [])})
            lines.append(f"{name}: {how}" + (f" (loads {', '.join(packages)})" if packages else ""))
    return lines


def _imported_names(path: Path) -> list[tuple[int, str]]:
    """Every module an import statement of the file names, at any depth, as absolute names."""
    package = ".".join(path.relative_to(PACKAGE.parent).parts[:-1])
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            names.append((node.lineno, base))
            if base == "fleet":  # from fleet import core / ros: the names are layers
                names += [(node.lineno, f"fleet.{alias.name}") for alias in node.names]
    return names


def test_ros_free_layers_load_no_ros() -> None:
    """No module of fleet.core, fleet.outputs or fleet.http loads rclpy or a ROS message package."""
    modules = _modules(*ROS_FREE)
    assert "fleet.core.mission" in modules and "fleet.core.dispatch.core" in modules
    assert "fleet.outputs.bag" in modules and "fleet.http.app" in modules
    problems = _offenders(modules)
    assert not problems, "ROS-free modules that load ROS:\n" + "\n".join(problems)


def test_ros_free_layers_name_no_ros_and_no_higher_layer() -> None:
    """Not even a function of a ROS-free module imports ROS, fleet.ros or the command line."""
    problems = []
    for layer, allowed in ROS_FREE.items():
        for path in sorted((PACKAGE / layer).rglob("*.py")):
            for line, name in _imported_names(path):
                parts = name.split(".")
                higher = parts[0] == "fleet" and len(parts) > 1 and parts[1] not in allowed
                if _ros_import(name) or higher:
                    problems.append(f"{path.relative_to(REPO)}:{line}: imports {name}")
    assert not problems, "\n".join(problems)


def test_command_line_modules_load_no_ros_when_imported() -> None:
    """fleet.cli and fleet.commands import rclpy only inside the commands that run."""
    modules = ["fleet.cli", *_modules("commands")]
    problems = _offenders(modules)
    assert not problems, "command modules that load ROS on import:\n" + "\n".join(problems)


def test_every_module_sits_in_a_layer_and_every_package_says_what_it_is() -> None:
    """fleet/fleet/ holds only the layers and the CLI; each (sub)package has a module docstring."""
    assert {p.name for p in PACKAGE.iterdir() if p.name != "__pycache__"} == TOP
    for init in sorted(PACKAGE.rglob("__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8")))
        assert doc, f"{init.relative_to(REPO)} has no module docstring"
        if init.parent.parent == PACKAGE and init.parent.name != "commands":
            assert "may import" in doc, f"{init.relative_to(REPO)}: no import rule"


def test_the_probe_names_a_module_that_loads_rclpy_through_another(tmp_path: Path) -> None:
    """The check itself: a clean module passes; one importing rclpy two hops down is named."""
    pytest.importorskip("rclpy")
    (tmp_path / "layer_clean.py").write_text('"""Clean."""\nimport json\n', encoding="utf-8")
    (tmp_path / "layer_top.py").write_text('"""Top."""\nimport layer_mid\n', encoding="utf-8")
    (tmp_path / "layer_mid.py").write_text('"""Mid."""\nimport rclpy.node\n', encoding="utf-8")
    assert _offenders(["layer_clean"], tmp_path) == []
    (line,) = _offenders(["layer_clean", "layer_top"], tmp_path)
    assert line.startswith("layer_top: layer_top -> layer_mid -> rclpy"), line
