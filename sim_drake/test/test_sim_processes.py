"""``sim_drake.processes`` on real child processes: log, signal escalation, process group."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim_drake.processes import open_gate, start, stop

STEP = 1.0
"""Wait after each signal in these tests (s)."""

_CHILD = """
import signal, sys, time
for sig in (signal.SIGINT, signal.SIGTERM):
    ignored = sig.name in sys.argv[1:]
    signal.signal(sig, signal.SIG_IGN if ignored else signal.SIG_DFL)
print("ready", flush=True)
while True:
    time.sleep(0.05)
"""
"""A child that ignores the signals named on its command line, takes the default action on the
others and waits forever. The default is set, not inherited: a child inherits an ignored SIGINT
(and Python then installs no handler of its own), and some in-process test of the suite leaves
SIGINT ignored in its pytest worker, which made the plain child survive SIGINT in two CI runs."""


def _child(*ignored: str) -> list[str]:
    """Command of a python child ignoring ``ignored`` (signal names) that prints ``ready``."""
    return [sys.executable, "-c", _CHILD, *ignored]


def _wait_ready(
    log: Path, proc: subprocess.Popen, marker: str = "ready", timeout: float = 30.0
) -> None:
    """Wait until the child has printed ``marker`` (its handlers are installed)."""
    deadline = time.monotonic() + timeout
    while marker not in (log.read_text() if log.exists() else ""):
        assert proc.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "the child did not start"
        time.sleep(0.02)


def _gone(pid: int) -> bool:
    """Whether ``pid`` no longer runs (reaped, or a zombie waiting for its new parent)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")


@pytest.mark.parametrize(
    ("ignored", "status"),
    [
        ((), -signal.SIGINT),
        (("SIGINT",), -signal.SIGTERM),
        (("SIGINT", "SIGTERM"), -signal.SIGKILL),
    ],
)
def test_stop_escalates_until_the_child_exits(
    tmp_path: Path, ignored: tuple[str, ...], status: int
) -> None:
    """SIGINT stops a plain child; one ignoring SIGINT needs SIGTERM, ignoring both SIGKILL."""
    log = tmp_path / "child.log"
    proc = start(_child(*ignored), log)
    try:
        _wait_ready(log, proc)
        began = time.monotonic()
        assert stop(proc, timeout=STEP) == [status]
        took = time.monotonic() - began
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # One bounded wait per signal that did not stop it; never more than the three waits.
    assert took >= STEP * len(ignored) - 0.05
    assert took < STEP * 3 + 2.0


def test_clean_exit_status_and_log(tmp_path: Path) -> None:
    """A child that handles SIGINT and exits 0 reports 0; output and header are in the log."""
    code = (
        "import signal, sys, time\n"
        "signal.signal(signal.SIGINT, lambda *a: sys.exit(0))\n"
        "print('ready', flush=True)\n"
        "print('to stderr', file=sys.stderr, flush=True)\n"
        "time.sleep(60)\n"
    )
    log = tmp_path / "logs" / "child.log"
    proc = start([sys.executable, "-c", code], log, header="=== run 1 ===\n")
    _wait_ready(log, proc)
    assert stop(proc, timeout=10.0) == [0]
    assert log.read_text().splitlines()[0] == "=== run 1 ==="
    assert "to stderr" in log.read_text()
    # Appending keeps the first run's output; an exited process is not signalled again.
    again = start([sys.executable, "-c", "print('run 2')"], log, append=True)
    assert again.wait(30) == 0
    assert stop(again, timeout=0.1) == [0]
    text = log.read_text()
    assert text.startswith("=== run 1 ===\n") and text.rstrip().endswith("run 2")


