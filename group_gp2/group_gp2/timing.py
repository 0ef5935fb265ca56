"""ROS-free time rules of the GP2 server: when a goal runs, holds still, waits or is aborted.

Under ``use_sim_time`` the server sees three different situations that a single wall-clock check
cannot tell apart:

* **slow**: ``/clock`` advances, just slower (or faster) than real time. Odometry ages on the
  node clock; nothing is wrong.
* **paused / starved**: ``/clock`` stops advancing but still has a publisher (a paused Gazebo, a
  simulator stopped with SIGSTOP, a machine so loaded that the simulator or this process gets no
  CPU). The robot's world is frozen with it, so the goal holds still (zero command, feedback
  from the last pose) and is aborted only after ``clock_pause_timeout`` of wall time.
* **gone**: ``/clock`` stopped and has no publisher any more (the simulator exited). The goal is
  aborted after ``odom_timeout``, like a dead odometry source. The ROS graph only learns that a
  process is gone when it says goodbye (a clean exit: at once) or when its DDS participant
  lease runs out (killed, or stopped with SIGSTOP: 20 s with Fast DDS's default lease), so a
  simulator frozen for longer than the lease is reported as gone.

Odometry that is stale while ``/clock`` advances is the real fault: it aborts after
``odom_timeout`` on both the node clock and the wall clock (a starved process can read the
``/clock`` backlog before the odometry backlog, so old-on-the-node-clock alone is only a hold).
Without ``use_sim_time`` the node clock is the wall clock and only that last rule applies.

:func:`decide` is the whole policy; the node only measures its inputs and acts on the verdict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from group_gp2.controller import CONTROL_RATE_HZ


class Verdict(Enum):
    """What the server does with the active goal on this check."""

    RUN = "run"
    """Drive on the current pose."""
    HOLD = "hold"
    """Zero command, feedback from the last known pose, keep the goal."""
    WAIT = "wait"
    """The goal has no usable odometry yet: command nothing, wait (bounded)."""
    ABORT = "abort"
    """Stop the robot and abort the goal with :attr:`Decision.message`."""


class Cause(Enum):
    """Why the verdict is what it is."""

    OK = "ok"
    """Fresh odometry on a running clock."""
    NO_ODOMETRY = "no_odometry"
    """No odometry yet, or odometry that was already stale when the goal started."""
    ODOMETRY_LAG = "odometry_lag"
    """Odometry old on the node clock only (the clock ran ahead of a starved process)."""
    ODOMETRY_STALE = "odometry_stale"
    """Odometry old on the node clock and on the wall clock while the clock runs."""
    CLOCK_PAUSED = "clock_paused"
    """``/clock`` stopped but still has a publisher: paused or starved simulator."""
    CLOCK_GONE = "clock_gone"
    """``/clock`` stopped and has no publisher: the simulator is gone."""


@dataclass(frozen=True)
class Limits:
    """The time limits (seconds) the rules apply: the one table of the server's timing parameters.

    The field names are the server's ROS parameter names (declared, with these defaults, in
    :mod:`group_gp2.navigate_to_goal_server`).

    Attributes:
        odom_timeout: Odometry age (node clock and wall clock) that aborts a running goal; also
            the wall time without any advance of the node clock after which ``/clock`` counts as
            stopped.
        odom_wait_timeout: Wall time a goal waits for its first fresh odometry.
        clock_pause_timeout: Wall time a goal holds while ``/clock`` is stopped but still has a
            publisher, before it is aborted.
    """

    odom_timeout: float = 1.0
    odom_wait_timeout: float = 10.0
    clock_pause_timeout: float = 60.0


@dataclass(frozen=True)
class TimeState:
    """What the server measured for one check.

    Attributes:
        sim_time: True when the node clock follows ``/clock`` (``use_sim_time``).
        odom_node_age: Age (s) of the latest odometry on the node clock; None before any.
        odom_wall_age: Age (s) of the latest odometry on the wall (steady) clock; None before any.
        clock_stalled_for: Wall seconds since the node clock last advanced (0 when it just did).
        clock_running_for: Wall seconds since the node clock started advancing again after its
            last stop (a gap longer than ``odom_timeout``); infinite when it never stopped.
        clock_publishers: Publishers of ``/clock`` in the ROS graph; None when not counted.
        goal_started: True once the control law ran for this goal on fresh odometry.
        waited: Wall seconds since the goal started waiting for odometry.
        odom_topic: Resolved odometry topic name, for the messages.
    """

    sim_time: bool
    odom_node_age: float | None
    odom_wall_age: float | None
    clock_stalled_for: float = 0.0
    clock_running_for: float = math.inf
    clock_publishers: int | None = None
    goal_started: bool = True
    waited: float = 0.0
    odom_topic: str = "odometry/filtered"


@dataclass(frozen=True)
class Decision:
    """The verdict of one check.

    Attributes:
        verdict: What to do.
        cause: Why.
        message: Human-readable explanation (the abort reason or the hold / wait warning); empty
            for ``RUN``.
    """

    verdict: Verdict
    cause: Cause
    message: str = ""


def _wait(state: TimeState, limits: Limits, clock_note: str = "") -> Decision:
    """The bounded wait of a goal without usable odometry.

    Args:
        state: The measurements of this check (``waited`` is the wall time so far).
        limits: The parameters in force (``odom_wait_timeout``).
        clock_note: Extra explanation about ``/clock`` appended to the message.

    Returns:
        ``WAIT`` while the wait lasts, ``ABORT`` once ``odom_wait_timeout`` has passed.
    """
    if state.waited > limits.odom_wait_timeout:
        return Decision(
            Verdict.ABORT,
            Cause.NO_ODOMETRY,
            f"no odometry on '{state.odom_topic}' within "
            f"odom_wait_timeout={limits.odom_wait_timeout:g} s{clock_note}",
        )
    return Decision(
        Verdict.WAIT,
        Cause.NO_ODOMETRY,
        f"Waiting for odometry on '{state.odom_topic}'...{clock_note}",
    )


def decide(state: TimeState, limits: Limits) -> Decision:
    """Decide whether the active goal runs, holds, waits or is aborted.

    Rules, in order:

    1. No odometry ever received: bounded wait (``odom_wait_timeout``).
    2. Under sim time, ``/clock`` not advanced for more than ``odom_timeout`` of wall time:
       with no ``/clock`` publisher left the simulator is gone (abort; a goal that has not
       started yet waits for it instead, as for a restarting simulator); otherwise it is paused
       or starved: hold, and abort once the stall exceeds ``clock_pause_timeout``.
    3. Odometry older than ``odom_timeout`` on the node clock: a goal that has not started waits
       (bounded); a started goal aborts when the odometry is that old on the wall clock too and
       the clock has been running for that long since its last stop (the wall time of a pause
       does not count), and holds otherwise.
    4. Otherwise run.

    Args:
        state: The measurements of this check.
        limits: The time limits.

    Returns:
        The decision, with the message to log or to abort with.
    """
    if state.odom_node_age is None or state.odom_wall_age is None:
        return _wait(state, limits)
    stall = state.clock_stalled_for
    if state.sim_time and stall > limits.odom_timeout:
        if state.clock_publishers == 0:
            note = (
                f" (/clock stopped {stall:.1f} s ago and has no publisher: is the simulator "
                "running?)"
            )
            if not state.goal_started:
                return _wait(state, limits, note)
            return Decision(
                Verdict.ABORT,
                Cause.CLOCK_GONE,
                f"/clock stopped {stall:.1f} s ago and has no publisher any more: the simulator "
                "is gone (it exited or was killed, or has been unresponsive for longer than the "
                "DDS liveliness lease)",
            )
        if stall > limits.clock_pause_timeout:
            return Decision(
                Verdict.ABORT,
                Cause.CLOCK_PAUSED,
                f"/clock has not advanced for {stall:.1f} s of wall time (> clock_pause_timeout="
                f"{limits.clock_pause_timeout:g} s) although it still has a publisher: the "
                "simulator is paused or starved",
            )
        return Decision(
            Verdict.HOLD,
            Cause.CLOCK_PAUSED,
            f"/clock has not advanced for {stall:.1f} s of wall time (simulator paused, or "
            "starved of CPU): holding still; the goal is aborted if it stays stopped for "
            f"clock_pause_timeout={limits.clock_pause_timeout:g} s",
        )
    node_age, wall_age = state.odom_node_age, state.odom_wall_age
    if node_age > limits.odom_timeout:
        if not state.goal_started:
            # Stale before this goal started (e.g. the simulator restarts): the bounded wait for
            # odometry, not a dropout during the goal.
            return _wait(state, limits)
        if wall_age > limits.odom_timeout and state.clock_running_for > limits.odom_timeout:
            return Decision(
                Verdict.ABORT,
                Cause.ODOMETRY_STALE,
                f"odometry on '{state.odom_topic}' is stale ({node_age:.2f} s old on the node "
                f"clock, {wall_age:.2f} s of wall time > odom_timeout={limits.odom_timeout:g} s)",
            )
        return Decision(
            Verdict.HOLD,
            Cause.ODOMETRY_LAG,
            f"Odometry is {node_age:.2f} s old on the node clock but "
            f"{min(wall_age, state.clock_running_for):.2f} s of wall time with the clock running: "
            "holding still until it catches up.",
        )
    return Decision(Verdict.RUN, Cause.OK)


def next_feedback(now_ns: int, due_ns: int | None, rate_hz: float) -> int | None:
    """Pace feedback on the node clock: every ``1 / rate_hz`` s, never in bursts to catch up.

    Args:
        now_ns: The node clock now (ns).
        due_ns: When the next feedback is due (ns); None before the goal's first one.
        rate_hz: The feedback rate (Hz).

    Returns:
        None when no feedback is due yet; otherwise the time (ns) the one after this is due.
    """
    # Half a control period of slack: ticks jitter around the grid the schedule started on.
    if due_ns is not None and now_ns + round(0.5e9 / CONTROL_RATE_HZ) < due_ns:
        return None
    period = round(1e9 / rate_hz)
    # A tick lands up to one period late: keep the grid instead of drifting by that much.
    base = now_ns if due_ns is None else due_ns
    return base + period if base + period > now_ns else now_ns + period
