"""Scripted driver of the ROS-free dispatch core for the table tests (no ROS, no clock).

A :class:`Harness` owns a :class:`~fleet.core.dispatch.Dispatcher`, a steady time and a ROS time,
and turns short step tuples into events, filling in the ids the core chose (the last goal request of
a robot, its last SetTolerances, ...). It records every action and checks two invariants on the
fly: a robot never has two goals in flight, and a task ends at most once and gets no request
after its end.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

from fleet.core.dispatch import (
    CancelAnswered,
    CancelGoal,
    DispatchConfig,
    Dispatcher,
    Feedback,
    GetResult,
    GoalAccepted,
    GoalRejected,
    GoalStatus,
    OperatorCancel,
    RequestFailed,
    Result,
    SendGoal,
    ServerExited,
    ServerGone,
    ServerReady,
    SetTolerances,
    StopReached,
    Task,
    TaskAssigned,
    TaskEnded,
    TaskSubmitted,
    Tick,
    TolerancesSet,
)
from fleet.core.report import Outcome

#: Default fleet: robot ``a`` at the origin, ``b`` 10 m away (any-robot tasks near the origin
#: go to ``a``).
FLEET = {"a": (0.0, 0.0, 0.0), "b": (10.0, 0.0, 0.0)}


class InvariantError(AssertionError):
    """An invariant of the dispatch core was broken."""


@dataclass
class Harness:
    """Drives a dispatcher with scripted steps and records what it does.

    Attributes:
        robots: Start poses.
        config: Bounds (default: traffic management off, the rules the tables describe).
        eta: ETA callable, None for the default.
        now: Steady time.
        ros: ROS time.
        rtf: ROS seconds per steady second while waiting.
        alive: Robots whose server sends feedback and answers probes while waiting.
        actions: Every action, in order, with the steady time it was emitted at.
        in_flight: Per robot: ``(task, goal id)`` of the goal the core has out, or None.
        ended: Per task: its TaskEnded.
        unknown_adoptions: Adopted goal ids the harness answered with status UNKNOWN.
    """

    robots: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(FLEET))
    config: DispatchConfig = field(default_factory=lambda: DispatchConfig(traffic=False))
    eta: Any = None
    now: float = 100.0
    ros: float = 50.0
    rtf: float = 1.0
    alive: set[str] = field(default_factory=set)
    actions: list[tuple[float, Any]] = field(default_factory=list)
    in_flight: dict[str, tuple[str, str] | None] = field(default_factory=dict)
    ended: dict[str, TaskEnded] = field(default_factory=dict)
    unknown_adoptions: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        """Create the dispatcher with sequential ids (``00..01``, ``00..02``, ...)."""
        counter = itertools.count(1)
        kwargs = {} if self.eta is None else {"eta": self.eta}
        self.core = Dispatcher(
            self.robots, config=self.config, new_id=lambda: f"{next(counter):032x}", **kwargs
        )

    # ------------------------------------------------------------------ plumbing
    def feed(self, event: Any) -> list[Any]:
        """Hand one event to the core, record and check its actions.

        Args:
            event: The event.

        Returns:
            The actions.
        """
        out = self.core.handle(event)
        for action in out:
            self._check(action)
            self.actions.append((self.now, action))
        return out

    def _check(self, action: Any) -> None:
        """Keep the invariants: one goal in flight per robot, one end per task."""
        if isinstance(action, SendGoal | SetTolerances) or (
            isinstance(action, GetResult) and not action.probe
        ):
            if action.task in self.ended:
                raise InvariantError(f"{action} after the task ended")
        if isinstance(action, SendGoal) or (isinstance(action, GetResult) and not action.probe):
            held = self.in_flight.get(action.robot)
            if held is not None and not (held[0] == action.task and isinstance(action, SendGoal)):
                raise InvariantError(f"{action.robot} has {held} in flight at {action}")
            if held is not None and isinstance(action, SendGoal):
                # Same task again: allowed only after the core gave up the previous id (resend
                # after no answer, or an adopted goal the server does not know).
                if not self._released(action.robot, held[1]):
                    raise InvariantError(f"{action.robot} resent {held} without releasing it")
            goal_id = action.request_id if isinstance(action, SendGoal) else action.goal_id
            self.in_flight[action.robot] = (action.task, goal_id)
        elif isinstance(action, TaskEnded):
            if action.task in self.ended:
                raise InvariantError(f"task {action.task} ended twice")
            self.ended[action.task] = action
            self._release(action.task)
        elif isinstance(action, TaskAssigned) and action.previous is not None:
            self._release(action.task)
        elif isinstance(action, StopReached):  # that stop's goal ended; the next one follows
            self._release(action.task)

    def _release(self, task: str) -> None:
        """The goal of ``task`` is no longer in flight on any robot."""
        for robot, held in self.in_flight.items():
            if held is not None and held[0] == task:
                self.in_flight[robot] = None

    def _released(self, robot: str, goal_id: str) -> bool:
        """Whether the core canceled ``goal_id`` or was told the server does not know it."""
        for _, a in self.actions:
            if isinstance(a, CancelGoal) and a.robot == robot and a.goal_id == goal_id:
                return True
        return goal_id in self.unknown_adoptions

    def last(self, kind: type, robot: str | None = None, **match: Any) -> Any:
        """The last action the core emitted of one type, for one robot, with matching fields.

        Args:
            kind: Action class, e.g. ``SendGoal``.
            robot: Only actions addressed to this robot; None for any robot.
            **match: Field values the action must have, e.g. ``goal_id=None``.

        Returns:
            The action, or None when the core never emitted one.
        """
        for _, a in reversed(self.actions):
            if isinstance(a, kind) and (robot is None or getattr(a, "robot", None) == robot):
                if all(getattr(a, k) == v for k, v in match.items()):
                    return a
        return None

    def of(self, kind: type, **match: Any) -> list[Any]:
        """Every action the core emitted of one type with matching fields, in order.

        Args:
            kind: Action class.
            **match: Field values the actions must have.

        Returns:
            The actions, oldest first.
        """
        return [
            a for _, a in self.actions
            if isinstance(a, kind) and all(getattr(a, k) == v for k, v in match.items())
        ]

    def goal(self, robot: str) -> str:
        """The goal id the scripted server answers to next for a robot.

        Args:
            robot: Robot name.

        Returns:
            Id (hex) of the robot's last goal request, or of the goal it adopts on resume.

        Raises:
            AssertionError: When the core never asked that robot for a goal.
        """
        for _, a in reversed(self.actions):
            if getattr(a, "robot", None) != robot:
                continue
            if isinstance(a, SendGoal):
                return a.request_id
            if isinstance(a, GetResult) and not a.probe:
                return a.goal_id
        raise AssertionError(f"no goal request for {robot}")

    def outcome(self, task: str) -> Outcome | None:
        """How a task ended.

        Args:
            task: Task id.

        Returns:
            Its outcome, or None while it is open.
        """
        end = self.ended.get(task)
        return None if end is None else end.outcome

    def ev(self, kind: type, **fields: Any) -> list[Any]:
        """Feed one event to the core, stamped with the harness's steady and ROS times.

        Args:
            kind: Event class.
            **fields: The event's other fields.

        Returns:
            The actions the core answered with.
        """
        return self.feed(kind(now=self.now, ros_now=self.ros, **fields))

    # ------------------------------------------------------------------ steps
    def wait(self, seconds: float, step: float = 0.1) -> None:
        """Let time pass; alive servers send feedback and answer probes meanwhile.

        Args:
            seconds: Steady seconds to advance (ROS time advances ``rtf`` times as fast).
            step: Tick period (s).
        """
        end = self.now + seconds - 1e-9
        while self.now < end:
            self.now += step
            self.ros += step * self.rtf
            for robot in sorted(self.alive):
                held = self.in_flight.get(robot)
                status = {s.name: s for s in self.core.status()}[robot]
                # The GP2 server's feedback is timed on its node clock: none while /clock stops.
                if held is not None and status.state in ("active", "canceling") and self.rtf:
                    self.ev(Feedback, robot=robot, goal_id=held[1], pose=status.pose,
                            distance_remaining=1.0)  # fmt: skip
            for action in self.feed(Tick(now=self.now, ros_now=self.ros)):
                if isinstance(action, GetResult) and action.probe and action.robot in self.alive:
                    self.ev(Result, robot=action.robot, goal_id=action.goal_id, status=0)

    def step(self, step: tuple) -> None:
        """Run one scripted step.

        Args:
            step: ``(verb, *args)``; the verbs (``submit``, ``ready``, ``accept``, ``wait``, ...)
                are the branches below, and the table tests use them.

        Raises:
            ValueError: For an unknown verb.
        """
        verb, *args = step
        if verb == "submit":
            task_id, kwargs = args[0], (args[1] if len(args) > 1 else {})
            kwargs = {"x": 1.0, "y": 0.0, **kwargs}
            self.ev(TaskSubmitted, task=Task(id=task_id, **kwargs))
        elif verb == "ready":  # server discoverable and alive; settle passes
            for robot in args:
                self.ev(ServerReady, robot=robot)
                self.alive.add(robot)
        elif verb == "gone":
            self.alive.discard(args[0])
            self.ev(ServerGone, robot=args[0])
        elif verb == "exit":
            self.alive.discard(args[0])
            self.ev(ServerExited, robot=args[0], why="exit code -9")
        elif verb == "mute":  # discoverable but no feedback, no probe answers
            self.alive.discard(args[0])
        elif verb == "wait":
            self.wait(*args)
        elif verb == "pause":  # /clock stops
            self.rtf = 0.0
        elif verb == "accept":
            self.ev(GoalAccepted, robot=args[0], request_id=self.goal(args[0]))
        elif verb == "reject":
            self.ev(GoalRejected, robot=args[0], request_id=self.goal(args[0]))
        elif verb == "fail_request":
            self.ev(RequestFailed, robot=args[0], request_id=self.goal(args[0]), message="boom")
        elif verb == "result":  # robot, status, success
            status = GoalStatus(args[1])
            if status == GoalStatus.UNKNOWN:
                self.unknown_adoptions.add(self.goal(args[0]))
            self.ev(Result, robot=args[0], goal_id=self.goal(args[0]), status=status,
                    success=args[2], total_distance=1.0, elapsed_time=2.0)  # fmt: skip
        elif verb == "succeed":
            self.step(("result", args[0], GoalStatus.SUCCEEDED, True))
        elif verb == "run":  # accept and succeed, 1 s apart
            self.step(("accept", args[0]))
            self.wait(1.0)
            self.step(("succeed", args[0]))
        elif verb == "tolerances":  # robot, ok
            req = self.last(SetTolerances, args[0]).request_id
            self.ev(TolerancesSet, robot=args[0], request_id=req, ok=args[1], message="no")
        elif verb == "cancel_answer":  # robot, goals canceling
            req = self.last(CancelGoal, args[0], goal_id=None).request_id
            self.ev(CancelAnswered, robot=args[0], request_id=req, canceling=args[1])
        elif verb == "cancel_task":
            self.ev(OperatorCancel, task=args[0])
        elif verb == "cancel_robot":
            self.ev(OperatorCancel, robot=args[0])
        elif verb == "cancel_all":
            outcome = args[0] if args else Outcome.OPERATOR_CANCELED
            self.ev(OperatorCancel, outcome=outcome, reason="stopped")
        else:
            raise ValueError(f"unknown step {step!r}")

    def run(self, steps: list[tuple]) -> Harness:
        """Run scripted steps in order.

        Args:
            steps: The steps, as for :meth:`step`.

        Returns:
            This harness, for chaining its queries.
        """
        for s in steps:
            self.step(s)
        return self
