"""Fallback ROS fixtures for running these tests outside this repository.

In this repository the root ``conftest.py`` provides ``ros_domain_id``, ``ros_env`` and
``ros_context`` (domain ids reserved with file locks). In the course workspace
(``src/gp2/group_gp2/test``, e.g. under ``colcon test``) that file does not exist, so simple
equivalents are defined here; nothing is defined when the root one is present.
"""

import os
import random
from collections.abc import Iterator
from pathlib import Path

import pytest

_ROOT_CONFTEST = Path(__file__).resolve().parents[2] / "conftest.py"

if not _ROOT_CONFTEST.exists():

    @pytest.fixture
    def ros_domain_id() -> Iterator[int]:
        """A random ROS domain id for one test, exported as ``ROS_DOMAIN_ID``.

        Yields:
            The domain id.
        """
        domain_id = random.randrange(100, 200)
        saved = os.environ.get("ROS_DOMAIN_ID")
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        yield domain_id
        if saved is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = saved

    @pytest.fixture
    def ros_env(ros_domain_id: int) -> dict[str, str]:
        """Environment for subprocesses on the test's domain.

        Args:
            ros_domain_id: The test's domain id.

        Returns:
            A copy of ``os.environ`` with the domain set.
        """
        return {**os.environ, "ROS_DOMAIN_ID": str(ros_domain_id), "PYTHONUNBUFFERED": "1"}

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
        yield context
        rclpy.try_shutdown(context=context)
