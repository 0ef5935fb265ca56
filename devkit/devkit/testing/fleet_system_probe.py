"""Test support for the fleet system tests: observe ground truth, commands and /clock.

Used by the system tests in ``tests/``. A :class:`Watch` node records, per robot namespace,
``ground_truth/odom`` (with its sim stamp), ``cmd_vel`` (with the wall time of arrival) and the
action status, while a background thread spins it, so the test's main thread can run and poll
``fleet`` subprocesses.
"""

import math
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml
from action_msgs.msg import GoalStatusArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from devkit.testing.spin import wait_until
from group_gp2.quaternion import yaw_from_quaternion
from sim_drake import processes
from sim_drake.rosbot import DiffDriveParams

#: The sim's braking limit (m/s², diff_drive_controller's |dv/dt|) and command timeout (s).
BRAKE_DECEL = DiffDriveParams().max_linear_acceleration
CMD_VEL_TIMEOUT = DiffDriveParams().cmd_vel_timeout
#: Planar speed (m/s) below which a robot counts as at rest.
REST_SPEED = 0.01
#: Sim-time slack (s) on a braking bound: the command's delivery into a sim that runs behind its
#: schedule on a loaded machine (measured up to 0.26 s of wall time at 1x), the 100 Hz controller
#: update, the wheel servo's 20 ms time constant and the 20 Hz ground-truth sampling.
BRAKE_SLACK = 1.0


@dataclass(frozen=True)
class Truth:
    """A ground-truth sample.

    Attributes:
        t: Sim stamp (s).
        x: x (m).
        y: y (m).
        yaw: Heading (rad).
        v: Planar speed (m/s).
    """

    t: float
    x: float
    y: float
    yaw: float
    v: float


@dataclass(frozen=True)
class Command:
    """A cmd_vel sample.

    Attributes:
        wall: Wall time of arrival.
        stamp: Header stamp (s, sim time).
        v: Linear x.
        w: Angular z.
    """

    wall: float
    stamp: float
    v: float
    w: float


