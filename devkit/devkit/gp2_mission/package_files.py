"""The installed ``group_gp2`` files of the mission: ``launch/gp2.launch.py`` and ``goals.yaml``.

Found through the ament index (``share/group_gp2``), as ``ros2 launch`` finds them; with
``colcon build --symlink-install`` they are links to the files in the source tree, so an edit is
seen without a rebuild. Nothing is copied: the server's tolerances are the launch file's argument
defaults and the goals are the file the launch file passes to the client.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "group_gp2"


def share_dir() -> Path:
    """The ``share/group_gp2`` folder of the sourced workspace.

    Returns:
        Its path.

    Raises:
        ament_index_python.packages.PackageNotFoundError: When ``group_gp2`` is not built and
            sourced (``source scripts/env.sh``).
    """
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(PACKAGE))


def launch_file() -> Path:
    """The installed ``gp2.launch.py``.

    Returns:
        ``share/group_gp2/launch/gp2.launch.py``.
    """
    return share_dir() / "launch" / "gp2.launch.py"


def goals_file() -> Path:
    """The installed ``goals.yaml`` (the client's parameters file in the launch file).

    Returns:
        ``share/group_gp2/config/goals.yaml``.
    """
    return share_dir() / "config" / "goals.yaml"


def launch_defaults(path: Path | None = None) -> dict[str, str]:
    """Read the defaults of the launch file's arguments (no copied values).

    Every ``DeclareLaunchArgument`` call of the launch file has a literal name and default, read
    with ``ast``.

    Args:
        path: A launch file; defaults to :func:`launch_file`.

    Returns:
        Argument name -> default value text, e.g. ``{"goal_tolerance": "0.10", ...}``.
    """
    tree = ast.parse((path or launch_file()).read_text(encoding="utf-8"))
    defaults: dict[str, str] = {}
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and getattr(node.func, "id", "") == "DeclareLaunchArgument"
            and isinstance(node.args[0], ast.Constant)
        ):
            for kw in node.keywords:
                if kw.arg == "default_value":
                    defaults[ast.literal_eval(node.args[0])] = ast.literal_eval(kw.value)
    return defaults


def load_goals(path: Path | None = None) -> list[tuple[float, float, float]]:
    """Read the goals of a GP2 parameters file.

    Args:
        path: The file; defaults to :func:`goals_file`.

    Returns:
        ``[(x, y, final_heading), ...]`` (m, m, rad in the odom frame), ordered by key
        (``goal1``, ``goal2``, ``goal3``).
    """
    import yaml

    text = (path or goals_file()).read_text(encoding="utf-8")
    params = yaml.safe_load(text)["/**"]["ros__parameters"]
    return [(params[g]["x"], params[g]["y"], params[g]["final_heading"]) for g in sorted(params)]
