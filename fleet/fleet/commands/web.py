"""``fleet serve --http``: the HTTP API and dashboard beside the serve node (:mod:`fleet.http`).

:class:`WebSession` checks the options and binds the socket before anything starts (a refused
address or a port in use stops ``fleet serve`` with nothing started), gives the task log the
board to feed, starts uvicorn's thread once the node exists, and on the way out stops it while
the caller keeps the executor spinning (open requests still get their answers from the node).
FastAPI and uvicorn are imported only when ``--http`` is given.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

from fleet.http.server import DEFAULT_ADDRESS

#: Wall seconds the stop waits for uvicorn's thread (its graceful bound is 2 s).
STOP_WAIT_S = 5.0


def add_http_options(p: argparse.ArgumentParser) -> None:
    """Add ``--http [HOST:]PORT`` and ``--http-token FILE`` to ``fleet serve``.

    Args:
        p: The serve parser.
    """
    p.add_argument(
        "--http",
        nargs="?",
        const=DEFAULT_ADDRESS,
        metavar="[HOST:]PORT",
        help="serve the HTTP API and the dashboard (--http alone: "
        f"{DEFAULT_ADDRESS}; port 0: any free port)",
    )
    p.add_argument(
        "--http-token",
        metavar="FILE",
        help="file holding the bearer token every HTTP request must carry (required for an "
        "address other than loopback)",
    )


class WebSession:
    """The HTTP side of one serve session."""

    def __init__(self, address: str, token_file: str | None) -> None:
        """Check the address and token, bind the socket.

        Args:
            address: ``--http``'s value.
            token_file: ``--http-token``'s value.

        Raises:
            ValueError: A bad address, a non-loopback address without a token, a bad token file.
            OSError: The address cannot be bound.
        """
        from fleet.http.board import TaskBoard
        from fleet.http.hub import EventHub
        from fleet.http.server import bind, parse_address, read_token, token_problem

        host, port = parse_address(address)
        problem = token_problem(host, token_file)
        if problem:
            raise ValueError(problem)
        self.token = read_token(token_file) if token_file else None
        self.sock = bind(host, port)
        self.board = TaskBoard()
        self.hub = EventHub()
        self.server: Any = None
        self.ops: Any = None

    def on_write(self, record: dict[str, Any]) -> None:
        """The task log's hook: fold the record into the board.

        Args:
            record: The log line's record.
        """
        self.board.apply(record["event"], record)

    def start(self, node: Any, mission: Any) -> str:
        """Hook into the node and start serving.

        Args:
            node: The :class:`fleet.ros.serve.ServeNode`.
            mission: The mission (name, workspace).

        Returns:
            The line to print (the dashboard's address).
        """
        from fleet.http.app import create_app
        from fleet.http.server import HttpServer
        from fleet.ros.http_bridge import NodeOps

        self.ops = NodeOps(node, self.board, self.hub, mission)
        self.server = HttpServer(create_app(self.ops, self.hub, self.token), self.sock)
        self.server.start()
        auth = " (bearer token required)" if self.token else ""
        return f"HTTP API and dashboard: {self.server.url}{auth}"

    def stop(self, spin: Callable[[], None]) -> None:
        """End the event streams and stop uvicorn, spinning the node meanwhile.

        Args:
            spin: One bounded step of the caller's executor.
        """
        if self.server is None:
            return
        self.hub.close()
        self.server.stop()
        bound = time.monotonic() + STOP_WAIT_S
        while self.server.thread.is_alive() and time.monotonic() < bound:
            spin()
        self.server.join(0.1)

    def close(self) -> None:
        """Fail what is still queued and close the socket (also when never started)."""
        if self.ops is not None:
            self.ops.close()
        if self.server is not None:
            self.server.stop()
        if self.server is None or not self.server.thread.is_alive():
            self.sock.close()
