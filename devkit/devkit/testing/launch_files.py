"""Launch files read by the tests: statically with ``ast``, or executed as a module.

``launch`` and ``launch_ros`` have no PyPI wheels, so the package tests check a launch file's
calls from its syntax tree everywhere and execute it only where those packages are installed.
``group_gp2/test`` keeps its own copy of :func:`calls`: it runs inside the GP2 submission zip,
which does not contain this package.
"""

import ast
import importlib.util
from pathlib import Path
from types import ModuleType


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    """All calls of a function or class called ``name`` (``name(...)`` or ``x.name(...)``).

    Args:
        tree: The parsed launch file.
        name: The callee's name, e.g. ``"Node"`` or ``"DeclareLaunchArgument"``.

    Returns:
        The call nodes in ``ast.walk`` order.
    """
    return [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and (getattr(n.func, "id", None) == name or getattr(n.func, "attr", None) == name)
    ]


def load_launch_file(path: Path, module_name: str) -> ModuleType:
    """Execute a launch file as a module (it imports ``launch`` / ``launch_ros``).

    Args:
        path: The ``*.launch.py`` file.
        module_name: Name of the module object (a launch file's name is no valid module name).

    Returns:
        The module, with its ``generate_launch_description``.
    """
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
