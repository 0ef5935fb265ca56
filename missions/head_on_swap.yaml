# Two robots 2 m apart swap places on the straight line between them: their paths meet head-on in
# the middle. Without traffic management they collide there (the sim reports it and the run ends
# `collided`); `fleet validate` warns that each goal is the other robot's start.
name: head_on_swap
description: Head-on position swap of two robots without lane waypoints.
defaults:
  timeout: 30.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: -1.0, y: 0.0, yaw: 0.0}}
  - {name: robot2, namespace: /robot2, start: {x: 1.0, y: 0.0, yaw: 3.1415927}}
goals:
  robot1:
    - {x: 1.0, y: 0.0, final_heading: 0.0}
  robot2:
    - {x: -1.0, y: 0.0, final_heading: 3.1415927}
