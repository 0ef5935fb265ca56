# Eight robots on a circle of radius 2 m, each driving to the next one's place (counter-clockwise):
# every goal is a start another robot stands on until it leaves, so with traffic management the
# robots form a cycle of waits that one side-step breaks (`fleet validate` warns, truly, that each
# goal is another robot's start). With `traffic: off` they all drive at once along the chords.
name: ring8
description: A ring of eight robots rotating one place.
defaults:
  timeout: 90.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: 2.0000, y: 0.0000, yaw: 1.9635}}
  - {name: robot2, namespace: /robot2, start: {x: 1.4142, y: 1.4142, yaw: 2.7489}}
  - {name: robot3, namespace: /robot3, start: {x: 0.0000, y: 2.0000, yaw: -2.7489}}
  - {name: robot4, namespace: /robot4, start: {x: -1.4142, y: 1.4142, yaw: -1.9635}}
  - {name: robot5, namespace: /robot5, start: {x: -2.0000, y: 0.0000, yaw: -1.1781}}
  - {name: robot6, namespace: /robot6, start: {x: -1.4142, y: -1.4142, yaw: -0.3927}}
  - {name: robot7, namespace: /robot7, start: {x: -0.0000, y: -2.0000, yaw: 0.3927}}
  - {name: robot8, namespace: /robot8, start: {x: 1.4142, y: -1.4142, yaw: 1.1781}}
goals:
  robot1:
    - {x: 1.4142, y: 1.4142, final_heading: 1.9635}
  robot2:
    - {x: 0.0000, y: 2.0000, final_heading: 2.7489}
  robot3:
    - {x: -1.4142, y: 1.4142, final_heading: -2.7489}
  robot4:
    - {x: -2.0000, y: 0.0000, final_heading: -1.9635}
  robot5:
    - {x: -1.4142, y: -1.4142, final_heading: -1.1781}
  robot6:
    - {x: -0.0000, y: -2.0000, final_heading: -0.3927}
  robot7:
    - {x: 1.4142, y: -1.4142, final_heading: 0.3927}
  robot8:
    - {x: 2.0000, y: 0.0000, final_heading: 1.1781}
