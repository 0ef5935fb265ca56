"""ROS domain ids reserved with file locks: one mechanism for the tests, the scripts and benchmarks.

Every process that picks a ``ROS_DOMAIN_ID`` for itself (the root ``conftest.py`` fixtures,
``scripts/gp2_*.py``, ``benchmarks/*.py``) takes it from :func:`reserve_domain_id`, which holds an
exclusive ``flock`` on ``$TMPDIR/gp2_ros_domain_locks/<id>.lock`` for as long as the returned file
descriptor is open. Two such processes on one machine therefore never share a domain, and a lock
dies with its process, so a crash never leaks a domain. Pure standard library, no ROS import.

The module lives in ``sim_drake`` (not in the GP2 submission) so that the graded packages carry no
repository tooling.
"""

from __future__ import annotations

import fcntl
import os
import random
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

MAX_DOMAIN_ID = 232
"""Largest usable id: Fast DDS derives its UDP ports from the domain id; above 232 they overflow."""

RECENT = 600.0
"""Seconds after a reservation during which another process prefers other ids. A process killed
by a test (SIGKILL) leaves its participants in the domain's DDS graph until their lease ends,
and one the machine starves can linger longer: a test that got the id next (seen once in a CI
run, minutes later) found a "foreign" fleet there and refused to start. Each reservation touches
its lock file; ids touched within this time are taken only when no other id is free."""

_used: set[int] = set()
"""Ids this process reserved before. A participant that a test leaked (a node it never destroyed)
stays in the DDS graph of its domain until it is garbage-collected, so a later reservation in the
same process takes a fresh id while there is one."""


def lock_dir() -> Path:
    """The folder that holds the lock files (``$TMPDIR`` or ``/tmp``).

    Returns:
        ``<tmp>/gp2_ros_domain_locks``.
    """
    return Path(os.environ.get("TMPDIR", "/tmp")) / "gp2_ros_domain_locks"


def reserve_domain_id() -> tuple[int, int]:
    """Find a domain id between 1 and :data:`MAX_DOMAIN_ID` that no other process holds; lock it.

    Returns:
        The domain id and the open file descriptor that holds its lock (close it to release).

    Raises:
        RuntimeError: When every domain id is taken.
    """
    folder = lock_dir()
    folder.mkdir(parents=True, exist_ok=True)
    start = random.randrange(1, MAX_DOMAIN_ID)
    ids = [1 + (start + offset) % MAX_DOMAIN_ID for offset in range(MAX_DOMAIN_ID)]
    since = time.time() - RECENT

    def recently_reserved(domain_id: int) -> bool:
        """Whether any process reserved ``domain_id`` within the last ``RECENT`` seconds."""
        try:
            return (folder / f"{domain_id}.lock").stat().st_mtime > since
        except FileNotFoundError:
            return False

    # Stable sort: ids this process never held first, then ids nobody held recently.
    for domain_id in sorted(ids, key=lambda i: (i in _used, recently_reserved(i))):
        path = folder / f"{domain_id}.lock"
        fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        os.utime(path)
        _used.add(domain_id)
        return domain_id, fd
    raise RuntimeError(f"no free ROS_DOMAIN_ID between 1 and {MAX_DOMAIN_ID} (locks in {folder})")


@contextmanager
def reserved_domain_id() -> Iterator[int]:
    """Hold a reserved domain id for the duration of a ``with`` block.

    Yields:
        The domain id; its lock is released when the block ends.
    """
    domain_id, fd = reserve_domain_id()
    try:
        yield domain_id
    finally:
        os.close(fd)
