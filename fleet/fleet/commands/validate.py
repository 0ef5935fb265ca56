"""``fleet validate FILE...``: check mission files without moving anything."""

from __future__ import annotations

import argparse
import sys

from fleet.commands.common import EXIT_INVALID, EXIT_OK, load_checked
from fleet.core.contacts import proximity_warnings


def cmd_validate(args: argparse.Namespace) -> int:
    """``fleet validate FILE...``: check mission files without moving anything.

    Problems go to stderr (one ``file: field: message`` line each), and so do warnings
    (``file: field: warning: message``; goals within a footprint of another robot's start or goal,
    :func:`fleet.core.contacts.proximity_warnings`), which do not change the exit status; the
    verdict of every valid file goes to stdout.

    Args:
        args: ``missions``: the files to check.

    Returns:
        0 when every file is valid, else 2.
    """
    status = EXIT_OK
    for path in args.missions:
        mission = load_checked(path)
        if mission is None:
            status = EXIT_INVALID
            continue
        for where, message in proximity_warnings(mission):
            print(f"{path}: {where}: warning: {message}", file=sys.stderr)
        n_goals = sum(len(g) for g in (mission.goals or {}).values()) + len(mission.tasks or [])
        print(f"{path}: OK ({len(mission.robots)} robot(s), {n_goals} goal(s))")
    return status


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet validate``.

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser("validate", help="check mission files")
    p.add_argument("missions", nargs="+")
    p.set_defaults(func=cmd_validate)
