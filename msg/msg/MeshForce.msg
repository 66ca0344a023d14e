# Dynamic mesh force of the hypoid gear pair along the line of action (SI).
uint8 DRIVE_SIDE=0
uint8 SEPARATED=1
uint8 BACK_SIDE=2

std_msgs/Header header
# Dynamic mesh force along the line of action, N (drive side positive).
float64 force
# Equivalent static normal load W0 = T1 / Lambda_y1 at this instant, N (NLTV: follows the
# mesh phase; coast driving: the coast flank's, negative along the drive line of action).
float64 static_force
# Instantaneous averaged mesh stiffness km of the drive flank, N/m.
float64 stiffness
# Contact state: DRIVE_SIDE, SEPARATED or BACK_SIDE.
uint8 contact
# Mesh frequency, Hz.
float64 mesh_frequency
# Pinion speed, rad/s.
float64 pinion_speed
# Pinion torque, N*m.
float64 pinion_torque
