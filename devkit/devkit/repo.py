"""The source checkout this devkit belongs to, which ``make team / submission / cancel-demo`` edit.

devkit is built with ``colcon build --symlink-install``, so its installed modules are links into the
sources and the resolved path of this file lies in ``<checkout>/devkit/devkit/``.
"""

from __future__ import annotations

from pathlib import Path

REPO_DIR = Path(__file__).resolve().parents[2]
"""The checkout's root (``team.yaml``, ``group_gp2/``, ``scripts/``, ``cancel_demo.txt``)."""
