"""Run the GP2 mission: the sim, the server and the client as processes, recorded on sim time.

Processes are started exactly as a user would start them (``launch`` is not installable here),
each in its own process group with its log file (``sim_drake.processes``): the simulator, the
server with the tolerances of the launch file's argument defaults (in lockstep as
:mod:`fleet.ros.hosted_server` runs it: odometry sampled at the control tick), and the client
with the installed ``goals.yaml`` (the file the launch file loads). The run's recorder
(:mod:`fleet.ros.recorder`, a niced process like the others) writes ``run.mcap`` to the output
folder: ``/clock``, ground truth, odometry, ``cmd_vel``, TF, the action feedback and status; the
returned :class:`MissionRecord` is read back from that bag
(:func:`~devkit.gp2_mission.records.record_from_bag`).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from devkit.gp2_mission.package_files import goals_file as installed_goals_file
from devkit.gp2_mission.package_files import launch_defaults
from devkit.gp2_mission.records import MissionRecord, record_from_bag
from fleet.ros.bringup import CLOCK_PUBLISH_RATE
from sim_drake import processes
from sim_drake.discovery import use_fast_discovery

SERVER_MODULE = "group_gp2.scripts.main_navigate_to_goal_server"
LOCKSTEP_SERVER_MODULE = "fleet.ros.hosted_server"
"""The server in lockstep: the GP2 server with odometry sampled at the control tick, so that a
tick always runs on the boundary's odometry and every run of the mission is the same run."""
CLIENT_MODULE = "group_gp2.scripts.main_navigate_to_goal_client"
SIM_MODULE = "sim_drake.node"
RECORDER_MODULE = "fleet.ros.recorder"
BAG = "run.mcap"
"""The bag's name in the output folder."""
READY_TOPICS = (
    "/clock",
    "/ground_truth/odom",
    "/odometry/filtered",
    "/cmd_vel",
    "/navigate_to_goal/_action/status",
    "/navigate_to_goal/_action/feedback",
)
"""Topics the recorder must have subscribed before the client starts."""
STOP_TIMEOUT = 10.0
"""Seconds each process gets after each stop signal (SIGINT, SIGTERM, SIGKILL)."""


