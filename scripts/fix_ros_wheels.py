"""Rewrite build-machine paths baked into the ROS 2 Jazzy PyPI wheels.

Why this exists: the ``ros-jazzy-*`` wheels were built in a manylinux container whose Python
lives at ``/opt/python/cp311-cp311``. Their exported CMake targets (``<venv>/share/**/*.cmake``)
still name that container's Python include directory and its numpy include directory, so
``find_package`` of any message package fails when colcon builds our own rosidl package. This
script replaces both paths with the ones of the interpreter that runs it. It is idempotent: a
second run finds nothing to change.

Usage: ``python scripts/fix_ros_wheels.py <venv-prefix>``
"""

import pathlib
import sys
import sysconfig

import numpy

BUILDER_PREFIX = "/opt/python/cp311-cp311"
BUILDER_PY_INCLUDE = f"{BUILDER_PREFIX}/include/python3.11"
BUILDER_NUMPY_INCLUDE = f"{BUILDER_PREFIX}/lib/python3.11/site-packages/numpy/_core/include"


def fix_tree(prefix: pathlib.Path) -> int:
    """Rewrite the builder's include paths in every CMake file under ``prefix/share``.

    Args:
        prefix: The virtualenv that holds the ROS prefix.

    Returns:
        The number of files rewritten.
    """
    replacements = {
        # The numpy path contains the Python prefix, so it must be replaced first.
        BUILDER_NUMPY_INCLUDE: numpy.get_include(),
        BUILDER_PY_INCLUDE: sysconfig.get_paths()["include"],
    }
    changed = 0
    for path in (prefix / "share").rglob("*.cmake"):
        text = path.read_text(encoding="utf-8")
        if BUILDER_PREFIX not in text:
            continue
        for old, new in replacements.items():
            text = text.replace(old, new)
        path.write_text(text, encoding="utf-8")
        changed += 1
    return changed


def main() -> int:
    """Run the fix on the prefix given on the command line.

    Returns:
        0 when no builder path is left, 1 when one remains (the file is named on stderr), 2 on a
        usage error.
    """
    if len(sys.argv) != 2:
        sys.stderr.write("usage: fix_ros_wheels.py <venv-prefix>\n")
        return 2
    prefix = pathlib.Path(sys.argv[1])
    count = fix_tree(prefix)
    sys.stdout.write(f"fix_ros_wheels: rewrote {count} CMake file(s) under {prefix / 'share'}\n")
    leftover = [
        p for p in (prefix / "share").rglob("*.cmake") if BUILDER_PREFIX in p.read_text("utf-8")
    ]
    if leftover:
        sys.stderr.write(f"fix_ros_wheels: builder paths remain in {leftover[0]}\n")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
