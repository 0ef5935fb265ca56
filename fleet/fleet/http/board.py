"""The tasks of a serve session as its task log tells them (ROS-free).

:class:`TaskBoard` folds the task log's events (:mod:`fleet.core.tasklog`: ``accepted``,
``assigned``, ``sent``, ``started``, ``stop``, ``ended``) into one
:class:`~fleet.http.models.TaskView` per task, whatever the way in (an HTTP request, a ROS action
goal, the mission, a resume). Fed with every line the log writes, in the thread that writes them;
each change is handed to a listener (the ``/api/events`` stream).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from fleet.http.models import StopResult, TaskView


class TaskBoard:
    """Every task of the session, by id, in acceptance order."""

    def __init__(
        self,
        clock: Callable[[], float] = lambda: 0.0,
        listener: Callable[[TaskView], None] | None = None,
    ) -> None:
        """An empty board.

        Args:
            clock: ROS time now (s): an ``assigned`` event's predicted finish is relative to it.
            listener: Called with the task after each change.
        """
        self.clock = clock
        self.listener = listener
        self.tasks: dict[str, TaskView] = {}

    def apply(self, event: str, fields: dict[str, Any]) -> TaskView | None:
        """Fold one task log event in.

        Args:
            event: The event name (``accepted``, ``assigned``, ``sent``, ``started``, ``stop``,
                ``ended``).
            fields: Its fields as the log writes them (``task`` and the event's own).

        Returns:
            The task after the change, None for an event of a task the board never saw
            accepted (a resumed log's tasks are seeded with :meth:`seed`).
        """
        task_id = fields["task"]
        wall = fields.get("wall", time.time())
        if event == "accepted":
            view = TaskView(
                id=task_id,
                source=fields.get("source", "client"),
                state="queued",
                ended=False,
                robot=None,
                pinned=fields.get("robot"),
                stops=[
                    StopResult(x=s["x"], y=s["y"], final_heading=s.get("final_heading", 0.0))
                    for s in fields.get("stops") or [fields]
                ],
                priority=fields.get("priority") or 0,
                earliest_start=fields.get("earliest_start") or 0.0,
                deadline=fields.get("deadline") or 0.0,
                accepted_wall=wall,
                wall=wall,
            )
            self.tasks[task_id] = view
            return self._changed(view)
        view = self.tasks.get(task_id)
        if view is None:
            return None
        changes: dict[str, Any] = {"wall": wall}
        if event == "assigned":
            finish = fields.get("predicted_finish")
            changes |= {"robot": fields["robot"]}
            if view.state != "running":
                changes["state"] = "queued"
            if finish is not None and math.isfinite(finish):
                changes["eta"] = self.clock() + finish
        elif event == "sent":
            changes |= {"robot": fields["robot"], "state": "sending"}
        elif event == "started":
            changes |= {"robot": fields["robot"], "state": "running"}
        elif event == "stop":
            index = min(fields["stop"], len(view.stops) - 1)
            stops = list(view.stops)
            stops[index] = stops[index].model_copy(
                update={
                    "success": True,
                    "total_distance": fields.get("total_distance") or 0.0,
                    "elapsed_time": fields.get("elapsed_time") or 0.0,
                }
            )
            changes |= {"stops": stops, "stop_index": min(index + 1, len(stops) - 1),
                        "state": "sending"}  # fmt: skip
        elif event == "ended":
            index = min(fields.get("stop", view.stop_index), len(view.stops) - 1)
            distance = fields.get("total_distance") or 0.0
            elapsed = fields.get("elapsed_time") or 0.0
            if len(view.stops) > 1 and fields.get("stop_distance") is not None:
                # the ended goal's own share: the totals less the stops reached before it
                distance -= sum(fields["stop_distance"][:index])
                elapsed -= sum(fields.get("stop_elapsed", [])[:index])
            stop = view.stops[index].model_copy(
                update={
                    "success": fields.get("success"),
                    "total_distance": max(distance, 0.0),
                    "elapsed_time": max(elapsed, 0.0),
                }
            )
            stops = list(view.stops)
            stops[index] = stop
            changes |= {
                "stop_index": index,
                "robot": fields.get("robot") or view.robot,
                "state": fields["outcome"],
                "outcome": fields["outcome"],
                "ended": True,
                "message": fields.get("message", ""),
                "stops": stops,
                "eta": None,
            }
        else:
            return None
        view = view.model_copy(update=changes)
        self.tasks[task_id] = view
        return self._changed(view)

    def seed(self, events: list[dict[str, Any]]) -> None:
        """Replay a previous session's log (``--resume``): its tasks show, without notices.

        Args:
            events: The log's events (:func:`fleet.core.tasklog.read_log`).
        """
        listener, self.listener = self.listener, None
        try:
            for e in events:
                self.apply(e["event"], e)
        finally:
            self.listener = listener
        # An end that the new session sends again is not an end any more.
        for task_id, view in self.tasks.items():
            if view.outcome == "interrupted":
                self.tasks[task_id] = view.model_copy(
                    update={"state": "queued", "ended": False, "outcome": None, "message": ""}
                )

    def select(self, state: str | None = None, robot: str | None = None) -> list[TaskView]:
        """Tasks in acceptance order, filtered.

        Args:
            state: Only tasks in this state (``queued``, ``running``, an outcome...), or ``open``
                / ``ended`` for either group.
            robot: Only tasks held by (or pinned to) this robot.

        Returns:
            The matching tasks.
        """
        out = []
        for view in self.tasks.values():
            if state == "open" and view.ended or state == "ended" and not view.ended:
                continue
            if state not in (None, "open", "ended") and view.state != state:
                continue
            if robot is not None and robot not in (view.robot, view.pinned):
                continue
            out.append(view)
        return out

    def _changed(self, view: TaskView) -> TaskView:
        """Tell the listener."""
        if self.listener is not None:
            self.listener(view)
        return view
