# A contact between two robots' body footprints has started (published once per contact, when the
# footprints first overlap; a new message only after they have separated again).
# Footprint: the ROSbot body box 0.197 x 0.150 m, centred on the robot's pose, turned by its yaw.

# Simulation time of the physics tick at which the overlap was first seen.
builtin_interfaces/Time stamp
# Names of the two robots (as in the robots file), robot_a before robot_b in the file's order.
string robot_a
string robot_b
# Contact point in the world frame (m; z = 0): the midpoint of the overlap along the contact normal.
geometry_msgs/Point position
# Penetration depth (m, >= 0): the smallest translation that separates the footprints.
float64 penetration
