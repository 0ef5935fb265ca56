"""Bring-up without ``launch``: the Drake sim and the servers as child processes (ROS-free).

``fleet run`` uses :class:`Bringup` to start, for a mission,

1. ``python -m sim_drake.node`` with a robots file (the sim's format, CONVENTIONS.md) written from
   the mission's robots and start poses, at the requested real-time factor;
2. ``python -m fleet.ros.servers <ns>...``: one process hosting one GP2 server node per robot
   namespace;
3. ``python -m fleet.ros.recorder run.mcap ...``: the run's bag (:mod:`fleet.ros.recorder`), unless
   ``--no-record``;

and the runner itself runs in the calling process. Children are started and stopped with
``sim_drake.processes``: their own process group, SIGTERMed by Linux when this process dies, stopped
with SIGINT, then SIGTERM, then SIGKILL, each with a bounded wait. Their output goes to log files
next to the report, so the terminal keeps the live view.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import yaml

from fleet.core.mission import Mission
from sim_drake import processes

CLOCK_PUBLISH_RATE = 20.0
"""The sim's ``/clock`` publication rate (Hz) in a fleet run: only at the control boundaries (the
sim still ticks at 100 Hz). Every sim-time node is spared four wake-ups per control period, and
the GP2 servers' 20 Hz timers fire on the same instants. In lockstep the run is the same as with
``/clock`` at 100 Hz (sim_drake/README.md, "Lockstep")."""

RECORDED_STATUS_TOPICS = ("/fleet_runner/status", "/fleet_serve/status")
"""The fleet status topics (``~/status`` of the runner and the serve node) the recorder records."""


def write_robots_file(mission: Mission, path: str | Path) -> Path:
    """Write the sim's robots file for a mission.

    Args:
        mission: The mission.
        path: Destination.

    Returns:
        The written path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    robots = [
        {
            "name": r.name,
            "namespace": r.namespace,
            "start": {"x": r.start.x, "y": r.start.y, "yaw": r.start.yaw},
        }
        for r in mission.robots
    ]
    path.write_text(yaml.safe_dump({"robots": robots}, sort_keys=False), encoding="utf-8")
    return path


