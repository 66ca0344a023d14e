# Transmission error along the line of action (SI).
std_msgs/Header header
# Dynamic transmission error delta_d of the loaded flank, m (coast driving: the coast
# flank's, in the drive flank's sign).
float64 dynamic
# Loaded static transmission error e_L, m.
float64 loaded_static
# delta_d - e_L, m.
float64 relative
