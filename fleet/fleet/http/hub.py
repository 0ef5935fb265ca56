"""Fan-out of the fleet's events to the ``/api/events`` streams (Server-Sent Events).

:meth:`EventHub.publish` may be called from any thread (the rclpy executor's): each event is
handed to every subscriber's asyncio loop with ``call_soon_threadsafe``. A subscriber that falls
:data:`QUEUE_DEPTH` events behind is dropped (its stream ends; the browser's ``EventSource``
reconnects and starts again from a fresh snapshot) instead of letting the queue grow.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import threading
import time
from typing import Any

#: Events a subscriber may have waiting before it is dropped.
QUEUE_DEPTH = 1000
#: Marks the end of a stream in a subscriber's queue.
_END = None


class Subscriber:
    """One stream's queue, owned by its asyncio loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        """An empty queue on ``loop``.

        Args:
            loop: The loop of the request that streams the events.
        """
        self.loop = loop
        self.queue: asyncio.Queue[str | None] = asyncio.Queue()
        self.dropped = False

    def offer(self, item: str | None) -> None:
        """Enqueue (in the subscriber's loop); past the depth, end the stream instead.

        Args:
            item: An event's text, or None for the end of the stream.
        """
        if self.dropped:
            return
        if item is not _END and self.queue.qsize() >= QUEUE_DEPTH:
            self.dropped = True
            item = _END
        self.queue.put_nowait(item)


class EventHub:
    """The subscribers of ``/api/events`` and the numbering of the events."""

    def __init__(self) -> None:
        """No subscribers yet."""
        self._lock = threading.Lock()
        self._subscribers: list[Subscriber] = []
        self._ids = itertools.count(1)
        self.closed = False

    @property
    def subscribed(self) -> bool:
        """Whether any stream is open (the robot snapshots are built only then)."""
        return bool(self._subscribers)

    def subscribe(self) -> Subscriber:
        """A new stream's subscriber, in the calling (request's) loop.

        Returns:
            The subscriber; pass it to :meth:`unsubscribe` when the stream ends.
        """
        sub = Subscriber(asyncio.get_running_loop())
        with self._lock:
            self._subscribers.append(sub)
            if self.closed:
                sub.offer(_END)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        """Forget a subscriber.

        Args:
            sub: It.
        """
        with self._lock:
            if sub in self._subscribers:
                self._subscribers.remove(sub)

    def publish(self, kind: str, data: Any) -> None:
        """Send one event to every stream (from any thread).

        Args:
            kind: The SSE event name (``task``, ``robots``).
            data: JSON-serialisable payload; ``wall`` (Unix time of publishing) is added to it
                when it is a dict.
        """
        if isinstance(data, dict):
            data = {**data, "wall": time.time()}
        with self._lock:
            if not self._subscribers:
                return
            text = format_event(kind, data, next(self._ids))
            subscribers = list(self._subscribers)
        for sub in subscribers:
            try:
                sub.loop.call_soon_threadsafe(sub.offer, text)
            except RuntimeError:  # its loop is closed: the stream is gone
                self.unsubscribe(sub)

    def close(self) -> None:
        """End every stream (the server stops)."""
        with self._lock:
            self.closed = True
            subscribers = list(self._subscribers)
        for sub in subscribers:
            try:
                sub.loop.call_soon_threadsafe(sub.offer, _END)
            except RuntimeError:
                pass


def format_event(kind: str, data: Any, event_id: int | None = None) -> str:
    """One Server-Sent Event.

    Args:
        kind: Event name.
        data: JSON-serialisable payload (one line of JSON: no newline can split it).
        event_id: The ``id:`` field, None for none.

    Returns:
        The event's text, ending with the blank line.
    """
    head = f"id: {event_id}\n" if event_id is not None else ""
    return f"{head}event: {kind}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n"
