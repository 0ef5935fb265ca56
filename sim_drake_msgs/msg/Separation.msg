# Minimum clearance between any two robots' body footprints, published every report period.
# Clearance: the gap between two footprints (m); <= 0 while they touch or overlap (then minus the
# penetration depth). Exact for robots whose centres are within 0.30 m (2 x half diagonal + 0.05 m),
# a lower bound (centre distance - 0.248 m) for pairs farther apart (sim_drake/contact.py). With
# fewer than two robots the clearance fields are +inf and the robot names empty.

# Simulation time at which the message is published.
builtin_interfaces/Time stamp
# Minimum clearance over the physics ticks since the previous Separation message, and its pair.
float64 min_clearance
string robot_a
string robot_b
# Minimum clearance since the simulation started, and its pair.
float64 overall_min_clearance
string overall_robot_a
string overall_robot_b
# Number of contacts started since the simulation started.
uint32 collisions
