"""Mission runner: ``fleet run`` / ``fleet runner`` on top of the fleet adapter and its core.

The plan (a :class:`~fleet.core.report.Report`) becomes one pinned task per goal, submitted to
:class:`fleet.ros.adapter.FleetNode` (the rclpy adapter of the dispatch core) when the mission
starts; the core keeps each robot strictly sequential (goal k+1 is sent only after the result of
goal k) while all robots run at once. This module keeps what belongs to a mission run: waiting for
``/clock`` before the start, the report (written from the core's task notices and the feedback,
with sampled paths), the mission state and each robot's end, cancels before dispatch, the cancel
services and the status topic.

Interfaces (relative to the node, default name ``fleet_runner``):
- ``~/cancel_all`` (std_srvs/Trigger): cancel every robot's current and remaining goals.
- ``~/cancel/<robot>`` (std_srvs/Trigger): cancel one robot's current and remaining goals.
- ``~/status`` (diagnostic_msgs/DiagnosticArray, 1 Hz ROS time): one status per robot and one for
  the mission.
- ``/fleet/markers`` (visualization_msgs/MarkerArray, 2 Hz while subscribed):
  :mod:`fleet.ros.markers`.
- subscribes the sim's ``/drake_sim/collisions`` and ``/drake_sim/separation``
  (:mod:`fleet.ros.contact_topics`): collisions and the closest approach go into the report, and a
  mission with a collision ends ``collided``, never ``succeeded`` (:mod:`fleet.core.contacts`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.task import Future
from std_srvs.srv import Trigger

from fleet.core.contacts import final_state
from fleet.core.dispatch import FAILURES, DispatchConfig, RobotStatus, Task
from fleet.core.dispatch import actions as act
from fleet.core.mission import FailurePolicy
from fleet.core.report import OPEN, GoalReport, GoalTry, InsertedGoal, Outcome, Report, write_report
from fleet.core.states import MissionState, RobotEnd, RobotState
from fleet.outputs.view import RobotView
from fleet.ros.adapter import FleetNode, RobotSpec, TaskObserver
from fleet.ros.contact_topics import ContactRecorder
from fleet.ros.markers import MarkerPublisher
from group_gp2.log_format import format_goal, format_totals

#: Robot end state for each outcome that stops a whole robot (operator or run end); any other
#: stop (a failure policy, a mission abort) ends it ``aborted``.
_STOP_STATES = {
    Outcome.OPERATOR_CANCELED: RobotEnd.CANCELED,
    Outcome.MISSION_TIMEOUT: RobotEnd.TIMEOUT,
    Outcome.INTERRUPTED: RobotEnd.INTERRUPTED,
}


def _task_id(goal: GoalReport) -> str:
    """The dispatch task id of a report goal (``<robot>/<1-based index>``)."""
    return f"{goal.robot}/{goal.index + 1}"

PATH_SAVE_PERIOD = 5.0
"""Wall seconds between two saves of the report that only refresh the sampled paths."""


class _GoalWatch(TaskObserver):
    """Writes one goal's record from its task's requests, notices, feedback and end."""

    def __init__(self, runner: MissionRunner, goal: GoalReport) -> None:
        """Watch ``goal`` for ``runner``.

        Args:
            runner: The runner owning the report.
            goal: The goal record, updated in place.
        """
        self.runner, self.goal = runner, goal

    def _label(self, robot: str) -> str:
        """``goal i/n`` (with ``of <robot>`` when another robot runs it)."""
        g = self.goal
        text = f"goal {g.index + 1}/{len(self.runner.goals_of[g.robot])}"
        return text if robot == g.robot else f"{text} of {g.robot}"

    def requested(self, action: act.SendGoal | act.GetResult | act.CancelGoal) -> None:
        """Record a send or an adoption; log every request."""
        g, log = self.goal, self.runner.get_logger()
        if isinstance(action, act.SendGoal):
            g.outcome, g.attempts = Outcome.ACTIVE, action.attempt
            g.started_at, g.started_ros = time.time(), self.runner.ros_now()
            g.finished_at = g.finished_ros = None
            log.info(
                f"[{action.robot}] sending {self._label(action.robot)}: "
                f"{format_goal(g.x, g.y, g.final_heading)}"
            )
            self.runner.save()
        elif isinstance(action, act.GetResult):
            g.outcome = Outcome.ACTIVE
            log.warn(
                f"[{action.robot}] adopting goal {g.index + 1} left running by a previous runner"
            )
        else:
            log.warn(f"[{action.robot}] canceling {self._label(action.robot)} ({action.reason})")

    def notice(self, action: act.TaskAssigned | act.TaskAccepted) -> None:
        """Record the accepted goal id (a resumed run adopts it); log a move to another robot."""
        if isinstance(action, act.TaskAccepted):
            self.goal.goal_id = action.goal_id
            self.runner.save()
        elif action.previous is not None:
            self.runner.get_logger().warn(
                f"[{action.robot}] takes {self._label(action.robot)}: {action.reason}"
            )

    def feedback(self, robot: str, feedback: Any, pose: tuple[float, float, float]) -> None:
        """Keep the pose for the view and sample the path for the plot."""
        self.runner.sample(robot, pose)

    def ended(self, end: act.TaskEnded) -> None:
        """Record the outcome; log it and the failure policy applied."""
        self.runner.goal_ended(self.goal, end)


class MissionRunner(FleetNode):
    """Dispatches a planned mission (a :class:`~fleet.core.report.Report`) to per-robot servers."""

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
        traffic: bool | str | None = None,
        **node_kwargs: Any,
    ) -> None:
        """Create the adapter, services, status publisher and timers (dispatch starts in start()).

        Args:
            report: The plan; its goal records are updated in place as the mission runs.
            report_path: Where the report is written atomically after every change (None: nowhere).
            server_timeout: Wall seconds to wait for an action server before a goal counts as
                ``no_server`` (and for a parameter answer, and for ``/clock`` before the start).
            feedback_timeout: Seconds without a sign of life on both the wall clock and the ROS
                clock after which an active goal's server counts as lost (the GP2 server sends
                feedback at 1-5 Hz of sim time; the core probes it once feedback is overdue).
                See :class:`fleet.core.rules.ServerSilence`: a paused ``/clock`` is not a dead
                server.
            lost_grace: Wall seconds the server may be undiscoverable mid-goal before it is lost.
            stalled_bound: Wall seconds without any answer after which a server is lost even
                though ROS time stood still (a paused or dead sim).
            server_node: Node name of the servers (for their parameter services).
            node_name: This node's name.
            traffic: Traffic mode (``DispatchConfig.traffic``); None: as the report's ``traffic``
                (the mission's), on when the report does not say.
            **node_kwargs: Forwarded to ``Node`` (context, namespace, parameter_overrides...).
        """
        config = DispatchConfig(
            server_timeout=server_timeout,
            feedback_timeout=feedback_timeout,
            lost_grace=lost_grace,
            stalled_bound=stalled_bound,
            traffic=next(t for t in (traffic, report.traffic, True) if t is not None),
            traffic_bounds=report.traffic_bounds,
        )
        specs = [
            RobotSpec(r.name, r.namespace, (r.start.x, r.start.y, r.start.yaw))
            for r in report.robots
        ]
        super().__init__(
            specs, config=config, server_node=server_node, node_name=node_name, **node_kwargs
        )
        self.report = report
        self.report_path = Path(report_path) if report_path else None
        self.server_timeout = server_timeout
        self.done = False
        self.done_future = Future()
        self.goals_of = {r.name: report.robot_goals(r.name) for r in report.robots}
        self._records = {r.name: r for r in report.robots}
        self._goals = {_task_id(g): g for g in report.goals}
        #: How each robot's work ended, once it has no open goal (the view shows it).
        self.final: dict[str, RobotEnd | None] = {r.name: None for r in report.robots}
        self._pose: dict[str, tuple[float, float, float] | None] = dict.fromkeys(self.final)
        self._last_sample = {n: (0.0, math.inf, math.inf) for n in self.final}
        self._mission_aborted = False
        for rec in report.robots:
            self.create_service(
                Trigger, f"~/cancel/{rec.name}", partial(self._on_cancel_srv, rec.name)
            )
        self.create_service(Trigger, "~/cancel_all", self._on_cancel_all_srv)
        self.contacts = ContactRecorder(self, report, self._contacts_changed)
        self.status_pub = self.create_publisher(DiagnosticArray, "~/status", 10)
        self._next_path_save = 0.0
        self.create_timer(1.0, self._publish_status)
        self.markers = MarkerPublisher(self)  # /fleet/markers, while subscribed
        self._started = False
        self._start_requested = False
        self._start_wait = self.steady_now()

    # ------------------------------------------------------------------ helpers
    @property
    def robots(self) -> dict[str, RobotStatus]:
        """Each robot's dispatch status by name (``current`` task id, ``silence``, ...)."""
        return {s.name: s for s in self.status()}

    def save(self) -> None:
        """Write the report atomically, if a path was given."""
        if self.report_path is not None:
            write_report(self.report, self.report_path)

    def sample(self, robot: str, pose: tuple[float, float, float]) -> None:
        """Record a feedback pose: the view's pose, and the report's path every 1 s or 5 cm.

        Args:
            robot: The robot the feedback came from.
            pose: ``(x, y, yaw)``.
        """
        self._pose[robot] = pose
        t, x, y = time.time(), pose[0], pose[1]
        last = self._last_sample[robot]
        if t - last[0] > 1.0 or math.hypot(x - last[1], y - last[2]) > 0.05:
            self._last_sample[robot] = (t, x, y)
            self._records[robot].path.append((t, x, y))

    # ------------------------------------------------------------------ dispatch
    def start(self) -> None:
        """Submit every robot's open goals (robots run in parallel, each strictly in order).

        Under ``use_sim_time`` the dispatch waits (bounded by ``server_timeout``, from the tick)
        for the first ``/clock`` message: without it goal timeouts and ROS timestamps would be 0.
        """
        if self._started:
            return
        self._start_requested = True
        if self.get_parameter("use_sim_time").value and self.ros_now() == 0.0:
            waited = self.steady_now() - self._start_wait
            if waited < self.server_timeout:
                return  # the tick calls start() again
            self.get_logger().error(
                f"no /clock within {self.server_timeout:.0f} s: starting anyway"
            )
        self._started = True
        for name, goals in self.goals_of.items():
            pending = [g for g in goals if g.outcome == Outcome.PENDING]
            # A goal with attempts but still pending was interrupted by a runner crash: its
            # server may still run it for the dead runner (adopted by its id, else every goal
            # on the server is canceled first: the GP2 server rejects a second goal).
            resync = any(g.attempts for g in pending)
            for k, g in enumerate(pending):
                first = resync and k == 0
                self.submit(
                    Task(
                        id=_task_id(g), robot=name, x=g.x, y=g.y, final_heading=g.final_heading,
                        goal_tolerance=g.goal_tolerance, yaw_tolerance=g.yaw_tolerance,
                        timeout=g.timeout, on_failure=g.on_failure, attempts=g.attempts,
                        goal_id=g.goal_id if first else None, resumed=first,
                        started_ros=g.started_ros if first else None,
                    ),
                    _GoalWatch(self, g),
                )  # fmt: skip
            if not pending:
                self._robot_closed(name)
        self.save()
        self._check_done()

    def _tick(self) -> None:
        """10 Hz: the start while waiting for ``/clock``, then the adapter's supervision."""
        if not self._started:
            if self._start_requested:
                self.start()
            return
        super()._tick()

    def goal_ended(self, goal: GoalReport, end: act.TaskEnded) -> None:
        """Record a goal's end (a task-ended notice), log it, and finish robot and mission.

        Policies (resolved per goal, applied by the core): ``continue`` goes on with the robot's
        next goal; ``abort_robot`` skips the robot's remaining goals; ``abort_mission`` also
        cancels every other robot's current goal (outcome ``aborted``) and skips all remaining
        goals; ``reassign`` moves the goal to another robot. An operator cancel ends the robot
        whatever the outcome of the goal that was running.

        Args:
            goal: The goal record.
            end: The core's notice.
        """
        goal.outcome, goal.message, goal.attempts = end.outcome, end.message, end.attempts
        goal.tries = [GoalTry(robot=t.robot, outcome=t.outcome, message=t.message)
                      for t in end.tries]  # fmt: skip
        goal.ended_on = end.robot if end.robot not in (None, goal.robot) else None
        if end.was_current:
            goal.finished_at, goal.finished_ros = time.time(), end.finished_ros
            if goal.started_at is None:
                goal.started_at, goal.started_ros = goal.finished_at, goal.finished_ros
            if end.success is not None:
                goal.success = end.success
                goal.total_distance, goal.elapsed_time = end.total_distance, end.elapsed_time
            self._log_end(goal, end)
        self._robot_closed(goal.robot)
        self.save()
        self._check_done()

    def _log_end(self, goal: GoalReport, end: act.TaskEnded) -> None:
        """Log how a running goal ended and which failure policy followed."""
        robot = end.robot or goal.robot
        line = (
            f"[{robot}] goal {goal.index + 1}/{len(self.goals_of[goal.robot])} "
            f"{end.outcome.value}: {end.message} "
            f"({format_totals(goal.total_distance, goal.elapsed_time)})"
        )
        # rclpy loggers fix the severity per call site, so each severity gets its own call.
        if end.outcome == Outcome.SUCCEEDED:
            self.get_logger().info(line)
        else:
            self.get_logger().error(line)
        if end.outcome not in FAILURES:
            return
        status = self.robots[robot]
        if goal.on_failure == FailurePolicy.CONTINUE and status.stop_outcome is None:
            self.get_logger().warn(f"[{robot}] policy continue: next goal")
        elif (
            goal.on_failure == FailurePolicy.ABORT_MISSION
            and status.stopped == f"mission aborted by {robot}"
            and not self._mission_aborted
        ):
            self._mission_aborted = True
            self.get_logger().error(f"Mission aborted (abort_mission) after a failure of {robot}")

    def _robot_closed(self, name: str) -> None:
        """Fix a robot's end once none of its goals is open (a later stop does not change it)."""
        if self.final[name] is not None or any(g.outcome in OPEN for g in self.goals_of[name]):
            return
        stop = self.robots[name].stop_outcome
        end = RobotEnd.DONE if stop is None else _STOP_STATES.get(stop, RobotEnd.ABORTED)
        self.final[name] = end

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
        for rec in self.report.robots:
            if rec.namespace.rstrip("/") in wanted:
                self.server_exited(rec.name, why)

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
        goals = self.goals_of[name]
        if not self._started and any(g.outcome == Outcome.PENDING for g in goals):
            for goal in goals:
                if goal.outcome == Outcome.PENDING:
                    goal.outcome, goal.message = outcome, f"{reason} (before dispatch)"
            self.final[name] = _STOP_STATES.get(outcome, RobotEnd.CANCELED)
            self.save()
            self._check_done()
            return f"{name}: canceled before dispatch"
        current = self.robots[name].current if self._started else None
        if current is None:
            return f"{name}: nothing left to cancel"
        index = self._goals[current].index + 1
        self.get_logger().warn(f"[{name}] {reason}: goal {index} and the remaining goals")
        self.stop_robot(name, outcome, reason)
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
        return "; ".join(self.cancel_robot(n, outcome, reason) for n in self.goals_of)

    def operator_cancel(self, name: str | None = None) -> tuple[bool, str]:
        """An operator's cancel of one robot (None: every robot), answered as the services do.

        ``~/cancel/<robot>``, ``~/cancel_all`` and the Foxglove view's cancel services
        (:mod:`fleet.ros.live`) all call it.

        Args:
            name: Robot name, None for all.

        Returns:
            ``(success, message)``: success when there was something to cancel (one robot: a
            current goal, or pending goals before dispatch; all: the mission had not ended),
            message the :meth:`cancel_robot` / :meth:`cancel_all` description.
        """
        if name is None:
            success = not self.done
            return success, self.cancel_all()
        success = (self._started and self.robots[name].current is not None) or (
            not self._started and any(g.outcome == Outcome.PENDING for g in self.goals_of[name])
        )
        return success, self.cancel_robot(name)

    def _on_cancel_srv(
        self, name: str, _req: Trigger.Request, res: Trigger.Response
    ) -> Trigger.Response:
        """Service ``~/cancel/<robot>``."""
        res.success, res.message = self.operator_cancel(name)
        return res

    def _on_cancel_all_srv(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        """Service ``~/cancel_all``."""
        res.success, res.message = self.operator_cancel(None)
        return res

    def _contacts_changed(self, collision: bool) -> None:
        """The sim reported a collision or a closer approach: a finished mission is re-judged."""
        if collision and self.done:
            self.report.state = final_state(self.report.state, len(self.report.collisions))
        if collision or self.done:
            self.save()

    def inserted(self, action: act.TaskAssigned | act.TaskEnded) -> None:
        """Record a goal the core inserted (a traffic side-step) in the report; log it.

        Args:
            action: Its TaskAssigned or TaskEnded notice.
        """
        super().inserted(action)
        if isinstance(action, act.TaskAssigned):
            self.report.inserted.append(
                InsertedGoal(
                    task=action.task, robot=action.robot, x=action.x, y=action.y,
                    reason=action.reason,
                )
            )  # fmt: skip
        else:
            for rec in self.report.inserted:
                if rec.task == action.task:
                    rec.outcome, rec.message = action.outcome, action.message
                    rec.started_ros, rec.finished_ros = action.started_ros, action.finished_ros
        self.save()
        if isinstance(action, act.TaskEnded):
            self._check_done()

    def _check_done(self) -> None:
        """Finish the mission when no robot has work left."""
        if self.done or self.core.open_tasks:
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
        self.report.state = final_state(self.report.state, len(self.report.collisions))
        self.save()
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
        now = self.ros_now()
        for rec, status in zip(self.report.robots, self.status(), strict=True):
            goals = self.goals_of[rec.name]
            goal = self._goals.get(status.current) if status.current else None
            index = goal.index + 1 if goal else sum(g.outcome not in OPEN for g in goals)
            state: str = self.final[rec.name] or status.state
            if status.traffic_note and not self.final[rec.name]:
                state = f"{state}: {status.traffic_note}"  # spacetime: waiting for r3 at ...
            elif state == RobotState.BLOCKED and status.waits_for:
                state = f"{RobotState.BLOCKED} by {', '.join(status.waits_for)}"
            if not self._started:
                state = "waiting for /clock" if self._start_requested else RobotState.IDLE
            views.append(
                RobotView(
                    name=rec.name,
                    namespace=rec.namespace,
                    state=state,
                    goal=index,
                    goals=len(goals),
                    distance_remaining=status.distance_remaining if goal else math.nan,
                    pose=self._pose[rec.name],
                    succeeded=sum(g.outcome == Outcome.SUCCEEDED for g in goals),
                    failed=sum(g.outcome in FAILURES for g in goals),
                    queue=len(status.queue),
                    predicted_finish=now + status.predicted_finish if goal else math.nan,
                )
            )
        return views

    def _publish_status(self) -> None:
        """Publish the 1 Hz DiagnosticArray (one status per robot, one for the mission)."""
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        for view in self.snapshot():
            level = (
                DiagnosticStatus.ERROR
                if view.failed or view.state == RobotEnd.ABORTED
                else DiagnosticStatus.WARN
                if view.state in (RobotEnd.CANCELED, RobotState.CANCELING, RobotState.WAITING)
                else DiagnosticStatus.OK
            )
            msg.status.append(robot_diagnostic(view, level))
        mission = DiagnosticStatus(
            name="fleet/mission", hardware_id="fleet", message=self.report.state
        )
        mission.level = (
            DiagnosticStatus.ERROR
            if self.report.state in (MissionState.FAILED, MissionState.COLLIDED)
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
        if not self.done and self._started and time.monotonic() >= self._next_path_save:
            # Keeps the sampled paths in the report fresh (every outcome is saved when it
            # happens). Each save writes the whole report: every 5 s, not every second, since at
            # 50 robots a 1 Hz save was 14 % of the runner.
            self._next_path_save = time.monotonic() + PATH_SAVE_PERIOD
            self.save()


def robot_diagnostic(view: RobotView, level: bytes) -> DiagnosticStatus:
    """One robot's ``DiagnosticStatus`` on a fleet status topic (``fleet run`` and ``fleet serve``).

    Args:
        view: What the robot does (its goals, queue, predicted finish, last pose).
        level: ``DiagnosticStatus.OK`` / ``WARN`` / ``ERROR``, decided by the caller.

    Returns:
        ``fleet/<robot>`` with hardware_id = namespace (``/`` for the root), message = state and
        the values state, goal, goals, queue, predicted_finish (ROS time, ``nan`` without
        work), distance_remaining, succeeded, failed and, once known, x, y, yaw.
    """
    status = DiagnosticStatus(
        name=f"fleet/{view.name}", hardware_id=view.namespace or "/", message=str(view.state)
    )
    status.level = level
    values: dict[str, object] = {
        "state": view.state,
        "goal": view.goal,
        "goals": view.goals,
        "queue": view.queue,
        "predicted_finish": f"{view.predicted_finish:.2f}",
        "distance_remaining": f"{view.distance_remaining:.3f}",
        "succeeded": view.succeeded,
        "failed": view.failed,
    }
    if view.pose is not None:
        values.update(x=f"{view.pose[0]:.3f}", y=f"{view.pose[1]:.3f}", yaw=f"{view.pose[2]:.3f}")
    status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return status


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
