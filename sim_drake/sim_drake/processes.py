"""Child processes in their own process group: start with a log file, stop with bounded escalation.

The one process helper of the repository (ROS-free, standard library only), used by ``fleet``'s
bring-up, ``devkit``'s GP2 mission harness and cancel demo, and the sim and fleet test probes.

- :func:`start` runs a command in a new session (so its own process group, which a terminal's
  Ctrl-C does not reach: the parent decides when it stops), with stdout and stderr in a log file,
  and by default asks Linux to SIGTERM the child when the thread that started it dies (even by
  SIGKILL), so a killed parent leaves no simulator or server behind.
- :func:`stop` sends SIGINT to each process group, then SIGTERM, then SIGKILL, waiting at most
  ``timeout`` seconds after each signal, and returns the exit statuses. All processes given in
  one call are signalled together, so the whole stop takes at most about ``3 * timeout`` seconds
  however many there are.

It lives in ``sim_drake``, the lowest package that ``fleet``, ``devkit`` and the tests all have;
the GP2 submission (``group_gp2``) does not use it.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from collections.abc import Iterable
from pathlib import Path

_PR_SET_PDEATHSIG = 1
"""``prctl`` option: the signal the kernel sends a child when its parent thread dies."""

ESCALATION = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)
"""The signals :func:`stop` sends, in order: Ctrl-C first (the clean stop), SIGKILL last."""


def _die_with_parent() -> None:
    """In the child before exec: ask Linux to SIGTERM it when the parent thread dies."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def start(
    cmd: list[str],
    log: str | Path,
    env: dict[str, str] | None = None,
    *,
    append: bool = False,
    header: str = "",
    die_with_parent: bool = True,
) -> subprocess.Popen[bytes]:
    """Start ``cmd`` in its own process group with stdout and stderr in ``log``.

    The parent's copy of the log file is closed before returning (the child keeps its own), so
    nothing needs closing afterwards.

    Args:
        cmd: The argv (``cmd[0]`` is looked up on ``PATH``).
        log: Log file; created with its parent folders, replaced unless ``append``.
        env: The child's environment; ``None`` inherits ``os.environ``.
        append: Append to an existing log instead of replacing it.
        header: Text written to the log before the child's output (e.g. a separator line).
        die_with_parent: SIGTERM the child when the thread that called this function exits
            (``PR_SET_PDEATHSIG``; call from a thread that outlives the child, e.g. the main one).

    Returns:
        The running process; its pid is also its process-group id.
    """
    path = Path(log)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "ab" if append else "wb") as out:
        if header:
            out.write(header.encode())
            out.flush()
        return subprocess.Popen(
            cmd,
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
            preexec_fn=_die_with_parent if die_with_parent else None,  # noqa: PLW1509 - prctl only
        )


def stop(
    procs: subprocess.Popen | Iterable[subprocess.Popen], timeout: float = 5.0
) -> list[int | None]:
    """Stop processes and their groups: SIGINT, then SIGTERM, then SIGKILL, each bounded.

    After each signal the call waits up to ``timeout`` seconds for all of them together and
    escalates only for those still running. A process that has already exited is not signalled.

    Args:
        procs: One process started by :func:`start` (or any leader of its own process group), or
            several, which are signalled at the same time.
        timeout: Seconds to wait after each signal (so at most about ``3 * timeout`` in all).

    Returns:
        The exit status of each process in the given order: ``0`` or the code it exited with,
        ``-N`` when signal N ended it (e.g. ``-9`` after SIGKILL), ``None`` when it survived
        even SIGKILL for ``timeout`` seconds (a process stuck in the kernel).
    """
    group = [procs] if isinstance(procs, subprocess.Popen) else list(procs)
    for sig in ESCALATION:
        alive = [p for p in group if p.poll() is None]
        if not alive:
            break
        for proc in alive:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + timeout
        for proc in alive:
            try:
                proc.wait(timeout=max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    return [p.poll() for p in group]
