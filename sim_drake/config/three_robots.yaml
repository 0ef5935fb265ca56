# Three ROSbots side by side, each in its own namespace (/robot1/cmd_vel, ...).
robots:
  - name: robot1
    namespace: /robot1
    start: {x: 0.0, y: 0.0, yaw: 0.0}
  - name: robot2
    namespace: /robot2
    start: {x: 0.0, y: 2.0, yaw: 0.0}
  - name: robot3
    namespace: /robot3
    start: {x: 0.0, y: -2.0, yaw: 0.0}
