"""Shared helpers of the group_gp2 tests: a DDS harness around a real NavigateToGoal server.

The harness publishes ``odometry/filtered`` itself over real middleware (the pose is whatever the
test sets, teleported; there is no simulator here), records every ``cmd_vel`` message and talks to
the server through a real ``ActionClient``.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from group_gp2.controller import wrap_angle
from group_gp2.navigate_to_goal_server import NavigateToGoalServer
from group_gp2.quaternion import quaternion_from_yaw
from group_gp2_interfaces.action import NavigateToGoal

PACKAGE_DIR = Path(__file__).resolve().parents[1]
REPO_DIR = PACKAGE_DIR.parent
GOALS_FILE = PACKAGE_DIR / "config" / "goals.yaml"


def make_odometry(x: float, y: float, yaw: float) -> Odometry:
    """Build an Odometry message for a planar pose.

    Returns:
        The message, frame ``odom`` / ``base_link``.
    """
    msg = Odometry()
    msg.header.frame_id = "odom"
    msg.child_frame_id = "base_link"
    msg.pose.pose.position.x = float(x)
    msg.pose.pose.position.y = float(y)
    qx, qy, qz, qw = quaternion_from_yaw(yaw)
    msg.pose.pose.orientation.x = qx
    msg.pose.pose.orientation.y = qy
    msg.pose.pose.orientation.z = qz
    msg.pose.pose.orientation.w = qw
    return msg


@dataclass
class ObservedGoal:
    """What the harness saw of one goal.

    Attributes:
        handle: The client goal handle once the server answered.
        response_time: Wall time of the goal response.
        feedback: (wall time, feedback) pairs.
        result: The GetResult response once it arrived.
    """

    handle: ClientGoalHandle | None = None
    response_time: float | None = None
    feedback: list[tuple[float, NavigateToGoal.Feedback]] = field(default_factory=list)
    result: object | None = None

    @property
    def answered(self) -> bool:
        """True once the server accepted or rejected the goal."""
        return self.response_time is not None

    @property
    def accepted(self) -> bool:
        """True when the server accepted the goal."""
        return self.handle is not None and self.handle.accepted


class ServerHarness:
    """A NavigateToGoal server and a test node on one SingleThreadedExecutor."""

    def __init__(
        self,
        context: Context,
        namespace: str = "",
        overrides: dict[str, float | bool] | None = None,
        start_server: bool = True,
    ) -> None:
        """Create the server (optional), the odometry publisher, the cmd_vel recorder, a client.

        Args:
            context: The test's rclpy context.
            namespace: Namespace of both nodes (``""`` = root).
            overrides: Server parameter overrides.
            start_server: False to talk to a server in another process.
        """
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.server: NavigateToGoalServer | None = None
        if start_server:
            self.server = NavigateToGoalServer(
                context=context,
                namespace=namespace,
                parameter_overrides=[Parameter(k, value=v) for k, v in (overrides or {}).items()],
            )
            self.executor.add_node(self.server)
        self.node: Node = rclpy.create_node(
            "gp2_test_harness", namespace=namespace, context=context
        )
        self.executor.add_node(self.node)
        self.pose: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
        self.odom_pub = self.node.create_publisher(Odometry, "odometry/filtered", 10)
        self.cmds: list[tuple[float, TwistStamped]] = []
        self.node.create_subscription(TwistStamped, "cmd_vel", self._on_cmd, 50)
        self.node.create_timer(0.05, self._publish_odometry)
        self.client = ActionClient(self.node, NavigateToGoal, "navigate_to_goal")

    def _on_cmd(self, msg: TwistStamped) -> None:
        """Record a velocity command with its arrival time."""
        self.cmds.append((time.monotonic(), msg))

    def _publish_odometry(self) -> None:
        """Publish the current test pose at 20 Hz (nothing while ``pose`` is None)."""
        if self.pose is not None:
            self.odom_pub.publish(make_odometry(*self.pose))

    def spin_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``condition()`` holds or ``timeout`` seconds pass."""
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return condition()

    def spin_for(self, seconds: float) -> None:
        """Spin for a fixed time."""
        self.spin_until(lambda: False, seconds)

    def wait_ready(self, timeout: float = 15.0) -> None:
        """Wait until the action server and the cmd_vel / feedback topics are matched."""
        feedback_topic = self.node.resolve_topic_name("navigate_to_goal") + "/_action/feedback"
        cmd_topic = self.node.resolve_topic_name("cmd_vel")
        ok = self.spin_until(
            lambda: (
                self.client.server_is_ready()
                and self.node.count_publishers(feedback_topic) > 0
                and self.node.count_publishers(cmd_topic) > 0
            ),
            timeout,
        )
        assert ok, "action server / topics not discovered in time"
        # The server's odometry subscription must match ours before goals rely on it.
        odom_topic = self.node.resolve_topic_name("odometry/filtered")
        assert self.spin_until(lambda: self.node.count_subscribers(odom_topic) > 0, timeout)

    def send_goal(self, x: float, y: float, heading: float) -> ObservedGoal:
        """Send a goal asynchronously and record its response, feedback and result.

        Returns:
            The record, filled in while the executor spins.
        """
        record = ObservedGoal()
        goal = NavigateToGoal.Goal(final_heading=float(heading))
        goal.goal_position.x = float(x)
        goal.goal_position.y = float(y)

        def on_feedback(msg: NavigateToGoal.Impl.FeedbackMessage) -> None:
            """Record feedback."""
            record.feedback.append((time.monotonic(), msg.feedback))

        def on_result(future: rclpy.task.Future) -> None:
            """Record the result."""
            record.result = future.result()

        def on_response(future: rclpy.task.Future) -> None:
            """Record the goal response and ask for the result."""
            record.handle = future.result()
            record.response_time = time.monotonic()
            if record.handle.accepted:
                record.handle.get_result_async().add_done_callback(on_result)

        future = self.client.send_goal_async(goal, feedback_callback=on_feedback)
        future.add_done_callback(on_response)
        return record

    def send_accepted(
        self, x: float, y: float, heading: float, timeout: float = 5.0
    ) -> ObservedGoal:
        """Send a goal and spin until the server has accepted it (the test fails otherwise).

        Args:
            x: Goal x (m, odom frame).
            y: Goal y (m, odom frame).
            heading: Final heading (rad).
            timeout: Wall seconds the acceptance may take.

        Returns:
            The record of the accepted goal, filled in further while the executor spins.
        """
        record = self.send_goal(x, y, heading)
        assert self.spin_until(lambda: record.answered and record.accepted, timeout), (
            f"goal ({x}, {y}, {heading}) not accepted within {timeout} s"
        )
        return record

    def wait_result(self, record: ObservedGoal, timeout: float = 5.0) -> int:
        """Spin until the goal's result arrives (the test fails otherwise); return its status code.

        Args:
            record: A goal sent with :meth:`send_goal` or :meth:`send_accepted`.
            timeout: Wall seconds the result may take.
        """
        assert self.spin_until(lambda: record.result is not None, timeout), (
            f"no result within {timeout} s"
        )
        return record.result.status

    def assert_stopped(self, message: str = "the last command must be a stop") -> None:
        """Spin 0.2 s more, then check that the last ``cmd_vel`` received is the zero command."""
        self.spin_for(0.2)
        assert is_zero(self.cmds[-1][1]), message

    def cmds_after(self, t: float) -> list[TwistStamped]:
        """Commands that arrived after wall time ``t``."""
        return [m for (ts, m) in self.cmds if ts > t]

    def close(self) -> None:
        """Destroy everything the harness created."""
        self.client.destroy()
        if self.server is not None:
            self.executor.remove_node(self.server)
            self.server.destroy_node()
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()


