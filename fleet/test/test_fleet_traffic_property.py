"""Property test of traffic ``spacetime`` on the ROS-free core: seeded random fleets never touch.

Each of 200 seeds draws 4-30 robots with one goal each (within 2.5 m of the start) in a square
workspace of about 3.2 m² per robot (:func:`devkit.testing.fleet_traffic_instances.random_instance`)
and drives them through the real dispatch core on
:class:`devkit.testing.fleet_traffic_driver.TrafficDrive`, with delays: every robot drives at
50-100 % of its predicted speed and stalls on 5 % of the ticks. Checked at every event: no two
claims conflict, no two bodies (circles of 0.124 m, no margin) overlap; and every robot reaches
its goal (holds, side-steps and detours inserted as needed) within 600 s of sim time.
"""

from __future__ import annotations

import pytest

from devkit.testing.fleet_traffic_driver import BODY
from devkit.testing.fleet_traffic_instances import drive, pinwheel, random_instance

SEEDS = range(200)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_fleet_with_delays_never_touches_and_reaches_every_goal(seed: int) -> None:
    """Safety always, and every submitted goal reached."""
    inst = random_instance(seed, reach=2.5)
    d, _ = drive(inst, "spacetime", stall=0.05, limit=600.0)
    assert d.overlaps == []
    assert d.contacts == 0 and d.min_gap > 2 * BODY
    assert not d.h.core.open_tasks
    failed = {t: e.message for t, e in d.h.ended.items()
              if not e.inserted and e.outcome.value != "succeeded"}  # fmt: skip
    assert failed == {}


@pytest.mark.parametrize("mode", ["spacetime", "zones"])
def test_loose_tolerance_goals_are_held_where_the_robot_stops(mode: str) -> None:
    """Goals with a 1 m tolerance (the pinwheel's vias): no contact, every goal reached.

    A robot succeeds up to 1 m short of such a goal, still driving; it used to be parked at the
    goal, so its claim was up to 1 m from its body (49 contact ticks with spacetime, 7 with
    zones on this instance). It is now held, like a robot whose goal failed, on the path ahead
    of its last feedback pose.
    """
    d, _ = drive(pinwheel(8), mode, limit=600.0)
    assert d.overlaps == []
    assert d.contacts == 0 and d.min_gap > 2 * BODY
    failed = {t: e.message for t, e in d.h.ended.items() if e.outcome.value != "succeeded"}
    assert failed == {} and not d.h.core.open_tasks
