"""A small Foxglove WebSocket protocol client (``foxglove.websocket.v1``) for tests.

Written from the protocol's specification (github.com/foxglove/ws-protocol, ``docs/spec.md``), not
with the SDK under test: JSON ``serverInfo`` / ``advertise`` / ``advertiseServices`` /
``subscribe`` text messages, binary ``Message Data`` (opcode 1: subscription id u32, log time
u64, payload), ``Service Call Request`` (opcode 2, client to server) and ``Service Call
Response`` (opcode 3: service id u32, call id u32, encoding length u32, encoding, payload), all
little-endian.
"""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

#: Subprotocols offered: the protocol's historic name, and the one foxglove-sdk 0.30 servers accept
#: (they refuse a client that offers only ``foxglove.websocket.v1``: HTTP 400, "Missing expected
#: sec-websocket-protocol header").
SUBPROTOCOLS = ("foxglove.websocket.v1", "foxglove.sdk.v1")


@dataclass
class FoxgloveClient:
    """A connection to a Foxglove WebSocket server that records what it receives.

    Attributes:
        ws: The connection.
        server_info: The ``serverInfo`` message.
        channels: Advertised channels by topic.
        services: Advertised services by name.
        messages: Payloads received per topic, oldest first.
        responses: Service responses ``(encoding, payload)`` or failures (``str``) by call id.
    """

    ws: ClientConnection
    server_info: dict[str, Any] = field(default_factory=dict)
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)
    services: dict[str, dict[str, Any]] = field(default_factory=dict)
    messages: dict[str, list[bytes]] = field(default_factory=dict)
    responses: dict[int, tuple[str, bytes] | str] = field(default_factory=dict)
    _subs: dict[int, str] = field(default_factory=dict)
    _calls: int = 0

    @classmethod
    @contextmanager
    def open(cls, url: str, timeout: float = 10.0) -> Iterator[FoxgloveClient]:
        """Connect with the Foxglove subprotocols; close on exit.

        Args:
            url: ``ws://host:port``.
            timeout: Connection bound (s).

        Yields:
            The client (nothing received yet).
        """
        offered = [Subprotocol(p) for p in SUBPROTOCOLS]
        with connect(url, subprotocols=offered, open_timeout=timeout, proxy=None) as ws:
            yield cls(ws)

    def pump(self, seconds: float) -> None:
        """Receive and record messages for up to ``seconds``.

        Args:
            seconds: How long to receive.
        """
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                data = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            self._record(data)

    def _record(self, data: str | bytes) -> None:
        """Record one message of the server."""
        if isinstance(data, str):
            msg = json.loads(data)
            op = msg.get("op")
            if op == "serverInfo":
                self.server_info = msg
            elif op == "advertise":
                self.channels.update({c["topic"]: c for c in msg["channels"]})
            elif op == "advertiseServices":
                self.services.update({s["name"]: s for s in msg["services"]})
            elif op == "serviceCallFailure":
                self.responses[msg["callId"]] = str(msg.get("message", "failed"))
            return
        if data[0] == 1:
            sub, _log_time = struct.unpack_from("<IQ", data, 1)
            topic = self._subs.get(sub)
            if topic is not None:
                self.messages.setdefault(topic, []).append(bytes(data[13:]))
        elif data[0] == 3:
            _service, call, n = struct.unpack_from("<III", data, 1)
            encoding = data[13 : 13 + n].decode()
            self.responses[call] = (encoding, bytes(data[13 + n :]))

    def wait(self, predicate: Any, timeout: float) -> bool:
        """Receive until ``predicate()`` holds or ``timeout`` passes.

        Args:
            predicate: Condition on the recorded state.
            timeout: Bound (s).

        Returns:
            Whether it held.
        """
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                return False
            self.pump(0.2)
        return True

    def subscribe(self, topic: str) -> None:
        """Subscribe to an advertised channel.

        Args:
            topic: Its topic.
        """
        sub = len(self._subs) + 1
        self._subs[sub] = topic
        channel = self.channels[topic]["id"]
        self.ws.send(json.dumps(
            {"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel}]}
        ))  # fmt: skip

    def call(self, service: str, payload: bytes, encoding: str = "json") -> int:
        """Send a service call request.

        Args:
            service: Advertised service name.
            payload: Request bytes.
            encoding: Request encoding.

        Returns:
            The call id (its response lands in ``responses``).
        """
        self._calls += 1
        sid = self.services[service]["id"]
        enc = encoding.encode()
        self.ws.send(struct.pack("<BIII", 2, sid, self._calls, len(enc)) + enc + payload)
        return self._calls