class Bringup:
    """The child processes of one ``fleet run``.

    Attributes:
        out_dir: Folder for the robots file and the children's logs.
        env: Environment of the children (ROS domain etc.).
        procs: Started children by label.
    """

    def __init__(
        self, out_dir: str | Path, env: dict[str, str] | None = None, *, append: bool = False
    ) -> None:
        """Prepare (nothing is started yet).

        Args:
            out_dir: Folder for the robots file and logs.
            env: Environment for the children; defaults to ``os.environ``.
            append: Append to existing logs after a separator line instead of replacing them
                (``--resume`` keeps the interrupted run's logs).
        """
        self.append = append
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        #: Robot namespaces hosted by each server process, by label.
        self.namespaces: dict[str, list[str]] = {}
        #: The bag :meth:`start_recorder` writes, None when not recording.
        self.bag: Path | None = None

    def _spawn(self, label: str, cmd: list[str]) -> subprocess.Popen[bytes]:
        """Start one child with its output in ``<out_dir>/<label>.log``.

        Args:
            label: Short name (sim, servers).
            cmd: The command.

        Returns:
            The process.
        """
        path = self.out_dir / f"{label}.log"
        header = ""
        if self.append and path.exists() and path.stat().st_size:
            stamp = time.strftime("%Y-%m-%d %H:%M:%S")
            header = f"\n===== {stamp}: resumed run, {' '.join(cmd)} =====\n"
        proc = processes.start(cmd, path, self.env, append=self.append, header=header)
        self.procs[label] = proc
        return proc

    def start_sim(
        self,
        mission: Mission,
        real_time_factor: float = 1.0,
        extra: list[str] | None = None,
        *,
        lockstep: bool = False,
    ) -> subprocess.Popen[bytes]:
        """Start the Drake simulation with the mission's robots.

        Args:
            mission: The mission.
            real_time_factor: Sim speed (1.0 = real time); in lockstep an upper bound (0: none).
            extra: More ``NAME:=VALUE`` sim parameters.
            lockstep: Run the sim in lockstep with the servers (``sim_drake.lockstep``).

        Returns:
            The process.
        """
        robots_file = write_robots_file(mission, self.out_dir / "robots.yaml")
        cmd = [sys.executable, "-m", "sim_drake.node", "--ros-args"]
        # report_period 1 s: the sim's ~/separation windows (fleet.ros.contact_topics) then leave at
        # most the last wall second of a run unreported.
        own = [f"robots_file:={robots_file}", f"real_time_factor:={real_time_factor}"]
        own.append(f"lockstep:={'true' if lockstep else 'false'}")
        own.append(f"clock_publish_rate:={CLOCK_PUBLISH_RATE}")
        for param in [*own, "report_period:=1.0"] + (extra or []):
            cmd += ["-p", param]
        return self._spawn("sim", cmd)

    def start_servers(
        self, namespaces: list[str], params: list[str] | None = None, processes: int = 1
    ) -> list[subprocess.Popen[bytes]]:
        """Start processes hosting one GP2 server node per namespace (with use_sim_time).

        Args:
            namespaces: Robot namespaces ("" = root).
            params: ``NAME=VALUE`` server parameters.
            processes: How many host processes to spread the namespaces over (round robin).

        Returns:
            The processes.
        """
        processes = max(1, min(processes, len(namespaces)))
        procs = []
        for k in range(processes):
            chunk = namespaces[k::processes]
            cmd = [sys.executable, "-m", "fleet.ros.servers", *[ns or "/" for ns in chunk]]
            for param in params or []:
                cmd += ["--param", param]
            label = "servers" if processes == 1 else f"servers{k}"
            procs.append(self._spawn(label, cmd))
            self.namespaces[label] = chunk
        return procs

    def start_recorder(
        self, namespaces: list[str], topics: list[str] = (), *, nice: int = 10
    ) -> Path:
        """Start the recorder (:mod:`fleet.ros.recorder`, niced) writing ``<out_dir>/run.mcap``.

        A resumed run (``append``) keeps the earlier bag and writes ``run-1.mcap``, ``run-2...``.

        Args:
            namespaces: Robot namespaces whose topics are recorded.
            topics: More topics; by default both fleet status topics (only existing ones are
                recorded).
            nice: The recorder's priority increment: 10 beside a free-running sim (the run
                comes first), 0 beside a lockstep one, which nothing else slows down and which
                would otherwise starve it at full speed.

        Returns:
            The bag's path.
        """
        bag = self.out_dir / "run.mcap"
        n = 0
        while self.append and bag.exists():
            n += 1
            bag = self.out_dir / f"run-{n}.mcap"
        cmd = [sys.executable, "-m", "fleet.ros.recorder", str(bag), "--nice", str(nice)]
        for ns in namespaces:
            cmd += ["--namespace", ns or "/"]
        for name in topics or RECORDED_STATUS_TOPICS:
            cmd += ["--topic", name]
        self._spawn("recorder", cmd)
        self.bag = bag
        return bag

    def dead(self) -> list[str]:
        """Labels of the sim and server children that have exited (the recorder is not watched).

        Returns:
            Labels with their exit codes, e.g. ``["sim (exit 1)"]``.
        """
        return [
            f"{k} (exit {p.returncode})"
            for k, p in self.procs.items()
            if p.poll() is not None and k != "recorder"  # the run goes on without its bag
        ]

    def stop(self, timeout: float = 5.0) -> None:
        """Stop every child: SIGINT, then SIGTERM, then SIGKILL, each waiting ``timeout`` s.

        Servers go first (their shutdown zero command must still reach a running sim), all server
        processes at once, then the sim; so the whole stop takes at most about ``6 * timeout``
        seconds however many children there are.

        Args:
            timeout: Seconds to wait after each signal.
        """
        servers = [p for k, p in self.procs.items() if k.startswith("servers")]
        others = [p for k, p in self.procs.items() if not k.startswith(("servers", "recorder"))]
        processes.stop(servers, timeout)
        processes.stop(others, timeout)
        if "recorder" in self.procs:  # last: it records the servers' final zero commands
            processes.stop(self.procs["recorder"], timeout)

    def __enter__(self) -> Bringup:
        """Enter the context; the children are started by the ``start_*`` calls inside it."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop every child on leaving the context, also after an exception (not suppressed)."""
        self.stop()
