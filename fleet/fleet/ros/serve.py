"""``fleet serve``: the fleet as action servers that take goals while the robots run.

:class:`ServeNode` is a :class:`fleet.ros.adapter.FleetNode` (the dispatch core against the robots'
GP2 servers) that serves the GP2 action ``group_gp2_interfaces/NavigateToGoal`` twice over:

- ``/fleet/navigate_to_goal``: "any robot"; the core queues the goal on the robot with the
  earliest predicted completion (its queue's ETA plus the rollout ETA of this goal,
  :class:`fleet.core.eta_cache.CachedEta`);
- ``/fleet/<robot>/navigate_to_goal``: the same, pinned to one robot;

and ``fleet_interfaces/DispatchTask`` at ``/fleet/dispatch_task``: a task of one or more stops
(run in order on one robot), for a named or any robot, with a priority, an earliest start and a
deadline (ROS time: the sim's seconds since the session started it); its feedback has the state,
the robot, the current stop, the predicted finish (``eta``) and whether the deadline will be
missed (``at_risk``), its result the outcome and the distance and time of each stop reached.

Every goal is checked by :func:`fleet.core.requests.validate_request` (the one validation of every
way in: a refused goal is rejected and the log names the field and the problem). An accepted goal
is written to the task log (fsynced) before the server answers it, and placed on a robot only
after the answer: placements wait while goal requests keep arriving (at most
:data:`PLACE_DEFER_S`) and then run in slices of :data:`PLACE_BUDGET_S`, so a burst of goals is
answered at the pace of validation and the log, not of the robot choice, and the executor stays
free for everything else (and Ctrl-C) meanwhile.

Each accepted goal becomes one dispatch task whose id is the goal id (32 hex digits). The robot's
feedback (``current_pose``, ``distance_remaining``) is relayed as it comes, and its result
(``success``, ``total_distance``, ``elapsed_time``) is returned with the matching terminal status:
succeeded, canceled (the client's cancel), aborted (anything else). A cancel of a queued goal
removes it without any request to a robot; a cancel of a running goal cancels it on the robot.
The execute callback awaits a future that the task's end completes: nothing blocks the
``SingleThreadedExecutor`` (DESIGN §4).

Every task event goes to the append-only :class:`fleet.core.tasklog.TaskLog` before anything else
happens; :func:`fleet.core.tasklog.open_tasks` turns a log back into the tasks a restarted session
queues again (:meth:`ServeNode.resume`).
Status: ``/fleet_serve/status`` (diagnostic_msgs/DiagnosticArray, 1 Hz of ROS time), one status
per robot with its queue length and predicted finish (ROS time); the scene on ``/fleet/markers``
(:mod:`fleet.ros.markers`, while subscribed).
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from fleet.core.dispatch import FAILURES, DispatchConfig, Stop, Task
from fleet.core.dispatch import actions as act
from fleet.core.mission import Mission
from fleet.core.report import Outcome
from fleet.core.requests import RequestError, RequestLimits, one_stop, validate_request
from fleet.core.states import RobotState
from fleet.core.tasklog import LoggedTask, TaskLog, resumed_task
from fleet.outputs.view import RobotView
from fleet.ros.adapter import FleetNode, RobotSpec, TaskObserver
from fleet.ros.log_sync import LogSyncer
from fleet.ros.markers import MarkerPublisher
from fleet.ros.runner import robot_diagnostic
from fleet_interfaces.action import DispatchTask
from group_gp2_interfaces.action import NavigateToGoal

#: The "any robot" action of a serve session.
ANY_ROBOT_ACTION = "/fleet/navigate_to_goal"
#: The action of tasks with stops, priority, earliest start and deadline.
DISPATCH_ACTION = "/fleet/dispatch_task"
#: DispatchTask feedback ``state`` while a stop's goal runs, and once a stop (not the last) is
#: reached.
RUNNING, STOP_REACHED = "running", "stop_reached"
#: Depth of the action servers' goal, result and cancel service queues (rclpy's default is 10:
#: a burst of more requests than that, e.g. 200 goals sent at once, lost all but about 10 of them
#: without an answer while the executor was busy with the first).
REQUEST_QUEUE_DEPTH = 1000
#: ETA rollouts per "any robot" placement at most (the lowest lower bounds first): a decision's
#: cost stays bounded whatever the fleet (:class:`fleet.core.dispatch.choice.RobotChoice`).
MAX_EVALUATIONS = 3
#: Most requests of each kind (goal, cancel, result) one action server takes per executor turn.
REQUESTS_PER_TURN = 100
#: Placements wait while goal requests arrive closer together than this (steady s) ...
PLACE_QUIET_S = 0.02
#: ... but an accepted goal waits at most this long (steady s) for its placement to start.
PLACE_DEFER_S = 1.0
#: Steady seconds of placements per executor turn (then the executor serves other callbacks).
PLACE_BUDGET_S = 0.1


class GoalIdServer(ActionServer):
    """An ``ActionServer`` that answers requests in batches and tells its goal callback the goal id.

    rclpy hands the goal callback the goal message only; the serve node writes the task, under
    its goal id, to the log before it accepts, so it needs the id there. The override records
    the id and then runs rclpy's own request handling; the goal callback is synchronous, so it
    runs before any other request can overwrite the id.

    rclpy takes one goal, one cancel and one result request per executor turn, and a turn of the
    serve node (a wait set of every robot's clients) costs milliseconds: a burst of 500 goals
    took 500 turns. :meth:`take_data` takes up to :data:`REQUESTS_PER_TURN` of each kind (the
    same ``take_*_request`` calls rclpy's own ``take_data`` makes), goals first.

    The goals of one turn are decided first, all of them (``decide``: validated, logged
    without an fsync), and answered only once their lines are on disk: ``syncer`` fsyncs in a
    thread of its own and then runs the answers (rclpy's own handling, whose goal callback
    returns the decision) in the executor. The executor goes on meanwhile, and the goals that
    arrive during one fsync share the next; no goal is answered before its line is on disk.
    ``answered`` is called after each turn's answers (the node then places the goals).

    Attributes:
        deciding: Goal id (32 hex digits) of the request being decided or answered now.
    """

    deciding: str = ""

    def __init__(
        self,
        node: Node,
        action_type: Any,
        name: str,
        decide: Callable[[str, Any], GoalResponse],
        syncer: LogSyncer,
        answered: Callable[[], None],
        **kwargs: Any,
    ) -> None:
        """Create the server; its goal callback answers with the decisions of the turn.

        Args:
            node: The node.
            action_type: The action type.
            name: The action name.
            decide: Called with each new goal's id and goal message, before any answer;
                returns ACCEPT or REJECT.
            syncer: Runs the answers once the decisions' log lines are fsynced.
            answered: Called after each turn's answers.
            **kwargs: ``ActionServer``'s other arguments (not ``goal_callback``).
        """
        super().__init__(node, action_type, name, goal_callback=self._answer, **kwargs)
        self._decide, self._syncer, self._answered = decide, syncer, answered
        self._decisions: dict[str, GoalResponse] = {}

    def _answer(self, goal: Any) -> GoalResponse:
        """The goal callback of rclpy: the goal's decision (decided now if it has none)."""
        response = self._decisions.pop(self.deciding, None)
        if response is None:  # not taken by :meth:`execute` (cannot happen): decide, sync
            response = self._decide(self.deciding, goal)
            self._syncer.flush()
        return response

    def take_data(self) -> dict[str, Any]:
        """Take every ready request, up to :data:`REQUESTS_PER_TURN` of each kind.

        Returns:
            rclpy's taken data, with lists of requests under ``goals``, ``cancels``, ``results``.
        """
        data = super().take_data()
        impl = self._action_type.Impl
        kinds = (
            ("goal", "goals", self._handle.take_goal_request, impl.SendGoalService.Request),
            ("cancel", "cancels", self._handle.take_cancel_request, impl.CancelGoalService.Request),
            ("result", "results", self._handle.take_result_request, impl.GetResultService.Request),
        )
        for one, many, take, request_type in kinds:
            if one not in data:
                continue
            batch = [data.pop(one)]
            while len(batch) < REQUESTS_PER_TURN:
                with self._lock:
                    taken = take(request_type)
                if not all(taken):
                    break
                batch.append(taken)
            data[many] = batch
        return data

    async def execute(self, taken_data: dict[str, Any]) -> None:
        """Handle the taken requests: goals, then cancels, results, expiries (rclpy's order).

        Args:
            taken_data: What :meth:`take_data` took.
        """
        goals = taken_data.pop("goals", ())
        for _, request in goals:
            goal_id = bytes(request.goal_id.uuid).hex()
            if goal_id not in self._decisions:  # a repeat while one waits: rclpy rejects it
                self.deciding = goal_id
                self._decisions[goal_id] = self._decide(goal_id, request.goal)
        if goals:
            self._syncer.after_sync(lambda: self._node.executor.create_task(self._reply, goals))
        for cancel in taken_data.pop("cancels", ()):
            await self._execute_cancel_request(cancel)
        for result in taken_data.pop("results", ()):
            await self._execute_get_result_request(result)
        await super().execute(taken_data)

    async def _reply(self, goals: list[Any]) -> None:
        """Answer a turn's goals (their log lines are on disk), then report it.

        Args:
            goals: rclpy's ``(header, SendGoal request)`` of each goal.
        """
        for goal in goals:
            await self._execute_goal_request(goal)
        self._answered()

    async def _execute_goal_request(self, request_header_and_message: Any) -> None:
        """Record the request's goal id, then let rclpy handle the request.

        Args:
            request_header_and_message: rclpy's ``(header, SendGoal request)``.
        """
        self.deciding = bytes(request_header_and_message[1].goal_id.uuid).hex()
        await super()._execute_goal_request(request_header_and_message)


def robot_action(robot: str) -> str:
    """The pinned action of one robot.

    Args:
        robot: Robot name (an identifier, so the name is a valid ROS name).

    Returns:
        ``/fleet/<robot>/navigate_to_goal``.
    """
    return f"/fleet/{robot}/navigate_to_goal"


class _TaskWatch(TaskObserver):
    """Logs one task's events and relays its feedback and end to its client (if it has one).

    The client's goal stays ``ACCEPTED`` while the task is queued and becomes ``EXECUTING`` when
    a robot's server accepts the task (or ends at once when the task ends before that): only
    running goals have an execute callback waiting. (rclpy's executor resumes every waiting
    coroutine on every turn, so 500 queued goals each waiting in an execute callback made every
    turn, and every answer to a new goal, 500 resumptions slower: 96 s for a burst of 500.)
    """

    def __init__(
        self, node: ServeNode, task: str, handle: ServerGoalHandle | None, dispatch: bool = False
    ) -> None:
        """Watch ``task`` for ``node``.

        Args:
            node: The serve node (its task log, its counters).
            task: Task id.
            handle: The action goal the task serves, None for mission and resumed tasks.
            dispatch: The goal is a ``DispatchTask`` (else a ``NavigateToGoal``: its feedback is
                the robot's own).
        """
        self.node, self.task, self.handle, self.dispatch = node, task, handle, dispatch
        self.done: Future = Future()
        self.executing = False
        self.started = False  # a robot's server accepted the task

    def execute(self) -> None:
        """Start the client goal's execute callback (once; needs the goal handle)."""
        if self.handle is not None and not self.executing:
            self.executing = True
            self.handle.execute()

    def requested(self, action: act.SendGoal | act.GetResult | act.CancelGoal) -> None:
        """Log a send (a restart resends it after a cancel) or a resume adoption."""
        if isinstance(action, act.SendGoal):
            self.node.log.write(
                "sent",
                task=self.task,
                robot=action.robot,
                started_ros=self.node.ros_now(),
                attempt=action.attempt,
            )
            self.node.get_logger().info(
                f"[{action.robot}] task {self.task[:8]}: goal ({action.x:.2f}, {action.y:.2f}, "
                f"{action.final_heading:.2f})"
            )

    def notice(self, action: act.TaskAssigned | act.TaskAccepted) -> None:
        """Log an assignment (with its predicted finish) or the server's acceptance."""
        if isinstance(action, act.TaskAssigned):
            self.node.log.write(
                "assigned",
                action.previous is not None,  # a first placement is redone by a restart
                task=self.task,
                robot=action.robot,
                previous=action.previous,
                reason=action.reason,
                predicted_finish=action.predicted_finish,
            )
        else:
            self.node.log.write(
                "started",
                task=self.task,
                robot=action.robot,
                goal_id=action.goal_id,
                started_ros=action.started_ros,
            )
            self.started = True
            self.execute()

    def stop_reached(self, action: act.StopReached) -> None:
        """Log the stop (a restart goes on at the next one) and tell a DispatchTask client."""
        fields = dataclasses.asdict(action)  # robot, stop, its result, finished_ros
        self.node.log.write("stop", **fields)
        self.node.get_logger().info(
            f"[{action.robot}] task {self.task[:8]}: stop {action.stop} reached"
        )
        if self.dispatch and self.handle is not None and self.handle.is_active:
            self.handle.publish_feedback(self.dispatch_feedback(STOP_REACHED, action.robot, None))

    def dispatch_feedback(self, state: str, robot: str, feedback: Any) -> DispatchTask.Feedback:
        """The DispatchTask feedback of the task now.

        Args:
            state: :data:`RUNNING` or :data:`STOP_REACHED`.
            robot: The robot running it.
            feedback: The robot's ``NavigateToGoal.Feedback`` (its pose), None for none.

        Returns:
            The feedback: the current stop, the forecast of the core (predicted finish in ROS
            time and deadline risk), the robot's pose.
        """
        out = DispatchTask.Feedback(state=state, robot=robot)
        spec = self.node.task_specs.get(self.task)
        stop = self.node.core.current_stop(self.task)
        out.stop_index = stop if stop is not None else (spec.stop if spec else 0)
        forecast = self.node.core.forecast(self.task)
        if forecast is not None:
            out.eta, out.at_risk = forecast
        if feedback is not None:
            out.current_pose = feedback.current_pose
        return out

    def feedback(self, robot: str, feedback: Any, pose: tuple[float, float, float]) -> None:
        """Relay the robot's feedback to the client (a DispatchTask client gets its own)."""
        self.node.poses[robot] = pose
        if self.handle is not None and self.handle.is_active:
            if self.dispatch:
                feedback = self.dispatch_feedback(RUNNING, robot, feedback)
            self.handle.publish_feedback(feedback)

    def ended(self, end: act.TaskEnded) -> None:
        """Log the end, count it, and wake the execute callback."""
        self.node.log.write(
            "ended",
            task=self.task,
            robot=end.robot,
            outcome=end.outcome.value,
            message=end.message,
            success=end.success,
            total_distance=end.total_distance,
            elapsed_time=end.elapsed_time,
            stop=end.stop,
            stop_distance=list(end.stop_distance),
            stop_elapsed=list(end.stop_elapsed),
        )
        self.node.count_end(end)
        line = f"[{end.robot}] task {self.task[:8]} {end.outcome.value}: {end.message}"
        # rclpy loggers fix the severity per call site, so each severity gets its own call.
        if end.outcome == Outcome.SUCCEEDED:
            self.node.get_logger().info(line)
        else:
            self.node.get_logger().warn(line)
        if not self.done.done():
            self.done.set_result(end)
        self.execute()


class ServeNode(FleetNode):
    """The dispatcher as action servers: any-robot and per-robot ``NavigateToGoal``."""

    def __init__(
        self,
        robots: list[RobotSpec],
        log: TaskLog,
        *,
        config: DispatchConfig | None = None,
        eta: Any = None,
        on_failure: str = "continue",
        limits: RequestLimits | None = None,
        node_name: str = "fleet_serve",
        **node_kwargs: Any,
    ) -> None:
        """Create the adapter, the action servers and the 1 Hz status.

        Args:
            robots: The fleet's robots, in order (ties of the ETA go to the earlier one).
            log: The task log every task event is appended to.
            config: Bounds of the dispatch rules.
            eta: ``eta(pose, task) -> s`` for robot choice and queue ETAs (default the core's).
            on_failure: Failure policy of client goals (``continue``: a failed goal does not take
                its robot out of service; ``reassign`` retries it on another robot).
            limits: What goals are validated against (default: the robots, no workspace).
            node_name: This node's name (its status topic is ``~/status``).
            **node_kwargs: Forwarded to ``Node`` (context, parameter_overrides...).
        """
        super().__init__(
            robots,
            config=config,
            eta=eta,
            node_name=node_name,
            max_evaluations=MAX_EVALUATIONS,
            **node_kwargs,
        )
        self.log = log
        self.on_failure = on_failure
        self.specs = list(robots)
        self.closing = False
        #: Last feedback pose per robot (the start pose before the first feedback).
        self.poses: dict[str, tuple[float, float, float] | None] = {
            r.name: tuple(r.start) for r in robots
        }
        self.counts = {r.name: [0, 0] for r in robots}  # succeeded, failed per robot
        self.limits = limits or RequestLimits.of(r.name for r in robots)
        self._watches: dict[str, _TaskWatch] = {}
        #: Accepted and logged, not placed yet: task and steady time of acceptance, in order.
        self._unplaced: OrderedDict[str, tuple[Task, float]] = OrderedDict()
        self._last_request = -math.inf
        self._place_trigger = self.create_guard_condition(self._place_some)
        #: Fsyncs the log in a thread; the goal servers answer once their lines are on disk.
        self.syncer = LogSyncer(self, log)
        self._servers = [self._action_server(ANY_ROBOT_ACTION, None)]
        self._servers += [self._action_server(robot_action(r.name), r.name) for r in robots]
        self._servers.append(self._action_server(DISPATCH_ACTION, None, DispatchTask))
        self.status_pub = self.create_publisher(DiagnosticArray, "~/status", 10)
        self.create_timer(1.0, self.publish_status)
        self.markers = MarkerPublisher(self)  # /fleet/markers, while subscribed

    def _action_server(
        self, name: str, robot: str | None, action_type: Any = NavigateToGoal
    ) -> ActionServer:
        """One server whose goals become tasks: NavigateToGoal, or DispatchTask.

        A NavigateToGoal goal is a one-stop task (pinned to ``robot`` if given); a DispatchTask
        goal (:data:`DISPATCH_ACTION`) names its stops, robot, priority and times itself.
        """
        dispatch = action_type is DispatchTask

        async def execute(handle: ServerGoalHandle) -> Any:
            """Wait (without blocking) for the end of the goal's task."""
            return await self._execute(handle, dispatch)

        def decide(goal_id: str, goal: Any) -> GoalResponse:
            """Validate, log (not yet fsynced) and accept (or reject) one goal."""
            if dispatch:
                where, request = "task {} of " + name, dispatch_request(goal)
            else:
                p = goal.goal_position
                where = f"goal {{}} for {robot or 'any robot'}"
                request = one_stop(p.x, p.y, goal.final_heading, robot)
            return self._on_goal(goal_id, where, request, dispatch)

        services = QoSProfile(depth=REQUEST_QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        return GoalIdServer(
            self,
            action_type,
            name,
            decide,
            self.syncer,
            self._place_trigger.trigger,
            execute_callback=execute,
            handle_accepted_callback=self._on_accepted,
            cancel_callback=self._on_cancel,
            goal_service_qos_profile=services,
            result_service_qos_profile=services,
            cancel_service_qos_profile=services,
        )

    # ------------------------------------------------------------------ tasks
    def submit_logged(self, task: Task, source: str, handle: ServerGoalHandle | None) -> _TaskWatch:
        """Log a task as accepted, then hand it to the dispatcher.

        Args:
            task: The task.
            source: ``mission``, ``client`` or ``resume`` (recorded in the log).
            handle: The action goal it serves, None when no client waits for it.

        Returns:
            Its watch (``done`` completes with the task's :class:`~fleet.core.dispatch.TaskEnded`).
        """
        watch = self._log_accepted(task, source, handle)
        self.submit(task, watch)
        return watch

    def _log_accepted(
        self,
        task: Task,
        source: str,
        handle: ServerGoalHandle | None,
        dispatch: bool = False,
        sync: bool = True,
    ) -> _TaskWatch:
        """Create the task's watch and log it as accepted (not for resumed tasks)."""
        watch = _TaskWatch(self, task.id, handle, dispatch)
        self._watches[task.id] = watch
        if source != "resume":
            self.log.write("accepted", sync, **accepted_fields(task), source=source)
        return watch

    def resume(self, tasks: list[LoggedTask]) -> None:
        """Requeue the tasks of a previous session's log (:func:`fleet.core.tasklog.open_tasks`).

        Args:
            tasks: The log's open tasks, in acceptance order.
        """
        for t in tasks:
            self.submit_logged(resumed_task(t, self.on_failure), "resume", None)

    def count_end(self, end: act.TaskEnded) -> None:
        """Count a task's end for its robot (status and view).

        Args:
            end: The core's notice.
        """
        if end.robot in self.counts:
            self.counts[end.robot][0] += end.outcome == Outcome.SUCCEEDED
            self.counts[end.robot][1] += end.outcome in FAILURES

    def _on_goal(
        self, task_id: str, where: str, request: dict[str, Any], dispatch: bool = False
    ) -> GoalResponse:
        """Validate a goal; accept it once it is in the log (placed later, :meth:`_place_some`).

        Args:
            task_id: The goal id (the task's id).
            where: What the log calls the goal, ``{}`` standing for the id's first digits.
            request: The goal as the mapping :func:`fleet.core.requests.validate_request`
                takes (the one validation of every way in).
            dispatch: A ``DispatchTask`` goal (its feedback and result are the task's).

        Returns:
            ACCEPT, or REJECT (closing, a repeated id, or a goal that fails validation).
        """
        self._last_request = self.steady_now()
        where = where.format(task_id[:8])
        if self.closing or task_id in self._watches:
            why = "closing" if self.closing else "its id was used before"
            self.get_logger().warn(f"rejected {where}: {why}")
            return GoalResponse.REJECT
        try:
            checked = validate_request(request, self.limits)
            task = Task.of_request(checked, task_id, self.on_failure)
        except RequestError as exc:
            self.get_logger().warn(f"rejected {where}: {exc}")
            return GoalResponse.REJECT
        self._log_accepted(task, "client", None, dispatch, sync=False)  # fsynced before answers
        self._unplaced[task_id] = (task, self._last_request)  # placed once answered
        return GoalResponse.ACCEPT

    def _on_accepted(self, handle: ServerGoalHandle) -> None:
        """Attach the goal handle to its task; execute it only once the task runs or ended."""
        watch = self._watches.get(bytes(handle.goal_id.uuid).hex())
        if watch is None:  # not accepted by this node's goal callback: cannot happen
            handle.execute()
            return
        watch.handle = handle
        if watch.started or watch.done.done():
            watch.execute()

    def _place_some(self) -> None:
        """Place accepted tasks on robots, after the answers: in budgeted slices, oldest first."""
        if not self._unplaced:
            return
        now = self.steady_now()
        oldest = next(iter(self._unplaced.values()))[1]
        if now - self._last_request < PLACE_QUIET_S and now - oldest < PLACE_DEFER_S:
            self._place_trigger.trigger()  # requests keep coming: answer them first
            return
        stop = now + PLACE_BUDGET_S
        while self._unplaced:
            task_id, (task, _) = self._unplaced.popitem(last=False)
            self.submit(task, self._watches[task_id])
            if self.steady_now() >= stop:
                break
        if self._unplaced:
            self._place_trigger.trigger()

    def _end_unplaced(self, task_id: str, outcome: Outcome, message: str) -> None:
        """End a task that was accepted but never reached the dispatcher."""
        task, _ = self._unplaced.pop(task_id)
        end = act.TaskEnded(
            task=task_id,
            robot=task.robot,
            outcome=outcome,
            message=message,
            finished_ros=self.ros_now(),
        )
        self._watches[task_id].ended(end)

    def _on_cancel(self, handle: ServerGoalHandle) -> CancelResponse:
        """Cancel the goal's task: a queued one ends now, a running one is canceled on its robot."""
        task = bytes(handle.goal_id.uuid).hex()
        if task in self._unplaced:
            why = "canceled by the client (before it was sent)"
            self._end_unplaced(task, Outcome.OPERATOR_CANCELED, why)
        elif task in self._watches and task in self.core.open_tasks:
            self.cancel(task, Outcome.OPERATOR_CANCELED, "canceled by the client")
        return CancelResponse.ACCEPT

    async def _execute(self, handle: ServerGoalHandle, dispatch: bool = False) -> Any:
        """Relay one accepted goal's task to its client; end the goal with the task's outcome.

        Args:
            handle: The goal.
            dispatch: A DispatchTask goal (its result: outcome, robot, each stop's result),
                else a NavigateToGoal one (the GP2 result).

        Returns:
            The result message.
        """
        watch = self._watches.get(bytes(handle.goal_id.uuid).hex())
        if watch is None:  # not accepted by this node's goal callback: cannot happen
            handle.abort()
            return DispatchTask.Result(outcome="lost") if dispatch else NavigateToGoal.Result()
        end: act.TaskEnded = await watch.done
        success = bool(end.success) and end.outcome == Outcome.SUCCEEDED
        if dispatch:
            result = DispatchTask.Result(
                success=success,
                outcome=end.outcome.value,
                robot=end.robot or "",
                stop_distance=list(end.stop_distance),
                stop_elapsed=list(end.stop_elapsed),
                message=end.message,
            )
        else:
            result = NavigateToGoal.Result(
                success=success, total_distance=end.total_distance, elapsed_time=end.elapsed_time
            )
        if end.outcome == Outcome.SUCCEEDED:
            handle.succeed()
        elif handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return result

    def destroy_node(self) -> None:
        """Stop the log's fsync thread (after its last fsync), then destroy the node."""
        self.syncer.stop()
        super().destroy_node()

    def close(self, reason: str = "fleet serve stopped") -> None:
        """Stop taking goals and end every task (running goals are canceled on their robots).

        Args:
            reason: Message recorded with the ``interrupted`` ends (a restart resends them).
        """
        self.closing = True
        for task_id in list(self._unplaced):
            self._end_unplaced(task_id, Outcome.INTERRUPTED, reason)
        self.stop_robot(None, Outcome.INTERRUPTED, reason)

    # ------------------------------------------------------------------ status
    def snapshot(self) -> list[RobotView]:
        """What each robot does, with its queue and predicted finish (ROS time).

        Returns:
            One view per robot, in the fleet's order.
        """
        views = []
        now = self.ros_now()
        for spec, s in zip(self.specs, self.status(), strict=True):
            open_count = len(s.queue) + (s.current is not None)
            ok, failed = self.counts[spec.name]
            views.append(
                RobotView(
                    name=spec.name,
                    namespace=spec.namespace,
                    state=f"{s.state} by {', '.join(s.waits_for)}" if s.waits_for else s.state,
                    goal=ok + failed + (s.current is not None),
                    goals=ok + failed + open_count,
                    distance_remaining=s.distance_remaining if s.current else math.nan,
                    pose=self.poses[spec.name],
                    succeeded=ok,
                    failed=failed,
                    queue=len(s.queue),
                    predicted_finish=now + s.predicted_finish if open_count else math.nan,
                )
            )
        return views

    def publish_status(self) -> None:
        """Publish the DiagnosticArray: one status per robot (state, queue, predicted finish)."""
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        currents = {s.name: s.current for s in self.status()}
        for view in self.snapshot():
            level = (
                DiagnosticStatus.ERROR
                if view.state == RobotState.OUT_OF_SERVICE
                else DiagnosticStatus.WARN
                if view.state in (RobotState.WAITING, RobotState.CANCELING)
                else DiagnosticStatus.OK
            )
            status = robot_diagnostic(view, level)
            values = self._task_values(view.name, currents[view.name])
            status.values += [KeyValue(key=k, value=v) for k, v in values]
            msg.status.append(status)
        self.status_pub.publish(msg)

    def _task_values(self, robot: str, current: str | None) -> list[tuple[str, str]]:
        """Status values of a robot's tasks: its current stop and its tasks at risk or held.

        Args:
            robot: Robot name.
            current: Its current task, None for none.

        Returns:
            ``stop`` (``k/n`` of the current task, "" without one), ``at_risk`` (open tasks
            predicted to miss their deadline), ``held`` (queued tasks before their earliest
            start).
        """
        now = self.ros_now()
        forecasts = self.core.forecasts(robot)
        stop = ""
        if current is not None and current in self.task_specs:
            spec = self.task_specs[current]
            stop = f"{(self.core.current_stop(current) or 0) + 1}/{len(spec.all_stops)}"
        held = sum(
            1 for t, *_ in forecasts
            if t != current and t in self.task_specs and self.task_specs[t].earliest_start > now
        )  # fmt: skip
        return [("stop", stop), ("at_risk", str(sum(r for *_, r in forecasts))),
                ("held", str(held))]  # fmt: skip


def dispatch_request(goal: DispatchTask.Goal) -> dict[str, Any]:
    """The request mapping of a DispatchTask goal (what :func:`validate_request` takes).

    Args:
        goal: The goal.

    Returns:
        Its fields (``robot`` "" for any robot).
    """
    fields = ("x", "y", "final_heading", "goal_tolerance", "yaw_tolerance")
    return {
        "stops": [{f: getattr(s, f) for f in fields} for s in goal.stops],
        "robot": goal.robot,
        "priority": goal.priority,
        "earliest_start": goal.earliest_start,
        "deadline": goal.deadline,
    }


def accepted_fields(task: Task) -> dict[str, Any]:
    """The fields of a task's ``accepted`` task log event (:mod:`fleet.core.tasklog`).

    Args:
        task: The task (at its first stop).

    Returns:
        Its goal (the first stop), settings, and for a task of several stops every stop.
    """
    fields = {
        "task": task.id,
        "robot": task.robot,
        "x": task.x,
        "y": task.y,
        "final_heading": task.final_heading,
        "goal_tolerance": task.goal_tolerance,
        "yaw_tolerance": task.yaw_tolerance,
        "timeout": task.timeout,
        "on_failure": task.on_failure.value,
        "priority": task.priority,
        "earliest_start": task.earliest_start,
        "deadline": task.deadline,
    }
    if task.stops:
        fields["stops"] = [dataclasses.asdict(s) for s in task.stops]
    return fields


# ---------------------------------------------------------------------------------- commands
def mission_tasks(mission: Mission) -> list[Task]:
    """The mission's work as tasks: goal lists pinned to their robots, a pool for any robot.

    Args:
        mission: A validated mission (robots only gives no tasks).

    Returns:
        Tasks with ids ``<robot>/<1-based index>`` (goal lists) or the pool task's name, with
        the mission's tolerances, timeouts and failure policies.
    """
    d = mission.defaults
    tasks = []
    for robot, goals in (mission.goals or {}).items():
        for k, g in enumerate(goals):
            tasks.append(
                Task(
                    id=f"{robot}/{k + 1}",
                    robot=robot,
                    x=g.x,
                    y=g.y,
                    final_heading=g.final_heading,
                    goal_tolerance=g.goal_tolerance or d.goal_tolerance,
                    yaw_tolerance=g.yaw_tolerance or d.yaw_tolerance,
                    timeout=g.timeout or d.timeout,
                    on_failure=mission.policy_for(robot, g),
                )
            )
    for t in mission.tasks or []:
        tolerances = (t.goal_tolerance or d.goal_tolerance, t.yaw_tolerance or d.yaw_tolerance)
        stops = [Stop(t.x, t.y, t.final_heading, *tolerances)]
        for s in t.stops or []:
            stops.append(Stop(s.x, s.y, s.final_heading, s.goal_tolerance or tolerances[0],
                              s.yaw_tolerance or tolerances[1]))  # fmt: skip
        tasks.append(
            Task(
                id=t.name,
                x=t.x,
                y=t.y,
                final_heading=t.final_heading,
                goal_tolerance=tolerances[0],
                yaw_tolerance=tolerances[1],
                timeout=t.timeout or d.timeout,
                on_failure=t.on_failure or d.on_failure,
                stops=tuple(stops) if len(stops) > 1 else (),
                robot=t.robot,
                priority=t.priority,
                earliest_start=t.earliest_start,
                deadline=t.deadline,
            )
        )
    return tasks
