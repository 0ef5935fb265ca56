"""Where the HTTP API listens, who may bind where, and the uvicorn thread.

``--http [HOST:]PORT``: :func:`parse_address` (``--http`` alone is :data:`DEFAULT_ADDRESS`).
A host that is not a loopback address needs a bearer token (:func:`token_problem`), read from a
file by :func:`read_token`. :func:`bind` opens the listening socket before anything else starts
(a port in use stops ``fleet serve`` with nothing started, and port 0 picks a free one);
:class:`HttpServer` serves the application on it from a thread of its own (uvicorn installs no
signal handlers outside the main thread: Ctrl-C and SIGTERM stay ``fleet serve``'s).
"""

from __future__ import annotations

import ipaddress
import socket
import threading
from pathlib import Path
from typing import Any

#: ``--http`` without a value.
DEFAULT_ADDRESS = "127.0.0.1:8080"
#: Seconds uvicorn lets open requests (event streams) finish when it stops.
GRACEFUL_S = 2.0


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` as ``(host, port)``; the host defaults to 127.0.0.1.

    Args:
        text: E.g. ``8080``, ``127.0.0.1:8080``, ``0.0.0.0:80``, ``[::1]:8080``.

    Returns:
        Host and port.

    Raises:
        ValueError: Not of that form, or a port outside 0-65535 (0: any free port).
    """
    host, sep, port = text.rpartition(":")
    host = host.strip("[]") if sep else "127.0.0.1"
    if not port.isdigit() or not 0 <= int(port) <= 65535 or (sep and not host):
        raise ValueError(f"--http {text!r}: expected [HOST:]PORT with a port 0-65535")
    return host, int(port)


def is_loopback(host: str) -> bool:
    """Whether only this machine can reach ``host`` (127.0.0.0/8, ::1, ``localhost``).

    Args:
        host: A host name or address.

    Returns:
        True for a loopback address.
    """
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a name: it may resolve to anything


def token_problem(host: str, token_file: str | None) -> str | None:
    """Why ``fleet serve`` must not listen on ``host``, None when it may.

    Args:
        host: The address to bind.
        token_file: ``--http-token`` (None: not given).

    Returns:
        The refusal, or None.
    """
    if token_file is None and not is_loopback(host):
        return (
            f"--http {host}: a non-loopback address needs --http-token FILE (a bearer token "
            "every request must carry); or bind 127.0.0.1"
        )
    return None


def read_token(path: str) -> str:
    """The bearer token in a file (surrounding white space dropped).

    Args:
        path: The file.

    Returns:
        The token.

    Raises:
        ValueError: Unreadable, empty, shorter than 16 characters or with white space inside.
    """
    try:
        token = Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"--http-token {path}: cannot read it: {exc}") from None
    if len(token) < 16 or any(c.isspace() for c in token):
        raise ValueError(
            f"--http-token {path}: the token must be one word of at least 16 characters"
        )
    return token


def bind(host: str, port: int) -> socket.socket:
    """The listening socket.

    Args:
        host: Address.
        port: Port, 0 for any free one.

    Returns:
        The bound, listening socket.

    Raises:
        OSError: The address cannot be bound (in use, not this machine's), with the address.
    """
    try:
        family, *_, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        # Accepted connections inherit it. uvicorn handed a socket leaves Nagle on, and its two
        # writes per answer (head, then body) then waited for the client's delayed ACK: 44 ms
        # per request from httpx instead of 1-5 ms (measured).
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.bind(address)
        sock.listen(128)
    except OSError as exc:
        raise OSError(f"--http {host}:{port}: cannot listen there: {exc.strerror or exc}") from None
    return sock


class HttpServer:
    """uvicorn serving one application on one socket, in a daemon thread."""

    def __init__(self, app: Any, sock: socket.socket) -> None:
        """Prepare (nothing runs before :meth:`start`).

        Args:
            app: The ASGI application.
            sock: The listening socket (:func:`bind`).
        """
        import uvicorn

        self.sock = sock
        config = uvicorn.Config(
            app,
            log_level="warning",
            access_log=False,
            lifespan="off",
            timeout_graceful_shutdown=GRACEFUL_S,
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self._run, name="fleet-http", daemon=True)

    @property
    def url(self) -> str:
        """``http://host:port/`` of the socket."""
        host, port = self.sock.getsockname()[:2]
        return f"http://{f'[{host}]' if ':' in host else host}:{port}/"

    def _run(self) -> None:
        """Serve until :meth:`stop` (the thread's body)."""
        self.server.run(sockets=[self.sock])

    def start(self) -> None:
        """Start serving."""
        self.thread.start()

    def stop(self) -> None:
        """Ask uvicorn to stop (open requests get :data:`GRACEFUL_S` to finish)."""
        self.server.should_exit = True

    def join(self, timeout: float) -> bool:
        """Wait for the thread.

        Args:
            timeout: Bound (s).

        Returns:
            Whether it ended.
        """
        self.thread.join(timeout)
        if not self.thread.is_alive():
            self.sock.close()
        return not self.thread.is_alive()
