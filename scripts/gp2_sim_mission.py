"""Run the GP2 mission on the headless Drake sim and record what happened (demo, tests, bench).

Processes are started with ``subprocess`` exactly as a user would start them (``launch`` is not
installable here): the simulator, the server with the tolerances taken from the launch file's
argument defaults, and the client with ``config/goals.yaml`` (the file the launch file loads).
A recorder node in this process, on sim time, records ground truth, odometry, every ``cmd_vel``
stamp, the action feedback and the goal status transitions.
"""

from __future__ import annotations

import ast
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

REPO_DIR = Path(__file__).resolve().parents[1]
PACKAGE_DIR = REPO_DIR / "group_gp2"
LAUNCH_FILE = PACKAGE_DIR / "launch" / "gp2.launch.py"
GOALS_FILE = PACKAGE_DIR / "config" / "goals.yaml"
SERVER_MODULE = "group_gp2.scripts.main_navigate_to_goal_server"
CLIENT_MODULE = "group_gp2.scripts.main_navigate_to_goal_client"
SIM_MODULE = "sim_drake.node"

_TERMINAL = {4: "SUCCEEDED", 5: "CANCELED", 6: "ABORTED"}


def launch_defaults(launch_file: Path = LAUNCH_FILE) -> dict[str, str]:
    """Read the defaults of the launch file's arguments (no copied values).

    The tolerance arguments are declared in a loop over the launch file's
    ``TOLERANCE_ARGUMENTS`` with the defaults of ``group_gp2.controller.Gains`` (as ``str``);
    the other ``DeclareLaunchArgument`` calls are literal.

    Args:
        launch_file: Path of ``gp2.launch.py``.

    Returns:
        Argument name -> default value string, e.g. ``{"goal_tolerance": "0.1", ...}``.
    """
    from group_gp2.controller import Gains, parameter_table

    tree = ast.parse(launch_file.read_text(encoding="utf-8"))
    defaults: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
            getattr(t, "id", "") == "TOLERANCE_ARGUMENTS" for t in node.targets
        ):
            table = parameter_table(Gains)
            defaults.update({name: str(table[name][0]) for name in ast.literal_eval(node.value)})
        if (
            isinstance(node, ast.Call)
            and getattr(node.func, "id", "") == "DeclareLaunchArgument"
            and isinstance(node.args[0], ast.Constant)
        ):
            for kw in node.keywords:
                if kw.arg == "default_value":
                    defaults[ast.literal_eval(node.args[0])] = ast.literal_eval(kw.value)
    return defaults


def load_goals(goals_file: Path = GOALS_FILE) -> list[tuple[float, float, float]]:
    """Read the three goals of goals.yaml.

    Args:
        goals_file: The parameters file.

    Returns:
        ``[(x, y, final_heading), ...]`` for goal1..goal3.
    """
    import yaml

    params = yaml.safe_load(goals_file.read_text(encoding="utf-8"))["/**"]["ros__parameters"]
    return [(params[g]["x"], params[g]["y"], params[g]["final_heading"]) for g in sorted(params)]


@dataclass
class GoalWindow:
    """One goal as seen on the status topic (times are sim seconds).

    Attributes:
        goal_id: Hex goal UUID.
        start: Sim time of the first status (accepted / executing).
        end: Sim time of the terminal status.
        wall_start: Wall time (monotonic) of the first status.
        wall_end: Wall time of the terminal status.
        status: Terminal status name.
    """

    goal_id: str
    start: float
    end: float | None = None
    wall_start: float = 0.0
    wall_end: float | None = None
    status: str = ""


