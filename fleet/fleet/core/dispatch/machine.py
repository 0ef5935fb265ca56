"""One robot's goal on its server: the per-robot state machine of the dispatch core.

A current task goes WAITING (for a ready, settled server) → (adopt, resync, or the traffic gate)
→ CONFIGURING (tolerances) → SENDING → ACTIVE → its result, with CANCELING on a cancel; every
state but idle and out of service ends within a bound of
:class:`~fleet.core.dispatch.DispatchConfig` (:meth:`RobotMachine._tick_robot`). Resume: a task with
a goal id of a previous run is adopted (``get_result``) before anything is sent; one sent but never
accepted first cancels every goal on its server. How a try ends (failure policies, queues) is the
dispatcher's (:mod:`fleet.core.dispatch.core`).
"""

from __future__ import annotations

from collections.abc import Callable

from fleet.core.dispatch import actions as act
from fleet.core.dispatch import events as ev
from fleet.core.dispatch.model import (
    IN_FLIGHT,
    NOT_SENT,
    DispatchConfig,
    Eta,
    RestFn,
    RobotRecord,
    TaskRecord,
    default_timeout,
)
from fleet.core.dispatch.states import GoalStatus, RobotState
from fleet.core.report import Outcome
from fleet.core.traffic import Reservations


class RobotMachine:
    """Mixin of :class:`~fleet.core.dispatch.Dispatcher`: each robot's goal steps and server events.

    A mixin rather than a helper object: every step ends in a fleet rule of the dispatcher
    (``_finish`` applies the failure policy, ``_mark_lost`` hands tasks over, ``_gate`` is the
    traffic gate) and those rules start steps here again; one object keeps the calls plain. The
    attributes below are the dispatcher's.
    """

    config: DispatchConfig
    reservations: Reservations | None
    _tasks: dict[str, TaskRecord]
    _servers: dict[str, str]
    _new_id: Callable[[], str]
    _now: float
    _ros: float
    _eta: Eta
    _rest: RestFn

    # ------------------------------------------------------------------ steps
    def _start(self, r: RobotRecord) -> None:
        """Server ready and settled: adopt, resync, configure or send the current task."""
        ts = self._tasks[r.current]
        cfg = self.config
        if ts.adopt_id:
            r.request_id, ts.adopt_id = ts.adopt_id, None
            r.state, r.accepted = RobotState.ADOPTING, True
            r.timeout = ts.spec.timeout or default_timeout(r.pose, ts.spec)
            r.ros_deadline = ts.started_ros + r.timeout if ts.started_ros else None
            self._traffic_adopt(r, ts)  # it drives already: hold its path, come what may
            r.silence.reset(self._now, self._ros)
            r.probes.clear()
            self._emit(act.GetResult(robot=r.name, task=ts.spec.id, goal_id=r.request_id))
        elif ts.resync:
            r.request_id = self._new_id()
            r.state, r.deadline = RobotState.RESYNCING, self._now + cfg.cancel_bound
            self._emit(
                act.CancelGoal(
                    robot=r.name, task=ts.spec.id, goal_id=None, request_id=r.request_id,
                    reason="resume: cancel any goal left running by a previous run",
                )
            )  # fmt: skip
        else:
            self._gate(r)

    def _configure(self, r: RobotRecord) -> None:
        """Set the task's tolerances when they differ from the server's, else send."""
        spec = self._tasks[r.current].spec
        wanted = (spec.goal_tolerance, spec.yaw_tolerance)
        if wanted == r.applied:
            self._send(r)
            return
        r.request_id, r.wanted = self._new_id(), wanted
        r.state, r.deadline = RobotState.CONFIGURING, self._now + self.config.server_timeout
        self._emit(
            act.SetTolerances(
                robot=r.name, task=spec.id, request_id=r.request_id,
                goal_tolerance=wanted[0], yaw_tolerance=wanted[1],
            )
        )  # fmt: skip

    def _send(self, r: RobotRecord) -> None:
        """Send the current task's goal."""
        ts = self._tasks[r.current]
        cfg = self.config
        r.request_id, r.accepted = self._new_id(), False
        r.state, r.tries = RobotState.SENDING, r.tries + 1
        r.request_deadline = self._now + min(cfg.request_timeout, cfg.server_timeout)
        r.pending, r.pending_msg = None, ""
        r.probes.clear()
        ts.attempts += 1
        ts.started_ros = self._ros
        ts.sent = (self._ros, self._eta(r.pose, ts.spec)) if self._ros > 0.0 else None
        ts.overran = False
        # The queue behind it starts where this goal, sent from the real pose, comes to rest.
        ts.rest = self._rest(r.pose, ts.spec)
        if r.queue:
            self._rechain(r, limit=1)
        r.timeout = ts.spec.timeout or default_timeout(r.pose, ts.spec)
        r.ros_deadline = self._ros + r.timeout if self._ros > 0.0 else None
        s = ts.spec
        self._emit(
            act.SendGoal(
                robot=r.name, task=s.id, request_id=r.request_id, x=s.x, y=s.y,
                final_heading=s.final_heading, attempt=ts.attempts, timeout=r.timeout,
            )
        )  # fmt: skip

    def _cancel(self, r: RobotRecord, goal_id: str, reason: str) -> None:
        """Emit a cancel of one goal of robot ``r``'s current task."""
        self._emit(
            act.CancelGoal(
                robot=r.name, task=r.current or "", goal_id=goal_id,
                request_id=self._new_id(), reason=reason,
            )
        )  # fmt: skip

    def _request_cancel(self, r: RobotRecord, outcome: Outcome, reason: str) -> None:
        """Cancel robot ``r``'s current task; its end will carry ``outcome``.

        Nothing sent yet: it ends at once. Request out, not answered: the cancel goes out with
        the acceptance. Running: a cancel now; the result (or ``cancel_bound``) ends it.
        """
        if r.current is None or r.state == RobotState.CANCELING:
            return
        if r.state in NOT_SENT:
            self._finish(r, outcome, f"{reason} (before it was sent)")
            return
        r.pending, r.pending_msg = outcome, reason
        r.cancel_deadline = self._now + self.config.cancel_bound
        if r.accepted:
            self._cancel(r, r.request_id, reason)
        r.state = RobotState.CANCELING

    def _lose(self, r: RobotRecord, outcome: Outcome, msg: str) -> None:
        """Give up on robot ``r``'s goal (best-effort cancel; hold before the next goal).

        The cancel names the goal id also when no acceptance arrived: a late acceptance after
        the loss would otherwise leave a goal running that nobody follows.
        """
        if r.state in IN_FLIGHT and r.request_id:
            self._cancel(r, r.request_id, f"best effort after: {msg}")
        r.hold_until = self._now + self.config.hold
        self._finish(r, outcome, msg)

    # ------------------------------------------------------------------ server events
    def _on_ready(self, e: ev.ServerReady) -> None:
        """A server became discoverable (a lost robot is healthy again)."""
        r = self._robot(e.robot)
        if not r.ready:
            r.ready, r.ready_since, r.not_ready_since, r.lost = True, e.now, None, False

    def _on_gone(self, e: ev.ServerGone) -> None:
        """A server is no longer discoverable (lost after ``lost_grace``)."""
        r = self._robot(e.robot)
        if r.ready or r.not_ready_since is None:
            r.ready, r.not_ready_since = False, e.now

    def _on_exited(self, e: ev.ServerExited) -> None:
        """A server process exited: the running goal is lost, the robot too."""
        r = self._robot(e.robot)
        msg = f"action server vanished mid-goal ({e.why})"
        if r.current is not None and r.state in (*IN_FLIGHT, RobotState.CONFIGURING):
            outcome = r.pending if r.state == RobotState.CANCELING else None
            self._lose(r, outcome or Outcome.LOST, msg)
        if not r.lost:
            self._mark_lost(r, f"server exited ({e.why})")

    def _current_request(self, robot: str, request_id: str, states: tuple) -> RobotRecord | None:
        """The robot when ``request_id`` is its request in flight in one of ``states``."""
        r = self._robot(robot)
        if r.current is None or not request_id or request_id != r.request_id:
            return None
        return r if r.state in states else None

    def _on_tolerances(self, e: ev.TolerancesSet) -> None:
        """Tolerances answered: send the goal, or reject the task."""
        r = self._current_request(e.robot, e.request_id, (RobotState.CONFIGURING,))
        if r is None:
            return
        if e.ok:
            r.applied = r.wanted
            self._send(r)
        else:
            r.applied = None  # partly applied, maybe: set them again next time
            self._finish(r, Outcome.REJECTED, f"server refused tolerances: {e.message}")

    def _on_accepted(self, e: ev.GoalAccepted) -> None:
        """Goal accepted: active, or canceled now when a cancel came first."""
        states = (RobotState.SENDING, RobotState.CANCELING)
        r = self._current_request(e.robot, e.request_id, states)
        if r is None or r.accepted:
            return
        ts = self._tasks[r.current]
        r.accepted, ts.goal_id = True, e.request_id
        r.silence.reset(e.now, e.ros_now)
        self._emit(
            act.TaskAccepted(
                task=ts.spec.id, robot=r.name, goal_id=e.request_id,
                started_ros=ts.started_ros or 0.0,
            )
        )  # fmt: skip
        if r.state == RobotState.CANCELING:
            self._cancel(r, e.request_id, r.pending_msg)
        else:
            r.state = RobotState.ACTIVE

    def _on_rejected(self, e: ev.GoalRejected) -> None:
        """Goal rejected: ``rejected`` (or the pending cancel's outcome)."""
        states = (RobotState.SENDING, RobotState.CANCELING)
        r = self._current_request(e.robot, e.request_id, states)
        if r is None or r.accepted:
            return
        if r.state == RobotState.CANCELING and r.pending is not None:
            self._finish(r, r.pending, f"{r.pending_msg} (the server rejected the goal)")
        else:
            self._finish(r, Outcome.REJECTED, e.message)

    def _on_request_failed(self, e: ev.RequestFailed) -> None:
        """A goal or result request raised: ``lost``."""
        r = self._current_request(e.robot, e.request_id, IN_FLIGHT)
        if r is not None:
            self._finish(r, Outcome.LOST, f"request failed: {e.message}")

    def _on_feedback(self, e: ev.Feedback) -> None:
        """Feedback of the current goal: a sign of life, the pose, the distance left."""
        r = self._current_request(e.robot, e.goal_id, IN_FLIGHT)
        if r is None:
            return
        r.silence.feedback(e.ros_now)
        r.pose, r.distance_remaining = tuple(e.pose), e.distance_remaining
        if self._traffic_advance(r):
            self._retry_blocked()

    def _on_result(self, e: ev.Result) -> None:
        """A result: a probe's answer, an unknown adopted goal (resend), or the goal's end."""
        r = self._robot(e.robot)
        if e.goal_id in r.probes:
            r.silence.answered()
            return
        r = self._current_request(e.robot, e.goal_id, IN_FLIGHT)
        if r is None:
            return
        if r.state == RobotState.ADOPTING and e.status == GoalStatus.UNKNOWN:
            # The server does not know the goal (it restarted): send it again.
            r.state, r.deadline = RobotState.WAITING, e.now + self.config.server_timeout
            r.request_id, r.accepted = "", False
            return
        if e.status == GoalStatus.SUCCEEDED and e.success:
            outcome, msg = Outcome.SUCCEEDED, "goal reached"
            ts = self._tasks[r.current]
            spec = ts.spec
            # Within the tolerances of the goal: the next ETA starts where the rollout from the
            # pose it was sent at comes to rest (an intermediate stop: at its goal). A loose stop
            # may end far short of its pose: the robot stays at its last feedback pose.
            if not spec.loose:
                nominal = (spec.x, spec.y, spec.final_heading)
                r.pose = ts.rest if ts.rest and spec.last_stop else nominal
        elif (
            e.status == GoalStatus.CANCELED
            and self._tasks[r.current].lifted
            and r.state != RobotState.CANCELING
        ):
            outcome, msg = Outcome.SUCCEEDED, "traffic hold lifted: the way to its goal is free"
        elif e.status == GoalStatus.CANCELED:
            outcome = r.pending or Outcome.CANCELED
            msg = r.pending_msg or "canceled by another client on the action server"
        else:
            outcome = r.pending or Outcome.FAILED
            msg = f"server ended the goal with status {e.status}, success={e.success}"
        self._finish(r, outcome, msg, e)

    def _on_cancel_answered(self, e: ev.CancelAnswered) -> None:
        """The resume resync was answered: send after a hold when goals were canceled."""
        r = self._current_request(e.robot, e.request_id, (RobotState.RESYNCING,))
        if r is None:
            return
        self._tasks[r.current].resync = False
        r.state, r.request_id = RobotState.WAITING, ""
        r.hold_until = e.now + (self.config.hold if e.canceling else 0.0)
        r.deadline = e.now + self.config.server_timeout

    def _tick_robot(self, r: RobotRecord) -> None:
        """Bounded waits of one robot."""
        cfg, now, ros = self.config, self._now, self._ros
        gone = r.not_ready_since is not None and now - r.not_ready_since > cfg.lost_grace
        s = r.state
        if gone and not r.lost and s not in IN_FLIGHT:
            self._mark_lost(r, f"undiscoverable for {cfg.lost_grace:g} s")
            s = r.state
        if s == RobotState.WAITING:
            if now < r.hold_until:
                return
            if r.ready and now - r.ready_since >= cfg.settle:
                self._start(r)
            elif not r.ready and now > r.deadline:
                self._finish(
                    r,
                    Outcome.NO_SERVER,
                    f"no action server {self._servers[r.name]} within {cfg.server_timeout:g} s",
                )
        elif s == RobotState.CONFIGURING and now > r.deadline:
            why = f"could not set the goal's tolerances (no answer within {cfg.server_timeout:g} s)"
            self._finish(r, Outcome.REJECTED, why)
        elif s in (RobotState.SENDING, RobotState.ACTIVE, RobotState.ADOPTING):
            verdict, why = "ok", ""
            if s != RobotState.SENDING:
                verdict, why = r.silence.check(now, ros)
                if verdict == "probe":
                    probe = self._new_id()
                    r.probes.add(probe)
                    self._emit(
                        act.GetResult(robot=r.name, task=r.current, goal_id=probe, probe=True)
                    )
            if s == RobotState.SENDING and now > r.request_deadline and not gone:
                if r.tries <= cfg.request_retries:
                    self._cancel(r, r.request_id, "resend: no answer to the goal request")
                    r.state, r.request_id = RobotState.WAITING, ""
                    r.hold_until, r.deadline = now + cfg.hold, now + cfg.server_timeout
                else:
                    self._lose(r, Outcome.NO_SERVER, f"no answer to {r.tries} goal requests")
            elif gone or verdict == "lost":
                detail = f"undiscoverable for {cfg.lost_grace:g} s" if gone else f"silent: {why}"
                self._lose(r, Outcome.LOST, f"action server vanished mid-goal ({detail})")
            elif s != RobotState.SENDING:
                if r.ros_deadline is None and ros > 0.0:
                    r.ros_deadline = ros + r.timeout  # ROS time became known: count from here
                elif r.ros_deadline is not None and ros > r.ros_deadline:
                    self._request_cancel(r, Outcome.TIMEOUT, f"timed out after {r.timeout:g} s")
        elif s == RobotState.CANCELING and now > r.cancel_deadline:
            self._lose(r, r.pending or Outcome.CANCELED, f"{r.pending_msg}: no result after cancel")
        elif s == RobotState.RESYNCING and now > r.deadline:
            self._finish(
                r,
                Outcome.NO_SERVER,
                f"no answer within {cfg.cancel_bound:g} s to the cancel of goals left running "
                "by a previous run",
            )
