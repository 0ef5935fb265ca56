"""Test isolation shared by every test in the repository.

Each test that touches ROS gets its own ``ROS_DOMAIN_ID``, reserved with an exclusive file lock
(``sim_drake.domain``, shared with the scripts and benchmarks) so that concurrent pytest runs on the
same machine never share a domain, and DDS discovery is limited to this host.
Subprocesses started by a test inherit both through ``ros_env``.
"""

import gc
import os
import signal
from collections.abc import Iterator

import pytest

# pytest's importlib import mode (pyproject.toml) names a test module after its path from this
# folder: group_gp2/test/test_gp2_client.py becomes group_gp2.test.test_gp2_client. A parent name
# that is not imported yet is then imported from this folder, as a namespace package of the bare
# folder group_gp2/, which hides the installed package of the same name for the whole session.
# Importing the installed packages first makes pytest hang the test modules below them instead.
import devkit  # noqa: F401
import fleet  # noqa: F401
import group_gp2  # noqa: F401
import group_gp2_interfaces  # noqa: F401
import sim_drake  # noqa: F401
from sim_drake.discovery import use_fast_discovery

# The one domain-lock mechanism of the repository (scripts and benchmarks use it too).
from sim_drake.domain import reserve_domain_id as _reserve_domain_id

# Every process of the suite (this one and the children, which inherit the environment) uses the
# repository's fast-discovery profile unless the user chose their own (sim_drake.discovery).
_DISCOVERY_NOTE = use_fast_discovery(os.environ)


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


@pytest.fixture(autouse=True)
def _signal_handlers() -> Iterator[None]:
    """Give every test the SIGINT and SIGTERM handlers it started with, whatever the last did.

    An in-process CLI that leaves a signal ignored on its way out (right for a process that is
    exiting) would otherwise leave it ignored for every later test of the worker, and for their
    children, which inherit an ignored signal.

    Yields:
        Nothing; the handlers are restored afterwards.
    """
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in saved.items():
        if signal.getsignal(sig) is not handler and handler is not None:
            signal.signal(sig, handler)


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
        # Nodes a test did not destroy keep the DDS participant of the test's domain in the graph
        # until they are collected; the domain must be empty before its lock is released.
        gc.collect()


def pytest_report_header() -> str:
    """Say which DDS discovery settings the suite runs with.

    Returns:
        One header line.
    """
    profile = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")
    return f"discovery: {_DISCOVERY_NOTE or 'fast-discovery profile ' + profile}"


# Modules whose tests take 10 s to 2 min each (a sim, several processes, a colcon build): run
# first, so that under pytest-xdist (`make test`) the long tests overlap each other and the many
# short ones fill the gaps at the end, instead of one long test running alone at the end.
SLOW_FIRST = (
    "group_gp2/test/test_gp2_package.py",
    "tests/",
    "group_gp2/test/test_gp2_mission_sim.py",
    "fleet/test/test_fleet_recording.py",
    "fleet/test/test_fleet_runner.py",
    "group_gp2/test/test_gp2_sim_pause.py",
    "sim_drake/test/test_sim_signals.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Put the slow modules first (stable: the order within each group is kept).

    Args:
        items: The collected tests, reordered in place.
    """

    def rank(item: pytest.Item) -> int:
        """Index of the first slow prefix the test's path starts with; the rest come last."""
        path = item.nodeid.split("::", 1)[0]
        return next((i for i, p in enumerate(SLOW_FIRST) if path.startswith(p)), len(SLOW_FIRST))

    items.sort(key=rank)
