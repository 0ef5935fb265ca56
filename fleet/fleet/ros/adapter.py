"""rclpy adapter of the dispatch core: ROS callbacks become events, the core's actions ROS calls.

:class:`FleetNode` owns one :class:`fleet.core.dispatch.Dispatcher` and, per robot, the clients of
its GP2 server: the ``NavigateToGoal`` action client, the ``get_result`` and ``cancel_goal``
services of that action (adoption, probes, cancels by id) and the server node's parameter services
(goal tolerances). Nothing blocks the executor: every step is a future callback or the 10 Hz
steady-clock tick (DESIGN §4), so the node runs on a ``SingleThreadedExecutor`` with
``use_sim_time``.

Clients of the fleet (the mission runner, an action server handing goals to the fleet) use
:meth:`FleetNode.submit`, :meth:`FleetNode.cancel`, :meth:`FleetNode.stop_robot`,
:meth:`FleetNode.status` and a :class:`TaskObserver` per task for its requests, feedback and end.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from action_msgs.srv import CancelGoal
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from unique_identifier_msgs.msg import UUID

from fleet.core import dispatch
from fleet.core.dispatch import actions as act
from fleet.core.dispatch import events as ev
from fleet.core.report import Outcome
from fleet.core.states import RobotState
from group_gp2.quaternion import yaw_from_quaternion
from group_gp2_interfaces.action import NavigateToGoal

#: Tolerance parameters of the GP2 server node.
_TOLERANCES = ("goal_tolerance", "yaw_tolerance")

READY_CHECK_EVERY = 10
"""Ticks (10 Hz) between two checks that a server already up is still there."""


@dataclass(frozen=True)
class RobotSpec:
    """A robot of the fleet as the adapter needs it.

    Attributes:
        name: Robot name (the core's key).
        namespace: ROS namespace of its server ("" = root).
        start: ``(x, y, yaw)`` start pose (first ETA).
    """

    name: str
    namespace: str
    start: tuple[float, float, float]


class TaskObserver:
    """Receives what happens to one task; override what you need (each default does nothing).

    Every method runs in the executor's thread, after the core has applied the event.
    """

    def requested(self, action: act.SendGoal | act.GetResult | act.CancelGoal) -> None:
        """A request about the task goes to its server now (send, adoption, cancel).

        Args:
            action: The request; probes of a silent server are not reported.
        """

    def notice(self, action: act.TaskAssigned | act.TaskAccepted) -> None:
        """The task was queued on a robot or its goal was accepted.

        Args:
            action: The notice.
        """

    def stop_reached(self, action: act.StopReached) -> None:
        """A stop of the task (one of several) was reached; its next stop follows on that robot.

        Args:
            action: The notice.
        """

    def feedback(self, robot: str, feedback: Any, pose: tuple[float, float, float]) -> None:
        """Feedback of the task's current goal.

        Args:
            robot: The robot running it.
            feedback: The ``NavigateToGoal.Feedback`` message.
            pose: ``(x, y, yaw)`` of its ``current_pose``.
        """

    def ended(self, end: act.TaskEnded) -> None:
        """The task ended (called exactly once).

        Args:
            end: Outcome, message, result and attempts.
        """


@dataclass
class _Link:
    """The ROS side of one robot (internal).

    Attributes:
        spec: The robot.
        client: Action client on ``<namespace>/navigate_to_goal``.
        result_client: ``_action/get_result`` (adoption and probes).
        cancel_client: ``_action/cancel_goal`` (cancels by id, resume resync).
        param_clients: The server node's parameter services, by service name.
        ready: The action server was discoverable at the last tick.
        handles: Accepted goals' handles by goal id.
        live_goal: Goal id whose feedback is relayed (the last one sent or adopted).
        original: The server's tolerances before the first override, None until read.
        applied: Tolerances this adapter set on the server.
        params: The SetTolerances waiting for its services or its answer.
        params_inflight: A parameter call is out.
        waiting: Requests waiting for their service to be ready (adoption, resync cancel).
        probe: The probe future in flight.
    """

    spec: RobotSpec
    client: ActionClient
    result_client: Any
    cancel_client: Any
    param_clients: dict[str, Any] = field(default_factory=dict)
    ready: bool = False
    handles: dict[str, ClientGoalHandle] = field(default_factory=dict)
    live_goal: str = ""
    original: dict[str, float] | None = None
    applied: dict[str, float] = field(default_factory=dict)
    params: act.SetTolerances | None = None
    params_inflight: bool = False
    waiting: list[act.GetResult | act.CancelGoal] = field(default_factory=list)
    probe: Future | None = None


class FleetNode(Node):
    """A Node that runs the dispatch core against the robots' GP2 servers."""

    def __init__(
        self,
        robots: Sequence[RobotSpec],
        *,
        config: dispatch.DispatchConfig | None = None,
        eta: dispatch.core.Eta | None = None,
        server_node: str = "navigate_to_goal_server",
        node_name: str = "fleet",
        max_evaluations: int | None = None,
        **node_kwargs: Any,
    ) -> None:
        """Create the core, the per-robot clients and the 10 Hz steady tick.

        Args:
            robots: The robots, in the fleet's order.
            config: Bounds of the dispatch rules (default
                :class:`fleet.core.dispatch.DispatchConfig`).
            eta: Predicted seconds for a robot at a pose to complete a task (robot choice, queue
                ETAs); default the core's :func:`fleet.core.dispatch.travel_time`.
            server_node: Node name of the servers (for their parameter services).
            node_name: This node's name.
            max_evaluations: Cap on ETA evaluations per "any robot" choice (None: exact; see
                :class:`fleet.core.dispatch.choice.RobotChoice`).
            **node_kwargs: Forwarded to ``Node`` (context, namespace, parameter_overrides...).
        """
        super().__init__(node_name, **node_kwargs)
        self.server_node = server_node
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.core = dispatch.Dispatcher(
            {r.name: r.start for r in robots},
            config=config,
            eta=eta or dispatch.travel_time,
            servers={r.name: f"on '{r.namespace}/navigate_to_goal'" for r in robots},
            max_evaluations=max_evaluations,
        )
        self._links: dict[str, _Link] = {}
        self._ticks = 0
        for spec in robots:
            action = f"{spec.namespace}/navigate_to_goal"
            self._links[spec.name] = _Link(
                spec,
                ActionClient(self, NavigateToGoal, action),
                # Created up front so that they are matched before a goal needs them.
                self.create_client(
                    NavigateToGoal.Impl.GetResultService, f"{action}/_action/get_result"
                ),
                self.create_client(CancelGoal, f"{action}/_action/cancel_goal"),
            )
        self._observers: dict[str, TaskObserver] = {}
        #: Open tasks by id, as submitted (the live scene shows their goals).
        self.task_specs: dict[str, ev.Task] = {}
        #: Goal ``(x, y)`` of each open goal the core inserted (traffic side-steps), by task id.
        self.inserted_goals: dict[str, tuple[float, float]] = {}
        self._events: deque[ev.Event] = deque()
        self._draining = False
        self._clock_seen = (0.0, 0.0)  # (ROS time, steady time when it last changed)
        self._clock_warned = False
        # Supervision runs on the steady clock: bounded waits must expire even if /clock stops.
        self.create_timer(0.1, self._tick, clock=self._steady)

    # ------------------------------------------------------------------ public API
    def submit(self, task: ev.Task, observer: TaskObserver | None = None) -> str:
        """Hand a task to the dispatcher (queued on its robot, or on the best robot).

        Args:
            task: The task (its id must be new).
            observer: Receives the task's requests, notices, feedback and end.

        Returns:
            The task id.

        Raises:
            ValueError: Unknown robot, or the id was submitted before.
        """
        if task.id in self._observers or task.id in self.core.open_tasks:
            raise ValueError(f"task {task.id!r} was already submitted")
        self._observers[task.id] = observer or TaskObserver()
        self.task_specs[task.id] = task
        self._post(ev.TaskSubmitted(task=task, **self._times()))
        return task.id

    def cancel(
        self,
        task: str,
        outcome: Outcome = Outcome.OPERATOR_CANCELED,
        reason: str = "canceled by the operator",
    ) -> None:
        """Cancel one task: a queued one ends at once, a running one is canceled on its robot.

        Args:
            task: Task id.
            outcome: Outcome recorded for it.
            reason: Message recorded with it.
        """
        self._post(ev.OperatorCancel(task=task, outcome=outcome, reason=reason, **self._times()))

    def stop_robot(
        self,
        robot: str | None = None,
        outcome: Outcome = Outcome.OPERATOR_CANCELED,
        reason: str = "canceled by the operator",
    ) -> None:
        """Put a robot (None: every robot) out of service: cancel its goal, end its queue.

        Args:
            robot: Robot name, None for all.
            outcome: ``operator_canceled``, ``mission_timeout`` or ``interrupted``.
            reason: Message recorded with it.
        """
        self._post(ev.OperatorCancel(robot=robot, outcome=outcome, reason=reason, **self._times()))

    def return_to_service(self, robot: str) -> None:
        """Put a robot that :meth:`stop_robot` took out of service back into service.

        Args:
            robot: Robot name.
        """
        self._post(ev.RobotInService(robot=robot, **self._times()))

    def server_exited(self, robot: str, why: str) -> None:
        """The process of a robot's server exited: its running goal is lost now.

        Args:
            robot: Robot name.
            why: What happened (label and exit code).
        """
        self._post(ev.ServerExited(robot=robot, why=why, **self._times()))

    def status(self) -> list[dispatch.RobotStatus]:
        """Each robot's phase, current task, queue and predicted finish.

        Returns:
            One status per robot, in the fleet's order.
        """
        return self.core.status()

    def inserted(self, action: act.TaskAssigned | act.TaskEnded) -> None:
        """A goal the core inserted (a traffic side-step) was assigned or ended: log it.

        Args:
            action: Its TaskAssigned or TaskEnded notice (``inserted`` set).
        """
        what = (
            f"to ({action.x:.2f}, {action.y:.2f}): {action.reason}"
            if isinstance(action, act.TaskAssigned)
            else f"{action.outcome.value}: {action.message}"
        )
        self.get_logger().info(f"[{action.robot}] inserted goal {action.task} {what}")

    # ------------------------------------------------------------------ clocks, events
    def steady_now(self) -> float:
        """Steady (monotonic) seconds.

        Returns:
            The steady clock's time.
        """
        return self._steady.now().nanoseconds * 1e-9

    def ros_now(self) -> float:
        """ROS time (sim time under ``use_sim_time``) in seconds, 0 before the first ``/clock``.

        Returns:
            The node clock's time.
        """
        return self.get_clock().now().nanoseconds * 1e-9

    def _times(self) -> dict[str, float]:
        """The ``now`` and ``ros_now`` fields of an event."""
        return {"now": self.steady_now(), "ros_now": self.ros_now()}

    def _post(self, event: ev.Event) -> None:
        """Apply an event and carry out its actions (events raised meanwhile queue up)."""
        self._events.append(event)
        if self._draining:
            return
        self._draining = True
        try:
            while self._events:
                for action in self.core.handle(self._events.popleft()):
                    self._do(action)
        finally:
            self._draining = False

    def _observer(self, task: str) -> TaskObserver:
        """The observer of a task."""
        return self._observers.get(task) or TaskObserver()

    def _do(self, action: act.Action) -> None:
        """Carry out one action of the core."""
        if isinstance(action, act.TaskEnded):
            self.task_specs.pop(action.task, None)
            self.inserted_goals.pop(action.task, None)
            self._observers.pop(action.task, TaskObserver()).ended(action)
            if action.inserted:
                self.inserted(action)
            return
        if isinstance(action, act.StopReached):
            self._observer(action.task).stop_reached(action)
            return
        if isinstance(action, act.TaskAssigned | act.TaskAccepted):
            self._observer(action.task).notice(action)
            if isinstance(action, act.TaskAssigned) and action.inserted:
                self.inserted_goals[action.task] = (action.x, action.y)
                self.inserted(action)
            return
        link = self._links[action.robot]
        if isinstance(action, act.SendGoal):
            self._observer(action.task).requested(action)
            self._send(link, action)
        elif isinstance(action, act.GetResult):
            if not action.probe:
                self._observer(action.task).requested(action)
                link.live_goal = action.goal_id
                link.waiting.append(action)
                self._flush_waiting(link)
            else:
                self._probe(link, action)
        elif isinstance(action, act.CancelGoal):
            if action.task:
                self._observer(action.task).requested(action)
            self._cancel(link, action)
        elif isinstance(action, act.SetTolerances):
            link.params = action
            self._configure(link)

    # ------------------------------------------------------------------ tick
    def _tick(self) -> None:
        """10 Hz: server discovery transitions, waiting requests, then the core's bounded waits."""
        current = {s.name: s for s in self.core.status()}
        self._ticks += 1
        for index, (name, link) in enumerate(self._links.items()):
            # Requests the core has given up on (its task moved on) are dropped, not sent late.
            task, state = current[name].current, current[name].state
            link.waiting = [a for a in link.waiting if a.task == task]
            if link.params is not None and state != RobotState.CONFIGURING:
                link.params = None
            # A graph query each: every tick while a server is not up yet, 1 Hz per robot once it
            # is (staggered; a lost server is also caught by the core's silence rule). At 50
            # robots the 10 Hz check of every server was 14 % of the runner.
            if not link.ready or (self._ticks + index) % READY_CHECK_EVERY == 0:
                ready = link.client.server_is_ready()
            else:
                ready = True
            if ready != link.ready:
                link.ready = ready
                kind = ev.ServerReady if ready else ev.ServerGone
                self._post(kind(robot=name, **self._times()))
            self._flush_waiting(link)
            if link.params is not None:
                self._configure(link)
        self._post(ev.Tick(**self._times()))
        self._watch_clock()

    def _watch_clock(self) -> None:
        """Warn once per stall when ROS time stops while goals run (sim paused or gone)."""
        if not self.get_parameter("use_sim_time").value:
            return
        now, ros_now = self.steady_now(), self.ros_now()
        if ros_now != self._clock_seen[0]:
            if self._clock_warned:
                self.get_logger().warn(
                    f"/clock advances again after {now - self._clock_seen[1]:.1f} s"
                )
            self._clock_seen, self._clock_warned = (ros_now, now), False
            return
        if self._clock_warned or now - self._clock_seen[1] < 2.0:
            return
        running = (RobotState.ACTIVE, RobotState.ADOPTING)
        if any(s.state in running for s in self.core.status()):
            self._clock_warned = True
            self.get_logger().warn(
                "/clock has not advanced for 2 s: the sim is paused, starved or gone; goals hold "
                "(servers that still answer are not lost; goal timeouts count sim time)"
            )

    # ------------------------------------------------------------------ goals
    def _send(self, link: _Link, a: act.SendGoal) -> None:
        """Send a goal whose id is the core's request id."""
        msg = NavigateToGoal.Goal()
        msg.goal_position.x, msg.goal_position.y = a.x, a.y
        msg.final_heading = a.final_heading
        link.live_goal = a.request_id
        future = link.client.send_goal_async(
            msg,
            feedback_callback=partial(self._on_feedback, link, a.task, a.request_id),
            goal_uuid=UUID(uuid=list(bytes.fromhex(a.request_id))),
        )
        future.add_done_callback(partial(self._on_goal_response, link, a.request_id))

    def _on_goal_response(self, link: _Link, goal_id: str, future: Future) -> None:
        """Acceptance or rejection of a goal request."""
        name = link.spec.name
        if future.exception() is not None:
            message = f"goal request failed: {future.exception()}"
            self._post(ev.RequestFailed(robot=name, request_id=goal_id, message=message,
                                        **self._times()))  # fmt: skip
            return
        handle: ClientGoalHandle = future.result()
        if not handle.accepted:
            self._post(ev.GoalRejected(robot=name, request_id=goal_id, **self._times()))
            return
        link.handles[goal_id] = handle
        handle.get_result_async().add_done_callback(partial(self._on_result, link, goal_id))
        self._post(ev.GoalAccepted(robot=name, request_id=goal_id, **self._times()))

    def _on_feedback(self, link: _Link, task: str, goal_id: str, msg: Any) -> None:
        """Feedback: an event for the core, then the task's observer (current goal only)."""
        p = msg.feedback.current_pose
        q = p.orientation
        try:
            yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
        except ValueError:  # a zero quaternion (scipy cannot normalise it): heading 0
            yaw = 0.0
        pose = (p.position.x, p.position.y, yaw)
        self._post(
            ev.Feedback(
                robot=link.spec.name, goal_id=goal_id, pose=pose,
                distance_remaining=msg.feedback.distance_remaining, **self._times(),
            )
        )  # fmt: skip
        if goal_id == link.live_goal and task in self._observers:
            self._observers[task].feedback(link.spec.name, msg.feedback, pose)

    def _on_result(self, link: _Link, goal_id: str, future: Future) -> None:
        """A goal's result (from its handle or a ``get_result`` call of an adopted goal)."""
        link.handles.pop(goal_id, None)
        name = link.spec.name
        if future.exception() is not None:
            message = f"result request failed: {future.exception()}"
            self._post(ev.RequestFailed(robot=name, request_id=goal_id, message=message,
                                        **self._times()))  # fmt: skip
            return
        response = future.result()
        result = response.result
        self._post(
            ev.Result(
                robot=name, goal_id=goal_id, status=response.status, success=bool(result.success),
                total_distance=result.total_distance, elapsed_time=result.elapsed_time,
                **self._times(),
            )
        )  # fmt: skip

    def _flush_waiting(self, link: _Link) -> None:
        """Send the adoption and resync requests whose services are ready now."""
        still = []
        for a in link.waiting:
            if isinstance(a, act.GetResult) and link.result_client.service_is_ready():
                request = NavigateToGoal.Impl.GetResultService.Request()
                request.goal_id.uuid = list(bytes.fromhex(a.goal_id))
                future = link.result_client.call_async(request)
                future.add_done_callback(partial(self._on_result, link, a.goal_id))
            elif isinstance(a, act.CancelGoal) and link.cancel_client.service_is_ready():
                future = link.cancel_client.call_async(CancelGoal.Request())  # zero id: all goals
                future.add_done_callback(partial(self._on_cancel_all, link, a.request_id))
            else:
                still.append(a)
        link.waiting = still

    def _probe(self, link: _Link, a: act.GetResult) -> None:
        """Ask a silent server for the result of an unknown goal: any live server answers."""
        if link.probe is not None and not link.probe.done():
            link.result_client.remove_pending_request(link.probe)  # unanswered: a fresh one
        link.probe = None
        if not link.result_client.service_is_ready():
            return
        request = NavigateToGoal.Impl.GetResultService.Request()
        request.goal_id.uuid = list(bytes.fromhex(a.goal_id))
        link.probe = link.result_client.call_async(request)

        def answered(fut: Future) -> None:
            """Any answer is a sign of life."""
            if fut.exception() is None:
                self._post(
                    ev.Result(robot=link.spec.name, goal_id=a.goal_id,
                              status=fut.result().status, **self._times())
                )  # fmt: skip

        link.probe.add_done_callback(answered)

    def _cancel(self, link: _Link, a: act.CancelGoal) -> None:
        """Cancel one goal (through its handle, else by id) or, without an id, every goal."""
        if a.goal_id is None:
            link.waiting.append(a)
            self._flush_waiting(link)
            return
        handle = link.handles.get(a.goal_id)
        if handle is not None:
            handle.cancel_goal_async()
            return
        request = CancelGoal.Request()
        request.goal_info.goal_id.uuid = list(bytes.fromhex(a.goal_id))
        link.cancel_client.call_async(request)  # best effort: nobody waits for the answer

    def _on_cancel_all(self, link: _Link, request_id: str, future: Future) -> None:
        """The answer to the resume resync (cancel every goal on the server)."""
        canceling = len(future.result().goals_canceling) if future.exception() is None else 0
        if canceling:
            self.get_logger().warn(
                f"[{link.spec.name}] canceled {canceling} goal(s) left running by a previous run"
            )
        self._post(ev.CancelAnswered(robot=link.spec.name, request_id=request_id,
                                     canceling=canceling, **self._times()))  # fmt: skip

    # ------------------------------------------------------------------ tolerances
    def _configure(self, link: _Link) -> None:
        """Carry out the pending SetTolerances as far as the parameter services allow.

        The values the server had before the first override are read once (``get_parameters``)
        and restored for goals without an override, so "no tolerance" always means the
        server's own. Called for the action and again from the tick while services are missing.
        """
        a = link.params
        if a is None or link.params_inflight:
            return
        need = {
            n: v for n, v in zip(_TOLERANCES, (a.goal_tolerance, a.yaw_tolerance), strict=True)
            if v is not None
        }  # fmt: skip
        if need and link.original is None:
            self._param_call(link, GetParameters, GetParameters.Request(names=list(_TOLERANCES)))
            return
        original = link.original or {}
        desired = {**{n: v for n, v in original.items() if n not in need}, **need}
        changes = {n: v for n, v in desired.items() if link.applied.get(n, original.get(n)) != v}
        if not changes:
            self._params_answer(link, True)
            return
        request = SetParameters.Request()
        for name, value in changes.items():
            value_msg = ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
            )
            request.parameters.append(Parameter(name=name, value=value_msg))
        self._param_call(link, SetParameters, request, changes)

    def _param_call(
        self, link: _Link, srv_type: Any, request: Any, changes: dict[str, float] | None = None
    ) -> None:
        """Call ``get_parameters`` or ``set_parameters`` of the server node when it is ready."""
        service = "get_parameters" if srv_type is GetParameters else "set_parameters"
        client = link.param_clients.get(service)
        if client is None:
            name = f"{link.spec.namespace}/{self.server_node}/{service}"
            client = link.param_clients[service] = self.create_client(srv_type, name)
        if not client.service_is_ready():
            return  # the tick tries again; the core bounds the wait
        link.params_inflight = True
        future = client.call_async(request)
        future.add_done_callback(partial(self._on_params, link, link.params, service, changes))

    def _on_params(
        self,
        link: _Link,
        a: act.SetTolerances,
        service: str,
        changes: dict[str, float] | None,
        future: Future,
    ) -> None:
        """Record the original or the applied tolerances, then continue or answer the core."""
        link.params_inflight = False
        if link.params is not a:
            self._configure(link)  # a newer request replaced this one
            return
        if future.exception() is not None:
            self._params_answer(link, False, f"{service} failed: {future.exception()}")
            return
        response = future.result()
        if service == "get_parameters":
            link.original = {
                n: v.double_value
                for n, v in zip(_TOLERANCES, response.values, strict=False)
                if v.type == ParameterType.PARAMETER_DOUBLE
            }
            if not link.original:
                link.original = None
                self._params_answer(link, False, "server has no tolerance parameters")
                return
            self._configure(link)
            return
        bad = [r.reason for r in response.results if not r.successful]
        if bad:
            self._params_answer(link, False, str(bad))
            return
        link.applied.update(changes or {})
        self._params_answer(link, True)

    def _params_answer(self, link: _Link, ok: bool, message: str = "") -> None:
        """Answer the pending SetTolerances."""
        a, link.params = link.params, None
        self._post(ev.TolerancesSet(robot=link.spec.name, request_id=a.request_id, ok=ok,
                                    message=message, **self._times()))  # fmt: skip
