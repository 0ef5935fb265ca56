"""One fleet per ROS domain: the per-host domain lock and the graph check of ``fleet run``.

Two fleets on one domain drive each other's robots (both sims publish ``/clock``, each runner finds
the other's servers). Before starting anything ``fleet run`` / ``fleet runner``

1. take this host's lock of the domain (:func:`lock_domain`, an ``flock`` the kernel releases when
   the process dies, so two runs started at the same moment cannot both pass), and
2. look at the DDS graph for a bounded time (:func:`look_at_domain`) for a ``/clock`` publisher,
   a ``fleet_runner`` node and ``navigate_to_goal`` servers, probing each (a parameter or
   ``get_result`` request, answered at once by a live process). The decision is
   :func:`fleet.core.rules.domain_conflicts`.

With localhost-only discovery the look ends as soon as the graph has shown every process that
holds a participant on the domain (:func:`sim_drake.discovery.domain_participants`, read from
``/proc``): ``MIN_LOOK_S`` on an empty domain or one whose processes use the repository's
fast-discovery profile, up to one Fast DDS default announcement period (3 s) for a process that
does not, which is never missed because it is known to be there. Beyond localhost the processes
of other hosts cannot be known, and the check looks for ``DISCOVERY_S``.
"""

from __future__ import annotations

import fcntl
import json
import os
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fleet.core.rules import DomainView, GraphNode, domain_conflicts, shared_own_names
from sim_drake.discovery import domain_participants, pid_of_gid, undiscovered

#: Seconds a domain check looks at the graph when it cannot tell which processes are on the
#: domain (discovery beyond localhost), and at most while one it knows of is still undiscovered.
#: A new Fast DDS participant sees an existing one either at once or only at that one's next
#: periodic announcement (sim_drake.discovery: Fast DDS's default period is 3 s, the repository's
#: profile 0.25 s): one default period plus margin for a loaded machine.
DISCOVERY_S = 5.0
#: Seconds every check looks at least, on localhost too: a process that started just before this
#: one may not have bound its participant yet when the check begins.
MIN_LOOK_S = 1.0
#: Seconds the graph must have shown every process on the domain before the check decides: the
#: rest of a process's endpoints arrive just after the first.
SETTLE_S = 0.3
#: Seconds an entity just seen may take to answer its probe before it counts as silent.
ANSWER_S = 1.0
#: Seconds a check waits for silent entities to leave the graph (or answer): Fast DDS drops a
#: participant 20 s after the last announcement of a process that died.
STALE_WAIT_S = 25.0
_STATUS_SUFFIX = "/navigate_to_goal/_action/status"


def domain_id() -> int:
    """The ROS domain id this process will use.

    Returns:
        ``ROS_DOMAIN_ID`` as an int (0 when unset or empty).
    """
    return int(os.environ.get("ROS_DOMAIN_ID", "") or 0)


def _lock_path(domain: int) -> Path:
    """Path of a domain's lock file.

    Returns:
        The file (its folder is created).
    """
    folder = Path(tempfile.gettempdir()) / "fleet-domain-locks"
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"{domain}.lock"


@dataclass
class DomainLock:
    """This host's lock of one ROS domain, held by a running fleet process.

    Attributes:
        domain: Domain id.
        fd: Open descriptor holding the lock (-1 when not held).
        holder: What the lock file says about the process holding it, when refused.
        previous: What it said about the last holder, when taken (a process that died).
    """

    domain: int
    fd: int = -1
    holder: dict[str, Any] = field(default_factory=dict)
    previous: dict[str, Any] = field(default_factory=dict)

    @property
    def held(self) -> bool:
        """Whether this process holds the lock.

        Returns:
            True when held.
        """
        return self.fd >= 0

    def release(self) -> None:
        """Release the lock (also done by the kernel when the process dies)."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def _read(fd: int) -> dict[str, Any]:
    """Read a lock file's JSON content (``{}`` when it is empty, unreadable or not JSON)."""
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        return json.loads(os.read(fd, 4096).decode() or "{}")
    except (OSError, ValueError):
        return {}


