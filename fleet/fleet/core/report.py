"""Mission report: the plan and every goal's outcome, written atomically while running (ROS-free).

The report is also the plan the runner executes: each goal record carries its position, heading,
tolerances, timeout and resolved failure policy, so a runner that crashed can be resumed from the
report alone (see :func:`prepare_resume`) without repeating a finished goal or losing one.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from enum import StrEnum
from pathlib import Path

from pydantic import BaseModel

from fleet.core.allocation import Allocation, allocate, allocate_time
from fleet.core.contacts import CollisionRecord, SeparationRecord
from fleet.core.mission import FailurePolicy, Mission
from fleet.core.states import MissionState
from sim_drake.robot_model import StartPose

REPORT_VERSION = 1


class Outcome(StrEnum):
    """State of one goal. The first two are open, every other one is terminal."""

    PENDING = "pending"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    FAILED = "failed"  # the server aborted or answered success=false
    CANCELED = "canceled"  # canceled by another client, straight on the action server
    OPERATOR_CANCELED = "operator_canceled"  # canceled through the runner (fleet cancel)
    TIMEOUT = "timeout"
    REJECTED = "rejected"
    LOST = "lost"  # the action server vanished mid-goal
    NO_SERVER = "no_server"  # the action server never appeared within the bounded wait
    ABORTED = "aborted"  # canceled by the runner because another robot aborted the mission
    SKIPPED = "skipped"  # never sent: the robot or the mission was aborted
    MISSION_TIMEOUT = "mission_timeout"  # stopped by the run's wall-clock limit (--timeout)
    INTERRUPTED = "interrupted"  # stopped by Ctrl-C / SIGTERM of the run


OPEN = (Outcome.PENDING, Outcome.ACTIVE)
#: Outcomes a resume sends again: the goal did not end on its own, the run it belonged to was
#: stopped (Ctrl-C, SIGTERM, a crash while active, the run's ``--timeout``). Every other terminal
#: outcome (succeeded, failed, timeout, canceled, operator_canceled, ...) is final.
RESEND_ON_RESUME = (Outcome.ACTIVE, Outcome.INTERRUPTED, Outcome.MISSION_TIMEOUT)


def resent_on_resume(outcome: Outcome) -> bool:
    """Whether a resumed run sends a goal with this outcome again.

    Args:
        outcome: The goal's outcome in the interrupted run's report.

    Returns:
        True for goals that were pending, running or stopped by the end of their run.
    """
    return outcome == Outcome.PENDING or outcome in RESEND_ON_RESUME


class GoalTry(BaseModel):
    """One robot's failed try of a goal that the ``reassign`` policy then moved to another robot.

    Attributes:
        robot: The robot that tried it.
        outcome: How that try ended.
        message: Detail of that end.
    """

    robot: str
    outcome: Outcome
    message: str = ""


class InsertedGoal(BaseModel):
    """A goal the dispatcher inserted (a traffic side-step), not one of the mission's.

    Attributes:
        task: Its task id.
        robot: The robot it moved.
        x: Goal x (m).
        y: Goal y (m).
        reason: Why (the robots it freed).
        outcome: How it ended (``pending`` while open).
        message: Detail of the end.
        started_ros: ROS time it was sent, None before.
        finished_ros: ROS time it ended, None before.
    """

    task: str
    robot: str
    x: float
    y: float
    reason: str
    outcome: Outcome = Outcome.PENDING
    message: str = ""
    started_ros: float | None = None
    finished_ros: float | None = None


class GoalReport(BaseModel):
    """One goal of the plan and what happened to it.

    Attributes:
        robot: Robot name.
        index: Position in the robot's goal list (0-based).
        task: Pool task name, when allocated from a pool.
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
        goal_tolerance: Position tolerance sent to the server, or None.
        yaw_tolerance: Heading tolerance sent to the server, or None.
        timeout: Timeout (s, ROS time), or None.
        on_failure: Resolved failure policy.
        outcome: What happened.
        success: The server's result flag (None before a result).
        total_distance: The server's reported path length (m).
        elapsed_time: The server's reported duration (s).
        attempts: How many times the goal was sent (more than one only after a resume).
        goal_id: UUID (hex) of the last accepted action goal.
        started_at: Wall-clock Unix time when the goal was sent.
        finished_at: Wall-clock Unix time when its result arrived.
        started_ros: ROS time (s) when sent.
        finished_ros: ROS time (s) at the result.
        message: Human-readable detail of the outcome.
        tries: Earlier failed tries on other robots (policy ``reassign``), oldest first; empty
            otherwise (and in reports written before this field existed).
        ended_on: The robot the goal ended on when the ``reassign`` policy moved it away from
            ``robot``, else None.
    """

    robot: str
    index: int
    task: str | None = None
    x: float
    y: float
    final_heading: float
    goal_tolerance: float | None = None
    yaw_tolerance: float | None = None
    timeout: float | None = None
    on_failure: FailurePolicy = FailurePolicy.ABORT_ROBOT
    outcome: Outcome = Outcome.PENDING
    success: bool | None = None
    total_distance: float = 0.0
    elapsed_time: float = 0.0
    attempts: int = 0
    goal_id: str | None = None
    started_at: float | None = None
    finished_at: float | None = None
    started_ros: float | None = None
    finished_ros: float | None = None
    message: str = ""
    tries: list[GoalTry] = []
    ended_on: str | None = None


class RobotRecord(BaseModel):
    """Per-robot part of the report.

    Attributes:
        name: Robot name.
        namespace: ROS namespace ("" = root).
        start: Start pose.
        path: Sampled ``[wall time, x, y]`` of the robot's poses (from action feedback).
    """

    name: str
    namespace: str
    start: StartPose
    path: list[tuple[float, float, float]] = []


class Report(BaseModel):
    """The whole report file.

    Attributes:
        version: File format version.
        mission: Mission name.
        mission_file: Path of the mission file.
        mission_sha256: Hash of the mission file's bytes (resume refuses another mission).
        allocation: How a task pool was allocated, or None for per-robot goal lists.
        created: Wall-clock Unix time of creation.
        updated: Wall-clock Unix time of the last write.
        state: The run's :class:`fleet.core.states.MissionState` (``running`` until it ends).
        robots: The robots.
        goals: Every goal of every robot, grouped by robot and in order.
        totals: Per robot name and for ``mission``: goals, finished, succeeded, total_distance,
            elapsed_time (refreshed on every write).
        collisions: Contact starts between robots the sim reported (``fleet.core.contacts``); empty
            in reports written before this field existed.
        separation: The closest approach of any two robots the sim reported, or None.
        traffic: The mission's ``traffic`` (True, ``"on"`` or ``"zones"``; ``"spacetime"``; False
            or ``"off"``); None in reports written before it existed.
        inserted: Goals the dispatcher inserted (traffic side-steps), in order.
        traffic_bounds: ``(x_min, x_max, y_min, y_max)`` of the mission's workspace: where
            traffic side-steps must stay; None for anywhere.
    """

    version: int = REPORT_VERSION
    mission: str
    mission_file: str
    mission_sha256: str
    allocation: dict[str, object] | None = None
    created: float
    updated: float
    state: MissionState = MissionState.RUNNING
    robots: list[RobotRecord]
    goals: list[GoalReport]
    totals: dict[str, dict[str, float]] = {}
    collisions: list[CollisionRecord] = []
    separation: SeparationRecord | None = None
    traffic: bool | str | None = None
    inserted: list[InsertedGoal] = []
    traffic_bounds: tuple[float, float, float, float] | None = None

    def robot_goals(self, robot: str) -> list[GoalReport]:
        """Return one robot's goals, in order.

        Args:
            robot: Robot name.

        Returns:
            The robot's goal records sorted by index.
        """
        return sorted((g for g in self.goals if g.robot == robot), key=lambda g: g.index)

    def compute_totals(self) -> dict[str, dict[str, float]]:
        """Sum the goals per robot and for the whole mission.

        Returns:
            ``{robot or "mission": {goals, finished, succeeded, total_distance, elapsed_time}}``.
        """

        def total(goals: list[GoalReport]) -> dict[str, float]:
            """Totals of some goals."""
            return {
                "goals": len(goals),
                "finished": sum(g.outcome not in OPEN for g in goals),
                "succeeded": sum(g.outcome == Outcome.SUCCEEDED for g in goals),
                "total_distance": sum(g.total_distance for g in goals),
                "elapsed_time": sum(g.elapsed_time for g in goals),
            }

        out = {r.name: total(self.robot_goals(r.name)) for r in self.robots}
        out["mission"] = total(self.goals)
        return out

    def succeeded(self) -> bool:
        """Whether every goal succeeded and no robots collided.

        Returns:
            True when all goals have outcome ``succeeded`` and ``collisions`` is empty.
        """
        return not self.collisions and all(g.outcome == Outcome.SUCCEEDED for g in self.goals)


def file_sha256(path: str | Path) -> str:
    """Hash a file's bytes (the mission file's hash ties a report to its mission on resume).

    Args:
        path: The file; an OSError propagates when it cannot be read.

    Returns:
        The hex SHA-256 digest (64 characters).
    """
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def plan_mission(mission: Mission, mission_file: str | Path) -> tuple[Report, Allocation | None]:
    """Turn a validated mission into a fresh report (the plan), allocating a task pool if any.

    Every goal record gets a finite timeout (``Mission.timeout_for``: the goal's, the mission
    default, else one derived from the travel predicted along the planned path).

    Args:
        mission: The validated mission.
        mission_file: Its file (hashed into the report).

    Returns:
        The report with every goal pending, and the allocation (None for per-robot goal lists).
    """
    allocation: Allocation | None = None
    plan: dict[str, list[tuple[object, str | None]]] = {r.name: [] for r in mission.robots}
    if mission.tasks is not None:
        if mission.allocation == "time":
            allocation = allocate_time(
                [(r.start.x, r.start.y, r.start.yaw) for r in mission.robots],
                [(t.x, t.y, t.final_heading) for t in mission.tasks],
            )
        else:
            starts = [(r.start.x, r.start.y) for r in mission.robots]
            allocation = allocate(starts, [(t.x, t.y) for t in mission.tasks])
        for robot, order in zip(mission.robots, allocation.order, strict=True):
            plan[robot.name] = [(mission.tasks[i], mission.tasks[i].name) for i in order]
    else:
        for name, goals in (mission.goals or {}).items():
            plan[name] = [(g, None) for g in goals]
    d = mission.defaults
    goals: list[GoalReport] = []
    for robot in mission.robots:
        # Default time bounds follow the planned path: start pose, then each goal's pose.
        here = (robot.start.x, robot.start.y, robot.start.yaw)
        for index, (g, task) in enumerate(plan[robot.name]):
            timeout = mission.timeout_for(g, here)
            here = (g.x, g.y, g.final_heading)
            goals.append(
                GoalReport(
                    robot=robot.name,
                    index=index,
                    task=task,
                    x=g.x,
                    y=g.y,
                    final_heading=g.final_heading,
                    goal_tolerance=g.goal_tolerance or d.goal_tolerance,
                    yaw_tolerance=g.yaw_tolerance or d.yaw_tolerance,
                    timeout=timeout,
                    on_failure=mission.policy_for(robot.name, g),
                )
            )
    now = time.time()
    report = Report(
        mission=mission.name,
        mission_file=str(mission_file),
        mission_sha256=file_sha256(mission_file),
        allocation=None
        if allocation is None
        else {
            "method": allocation.method,
            "optimal": allocation.optimal,
            "total_travel": allocation.total_travel,
            "cost": allocation.cost,
            "total_time": allocation.total_time,
        },
        traffic=mission.traffic,
        traffic_bounds=mission.workspace_bounds,
        created=now,
        updated=now,
        robots=[
            RobotRecord(name=r.name, namespace=r.namespace, start=r.start) for r in mission.robots
        ],
        goals=goals,
    )
    return report, allocation


def write_report(report: Report, path: str | Path) -> None:
    """Write the report atomically: a temporary file in the same folder, fsync, ``os.replace``.

    A reader (or a resume after a crash) therefore sees either the previous or the new report,
    never a half-written one.

    Args:
        report: The report; its ``updated`` time and ``totals`` are refreshed before writing.
        path: Destination file; missing parent folders are created.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    report.updated = time.time()
    report.totals = report.compute_totals()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(report.model_dump_json(indent=1))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_report(path: str | Path) -> Report:
    """Read a report file written by :func:`write_report`.

    Args:
        path: The report JSON.

    Returns:
        The validated report.

    Raises:
        OSError: When the file cannot be read.
        ValueError: When it is not JSON (``json.JSONDecodeError``) or not a report
            (``pydantic.ValidationError``).
    """
    return Report.model_validate(json.loads(Path(path).read_text(encoding="utf-8")))


