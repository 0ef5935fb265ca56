# Three robots tour the GP2 triangle from different starts, each one vertex ahead of the next, so
# no two robots head for the same vertex at the same time.
name: triangle_3robots
description: Three robots each touring the GP2 triangle, starting near the centre.
defaults:
  timeout: 120.0
  on_failure: abort_robot
robots:
  - {name: robot1, namespace: /robot1, start: {x: 1.0, y: 0.0, yaw: 0.0}}
  - {name: robot2, namespace: /robot2, start: {x: -0.5, y: 0.866025, yaw: 2.0943951}}
  - {name: robot3, namespace: /robot3, start: {x: -0.5, y: -0.866025, yaw: -2.0943951}}
goals:
  robot1:
    - {x: 5.0, y: 0.0, final_heading: 0.0}
    - {x: -2.5, y: 4.330127, final_heading: 2.0943951}
    - {x: -2.5, y: -4.330127, final_heading: -2.0943951}
  robot2:
    - {x: -2.5, y: 4.330127, final_heading: 2.0943951}
    - {x: -2.5, y: -4.330127, final_heading: -2.0943951}
    - {x: 5.0, y: 0.0, final_heading: 0.0}
  robot3:
    - {x: -2.5, y: -4.330127, final_heading: -2.0943951}
    - {x: 5.0, y: 0.0, final_heading: 0.0}
    - {x: -2.5, y: 4.330127, final_heading: 2.0943951}
