"""What ``fleet run`` and ``fleet serve`` share: child processes, domain check, live view."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from fleet.commands.common import EXIT_DOMAIN_BUSY, SERVERS_PER_PROCESS, one_line
from fleet.core.report import Report


def start_children(bringup: object, args: argparse.Namespace, mission: object) -> None:
    """Start the sim and the GP2 server processes the command asked for (``fleet run`` / serve).

    Args:
        bringup: The command's :class:`fleet.ros.bringup.Bringup`.
        args: ``--no-record``, ``--no-sim``, ``--no-servers``, ``--rtf``, ``--pacing``,
            ``--sim-param``, ``--server-param``, ``--server-processes``.
        mission: The mission (its robots' namespaces and start poses).
    """
    lockstep = args.pacing == "lockstep"
    if not args.no_record:
        bringup.start_recorder([r.namespace for r in mission.robots], nice=0 if lockstep else 10)
    if not args.no_sim:
        bringup.start_sim(mission, args.real_time_factor, args.sim_param, lockstep=lockstep)
    if not args.no_servers:
        namespaces = [r.namespace for r in mission.robots]
        procs = args.server_processes or -(-len(namespaces) // SERVERS_PER_PROCESS)
        bringup.start_servers(namespaces, args.server_param, procs)


def check_domain(
    args: argparse.Namespace, report: Report, context: object, deadline: float | None, lock: object
) -> int | None:
    """Refuse to start where another fleet runs (see :mod:`fleet.ros.domain`).

    Args:
        args: ``fleet run``'s arguments (``--no-sim``, ``--no-servers``, ``command``).
        report: The plan (its namespaces).
        context: Initialised rclpy context.
        deadline: Monotonic bound of the run, None for none.
        lock: The :class:`fleet.ros.domain.DomainLock` this run holds.

    Returns:
        None to go on, else the exit status.
    """
    from fleet.ros.domain import domain_id, free_domain, look_at_domain

    domain = domain_id()

    def waiting(silent: list[str]) -> None:
        """Tell the user why the start waits."""
        print(
            f"fleet: on ROS domain {domain}, {'; '.join(silent)} did not answer: waiting up to "
            "25 s for stale entries of a process that died to leave the DDS graph",
            file=sys.stderr,
        )

    conflicts, silent = look_at_domain(
        context,
        own_sim=not args.no_sim,
        own_servers=not args.no_servers,
        namespaces=[r.namespace for r in report.robots],
        # We hold this host's lock, so no live `fleet` process here runs a runner on the domain
        # (a stopped one keeps its lock too): a silent runner is a dead one.
        runner_lock_free=lock.held,
        deadline=deadline,
        on_wait=waiting,
    )
    if not conflicts and not silent:
        return None
    what = conflicts or [f"{s} (silent: paused, overloaded or stale)" for s in silent]
    print(
        f"fleet: another fleet is running on ROS domain {domain}: {'; '.join(what)}. Nothing was "
        f"started. Use a free domain, e.g. ROS_DOMAIN_ID={free_domain(domain)} "
        f"fleet {getattr(args, 'command', 'run')} ...",
        file=sys.stderr,
    )
    return EXIT_DOMAIN_BUSY


def start_foxglove(node: Any, port: int | None) -> Any:
    """Start the Foxglove live view (``--foxglove``) and print its address; None without it.

    A port that cannot be bound is one warning line: the run goes on without the live view.

    Args:
        node: The run's node (``MissionRunner`` or ``ServeNode``).
        port: ``--foxglove``'s port, None without the option.

    Returns:
        The live view (close it at the end), or None.
    """
    from fleet.ros.live import start_live_view

    try:
        live = start_live_view(node, port)
    except RuntimeError as exc:  # FoxgloveError: Failed to bind port ...
        print(f"fleet: warning: --foxglove={port}: {one_line(exc)}; no live view", file=sys.stderr)
        return None
    if live is not None:
        print(f"Foxglove live view: {live.url} (Foxglove app: open connection)", flush=True)
    return live
