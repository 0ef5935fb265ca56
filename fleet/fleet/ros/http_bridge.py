"""The HTTP API's way into a :class:`fleet.ros.serve.ServeNode`: calls run on the executor.

:class:`NodeOps` implements :class:`fleet.http.app.FleetOps` for the serve node. uvicorn's thread
never touches rclpy or the dispatcher: :meth:`NodeOps.run` puts the call on a queue and triggers
a guard condition of the node, whose callback (in the executor's thread, between two other
callbacks) runs the queued calls and completes their ``concurrent.futures.Future``. The task
board (:class:`fleet.http.board.TaskBoard`) is fed by the task log in that same thread, so every
read and write of the board, the node and the dispatcher happens there.

Events for ``/api/events``: each task change as the log records it, and at 2 Hz of steady time
(while a stream is open) a snapshot of the robots.
"""

from __future__ import annotations

import concurrent.futures
import math
import queue
import uuid
from collections.abc import Callable
from typing import Any, TypeVar

from rclpy.clock import Clock, ClockType

from fleet.core.dispatch import Task
from fleet.core.mission import Mission
from fleet.core.report import Outcome
from fleet.core.requests import RequestLimits, TaskRequest
from fleet.core.states import RobotState
from fleet.http.app import UnavailableError
from fleet.http.board import TaskBoard
from fleet.http.hub import EventHub
from fleet.http.models import FleetInfo, RobotInfo, TaskView
from fleet.outputs.scene import PALETTE, STATE_COLORS
from fleet.ros.serve import ServeNode
from sim_drake.rosbot import RosbotGeometry

T = TypeVar("T")
#: Seconds of steady time between two robot snapshots on the event stream (2 Hz).
SNAPSHOT_PERIOD = 0.5


def _css(rgba: tuple[float, float, float, float]) -> str:
    """``#rrggbb`` of an RGBA colour in 0-1."""
    return "#" + "".join(f"{round(255 * c):02x}" for c in rgba[:3])


