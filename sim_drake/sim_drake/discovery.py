"""DDS discovery on this host: the fast-discovery profile and who holds a participant on a domain.

Standard library only (no ROS import), so every entry point can call it before ``rclpy.init``.

**The profile** (``fastdds_discovery.xml`` beside this file): Fast DDS participants announce
themselves every 0.25 s instead of every 3 s. Fast DDS 2.14 sends a new participant's first
announcement before it registers its receivers (``RTPSParticipantImpl::enable``), so the
immediate reply of a participant that already runs is sometimes lost, and the two meet only at
the old participant's next periodic announcement: measured here, a new process saw an idle one
after 0.1-0.4 s or after 2.1-3.3 s, about half of the time each, whatever the new process's own
settings. The fix must therefore be on every process, which is why each entry point of the
repository calls :func:`use_fast_discovery` (``scripts/env.sh`` does the same for a shell).

**Participants on a domain** (:func:`domain_participants`): a Fast DDS participant binds the RTPS
metatraffic unicast port ``7400 + 250 * domain + 10 + 2 * participant_id`` (RTPS 2.x, 9.6.1.1),
and its GUID prefix carries the low 16 bits of its process id (Fast DDS ``GuidUtils``). So the
processes that hold a participant on a domain of this host are known from ``/proc`` at once,
and a graph look can tell when it has discovered every one of them (see
:func:`undiscovered`), instead of waiting a fixed time for a process that may announce itself
only every 3 s.
"""

from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Iterable, MutableMapping
from pathlib import Path

PROFILE = Path(__file__).resolve().with_name("fastdds_discovery.xml")
"""The Fast DDS XML profile of the repository (participant announcement period 0.25 s)."""

PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
"""The variables Fast DDS reads a default XML profile from (2.x and 3.x names)."""

FASTDDS_RMWS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")
"""RMW implementations that use Fast DDS, and so the profile."""

PORT_BASE = 7400
"""RTPS port base (PB)."""
DOMAIN_GAIN = 250
"""RTPS domain id gain (DG)."""
PARTICIPANT_GAIN = 2
"""RTPS participant id gain (PG)."""
METATRAFFIC_UNICAST_OFFSET = 10
"""RTPS offset d1 of the metatraffic unicast port."""
MAX_PARTICIPANTS = 120
"""Participant ids that fit in one domain's 250 ports."""


def use_fast_discovery(environ: MutableMapping[str, str]) -> str | None:
    """Point Fast DDS at the repository's profile, unless the user chose settings of their own.

    Args:
        environ: The environment to change (``os.environ`` for this process and its children,
            or a child's environment).

    Returns:
        None when the profile is set (or was set already); otherwise one line saying which of
        the user's settings is kept instead.
    """
    for name in PROFILE_VARIABLES:
        value = environ.get(name)
        if value and Path(value).resolve() != PROFILE:
            return f"{name}={value} is yours: the repository's fast-discovery profile is not used"
    rmw = environ.get("RMW_IMPLEMENTATION", "")
    if rmw and rmw not in FASTDDS_RMWS:
        return f"RMW_IMPLEMENTATION={rmw}: the fast-discovery profile (Fast DDS) does not apply"
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    return None


def metatraffic_ports(domain: int) -> dict[int, int]:
    """Metatraffic unicast ports of a domain's participants.

    Args:
        domain: ROS domain id (0-232 on Linux).

    Returns:
        ``{port: participant_id}`` for every participant id a domain has room for (ports above
        65535 do not exist: domain 232 has fewer).
    """
    first = PORT_BASE + DOMAIN_GAIN * domain + METATRAFFIC_UNICAST_OFFSET
    ports = (first + PARTICIPANT_GAIN * i for i in range(MAX_PARTICIPANTS))
    return {port: i for i, port in enumerate(ports) if port <= 65535}


