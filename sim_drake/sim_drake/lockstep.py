"""Lockstep rules of the sim (ROS-free): which robots hold a control boundary, and for how long.

In lockstep mode the sim stops at every control boundary ``B`` (every odometry period, 50 ms of
sim time) after publishing the odometry and the ``/clock`` of ``B``, and advances only when every
robot that *holds* ``B`` has answered it: a ``cmd_vel`` stamped at or after ``B``. The slowest
consumer sets the pace and no control tick is lost. Each wait is bounded in wall time.

Who holds boundary ``B`` (:meth:`Lockstep.holders`), from the robot's applied command (stamp ``s``):

- **Start**: at the first boundary every robot holds, with no bound until the first robot answers,
  then ``start_timeout`` more; a robot that has not answered by then is idle. So the runs of
  robots whose goals are sent together start on the same boundary, however long the servers
  took to come up.
- **Commanding**: the last command moved the robot and ``B - s <= command_timeout``. Bound
  ``timeout``; when it expires the sim goes on and counts a *miss* for the robot.
- **Stopped**: the last command was zero and answered the previous boundary (``s = B - period``),
  the stop at the end of a goal. Bound ``idle_grace``, with no miss: the GP2 client's next goal
  arrives within it and starts on ``B``, so the start of every goal in a sequence is on a
  boundary set by sim time alone. After the grace the robot is idle.
- Otherwise the robot is **idle** and does not hold the clock.

A robot answers once per boundary: the first command stamped at or after ``B`` is the one the
robot drives with until the next boundary, and a later command with the same or an older stamp is
not applied (:meth:`Lockstep.accept`). A GP2 server whose clock waits on a slower robot for longer
than its control-stall limit publishes a hold-still zero stamped ``B``; that zero must not replace
the command its control tick computed for ``B``, or a run would depend on wall time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

NEVER = np.iinfo(np.int64).min
"""Stamp of a robot that has sent no command yet."""


class Hold(Enum):
    """Why a robot holds a boundary (it decides the wall bound and whether expiry is a miss)."""

    START = "start"
    COMMANDING = "commanding"
    STOPPED = "stopped"


@dataclass(frozen=True)
class LockstepConfig:
    """Lockstep settings.

    Attributes:
        period_ns: Control period: boundaries are its multiples (sim ns).
        command_timeout_ns: A moving command older than this no longer holds (sim ns); the
            sim's ``cmd_vel_timeout``.
        timeout: Wall seconds a commanding robot may take to answer before a miss.
        idle_grace: Wall seconds a stopped robot holds the next boundary.
        start_timeout: Wall seconds the first boundary waits for the other robots after the first
            answer.
    """

    period_ns: int
    command_timeout_ns: int
    timeout: float = 1.0
    idle_grace: float = 0.3
    start_timeout: float = 5.0

    def __post_init__(self) -> None:
        """Check the settings.

        Raises:
            ValueError: When a value is out of range; the message names it.
        """
        if self.period_ns <= 0:
            raise ValueError(f"period_ns must be > 0, not {self.period_ns!r}")
        for name in ("timeout", "idle_grace", "start_timeout"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"lockstep_{name} must be a finite number > 0, not {value!r}")


class Lockstep:
    """Answers of ``n`` robots to the control boundaries (one instance per sim).

    Attributes:
        config: The settings.
        stamps: Per robot, the stamp (ns) of the applied command, :data:`NEVER` before the first.
        zero: Per robot, True when the applied command is a stop (v = w = 0).
        misses: Boundaries at which a commanding robot did not answer in time, per robot.
        started: The first boundary is behind.
    """

    def __init__(self, n: int, config: LockstepConfig) -> None:
        """Start with no command from any robot.

        Args:
            n: Number of robots.
            config: The settings.
        """
        self.config = config
        self.stamps = np.full(n, NEVER, dtype=np.int64)
        self.zero = np.ones(n, dtype=bool)
        self.misses = np.zeros(n, dtype=np.int64)
        self.started = False

    def accept(self, index: int, stamp_ns: int, v: float, w: float) -> bool:
        """Record a command of robot ``index`` if it is newer than the applied one.

        Args:
            index: The robot.
            stamp_ns: The command's stamp (ns of sim time; a zero stamp resolved to "now").
            v: Linear velocity (m/s).
            w: Angular velocity (rad/s).

        Returns:
            True when the command is now the robot's applied command.
        """
        if stamp_ns <= self.stamps[index]:
            return False
        self.stamps[index] = stamp_ns
        self.zero[index] = v == 0.0 and w == 0.0
        return True

    def holders(self, boundary_ns: int) -> dict[int, Hold]:
        """The robots that hold ``boundary_ns`` and why (see the module docstring).

        Args:
            boundary_ns: The boundary the sim stands at (sim ns).

        Returns:
            Robot index -> reason, for robots that have not answered it yet.
        """
        c = self.config
        if not self.started:
            return {int(i): Hold.START for i in np.flatnonzero(self.stamps < boundary_ns)}
        held: dict[int, Hold] = {}
        for i in np.flatnonzero(self.stamps < boundary_ns):
            age = boundary_ns - int(self.stamps[i])
            if not self.zero[i] and age <= c.command_timeout_ns:
                held[int(i)] = Hold.COMMANDING
            elif self.zero[i] and age == c.period_ns:
                held[int(i)] = Hold.STOPPED
        return held

    def deadline(self, hold: Hold, arrived: float, first_answer: float | None) -> float:
        """The wall time until which a robot holding for ``hold`` is waited for.

        Args:
            hold: Why it holds.
            arrived: Wall time (s, monotonic) the sim reached the boundary.
            first_answer: At the start boundary, wall time the first robot answered (None before
                that); unused otherwise.

        Returns:
            The deadline (s, monotonic); ``inf`` at the start boundary before the first answer.
        """
        if hold is Hold.START:
            return math.inf if first_answer is None else first_answer + self.config.start_timeout
        bound = self.config.timeout if hold is Hold.COMMANDING else self.config.idle_grace
        return arrived + bound

    def pending(self, boundary_ns: int, held: dict[int, Hold]) -> list[int]:
        """The holders of ``boundary_ns`` that have not answered it yet.

        Args:
            boundary_ns: The boundary (sim ns).
            held: The boundary's holders (:meth:`holders` at arrival).

        Returns:
            Their indices.
        """
        return [i for i in held if self.stamps[i] < boundary_ns]

    def give_up(self, late: list[int], held: dict[int, Hold]) -> int:
        """Leave a boundary without the answers of ``late``; count their misses.

        Args:
            late: Holders that did not answer within their bound.
            held: The boundary's holders and why.

        Returns:
            The number of misses counted (commanding robots only: a stopped robot or one that
            never answered the start is idle, not late).
        """
        missed = [i for i in late if held[i] is Hold.COMMANDING]
        self.misses[missed] += 1
        return len(missed)
