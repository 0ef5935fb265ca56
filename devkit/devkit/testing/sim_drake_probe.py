"""Test support: start ``drake_sim`` as a subprocess and observe it with a real rclpy node.

Used by the sim_drake tests (``from devkit.testing.sim_drake_probe import Probe, running_sim``).
"""

import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from devkit.testing.spin import spin_until
from group_gp2.quaternion import yaw_from_quaternion
from sim_drake.processes import start, stop


@dataclass(frozen=True)
class Sample:
    """One planar odometry sample.

    Attributes:
        t: Header stamp in s of simulation time.
        x: Position x in m.
        y: Position y in m.
        yaw: Heading in rad.
        v: Body linear speed in m/s.
        w: Yaw rate in rad/s.
    """

    t: float
    x: float
    y: float
    yaw: float
    v: float
    w: float


def sample_of(msg: Odometry) -> Sample:
    """Convert an Odometry message into a planar sample.

    Args:
        msg: The message.

    Returns:
        The sample.
    """
    q = msg.pose.pose.orientation
    # Decoded the way the GP2 server decodes it (DESIGN §2), which also checks the quaternion order.
    yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
    return Sample(
        msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
        msg.pose.pose.position.x,
        msg.pose.pose.position.y,
        yaw,
        msg.twist.twist.linear.x,
        msg.twist.twist.angular.z,
    )


@contextmanager
def running_sim(
    env: dict[str, str],
    log_path: Path,
    parameters: dict[str, object] | None = None,
    command: list[str] | None = None,
) -> Iterator[subprocess.Popen]:
    """Run ``python -m sim_drake.node`` (or ``command``) until the block ends, then stop it.

    The sim runs in its own process group and is stopped with ``sim_drake.processes.stop``
    (SIGINT, then SIGTERM and SIGKILL after 10 s each).

    Args:
        env: Environment of the test's ROS domain.
        log_path: File that receives the sim's stdout and stderr.
        parameters: ``--ros-args -p`` parameters.
        command: Executable to run instead of ``python -m sim_drake.node``.

    Yields:
        The running process.
    """
    args = list(command or [sys.executable, "-m", "sim_drake.node"]) + ["--ros-args"]
    for name, value in (parameters or {}).items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        args += ["-p", f"{name}:={text}"]
    proc = start(args, log_path, env)
    try:
        yield proc
    finally:
        stop(proc, timeout=10.0)


