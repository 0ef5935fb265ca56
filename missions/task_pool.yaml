# A pool of unassigned tasks: the dispatcher gives each robot at most ceil(6/3) = 2 tasks and
# minimises the total travel exactly (dynamic programming; see fleet/fleet/core/allocation.py).
# `fleet allocate missions/task_pool.yaml` prints the allocation without moving anything.
name: task_pool
description: Six inspection points shared by three robots.
defaults:
  timeout: 90.0
  on_failure: continue
robots:
  - {name: robot1, namespace: /robot1, start: {x: 0.0, y: 0.0, yaw: 0.0}}
  - {name: robot2, namespace: /robot2, start: {x: 0.0, y: 2.0, yaw: 0.0}}
  - {name: robot3, namespace: /robot3, start: {x: 0.0, y: -2.0, yaw: 0.0}}
tasks:
  - {name: dock_a, x: 3.0, y: 0.5, final_heading: 0.0}
  - {name: dock_b, x: 4.0, y: 2.5, final_heading: 1.5707963}
  - {name: shelf_1, x: -2.0, y: 2.0, final_heading: 3.1415927}
  - {name: shelf_2, x: -3.0, y: -1.5, final_heading: 3.1415927}
  - {name: gate, x: 2.0, y: -3.0, final_heading: -1.5707963}
  - {name: charger, x: -1.0, y: -3.5, final_heading: -1.5707963}
