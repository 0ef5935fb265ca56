# The GP2 world: one ROSbot in the root namespace (/cmd_vel, /odometry/filtered) at the origin.
robots:
  - name: rosbot
    namespace: ""
    start: {x: 0.0, y: 0.0, yaw: 0.0}
