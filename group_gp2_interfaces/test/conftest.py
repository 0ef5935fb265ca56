"""Fallback ROS fixtures for running these tests outside this repository.

In this repository the root ``conftest.py`` provides ``ros_domain_id``, ``ros_env`` and
``ros_context`` (domain ids reserved with file locks). In the course workspace
(``src/gp2/<package>/test``, e.g. under ``colcon test`` or ``pytest``) that file does not exist, so
equivalents are defined here: a domain id locked with ``flock`` (unique among the tests running on
the machine at the same time), localhost-only discovery. Nothing is defined when the root one is
present. ``group_gp2/test/conftest.py`` and ``group_gp2_interfaces/test/conftest.py`` are the same
file, so each package's tests run on their own.

The tests import their helper module (``gp2_test_utils``) from this folder. pytest's default import
mode puts a test's folder on ``sys.path``; this repository runs pytest with
``--import-mode=importlib``, which does not, so this file does it in every mode.
"""

import fcntl
import gc
import os
import random
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

_HERE = Path(__file__).resolve().parent
if str(_HERE) not in sys.path:
    sys.path.insert(0, str(_HERE))

_ROOT_CONFTEST = _HERE.parents[1] / "conftest.py"

if not _ROOT_CONFTEST.exists():
    # Fast DDS derives its UDP ports from the domain id; ids above 232 overflow the port range.
    _MAX_DOMAIN_ID = 232
    _USED: set[int] = set()

    def _reserve_domain_id() -> tuple[int, int]:
        """Lock a domain id that no other test process holds.

        Returns:
            The domain id and the file descriptor that holds its lock.

        Raises:
            RuntimeError: When every id is taken.
        """
        folder = Path(os.environ.get("TMPDIR", "/tmp")) / "gp2_ros_domain_locks"
        folder.mkdir(parents=True, exist_ok=True)
        start = random.randrange(1, _MAX_DOMAIN_ID)
        ids = [1 + (start + offset) % _MAX_DOMAIN_ID for offset in range(_MAX_DOMAIN_ID)]
        # Fresh ids first: a node a test leaked keeps its domain's graph busy until collected.
        for domain_id in sorted(ids, key=lambda i: i in _USED):
            fd = os.open(folder / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            _USED.add(domain_id)
            return domain_id, fd
        raise RuntimeError(f"no free ROS_DOMAIN_ID between 1 and {_MAX_DOMAIN_ID}")

    @pytest.fixture
    def ros_domain_id() -> Iterator[int]:
        """A locked ROS domain id for one test, exported as ``ROS_DOMAIN_ID``.

        Yields:
            The domain id.
        """
        domain_id, fd = _reserve_domain_id()
        saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        try:
            yield domain_id
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value
            os.close(fd)

    @pytest.fixture
    def ros_env(ros_domain_id: int) -> dict[str, str]:
        """Environment for subprocesses on the test's domain.

        Args:
            ros_domain_id: The test's domain id.

        Returns:
            A copy of ``os.environ`` with the domain and localhost discovery set.
        """
        env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain_id), "PYTHONUNBUFFERED": "1"}
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env.pop("ROS_LOCALHOST_ONLY", None)
        return env

    @pytest.fixture
    def ros_context(ros_domain_id: int) -> Iterator[object]:
        """An initialised rclpy context on the test's domain.

        Args:
            ros_domain_id: The test's domain id.

        Yields:
            The context; shut down afterwards.
        """
        import rclpy
        from rclpy.context import Context

        context = Context()
        rclpy.init(context=context, domain_id=ros_domain_id)
        try:
            yield context
        finally:
            rclpy.try_shutdown(context=context)
            # Nodes a test did not destroy keep the participant in the graph until collected.
            gc.collect()