@dataclass
class MissionRecord:
    """Everything recorded during one run.

    Attributes:
        ground_truth: ``(t, x, y, yaw)`` samples of ``ground_truth/odom``.
        odometry: ``(t, x, y, yaw)`` samples of ``odometry/filtered``.
        cmd_stamps: Header stamps (sim s) of every ``cmd_vel`` message.
        cmds: ``(t, v, w)`` of every command.
        feedback: ``(t, goal_id, distance_remaining)`` of every feedback message.
        goals: Goal windows in order of acceptance.
        client_rc: Exit status of the client (None when it did not finish).
        wall_duration: Wall seconds from client start to client exit.
        client_log: The client's output.
        server_log: The server's output.
    """

    ground_truth: list[tuple[float, float, float, float]] = field(default_factory=list)
    odometry: list[tuple[float, float, float, float]] = field(default_factory=list)
    cmd_stamps: list[float] = field(default_factory=list)
    cmds: list[tuple[float, float, float]] = field(default_factory=list)
    feedback: list[tuple[float, str, float]] = field(default_factory=list)
    goals: list[GoalWindow] = field(default_factory=list)
    client_rc: int | None = None
    wall_duration: float = 0.0
    client_log: str = ""
    server_log: str = ""


def _pose_sample(msg: Any) -> tuple[float, float, float, float]:
    """Turn an Odometry message into a (stamp, x, y, yaw) sample.

    Args:
        msg: nav_msgs/Odometry.

    Returns:
        Stamp (s), x and y (m) and yaw (rad, the server's scipy conversion).
    """
    from group_gp2.controller import yaw_from_quaternion

    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return t, p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)


class _Recorder:
    """A sim-time node that records the mission topics into a :class:`MissionRecord`."""

    def __init__(self, context: Any, record: MissionRecord) -> None:
        """Create the node and its subscriptions.

        Args:
            context: An initialised rclpy context on the mission's domain.
            record: Filled while the node spins.
        """
        import rclpy
        from action_msgs.msg import GoalStatusArray
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile

        from group_gp2_interfaces.action import NavigateToGoal

        self.record = record
        self.node = rclpy.create_node(
            "gp2_mission_recorder",
            context=context,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
        )
        n = self.node
        n.create_subscription(Odometry, "/ground_truth/odom", self._on_gt, 50)
        n.create_subscription(Odometry, "/odometry/filtered", self._on_odom, 50)
        n.create_subscription(TwistStamped, "/cmd_vel", self._on_cmd, 100)
        n.create_subscription(
            NavigateToGoal.Impl.FeedbackMessage,
            "/navigate_to_goal/_action/feedback",
            self._on_feedback,
            50,
        )
        status_qos = QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        n.create_subscription(
            GoalStatusArray, "/navigate_to_goal/_action/status", self._on_status, status_qos
        )
        self._windows: dict[str, GoalWindow] = {}

    def now(self) -> float:
        """Sim time of the recorder (s).

        Returns:
            The node clock in seconds.
        """
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _on_gt(self, msg: Any) -> None:
        """Record ground truth.

        Args:
            msg: Odometry.
        """
        self.record.ground_truth.append(_pose_sample(msg))

    def _on_odom(self, msg: Any) -> None:
        """Record odometry.

        Args:
            msg: Odometry.
        """
        self.record.odometry.append(_pose_sample(msg))

    def _on_cmd(self, msg: Any) -> None:
        """Record a command stamp.

        Args:
            msg: TwistStamped.
        """
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.record.cmd_stamps.append(t)
        self.record.cmds.append((t, msg.twist.linear.x, msg.twist.angular.z))

    def _on_feedback(self, msg: Any) -> None:
        """Record feedback with its sim-time arrival.

        Args:
            msg: Feedback message (goal id + feedback).
        """
        goal_id = bytes(msg.goal_id.uuid).hex()
        self.record.feedback.append((self.now(), goal_id, msg.feedback.distance_remaining))

    def _on_status(self, msg: Any) -> None:
        """Track goal windows from the status array.

        Args:
            msg: GoalStatusArray.
        """
        for status in msg.status_list:
            goal_id = bytes(status.goal_info.goal_id.uuid).hex()
            window = self._windows.get(goal_id)
            if window is None:
                stamp = status.goal_info.stamp
                window = GoalWindow(
                    goal_id, stamp.sec + stamp.nanosec * 1e-9, wall_start=time.monotonic()
                )
                self._windows[goal_id] = window
                self.record.goals.append(window)
            if status.status in _TERMINAL and window.end is None:
                window.end = self.now()
                window.wall_end = time.monotonic()
                window.status = _TERMINAL[status.status]


