"""Request and response bodies of the HTTP API (pydantic; the OpenAPI schema is built from them).

A task request has the shape of the dispatcher's task requests: stops, an optional robot, a
priority, an earliest start and a deadline. The dispatcher runs one stop per task, in arrival
order, so a request with more than one stop, or a non-zero priority, earliest start or deadline,
is refused with a 422 naming the field (not silently ignored).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

#: Task phases before the end; an ended task's state is its outcome (``succeeded``,
#: ``operator_canceled``, ``interrupted``, ... :class:`fleet.core.report.Outcome`).
OPEN_STATES = ("queued", "sending", "running")


class _Body(BaseModel):
    """A request body: unknown fields and NaN / infinite numbers are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class StopRequest(_Body):
    """One stop of a task: a GP2 goal in the odom frame.

    Attributes:
        x: Goal x (m).
        y: Goal y (m).
        final_heading: Goal heading (rad).
        goal_tolerance: Position tolerance (m), 0 for the server's own.
        yaw_tolerance: Heading tolerance (rad), 0 for the server's own.
    """

    x: float
    y: float
    final_heading: float = 0.0
    goal_tolerance: float = Field(0.0, ge=0.0)
    yaw_tolerance: float = Field(0.0, ge=0.0)


class TaskRequest(_Body):
    """``POST /api/tasks``: a task for one robot or for any robot.

    Attributes:
        stops: The stops, in order (one, until the dispatcher runs multi-stop tasks).
        robot: The robot that must run it, None for any robot.
        priority: Queue priority (0 only, until the dispatcher orders by priority).
        earliest_start: Sim seconds before which it must not start (0 = none; 0 only for now).
        deadline: Sim seconds by which it should be done (0 = none; 0 only for now).
    """

    stops: list[StopRequest] = Field(min_length=1)
    robot: str | None = None
    priority: int = 0
    earliest_start: float = 0.0
    deadline: float = 0.0

    @field_validator("stops")
    @classmethod
    def _one_stop(cls, stops: list[StopRequest]) -> list[StopRequest]:
        """Refuse more than one stop (the dispatcher runs one goal per task today)."""
        if len(stops) > 1:
            raise ValueError(
                f"{len(stops)} stops given: this dispatcher runs one stop per task; submit "
                "one task per stop"
            )
        return stops

    @field_validator("priority", "earliest_start", "deadline")
    @classmethod
    def _not_yet(cls, value: float) -> float:
        """Refuse what the dispatcher does not do yet instead of ignoring it."""
        if value != 0:
            raise ValueError("must be 0: this dispatcher runs tasks in arrival order")
        return value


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
