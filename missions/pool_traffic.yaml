# A pool of sixteen tasks in the middle 4 m x 4 m of the floor for eight robots that start on its
# two sides (four facing east, four facing west): each robot gets at most two tasks, so robots
# cross the middle to their second task while others work or are parked there. Tasks drawn once
# with numpy.random.default_rng(0) (uniform in [-2, 2]^2, at least 0.6 m apart; heading 0) and
# fixed here; seed 0 was the first tried (on the core-only driver, 6 of seeds 0-7 bring two robots
# into contact with traffic off). Benchmark material (fleet/README.md "Traffic"), not a test.
name: pool_traffic
description: Eight robots sharing sixteen tasks in a 4 m x 4 m middle area.
workspace: {x_min: -5.0, x_max: 5.0, y_min: -5.0, y_max: 5.0}
defaults:
  timeout: 90.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: -3.0, y: -1.5, yaw: 0.0}}
  - {name: robot2, namespace: /robot2, start: {x: -3.0, y: -0.5, yaw: 0.0}}
  - {name: robot3, namespace: /robot3, start: {x: -3.0, y: 0.5, yaw: 0.0}}
  - {name: robot4, namespace: /robot4, start: {x: -3.0, y: 1.5, yaw: 0.0}}
  - {name: robot5, namespace: /robot5, start: {x: 3.0, y: -1.5, yaw: 3.1415927}}
  - {name: robot6, namespace: /robot6, start: {x: 3.0, y: -0.5, yaw: 3.1415927}}
  - {name: robot7, namespace: /robot7, start: {x: 3.0, y: 0.5, yaw: 3.1415927}}
  - {name: robot8, namespace: /robot8, start: {x: 3.0, y: 1.5, yaw: 3.1415927}}
tasks:
  - {name: t01, x: 0.55, y: -0.92, final_heading: 0.0}
  - {name: t02, x: -1.84, y: -1.93, final_heading: 0.0}
  - {name: t03, x: 1.25, y: 1.65, final_heading: 0.0}
  - {name: t04, x: 0.43, y: 0.92, final_heading: 0.0}
  - {name: t05, x: 0.17, y: 1.74, final_heading: 0.0}
  - {name: t06, x: 1.26, y: -1.99, final_heading: 0.0}
  - {name: t07, x: 1.45, y: 0.17, final_heading: 0.0}
  - {name: t08, x: -0.8, y: -0.31, final_heading: 0.0}
  - {name: t09, x: 1.99, y: 1.92, final_heading: 0.0}
  - {name: t10, x: -1.46, y: 0.89, final_heading: 0.0}
  - {name: t11, x: 1.74, y: -0.57, final_heading: 0.0}
  - {name: t12, x: -0.43, y: 1.56, final_heading: 0.0}
  - {name: t13, x: 1.15, y: -1.04, final_heading: 0.0}
  - {name: t14, x: -0.66, y: -1.4, final_heading: 0.0}
  - {name: t15, x: -0.81, y: 0.69, final_heading: 0.0}
  - {name: t16, x: -1.2, y: 1.77, final_heading: 0.0}
