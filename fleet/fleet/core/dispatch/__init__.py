"""ROS-free dispatch core of the fleet: per-robot state machines and the fleet-level dispatcher.

Events in (:mod:`fleet.core.dispatch.events`), actions out (:mod:`fleet.core.dispatch.actions`); no
rclpy and no clock reads: every event carries the steady time and the ROS time it needs. The Node
adapter (:class:`fleet.ros.adapter.FleetNode`) turns rclpy callbacks into events and the actions
into ROS calls. The states and rules are described in fleet/README.md ("Dispatch core"); the
modules: :mod:`~fleet.core.dispatch.core` (:class:`Dispatcher`, the fleet rules),
:mod:`~fleet.core.dispatch.machine` (one robot's goal on its server),
:mod:`~fleet.core.dispatch.choice` (the "any robot" choice),
:mod:`~fleet.core.dispatch.traffic_gate` (the traffic gate), :mod:`~fleet.core.dispatch.model`
(bounds, status, records).
"""

from fleet.core.dispatch.actions import (
    Action,
    CancelGoal,
    GetResult,
    SendGoal,
    SetTolerances,
    StopReached,
    TaskAccepted,
    TaskAssigned,
    TaskEnded,
    Try,
)
from fleet.core.dispatch.core import (
    DispatchConfig,
    Dispatcher,
    RobotStatus,
    default_timeout,
    travel_time,
)
from fleet.core.dispatch.events import (
    CancelAnswered,
    Event,
    Feedback,
    GoalAccepted,
    GoalRejected,
    OperatorCancel,
    RequestFailed,
    Result,
    RobotInService,
    ServerExited,
    ServerGone,
    ServerReady,
    Stop,
    Task,
    TaskSubmitted,
    Tick,
    TolerancesSet,
)
from fleet.core.dispatch.states import FAILURES, GoalStatus, Policy, RobotState

__all__ = [
    "FAILURES",
    "Action",
    "CancelAnswered",
    "CancelGoal",
    "DispatchConfig",
    "Dispatcher",
    "Event",
    "Feedback",
    "GetResult",
    "GoalAccepted",
    "GoalRejected",
    "GoalStatus",
    "OperatorCancel",
    "Policy",
    "RequestFailed",
    "Result",
    "RobotInService",
    "RobotState",
    "RobotStatus",
    "SendGoal",
    "ServerExited",
    "ServerGone",
    "ServerReady",
    "SetTolerances",
    "Stop",
    "StopReached",
    "Task",
    "TaskAccepted",
    "TaskAssigned",
    "TaskEnded",
    "TaskSubmitted",
    "Tick",
    "TolerancesSet",
    "Try",
    "default_timeout",
    "travel_time",
]
