"""``fleet run`` listens to the sim's contact topics and records them in the report (issue 10).

Subscribes ``<sim>/collisions`` (sim_drake_msgs/Collision, reliable, depth 100) and
``<sim>/separation`` (sim_drake_msgs/Separation, reliable, transient local: the latest one also
reaches a runner that starts after it was sent); ``<sim>`` is ``/drake_sim``, the sim node's
private namespace. What the report keeps of them and the end-state rule: :mod:`fleet.core.contacts`.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from fleet.core.contacts import CollisionRecord, lower_separation
from fleet.core.report import Report
from sim_drake_msgs.msg import Collision, Separation

#: The sim node's private namespace (``sim_drake.node.NODE_NAME`` in the root namespace).
SIM_NODE = "/drake_sim"


def _seconds(stamp: object) -> float:
    """A ``builtin_interfaces/Time`` in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


class ContactRecorder:
    """Writes the sim's collisions and closest approach into a report as they arrive."""

    def __init__(
        self,
        node: Node,
        report: Report,
        changed: Callable[[bool], None],
        sim_node: str = SIM_NODE,
    ) -> None:
        """Create the two subscriptions on ``node``.

        Args:
            node: The node whose executor delivers the messages (the mission runner).
            report: The report that receives ``collisions`` and ``separation``.
            changed: Called after the report changed; its argument is True for a collision (the
                runner logs it and re-checks the mission's end state).
            sim_node: Fully qualified name of the sim node whose topics to subscribe.
        """
        self._node = node
        self._report = report
        self._changed = changed
        node.create_subscription(
            Collision,
            f"{sim_node}/collisions",
            self._on_collision,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
        )
        node.create_subscription(
            Separation,
            f"{sim_node}/separation",
            self._on_separation,
            QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        )

    def _on_collision(self, msg: Collision) -> None:
        """Append one collision to the report and log it (error: the mission cannot succeed)."""
        record = CollisionRecord(
            robot_a=msg.robot_a,
            robot_b=msg.robot_b,
            x=msg.position.x,
            y=msg.position.y,
            sim_time=_seconds(msg.stamp),
            penetration=msg.penetration,
        )
        self._report.collisions.append(record)
        self._report.separation = lower_separation(
            self._report.separation, -record.penetration, record.robot_a, record.robot_b,
            record.sim_time,
        )  # fmt: skip
        self._node.get_logger().error(
            f"collision: {record.robot_a} and {record.robot_b} at ({record.x:.2f}, "
            f"{record.y:.2f}), sim time {record.sim_time:.2f} s, penetration "
            f"{record.penetration * 1e3:.1f} mm"
        )
        self._changed(True)

    def _on_separation(self, msg: Separation) -> None:
        """Keep the smallest clearance of the sim's report windows received during the run.

        The window minima, not the sim's overall one: a sim that outlives runs (``--no-sim``)
        would otherwise charge an earlier run's closest approach to this one.
        """
        before = self._report.separation
        self._report.separation = lower_separation(
            before, msg.min_clearance, msg.robot_a, msg.robot_b, _seconds(msg.stamp)
        )
        if self._report.separation is not before:
            self._changed(False)