def test_stop_reaches_the_whole_process_group(tmp_path: Path) -> None:
    """SIGINT goes to the child's whole group: a grandchild it waits for is interrupted too."""
    grandchild_code = (
        "import signal, sys, time; "
        "signal.signal(signal.SIGINT, lambda *a: sys.exit(7)); "
        "print('grandchild-ready', flush=True); time.sleep(60)"
    )
    code = (
        "import signal, subprocess, sys\n"
        f"g = subprocess.Popen([sys.executable, '-c', {grandchild_code!r}])\n"
        "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        "print('grandchild', g.pid, flush=True)\n"
        "print('parent-ready', flush=True)\n"
        "sys.exit(0 if g.wait() == 7 else 3)\n"
    )
    log = tmp_path / "parent.log"
    proc = start([sys.executable, "-c", code], log)
    _wait_ready(log, proc, "parent-ready")
    _wait_ready(log, proc, "grandchild-ready")
    grandchild = int(log.read_text().split("grandchild ")[1].split()[0])
    # The parent ignores SIGINT; it exits 0 only when the SIGINT reached its grandchild (a
    # SIGTERM after the timeout would give -15).
    assert stop(proc, timeout=30.0) == [0]
    assert _gone(grandchild)


def test_several_processes_are_stopped_together(tmp_path: Path) -> None:
    """Two children ignoring SIGINT and SIGTERM: one escalation for both, not one after another."""
    logs = [tmp_path / f"child{k}.log" for k in range(2)]
    procs = [start(_child("SIGINT", "SIGTERM"), log) for log in logs]
    try:
        for log, proc in zip(logs, procs, strict=True):
            _wait_ready(log, proc)
        began = time.monotonic()
        assert stop(procs, timeout=STEP) == [-signal.SIGKILL, -signal.SIGKILL]
        took = time.monotonic() - began
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    # Together: three waits of STEP; one after the other would be six.
    assert 2 * STEP - 0.05 <= took < 3 * STEP + 2.0


def test_child_is_terminated_when_its_parent_is_killed(tmp_path: Path) -> None:
    """SIGKILL of the process that started a child still ends the child (PR_SET_PDEATHSIG)."""
    child_log = tmp_path / "child.log"
    code = (
        "import sys, time\n"
        "from sim_drake.processes import start\n"
        f"p = start([sys.executable, '-c', {_CHILD!r}], {str(child_log)!r})\n"
        "print(p.pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(parent.stdout.readline())
        _wait_ready(child_log, parent)
        assert not _gone(pid)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(10)
        deadline = time.monotonic() + 10.0
        while not _gone(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _gone(pid)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        parent.stdout.close()


GATED = (
    "from sim_drake.processes import wait_for_gate\n"
    "print('imported', flush=True)\n"
    "wait_for_gate()\n"
    "print('through the gate', flush=True)\n"
)


def _log_has(log: Path, text: str, timeout: float = 20.0) -> bool:
    """Wait (bounded) until ``log`` contains ``text``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text():
            return True
        time.sleep(0.02)
    return False


def test_a_gated_child_waits_for_its_gate_and_goes_on_when_it_opens(tmp_path: Path) -> None:
    """The child runs up to wait_for_gate and stays there until the parent opens the gate."""
    log = tmp_path / "gated.log"
    proc = start([sys.executable, "-c", GATED], log, gate=True)
    try:
        assert _log_has(log, "imported")
        time.sleep(0.3)
        assert proc.poll() is None and "through the gate" not in log.read_text()
        open_gate(proc)
        assert proc.wait(timeout=20) == 0
        assert "through the gate" in log.read_text()
    finally:
        stop(proc, 2.0)


def test_a_gate_closed_without_opening_ends_the_child_before_it_goes_on(tmp_path: Path) -> None:
    """go=False (the domain check refused): the child exits 0 at its gate."""
    log = tmp_path / "refused.log"
    proc = start([sys.executable, "-c", GATED], log, gate=True)
    try:
        assert _log_has(log, "imported")
        open_gate(proc, go=False)
        assert proc.wait(timeout=20) == 0
        assert "through the gate" not in log.read_text()
    finally:
        stop(proc, 2.0)


def test_without_a_gate_wait_for_gate_returns_at_once(tmp_path: Path) -> None:
    """A child started by hand (no gate) is not held; open_gate on it does nothing."""
    log = tmp_path / "free.log"
    proc = start([sys.executable, "-c", GATED], log)
    open_gate(proc)
    assert proc.wait(timeout=20) == 0
    assert "through the gate" in log.read_text()