def parse_proc_net_udp(text: str) -> dict[int, int]:
    """Read the bound local ports and socket inodes of ``/proc/net/udp`` or ``udp6``.

    Args:
        text: The file's content.

    Returns:
        ``{inode: local port}``.
    """
    sockets: dict[int, int] = {}
    for line in text.splitlines()[1:]:
        fields = line.split()
        if len(fields) < 10:
            continue
        _, _, port_hex = fields[1].rpartition(":")
        try:
            sockets[int(fields[9])] = int(port_hex, 16)
        except ValueError:
            continue
    return sockets


def _socket_owners(inodes: Iterable[int]) -> dict[int, int]:
    """Find the processes that hold the given socket inodes (those this user may inspect).

    Returns:
        ``{inode: pid}``.
    """
    wanted = {f"socket:[{inode}]": inode for inode in inodes}
    owners: dict[int, int] = {}
    if not wanted:
        return owners
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            fds = os.scandir(f"/proc/{entry.name}/fd")
        except OSError:
            continue
        with fds:
            for fd in fds:
                try:
                    inode = wanted.get(os.readlink(fd.path))
                except OSError:
                    continue
                if inode is not None:
                    owners[inode] = int(entry.name)
    return owners


def domain_participants(domain: int, exclude: Iterable[int] = ()) -> set[int]:
    """Processes of this host (and network namespace) that hold a participant on a domain.

    Args:
        domain: ROS domain id.
        exclude: Process ids to leave out (this process).

    Returns:
        Their process ids; empty where ``/proc`` cannot be read.
    """
    ports = metatraffic_ports(domain)
    sockets: dict[int, int] = {}
    for name in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            sockets.update(parse_proc_net_udp(Path(name).read_text()))
        except OSError:
            continue
    # A participant binds its metatraffic port P and its user-data port P + 1 (RTPS d1, d3);
    # a lone port in the range is one of the ephemeral ports the kernel hands to senders.
    wanted = {i: p for i, p in sockets.items() if p in ports or p - 1 in ports}
    held: dict[int, set[int]] = {}
    for inode, pid in _socket_owners(wanted).items():
        held.setdefault(pid, set()).add(wanted[inode])
    skip = set(exclude)
    return {
        pid
        for pid, bound in held.items()
        if pid not in skip and any(p in ports and p + 1 in bound for p in bound)
    }


def pid_of_gid(gid: bytes) -> int:
    """The low 16 bits of the process id in a Fast DDS endpoint GID (its GUID prefix).

    Args:
        gid: An rmw GID: the 16-byte RTPS GUID, zero-padded.

    Returns:
        ``pid & 0xFFFF`` of the process that created the endpoint.
    """
    return gid[4] | (gid[5] << 8)


def undiscovered(present: Iterable[int], seen_pids16: Iterable[int]) -> set[int]:
    """The processes holding a participant that the graph has not shown yet.

    Args:
        present: Process ids from :func:`domain_participants`.
        seen_pids16: ``pid & 0xFFFF`` of the endpoints the graph shows (:func:`pid_of_gid`).

    Returns:
        The process ids of ``present`` none of whose endpoints has been seen.
    """
    seen = set(seen_pids16)
    return {pid for pid in present if pid & 0xFFFF not in seen}


def _shell_lines() -> int:
    """``scripts/env.sh``'s use of :func:`use_fast_discovery`: one rule for shells and processes.

    Writes the ``export`` line for the shell to evaluate, or the note on stderr.

    Returns:
        0.
    """
    env = dict(os.environ)
    note = use_fast_discovery(env)
    if note:
        sys.stderr.write(f"scripts/env.sh: {note}\n")
    else:
        profile = shlex.quote(env["FASTRTPS_DEFAULT_PROFILES_FILE"])
        sys.stdout.write(f"export FASTRTPS_DEFAULT_PROFILES_FILE={profile}\n")
    return 0


if __name__ == "__main__":
    sys.exit(_shell_lines())