def is_zero(cmd: TwistStamped) -> bool:
    """Tell whether a command is the zero-velocity stop.

    Returns:
        True when every velocity component is zero.
    """
    t = cmd.twist
    return all(
        v == 0.0
        for v in (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)
    )


def stamp_sec(cmd: TwistStamped) -> float:
    """Header stamp of a command in seconds."""
    return cmd.header.stamp.sec + cmd.header.stamp.nanosec * 1e-9


def rate_stats(times: list[float]) -> tuple[float, float]:
    """Mean rate and largest period of a series of event times.

    Returns:
        (rate in Hz, maximum period in s).
    """
    periods = [b - a for a, b in zip(times, times[1:], strict=False)]
    mean = sum(periods) / len(periods)
    return 1.0 / mean, max(periods)


def python_module_cmd(module: str, *ros_args: str) -> list[str]:
    """Command line that runs a module with the current interpreter and ROS arguments."""
    cmd = [sys.executable, "-m", module]
    if ros_args:
        cmd += ["--ros-args", *ros_args]
    return cmd


def start_process(cmd: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    """Start a subprocess whose stdout and stderr go to ``log``."""
    handle = open(log, "w", encoding="utf-8")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(cmd, env=env, stdout=handle, stderr=subprocess.STDOUT, cwd=REPO_DIR)


def stop_process(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    """Stop a subprocess with SIGINT, then SIGKILL if it does not exit."""
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return proc.returncode


def yaw_error(a: float, b: float) -> float:
    """Absolute wrapped difference of two angles."""
    return abs(wrap_angle(a - b))


def sim_available() -> bool:
    """Tell whether the sim_drake package is importable.

    Returns:
        True when ``sim_drake.node`` can be imported.
    """
    try:
        import sim_drake.node  # noqa: F401
    except ImportError:
        return False
    return True


class ScriptedClock:
    """A stand-in simulator clock: ``/clock`` published from the harness node at 100 Hz.

    Sim time advances by ``rate * 10 ms`` per tick while running. :meth:`pause` stops it with the
    publisher still in the graph (a paused or SIGSTOPped simulator); :meth:`destroy` removes the
    publisher (the simulator is gone). ``published`` holds the wall time of every message, so a
    test can see where a starved test process stopped the clock itself.
    """

    def __init__(self, node: Node, rate: float = 1.0, start: float = 1.0) -> None:
        """Create the publisher and the 100 Hz timer on the harness node.

        Args:
            node: The harness node (not on sim time).
            rate: Sim seconds per wall second.
            start: Initial sim time (s).
        """
        from rosgraph_msgs.msg import Clock

        self._msg_type = Clock
        self.node = node
        self.rate = rate
        self.t = start
        self.running = True
        self.published: list[float] = []
        self.publisher = node.create_publisher(Clock, "/clock", 10)
        self._timer = node.create_timer(0.01, self._tick)

    def _tick(self) -> None:
        """Advance and publish sim time while running."""
        if not self.running or self.publisher is None:
            return
        self.t += 0.01 * self.rate
        msg = self._msg_type()
        msg.clock.sec = int(self.t)
        msg.clock.nanosec = int((self.t % 1.0) * 1e9)
        self.publisher.publish(msg)
        self.published.append(time.monotonic())

    def pause(self) -> None:
        """Stop advancing; the publisher stays."""
        self.running = False

    def resume(self) -> None:
        """Advance again from where it stopped."""
        self.running = True

    def destroy(self) -> None:
        """Stop and remove the publisher from the graph."""
        self.running = False
        if self.publisher is not None:
            self.node.destroy_publisher(self.publisher)
            self.publisher = None
