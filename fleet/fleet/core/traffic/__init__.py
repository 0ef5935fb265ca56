"""Traffic management of the fleet (ROS-free): footprints, reservations, deadlocks.

- :mod:`fleet.core.traffic.footprint`: the circular ROSbot footprint and the space a path sweeps.
- :mod:`fleet.core.traffic.reservations`: who holds which space; release behind a moving robot.
- :mod:`fleet.core.traffic.deadlock`: cycles of waits and side-steps that resolve them.
- :mod:`fleet.core.traffic.paths`: predicted paths of goals (the controller rollout).
- :mod:`fleet.core.traffic.sections`: routes as timed stations, critical sections of two routes.
- :mod:`fleet.core.traffic.schedule`: the fleet's plan (prioritized start delays on those routes).
- :mod:`fleet.core.traffic.coordinator`: claims and passing orders (``traffic: spacetime``).

The dispatch core (:class:`fleet.core.dispatch.Dispatcher`) applies them; fleet/README.md
("Traffic") describes the rules.
"""

from fleet.core.traffic.deadlock import describe, detour, find_cycle, sidestep
from fleet.core.traffic.footprint import (
    BODY_SIZE,
    DEFAULT_MARGIN,
    Space,
    body_radius,
    disc,
    resample,
    swept,
)
from fleet.core.traffic.paths import BRANCH, behind_margin, predicted_path, straight_path
from fleet.core.traffic.reservations import (
    Held,
    Reservations,
    braking_distance,
    stopping_distance,
)

__all__ = [
    "BODY_SIZE",
    "BRANCH",
    "DEFAULT_MARGIN",
    "Held",
    "Reservations",
    "Space",
    "behind_margin",
    "body_radius",
    "braking_distance",
    "describe",
    "detour",
    "disc",
    "find_cycle",
    "predicted_path",
    "resample",
    "sidestep",
    "stopping_distance",
    "straight_path",
    "swept",
]
