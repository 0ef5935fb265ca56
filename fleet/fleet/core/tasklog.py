"""Append-only task log of ``fleet serve`` (JSON Lines, ROS-free).

Every event of every task accepted by a serve session is one JSON object on its own line,
written with one ``write`` (a killed process loses nothing written) and then ``fsync``ed (nor
does the machine going down), so a session killed at any instant loses at most the line it was
writing (a torn last line). Two kinds of events are fsynced in batches instead: the ``accepted``
events of one executor turn's goal requests, once before any of them is answered, and first
placements (``assigned`` without ``previous``), with the next fsync (a placement lost is placed
again by the restart). Events, in the order they happen:

- ``accepted``: the task and its goal (``task``, ``robot`` (None: any robot), ``x``, ``y``,
  ``final_heading``, ``source`` (``mission``, ``client`` or ``http``), and the task's
  ``goal_tolerance``, ``yaw_tolerance``, ``timeout`` (None: the server's own / the default
  bound) and ``on_failure``; a task of several stops also has ``stops``, a list of
  ``{x, y, final_heading, goal_tolerance, yaw_tolerance}`` (``x`` ... are its first stop's), and
  every task ``priority``, ``earliest_start`` and ``deadline`` (0: none));
- ``assigned``: queued on ``robot`` (``previous``: the robot it moved from, ``predicted_finish``);
- ``sent``: its goal request went to ``robot``'s server;
- ``started``: that server accepted it under ``goal_id`` (``started_ros``);
- ``stop``: a stop of a task of several stops was reached on ``robot`` (``stop``: its index,
  ``total_distance``, ``elapsed_time``, ``finished_ros``); a restart goes on at the next stop,
  on that robot;
- ``ended``: its end (``outcome``, ``message``, ``success``, ``total_distance``,
  ``elapsed_time``, and ``stop``, ``stop_distance``, ``stop_elapsed``: the stop it ended at and
  the results of the stops reached).

Each line also carries ``wall`` (Unix time). :func:`read_log` reads a log back (a torn last line
is dropped and reported, any other bad line is an error naming its line), :func:`open_tasks`
folds the events into the tasks still to do after a restart: tasks that have no ``ended`` event,
and those that ended ``interrupted`` (a Ctrl-C or SIGTERM of the session; as with ``fleet run
--resume``, not an end of the goal itself). A task whose last known goal was accepted by a server
is resumed on that robot by its goal id (the core adopts it), one sent but not accepted is resumed
on that robot after a cancel of whatever its server runs, any other keeps its original pinning;
a task of several stops goes on at its first stop not reached, on the robot that reached the
others.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fleet.core.dispatch.events import Stop, Task

#: Event names, in the order a task goes through them.
EVENTS = ("accepted", "assigned", "sent", "started", "stop", "ended")
#: An end that a restart sends again (the session was stopped, the goal did not end).
RESENT_OUTCOMES = frozenset({"interrupted"})


class TaskLogError(ValueError):
    """A task log that cannot be read (not a torn last line: a real corruption or a wrong file)."""


@dataclass(frozen=True)
class LoggedTask:
    """A task as the log knows it after a restart.

    Attributes:
        task: Task id.
        robot: Robot the task must run on: its original pinning, or the robot that had started
            it when the session died (None: any robot).
        x: Goal x (m, odom frame).
        y: Goal y (m, odom frame).
        final_heading: Goal heading (rad).
        source: ``mission`` or ``client``.
        goal_tolerance: Position tolerance (m) set on the server first, None for its own.
        yaw_tolerance: Heading tolerance (rad), None for the server's own.
        timeout: Goal timeout (s of ROS time), None for the default bound.
        on_failure: Failure policy, None for the session's default.
        goal_id: Goal id (32 hex digits) the robot's server accepted it under, None when not
            accepted (then a fresh goal is sent).
        resumed: It was sent but its acceptance was not logged: cancel whatever the server runs
            before sending it again.
        started_ros: ROS time it was sent (its goal timeout counts from there), None if never.
        attempts: Sends logged so far.
        stops: Every stop of a task of several stops (``x``, ``y``, ``final_heading``,
            ``goal_tolerance``, ``yaw_tolerance`` each), empty for a one-stop task.
        stop: The stop to go on with (the stops before it were reached).
        priority: Queue priority (higher first).
        earliest_start: Not sent before this ROS time (s; 0: no hold).
        deadline: Should be done by this ROS time (s; 0: none).
    """

    task: str
    robot: str | None
    x: float
    y: float
    final_heading: float
    source: str
    goal_tolerance: float | None = None
    yaw_tolerance: float | None = None
    timeout: float | None = None
    on_failure: str | None = None
    goal_id: str | None = None
    resumed: bool = False
    started_ros: float | None = None
    attempts: int = 0
    stops: tuple[dict[str, Any], ...] = ()
    stop: int = 0
    priority: int = 0
    earliest_start: float = 0.0
    deadline: float = 0.0


def resumed_task(logged: LoggedTask, on_failure: str) -> Task:
    """The dispatch task that goes on with a logged task after a restart.

    Args:
        logged: What :func:`open_tasks` returned.
        on_failure: The session's failure policy (for a task that logged none).

    Returns:
        The task, at its first stop not reached, adopting or resyncing its last goal.
    """
    return Task(
        id=logged.task,
        robot=logged.robot,
        x=logged.x,
        y=logged.y,
        final_heading=logged.final_heading,
        goal_tolerance=logged.goal_tolerance,
        yaw_tolerance=logged.yaw_tolerance,
        timeout=logged.timeout,
        on_failure=logged.on_failure or on_failure,
        goal_id=logged.goal_id,
        resumed=logged.resumed,
        started_ros=logged.started_ros,
        attempts=logged.attempts,
        stops=tuple(Stop(**stop) for stop in logged.stops),
        stop=logged.stop,
        priority=logged.priority,
        earliest_start=logged.earliest_start,
        deadline=logged.deadline,
    )


class TaskLog:
    """The append side: one JSON line per event, fsynced before :meth:`write` returns (or later).

    Opening an existing log first cuts off a torn last line (no newline at the end), so the next
    event starts on a line of its own.
    """

    def __init__(
        self, path: str | Path, on_write: Callable[[dict[str, Any]], None] | None = None
    ) -> None:
        """Open (create) the log for appending.

        Args:
            path: The JSON Lines file; its folder is created.
            on_write: Called with each record (``event``, ``wall`` and the fields) once it is
                on disk, in the writing thread (the HTTP API's task board).
        """
        self.path = Path(path)
        self.on_write = on_write
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
        self._dirty = False
        size = os.fstat(self._fd).st_size
        if size:
            data = self.path.read_bytes()
            if not data.endswith(b"\n"):
                os.ftruncate(self._fd, data.rfind(b"\n") + 1)
                os.fsync(self._fd)

    def write(self, event: str, sync: bool = True, **fields: Any) -> None:
        """Append one event (one ``write``, then ``fsync`` unless ``sync`` is False).

        Args:
            event: One of :data:`EVENTS`.
            sync: Fsync before returning. An event written without it reaches the disk with the
                next :meth:`sync` or synced event (one fsync for a batch of accepted goals).
            **fields: The event's fields (JSON-serialisable; non-finite floats become null).

        Raises:
            ValueError: Unknown event name.
        """
        if event not in EVENTS:
            raise ValueError(f"unknown task log event {event!r} (events: {', '.join(EVENTS)})")
        record = {"event": event, "wall": time.time()}
        for key, value in fields.items():
            record[key] = None if isinstance(value, float) and not math.isfinite(value) else value
        line = json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n"
        os.write(self._fd, line.encode("utf-8"))
        self._dirty = True
        if sync:
            self.sync()
        if self.on_write is not None:
            self.on_write(record)

    def sync(self) -> None:
        """Fsync the events written since the last fsync (none: no system call).

        Safe to call from another thread than the writer's (:class:`fleet.ros.log_sync.LogSyncer`).
        """
        if self._dirty:
            self._dirty = False  # first: a line written during the fsync marks it again
            os.fsync(self._fd)

    def close(self) -> None:
        """Close the file (further writes raise ``OSError``)."""
        if self._fd >= 0:
            self.sync()
            os.close(self._fd)
            self._fd = -1


def read_log(path: str | Path) -> tuple[list[dict[str, Any]], str | None]:
    """Read every event of a log.

    Args:
        path: The JSON Lines file.

    Returns:
        The events in file order, and a note when a torn last line (the session died while
        writing it) was dropped, else None.

    Raises:
        TaskLogError: A line other than a torn last one is not a JSON event, naming the file and
            the line number.
        OSError: The file cannot be read.
    """
    data = Path(path).read_bytes()
    lines = data.split(b"\n")
    torn = lines.pop()  # b"" when the file ends with a newline
    events = []
    for number, raw in enumerate(lines, 1):
        try:
            event = json.loads(raw)
        except ValueError:
            raise TaskLogError(f"{path}: line {number}: not a JSON object: {raw[:80]!r}") from None
        if not isinstance(event, dict) or event.get("event") not in EVENTS or "task" not in event:
            raise TaskLogError(f"{path}: line {number}: not a task log event: {raw[:80]!r}")
        events.append(event)
    note = None
    if torn:
        note = f"{path}: line {len(lines) + 1}: torn last line dropped ({len(torn)} bytes)"
    return events, note


def open_tasks(events: list[dict[str, Any]]) -> list[LoggedTask]:
    """The tasks a restart must queue again, in the order they were accepted.

    Args:
        events: The events of :func:`read_log`.

    Returns:
        One :class:`LoggedTask` per accepted task that has not ended (or ended ``interrupted``).

    Raises:
        TaskLogError: An event names a task that was never accepted, or a task is accepted twice.
    """
    state: dict[str, dict[str, Any]] = {}
    for k, e in enumerate(events, 1):
        task = e["task"]
        kind = e["event"]
        if kind == "accepted":
            if task in state:
                raise TaskLogError(f"event {k}: task {task!r} accepted twice")
            state[task] = {
                "spec": e,
                "ended": None,
                "on": None,
                "goal_id": None,
                "sent": False,
                "started_ros": None,
                "attempts": 0,
                "stop": 0,
                "ran_on": None,
            }
            continue
        s = state.get(task)
        if s is None:
            raise TaskLogError(f"event {k}: {kind} of task {task!r}, which was never accepted")
        if kind == "assigned":
            s.update(on=None, goal_id=None, sent=False)
        elif kind == "sent":
            s.update(
                on=e["robot"],
                goal_id=None,
                sent=True,
                started_ros=e.get("started_ros"),
                attempts=s["attempts"] + 1,
            )
        elif kind == "started":
            s.update(on=e["robot"], goal_id=e["goal_id"], sent=True)
        elif kind == "stop":
            s.update(stop=e["stop"] + 1, ran_on=e["robot"], on=None, goal_id=None, sent=False)
        else:
            s["ended"] = e.get("outcome")
            s.update(on=None, goal_id=None, sent=False)
    out = []
    for task, s in state.items():
        if s["ended"] is not None and s["ended"] not in RESENT_OUTCOMES:
            continue
        spec = s["spec"]
        out.append(
            LoggedTask(
                task=task,
                robot=s["on"] or s["ran_on"] or spec.get("robot"),
                x=spec["x"],
                y=spec["y"],
                final_heading=spec.get("final_heading", 0.0),
                source=spec.get("source", "client"),
                goal_tolerance=spec.get("goal_tolerance"),
                yaw_tolerance=spec.get("yaw_tolerance"),
                timeout=spec.get("timeout"),
                on_failure=spec.get("on_failure"),
                goal_id=s["goal_id"],
                resumed=s["sent"] and s["goal_id"] is None,
                started_ros=s["started_ros"] if s["sent"] else None,
                attempts=s["attempts"],
                stops=tuple(spec.get("stops") or ()),
                stop=s["stop"],
                priority=spec.get("priority") or 0,
                earliest_start=spec.get("earliest_start") or 0.0,
                deadline=spec.get("deadline") or 0.0,
            )
        )
    return out
