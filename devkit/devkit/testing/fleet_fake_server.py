"""Test-only NavigateToGoal action server with scripted behaviour (not for production use).

It is a real rclpy ActionServer on the real interface over DDS, built like the GP2 server (async
execute callback awaiting a future completed by a timer, cancels accepted), but instead of driving a
robot it finishes each goal after ``duration`` seconds with a scripted outcome. The runner tests use
it so that they do not depend on the simulation.
"""

import time
from dataclasses import dataclass, field

from geometry_msgs.msg import Pose
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.context import Context
from rclpy.node import Node
from rclpy.task import Future

from group_gp2_interfaces.action import NavigateToGoal


@dataclass
class GoalLog:
    """One goal as the fake server saw it.

    Attributes:
        x: Goal x.
        y: Goal y.
        start: Wall time of acceptance.
        end: Wall time of the terminal transition (None while running).
        outcome: succeed, abort or cancel.
        goal_tolerance: The server's goal_tolerance parameter when the goal started.
    """

    x: float
    y: float
    start: float
    end: float | None = None
    outcome: str = ""
    goal_tolerance: float = 0.0


@dataclass
class _Active:
    """The running goal.

    Attributes:
        handle: Goal handle.
        done: Future the execute callback awaits.
        log: Its log entry.
    """

    handle: ServerGoalHandle
    done: Future
    log: GoalLog
    result: NavigateToGoal.Result = field(default_factory=NavigateToGoal.Result)


class FakeNavServer:
    """A scripted NavigateToGoal server in a namespace.

    Attributes:
        node: Its node (named like the GP2 server).
        goals: Every goal received, in order.
        script: Per goal index, ``succeed`` / ``abort`` / ``reject`` (default ``succeed``).
    """

    def __init__(
        self,
        context: Context,
        namespace: str,
        duration: float = 0.5,
        script: dict[int, str] | None = None,
    ) -> None:
        """Create the node, action server and 20 Hz timer.

        Args:
            context: rclpy context.
            namespace: Robot namespace ("" = root).
            duration: Seconds each goal runs before it ends.
            script: Outcome per goal index.
        """
        self.node = Node("navigate_to_goal_server", namespace=namespace, context=context)
        self.node.declare_parameter("goal_tolerance", 0.1)
        self.node.declare_parameter("yaw_tolerance", 0.05)
        self.duration = duration
        self.script = script or {}
        self.goals: list[GoalLog] = []
        self.active: _Active | None = None
        self._received = 0
        self.server = ActionServer(
            self.node,
            NavigateToGoal,
            "navigate_to_goal",
            execute_callback=self._execute,
            goal_callback=self._on_goal,
            cancel_callback=lambda _h: CancelResponse.ACCEPT,
        )
        self.node.create_timer(0.05, self._tick)

    def _on_goal(self, _goal: NavigateToGoal.Goal) -> GoalResponse:
        """Accept unless scripted to reject or busy.

        Args:
            _goal: The goal.

        Returns:
            The decision.
        """
        index = self._received
        self._received += 1
        if self.script.get(index) == "reject" or self.active is not None:
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def _execute(self, handle: ServerGoalHandle) -> NavigateToGoal.Result:
        """Wait until the timer ends the goal.

        Args:
            handle: Goal handle.

        Returns:
            The result.
        """
        g = handle.request.goal_position
        log = GoalLog(
            g.x, g.y, time.time(), goal_tolerance=self.node.get_parameter("goal_tolerance").value
        )
        self.goals.append(log)
        self.active = _Active(handle, Future(), log)
        return await self.active.done

    def _tick(self) -> None:
        """Feedback, cancel and scripted end, like a control loop."""
        run = self.active
        if run is None:
            return
        elapsed = time.time() - run.log.start
        feedback = NavigateToGoal.Feedback(current_pose=Pose(), distance_remaining=1.0)
        feedback.current_pose.position.x = elapsed
        feedback.current_pose.orientation.w = 1.0
        run.handle.publish_feedback(feedback)
        run.result.total_distance, run.result.elapsed_time = elapsed, elapsed
        index = len(self.goals) - 1
        if run.handle.is_cancel_requested:
            run.handle.canceled()
            outcome = "cancel"
        elif elapsed >= self.duration:
            outcome = "abort" if self.script.get(index) == "abort" else "succeed"
            run.result.success = outcome == "succeed"
            (run.handle.succeed if outcome == "succeed" else run.handle.abort)()
        else:
            return
        run.log.end, run.log.outcome = time.time(), outcome
        self.active = None
        run.done.set_result(run.result)

    def destroy(self) -> None:
        """Vanish: destroy the action server and node (like a crashed server process)."""
        self.server.destroy()
        self.node.destroy_node()
