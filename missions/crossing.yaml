# Two robots whose straight paths cross at the origin at the same moment (both 2 m from it, same
# speed). With traffic management (the default) the second robot waits until the first has passed;
# with `traffic: off` they meet in the middle. Measured in fleet/README.md "Traffic".
name: crossing
description: Two paths crossing at one point, reached at the same time.
defaults:
  timeout: 60.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: 0.0, y: -2.0, yaw: 1.5707963}}
  - {name: robot2, namespace: /robot2, start: {x: -2.0, y: 0.0, yaw: 0.0}}
goals:
  robot1:
    - {x: 0.0, y: 2.0, final_heading: 1.5707963}
  robot2:
    - {x: 2.0, y: 0.0, final_heading: 0.0}
