"""What one GP2 mission run recorded, read from its bag (``run.mcap``; ROS-free dataclasses).

The bag (:mod:`fleet.ros.recorder`, read with :mod:`fleet.outputs.bag`) is the run's one source of
truth; :func:`record_from_bag` turns it into the samples the analysis and the plot use.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from fleet.outputs import bag

TERMINAL_STATUS = {4: "SUCCEEDED", 5: "CANCELED", 6: "ABORTED"}
"""``action_msgs/GoalStatus`` codes that end a goal, by name."""


@dataclass
class GoalWindow:
    """One goal as seen on the action's status topic.

    Attributes:
        goal_id: Hex goal UUID.
        start: Sim time (s) of the goal's acceptance stamp.
        end: Sim time (s, the last ``/clock`` the recorder had) when its terminal status arrived;
            None while running.
        wall_start: Wall time (Unix s) when the recorder first saw the goal.
        wall_end: Wall time (Unix s) when its terminal status arrived.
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


def record_from_bag(path: str | Path, namespace: str = "") -> MissionRecord:
    """Read one robot's mission out of a bag.

    Args:
        path: The run's ``run.mcap``.
        namespace: The robot's namespace (``""`` = root, GP2).

    Returns:
        The record: pose samples on their header stamps, every ``cmd_vel`` stamp and command,
        the feedback and goal windows on the sim time of their arrival (the latest ``/clock``
        received before them) and wall times from the reception times. ``client_rc``,
        ``wall_duration`` and the logs are the caller's to fill.
    """
    names = {
        rel: bag.topic(namespace, rel)
        for rel in (
            "ground_truth/odom",
            "odometry/filtered",
            "cmd_vel",
            "navigate_to_goal/_action/feedback",
            "navigate_to_goal/_action/status",
        )
    }
    msgs = bag.messages(path, ["/clock", *names.values()])
    clock = bag.SimClock([m for m in msgs if m.topic == "/clock"])
    record = MissionRecord()
    windows: dict[str, GoalWindow] = {}
    for m in msgs:
        msg = m.msg
        if m.topic == names["ground_truth/odom"]:
            record.ground_truth.append(bag.pose_sample(msg))
        elif m.topic == names["odometry/filtered"]:
            record.odometry.append(bag.pose_sample(msg))
        elif m.topic == names["cmd_vel"]:
            t = bag.stamp(msg)
            record.cmd_stamps.append(t)
            record.cmds.append((t, msg.twist.linear.x, msg.twist.angular.z))
        elif m.topic == names["navigate_to_goal/_action/feedback"]:
            goal_id = bytes(msg.goal_id.uuid).hex()
            record.feedback.append((clock.at(m.log_time), goal_id, msg.feedback.distance_remaining))
        elif m.topic == names["navigate_to_goal/_action/status"]:
            _goal_windows(msg, windows, record, clock.at(m.log_time), m.log_time * 1e-9)
    return record


def _goal_windows(
    msg: object, windows: dict[str, GoalWindow], record: MissionRecord, now: float, wall: float
) -> None:
    """Open a goal window on a new goal id, close it on its terminal status."""
    for status in msg.status_list:
        goal_id = bytes(status.goal_info.goal_id.uuid).hex()
        window = windows.get(goal_id)
        if window is None:
            s = status.goal_info.stamp
            window = GoalWindow(goal_id, s.sec + s.nanosec * 1e-9, wall_start=wall)
            windows[goal_id] = window
            record.goals.append(window)
        if status.status in TERMINAL_STATUS and window.end is None:
            window.end, window.wall_end = now, wall
            window.status = TERMINAL_STATUS[status.status]
