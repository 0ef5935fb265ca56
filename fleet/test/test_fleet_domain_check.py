"""The domain check of ``fleet run`` / ``fleet serve`` against real participants (DDS, no mock).

A foreign ``/clock`` publisher in a plain rclpy process, without the repository's
fast-discovery profile, announces itself only every 3 s (Fast DDS's default). The check knows
from ``/proc`` that the process holds a participant on the domain and keeps looking until the
graph shows it, so it is refused every time, whenever it started before the check.
"""

import random
import subprocess
import sys
import time

import rclpy
from rclpy.context import Context

from devkit.testing.dds_peers import FOREIGN_SIM
from fleet.ros.domain import look_at_domain
from sim_drake.discovery import domain_participants


def _look(env_domain: int) -> tuple[list[str], list[str]]:
    """Run the check of a run that starts its own sim and servers, in a fresh context."""
    context = Context()
    rclpy.init(context=context, domain_id=env_domain)
    try:
        return look_at_domain(
            context, own_sim=True, own_servers=True, namespaces=["/"], runner_lock_free=True
        )
    finally:
        rclpy.try_shutdown(context=context)


def test_empty_domain_goes(ros_domain_id: int) -> None:
    """Nobody on the domain: no conflict, nothing silent."""
    assert domain_participants(ros_domain_id) == set()
    assert _look(ros_domain_id) == ([], [])


def test_a_plain_foreign_sim_is_refused_whenever_it_started(
    ros_env: dict[str, str], ros_domain_id: int
) -> None:
    """A /clock publisher without the profile is a conflict, 3 times at random start offsets."""
    env = {k: v for k, v in ros_env.items() if "PROFILES_FILE" not in k}
    rng = random.Random(19)
    for _ in range(3):
        foreign = subprocess.Popen(
            [sys.executable, "-c", FOREIGN_SIM], env=env, stdout=subprocess.PIPE, text=True
        )
        try:
            assert foreign.stdout is not None and foreign.stdout.readline().strip() == "up"
            time.sleep(rng.uniform(0.0, 3.0))  # the check starts at a random announcement phase
            conflicts, silent = _look(ros_domain_id)
            assert conflicts == ["/clock publisher /foreign_sim"], (conflicts, silent)
        finally:
            foreign.terminate()
            foreign.wait(timeout=20)