class Watch(Node):
    """Records ground truth, commands and the sim clock for a set of namespaces."""

    def __init__(self, context: Context, namespaces: list[str]) -> None:
        """Subscribe and start spinning in a thread.

        Args:
            context: rclpy context on the test's domain.
            namespaces: Robot namespaces.
        """
        super().__init__("fleet_test_watch", context=context)
        self.truth: dict[str, list[Truth]] = {ns: [] for ns in namespaces}
        self.cmds: dict[str, list[Command]] = {ns: [] for ns in namespaces}
        self.sim_time = 0.0
        #: Per namespace: (wall, sim time, statuses) of each navigate_to_goal status message.
        self.goal_status: dict[str, list[tuple[float, float, list[int]]]] = {
            ns: [] for ns in namespaces
        }
        #: Per namespace: goal id (hex) -> acceptance stamp (s) on the server's own sim clock.
        self.accepted: dict[str, dict[str, float]] = {ns: {} for ns in namespaces}
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        for ns in namespaces:
            self.create_subscription(Odometry, f"{ns}/ground_truth/odom", self._truth(ns), qos)
            self.create_subscription(TwistStamped, f"{ns}/cmd_vel", self._cmd(ns), qos)
            # Transient local like the action server's status publisher: a late match still
            # gets the latest array, and every array lists all goals kept by the server.
            self.create_subscription(
                GoalStatusArray,
                f"{ns}/navigate_to_goal/_action/status",
                self._status(ns),
                QoSProfile(
                    depth=50,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                ),
            )
        self.create_subscription(Clock, "/clock", self._on_clock, 10)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        """Spin until closed."""
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def _on_clock(self, msg: Clock) -> None:
        """Keep the latest sim time."""
        self.sim_time = msg.clock.sec + 1e-9 * msg.clock.nanosec

    def _truth(self, ns: str) -> Callable[[Odometry], None]:
        """The ``ground_truth/odom`` callback of namespace ``ns``: appends a :class:`Truth`."""

        def record(msg: Odometry) -> None:
            """Append one sample."""
            q = msg.pose.pose.orientation
            yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
            t = msg.twist.twist.linear
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            p = msg.pose.pose.position
            self.truth[ns].append(Truth(stamp, p.x, p.y, yaw, math.hypot(t.x, t.y)))

        return record

    def _cmd(self, ns: str) -> Callable[[TwistStamped], None]:
        """The ``cmd_vel`` callback of namespace ``ns``: appends a :class:`Command`."""

        def record(msg: TwistStamped) -> None:
            """Append one command with its wall time of arrival."""
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            self.cmds[ns].append(
                Command(time.time(), stamp, msg.twist.linear.x, msg.twist.angular.z)
            )

        return record

    def _status(self, ns: str) -> Callable[[GoalStatusArray], None]:
        """The action-status callback of namespace ``ns``: appends to :attr:`goal_status`."""

        def record(msg: GoalStatusArray) -> None:
            """Append the statuses with the wall and sim time of arrival."""
            codes = [s.status for s in msg.status_list]
            self.goal_status[ns].append((time.time(), self.sim_time, codes))
            for s in msg.status_list:
                stamp = s.goal_info.stamp.sec + 1e-9 * s.goal_info.stamp.nanosec
                self.accepted[ns][bytes(s.goal_info.goal_id.uuid).hex()] = stamp

        return record

    def truth_at(self, ns: str, sim_time: float) -> Truth:
        """The last ground-truth sample stamped at or before ``sim_time``.

        Chosen by the sample's sim stamp, not by its arrival: on a loaded machine this node's
        spin thread can receive samples half a second of sim time late, and a sample picked by
        arrival then shows the robot before it had finished turning.

        Args:
            ns: Namespace.
            sim_time: Sim time (s), e.g. a report's ``finished_ros``.

        Returns:
            The sample.
        """
        before = [s for s in self.truth[ns] if s.t <= sim_time]
        return before[-1] if before else self.truth[ns][0]

    def rest_poses(self, ns: str, goal_ids: list[str]) -> list[Truth]:
        """Where the robot rested after each of its goals, by the server's own stamps.

        A goal's rest pose is the truth at the server's acceptance of the robot's next goal (its
        result came first, and the next goal's commands come later), or the last sample for the
        robot's last goal. The next goal is the next one the server accepted, whichever it is: a
        goal the dispatcher inserted between two of the mission's (a traffic side-step) ends the
        rest too. Unlike a report's ``finished_ros``, read from the runner's clock, the
        acceptance stamp cannot lag behind the result when the runner is starved.

        Args:
            ns: Robot namespace.
            goal_ids: The robot's goal ids (hex, report order) as the runner recorded them.

        Returns:
            One truth sample per goal.
        """
        accepted = sorted(self.accepted[ns].values())
        last = self.truth[ns][-1].t
        stamps = [
            next((t for t in accepted if t > self.accepted[ns][g]), last) for g in goal_ids
        ]
        return [self.truth_at(ns, t) for t in stamps]

    def driving(self, ns: str, speed: float = 0.3) -> bool:
        """Whether the robot drives and this node already receives its commands.

        A robot can be fast within a fraction of a second of its goal, before this node has
        matched the new server's ``cmd_vel`` publisher; a check on its commands needs both.

        Args:
            ns: Robot namespace.
            speed: Planar speed (m/s) the robot must exceed in one of its last five samples.

        Returns:
            True when both hold.
        """
        fast = any(s.v > speed for s in self.truth[ns][-5:])
        return fast and any(c.v != 0.0 for c in self.cmds[ns])

    def close(self) -> None:
        """Stop spinning and destroy the node."""
        self._stop.set()
        self._thread.join(5)
        self._executor.shutdown()
        self.destroy_node()


def rest_time(samples: list[Truth], after: float, hold: float = 0.5) -> float | None:
    """Sim stamp from which a robot stays at rest, looking only at samples after ``after``.

    Args:
        samples: Ground-truth samples of one robot in arrival order.
        after: Sim time (s) from which to look, e.g. the stamp of its zero command.
        hold: Sim seconds the rest must have lasted up to the newest sample.

    Returns:
        The stamp of the first sample after ``after`` from which every later sample is slower
        than :data:`REST_SPEED`, or None when the robot has not been at rest for ``hold``.
    """
    later = sorted((s for s in samples if s.t >= after), key=lambda s: s.t)
    if not later or later[-1].v >= REST_SPEED:
        return None
    k = len(later) - 1
    while k > 0 and later[k - 1].v < REST_SPEED:
        k -= 1
    return later[k].t if later[-1].t - later[k].t >= hold else None


def braking_bound(speed: float, delay: float = 0.0) -> float:
    """Sim seconds a robot may take to come to rest from ``speed`` once its command stops.

    Args:
        speed: Planar speed (m/s) when the stop was commanded.
        delay: Extra sim seconds before the sim brakes (e.g. its cmd_vel timeout when the
            commanding server died instead of sending a zero command).

    Returns:
        ``delay + speed / BRAKE_DECEL + BRAKE_SLACK``.
    """
    return delay + speed / BRAKE_DECEL + BRAKE_SLACK


