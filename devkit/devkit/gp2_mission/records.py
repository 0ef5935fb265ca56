"""What one GP2 mission run recorded (plain dataclasses, ROS-free, JSON-serialisable)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class GoalWindow:
    """One goal as seen on the action's status topic.

    Attributes:
        goal_id: Hex goal UUID.
        start: Sim time (s) of the goal's acceptance stamp.
        end: Sim time (s, recorder clock) when its terminal status arrived; None while running.
        wall_start: ``time.monotonic()`` when the recorder first saw the goal.
        wall_end: ``time.monotonic()`` when its terminal status arrived.
        status: ``SUCCEEDED``, ``CANCELED`` or ``ABORTED``; empty while running.
    """

    goal_id: str
    start: float
    end: float | None = None
    wall_start: float = 0.0
    wall_end: float | None = None
    status: str = ""


@dataclass
class MissionRecord:
    """Everything recorded during one run (times in sim seconds unless named wall).

    Attributes:
        ground_truth: ``(t, x, y, yaw)`` samples of ``ground_truth/odom``.
        odometry: ``(t, x, y, yaw)`` samples of ``odometry/filtered``.
        cmd_stamps: Header stamps of every ``cmd_vel`` message.
        cmds: ``(t, v, w)`` of every command (m/s, rad/s).
        feedback: ``(t, goal_id, distance_remaining)`` of every feedback message (t on arrival).
        goals: Goal windows in order of acceptance.
        client_rc: Exit status of the client (None when the timeout stopped it).
        wall_duration: Wall seconds from client start to client exit.
        client_log: The client's output.
        server_log: The server's output.
    """

    ground_truth: list[tuple[float, float, float, float]] = field(default_factory=list)
    odometry: list[tuple[float, float, float, float]] = field(default_factory=list)
    cmd_stamps: list[float] = field(default_factory=list)
    cmds: list[tuple[float, float, float]] = field(default_factory=list)
    feedback: list[tuple[float, str, float]] = field(default_factory=list)
    goals: list[GoalWindow] = field(default_factory=list)
    client_rc: int | None = None
    wall_duration: float = 0.0
    client_log: str = ""
    server_log: str = ""
