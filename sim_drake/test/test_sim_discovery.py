"""The fast-discovery profile and the participant scan of ``sim_drake.discovery``.

The rules are checked on tables; the scan against real Fast DDS participants of a plain rclpy
process on a reserved domain (its ports in ``/proc`` and its pid in the GIDs the graph shows).
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from devkit.testing.dds_peers import IDLE_NODE
from sim_drake.discovery import (
    PROFILE,
    domain_participants,
    metatraffic_ports,
    parse_proc_net_udp,
    pid_of_gid,
    undiscovered,
    use_fast_discovery,
)

PROC_NET_UDP = """\
  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode
  1: 00000000:E3E0 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 4242 2
  2: 0100007F:1F90 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 77 2
  3: garbage
"""


def test_the_profile_is_valid_fast_dds_xml_with_a_short_announcement() -> None:
    """The shipped profile parses and sets a 0.25 s announcement on the default profile."""
    import xml.etree.ElementTree as ET

    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(PROFILE).getroot()
    participant = root.find("p:participant", ns)
    assert participant is not None and participant.get("is_default_profile") == "true"
    period = participant.find(".//p:leaseAnnouncement", ns)
    assert period is not None
    assert period.findtext("p:sec", namespaces=ns) == "0"
    assert period.findtext("p:nanosec", namespaces=ns) == "250000000"


@pytest.mark.parametrize(
    ("environ", "profile_set", "note"),
    [
        ({}, True, None),
        ({"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}, True, None),
        ({"FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE)}, True, None),
        ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}, False, "FASTRTPS_DEFAULT_PROFILES_FILE"),
        ({"FASTDDS_DEFAULT_PROFILES_FILE": "/mine.xml"}, False, "FASTDDS_DEFAULT_PROFILES_FILE"),
        ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, False, "rmw_cyclonedds_cpp"),
    ],
)
def test_the_users_own_settings_are_kept_and_named(
    environ: dict[str, str], profile_set: bool, note: str | None
) -> None:
    """The profile is set unless the user chose a profile or a non-Fast DDS RMW of their own."""
    env = dict(environ)
    said = use_fast_discovery(env)
    if profile_set:
        assert said is None
        assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(PROFILE)
    else:
        assert note is not None and said is not None and note in said
        assert env == environ  # nothing replaced


def test_port_mapping_follows_the_rtps_formula() -> None:
    """Metatraffic unicast port = 7400 + 250 * domain + 10 + 2 * participant id."""
    ports = metatraffic_ports(0)
    assert ports[7410] == 0 and ports[7412] == 1
    assert metatraffic_ports(42)[7400 + 250 * 42 + 10 + 2 * 5] == 5
    assert len(ports) == 120 and max(metatraffic_ports(232)) <= 65535


def test_proc_net_udp_lines_give_inode_and_port() -> None:
    """Each socket line yields its inode and local port; malformed lines are skipped."""
    assert parse_proc_net_udp(PROC_NET_UDP) == {4242: 0xE3E0, 77: 0x1F90}


def test_undiscovered_compares_the_low_16_bits_of_the_pid() -> None:
    """A process counts as seen when an endpoint GID carries its pid's low 16 bits."""
    assert undiscovered({70000, 12}, {70000 & 0xFFFF}) == {12}
    assert undiscovered(set(), set()) == set()
    gid = bytes([1, 15, 0x34, 0x12, 0x39, 0x30, 0, 0, 0, 0, 0, 0, 0, 0, 3, 3])
    assert pid_of_gid(gid) == 0x3039



GRAPH_PIDS = """
import os, rclpy, time
from sim_drake.discovery import pid_of_gid
rclpy.init()
node = rclpy.create_node("discovery_probe")
want = int(os.environ["PEER_PID"]) & 0xFFFF
deadline = time.monotonic() + 10
while time.monotonic() < deadline:
    pids = {pid_of_gid(bytes(i.endpoint_gid)) for i in node.get_publishers_info_by_topic("/rosout")}
    if want in pids:
        print("seen", flush=True)
        break
    time.sleep(0.05)
"""


def test_a_plain_rclpy_process_is_found_by_its_ports_and_its_gids(
    ros_env: dict[str, str], ros_domain_id: int
) -> None:
    """A real participant shows in /proc on its domain only, and its GIDs carry its pid."""
    env = dict(ros_env)
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)  # a process without the repository's settings
    peer = subprocess.Popen(
        [sys.executable, "-c", IDLE_NODE],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert peer.stdout is not None and peer.stdout.readline().strip() == "up"
        deadline = time.monotonic() + 10
        while peer.pid not in domain_participants(ros_domain_id) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert peer.pid in domain_participants(ros_domain_id)
        assert peer.pid not in domain_participants((ros_domain_id + 1) % 233)
        assert peer.pid not in domain_participants(ros_domain_id, exclude=[peer.pid])
        probe_env = {**ros_env, "PEER_PID": str(peer.pid)}
        seen = subprocess.run(
            [sys.executable, "-c", GRAPH_PIDS],
            env=probe_env,
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert seen.stdout.strip() == "seen", seen.stderr[-2000:]
    finally:
        if peer.stdin is not None:
            peer.stdin.close()
        peer.wait(timeout=20)
    assert peer.pid not in domain_participants(ros_domain_id)


def test_env_sh_exports_the_profile_and_names_a_users_own(tmp_path: Path) -> None:
    """``scripts/env.sh`` sets the profile, or keeps the user's with one line saying so."""
    env_sh = Path(__file__).resolve().parents[2] / "scripts" / "env.sh"
    if not env_sh.exists():
        pytest.skip("scripts/env.sh is not beside this package (installed elsewhere)")
    script = f'source "{env_sh}" && echo "[$FASTRTPS_DEFAULT_PROFILES_FILE]"'
    base = {k: v for k, v in os.environ.items() if "PROFILES_FILE" not in k}
    ours = subprocess.run(["bash", "-c", script], env=base, capture_output=True, text=True)
    assert ours.stdout.strip() == f"[{PROFILE}]" and ours.stderr == ""
    mine = tmp_path / "mine.xml"
    theirs = subprocess.run(
        ["bash", "-c", script],
        env={**base, "FASTRTPS_DEFAULT_PROFILES_FILE": str(mine)},
        capture_output=True,
        text=True,
    )
    assert theirs.stdout.strip() == f"[{mine}]"
    assert theirs.stderr.count("\n") == 1 and "is yours" in theirs.stderr
