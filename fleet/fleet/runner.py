"""Mission runner node: one NavigateToGoal action client per robot, robots in parallel.

Goals are strictly sequential per robot (goal k+1 is sent only after the result of goal k) while all
robots run at once. Nothing blocks the executor: every step is a future callback or a timer tick
(DESIGN §4), so the node runs on a ``SingleThreadedExecutor`` together with ``use_sim_time``.

Interfaces (relative to the node, default name ``fleet_runner``):
- ``~/cancel_all`` (std_srvs/Trigger): cancel every robot's current and remaining goals.
- ``~/cancel/<robot>`` (std_srvs/Trigger): cancel one robot's current and remaining goals.
- ``~/status`` (diagnostic_msgs/DiagnosticArray, 1 Hz ROS time): one status per robot and one for
  the mission.
"""

from __future__ import annotations

import math
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from action_msgs.msg import GoalStatus
from action_msgs.srv import CancelGoal
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from std_srvs.srv import Trigger
from unique_identifier_msgs.msg import UUID

from fleet.mission import FailurePolicy
from fleet.report import OPEN, GoalReport, Outcome, Report, write_report
from fleet.rules import Liveness, ServerSilence
from fleet.states import MissionState, RobotEnd, RobotState
from fleet.view import RobotView
from group_gp2.controller import format_goal, format_totals, yaw_from_quaternion
from group_gp2_interfaces.action import NavigateToGoal

#: Seconds a server must have been discoverable before the first goal request: a request sent the
#: moment discovery completes on our side can be lost while the server side still matches.
SETTLE_S = 1.0
#: Seconds to wait for the answer to a goal request before it is sent again (with a new id, after
#: canceling the old id in case only the answer was lost), and how many extra requests are made.
REQUEST_TIMEOUT_S, REQUEST_RETRIES = 5.0, 2

#: Failure outcomes to which the failure policy applies.
_FAILURES = (
    Outcome.FAILED,
    Outcome.CANCELED,
    Outcome.TIMEOUT,
    Outcome.REJECTED,
    Outcome.LOST,
    Outcome.NO_SERVER,
)
#: Report / robot end state for each outcome that stops a whole robot (operator or run end).
_STOP_STATES = {
    Outcome.OPERATOR_CANCELED: RobotEnd.CANCELED,
    Outcome.MISSION_TIMEOUT: RobotEnd.TIMEOUT,
    Outcome.INTERRUPTED: RobotEnd.INTERRUPTED,
}


@dataclass
class _Robot:
    """Runtime state of one robot (internal to the runner).

    Attributes:
        name: Robot name.
        namespace: Namespace.
        client: The action client on ``<namespace>/navigate_to_goal``.
        goals: This robot's goal records (shared with the report).
        state: Phase of the dispatch (:class:`fleet.states.RobotState`).
        current: The goal being worked on.
        token: Incremented per send; stale callbacks carry an old token and are ignored.
        handle: The accepted goal's handle.
        deadline: Steady-clock deadline of the current bounded wait.
        ros_deadline: ROS-time deadline of the goal timeout.
        last_alive: Steady time of the last feedback (or acceptance).
        not_ready_since: Steady time since when the server has not been discoverable.
        pending_outcome: Outcome to record when the result of a cancel we sent arrives.
        cancel_deadline: Steady-clock bound on waiting for that result.
        feedback: Last feedback message.
        param_clients: Clients of the server node's parameter services, by service name.
        original: The server's tolerances before the first per-goal override.
        applied: Tolerances this runner set on the server.
        pending_params: Tolerances of the SetParameters call in flight.
        final: How the robot's work ended, once it is done (:class:`fleet.states.RobotEnd`).
        stop: Set by an operator cancel or a mission abort: the outcome and reason given to every
            remaining goal once the current one ends, whatever its outcome.
        params_inflight: A SetParameters call is pending.
        pose: Last feedback pose ``(x, y, yaw)``.
        resync: On resume: cancel whatever goal a dead runner left running before sending.
        ready_since: Steady time since when the action server has been discoverable.
        request_uuid: Goal id (hex) of the goal request in flight.
        request_tries: Goal requests sent for the current goal.
        request_deadline: Steady deadline for the answer to the goal request in flight.
        resync_client: Client of the server's ``_action/cancel_goal`` service.
        result_client: Client of the server's ``_action/get_result`` service (adoption on resume).
        hold_until: Steady time before which no goal is sent (lets a canceled orphan finish).
        last_sample: Last path sample ``(wall time, x, y)``.
        silence: Liveness of the server during the goal (feedback and probe answers).
        probe: The probe request in flight (a ``get_result`` future), if any.
    """

    name: str
    namespace: str
    client: ActionClient
    goals: list[GoalReport]
    state: RobotState = RobotState.IDLE
    current: GoalReport | None = None
    token: int = 0
    handle: ClientGoalHandle | None = None
    deadline: float = 0.0
    ros_deadline: float | None = None
    last_alive: float = 0.0
    not_ready_since: float | None = None
    pending_outcome: Outcome | None = None
    cancel_deadline: float = 0.0
    feedback: Any = None
    param_clients: dict[str, Any] = field(default_factory=dict)
    original: dict[str, float] = field(default_factory=dict)
    applied: dict[str, float] = field(default_factory=dict)
    pending_params: dict[str, float] = field(default_factory=dict)
    final: RobotEnd | None = None
    stop: tuple[Outcome, str] | None = None
    params_inflight: bool = False
    pose: tuple[float, float, float] | None = None
    resync: bool = False
    ready_since: float | None = None
    request_uuid: str = ""
    request_tries: int = 0
    request_deadline: float = 0.0
    resync_client: Any = None
    result_client: Any = None
    hold_until: float = 0.0
    last_sample: tuple[float, float, float] = field(default=(0.0, math.inf, math.inf))
    silence: ServerSilence = field(default_factory=ServerSilence)
    probe: Any = None