class Probe(Node):
    """Listens to /clock and the robots' odometry, and publishes their cmd_vel."""

    def __init__(self, context: Context, namespaces: list[str]) -> None:
        """Create subscriptions and publishers for every namespace.

        Args:
            context: The test's rclpy context.
            namespaces: Robot namespaces ("" = root).
        """
        super().__init__("sim_probe", context=context)
        self.executor_ = SingleThreadedExecutor(context=context)
        self.executor_.add_node(self)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # Deep reader queues: on the shared machine this process can be starved for a moment, and
        # the DDS threads keep receiving into the reader's history; depth 10 would drop samples.
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.now = 0.0
        self.clock_stamps: list[float] = []
        self.odom: dict[str, list[Sample]] = {ns: [] for ns in namespaces}
        self.truth: dict[str, list[Sample]] = {ns: [] for ns in namespaces}
        self.frames: dict[str, tuple[str, str]] = {}
        self.cmd_pubs = {
            ns: self.create_publisher(TwistStamped, f"{ns}/cmd_vel", reliable) for ns in namespaces
        }
        self.create_subscription(Clock, "/clock", self._on_clock, deep)
        for ns in namespaces:
            self.create_subscription(
                Odometry, f"{ns}/odometry/filtered", self._recorder(self.odom[ns], ns), deep
            )
            self.create_subscription(
                Odometry, f"{ns}/ground_truth/odom", self._recorder(self.truth[ns], None), deep
            )

    def _on_clock(self, msg: Clock) -> None:
        """Track the simulation time.

        Args:
            msg: The clock message.
        """
        self.now = msg.clock.sec + 1e-9 * msg.clock.nanosec
        self.clock_stamps.append(self.now)

    def _recorder(self, samples: list[Sample], ns: str | None) -> Callable[[Odometry], None]:
        """Make a callback that appends samples (and remembers the frames of odometry).

        Args:
            samples: Where to append.
            ns: Namespace whose frame ids to remember, or None.

        Returns:
            The callback.
        """

        def record(msg: Odometry) -> None:
            """Append one sample.

            Args:
                msg: The odometry message.
            """
            samples.append(sample_of(msg))
            if ns is not None:
                self.frames[ns] = (msg.header.frame_id, msg.child_frame_id)

        return record

    def spin_until(self, done: Callable[[], bool], wall_timeout: float) -> None:
        """Spin until ``done()`` holds.

        Args:
            done: The condition.
            wall_timeout: Wall seconds before failing.

        Raises:
            AssertionError: On timeout.
        """
        assert spin_until(self.executor_, done, wall_timeout, period=0.01), (
            "timed out waiting for the simulation"
        )

    def wait_ready(self, wall_timeout: float = 20.0) -> None:
        """Wait until /clock, every robot's odometry and ground truth arrive and cmd_vel is matched.

        The clock is waited for too: commands are stamped from it, and on a loaded machine its
        subscription can match after the odometry's (a zero stamp would mean "now").

        Args:
            wall_timeout: Wall seconds before failing.
        """
        self.spin_until(
            lambda: (
                self.now > 0.0
                and all(self.odom.values())
                and all(self.truth.values())
                and all(p.get_subscription_count() > 0 for p in self.cmd_pubs.values())
            ),
            wall_timeout,
        )

    def publish(self, ns: str, v: float, w: float, stamp: float | None) -> None:
        """Publish one command.

        Args:
            ns: Robot namespace.
            v: Linear velocity in m/s.
            w: Angular velocity in rad/s.
            stamp: Header stamp in s of sim time; None leaves it zero ("now").
        """
        msg = TwistStamped()
        if stamp is not None:
            assert stamp > 0.0, "a stamp must be positive (zero means now)"
            msg.header.stamp.sec = int(stamp)
            msg.header.stamp.nanosec = round((stamp - int(stamp)) * 1e9) % 1_000_000_000
        msg.twist.linear.x = v
        msg.twist.angular.z = w
        self.cmd_pubs[ns].publish(msg)

    def drive(
        self,
        commands: dict[str, tuple[float, float]],
        duration: float,
        zero_stamp: bool = False,
        stamp_offset: float = 0.0,
        wall_timeout: float = 30.0,
    ) -> tuple[float, float]:
        """Publish commands at 20 Hz of sim time for ``duration`` sim seconds.

        Args:
            commands: (v, w) per namespace.
            duration: Sim seconds to keep publishing.
            zero_stamp: Leave the stamps zero (the controller reads them as "now").
            stamp_offset: Added to the current sim time in the stamp (negative = old command).
            wall_timeout: Wall seconds before failing.

        Returns:
            Sim times of the first and the last command.
        """
        start = last = self.now
        next_time = start
        deadline = time.monotonic() + wall_timeout
        while self.now < start + duration:
            assert time.monotonic() < deadline, "timed out driving the simulation"
            if self.now >= next_time:
                for ns, (v, w) in commands.items():
                    self.publish(ns, v, w, None if zero_stamp else self.now + stamp_offset)
                last = self.now
                next_time += 0.05
            self.executor_.spin_once(timeout_sec=0.005)
        return start, last

    def wait_sim(self, duration: float, wall_timeout: float = 30.0) -> None:
        """Spin while ``duration`` seconds of sim time pass.

        Args:
            duration: Sim seconds.
            wall_timeout: Wall seconds before failing.
        """
        until = self.now + duration
        self.spin_until(lambda: self.now >= until, wall_timeout)

    def close(self) -> None:
        """Destroy the node and its executor."""
        self.executor_.shutdown()
        self.destroy_node()


def at(samples: list[Sample], t: float) -> Sample:
    """The first sample stamped at or after ``t``.

    Args:
        samples: Samples in time order.
        t: Sim time in s.

    Returns:
        The sample.
    """
    return next(s for s in samples if s.t >= t - 1e-9)


@contextmanager
def ready_probe(context: Context, namespaces: list[str]) -> Iterator[Probe]:
    """A :class:`Probe` that has seen every robot of a running sim, destroyed when the block ends.

    Args:
        context: The test's rclpy context.
        namespaces: Robot namespaces ("" = root).

    Yields:
        The probe, after :meth:`Probe.wait_ready`.
    """
    probe = Probe(context, namespaces)
    try:
        probe.wait_ready()
        yield probe
    finally:
        probe.close()
