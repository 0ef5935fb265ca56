"""Runtime rules of the fleet, free of ROS so that they are unit-tested in milliseconds.

- :class:`ServerSilence`: when an action server that stopped talking counts as lost, so that a
  dead server is detected within seconds while a paused or slow simulation is not a dead server.
- :func:`capacity_problem`: how many robots one ``fleet run`` may bring up on this machine.
- :func:`domain_conflicts`: whether another fleet already runs on the ROS domain.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from enum import StrEnum

#: Robots one CPU core carries with the sim and the GP2 servers at real time: the benchmark in
#: fleet/README.md (20 robots on this 2-core machine: RTF 0.97, 18-19 Hz control loops; more
#: robots starve the sim). ``fleet run`` refuses more than this times the cores (``--max-robots``).
ROBOTS_PER_CORE = 10


class Liveness(StrEnum):
    """The verdict of :meth:`ServerSilence.check` on a silent action server.

    Attributes:
        OK: Nothing to do.
        PROBE: Send a probe (a ``get_result`` request for an unknown goal id).
        LOST: The server counts as lost; the goal ends with outcome ``lost``.
    """

    OK = "ok"
    PROBE = "probe"
    LOST = "lost"


@dataclass
class ServerSilence:
    """Silence of one robot's action server during a goal, on the wall clock and the ROS clock.

    Signs of life are the goal's feedback (the GP2 server sends it at 1-5 Hz of its node clock,
    i.e. sim time) and answers to probes the runner sends while feedback is overdue (a
    ``get_result`` request for an unknown goal id, which any action server answers at once, also
    when ``/clock`` is paused). The server is lost when it gave no sign of life for ``threshold``
    seconds of wall time AND no feedback for ``threshold`` seconds of ROS time: a paused
    simulation stops ROS time, so its silent servers are never lost by this rule (a dead server
    under a paused clock is lost after ``stalled_bound`` wall seconds without an answer). Wall time
    is counted only while the runner itself runs: each step between two checks counts at most
    ``max_step`` seconds, so a runner that was starved does not blame its servers for its own gap
    before it had read their queued feedback.

    Attributes:
        threshold: Seconds of silence on both clocks after which the server is lost.
        stalled_bound: Wall seconds without any answer after which the server is lost even though
            ROS time stood still.
        probe_after: Wall seconds of silence after which probes are sent.
        probe_period: Wall seconds between probes.
        max_step: Most wall seconds one check may add to the silence.
        wall_silent: Wall seconds (as counted) since the last sign of life.
        ros_last: ROS time of the last feedback (None until ROS time is known).
        last_check: Wall time of the previous check (None before the first).
        last_probe: Wall time the last probe was sent.
    """

    threshold: float = 5.0
    stalled_bound: float = 30.0
    probe_after: float = 0.75
    probe_period: float = 0.5
    max_step: float = 0.3
    wall_silent: float = 0.0
    ros_last: float | None = None
    last_check: float | None = None
    last_probe: float = field(default=-1e18)

    def reset(self, wall_now: float, ros_now: float) -> None:
        """Start watching (goal accepted or adopted).

        Args:
            wall_now: Wall (monotonic) time.
            ros_now: ROS time; 0 means not known yet.
        """
        self.wall_silent, self.last_check = 0.0, wall_now
        self.ros_last = ros_now if ros_now > 0.0 else None
        self.last_probe = -1e18

    def feedback(self, ros_now: float) -> None:
        """Record feedback: a sign of life on both clocks.

        Args:
            ros_now: ROS time at its arrival.
        """
        self.wall_silent = 0.0
        self.ros_last = ros_now if ros_now > 0.0 else self.ros_last

    def answered(self) -> None:
        """Record an answer to a probe: alive, although ROS time may stand still."""
        self.wall_silent = 0.0

    def check(self, wall_now: float, ros_now: float) -> tuple[Liveness, str]:
        """Advance the wall count and decide.

        Args:
            wall_now: Wall (monotonic) time.
            ros_now: ROS time (0 when not known yet).

        Returns:
            ``(Liveness.OK, "")``, ``(Liveness.PROBE, "")`` when a probe is due, or
            ``(Liveness.LOST, why)``.
        """
        if self.last_check is not None:
            self.wall_silent += min(max(wall_now - self.last_check, 0.0), self.max_step)
        self.last_check = wall_now
        if self.ros_last is None and ros_now > 0.0:
            self.ros_last = ros_now  # ROS time became known: count from here
        ros_silent = 0.0 if self.ros_last is None else ros_now - self.ros_last
        if self.wall_silent >= self.threshold and ros_silent >= self.threshold:
            return Liveness.LOST, (
                f"no feedback for {ros_silent:.1f} s of ROS time and no sign of life for "
                f"{self.wall_silent:.1f} s of wall time"
            )
        if self.wall_silent >= self.stalled_bound:
            return Liveness.LOST, (
                f"no answer for {self.wall_silent:.0f} s of wall time while ROS time (/clock) "
                "stood still"
            )
        if self.wall_silent >= self.probe_after and wall_now - self.last_probe >= self.probe_period:
            self.last_probe = wall_now
            return Liveness.PROBE, ""
        return Liveness.OK, ""


def robot_limit(cpu_count: int | None = None) -> int:
    """Default most robots one ``fleet run`` brings up on this machine.

    Args:
        cpu_count: Usable CPU cores (default: this process's affinity).

    Returns:
        ``ROBOTS_PER_CORE`` times the cores.
    """
    if cpu_count is None:
        try:
            cpu_count = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):
            cpu_count = os.cpu_count() or 1
    return ROBOTS_PER_CORE * max(1, cpu_count)


def capacity_problem(robots: int, limit: int, real_time_factor: float = 1.0) -> str | None:
    """Refusal message when a mission needs more robots than the machine carries.

    Args:
        robots: Robots the run would bring up (sim and servers).
        limit: Most robots allowed (``--max-robots``; 0 disables the check).
        real_time_factor: Requested sim speed; the capacity was measured at 1.

    Returns:
        None when the run fits, else a message naming the numbers and the override.
    """
    if limit <= 0 or robots <= limit:
        return None
    return (
        f"{robots} robots exceed this machine's capacity of {limit} "
        f"({ROBOTS_PER_CORE} per CPU core at real-time factor 1, measured in fleet/README.md; "
        f"requested factor {real_time_factor:g}); pass --max-robots {robots} to run anyway, "
        "or split the mission"
    )


def capacity_warning(robots: int, limit: int, real_time_factor: float) -> str | None:
    """Warning when a run that fits by robot count is likely too fast for the machine.

    Args:
        robots: Robots the run brings up.
        limit: The robot limit at real-time factor 1 (0: no check).
        real_time_factor: Requested sim speed.

    Returns:
        None, or a warning that the sim will probably not hold the requested speed.
    """
    if limit <= 0 or real_time_factor <= 1.0 or robots * real_time_factor <= limit:
        return None
    return (
        f"{robots} robots at real-time factor {real_time_factor:g} need about "
        f"{robots * real_time_factor:g} robot-equivalents, above this machine's {limit}: the sim "
        "will run slower than requested"
    )


@dataclass(frozen=True)
class GraphNode:
    """A node seen on the domain and whether it answered a probe.

    Attributes:
        name: Fully qualified node name.
        answered: It answered a request during the check (a live process).
    """

    name: str
    answered: bool


@dataclass
class DomainView:
    """What a domain check saw on the ROS graph.

    Attributes:
        clock_publishers: Nodes publishing ``/clock``.
        runners: Nodes named ``fleet_runner``.
        servers: ``navigate_to_goal`` action servers by namespace ("" = root); each entry is the
            server's namespace and whether it answered a probe.
    """

    clock_publishers: list[GraphNode] = field(default_factory=list)
    runners: list[GraphNode] = field(default_factory=list)
    servers: list[GraphNode] = field(default_factory=list)


def domain_conflicts(
    view: DomainView,
    *,
    own_sim: bool,
    own_servers: bool,
    namespaces: list[str],
    runner_lock_free: bool = False,
) -> tuple[list[str], list[str]]:
    """Decide whether a fleet may start on a domain.

    Another runner always conflicts (its services and the robots' goals would be shared). A run
    that starts its own sim conflicts with any ``/clock`` publisher and any ``navigate_to_goal``
    server (they drive another sim's robots); a run that starts its own servers conflicts with
    servers in its namespaces. ``fleet runner`` (no sim, no servers) attaches to the sim and the
    servers on purpose and only checks for another runner.

    An entity that answered is live: a conflict. One that did not answer may be a stale graph
    entry of a process that died (DDS keeps it until its lease expires, about 20 s with Fast DDS)
    or a paused / overloaded fleet: it is returned as ``waiting``, and the caller keeps looking
    (bounded) until it leaves the graph or answers. A silent runner while the per-domain runner
    lock is free is a dead runner (a live ``fleet`` process holds the lock; the kernel releases it
    on death) and is ignored.

    Args:
        view: The graph as seen.
        own_sim: The run starts a sim.
        own_servers: The run starts servers.
        namespaces: The mission's robot namespaces.
        runner_lock_free: The host's per-domain lock of ``fleet`` runners was free.

    Returns:
        ``(conflicts, waiting)``: one message per live conflicting entity, one per silent one.
    """
    conflicts: list[str] = []
    waiting: list[str] = []

    def sort(node: GraphNode, what: str) -> None:
        """File a conflicting entity as live or silent."""
        (conflicts if node.answered else waiting).append(f"{what} {node.name}")

    for node in view.runners:
        if node.answered or not runner_lock_free:
            sort(node, "mission runner")
    if own_sim:
        for node in view.clock_publishers:
            sort(node, "/clock publisher")
    wanted = {ns.rstrip("/") for ns in namespaces}
    for node in view.servers:
        if own_sim or (own_servers and node.name.rstrip("/") in wanted):
            sort(node, "navigate_to_goal server in namespace")
    return conflicts, waiting


def shared_own_names(
    clock_publishers: int,
    servers: dict[str, int],
    *,
    own_sim: bool,
    own_servers: bool,
) -> tuple[bool, list[str]]:
    """After bring-up: are the run's own sim and servers on the graph, and alone on their names?

    The domain check before bring-up looks for a bounded time; on a starved machine a foreign
    sim or server can stay undiscovered through it. Once the run's own entities are visible, the
    participant has been on the graph for seconds more, and a second publisher on ``/clock`` or
    on a robot's action status topic is another fleet's (or a stray process's): two servers on
    one action name split the robot's goal answers, two sims fight over the clock.

    Args:
        clock_publishers: Publishers on ``/clock`` now.
        servers: Namespace -> publishers on its ``navigate_to_goal/_action/status`` topic now.
        own_sim: The run started its sim.
        own_servers: The run started its servers (one per namespace).

    Returns:
        ``(ready, conflicts)``: ready once every own entity is visible; one message per name that
        another entity shares (meaningful when ready).
    """
    ready = (not own_sim or clock_publishers >= 1) and (
        not own_servers or all(n >= 1 for n in servers.values())
    )
    conflicts: list[str] = []
    if own_sim and clock_publishers > 1:
        conflicts.append(f"/clock publisher besides this run's sim ({clock_publishers} in all)")
    if own_servers:
        conflicts += [
            f"navigate_to_goal server in namespace {ns or '/'} besides this run's ({n} in all)"
            for ns, n in servers.items()
            if n > 1
        ]
    return ready, conflicts
