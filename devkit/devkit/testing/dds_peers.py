"""Plain rclpy peer processes for discovery tests and benchmarks (run with ``python -c``).

Each is the source of a small script, not a function: the peer must be a process of its own,
started with the environment (domain, discovery profile or none) the caller chooses.
"""

IDLE_NODE = """
import os, sys, rclpy
rclpy.init()
node = rclpy.create_node(sys.argv[1] if len(sys.argv) > 1 else "plain_discovery_peer")
print("up", flush=True)
sys.stdin.readline()
node.destroy_node()
rclpy.try_shutdown()
os._exit(0)
"""
"""One idle node (name: the first argument); prints ``up``, exits at a line or EOF on stdin."""

FOREIGN_SIM = """
import rclpy
from rosgraph_msgs.msg import Clock
rclpy.init()
node = rclpy.create_node("foreign_sim")
pub = node.create_publisher(Clock, "/clock", 10)
node.create_timer(0.05, lambda: pub.publish(Clock()))
print("up", flush=True)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""
"""A foreign sim: node ``/foreign_sim`` publishing ``/clock`` at 20 Hz; prints ``up``."""
