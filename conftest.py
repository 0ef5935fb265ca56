"""Test isolation shared by every test in the repository.

Each test that touches ROS gets its own ``ROS_DOMAIN_ID``, reserved with an exclusive file lock so
that concurrent pytest runs on the same machine never share a domain, and DDS discovery is limited
to this host. Subprocesses started by a test inherit both through ``ros_env``.
"""

import fcntl
import os
import random
from collections.abc import Iterator
from pathlib import Path

import pytest

# Fast DDS derives its UDP ports from the domain id; ids above 232 overflow the port range.
_MAX_DOMAIN_ID = 232
_LOCK_DIR = Path(os.environ.get("TMPDIR", "/tmp")) / "gp2_ros_domain_locks"


def _reserve_domain_id() -> tuple[int, int]:
    """Find a domain id no other process holds and lock it.

    Returns:
        The domain id and the open file descriptor that holds its lock.

    Raises:
        RuntimeError: When every domain id is taken.
    """
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    start = random.randrange(1, _MAX_DOMAIN_ID)
    for offset in range(_MAX_DOMAIN_ID):
        domain_id = 1 + (start + offset) % _MAX_DOMAIN_ID
        fd = os.open(_LOCK_DIR / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return domain_id, fd
    raise RuntimeError("no free ROS_DOMAIN_ID between 1 and 232")


@pytest.fixture(autouse=True, scope="session")
def _localhost_discovery() -> Iterator[None]:
    """Restrict DDS discovery to this host for the whole session.

    Yields:
        Nothing; the environment is restored afterwards.
    """
    saved = {k: os.environ.get(k) for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY")}
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    # The Jazzy replacement above supersedes this deprecated variable; leaving both set warns.
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    yield
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


@pytest.fixture
def ros_domain_id() -> Iterator[int]:
    """Reserve a ROS domain id for one test and export it as ``ROS_DOMAIN_ID``.

    Yields:
        The reserved domain id.
    """
    domain_id, fd = _reserve_domain_id()
    saved = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    try:
        yield domain_id
    finally:
        if saved is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = saved
        os.close(fd)


@pytest.fixture
def ros_env(ros_domain_id: int) -> dict[str, str]:
    """Environment for subprocesses that must join the test's ROS domain.

    Args:
        ros_domain_id: The test's reserved domain id.

    Returns:
        A copy of ``os.environ`` with the domain and discovery settings of this test.
    """
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def ros_context(ros_domain_id: int) -> Iterator[object]:
    """An initialised rclpy context on the test's own domain, shut down afterwards.

    Args:
        ros_domain_id: The test's reserved domain id.

    Yields:
        The ``rclpy.context.Context``.
    """
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
