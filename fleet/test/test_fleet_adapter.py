"""The fleet adapter (fleet.ros.adapter.FleetNode) on its own, over real rclpy/Fast DDS.

What a client other than the mission runner needs: tasks submitted while the fleet runs ("any
robot" ones too), per-task feedback and end callbacks, a cancel of a queued task that never
reaches a server, and the status with each robot's queue.
"""

from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from devkit.testing.fleet_fake_server import FakeNavServer
from devkit.testing.spin import spin_until
from fleet.core.dispatch import Task, TaskEnded
from fleet.core.report import Outcome
from fleet.ros.adapter import FleetNode, RobotSpec, TaskObserver


class _Log(TaskObserver):
    """Keeps every callback of one task."""

    def __init__(self) -> None:
        """Empty logs."""
        self.requests: list[object] = []
        self.poses: list[tuple[float, float, float]] = []
        self.end: TaskEnded | None = None

    def requested(self, action: object) -> None:
        """Keep the request."""
        self.requests.append(action)

    def feedback(self, robot: str, feedback: object, pose: tuple[float, float, float]) -> None:
        """Keep the pose."""
        self.poses.append(pose)

    def ended(self, end: TaskEnded) -> None:
        """Keep the end (a second one fails the test)."""
        assert self.end is None, (self.end, end)
        self.end = end


def test_submit_any_robot_feedback_end_and_cancel_of_a_queued_task(
    ros_context: Context,
) -> None:
    """Two robots: an "any robot" task goes to the nearer one; a queued task canceled never runs."""
    servers = {n: FakeNavServer(ros_context, f"/{n}", duration=1.5) for n in ("a", "b")}
    robots = [RobotSpec("a", "/a", (0.0, 0.0, 0.0)), RobotSpec("b", "/b", (10.0, 0.0, 0.0))]
    node = FleetNode(robots, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (node, *(s.node for s in servers.values())):
        executor.add_node(n)
    logs = {t: _Log() for t in ("near_b", "on_a", "queued_a")}
    try:
        node.submit(Task(id="near_b", x=9.0, y=0.0), logs["near_b"])
        node.submit(Task(id="on_a", x=1.0, y=0.0, robot="a"), logs["on_a"])
        node.submit(Task(id="queued_a", x=2.0, y=0.0, robot="a"), logs["queued_a"])
        status = {s.name: s for s in node.status()}
        assert (status["a"].current, status["a"].queue) == ("on_a", ("queued_a",))
        assert status["b"].current == "near_b"
        node.cancel("queued_a")
        assert spin_until(
            executor, lambda: logs["near_b"].end is not None and logs["on_a"].end is not None, 20
        )
    finally:
        node.destroy_node()
    for task in ("near_b", "on_a"):
        end = logs[task].end
        assert (end.outcome, end.success, end.attempts) == (Outcome.SUCCEEDED, True, 1), end
        assert logs[task].poses, f"no feedback relayed for {task}"
    assert logs["near_b"].end.robot == "b"
    queued = logs["queued_a"].end
    assert queued is not None and queued.outcome == Outcome.OPERATOR_CANCELED
    assert not queued.was_current and logs["queued_a"].requests == []
    assert [g.x for g in servers["a"].goals] == [1.0]  # the canceled task never reached it
    assert [g.x for g in servers["b"].goals] == [9.0]
