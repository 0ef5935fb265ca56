"""Test support for ``fleet serve --http``: start it, find its address, read its event stream.

Used by the HTTP system tests, the browser test and ``benchmarks/bench_http.py``.
:func:`start_serve` starts ``fleet serve MISSION --http 127.0.0.1:0`` (any free port) and reads
the address it prints; :class:`EventReader` reads ``/api/events`` in a background thread with
httpx, keeping every event with its arrival time.
"""

from __future__ import annotations

import json
import re
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from devkit.testing.fleet_system_probe import fleet, log_tail, wait_for

#: The line ``fleet serve`` prints once the API listens.
_ADDRESS = re.compile(r"HTTP API and dashboard: (http://\S+/)")
#: The line ``fleet serve`` prints once it serves (its task log's path).
_SERVING = re.compile(r"fleet serve \S+: \d+ robot\(s\).*task log")


@dataclass
class Serve:
    """A running ``fleet serve --http``.

    Attributes:
        proc: The process.
        log: Its output.
        url: The API's base address (``http://127.0.0.1:PORT/``).
        out: Its ``--out`` folder.
    """

    proc: subprocess.Popen[bytes]
    log: Path
    url: str
    out: Path

    def client(self, **kwargs: Any) -> httpx.Client:
        """An httpx client on the API.

        Args:
            **kwargs: More ``httpx.Client`` arguments (headers...).

        Returns:
            The client (close it).
        """
        return httpx.Client(base_url=self.url, timeout=30.0, **kwargs)

    def stop(self, timeout: float = 60.0) -> int:
        """SIGINT it (Ctrl-C) and wait for its exit.

        Args:
            timeout: Bound (s).

        Returns:
            Its exit code.
        """
        if self.proc.poll() is None:
            self.proc.send_signal(2)
        return self.proc.wait(timeout)

    def kill(self) -> None:
        """Kill it if it still runs (a test's clean-up)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


def start_serve(
    mission: Path,
    out: Path,
    env: dict[str, str],
    log: Path,
    *extra: str,
    timeout: float = 90.0,
    http: bool = True,
) -> Serve:
    """Start ``fleet serve`` with ``--http 127.0.0.1:0`` (unless ``extra`` has ``--http``).

    Args:
        mission: Mission file.
        out: ``--out`` folder.
        env: Environment (the test's ROS domain).
        log: Output file.
        *extra: More arguments (``--rtf 5``, ``--no-sim``...).
        timeout: Wall seconds to wait for the address line.
        http: False: no ``--http`` (wait for the serving line instead; ``url`` is "").

    Returns:
        The session (its ``url`` set).

    Raises:
        AssertionError: It exited or printed no address in time (with its log's tail).
    """
    args = ["serve", str(mission), "--out", str(out), "--no-view", *extra]
    if http and "--http" not in extra:
        args += ["--http", "127.0.0.1:0"]
    proc = fleet(args, env, log)
    found: list[str] = []

    def address() -> bool:
        """Whether the address (or, without HTTP, the serving) line is in the log yet."""
        text = log.read_text(errors="replace") if log.exists() else ""
        m = _ADDRESS.search(text) if http else _SERVING.search(text)
        if m:
            found.append(m.group(1) if http else "")
        return bool(m)

    if not wait_for(address, timeout, proc):
        if proc.poll() is None:
            proc.kill()
        raise AssertionError(f"fleet serve did not come up:\n{log_tail(log)}")
    return Serve(proc, log, found[0], out)


@dataclass
class Event:
    """One Server-Sent Event.

    Attributes:
        kind: Its ``event:`` name.
        data: Its JSON payload.
        received: Wall time (Unix) it was read.
    """

    kind: str
    data: Any
    received: float


@dataclass
class EventReader:
    """Reads ``/api/events`` in a daemon thread until closed or the stream ends.

    Attributes:
        url: The API's base address.
        headers: Request headers (a bearer token).
        events: Every event so far.
        ended: The stream ended (the server closed it).
    """

    url: str
    headers: dict[str, str] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    ended: threading.Event = field(default_factory=threading.Event)

    def __post_init__(self) -> None:
        """Connect and start reading."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        """The thread: parse ``event:`` / ``data:`` lines into events."""
        kind, data = "message", []
        timeout = httpx.Timeout(30.0, read=None)
        try:
            with httpx.stream(
                "GET", self.url + "api/events", headers=self.headers, timeout=timeout
            ) as r:
                for line in r.iter_lines():
                    if self._stop.is_set():
                        return
                    if line.startswith("event:"):
                        kind = line[6:].strip()
                    elif line.startswith("data:"):
                        data.append(line[5:].strip())
                    elif not line and data:
                        self.events.append(Event(kind, json.loads("\n".join(data)), time.time()))
                        kind, data = "message", []
        except httpx.HTTPError:
            pass
        finally:
            self.ended.set()

    def of(self, kind: str) -> list[Event]:
        """The events of one kind so far.

        Args:
            kind: ``hello``, ``task`` or ``robots``.

        Returns:
            Them, in arrival order.
        """
        return [e for e in list(self.events) if e.kind == kind]

    def task_states(self, task_id: str) -> list[str]:
        """The states one task went through on the stream.

        Args:
            task_id: Its id.

        Returns:
            The ``state`` of each of its ``task`` events.
        """
        return [e.data["state"] for e in self.of("task") if e.data["id"] == task_id]

    def close(self) -> None:
        """Stop reading (the thread ends at the next line)."""
        self._stop.set()
