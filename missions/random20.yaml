# Twenty robots on a 2 m grid, one random goal each in the 10 m x 10 m workspace. The goals and
# headings were drawn once with numpy.random.default_rng(10) (goals uniform in [-4.5, 4.5]^2,
# rejected when closer than 0.6 m to another goal or to any start; headings and start yaws uniform
# in [-pi, pi)) and are fixed here. Benchmark material (fleet/README.md "Traffic"), not a test.
name: random20
description: Twenty robots, one seeded random goal each, in a 10 m x 10 m area.
workspace: {x_min: -5.0, x_max: 5.0, y_min: -5.0, y_max: 5.0}
defaults:
  timeout: 180.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: -4.0, y: -3.0, yaw: -1.398}}
  - {name: robot2, namespace: /robot2, start: {x: -2.0, y: -3.0, yaw: -0.267}}
  - {name: robot3, namespace: /robot3, start: {x: 0.0, y: -3.0, yaw: 1.099}}
  - {name: robot4, namespace: /robot4, start: {x: 2.0, y: -3.0, yaw: 1.155}}
  - {name: robot5, namespace: /robot5, start: {x: 4.0, y: -3.0, yaw: 0.148}}
  - {name: robot6, namespace: /robot6, start: {x: -4.0, y: -1.0, yaw: -0.224}}
  - {name: robot7, namespace: /robot7, start: {x: -2.0, y: -1.0, yaw: 0.054}}
  - {name: robot8, namespace: /robot8, start: {x: 0.0, y: -1.0, yaw: -1.102}}
  - {name: robot9, namespace: /robot9, start: {x: 2.0, y: -1.0, yaw: -2.057}}
  - {name: robot10, namespace: /robot10, start: {x: 4.0, y: -1.0, yaw: -1.261}}
  - {name: robot11, namespace: /robot11, start: {x: -4.0, y: 1.0, yaw: 0.933}}
  - {name: robot12, namespace: /robot12, start: {x: -2.0, y: 1.0, yaw: -2.735}}
  - {name: robot13, namespace: /robot13, start: {x: 0.0, y: 1.0, yaw: 0.84}}
  - {name: robot14, namespace: /robot14, start: {x: 2.0, y: 1.0, yaw: -1.389}}
  - {name: robot15, namespace: /robot15, start: {x: 4.0, y: 1.0, yaw: -1.973}}
  - {name: robot16, namespace: /robot16, start: {x: -4.0, y: 3.0, yaw: -0.069}}
  - {name: robot17, namespace: /robot17, start: {x: -2.0, y: 3.0, yaw: -0.919}}
  - {name: robot18, namespace: /robot18, start: {x: 0.0, y: 3.0, yaw: -2.537}}
  - {name: robot19, namespace: /robot19, start: {x: 2.0, y: 3.0, yaw: 1.317}}
  - {name: robot20, namespace: /robot20, start: {x: 4.0, y: 3.0, yaw: 1.832}}
goals:
  robot1:
    - {x: 2.96, y: -3.16, final_heading: -2.863}
  robot2:
    - {x: -0.67, y: 4.11, final_heading: 0.791}
  robot3:
    - {x: 2.93, y: -1.46, final_heading: -1.572}
  robot4:
    - {x: 0.68, y: 2.28, final_heading: -0.457}
  robot5:
    - {x: 2.94, y: 3.9, final_heading: 1.825}
  robot6:
    - {x: -3.2, y: 2.21, final_heading: 0.199}
  robot7:
    - {x: -3.25, y: 3.66, final_heading: -3.06}
  robot8:
    - {x: -1.74, y: 4.23, final_heading: -3.017}
  robot9:
    - {x: 0.16, y: -1.6, final_heading: -0.689}
  robot10:
    - {x: -1.5, y: 1.61, final_heading: 2.484}
  robot11:
    - {x: -3.11, y: -2.25, final_heading: -1.687}
  robot12:
    - {x: 3.33, y: 0.9, final_heading: -0.35}
  robot13:
    - {x: 3.04, y: 2.48, final_heading: -2.236}
  robot14:
    - {x: 0.67, y: -1.14, final_heading: 1.946}
  robot15:
    - {x: 1.2, y: -3.47, final_heading: -0.74}
  robot16:
    - {x: -2.4, y: 2.41, final_heading: -0.899}
  robot17:
    - {x: -0.39, y: 2.15, final_heading: -1.528}
  robot18:
    - {x: 0.71, y: -0.44, final_heading: 2.11}
  robot19:
    - {x: 3.44, y: -0.69, final_heading: -0.399}
  robot20:
    - {x: -2.76, y: -1.5, final_heading: -2.829}
