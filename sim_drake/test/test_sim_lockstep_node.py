"""The sim's lockstep mode over real rclpy / Fast DDS, with a sim-time node as the robot's server.

The sim runs as a subprocess (``lockstep:=true``, as fast as it goes) on the test's own domain;
the test's node has a 20 Hz timer on sim time that answers each control boundary with a
``cmd_vel`` stamped by its clock, like the GP2 server. Everything is asserted on sim time.
"""

import time
from collections.abc import Callable
from pathlib import Path

from geometry_msgs.msg import TwistStamped
from rcl_interfaces.srv import GetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from devkit.testing.sim_drake_probe import running_sim

LOCKSTEP = {"lockstep": True, "real_time_factor": 0.0, "lockstep_timeout": 0.5}
PERIOD_NS = 50_000_000


class Answerer:
    """A sim-time node whose 20 Hz timer publishes ``cmd_vel`` while ``answer(tick)`` says so.

    Attributes:
        ticks: Node-clock times (ns) at which the timer fired.
        clock: Every ``/clock`` received (ns).
        answer: ``answer(tick_ns) -> (v, w)`` or None for no command at this tick.
        stall: Wall seconds to sleep in the timer callback at the tick of that number (a slow
            consumer), keyed by tick index.
    """

    def __init__(self, context: Context) -> None:
        """Create the node (sim time, its timer on a 50 ms grid from 0) and its executor.

        Args:
            context: The test's rclpy context.
        """
        self.node = Node(
            "lockstep_answerer",
            context=context,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
        )
        self.ticks: list[int] = []
        self.clock: list[int] = []
        self.answer: Callable[[int], tuple[float, float] | None] = lambda tick: None
        self.stall: dict[int, float] = {}
        self._pub = self.node.create_publisher(TwistStamped, "cmd_vel", 10)
        self.node.create_subscription(
            Clock,
            "/clock",
            lambda m: self.clock.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT),
        )
        self.node.create_timer(0.05, self._tick)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def _tick(self) -> None:
        """Record the tick; stall if asked; publish the answer, if any."""
        self.ticks.append(self.node.get_clock().now().nanoseconds)
        time.sleep(self.stall.get(len(self.ticks) - 1, 0.0))
        self.answer_now()

    def answer_now(self) -> None:
        """Publish ``answer`` for the current clock instant, if it gives a command.

        The GP2 server does this when a goal arrives after the tick of the instant ran idle.
        """
        now = self.node.get_clock().now()
        command = self.answer(now.nanoseconds)
        if command is not None:
            msg = TwistStamped()
            msg.header.stamp = now.to_msg()
            msg.twist.linear.x, msg.twist.angular.z = command
            self._pub.publish(msg)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``done()`` or ``timeout`` wall seconds; whether ``done()`` came true."""
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def close(self) -> None:
        """Destroy the executor and the node."""
        self.executor.shutdown()
        self.node.destroy_node()


def test_every_boundary_waits_for_a_slow_commanding_node(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """The clock holds 0.05 s until the first command, then no tick is lost despite 0.3 s stalls.

    The node answers every tick with a moving command; three of its ticks sleep 0.3 s of wall
    time, far longer than a control period at full speed. The sim must wait each time: the
    node's timer fires on every 50 ms boundary of 8 s of sim time, none skipped.
    """
    log = tmp_path / "sim.log"
    with running_sim(ros_env, log, LOCKSTEP):
        a = Answerer(ros_context)
        try:
            assert a.spin_until(lambda: a.clock, 30.0), "no /clock from the sim"
            a.spin_until(lambda: False, 1.0)  # nothing answers yet: the start is held
            assert max(a.clock) == PERIOD_NS, a.clock[-5:]
            assert a.ticks == [PERIOD_NS]  # the first boundary's tick, idle
            a.answer = lambda tick: (0.2, 0.1)
            a.stall = {20: 0.3, 50: 0.3, 90: 0.3}
            a.answer_now()
            assert a.spin_until(lambda: len(a.ticks) >= 161, 60.0), len(a.ticks)
        finally:
            a.close()
    assert a.ticks[:161] == [k * PERIOD_NS for k in range(1, 162)]
    assert "no cmd_vel" not in log.read_text()


def test_a_silent_node_costs_one_bounded_wait_and_an_idle_one_none(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """A node that stops answering mid-motion: one miss after lockstep_timeout, then the clock runs.

    After 20 moving commands the node falls silent; the sim waits ``lockstep_timeout`` (0.5 s of
    wall time) at the next boundary, counts the miss, and then runs on without waiting for it:
    2 s of sim time pass with no command. A node whose last command was a stop is not waited for
    either (beyond the one-boundary grace).
    """
    log = tmp_path / "sim.log"
    with running_sim(ros_env, log, {**LOCKSTEP, "report_period": 0.5}):
        a = Answerer(ros_context)
        try:
            answered: list[int] = []

            def twenty_then_silence(tick: int) -> tuple[float, float] | None:
                """Move for 20 ticks, then answer nothing."""
                if len(answered) >= 20:
                    return None
                answered.append(tick)
                return (0.3, 0.0)

            a.answer = twenty_then_silence
            assert a.spin_until(lambda: len(answered) >= 20, 30.0)
            last = answered[-1]
            assert a.spin_until(lambda: a.clock and a.clock[-1] > last + 2_000_000_000, 30.0)
            # The boundary after the last answer was waited at (the node's tick ran there).
            assert [t for t in a.ticks if t > last][0] == last + PERIOD_NS
            # A stop: the robot holds the next boundary (the grace) and then nothing.
            stopped: list[int] = []

            def one_stop(tick: int) -> tuple[float, float] | None:
                """Answer one tick with a zero command, then nothing."""
                if stopped:
                    return None
                stopped.append(tick)
                return (0.0, 0.0)

            a.answer = one_stop
            assert a.spin_until(lambda: stopped, 30.0)
            assert a.spin_until(lambda: a.clock[-1] > stopped[0] + 2_000_000_000, 30.0)
            a.spin_until(lambda: False, 1.0)  # one more report of the miss count
            # Running free as fast as it goes (nobody holds), the sim still serves requests.
            client = a.node.create_client(GetParameters, "/drake_sim/get_parameters")
            assert client.wait_for_service(timeout_sec=10.0)
            future = client.call_async(GetParameters.Request(names=["lockstep"]))
            assert a.spin_until(future.done, 10.0), "the sim's parameter service did not answer"
            assert future.result().values[0].bool_value is True
        finally:
            a.close()
    text = log.read_text()
    assert "lockstep: no cmd_vel for sim time" in text
    assert "1 miss(es) so far" in text and "lockstep misses 1" in text
    assert "lockstep misses 2" not in text  # the stopped node was not a miss