def prepare_resume(report: Report, mission_file: str | Path | None = None) -> Report:
    """Make a report from an interrupted run ready to continue.

    Goals that ended on their own (succeeded, failed, timeout, canceled, operator_canceled,
    skipped, ...) are kept and never sent again. Goals the run's end stopped (see
    :func:`resent_on_resume`: active when the runner died, ``interrupted`` by Ctrl-C or SIGTERM,
    stopped by ``mission_timeout``) are set back to pending and sent again: they never finished,
    so they are neither repeated nor lost. A goal that was active keeps its goal id, so a resumed
    runner can adopt it if its server still runs it. Pending goals stay pending.

    Args:
        report: The report of the interrupted run.
        mission_file: When given, its hash must match the report's.

    Returns:
        The same report object, updated in place, with state ``running``.

    Raises:
        ValueError: When the mission file changed since the report was written.
    """
    if mission_file is not None and file_sha256(mission_file) != report.mission_sha256:
        raise ValueError(f"{mission_file} changed since the report was written; cannot resume")
    for goal in report.goals:
        if goal.outcome != Outcome.PENDING and resent_on_resume(goal.outcome):
            was = goal.outcome.value
            goal.outcome = Outcome.PENDING
            goal.message = f"{was} in the previous run; sent again on resume"
            if was != Outcome.ACTIVE.value:
                goal.goal_id = None  # it was canceled: nothing to adopt on the server
    report.state = MissionState.RUNNING
    return report


def pending_count(report: Report) -> int:
    """How many goals a (resumed) run still has to send.

    Args:
        report: A report, typically after :func:`prepare_resume`.

    Returns:
        The number of goals with outcome ``pending``.
    """
    return sum(g.outcome == Outcome.PENDING for g in report.goals)
