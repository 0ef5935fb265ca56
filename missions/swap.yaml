# Two robots swap places, each passing through its own lane waypoint so their paths never cross
# the same point at the same time. The per-goal tolerance on the waypoints is looser.
name: swap
description: Position swap between two robots with lane waypoints.
defaults:
  timeout: 90.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: -2.0, y: 0.0, yaw: 0.0}}
  - {name: robot2, namespace: /robot2, start: {x: 2.0, y: 0.0, yaw: 3.1415927}}
goals:
  robot1:
    - {x: 0.0, y: 1.0, final_heading: 0.0, goal_tolerance: 0.2, yaw_tolerance: 0.3}
    - {x: 2.0, y: 0.0, final_heading: 3.1415927}
  robot2:
    - {x: 0.0, y: -1.0, final_heading: 3.1415927, goal_tolerance: 0.2, yaw_tolerance: 0.3}
    - {x: -2.0, y: 0.0, final_heading: 0.0}