class NodeOps:
    """The serve node as the HTTP API sees it (every method but :meth:`run` on the executor)."""

    def __init__(
        self,
        node: ServeNode,
        board: TaskBoard,
        hub: EventHub,
        mission: Mission,
    ) -> None:
        """Hook into the node: a guard condition for the calls, a timer for the snapshots.

        Args:
            node: The serve node (spun by the caller's executor).
            board: The board its task log feeds (this sets the board's clock and listener).
            hub: Where the events go.
            mission: The session's mission (name, robots, workspace).
        """
        self.node, self.board, self.hub = node, board, hub
        self.mission, self.workspace = mission.name, mission.workspace_bounds
        #: What requests are validated against (read from any thread: it never changes).
        self.limits = RequestLimits.from_mission(mission)
        self._calls: queue.SimpleQueue[tuple[Callable[..., Any], tuple, concurrent.futures.Future]]
        self._calls = queue.SimpleQueue()
        self._closed = False
        self._waiters: dict[str, list[concurrent.futures.Future]] = {}
        board.clock = node.ros_now
        board.listener = self._on_task
        self._guard = node.create_guard_condition(self._drain)
        self._timer = node.create_timer(
            SNAPSHOT_PERIOD, self._snapshot, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    # ------------------------------------------------------------------ thread hand-off
    def run(self, fn: Callable[..., T], *args: Any) -> concurrent.futures.Future[T]:
        """Call ``fn(*args)`` in the executor's thread (thread-safe).

        Args:
            fn: One of this object's methods.
            *args: Its arguments.

        Returns:
            A future of its result (its exception, :class:`UnavailableError` once closed).
        """
        future: concurrent.futures.Future[T] = concurrent.futures.Future()
        if self._closed:
            future.set_exception(UnavailableError("fleet serve is stopping"))
            return future
        self._calls.put((fn, args, future))
        self._guard.trigger()
        return future

    def _drain(self) -> None:
        """Run the queued calls (the guard condition's callback, in the executor)."""
        while True:
            try:
                fn, args, future = self._calls.get_nowait()
            except queue.Empty:
                return
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn(*args))
            except Exception as exc:  # handed to the request, which answers it
                future.set_exception(exc)

    def close(self) -> None:
        """Refuse further calls, fail the queued ones and end the event streams."""
        self._closed = True
        while True:
            try:
                _, _, future = self._calls.get_nowait()
            except queue.Empty:
                break
            if future.set_running_or_notify_cancel():
                future.set_exception(UnavailableError("fleet serve is stopping"))
        self.hub.close()

    # ------------------------------------------------------------------ events
    def _on_task(self, view: TaskView) -> None:
        """A task changed (its log line is on disk): stream it, wake the cancels waiting."""
        self.hub.publish("task", view.model_dump())
        if view.ended:
            for future in self._waiters.pop(view.id, []):
                future.set_result(view)

    def _snapshot(self) -> None:
        """The 2 Hz robot snapshot, while any stream is open."""
        if self.hub.subscribed and not self._closed:
            robots = [r.model_dump() for r in self.robots()]
            self.hub.publish("robots", {"robots": robots, "ros_time": self.node.ros_now()})

    # ------------------------------------------------------------------ operations
    def info(self) -> FleetInfo:
        """Mission, workspace, footprint and colours.

        Returns:
            The map's facts.
        """
        length, width, _ = RosbotGeometry().body_size
        return FleetInfo(
            mission=self.mission,
            workspace=list(self.workspace) if self.workspace else None,
            footprint=[length, width],
            ros_time=self.node.ros_now(),
            state_colors={str(k): _css(v) for k, v in STATE_COLORS.items()},
            palette=[_css(c) for c in PALETTE],
        )

    def submit(self, request: TaskRequest) -> str:
        """Submit a task as the ROS actions do (one id space, one task log).

        Args:
            request: The body, as :func:`fleet.core.requests.validate_request` returned it.

        Returns:
            The task id (32 hex digits, like an action goal id).

        Raises:
            RequestError: A field this dispatcher does not run yet (naming it), or a value it
                refuses (:meth:`fleet.core.dispatch.Task.of_request`).
            UnavailableError: The session is stopping.
        """
        if self.node.closing:
            raise UnavailableError("fleet serve is stopping: it takes no tasks")
        task = Task.of_request(request, uuid.uuid4().hex, self.node.on_failure)
        self.node.submit_logged(task, "http", None)
        return task.id

    def tasks(self, state: str | None, robot: str | None) -> list[TaskView]:
        """Tasks in acceptance order.

        Args:
            state: Filter (see :meth:`fleet.http.board.TaskBoard.select`).
            robot: Filter.

        Returns:
            The tasks.
        """
        return self.board.select(state, robot)

    def task(self, task_id: str) -> TaskView | None:
        """One task.

        Args:
            task_id: Its id.

        Returns:
            It, None when unknown.
        """
        return self.board.tasks.get(task_id)

    def cancel(
        self, task_id: str
    ) -> tuple[TaskView, concurrent.futures.Future[TaskView] | None] | None:
        """Cancel a task: a queued one ends now, a running one is canceled on its robot.

        Args:
            task_id: Its id.

        Returns:
            None for an unknown task; else the task and a future of its end (None when it had
            already ended).
        """
        view = self.board.tasks.get(task_id)
        if view is None:
            return None
        if view.ended or task_id not in self.node.core.open_tasks:
            return view, None
        future: concurrent.futures.Future[TaskView] = concurrent.futures.Future()
        self._waiters.setdefault(task_id, []).append(future)
        self.node.cancel(task_id, Outcome.OPERATOR_CANCELED, "canceled by the operator (HTTP)")
        return self.board.tasks[task_id], future

    def robots(self) -> list[RobotInfo]:
        """Every robot, in the fleet's order.

        Returns:
            Their state, pose, queue and predicted finish.
        """
        out = []
        for s, v in zip(self.node.status(), self.node.snapshot(), strict=True):
            out.append(
                RobotInfo(
                    name=s.name,
                    namespace=v.namespace,
                    state=str(s.state),
                    in_service=not s.stopped and s.state != RobotState.OUT_OF_SERVICE,
                    pose=list(v.pose) if v.pose is not None else None,
                    current=s.current,
                    queue=list(s.queue),
                    predicted_finish=_finite(v.predicted_finish),
                    distance_remaining=_finite(v.distance_remaining),
                    succeeded=v.succeeded,
                    failed=v.failed,
                )
            )
        return out

    def set_in_service(self, name: str, in_service: bool) -> RobotInfo | None:
        """Take a robot out of service (its goal canceled, its any-robot queue moved) or back.

        Args:
            name: Robot name.
            in_service: True to put it back into service.

        Returns:
            The robot after the change, None when unknown.

        Raises:
            UnavailableError: The session is stopping.
        """
        if name not in {s.name for s in self.node.specs}:
            return None
        if self.node.closing:
            raise UnavailableError("fleet serve is stopping")
        if in_service:
            self.node.return_to_service(name)
        else:
            self.node.stop_robot(name, Outcome.OPERATOR_CANCELED, "out of service (operator)")
        return next(r for r in self.robots() if r.name == name)


def _finite(value: float) -> float | None:
    """``value``, or None when it is NaN or infinite (JSON has neither)."""
    return value if math.isfinite(value) else None
