# One stop of a fleet task: a GP2 goal in the odom frame.
float64 x              # goal x (m)
float64 y              # goal y (m)
float64 final_heading  # heading to reach at the stop (rad)
float64 goal_tolerance # position tolerance (m); 0 = the server's default
float64 yaw_tolerance  # heading tolerance (rad); 0 = the server's default
