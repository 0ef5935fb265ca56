"""Build ``group_gp2.zip`` for the course (``make submission``).

The archive holds exactly ``gp2/group_gp2_interfaces/``, ``gp2/group_gp2/`` and
``gp2/cancel_demo.txt`` (the repository root plays the role of the course's ``src/gp2/``), without
build artefacts or caches. :func:`build` refuses, with the reasons, while ``team.yaml`` still has a
placeholder, a generated file is stale, or ``cancel_demo.txt`` is missing.
``scripts/gp2_submission.py`` is the command line.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from devkit import team
from devkit.repo import REPO_DIR

PACKAGES = ("group_gp2_interfaces", "group_gp2")
CANCEL_DEMO = REPO_DIR / "cancel_demo.txt"
EXCLUDED_DIRS = {
    "__pycache__",
    ".ruff_cache",
    ".pytest_cache",
    "build",
    "install",
    "log",
    ".git",
    ".venv",
}
EXCLUDED_SUFFIXES = (".pyc", ".pyo", ".egg-info", ".swp", "~")


def included_files() -> list[tuple[Path, str]]:
    """Every file that goes into the archive.

    Returns:
        (source path, archive name) pairs, sorted by archive name: the two packages without build
        artefacts and caches, under ``gp2/``, and ``gp2/cancel_demo.txt``.
    """
    files = []
    for package in PACKAGES:
        for path in sorted((REPO_DIR / package).rglob("*")):
            rel = path.relative_to(REPO_DIR)
            if any(part in EXCLUDED_DIRS or part.endswith(".egg-info") for part in rel.parts):
                continue
            if path.is_file() and not path.name.endswith(EXCLUDED_SUFFIXES):
                files.append((path, f"gp2/{rel.as_posix()}"))
    files.append((CANCEL_DEMO, "gp2/cancel_demo.txt"))
    return sorted(files, key=lambda f: f[1])


def refusals(allow_placeholders: bool) -> list[str]:
    """Reasons not to build the archive.

    Args:
        allow_placeholders: Skip the team check (for tests of the archive layout).

    Returns:
        Human-readable reasons; empty when the archive may be built.
    """
    found = [] if allow_placeholders else team.check()
    # The server's own line: a goal really canceled (whatever terminal 2's CLI printed).
    canceled = "Goal canceled: total_distance="
    if not CANCEL_DEMO.exists() or canceled not in CANCEL_DEMO.read_text(encoding="utf-8"):
        found.append("cancel_demo.txt is missing or holds no canceled goal: run `make cancel-demo`")
    return found


def build(output: Path, allow_placeholders: bool = False) -> list[str]:
    """Write the archive.

    Args:
        output: Path of the zip file (replaced).
        allow_placeholders: Skip the team check (for tests of the archive layout).

    Returns:
        The archive names written.

    Raises:
        SystemExit: With the reasons when the submission is not ready.
    """
    reasons = refusals(allow_placeholders)
    if reasons:
        raise SystemExit(
            "make submission: refusing to build group_gp2.zip:\n"
            + "\n".join(f"  - {r}" for r in reasons)
            + "\nEdit team.yaml (names, e-mails, 2-4 sentence contributions), run `make team`, "
            "then `make submission` again."
        )
    names = []
    with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as archive:
        for path, name in included_files():
            archive.write(path, name)
            names.append(name)
    return names