def lock_domain(domain: int, info: dict[str, Any]) -> DomainLock:
    """Take this host's lock of a domain without blocking.

    Args:
        domain: Domain id.
        info: What to record for others (pid, mission...).

    Returns:
        The lock; ``held`` is False when another live process holds it (see ``holder``).
    """
    fd = os.open(_lock_path(domain), os.O_CREAT | os.O_RDWR, 0o666)
    lock = DomainLock(domain)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.holder = _read(fd)
        os.close(fd)
        return lock
    lock.previous = _read(fd)
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, json.dumps({**info, "pid": os.getpid(), "since": time.time()}).encode())
    lock.fd = fd
    return lock


def free_domain(current: int, start: int = 100) -> int:
    """A domain id no fleet of this host holds, to suggest in a refusal.

    Args:
        current: The busy domain.
        start: Where to start looking (low ids are the usual defaults of other tools).

    Returns:
        A domain id in 1..232 whose lock is free (``current + 1`` if all are taken).
    """
    for offset in range(232):
        candidate = 1 + (start - 1 + offset) % 232
        if candidate == current:
            continue
        fd = os.open(_lock_path(candidate), os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            continue
        finally:
            os.close(fd)
        return candidate
    return current + 1


class _Prober:
    """Probes entities on the graph and remembers which answered."""

    def __init__(self, node: Any) -> None:
        """Keep the node.

        Args:
            node: The checking node.
        """
        self.node = node
        self.clients: dict[str, Any] = {}
        self.answered: set[str] = set()
        self.sent: dict[str, float] = {}
        self.first_seen: dict[str, float] = {}

    def all_had_time(self, now: float) -> bool:
        """Tell whether every entity seen so far has had ``ANSWER_S`` to answer its probe.

        Args:
            now: ``time.monotonic()``.

        Returns:
            True when none was first seen less than ``ANSWER_S`` ago.
        """
        return all(
            key in self.answered or now - seen >= ANSWER_S
            for key, seen in self.first_seen.items()
        )

    def probe(self, key: str, srv_type: Any, service: str, request: Any) -> bool:
        """Send (again every 0.5 s) a request to an entity's service.

        Args:
            key: Entity key.
            srv_type: Service type.
            service: Service name.
            request: Request.

        Returns:
            Whether the entity answered so far.
        """
        if key in self.answered:
            return True
        now = time.monotonic()
        client = self.clients.get(key)
        if client is None:
            client = self.clients[key] = self.node.create_client(srv_type, service)
            self.first_seen[key] = now
        if client.service_is_ready() and now - self.sent.get(key, -1e9) > 0.5:
            self.sent[key] = now
            future = client.call_async(request)
            future.add_done_callback(lambda f: f.exception() or self.answered.add(key))
        return False


def look_at_domain(
    context: Any,
    *,
    own_sim: bool,
    own_servers: bool,
    namespaces: list[str],
    runner_lock_free: bool,
    discovery: float = DISCOVERY_S,
    stale_wait: float = STALE_WAIT_S,
    deadline: float | None = None,
    on_wait: Any = None,
) -> tuple[list[str], list[str]]:
    """Look at the domain's graph until the decision is clear (bounded).

    Returns at once on a live conflict. Otherwise, when nothing conflicting is seen: with
    localhost-only discovery once the graph has shown every process holding a participant on
    the domain for ``SETTLE_S`` (after ``MIN_LOOK_S`` at least, ``discovery`` at most), beyond
    localhost after ``discovery`` seconds; when silent entities have left the graph; at the
    latest after ``discovery + stale_wait`` seconds (or at ``deadline``).

    Args:
        context: An initialised rclpy context on the domain.
        own_sim: The run starts its sim.
        own_servers: The run starts its servers.
        namespaces: The mission's namespaces.
        runner_lock_free: See :func:`fleet.core.rules.domain_conflicts`.
        discovery: Minimum look (s).
        stale_wait: Extra wait for silent entities (s).
        deadline: Monotonic bound (the run's ``--timeout``), None for none.
        on_wait: Called once with the silent entities when the check starts waiting for them.

    Returns:
        ``(conflicts, silent)`` as in :func:`fleet.core.rules.domain_conflicts`; both empty: go.
    """
    import rclpy
    from rcl_interfaces.srv import GetParameters
    from rclpy.executors import SingleThreadedExecutor

    from group_gp2_interfaces.action import NavigateToGoal

    started = time.monotonic()
    end = started + discovery + stale_wait
    # Which processes are on the domain can be known on localhost only (sim_drake.discovery).
    localhost = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").upper() == "LOCALHOST"
    domain = context.get_domain_id()
    present: set[int] = set()
    next_scan = started
    complete_since: float | None = None
    if deadline is not None:
        end = min(end, deadline)
    node = rclpy.create_node(
        f"fleet_domain_check_{os.getpid()}", context=context, start_parameter_services=False
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    prober = _Prober(node)
    me = node.get_fully_qualified_name()
    conflicts: list[str] = []
    silent: list[str] = []
    told = False
    try:
        while True:
            executor.spin_once(timeout_sec=0.05)
            view = DomainView()
            for info in node.get_publishers_info_by_topic("/clock"):
                name = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                if name == me:
                    continue
                ok = prober.probe(
                    name, GetParameters, f"{name}/get_parameters", GetParameters.Request()
                )
                view.clock_publishers.append(GraphNode(name, ok))
            for name, ns in node.get_node_names_and_namespaces():
                if name == "fleet_runner":
                    fqn = f"{ns.rstrip('/')}/{name}"
                    ok = prober.probe(
                        fqn, GetParameters, f"{fqn}/get_parameters", GetParameters.Request()
                    )
                    view.runners.append(GraphNode(fqn, ok))
            for topic, _types in node.get_topic_names_and_types():
                if topic.endswith(_STATUS_SUFFIX) and node.count_publishers(topic):
                    ns = topic[: -len(_STATUS_SUFFIX)] or "/"
                    request = NavigateToGoal.Impl.GetResultService.Request()
                    request.goal_id.uuid = list(uuid.uuid4().bytes)
                    service = f"{ns.rstrip('/')}/navigate_to_goal/_action/get_result"
                    ok = prober.probe(
                        f"server {ns}", NavigateToGoal.Impl.GetResultService, service, request
                    )
                    view.servers.append(GraphNode(ns, ok))
            conflicts, silent = domain_conflicts(
                view,
                own_sim=own_sim,
                own_servers=own_servers,
                namespaces=namespaces,
                runner_lock_free=runner_lock_free,
            )
            now = time.monotonic()
            if conflicts or now >= end:
                return conflicts, silent
            looked = now - started >= discovery
            if localhost and not looked:
                if now >= next_scan:
                    present = domain_participants(domain, exclude=(os.getpid(),))
                    next_scan = now + 0.25
                seen = {
                    pid_of_gid(bytes(info.endpoint_gid))
                    for info in node.get_publishers_info_by_topic("/rosout")
                    if not info.node_name.startswith("_NODE_NAME_UNKNOWN")
                }
                if undiscovered(present, seen):
                    complete_since = None
                elif complete_since is None:
                    complete_since = now
                looked = (
                    now - started >= MIN_LOOK_S
                    and complete_since is not None
                    and now - complete_since >= SETTLE_S
                    and prober.all_had_time(now)
                )
            if looked:
                if not silent:
                    return [], []
                if not told and on_wait is not None:
                    told = True
                    on_wait(silent)
    finally:
        executor.shutdown()
        node.destroy_node()


def own_names_shared(
    node: Any, *, own_sim: bool, own_servers: bool, namespaces: list[str]
) -> tuple[bool, list[str]]:
    """Count the publishers on the run's own names now (:func:`fleet.core.rules.shared_own_names`).

    Args:
        node: A node of the run's context (its participant has been discovering since start-up).
        own_sim: The run started its sim.
        own_servers: The run started its servers.
        namespaces: The mission's namespaces.

    Returns:
        ``(ready, conflicts)`` as in :func:`fleet.core.rules.shared_own_names`.
    """
    servers = {ns: node.count_publishers(f"{ns}{_STATUS_SUFFIX}") for ns in namespaces}
    return shared_own_names(
        node.count_publishers("/clock"), servers, own_sim=own_sim, own_servers=own_servers
    )
