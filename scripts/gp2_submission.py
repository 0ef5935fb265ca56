"""Build ``group_gp2.zip`` for the course (``make submission``); the logic is ``devkit.submission``.

The archive holds exactly ``gp2/group_gp2_interfaces/``, ``gp2/group_gp2/`` and
``gp2/cancel_demo.txt``. It refuses, with the reasons, while ``team.yaml`` still has a
placeholder, a generated file is stale, or ``cancel_demo.txt`` is missing.

Usage::

    python scripts/gp2_submission.py [--output group_gp2.zip] [--allow-placeholders]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from devkit import submission
from devkit.repo import REPO_DIR


def main() -> int:
    """Build the archive and print its contents.

    Returns:
        0 once written; a refusal exits with its reasons (``SystemExit``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=REPO_DIR / "group_gp2.zip")
    parser.add_argument("--allow-placeholders", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    names = submission.build(args.output, args.allow_placeholders)
    for name in names:
        print(f"  {name}")
    print(f"wrote {args.output} ({len(names)} files)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
