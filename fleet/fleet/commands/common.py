"""What every ``fleet`` subcommand shares: exit statuses, output, mission loading, signals."""

from __future__ import annotations

import os
import re
import signal
import sys
from collections.abc import Mapping
from pathlib import Path

from rich.console import Console

from fleet.core.mission import Mission, MissionError, load_mission
from sim_drake.robot_model import shown

#: Default number of GP2 server nodes per host process. Measured with benchmarks/bench_fleet.py,
#: 50 robots at real time on 2 cores: 10 hosts of 5 reached RTF 0.67 (19.1 Hz median control),
#: 5 of 10 RTF 0.82, 2 of 25 RTF 0.90-0.96 (17.4-19.6 Hz), 1 of 50 saturated its one thread
#: (14.6 Hz): each host wakes for every /clock and odometry burst, so fewer hosts cost less until
#: one thread is full.
SERVERS_PER_PROCESS = 25
EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_CHILD_DIED, EXIT_TIMEOUT, EXIT_INTERRUPTED = (
    0,
    1,
    2,
    3,
    4,
    130,
)
#: Exit status when another fleet runs on the ROS domain (nothing was started).
EXIT_DOMAIN_BUSY = 5
#: Seconds the run waits for the cancels' results after a stop (timeout, Ctrl-C, SIGTERM).
STOP_GRACE_S = 10.0


def stdout_console() -> Console:
    """Return the stdout console.

    Returns:
        A rich console (plain text when stdout is not a terminal).
    """
    return Console(highlight=False, width=None if sys.stdout.isatty() else 160)


#: Fast DDS derives its ports from the domain id; above this it cannot open them (and aborts).
MAX_DOMAIN_ID = 232


def load_checked(path: str | Path, work_required: bool = True) -> Mission | None:
    """Load a mission; print every problem (or note) as one ``file: field: message`` line.

    The one place the CLI turns a :class:`~fleet.core.mission.MissionError` into output: problems go
    to stderr, one line each, nothing else (no traceback, no header). ``work_required=False``
    (``fleet serve``) accepts a mission with robots only.

    Args:
        path: The mission file.
        work_required: Whether a mission without goals or tasks is invalid.

    Returns:
        The mission, or None when it is invalid (the caller exits with ``EXIT_INVALID``).
    """
    try:
        mission = load_mission(path, work_required=work_required)
    except MissionError as exc:
        print(exc, file=sys.stderr)
        return None
    for loc, message in mission.notes:
        print(f"{path}: {loc}: note: {message}", file=sys.stderr)
    return mission


def init_ros(context: object, command: str) -> bool:
    """Initialise rclpy in ``context`` without rclpy's signal handlers, or say why it cannot.

    Without rclpy's handlers Ctrl-C raises KeyboardInterrupt (or reaches the command's own
    handlers), so the goals are canceled and the robots stopped while the context still works.

    Args:
        context: The command's ``rclpy.context.Context``.
        command: The subcommand's name, for the one-line error (``fleet <command>: ...``).

    Returns:
        True when ROS started; False after printing the reason to stderr (exit ``EXIT_INVALID``).
    """
    import rclpy  # commands import rclpy only when they run
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.signals import SignalHandlerOptions

    try:
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy_implementation.RCLError as exc:
        print(f"fleet {command}: cannot start ROS: {one_line(exc)}", file=sys.stderr)
        return False
    return True


def one_line(exc: BaseException) -> str:
    """An exception's message on one line, without rcl's ``, at /path/file.c:123`` suffixes.

    Args:
        exc: The exception.

    Returns:
        Its message, whitespace collapsed (its type's name when the message is empty).
    """
    text = " ".join(str(exc).split()) or type(exc).__name__
    return re.sub(r", at \S+:\d+", "", text)


def ros_environment_problem(environ: Mapping[str, str] | None = None) -> str | None:
    """Check the ROS environment variables that would make rclpy fail or abort the process.

    Args:
        environ: The environment (default ``os.environ``).

    Returns:
        One line naming the bad variable, or None when rclpy can start.
    """
    env = os.environ if environ is None else environ
    domain = env.get("ROS_DOMAIN_ID", "").strip()
    if domain and not (domain.isdigit() and int(domain) <= MAX_DOMAIN_ID):
        return f"ROS_DOMAIN_ID={shown(domain)} is not an integer from 0 to {MAX_DOMAIN_ID}"
    return None


class Stop(Exception):  # noqa: N818 - a signal, not an error
    """Raised in the main thread by SIGTERM or SIGINT: stop the run (cancel, stop, report)."""


class StopSignals:
    """SIGINT / SIGTERM handling of ``fleet run``: raise during bring-up, poll while spinning.

    An exception raised by a signal handler while rclpy waits inside its C++ layer can surface as
    another exception type and skip the stop, so while the executor spins the handler only records
    the signal and :meth:`check` raises :class:`Stop` from plain Python between spin steps.

    Attributes:
        polling: Record signals instead of raising.
        pending: Name of a recorded signal not yet acted on.
    """

    def __init__(self) -> None:
        """Start in raising mode with nothing pending."""
        self.polling = False
        self.pending: str | None = None

    def handle(self, signum: int, _frame: object) -> None:
        """Signal handler for SIGINT and SIGTERM.

        Args:
            signum: The signal.
            _frame: Current frame.

        Raises:
            Stop: When not polling, to unwind to the run's cleanup.
        """
        name = signal.Signals(signum).name
        if not self.polling:
            raise Stop(name)
        self.pending = name

    def check(self) -> None:
        """Act on a recorded signal.

        Raises:
            Stop: When a signal arrived since the last check.
        """
        name, self.pending = self.pending, None
        if name is not None:
            raise Stop(name)


def default_discovery() -> None:
    """``fleet run`` keeps DDS discovery on this host unless the user chose a range."""
    if not os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") and not os.environ.get(
        "ROS_LOCALHOST_ONLY"
    ):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