def _start(cmd: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    """Start a process with its output in ``log``.

    Args:
        cmd: The argv.
        env: Environment.
        log: Output file.

    Returns:
        The process.
    """
    out = open(log, "w", encoding="utf-8")  # noqa: SIM115 - owned by the process
    return subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT, cwd=REPO_DIR)


def _stop(proc: subprocess.Popen) -> None:
    """SIGINT a process and wait; SIGKILL if it does not exit.

    Args:
        proc: The process.
    """
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def run_mission(
    env: dict[str, str],
    out_dir: Path,
    real_time_factor: float = 5.0,
    timeout: float = 150.0,
    echo: bool = False,
    server_args: tuple[str, ...] = (),
    goals_file: Path = GOALS_FILE,
    sim_args: tuple[str, ...] = (),
) -> MissionRecord:
    """Run sim + server + client until the client exits, recording everything.

    Args:
        env: Environment with ROS_DOMAIN_ID etc. (the caller chooses an isolated domain).
        out_dir: Where the three process logs are written.
        real_time_factor: Sim speed (1.0 = real time).
        timeout: Wall-clock bound for the whole mission (s).
        echo: Print the client's output live while it runs.
        server_args: Extra ``-p name:=value`` ROS arguments for the server.
        goals_file: The client's parameters file.
        sim_args: Extra ``-p name:=value`` ROS arguments for the simulator.

    Returns:
        The record (``client_rc`` None when the timeout hit).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    out_dir.mkdir(parents=True, exist_ok=True)
    env = {**env, "PYTHONUNBUFFERED": "1", "RCUTILS_COLORIZED_OUTPUT": "0"}
    defaults = launch_defaults()
    record = MissionRecord()
    context = Context()
    rclpy.init(context=context, domain_id=int(env.get("ROS_DOMAIN_ID", "0")))
    recorder = _Recorder(context, record)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder.node)
    py = sys.executable
    procs: list[subprocess.Popen] = []
    client_log = out_dir / "client.log"
    try:
        sim_cmd = [
            py,
            "-m",
            SIM_MODULE,
            "--ros-args",
            "-p",
            f"real_time_factor:={real_time_factor}",
        ]
        for arg in sim_args:
            sim_cmd += ["-p", arg]
        procs.append(_start(sim_cmd, env, out_dir / "sim.log"))
        server_cmd = [py, "-m", SERVER_MODULE, "--ros-args", "-p", "use_sim_time:=true"]
        for name in ("goal_tolerance", "yaw_tolerance"):
            server_cmd += ["-p", f"{name}:={float(defaults[name])}"]
        for arg in server_args:
            server_cmd += ["-p", arg]
        procs.append(_start(server_cmd, env, out_dir / "server.log"))
        # The recorder must see the sim and the server before the mission starts, or the first
        # goal's ground truth would be missing from the record.
        ready_by = time.monotonic() + 60.0
        node = recorder.node
        while time.monotonic() < ready_by and not (
            record.ground_truth
            and record.odometry
            and node.count_publishers("/cmd_vel") > 0
            and node.count_publishers("/navigate_to_goal/_action/status") > 0
            and node.count_publishers("/navigate_to_goal/_action/feedback") > 0
        ):
            executor.spin_once(timeout_sec=0.02)
        client_cmd = [py, "-m", CLIENT_MODULE, "--ros-args", "--params-file", str(goals_file)]
        # The client has only steady-clock timers: sim time would just cost /clock callbacks.
        start = time.monotonic()
        client = _start(client_cmd, env, client_log)
        procs.append(client)
        shown = 0
        deadline = start + timeout
        while client.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            if echo:
                shown = _echo(client_log, shown)
        record.wall_duration = time.monotonic() - start
        record.client_rc = client.poll()
        # Let the last status / ground-truth messages arrive.
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.01)
        if echo:
            _echo(client_log, shown)
    finally:
        for proc in reversed(procs):
            _stop(proc)
        executor.remove_node(recorder.node)
        recorder.node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    record.client_log = client_log.read_text(encoding="utf-8")
    record.server_log = (out_dir / "server.log").read_text(encoding="utf-8")
    return record


def _echo(log: Path, shown: int) -> int:
    """Print the new part of a log file.

    Args:
        log: The file.
        shown: Characters already printed.

    Returns:
        The new number of characters printed.
    """
    text = log.read_text(encoding="utf-8") if log.exists() else ""
    if len(text) > shown:
        print(text[shown:], end="", flush=True)
    return len(text)


def _sample_at(samples: list[tuple[float, float, float, float]], t: float) -> tuple[float, ...]:
    """Latest sample at or before ``t`` (the first one if none).

    Args:
        samples: Time-ordered samples.
        t: Time (s).

    Returns:
        The sample.
    """
    best = samples[0]
    for s in samples:
        if s[0] > t:
            break
        best = s
    return best


def path_length(samples: list[tuple[float, float, float, float]], t0: float, t1: float) -> float:
    """Length of the planar path between two times.

    Args:
        samples: Time-ordered ``(t, x, y, yaw)`` samples.
        t0: Start (s).
        t1: End (s).

    Returns:
        Sum of the distances between consecutive samples within ``[t0, t1]``.
    """
    pts = [(x, y) for (t, x, y, _) in samples if t0 <= t <= t1]
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:], strict=False))


def period_stats(stamps: list[float], nominal: float = 0.05) -> dict[str, float]:
    """Rate and period-error statistics of a stamp series.

    Args:
        stamps: Increasing times (s).
        nominal: Nominal period (s).

    Returns:
        ``rate_hz``, ``mean_period``, ``p99_abs_period_error``, ``max_period``, ``count``; always
        all five keys, zeros (and ``count`` 0) when fewer than two increasing stamps were recorded.
    """
    return segment_period_stats([stamps], nominal)


def segment_period_stats(segments: list[list[float]], nominal: float = 0.05) -> dict[str, float]:
    """:func:`period_stats` over several series, without the gaps between them.

    The periods are taken within each segment (e.g. one goal's commands); the time from the end of
    one segment to the start of the next is not a period of the control loop.

    Args:
        segments: Series of increasing times (s).
        nominal: Nominal period (s).

    Returns:
        The keys of :func:`period_stats`.
    """
    periods = sorted(
        b - a for stamps in segments for a, b in zip(stamps, stamps[1:], strict=False) if b > a
    )
    if not periods:
        return {
            "rate_hz": 0.0,
            "mean_period": 0.0,
            "p99_abs_period_error": 0.0,
            "max_period": 0.0,
            "count": 0,
        }
    errors = sorted(abs(p - nominal) for p in periods)
    mean = sum(periods) / len(periods)
    return {
        "rate_hz": 1.0 / mean,
        "mean_period": mean,
        "p99_abs_period_error": errors[min(len(errors) - 1, int(0.99 * len(errors)))],
        "max_period": periods[-1],
        "count": len(periods),
    }


def result_totals(client_log: str) -> list[dict[str, float]]:
    """Parse the per-goal results the client logged.

    Args:
        client_log: The client's output.

    Returns:
        ``[{"total_distance": ..., "elapsed_time": ...}, ...]`` for each succeeded goal.
    """
    import re

    pattern = re.compile(
        r"Goal (\d+)/\d+ succeeded\. total_distance=([\d.]+), elapsed_time=([\d.]+)s"
    )
    return [
        {"goal": int(m[1]), "total_distance": float(m[2]), "elapsed_time": float(m[3])}
        for m in pattern.finditer(client_log)
    ]


def analyse(record: MissionRecord, tolerance: float = 0.10) -> dict[str, Any]:
    """Per-goal and overall numbers of a mission run.

    Args:
        record: The run.
        tolerance: Goal tolerance (m) that separates phase 1 and phase 2 feedback.

    Returns:
        A JSON-serialisable report.
    """
    goals = load_goals()
    totals = result_totals(record.client_log)
    per_goal = []
    for i, window in enumerate(record.goals):
        if window.end is None or i >= len(goals):
            continue
        gx, gy, gh = goals[i]
        _, x, y, yaw = _sample_at(record.ground_truth, window.end)
        _, ox, oy, oyaw = _sample_at(record.odometry, window.end) if record.odometry else (0,) * 4
        fb = [(t, d) for (t, gid, d) in record.feedback if gid == window.goal_id]
        phase1 = [t for (t, d) in fb if d > tolerance]
        phase2 = [t for (t, d) in fb if d <= tolerance]
        stamps = [t for t in record.cmd_stamps if window.start <= t <= window.end]
        entry = {
            "goal": i + 1,
            "target": {"x": gx, "y": gy, "final_heading": gh},
            "status": window.status,
            "sim_duration_s": window.end - window.start,
            "wall_duration_s": (window.wall_end or window.wall_start) - window.wall_start,
            "ground_truth_path_m": path_length(record.ground_truth, window.start, window.end),
            "odometry_path_m": path_length(record.odometry, window.start, window.end),
            "final_position_error_m": math.hypot(gx - x, gy - y),
            "final_yaw_error_rad": abs(math.atan2(math.sin(gh - yaw), math.cos(gh - yaw))),
            "odometry_final_position_error_m": math.hypot(gx - ox, gy - oy),
            "odometry_final_yaw_error_rad": abs(
                math.atan2(math.sin(gh - oyaw), math.cos(gh - oyaw))
            ),
            "feedback_rate_phase1_hz": period_stats(phase1, 0.5)["rate_hz"],
            "feedback_rate_phase2_hz": period_stats(phase2, 0.5)["rate_hz"],
            "cmd_vel": period_stats(stamps),
        }
        if i < len(totals):
            entry.update(
                {
                    "result_total_distance_m": totals[i]["total_distance"],
                    "result_elapsed_time_s": totals[i]["elapsed_time"],
                }
            )
        per_goal.append(entry)
    # Per goal: the pause between one goal's end and the next goal's start is not a period.
    in_goal = [
        [t for t in record.cmd_stamps if w.start <= t <= w.end]
        for w in record.goals
        if w.end is not None
    ]
    return {
        "client_exit_status": record.client_rc,
        "wall_duration_s": record.wall_duration,
        "goals": per_goal,
        "cmd_vel": segment_period_stats(in_goal),
    }


def write_outputs(record: MissionRecord, report: dict[str, Any], out_dir: Path) -> Path:
    """Write the JSON report and the PNG plot.

    Args:
        record: The run.
        report: The output of :func:`analyse`.
        out_dir: Output folder.

    Returns:
        Path of the PNG.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (out_dir / "report.json").write_text(json.dumps(report, indent=2), encoding="utf-8")
    (out_dir / "record.json").write_text(
        json.dumps({k: v for k, v in asdict(record).items() if k.endswith("_log") is False}),
        encoding="utf-8",
    )
    fig, ax = plt.subplots(figsize=(8, 8))
    if record.ground_truth:
        ax.plot(
            [s[1] for s in record.ground_truth],
            [s[2] for s in record.ground_truth],
            "k-",
            lw=2.0,
            label="ground truth",
        )
    if record.odometry:
        ax.plot(
            [s[1] for s in record.odometry],
            [s[2] for s in record.odometry],
            "--",
            color="orange",
            lw=1.2,
            label="odometry/filtered",
        )
    for (gx, gy, gh), color, name in zip(
        load_goals(), ("red", "green", "blue"), ("goal1", "goal2", "goal3"), strict=False
    ):
        ax.add_patch(plt.Circle((gx, gy), 0.25, color=color, alpha=0.35))
        ax.plot(gx, gy, "o", color=color, label=name)
        ax.arrow(gx, gy, 0.8 * math.cos(gh), 0.8 * math.sin(gh), head_width=0.15, color="black")
    ax.plot(0.0, 0.0, "ks", label="start")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m, odom)")
    ax.set_ylabel("y (m, odom)")
    ax.set_title("GP2 mission on the Drake sim")
    ax.legend(loc="upper right")
    png = out_dir / "gp2_mission.png"
    fig.savefig(png, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return png


def isolated_env(domain_id: int) -> dict[str, str]:
    """Environment for a mission on its own ROS domain and localhost discovery.

    Args:
        domain_id: Domain to use, reserved by the caller with ``sim_drake.domain``.

    Returns:
        A copy of ``os.environ`` with ROS_DOMAIN_ID and the discovery range set.
    """
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env
