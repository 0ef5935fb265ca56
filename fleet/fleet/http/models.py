"""Response bodies of the HTTP API (pydantic; the OpenAPI schema is built from them).

The request body of ``POST /api/tasks`` is the core's :class:`fleet.core.requests.TaskRequest`,
checked by :func:`fleet.core.requests.validate_request` like every other way in.
"""

from __future__ import annotations

from pydantic import BaseModel

#: Task phases before the end; an ended task's state is its outcome (``succeeded``,
#: ``operator_canceled``, ``interrupted``, ... :class:`fleet.core.report.Outcome`).
OPEN_STATES = ("queued", "sending", "running")


class Created(BaseModel):
    """Answer to a task submission.

    Attributes:
        id: The task id (32 hex digits; the same id space as the ROS actions' goal ids).
    """

    id: str


class StopResult(BaseModel):
    """What one stop asked and how it ended.

    Attributes:
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
        success: The robot's result (None until it ended, or when it ended without a result).
        total_distance: Path length driven (m).
        elapsed_time: Seconds of the goal on the robot's server.
    """

    x: float
    y: float
    final_heading: float
    success: bool | None = None
    total_distance: float = 0.0
    elapsed_time: float = 0.0


class TaskView(BaseModel):
    """A task as the API shows it.

    Attributes:
        id: Task id.
        source: ``http``, ``client`` (a ROS action goal), ``mission`` or ``resume``.
        state: ``queued``, ``sending``, ``running``, or once ended its outcome.
        ended: Whether it ended.
        robot: The robot holding it (None while no robot has it).
        pinned: The robot it was submitted for, None for any robot.
        stop_index: The stop it is at (0-based).
        eta: Predicted finish, ROS time (s; sim time on the sim), None when not known.
        outcome: How it ended, None while open.
        message: The end's message.
        stops: Its stops with their results.
        priority: Queue priority (higher first among queued tasks).
        earliest_start: Not sent before this ROS time (s; 0: no hold).
        deadline: Should be done by this ROS time (s; 0: none).
        accepted_wall: Unix time it was accepted.
        wall: Unix time of its last change.
    """

    id: str
    source: str
    state: str
    ended: bool
    robot: str | None
    pinned: str | None
    stop_index: int = 0
    eta: float | None = None
    outcome: str | None = None
    message: str = ""
    stops: list[StopResult]
    priority: int = 0
    earliest_start: float = 0.0
    deadline: float = 0.0
    accepted_wall: float
    wall: float


class CancelAnswer(BaseModel):
    """Answer to a cancel: the task's state after it.

    Attributes:
        id: Task id.
        state: The state it ended in (``queued``/``running``... only when the robot had not
            answered the cancel within the wait).
        task: The whole task.
    """

    id: str
    state: str
    task: TaskView


class RobotInfo(BaseModel):
    """A robot as the API shows it.

    Attributes:
        name: Robot name.
        namespace: Its ROS namespace.
        state: Its phase (``idle``, ``driving``, ``out_of_service``, ...).
        in_service: Whether it takes tasks.
        pose: ``[x, y, yaw]`` of its last feedback (its start pose before any).
        current: The task it runs, None when none.
        queue: Task ids queued behind it, in order.
        predicted_finish: ROS time (s) its queue is predicted to be done, None without work.
        distance_remaining: Distance to its current goal (m), None without one.
        succeeded: Tasks it succeeded.
        failed: Tasks it failed.
    """

    name: str
    namespace: str
    state: str
    in_service: bool
    pose: list[float] | None
    current: str | None
    queue: list[str]
    predicted_finish: float | None
    distance_remaining: float | None
    succeeded: int
    failed: int


class FleetInfo(BaseModel):
    """What the dashboard needs to draw the map.

    Attributes:
        mission: Mission name.
        workspace: ``[x_min, x_max, y_min, y_max]`` (m), None without one.
        footprint: Robot body ``[length, width]`` (m).
        ros_time: The fleet's ROS time (s) now.
        state_colors: CSS colour of each robot state (the Foxglove scene's colours).
        palette: CSS colour of each robot by its index (cycled), for its paths and goals.
    """

    mission: str
    workspace: list[float] | None
    footprint: list[float]
    ros_time: float
    state_colors: dict[str, str]
    palette: list[str]
