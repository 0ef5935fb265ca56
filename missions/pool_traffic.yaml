# A pool of twelve tasks in the middle of the floor for six robots that start on its two sides
# (three facing east, three facing west): the allocation gives each robot at most two tasks, and
# the robots' legs cross the middle while the others work there. Tasks drawn once with
# numpy.random.default_rng(11) (uniform in [-3, 3]^2, at least 0.8 m apart) and fixed here.
name: pool_traffic
description: Six robots sharing twelve tasks in a 6 m x 6 m middle area.
workspace: {x_min: -5.0, x_max: 5.0, y_min: -5.0, y_max: 5.0}
defaults:
  timeout: 120.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: -4.5, y: -2.0, yaw: 0.0}}
  - {name: robot2, namespace: /robot2, start: {x: -4.5, y: 0.0, yaw: 0.0}}
  - {name: robot3, namespace: /robot3, start: {x: -4.5, y: 2.0, yaw: 0.0}}
  - {name: robot4, namespace: /robot4, start: {x: 4.5, y: -2.0, yaw: 3.1415927}}
  - {name: robot5, namespace: /robot5, start: {x: 4.5, y: 0.0, yaw: 3.1415927}}
  - {name: robot6, namespace: /robot6, start: {x: 4.5, y: 2.0, yaw: 3.1415927}}
tasks:
  - {name: t01, x: -2.23, y: -0.0, final_heading: -0.207}
  - {name: t02, x: 0.61, y: -2.83, final_heading: -1.4}
  - {name: t03, x: -2.11, y: 2.57, final_heading: -2.619}
  - {name: t04, x: -2.58, y: -2.22, final_heading: 2.488}
  - {name: t05, x: 2.69, y: 0.73, final_heading: -0.44}
  - {name: t06, x: -0.79, y: 0.07, final_heading: -2.214}
  - {name: t07, x: 0.98, y: -1.35, final_heading: 1.089}
  - {name: t08, x: -2.17, y: 1.73, final_heading: -1.871}
  - {name: t09, x: 1.02, y: 0.07, final_heading: 2.522}
  - {name: t10, x: 1.9, y: 0.29, final_heading: -1.777}
  - {name: t11, x: 2.89, y: -1.77, final_heading: -2.934}
  - {name: t12, x: 2.2, y: -2.23, final_heading: -1.88}
