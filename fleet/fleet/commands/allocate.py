"""``fleet allocate FILE``: print a mission's plan (and a pool's allocation)."""

from __future__ import annotations

import argparse

from fleet.commands.common import EXIT_INVALID, EXIT_OK, load_checked, stdout_console
from fleet.core.report import plan_mission
from fleet.outputs.view import allocation_table


def cmd_allocate(args: argparse.Namespace) -> int:
    """``fleet allocate FILE``: print the plan (and a pool's allocation) without moving anything.

    Args:
        args: ``mission``: the file to plan.

    Returns:
        ``EXIT_OK``, or ``EXIT_INVALID`` when the mission does not validate.
    """
    mission = load_checked(args.mission)
    if mission is None:
        return EXIT_INVALID
    report, allocation = plan_mission(mission, args.mission)
    console = stdout_console()
    if allocation is not None:
        console.print(allocation_table(report, allocation))
    for robot in report.robots:
        goals = ", ".join(
            f"({g.x:.2f}, {g.y:.2f}; {g.timeout:.0f} s)" for g in report.robot_goals(robot.name)
        )
        print(f"{robot.name} [{robot.namespace or '/'}]: {goals or '(idle)'}")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet allocate``.

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser("allocate", help="print a mission's plan / pool allocation")
    p.add_argument("mission")
    p.set_defaults(func=cmd_allocate)
