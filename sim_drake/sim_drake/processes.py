"""Child processes in their own process group: start with a log file, stop with bounded escalation.

The one process helper of the repository (ROS-free, standard library only), used by ``fleet``'s
bring-up, ``devkit``'s GP2 mission harness and cancel demo, and the sim and fleet test probes.

- :func:`start` runs a command in a new session (so its own process group, which a terminal's
  Ctrl-C does not reach: the parent decides when it stops), with stdout and stderr in a log file,
  and by default asks Linux to SIGTERM the child when the thread that started it dies (even by
  SIGKILL), so a killed parent leaves no simulator or server behind.
- :func:`start` with ``gate=True`` holds the child at its :func:`wait_for_gate` call (made by the
  sim, the server hosts and the recorder just before they create their DDS participant) until
  :func:`open_gate`: the child imports its libraries (1-1.5 s of Python) while the parent still
  checks the ROS domain, and joins the domain only once the parent lets it. A child whose gate
  is closed without opening (the parent refused to start, or died) exits at once.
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

GATE_VARIABLE = "GP2_START_GATE_FD"
"""Environment variable naming the file descriptor a gated child waits on."""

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
    gate: bool = False,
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
        gate: Hold the child at its :func:`wait_for_gate` until :func:`open_gate`.

    Returns:
        The running process; its pid is also its process-group id. With ``gate``, its
        ``gate_fd`` attribute is the parent's end of the gate.
    """
    read_fd = write_fd = -1
    if gate:
        read_fd, write_fd = os.pipe()
        env = {**(os.environ if env is None else env), GATE_VARIABLE: str(read_fd)}
    path = Path(log)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "ab" if append else "wb") as out:
        if header:
            out.write(header.encode())
            out.flush()
        proc = subprocess.Popen(
            cmd,
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
            pass_fds=(read_fd,) if gate else (),
            preexec_fn=_die_with_parent if die_with_parent else None,  # noqa: PLW1509 - prctl only
        )
    if gate:
        os.close(read_fd)
        proc.gate_fd = write_fd  # type: ignore[attr-defined]
    return proc


def open_gate(proc: subprocess.Popen[bytes], go: bool = True) -> None:
    """Let a gated child go on (or, with ``go=False``, tell it to exit); no-op without a gate.

    Args:
        proc: A process started by :func:`start` with ``gate=True``.
        go: True to release the child, False to make it exit without joining ROS.
    """
    fd = getattr(proc, "gate_fd", -1)
    if fd < 0:
        return
    proc.gate_fd = -1  # type: ignore[attr-defined]
    try:
        if go:
            os.write(fd, b"1")
    except OSError:
        pass  # the child is gone already
    finally:
        os.close(fd)


def wait_for_gate() -> None:
    """In a child: wait until the parent opens the gate; exit at once if it closes it instead.

    Does nothing in a process started without a gate (by hand, by a launch file, ...).
    """
    fd_text = os.environ.pop(GATE_VARIABLE, "")
    if not fd_text:
        return
    fd = int(fd_text)
    try:
        opened = os.read(fd, 1) == b"1"
    except OSError:
        opened = False
    finally:
        os.close(fd)
    if not opened:
        raise SystemExit(0)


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
