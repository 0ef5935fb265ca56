# The GP2 mission: one ROSbot in the root namespace drives the 5 m triangle of the course world,
# strictly one goal after another, headings pointing outward. `fleet run missions/gp2.yaml`.
name: gp2
description: GP2 triangle for one robot in the root namespace (the graded course mission).
defaults:
  timeout: 120.0          # s of ROS (sim) time per goal
  on_failure: abort_robot # like the GP2 client: after a failure nothing more is sent
robots:
  - name: rosbot
    namespace: ""         # root namespace: /cmd_vel, /odometry/filtered, /navigate_to_goal
    start: {x: 0.0, y: 0.0, yaw: 0.0}
goals:
  rosbot:
    - {x: 5.0, y: 0.0, final_heading: 0.0}
    - {x: -2.5, y: 4.330127, final_heading: 2.0943951}
    - {x: -2.5, y: -4.330127, final_heading: -2.0943951}