class MissionRunner(Node):
    """Dispatches a planned mission (a :class:`~fleet.report.Report`) to per-robot servers."""

    def __init__(
        self,
        report: Report,
        report_path: str | Path | None = None,
        *,
        server_timeout: float = 30.0,
        feedback_timeout: float = 5.0,
        lost_grace: float = 2.0,
        stalled_bound: float = 30.0,
        server_node: str = "navigate_to_goal_server",
        node_name: str = "fleet_runner",
        **node_kwargs: Any,
    ) -> None:
        """Create the clients, services, status publisher and timers (dispatch starts in start()).

        Args:
            report: The plan; its goal records are updated in place as the mission runs.
            report_path: Where the report is written atomically after every change (None: nowhere).
            server_timeout: Wall seconds to wait for an action server before a goal counts as
                ``no_server``.
            feedback_timeout: Seconds without a sign of life on both the wall clock and the ROS
                clock after which an active goal's server counts as lost (the GP2 server sends
                feedback at 1-5 Hz of sim time; the runner probes it once feedback is overdue).
                See :class:`fleet.rules.ServerSilence`: a paused ``/clock`` is not a dead server.
            lost_grace: Wall seconds the server may be undiscoverable mid-goal before it is lost.
            stalled_bound: Wall seconds without any answer after which a server is lost even
                though ROS time stood still (a paused or dead sim).
            server_node: Node name of the servers (for their ``set_parameters`` service).
            node_name: This node's name.
            **node_kwargs: Forwarded to ``Node`` (context, namespace, parameter_overrides...).
        """
        super().__init__(node_name, **node_kwargs)
        self.report = report
        self.report_path = Path(report_path) if report_path else None
        self.server_timeout = server_timeout
        self.feedback_timeout = feedback_timeout
        self.lost_grace = lost_grace
        self.stalled_bound = stalled_bound
        self._clock_seen = (0.0, 0.0)  # (ROS time, steady time when it last changed)
        self._clock_warned = False
        self.server_node = server_node
        self.done = False
        self.done_future = Future()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._mission_aborted = False
        self.robots: dict[str, _Robot] = {}
        for rec in report.robots:
            client = ActionClient(self, NavigateToGoal, f"{rec.namespace}/navigate_to_goal")
            goals = report.robot_goals(rec.name)
            robot = _Robot(rec.name, rec.namespace, client, goals)
            robot.silence = ServerSilence(threshold=feedback_timeout, stalled_bound=stalled_bound)
            # Created up front so that it is matched before a goal needs it: probes of a silent
            # server (an unknown goal id, answered at once) and adoption on resume.
            robot.result_client = self.create_client(
                NavigateToGoal.Impl.GetResultService,
                f"{rec.namespace}/navigate_to_goal/_action/get_result",
            )
            # A goal with attempts but still pending was interrupted by a runner crash: its server
            # may still be executing it for the dead runner, and would reject a second goal.
            robot.resync = any(g.outcome == Outcome.PENDING and g.attempts for g in goals)
            self.robots[rec.name] = robot
            self.create_service(
                Trigger, f"~/cancel/{rec.name}", partial(self._on_cancel_srv, rec.name)
            )
        self.create_service(Trigger, "~/cancel_all", self._on_cancel_all_srv)
        self.status_pub = self.create_publisher(DiagnosticArray, "~/status", 10)
        self.create_timer(1.0, self._publish_status)
        # Supervision runs on the steady clock: bounded waits must expire even if /clock stops.
        self.create_timer(0.1, self._tick, clock=self._steady)
        self._started = False
        self._start_requested = False
        self._start_wait = self._now()

    # ------------------------------------------------------------------ helpers
    def _now(self) -> float:
        """Steady (monotonic) seconds."""
        return self._steady.now().nanoseconds * 1e-9

    def _ros_now(self) -> float:
        """ROS time (sim time under ``use_sim_time``) in seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _save(self) -> None:
        """Write the report atomically, if a path was given."""
        if self.report_path is not None:
            write_report(self.report, self.report_path)

    # ------------------------------------------------------------------ dispatch
    def start(self) -> None:
        """Start every robot on its first open goal (robots run in parallel).

        Under ``use_sim_time`` the dispatch waits (bounded by ``server_timeout``, from the tick)
        for the first ``/clock`` message: without it goal timeouts and ROS timestamps would be 0.
        """
        if self._started:
            return
        self._start_requested = True
        if self.get_parameter("use_sim_time").value and self._ros_now() == 0.0:
            waited = self._now() - self._start_wait
            if waited < self.server_timeout:
                return  # the tick calls start() again
            self.get_logger().error(
                f"no /clock within {self.server_timeout:.0f} s: starting anyway"
            )
        self._started = True
        for robot in self.robots.values():
            self._next(robot)
        self._save()
        self._check_done()

    def _next(self, robot: _Robot) -> None:
        """Move a robot to its next pending goal, or finish it."""
        robot.current, robot.handle, robot.pending_outcome = None, None, None
        robot.request_tries = 0
        nxt = next((g for g in robot.goals if g.outcome == Outcome.PENDING), None)
        if nxt is None:
            robot.state = RobotState.DONE
            robot.final = robot.final or RobotEnd.DONE
            return
        robot.current = nxt
        robot.state = RobotState.WAITING
        robot.deadline = self._now() + self.server_timeout

    def _tick(self) -> None:
        """10 Hz supervision: server waits, timeouts, lost servers, cancel bounds."""
        if not self._started:
            if self._start_requested:
                self.start()
            return
        now = self._now()
        self._watch_clock(now)
        for robot in self.robots.values():
            goal = robot.current
            if goal is None:
                continue
            if robot.state == RobotState.WAITING:
                if now < robot.hold_until:
                    continue
                if robot.client.server_is_ready():
                    robot.ready_since = robot.ready_since or now
                    if now - robot.ready_since < SETTLE_S:
                        continue
                    if robot.resync:
                        self._resync(robot)
                    else:
                        self._configure(robot)
                elif now > robot.deadline:
                    robot.ready_since = None
                    self._finish(
                        robot,
                        Outcome.NO_SERVER,
                        msg=f"no action server on "
                        f"'{robot.namespace}/navigate_to_goal' within "
                        f"{self.server_timeout:.0f} s",
                    )
            elif robot.state == RobotState.CONFIGURING:
                if now > robot.deadline:
                    msg = "could not set the goal's tolerances (no parameter service)"
                    self._finish(robot, Outcome.REJECTED, msg=msg)
                else:
                    self._configure(robot)
            elif robot.state in (RobotState.SENDING, RobotState.ACTIVE, RobotState.ADOPTING):
                ready = robot.client.server_is_ready()
                robot.not_ready_since = None if ready else (robot.not_ready_since or now)
                gone = (
                    robot.not_ready_since is not None
                    and now - robot.not_ready_since > self.lost_grace
                )
                verdict, why_silent = (Liveness.OK, "")
                if robot.state in (RobotState.ACTIVE, RobotState.ADOPTING):
                    verdict, why_silent = robot.silence.check(now, self._ros_now())
                    if verdict == Liveness.PROBE:
                        self._probe(robot)
                silent = verdict == Liveness.LOST
                if robot.state == RobotState.SENDING and now > robot.request_deadline and not gone:
                    if robot.request_tries <= REQUEST_RETRIES:
                        self._retry_request(robot)
                    else:
                        # Discoverable but mute: a crashed server stays in the graph until its
                        # DDS lease expires.
                        msg = f"no answer to {robot.request_tries} goal requests"
                        self._lose(robot, msg, outcome=Outcome.NO_SERVER)
                elif gone or silent:
                    why = f"silent: {why_silent}"
                    if gone:
                        why = f"undiscoverable for {self.lost_grace:g} s"
                    self._lose(robot, f"action server vanished mid-goal ({why})")
                elif (
                    robot.state in (RobotState.ACTIVE, RobotState.ADOPTING)
                    and robot.ros_deadline is not None
                ):
                    ros_now = self._ros_now()
                    if robot.ros_deadline < 0.0 and ros_now > 0.0:  # first clock since the send
                        robot.ros_deadline = ros_now - robot.ros_deadline
                    elif robot.ros_deadline >= 0.0 and ros_now > robot.ros_deadline:
                        self._request_cancel(robot, Outcome.TIMEOUT)
            elif robot.state == RobotState.CANCELING and now > robot.cancel_deadline:
                self._lose(robot, "no result after cancel", outcome=robot.pending_outcome)

    def servers_exited(self, namespaces: list[str], why: str) -> None:
        """A server process this run started exited: its robots' running goals are lost now.

        Certain and immediate, unlike the silence rule, which has to allow for a starved server
        (a crashed process stays in the DDS graph until its lease expires). Goals not sent yet
        wait for a server as usual (``no_server`` after ``server_timeout``).

        Args:
            namespaces: Namespaces the process hosted.
            why: What happened (label and exit code).
        """
        wanted = {ns.rstrip("/") for ns in namespaces}
        for robot in self.robots.values():
            if robot.namespace.rstrip("/") in wanted and robot.state in (
                RobotState.SENDING,
                RobotState.ACTIVE,
                RobotState.ADOPTING,
                RobotState.CANCELING,
                RobotState.CONFIGURING,
            ):
                outcome = robot.pending_outcome if robot.state == RobotState.CANCELING else None
                self._lose(robot, f"action server vanished mid-goal ({why})", outcome=outcome)

    def _watch_clock(self, now: float) -> None:
        """Warn once per stall when ROS time stops while goals run (sim paused or gone)."""
        if not self.get_parameter("use_sim_time").value:
            return
        ros_now = self._ros_now()
        if ros_now != self._clock_seen[0]:
            if self._clock_warned:
                self.get_logger().warn(
                    f"/clock advances again after {now - self._clock_seen[1]:.1f} s"
                )
            self._clock_seen, self._clock_warned = (ros_now, now), False
            return
        if self._clock_warned or now - self._clock_seen[1] < 2.0:
            return
        if any(r.state in (RobotState.ACTIVE, RobotState.ADOPTING) for r in self.robots.values()):
            self._clock_warned = True
            self.get_logger().warn(
                "/clock has not advanced for 2 s: the sim is paused, starved or gone; goals hold "
                "(servers that still answer are not lost; goal timeouts count sim time)"
            )

    def _probe(self, robot: _Robot) -> None:
        """Ask a silent server for the result of an unknown goal: any action server answers at once.

        Args:
            robot: The robot whose feedback is overdue.
        """
        client = robot.result_client
        if robot.probe is not None:
            if robot.probe.done():
                robot.probe = None
            else:
                client.remove_pending_request(robot.probe)  # unanswered: send a fresh one
                robot.probe = None
        if not client.service_is_ready():
            return
        request = NavigateToGoal.Impl.GetResultService.Request()
        request.goal_id.uuid = list(uuid.uuid4().bytes)
        token = robot.token
        future = client.call_async(request)
        robot.probe = future

        def answered(fut: Future) -> None:
            """Count the answer as a sign of life of the current goal's server."""
            if token == robot.token and fut.exception() is None:
                robot.silence.answered()

        future.add_done_callback(answered)

    def _resync(self, robot: _Robot) -> None:
        """On resume, deal with the goal a crashed runner left on the server.

        When the report holds the interrupted goal's id, the runner adopts it: it asks the server
        for that goal's result (``_action/get_result``), which answers when the goal ends, or at
        once if it already ended, so the goal is neither repeated nor lost; an unknown id (server
        restarted) means the goal is sent again. Without an id (the crash came before acceptance),
        every goal on the server is canceled (a cancel request with a zero id) and the goal is sent
        again one second later: the GP2 server would reject a second goal while one runs.

        Args:
            robot: The robot whose server is ready.
        """
        goal = robot.current
        assert goal is not None
        if goal.goal_id:
            if not robot.result_client.service_is_ready():
                return
            robot.resync = False
            robot.state = RobotState.ADOPTING
            robot.token += 1
            robot.not_ready_since = None
            robot.silence.reset(self._now(), self._ros_now())
            robot.ros_deadline = (
                goal.started_ros + goal.timeout if goal.timeout and goal.started_ros else None
            )
            goal.outcome = Outcome.ACTIVE
            self.get_logger().warn(
                f"[{robot.name}] adopting goal {goal.index + 1} left running by a previous runner"
            )
            request = NavigateToGoal.Impl.GetResultService.Request()
            request.goal_id.uuid = list(bytes.fromhex(goal.goal_id))
            future = robot.result_client.call_async(request)
            future.add_done_callback(partial(self._on_result, robot, robot.token))
            return
        if robot.resync_client is None:
            robot.resync_client = self.create_client(
                CancelGoal, f"{robot.namespace}/navigate_to_goal/_action/cancel_goal"
            )
        if not robot.resync_client.service_is_ready():
            return
        robot.resync = False
        robot.state = RobotState.RESYNCING

        def done(future: Future) -> None:
            """Continue once the server answered the cancel-all request."""
            if robot.state != RobotState.RESYNCING:
                return
            canceled = len(future.result().goals_canceling) if future.exception() is None else 0
            if canceled:
                self.get_logger().warn(
                    f"[{robot.name}] canceled {canceled} goal(s) left running by a previous runner"
                )
            robot.state = RobotState.WAITING
            robot.hold_until = self._now() + (1.0 if canceled else 0.0)
            robot.deadline = self._now() + self.server_timeout

        robot.resync_client.call_async(CancelGoal.Request()).add_done_callback(done)

    def _configure(self, robot: _Robot) -> None:
        """Apply the goal's tolerances on the robot's server, then send the goal.

        A goal with a tolerance sets that server parameter (``set_parameters``) first; the values
        the server had before the first override are read once (``get_parameters``) and restored
        for later goals without an override, so "no tolerance" always means the server's own.
        Called from the tick while ``waiting`` (server ready) or ``configuring`` (bounded wait for
        the parameter services).

        Args:
            robot: The robot whose server is ready.
        """
        goal = robot.current
        assert goal is not None
        wanted = {"goal_tolerance": goal.goal_tolerance, "yaw_tolerance": goal.yaw_tolerance}
        need = {n: v for n, v in wanted.items() if v is not None}
        if need and not robot.original:
            request: Any = GetParameters.Request(names=list(wanted))
            self._param_call(robot, GetParameters, "get_parameters", request)
            return
        desired = {**{n: v for n, v in robot.original.items() if n not in need}, **need}
        changes = {
            n: v for n, v in desired.items() if robot.applied.get(n, robot.original.get(n)) != v
        }
        if not changes:
            self._send(robot)
            return
        request = SetParameters.Request()
        for name, value in changes.items():
            value_msg = ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
            )
            request.parameters.append(Parameter(name=name, value=value_msg))
        robot.pending_params = changes
        self._param_call(robot, SetParameters, "set_parameters", request)

    def _param_call(self, robot: _Robot, srv_type: Any, service: str, request: Any) -> None:
        """Call one of the server node's parameter services (bounded wait, never blocking).

        Args:
            robot: The robot.
            srv_type: GetParameters or SetParameters.
            service: Service name below the server node.
            request: The request.
        """
        if robot.state != RobotState.CONFIGURING:
            robot.state = RobotState.CONFIGURING
            robot.deadline = self._now() + self.server_timeout
        client = robot.param_clients.get(service)
        if client is None:
            name = f"{robot.namespace}/{self.server_node}/{service}"
            client = robot.param_clients[service] = self.create_client(srv_type, name)
        if robot.params_inflight or not client.service_is_ready():
            return  # the tick calls _configure again
        robot.token += 1
        robot.params_inflight = True
        future = client.call_async(request)
        future.add_done_callback(partial(self._on_params, robot, robot.token, service))

    def _on_params(self, robot: _Robot, token: int, service: str, future: Future) -> None:
        """Record the server's original tolerances or the applied ones, then continue.

        Args:
            robot: The robot.
            token: The send token this call belongs to.
            service: ``get_parameters`` or ``set_parameters``.
            future: The service future.
        """
        if token != robot.token or robot.state != RobotState.CONFIGURING:
            return
        robot.params_inflight = False
        if future.exception() is not None:
            self._finish(robot, Outcome.REJECTED, msg=f"{service} failed: {future.exception()}")
            return
        response = future.result()
        if service == "get_parameters":
            names = ("goal_tolerance", "yaw_tolerance")
            robot.original = {
                n: v.double_value
                for n, v in zip(names, response.values, strict=False)
                if v.type == ParameterType.PARAMETER_DOUBLE
            }
            if not robot.original:
                self._finish(robot, Outcome.REJECTED, msg="server has no tolerance parameters")
                return
            self._configure(robot)
            return
        bad = [r.reason for r in response.results if not r.successful]
        if bad:
            self._finish(robot, Outcome.REJECTED, msg=f"server refused tolerances: {bad}")
            return
        robot.applied.update(robot.pending_params)
        self._send(robot)

    def _send(self, robot: _Robot) -> None:
        """Send the robot's current goal."""
        goal = robot.current
        assert goal is not None
        msg = NavigateToGoal.Goal()
        msg.goal_position.x, msg.goal_position.y = goal.x, goal.y
        msg.final_heading = goal.final_heading
        robot.token += 1
        robot.state = RobotState.SENDING
        robot.deadline = self._now() + self.server_timeout
        robot.not_ready_since = None
        robot.feedback = None
        goal.outcome, goal.attempts = Outcome.ACTIVE, goal.attempts + 1
        goal.started_at, goal.started_ros = time.time(), self._ros_now()
        goal.finished_at = goal.finished_ros = None
        robot.ros_deadline = goal.started_ros + goal.timeout if goal.timeout else None
        if goal.timeout and goal.started_ros == 0.0:
            robot.ros_deadline = -goal.timeout  # no /clock yet: the tick starts the timeout later
        self.get_logger().info(
            f"[{robot.name}] sending goal {goal.index + 1}/{len(robot.goals)}: "
            f"{format_goal(goal.x, goal.y, goal.final_heading)}"
        )
        goal_uuid = uuid.uuid4().bytes
        robot.request_uuid, robot.request_tries = goal_uuid.hex(), robot.request_tries + 1
        robot.request_deadline = self._now() + min(REQUEST_TIMEOUT_S, self.server_timeout)
        future = robot.client.send_goal_async(
            msg,
            feedback_callback=partial(self._on_feedback, robot, robot.token),
            goal_uuid=UUID(uuid=list(goal_uuid)),
        )
        future.add_done_callback(partial(self._on_goal_response, robot, robot.token))
        self._save()

    def _retry_request(self, robot: _Robot) -> None:
        """Resend an unanswered goal request, one second later and with a new id.

        The old id is canceled first, in case only the answer was lost and the goal runs.
        """
        self.get_logger().warn(
            f"[{robot.name}] no answer to goal request {robot.request_tries}: sending it again"
        )
        self._cancel_by_id(robot, robot.request_uuid)
        robot.token += 1  # a late answer to the old request is ignored
        now = self._now()
        robot.state, robot.hold_until, robot.deadline = (
            RobotState.WAITING,
            now + 1.0,
            now + self.server_timeout,
        )

    def _on_goal_response(self, robot: _Robot, token: int, future: Future) -> None:
        """Handle acceptance or rejection of a sent goal."""
        if token != robot.token or robot.state not in (RobotState.SENDING, RobotState.CANCELING):
            return
        if future.exception() is not None:
            self._finish(robot, Outcome.LOST, msg=f"goal request failed: {future.exception()}")
            return
        handle: ClientGoalHandle = future.result()
        if not handle.accepted:
            self._finish(robot, Outcome.REJECTED, msg="goal rejected by the server")
            return
        robot.handle = handle
        robot.current.goal_id = bytes(handle.goal_id.uuid).hex()
        robot.last_alive = self._now()
        robot.silence.reset(robot.last_alive, self._ros_now())
        handle.get_result_async().add_done_callback(partial(self._on_result, robot, token))
        if robot.state == RobotState.CANCELING:  # a cancel arrived while the request was in flight
            handle.cancel_goal_async()
        else:
            robot.state = RobotState.ACTIVE
        self._save()  # the goal id lets a resumed runner adopt this goal

    def _on_feedback(self, robot: _Robot, token: int, msg: Any) -> None:
        """Record feedback (liveness, distance remaining, sampled path)."""
        if token != robot.token:
            return
        robot.feedback = msg.feedback
        robot.last_alive = self._now()
        robot.silence.feedback(self._ros_now())
        p = msg.feedback.current_pose
        q = p.orientation
        try:
            yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
        except ValueError:  # a zero quaternion (scipy cannot normalise it): heading 0, as before
            yaw = 0.0
        robot.pose = (p.position.x, p.position.y, yaw)
        t, x, y = time.time(), p.position.x, p.position.y
        last = robot.last_sample
        if t - last[0] > 1.0 or math.hypot(x - last[1], y - last[2]) > 0.05:
            robot.last_sample = (t, x, y)
            next(r for r in self.report.robots if r.name == robot.name).path.append((t, x, y))

    def _on_result(self, robot: _Robot, token: int, future: Future) -> None:
        """Turn the action result into the goal's outcome."""
        if token != robot.token or robot.state not in (
            RobotState.ACTIVE,
            RobotState.CANCELING,
            RobotState.SENDING,
            RobotState.ADOPTING,
        ):
            return
        if future.exception() is not None:
            self._finish(robot, Outcome.LOST, msg=f"result request failed: {future.exception()}")
            return
        response = future.result()
        if robot.state == RobotState.ADOPTING and response.status == GoalStatus.STATUS_UNKNOWN:
            # The server does not know the goal (it restarted): send it again.
            self.get_logger().warn(f"[{robot.name}] interrupted goal unknown to the server: resend")
            robot.state, robot.deadline = RobotState.WAITING, self._now() + self.server_timeout
            return
        self._handle_result(robot, response.status, response.result)

    def _handle_result(self, robot: _Robot, status: int, result: Any) -> None:
        """Map a terminal goal status and result to the goal's outcome and finish it."""
        if status == GoalStatus.STATUS_SUCCEEDED and result.success:
            outcome, msg = Outcome.SUCCEEDED, "goal reached"
        elif status == GoalStatus.STATUS_CANCELED:
            outcome = robot.pending_outcome or Outcome.CANCELED
            msg = {
                Outcome.CANCELED: "canceled by another client on the action server",
                Outcome.TIMEOUT: f"timed out after {robot.current.timeout} s",
                Outcome.OPERATOR_CANCELED: "canceled by the operator",
                Outcome.ABORTED: "canceled by the runner: mission aborted",
            }.get(outcome, "canceled")
            if robot.stop is not None and outcome == robot.stop[0]:
                msg = robot.stop[1]
        else:
            outcome = robot.pending_outcome or Outcome.FAILED
            msg = f"server ended the goal with status {status}, success={result.success}"
        self._finish(robot, outcome, result=result, msg=msg)

    # ------------------------------------------------------------------ endings
    def _lose(self, robot: _Robot, msg: str, outcome: Outcome | None = None) -> None:
        """Give up on a goal whose server vanished (best-effort cancel, late results ignored)."""
        if robot.handle is not None:
            robot.handle.cancel_goal_async()
        robot.token += 1  # late callbacks of this goal are now stale
        self._finish(robot, outcome or Outcome.LOST, msg=msg)
        # If the server was only slow, give the cancel time to land before the next goal (the
        # GP2 server rejects a goal while another one runs).
        robot.hold_until = self._now() + 1.0

    def _request_cancel(
        self, robot: _Robot, outcome: Outcome, stop: tuple[Outcome, str] | None = None
    ) -> None:
        """Cancel the robot's running goal; its result will carry ``outcome``.

        Args:
            robot: The robot.
            outcome: Outcome to record once the server confirms the cancel.
            stop: When given, the outcome and reason for every remaining goal of the robot.
        """
        if stop is not None and robot.stop is None:
            robot.stop = stop
        if robot.current is None or robot.state == RobotState.CANCELING:
            return
        robot.pending_outcome = outcome
        robot.cancel_deadline = self._now() + 5.0
        if robot.state in (
            RobotState.WAITING,
            RobotState.CONFIGURING,
            RobotState.RESYNCING,
        ):  # nothing sent yet
            robot.token += 1
            why = robot.stop[1] if robot.stop is not None and robot.stop[0] == outcome else ""
            self._finish(robot, outcome, msg=f"{why or 'canceled'} (before it was sent)")
            return
        if robot.handle is not None:
            robot.handle.cancel_goal_async()
        elif robot.state == RobotState.ADOPTING:
            self._cancel_by_id(robot, robot.current.goal_id)
        robot.state = RobotState.CANCELING
        self.get_logger().warn(f"[{robot.name}] canceling goal ({outcome.value})")

    def _cancel_by_id(self, robot: _Robot, goal_id: str) -> None:
        """Cancel a goal we hold no handle for (adopted, or unanswered) by its id."""
        if robot.resync_client is None:
            robot.resync_client = self.create_client(
                CancelGoal, f"{robot.namespace}/navigate_to_goal/_action/cancel_goal"
            )
        request = CancelGoal.Request()
        request.goal_info.goal_id.uuid = list(bytes.fromhex(goal_id))
        robot.resync_client.call_async(request)

    def _finish(
        self, robot: _Robot, outcome: Outcome, *, result: Any = None, msg: str = ""
    ) -> None:
        """Record the current goal's outcome, apply the failure policy and move on.

        Policies (resolved per goal): ``continue`` goes on with the robot's next goal;
        ``abort_robot`` skips the robot's remaining goals; ``abort_mission`` also cancels every
        other robot's current goal (outcome ``aborted``) and skips all remaining goals. An operator
        cancel ends the robot whatever the outcome of the goal that was running.

        Args:
            robot: The robot.
            outcome: How the goal ended.
            result: The action result, when one arrived.
            msg: Detail for the report and log.
        """
        goal = robot.current
        assert goal is not None
        goal.outcome, goal.message = outcome, msg
        goal.finished_at, goal.finished_ros = time.time(), self._ros_now()
        if goal.started_at is None:
            goal.started_at, goal.started_ros = goal.finished_at, goal.finished_ros
        if result is not None:
            goal.success = bool(result.success)
            goal.total_distance, goal.elapsed_time = result.total_distance, result.elapsed_time
        line = (
            f"[{robot.name}] goal {goal.index + 1}/{len(robot.goals)} {outcome.value}: {msg} "
            f"({format_totals(goal.total_distance, goal.elapsed_time)})"
        )
        # rclpy loggers fix the severity per call site, so each severity gets its own call.
        if outcome == Outcome.SUCCEEDED:
            self.get_logger().info(line)
        else:
            self.get_logger().error(line)
        if outcome in _FAILURES and robot.stop is None:
            policy = goal.on_failure
            if policy == FailurePolicy.ABORT_ROBOT:
                robot.stop = (Outcome.SKIPPED, f"robot aborted after goal {goal.index + 1}")
            elif policy == FailurePolicy.ABORT_MISSION:
                robot.stop = (Outcome.SKIPPED, f"mission aborted by {robot.name}")
                self._abort_mission(robot.name)
            else:
                self.get_logger().warn(f"[{robot.name}] policy continue: next goal")
        if robot.stop is not None:
            self._close_remaining(robot, *robot.stop)
            robot.final = _STOP_STATES.get(robot.stop[0], RobotEnd.ABORTED)
        self._next(robot)
        self._save()
        self._check_done()

    def _close_remaining(self, robot: _Robot, outcome: Outcome, msg: str) -> None:
        """Mark every still-pending goal of a robot with a terminal outcome."""
        for goal in robot.goals:
            if goal.outcome == Outcome.PENDING:
                goal.outcome, goal.message = outcome, msg

    def _abort_mission(self, culprit: str) -> None:
        """Stop every other robot: cancel its running goal and skip the rest.

        Args:
            culprit: The robot whose failure aborted the mission.
        """
        if self._mission_aborted:
            return
        self._mission_aborted = True
        self.get_logger().error(f"Mission aborted (abort_mission) after a failure of {culprit}")
        stop = (Outcome.SKIPPED, f"mission aborted by {culprit}")
        for robot in self.robots.values():
            if robot.name != culprit:
                self._request_cancel(robot, Outcome.ABORTED, stop)

    def cancel_robot(
        self,
        name: str,
        outcome: Outcome = Outcome.OPERATOR_CANCELED,
        reason: str = "canceled by the operator",
    ) -> str:
        """Stop one robot: cancel its current goal and close all its remaining goals.

        Args:
            name: Robot name.
            outcome: Outcome of the canceled and remaining goals: ``operator_canceled`` (fleet
                cancel), ``mission_timeout`` (the run's ``--timeout``) or ``interrupted`` (Ctrl-C,
                SIGTERM; a resume sends these again).
            reason: Message recorded with that outcome.

        Returns:
            A short description of what was done.
        """
        robot = self.robots[name]
        if not self._started and any(g.outcome == Outcome.PENDING for g in robot.goals):
            robot.stop = (outcome, f"{reason} (before dispatch)")
            self._close_remaining(robot, *robot.stop)
            robot.final = _STOP_STATES.get(outcome, RobotEnd.CANCELED)
            self._save()
            self._check_done()
            return f"{name}: canceled before dispatch"
        if robot.current is None:
            return f"{name}: nothing left to cancel"
        index = robot.current.index + 1
        self.get_logger().warn(f"[{name}] {reason}: goal {index} and the remaining goals")
        self._request_cancel(robot, outcome, (outcome, reason))
        return f"{name}: canceling goal {index} and the remaining goals"

    def cancel_all(
        self, outcome: Outcome = Outcome.OPERATOR_CANCELED, reason: str = "canceled by the operator"
    ) -> str:
        """Stop the whole mission (see :meth:`cancel_robot`).

        Args:
            outcome: Outcome of every canceled and remaining goal.
            reason: Message recorded with that outcome in the report.

        Returns:
            One :meth:`cancel_robot` description per robot, joined with ``; `` (the answer of
            ``~/cancel_all``).
        """
        return "; ".join(self.cancel_robot(n, outcome, reason) for n in self.robots)

    def _on_cancel_srv(
        self, name: str, _req: Trigger.Request, res: Trigger.Response
    ) -> Trigger.Response:
        """Service ``~/cancel/<robot>``."""
        robot = self.robots[name]
        res.success = robot.current is not None or (
            not self._started and any(g.outcome == Outcome.PENDING for g in robot.goals)
        )
        res.message = self.cancel_robot(name)
        return res

    def _on_cancel_all_srv(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        """Service ``~/cancel_all``."""
        res.success = not self.done
        res.message = self.cancel_all()
        return res

    def _check_done(self) -> None:
        """Finish the mission when no robot has work left."""
        if self.done or any(r.current is not None for r in self.robots.values()):
            return
        if any(g.outcome in OPEN for g in self.report.goals):
            return
        self.done = True
        outcomes = {g.outcome for g in self.report.goals}
        stops = [MissionState(s) for o, s in _STOP_STATES.items() if o in outcomes]
        if outcomes == {Outcome.SUCCEEDED}:
            self.report.state = MissionState.SUCCEEDED
        elif stops:
            self.report.state = stops[-1]  # interrupted over timeout over canceled
        else:
            self.report.state = MissionState.FAILED
        self._save()
        self._publish_status()
        self.get_logger().info(f"Mission {self.report.mission} finished: {self.report.state}")
        self.done_future.set_result(self.report.state)

    # ------------------------------------------------------------------ status
    def snapshot(self) -> list[RobotView]:
        """Return what each robot is doing (for the terminal view and the status topic).

        Returns:
            One view per robot, in mission order.
        """
        views = []
        for robot in self.robots.values():
            goal = robot.current
            index = goal.index + 1 if goal else sum(g.outcome not in OPEN for g in robot.goals)
            fb = robot.feedback
            state = robot.state if robot.state != RobotState.DONE else robot.final
            if not self._started and self._start_requested:
                state = "waiting for /clock"
            views.append(
                RobotView(
                    name=robot.name,
                    namespace=robot.namespace,
                    state=state,
                    goal=index,
                    goals=len(robot.goals),
                    distance_remaining=fb.distance_remaining
                    if fb is not None and goal
                    else math.nan,
                    pose=getattr(robot, "pose", None),
                    succeeded=sum(g.outcome == Outcome.SUCCEEDED for g in robot.goals),
                    failed=sum(g.outcome in _FAILURES for g in robot.goals),
                )
            )
        return views

    def _publish_status(self) -> None:
        """Publish the 1 Hz DiagnosticArray (one status per robot, one for the mission)."""
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        for view in self.snapshot():
            status = DiagnosticStatus()
            status.name = f"fleet/{view.name}"
            status.hardware_id = view.namespace or "/"
            status.message = view.state
            status.level = (
                DiagnosticStatus.ERROR
                if view.failed or view.state == RobotEnd.ABORTED
                else DiagnosticStatus.WARN
                if view.state in (RobotEnd.CANCELED, RobotState.CANCELING, RobotState.WAITING)
                else DiagnosticStatus.OK
            )
            values: dict[str, object] = {
                "state": view.state,
                "goal": view.goal,
                "goals": view.goals,
                "distance_remaining": f"{view.distance_remaining:.3f}",
                "succeeded": view.succeeded,
                "failed": view.failed,
            }
            if view.pose is not None:
                values.update(
                    x=f"{view.pose[0]:.3f}", y=f"{view.pose[1]:.3f}", yaw=f"{view.pose[2]:.3f}"
                )
            status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
            msg.status.append(status)
        mission = DiagnosticStatus(
            name="fleet/mission", hardware_id="fleet", message=self.report.state
        )
        mission.level = (
            DiagnosticStatus.ERROR
            if self.report.state == MissionState.FAILED
            else DiagnosticStatus.OK
        )
        total = len(self.report.goals)
        done = sum(g.outcome not in OPEN for g in self.report.goals)
        ok = sum(g.outcome == Outcome.SUCCEEDED for g in self.report.goals)
        mission.values = [
            KeyValue(key="goals", value=str(total)),
            KeyValue(key="finished", value=str(done)),
            KeyValue(key="succeeded", value=str(ok)),
        ]
        msg.status.append(mission)
        self.status_pub.publish(msg)
        if not self.done and self._started:
            self._save()  # keeps the sampled paths in the report fresh


def spin_until_done(
    runner: MissionRunner,
    executor: Any,
    timeout: float | None = None,
    on_spin: Callable[[], None] | None = None,
) -> bool:
    """Spin ``executor`` until the mission ends or ``timeout`` wall seconds pass.

    Args:
        runner: The runner (already added to the executor and started).
        executor: A SingleThreadedExecutor.
        timeout: Wall-clock bound, None for none.
        on_spin: Called after every spin step (e.g. to refresh a terminal view).

    Returns:
        True when the mission finished.
    """
    deadline = None if timeout is None else time.monotonic() + timeout
    while not runner.done and (deadline is None or time.monotonic() < deadline):
        executor.spin_once(timeout_sec=0.1)
        if on_spin is not None:
            on_spin()
    return runner.done
