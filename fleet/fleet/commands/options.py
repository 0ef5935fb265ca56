"""Argument types of the ``fleet`` command line, and the options ``run`` and ``serve`` share."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable

from fleet.commands.common import SERVERS_PER_PROCESS
from sim_drake.robot_model import MAX_NAME_LENGTH, NAME_PATTERN, shown


def _number(
    kind: Callable[[str], float], minimum: float, *, inclusive: bool, what: str
) -> Callable[[str], float]:
    """Build an argparse type for a finite number with a lower bound.

    Args:
        kind: ``float`` or ``int``.
        minimum: The lower bound.
        inclusive: Whether ``minimum`` itself is allowed.
        what: Description for the error message (``a positive number of seconds``).
    """

    def parse(text: str) -> float:
        """Parse and check one value.

        Raises:
            argparse.ArgumentTypeError: When it is not a finite number within the bound.
        """
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if not math.isfinite(value) or value < minimum or (value == minimum and not inclusive):
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}")
        return value

    return parse


PACINGS = ("lockstep", "realtime")
"""``--pacing`` values: the sim's ``lockstep`` parameter true / false."""


positive_seconds = _number(float, 0.0, inclusive=False, what="a positive number of seconds")
optional_seconds = _number(
    float, 0.0, inclusive=True, what="a number of seconds >= 0 (0 = no limit)"
)
speed_factor = _number(
    float, 0.0, inclusive=True, what="a finite factor >= 0 (0 = as fast as possible, lockstep)"
)
process_count = _number(int, 0, inclusive=True, what="a whole number >= 0 (0 = automatic)")
robot_count = _number(int, 0, inclusive=True, what="a whole number >= 0 (0 = no limit)")
_port_floor = _number(int, 0, inclusive=True, what="a TCP port 0-65535 (0 = any free port)")


def tcp_port(text: str) -> int:
    """Argparse type of ``--foxglove``'s port: 0-65535 (0 = any free port).

    Args:
        text: The argument.

    Returns:
        The port.

    Raises:
        argparse.ArgumentTypeError: When it is not a whole number from 0 to 65535.
    """
    if _port_floor(text) > 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a TCP port 0-65535 (0 = any free port)")
    return int(text)


def robot_name(text: str) -> str:
    """Argparse type of a robot name: an identifier, as in mission files.

    Args:
        text: The argument.

    Returns:
        The name, unchanged.

    Raises:
        argparse.ArgumentTypeError: When it is not an identifier.
    """
    if len(text) > MAX_NAME_LENGTH or not re.fullmatch(NAME_PATTERN, text):
        raise argparse.ArgumentTypeError(
            f"invalid robot name {shown(text)}: a letter, then letters, digits or '_' "
            f"(at most {MAX_NAME_LENGTH})"
        )
    return text


def pacing_problem(args: argparse.Namespace) -> str | None:
    """Check ``--pacing`` against ``--rtf``: a free-running sim needs a speed.

    Args:
        args: The parsed ``--pacing`` and ``--real-time-factor``.

    Returns:
        None when they fit, else the message.
    """
    if args.pacing == "realtime" and args.real_time_factor <= 0.0:
        return "--pacing realtime needs --rtf > 0 (0 = as fast as possible is lockstep only)"
    return None


def fleet_options(p: argparse.ArgumentParser) -> None:
    """Options ``fleet run`` / ``fleet runner`` and ``fleet serve`` share (outputs, bring-up).

    Args:
        p: The subcommand's parser.
    """
    p.add_argument("--out", help="output folder (default out/<mission name>)")
    p.add_argument(
        "--server-timeout", type=positive_seconds, default=30.0, help="wait per server (s)"
    )
    p.add_argument(
        "--feedback-timeout",
        type=positive_seconds,
        default=5.0,
        help="a server that shows no sign of life for this long (s), on the wall clock and "
        "on ROS time, is lost",
    )
    p.add_argument("--no-view", action="store_true", help="no live terminal view")
    p.add_argument(
        "--foxglove",
        nargs="?",
        const=8765,
        type=tcp_port,
        metavar="PORT",
        help="Foxglove WebSocket live view on ws://127.0.0.1:PORT (default 8765; 0 = any free "
        "port): /fleet/markers, /fleet/status, cancel services",
    )
    p.add_argument("--no-record", action="store_true", help="no bag (<out>/run.mcap) of the run")
    p.add_argument("--verbose", action="store_true", help="runner info logs with the view")
    p.add_argument("--use-sim-time", action="store_true", help="runner on /clock")
    p.add_argument(
        "--real-time-factor",
        "--rtf",
        type=speed_factor,
        default=1.0,
        help="sim speed (1 = real time); with --pacing lockstep an upper bound, 0 = none",
    )
    p.add_argument(
        "--pacing",
        choices=PACINGS,
        help="lockstep: the sim waits at every 50 ms control boundary for each driving robot's "
        "command (no lost control ticks, repeatable runs; slower than --rtf when the machine "
        "is); realtime: the sim runs free at --rtf, like Gazebo (default: lockstep for "
        "run, realtime for serve)",
    )
    p.add_argument("--sim-param", action="append", default=[], help="NAME:=VALUE for the sim")
    p.add_argument("--server-param", action="append", default=[], help="NAME=VALUE, servers")
    p.add_argument(
        "--server-processes",
        type=process_count,
        default=0,
        help=f"server host processes (default: one per {SERVERS_PER_PROCESS} robots)",
    )