def log_tail(path: Path) -> str:
    """Tail of a log file for assertion messages.

    Args:
        path: The file.

    Returns:
        Its last 3000 characters.
    """
    return path.read_text(errors="replace")[-3000:] if path.exists() else "(no log)"


def runner_args(mission: Path, report: Path, *extra: str) -> list[str]:
    """Arguments of `fleet runner` (no bring-up) against a sim and servers the test started.

    Args:
        mission: Mission file.
        report: Report path.
        *extra: More arguments.

    Returns:
        The argument list.
    """
    return ["runner", str(mission), "--use-sim-time", "--no-view", "--report", str(report),
            "--server-timeout", "40", *extra]  # fmt: skip


def write_mission(path: Path, robots: list[dict], goals: dict, **defaults: object) -> Path:
    """Write a mission file.

    Args:
        path: Destination.
        robots: Robot entries.
        goals: Goals by robot name.
        **defaults: Mission defaults.

    Returns:
        The path.
    """
    doc = {"name": path.stem, "defaults": defaults, "robots": robots, "goals": goals}
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def robots_mission(path: Path, robots: list[tuple[str, float, float]], **extra: object) -> Path:
    """Write a mission with robots only (the work comes from clients).

    Args:
        path: Destination; its stem is the mission's name.
        robots: ``(name, x, y)`` per robot, namespace ``/<name>``, yaw 0.
        **extra: More top-level keys (``workspace``...).

    Returns:
        The path.
    """
    doc = {
        "name": path.stem,
        "robots": [
            {"name": n, "namespace": f"/{n}", "start": {"x": x, "y": y, "yaw": 0.0}}
            for n, x, y in robots
        ],
        **extra,
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def fleet(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    """Start ``fleet`` (python -m fleet.cli) with output to a log file.

    Started with ``sim_drake.processes.start``: its own process group, SIGTERMed by Linux if the
    test process dies, so a timed-out test leaves no fleet behind.

    Args:
        args: CLI arguments.
        env: Environment (the test's ROS domain).
        log: Log file (replaced).

    Returns:
        The process; the test waits for it or signals it.
    """
    return processes.start([sys.executable, "-m", "fleet.cli", *args], log, env)


def wait_for(
    predicate: Callable[[], bool], timeout: float, proc: subprocess.Popen | None = None
) -> bool:
    """Poll until ``predicate()`` holds, ``timeout`` passes or ``proc`` exits.

    Args:
        predicate: Condition.
        timeout: Bound (s).
        proc: Process whose exit ends the wait early.

    Returns:
        Whether the predicate held.
    """
    return wait_until(
        predicate,
        timeout,
        lambda: time.sleep(0.05),
        give_up=lambda: proc is not None and proc.poll() is not None,
    )


def kill_left(*procs: subprocess.Popen | None) -> None:
    """Kill the processes a test started that still run (its ``finally``).

    Args:
        *procs: The processes, None for one that was never started.
    """
    for p in procs:
        if p is not None and p.poll() is None:
            p.kill()


def _first_zero(watch: Watch, ns: str, asked: float) -> Command | None:
    """The first zero command of ``ns`` after wall time ``asked``, or None."""
    return next((c for c in watch.cmds[ns] if c.wall >= asked and c.v == 0.0 and c.w == 0.0), None)


def _rested(watch: Watch, ns: str, asked: float) -> bool:
    """Whether a zero command came after ``asked`` and the robot's rest after it began."""
    zero = _first_zero(watch, ns, asked)
    return zero is not None and rest_time(watch.truth[ns], zero.stamp) is not None


def assert_stops(watch: Watch, ns: str, asked: float) -> None:
    """After wall time ``asked`` the robot gets a zero command and rests within the braking bound.

    Measured on sim time: from the zero command's stamp to the first ground-truth sample of the
    rest that follows (``rest_time``), against ``braking_bound`` of the speed it had then.

    Args:
        watch: The watch of the robot.
        ns: Its namespace.
        asked: Wall time (``time.time()``) the stop was asked for.

    Raises:
        AssertionError: No zero command and rest within 30 s, or a rest later than the bound.
    """
    assert wait_for(lambda: _rested(watch, ns, asked), 30), watch.truth[ns][-3:]
    stop = _first_zero(watch, ns, asked)
    speed = watch.truth_at(ns, stop.stamp).v
    took = rest_time(watch.truth[ns], stop.stamp) - stop.stamp
    assert speed > 0.1 and took <= braking_bound(speed), (speed, took)
