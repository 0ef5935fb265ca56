"""The fleet host's shared ``/clock`` (``fleet.ros.servers.SharedClock``) over real DDS.

Two GP2 server nodes hosted as ``fleet servers`` hosts them: one ``/clock`` subscription in all,
each node's ``use_sim_time`` still true and its clock following ``/clock``; switching
``use_sim_time`` off and on again on one node still works.
"""

import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from fleet.ros.servers import SharedClock
from group_gp2.navigate_to_goal_server import NavigateToGoalServer


def test_hosted_servers_share_one_clock_subscription(ros_context: Context) -> None:
    """Both clocks follow the published time through a single /clock subscription."""
    overrides = [Parameter("use_sim_time", value=True)]
    servers = [
        NavigateToGoalServer(context=ros_context, namespace=ns, parameter_overrides=overrides)
        for ns in ("/robot1", "/robot2")
    ]
    probe = rclpy.create_node("clock_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        assert all(s.get_clock().now().nanoseconds == 0 for s in servers), "sim time 0 at start"
        SharedClock(servers)
        for node in (*servers, probe):
            executor.add_node(node)
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        clock_pub = probe.create_publisher(Clock, "/clock", qos)
        sim = {"t": 100.0}

        def spin(seconds: float) -> None:
            """Spin while publishing /clock in 10 ms steps of sim time."""
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                sim["t"] += 0.01
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = int(sim["t"]), round(sim["t"] % 1.0 * 1e9)
                clock_pub.publish(msg)
                executor.spin_once(timeout_sec=0.01)

        deadline = time.monotonic() + 10.0
        while probe.count_subscribers("/clock") < 1 and time.monotonic() < deadline:
            spin(0.1)
        spin(1.0)
        assert probe.count_subscribers("/clock") == 1, "one /clock subscription for both nodes"
        for server in servers:
            assert server.get_parameter("use_sim_time").value is True
            assert abs(server.get_clock().now().nanoseconds * 1e-9 - sim["t"]) < 0.5

        second = servers[1]
        second.set_parameters([Parameter("use_sim_time", value=False)])
        spin(0.2)
        assert abs(second.get_clock().now().nanoseconds * 1e-9 - time.time()) < 5.0
        assert abs(servers[0].get_clock().now().nanoseconds * 1e-9 - sim["t"]) < 0.5
        second.set_parameters([Parameter("use_sim_time", value=True)])
        spin(0.3)
        assert abs(second.get_clock().now().nanoseconds * 1e-9 - sim["t"]) < 0.5
        assert probe.count_subscribers("/clock") == 1
    finally:
        executor.shutdown()
        for node in (*servers, probe):
            node.destroy_node()
