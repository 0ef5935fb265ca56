"""Robots on another machine: `fleet run --no-sim` against servers and a sim in another network.

Two network namespaces stand for two hosts: ``robots`` runs the Drake sim and the GP2 servers,
``dispatch`` runs `fleet run --no-sim --no-servers`; they share nothing but a veth pair on one
/24 subnet (each has only its loopback and its end of the link). Discovery is
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` and the only DDS transport is UDPv4
(``FASTDDS_BUILTIN_TRANSPORTS``): the namespaces still share ``/dev/shm``, which two machines do
not, so Fast DDS's shared-memory transport must not carry what the test means to send over the
link. Needs root (``ip netns``); skips with the reason where that is not permitted.
"""

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from devkit.testing.fleet_system_probe import log_tail, write_mission
from fleet.core.mission import load_mission
from fleet.core.report import load_report
from fleet.ros.bringup import Bringup
from sim_drake import processes

SUBNET = "10.213.7"  # /24 of the link; each namespace has its own routes, so no clash
ROBOTS = [
    {"name": "robot1", "namespace": "/robot1", "start": {"x": -1.0, "y": 0.0, "yaw": 0.0}},
    {"name": "robot2", "namespace": "/robot2", "start": {"x": 1.0, "y": 0.0, "yaw": 0.0}},
]
GOALS = {
    "robot1": [{"x": -1.0, "y": 1.0, "final_heading": 1.5708}],
    "robot2": [{"x": 2.0, "y": -0.5, "final_heading": 0.0}],
}


@dataclass(frozen=True)
class Hosts:
    """Two network namespaces joined by a veth pair.

    Attributes:
        robots: Namespace of the sim and the servers.
        dispatch: Namespace of the dispatcher.
        dispatch_link: The dispatcher's end of the veth pair (inside ``dispatch``).
    """

    robots: str
    dispatch: str
    dispatch_link: str


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    """Run ``ip ARGS`` (bounded); raises CalledProcessError with its stderr on failure."""
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10, check=True)


def _namespaces() -> list[str]:
    """Names in ``ip netns list``."""
    return [line.split()[0] for line in _ip("netns", "list").stdout.splitlines() if line.strip()]


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    """Two namespaces named after this process, linked, deleted afterwards (checked).

    Yields:
        The namespaces; the test is skipped when ``ip netns add`` is not permitted here.
    """
    pid = os.getpid()
    probe = f"fleetprobe{pid}"
    try:
        _ip("netns", "add", probe)
    except (OSError, subprocess.SubprocessError) as exc:
        why = getattr(exc, "stderr", "") or str(exc)
        pytest.skip(f"ip netns not permitted here: {why.strip()}")
    _ip("netns", "delete", probe)
    robots, dispatch = f"fleetr{pid}", f"fleetd{pid}"
    link_r, link_d = f"flr{pid}", f"fld{pid}"  # interface names: at most 15 characters
    made: list[str] = []
    try:
        for ns in (robots, dispatch):
            _ip("netns", "add", ns)
            made.append(ns)
        _ip("link", "add", link_r, "type", "veth", "peer", "name", link_d)
        for ns, link, host in ((robots, link_r, 1), (dispatch, link_d, 2)):
            _ip("link", "set", link, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{SUBNET}.{host}/24", "dev", link)
            _ip("-n", ns, "link", "set", link, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
        yield Hosts(robots=robots, dispatch=dispatch, dispatch_link=link_d)
    finally:
        for ns in made:  # deleting a namespace deletes its end of the veth pair, and so the pair
            subprocess.run(["ip", "netns", "delete", ns], capture_output=True, timeout=10)
        subprocess.run(["ip", "link", "delete", link_r], capture_output=True, timeout=10)
        left = [ns for ns in _namespaces() if ns in (probe, robots, dispatch)]
        assert not left, f"network namespaces left behind: {left}"


class _RemoteBringup(Bringup):
    """The fleet's sim and servers, started inside another network namespace."""

    def __init__(self, netns: str, out_dir: Path, env: dict[str, str]) -> None:
        """Children of this bring-up run under ``ip netns exec NETNS`` (same pid, env, files)."""
        super().__init__(out_dir, env)
        self.netns = netns

    def _spawn(self, label: str, cmd: list[str]) -> subprocess.Popen[bytes]:
        """Start one child in the namespace (``ip netns exec`` execs the command in place)."""
        return super()._spawn(label, ["ip", "netns", "exec", self.netns, *cmd])


def _rx_bytes(netns: str, link: str) -> int:
    """Bytes received on ``link`` in ``netns`` (``ip -s -j link show``)."""
    info = json.loads(_ip("-n", netns, "-s", "-j", "link", "show", link).stdout)
    return int(info[0]["stats64"]["rx"]["bytes"])


def test_fleet_run_dispatches_to_servers_and_sim_on_another_host(
    hosts: Hosts, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Sim + servers in one namespace, `fleet run --no-sim` in the other: every goal reached."""
    env = dict(ros_env)
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    mission_path = write_mission(tmp_path / "remote.yaml", ROBOTS, GOALS, timeout=60.0)
    mission = load_mission(mission_path)
    out = tmp_path / "out"
    before = _rx_bytes(hosts.dispatch, hosts.dispatch_link)
    with _RemoteBringup(hosts.robots, tmp_path / "robots", env) as remote:
        remote.start_sim(mission, 2.0)
        remote.start_servers([r.namespace for r in mission.robots])
        cmd = [
            "ip", "netns", "exec", hosts.dispatch, sys.executable, "-m", "fleet.cli", "run",
            str(mission_path), "--no-sim", "--no-servers", "--use-sim-time", "--out", str(out),
            "--no-view", "--timeout", "150",
        ]  # fmt: skip
        log = tmp_path / "dispatch.log"
        runner = processes.start(cmd, log, env)
        try:
            code = runner.wait(200)
        finally:
            processes.stop([runner], 5.0)
        logs = "\n".join(
            [log_tail(log)] + [log_tail(tmp_path / "robots" / f"{k}.log") for k in remote.procs]
        )
        assert code == 0, logs
        assert not remote.dead(), logs
    report = load_report(out / "report.json")
    assert report.state == "succeeded", logs
    assert [g.robot for g in report.goals] == ["robot1", "robot2"]
    assert all(g.success and g.outcome == "succeeded" for g in report.goals), report.goals
    # What the dispatcher saw came over the link (feedback, status, /clock): tens of kB at least.
    assert _rx_bytes(hosts.dispatch, hosts.dispatch_link) - before > 20_000