def run_mission(
    env: dict[str, str],
    out_dir: Path,
    real_time_factor: float = 0.0,
    timeout: float = 150.0,
    echo: bool = False,
    server_args: tuple[str, ...] = (),
    goals_file: Path | None = None,
    sim_args: tuple[str, ...] = (),
    lockstep: bool = True,
) -> MissionRecord:
    """Run sim + server + client until the client exits, recording everything.

    Args:
        env: Environment with ROS_DOMAIN_ID etc. (the caller chooses an isolated domain, e.g. with
            :func:`isolated_env`).
        out_dir: Where the bag ``run.mcap`` and the process logs (``sim.log``, ``server.log``,
            ``client.log``, ``recorder.log``) go.
        real_time_factor: Sim speed (1.0 = real time); in lockstep an upper bound, 0 = none.
        timeout: Wall-clock bound (s) on the client's run; the client is stopped after it.
        echo: Copy the client's output to stdout while it runs.
        server_args: Extra ``name:=value`` ROS parameters for the server.
        goals_file: The client's parameters file; defaults to the installed ``goals.yaml``.
        sim_args: Extra ``name:=value`` ROS parameters for the simulator.
        lockstep: Run the sim in lockstep with the server (``sim_drake.lockstep``): no lost
            control tick, and the same run every time. False: free-running at the factor.

    Returns:
        The record read from the bag (``client_rc`` None when the timeout hit).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from fleet.ros.recorder import recorder_missing

    began = time.monotonic()
    out_dir.mkdir(parents=True, exist_ok=True)
    env = {**env, "PYTHONUNBUFFERED": "1", "RCUTILS_COLORIZED_OUTPUT": "0"}
    defaults = launch_defaults()
    context = Context()
    use_fast_discovery(os.environ)  # this process's participant too (read at its creation)
    rclpy.init(context=context, domain_id=int(env.get("ROS_DOMAIN_ID", "0")))
    node = rclpy.create_node("gp2_mission_harness", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    py = sys.executable
    procs = []
    client_log = out_dir / "client.log"
    recorder_cmd = [py, "-m", RECORDER_MODULE, str(out_dir / BAG), "--namespace", "/"]
    recorder_cmd += ["--nice", "0" if lockstep else "10"]  # see fleet.ros.bringup.start_recorder
    recorder = processes.start(recorder_cmd, out_dir / "recorder.log", env)
    wall_duration, bringup_duration, client_rc = 0.0, 0.0, None
    try:
        sim_cmd = [py, "-m", SIM_MODULE, "--ros-args"]
        sim_cmd += ["-p", f"real_time_factor:={real_time_factor}"]
        sim_cmd += ["-p", f"lockstep:={'true' if lockstep else 'false'}"]
        if lockstep:
            sim_cmd += ["-p", f"clock_publish_rate:={CLOCK_PUBLISH_RATE}"]
        for arg in sim_args:
            sim_cmd += ["-p", arg]
        procs.append(processes.start(sim_cmd, out_dir / "sim.log", env))
        server_module = LOCKSTEP_SERVER_MODULE if lockstep else SERVER_MODULE
        server_cmd = [py, "-m", server_module, "--ros-args", "-p", "use_sim_time:=true"]
        for name in ("goal_tolerance", "yaw_tolerance"):
            server_cmd += ["-p", f"{name}:={float(defaults[name])}"]
        for arg in server_args:
            server_cmd += ["-p", arg]
        procs.append(processes.start(server_cmd, out_dir / "server.log", env))
        # The recorder must record the sim and the server before the mission starts, or the
        # first goal's ground truth would be missing from the bag.
        ready_by = time.monotonic() + 60.0
        while time.monotonic() < ready_by and recorder_missing(node, READY_TOPICS):
            executor.spin_once(timeout_sec=0.05)
        params = goals_file or installed_goals_file()
        client_cmd = [py, "-m", CLIENT_MODULE, "--ros-args", "--params-file", str(params)]
        # The client has only steady-clock timers: sim time would just cost /clock callbacks.
        start = time.monotonic()
        bringup_duration = start - began
        client = processes.start(client_cmd, client_log, env)
        procs.append(client)
        shown = 0
        deadline = start + timeout
        while client.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            if echo:
                shown = _echo(client_log, shown)
        wall_duration = time.monotonic() - start
        client_rc = client.poll()
        # Let the last status / ground-truth messages arrive.
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.01)
        if echo:
            _echo(client_log, shown)
    finally:
        for proc in reversed(procs):  # client, then server (its zero command), then the sim
            processes.stop(proc, STOP_TIMEOUT)
        processes.stop(recorder, STOP_TIMEOUT)  # last; SIGINT finishes the bag
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    record = record_from_bag(out_dir / BAG)
    record.wall_duration, record.client_rc = wall_duration, client_rc
    record.bringup_duration = bringup_duration
    record.client_log = client_log.read_text(encoding="utf-8")
    record.server_log = (out_dir / "server.log").read_text(encoding="utf-8")
    return record


def _echo(log: Path, shown: int) -> int:
    """Copy the part of ``log`` after its first ``shown`` characters to stdout; the new count."""
    text = log.read_text(encoding="utf-8") if log.exists() else ""
    if len(text) > shown:
        sys.stdout.write(text[shown:])
        sys.stdout.flush()
    return len(text)


def isolated_env(domain_id: int) -> dict[str, str]:
    """Environment for a mission on its own ROS domain with localhost-only discovery.

    Args:
        domain_id: Domain to use, reserved by the caller with
            ``sim_drake.domain.reserve_domain_id`` (held until the mission ends).

    Returns:
        A copy of ``os.environ`` with ROS_DOMAIN_ID, the discovery range and the fast-discovery
        profile (:func:`sim_drake.discovery.use_fast_discovery`) set.
    """
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    use_fast_discovery(env)
    return env
