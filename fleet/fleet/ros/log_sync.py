"""Fsync the task log off the executor thread, and act once the lines are on disk.

An fsync of the task log costs about 3.4 ms on this machine's disk; answering each goal of a
burst only after its own fsync on the executor thread cost 1.7 s of a 500-goal burst, with the
executor doing nothing else. :class:`LogSyncer` runs the fsyncs in a thread of its own instead:
the executor writes a goal's ``accepted`` line (unsynced), hands the goal's answer to
:meth:`LogSyncer.after_sync` and goes on with other work; the thread fsyncs everything written so
far and then, through a guard condition, runs the waiting answers in the executor thread. Goals
decided while one fsync runs share the next: a group commit without a timer.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from rclpy.node import Node

from fleet.core.tasklog import TaskLog


class LogSyncer:
    """One fsync at a time in a thread; callbacks run in the executor once their lines are synced.

    A callback queued by :meth:`after_sync` runs after an fsync that started after it was queued,
    so every line written before it is on disk by then.
    """

    def __init__(self, node: Node, log: TaskLog) -> None:
        """Start the thread.

        Args:
            node: The node whose executor runs the callbacks (a guard condition of it).
            log: The task log to fsync.
        """
        self._log = log
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._queued: list[Callable[[], None]] = []  # waiting for the next fsync to start
        self._synced: list[Callable[[], None]] = []  # their fsync is done: run them
        self._stopping = False
        self._guard = node.create_guard_condition(self._run_synced)
        self._thread = threading.Thread(target=self._loop, name="task-log-fsync", daemon=True)
        self._thread.start()

    def after_sync(self, callback: Callable[[], None]) -> None:
        """Run ``callback`` in the executor once every line written so far is fsynced.

        Args:
            callback: Called without arguments, in the executor thread.
        """
        with self._lock:
            if self._stopping:  # no thread any more: sync here
                self._log.sync()
                self._synced.append(callback)
                self._guard.trigger()
                return
            self._queued.append(callback)
            self._wake.notify()

    def flush(self) -> None:
        """Fsync now, in the caller (for the rare answer that cannot wait for the thread)."""
        self._log.sync()

    def _loop(self) -> None:
        """The thread: take the queued callbacks, fsync, hand them to the executor."""
        while True:
            with self._lock:
                while not self._queued and not self._stopping:
                    self._wake.wait()
                if not self._queued:
                    return
                batch, self._queued = self._queued, []
            self._log.sync()
            with self._lock:
                self._synced += batch
            self._guard.trigger()

    def _run_synced(self) -> None:
        """The guard condition's callback: run the callbacks whose lines are on disk."""
        with self._lock:
            batch, self._synced = self._synced, []
        for callback in batch:
            callback()

    def stop(self) -> None:
        """Let the thread finish its queue and end (later callbacks sync in the caller)."""
        with self._lock:
            self._stopping = True
            self._wake.notify()
        self._thread.join()
