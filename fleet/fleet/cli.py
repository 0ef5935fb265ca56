"""The ``fleet`` command line: run, serve, submit, cancel, validate, allocate, plot, schema, ...

Exit status of ``fleet run`` / ``fleet runner``: 0 every goal succeeded, 1 the mission failed or was
canceled, 2 invalid mission file or usage (also: more robots than ``--max-robots``), 3 a child
process (sim, servers) died, 4 the wall-clock ``--timeout`` expired, 5 another fleet runs on the ROS
domain (nothing started), 130 interrupted with Ctrl-C or SIGTERM.

This module only builds the argparse tree and dispatches: each subcommand is one module of
:mod:`fleet.commands` with its arguments (``add_parser``) and its ``cmd_*`` function; a flag is
added there. ``fleet servers`` is passed to :mod:`fleet.ros.servers` unparsed.
"""

from __future__ import annotations

import argparse
import os
import sys

from fleet.commands import allocate, cancel, plot, run, schema, serve, submit, validate
from fleet.commands.common import (
    EXIT_CHILD_DIED,
    EXIT_DOMAIN_BUSY,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_INVALID,
    EXIT_OK,
    EXIT_TIMEOUT,
)
from fleet.commands.options import pacing_problem
from sim_drake.discovery import use_fast_discovery

ROS_COMMANDS = ("run", "runner", "serve", "submit", "cancel", "servers")
"""Subcommands that create DDS participants."""

__all__ = [
    "EXIT_CHILD_DIED",
    "EXIT_DOMAIN_BUSY",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_INVALID",
    "EXIT_OK",
    "EXIT_TIMEOUT",
    "main",
    "runner_main",
]

#: The subcommand modules in the order of ``fleet --help`` (``run`` adds ``run`` and ``runner``).
COMMANDS = (run, serve, submit, cancel, validate, allocate, plot, schema)


def _parser() -> argparse.ArgumentParser:
    """Build the argument parser."""
    parser = argparse.ArgumentParser(prog="fleet", description="GP2 fleet mission runner")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    sub.add_parser("servers", help="host GP2 servers: fleet servers NS... (see fleet.ros.servers)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``fleet`` console script.

    Args:
        argv: Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns:
        The subcommand's exit status (``EXIT_*``).
    """
    argv = sys.argv[1:] if argv is None else argv
    # Before any participant exists: this process and every child it starts use the fast-discovery
    # profile, unless the user chose their own (said once, for the commands that use ROS).
    note = use_fast_discovery(os.environ)
    if note and argv[:1] and argv[0] in ROS_COMMANDS:
        print(f"fleet: {note}", file=sys.stderr)
    if argv[:1] == ["servers"]:
        from fleet.ros import servers

        return servers.main(argv[1:])
    parser = _parser()
    args = parser.parse_args(argv)
    problem = pacing_problem(args) if hasattr(args, "pacing") else None
    if problem:
        parser.error(f"{args.command}: {problem}")  # exit 2, like argparse's own checks
    return args.func(args)


def runner_main() -> int:
    """Entry point of ``mission_runner`` (launch files): ``fleet runner`` without ROS arguments.

    Returns:
        The exit status of ``fleet runner``.
    """
    from rclpy.utilities import remove_ros_args

    return main(["runner", *remove_ros_args(sys.argv)[1:]])


if __name__ == "__main__":
    sys.exit(main())
