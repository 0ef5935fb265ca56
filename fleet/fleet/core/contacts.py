"""Robot collisions and the closest approach in a mission report (ROS-free; issue 10).

The sim (``sim_drake``) checks the robots' body boxes for contact at every physics step and
publishes each contact start on ``/drake_sim/collisions`` and, every report period, the minimum
clearance between any two robots on ``/drake_sim/separation`` (``sim_drake_msgs``;
:mod:`fleet.ros.contact_topics` subscribes them for ``fleet run``). This module holds what the
report keeps of them and the rule they impose on the mission's end:

- ``Report.collisions``: one :class:`CollisionRecord` per contact start (robots, where, sim time,
  penetration), in arrival order;
- ``Report.separation``: a :class:`SeparationRecord`, the smallest clearance the sim measured
  between any two robots during the run (and which pair), None before the sim reported one (and in
  reports written before this field existed, which still load);
- :func:`final_state`: a mission with any collision never ends ``succeeded``: it ends
  ``collided`` (exit status 1, like ``failed``) unless a run-level stop (``canceled``,
  ``timeout``, ``interrupted``) explains its end;
- :func:`proximity_warnings`: ``fleet validate``'s warnings for goals within a footprint of
  another robot's start or goal.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel

from fleet.core.mission import Mission
from fleet.core.states import MissionState
from sim_drake.contact import Footprint

#: Run-level stops that keep their state over ``collided`` (they say why the run ended).
_RUN_STOPS = (MissionState.CANCELED, MissionState.TIMEOUT, MissionState.INTERRUPTED)


class CollisionRecord(BaseModel):
    """One contact start between two robots' footprints, as the sim published it.

    Attributes:
        robot_a: First robot (the one listed earlier in the mission).
        robot_b: Second robot.
        x: Contact point x in the world frame (m).
        y: Contact point y in the world frame (m).
        sim_time: Simulation time of the physics step the contact started at (s).
        penetration: Penetration depth at that step (m).
    """

    robot_a: str
    robot_b: str
    x: float
    y: float
    sim_time: float
    penetration: float


class SeparationRecord(BaseModel):
    """The closest approach of any two robots the sim measured during the run.

    Attributes:
        min_clearance: Smallest gap between two robots' footprints (m; <= 0 means they touched
            or overlapped). Exact when the robots came within ~0.3 m of each other, a lower bound
            otherwise (see ``sim_drake.contact``).
        robot_a: First robot of that pair.
        robot_b: Second robot of that pair.
        sim_time: Simulation time of the sim's message that reported it (s).
    """

    min_clearance: float
    robot_a: str
    robot_b: str
    sim_time: float


def lower_separation(
    current: SeparationRecord | None, clearance: float, robot_a: str, robot_b: str, sim_time: float
) -> SeparationRecord | None:
    """The smaller of the recorded closest approach and a new measurement.

    Args:
        current: The report's record, or None.
        clearance: A newly reported minimum clearance (m); not finite (no pair measured yet) or
            without a pair it is ignored.
        robot_a: Its first robot ("" when the sim had no pair).
        robot_b: Its second robot.
        sim_time: Simulation time of the report (s).

    Returns:
        The record to keep (``current`` itself when the new value is not smaller).
    """
    if not math.isfinite(clearance) or not robot_a:
        return current
    if current is not None and current.min_clearance <= clearance:
        return current
    return SeparationRecord(
        min_clearance=clearance, robot_a=robot_a, robot_b=robot_b, sim_time=sim_time
    )


def final_state(state: MissionState, collisions: int) -> MissionState:
    """The mission's end state once collisions are taken into account.

    Args:
        state: The state the goals' outcomes and the run's stops give.
        collisions: Number of collisions recorded in the report.

    Returns:
        ``collided`` for a mission with collisions that would otherwise end ``succeeded`` or
        ``failed``; ``state`` otherwise (no collision, still running, or a run-level stop).
    """
    if collisions and state not in _RUN_STOPS and state != MissionState.RUNNING:
        return MissionState.COLLIDED
    return state


def summary(collisions: list[CollisionRecord], separation: SeparationRecord | None) -> str:
    """The summary's collision and separation lines (under the goal table).

    Args:
        collisions: The report's collisions.
        separation: The report's closest approach, or None.

    Returns:
        One line for the closest approach, then one per collision (the first ten).
    """
    if separation is None:
        lines = ["Closest approach: not reported by the sim"]
    else:
        lines = [
            f"Closest approach: {separation.min_clearance:.3f} m between "
            f"{separation.robot_a} and {separation.robot_b} (gap between body boxes)"
        ]
    lines.append(f"Collisions: {len(collisions)}")
    for c in collisions[:10]:
        lines.append(
            f"  {c.robot_a} / {c.robot_b} at ({c.x:.2f}, {c.y:.2f}), sim time {c.sim_time:.2f} s, "
            f"penetration {c.penetration * 1e3:.1f} mm"
        )
    if len(collisions) > 10:
        lines.append(f"  ... and {len(collisions) - 10} more (see the report)")
    return "\n".join(lines)


#: Most proximity warnings ``fleet validate`` prints per file (then a count of the rest).
MAX_PROXIMITY_WARNINGS = 20


def proximity_warnings(mission: Mission) -> list[tuple[str, str]]:
    """Goals that lie within a footprint of another robot's start or goal (``fleet validate``).

    "Within a footprint": closer than 2 R = 0.245 m (R = half diagonal of the ROSbot body box),
    the centre distance below which two robots standing there can touch, whatever their headings.
    A goal list's goal is compared with every other robot's start and goals; a pool task (its
    robot is not known yet) with every robot's start and every other task. These are warnings,
    not errors: the robots may be there at different times.

    Args:
        mission: A validated mission.

    Returns:
        ``(field path, message)`` pairs, at most :data:`MAX_PROXIMITY_WARNINGS` and then one
        line with the number left out; empty when no goal is that close.
    """
    from scipy.spatial import cKDTree  # only validate needs it; the report module stays light

    limit = 2.0 * Footprint.from_geometry().half_diagonal
    # Every point: (x, y, owner robot or None for a task, field path, description).
    points: list[tuple[float, float, str | None, str, str]] = []
    for r, robot in enumerate(mission.robots):
        points.append((robot.start.x, robot.start.y, robot.name, f"robots[{r}].start",
                       f"the start of robot '{robot.name}'"))  # fmt: skip
    first_goal = len(points)
    for name, goals in (mission.goals or {}).items():
        for k, goal in enumerate(goals):
            points.append((goal.x, goal.y, name, f"goals.{name}[{k}]",
                           f"goal {k + 1} of robot '{name}'"))  # fmt: skip
    for k, task in enumerate(mission.tasks or []):
        points.append((task.x, task.y, None, f"tasks[{k}]", f"task '{task.name}'"))
    if len(points) - first_goal < 1:
        return []
    tree = cKDTree(np.array([(p[0], p[1]) for p in points]))
    warnings: list[tuple[str, str]] = []
    for a, b in sorted(tree.query_pairs(limit, output_type="ndarray").tolist()):
        for goal, other in ((a, b), (b, a)):
            if goal < first_goal:
                continue  # only goals get a warning
            owner, other_owner = points[goal][2], points[other][2]
            if owner is not None and owner == other_owner:
                continue  # a robot's own start and goals
            if owner is None and other_owner is not None and other >= first_goal:
                continue  # a task near a robot's goal: the same robot may run both
            gap = math.hypot(points[goal][0] - points[other][0], points[goal][1] - points[other][1])
            warnings.append((points[goal][3], f"{gap:.3f} m from {points[other][4]} (robots "
                             f"closer than {limit:.3f} m can touch)"))  # fmt: skip
    warnings.sort()
    if len(warnings) > MAX_PROXIMITY_WARNINGS:
        left = len(warnings) - MAX_PROXIMITY_WARNINGS
        warnings = warnings[:MAX_PROXIMITY_WARNINGS] + [("goals", f"... and {left} more")]
    return warnings
