# A block of consecutive samples of the dynamic response at sample_rate (SI).
# header.stamp is the time of the first sample; sample k is at stamp + k / sample_rate.
std_msgs/Header header
# Samples per second, Hz.
float64 sample_rate
# Index of the first sample since the node started (blocks are contiguous: the next
# block's first_index is this one's plus the number of samples).
uint64 first_index
# Dynamic mesh force, N.
float64[] mesh_force
# Dynamic transmission error, m.
float64[] dynamic_te
# Pinion bearing force in the pinion frame, N.
float64[] pinion_bearing_force_x
float64[] pinion_bearing_force_y
float64[] pinion_bearing_force_z
# Gear bearing force in the gear frame, N.
float64[] gear_bearing_force_x
float64[] gear_bearing_force_y
float64[] gear_bearing_force_z
# Contact state per sample (MeshForce constants).
uint8[] contact
