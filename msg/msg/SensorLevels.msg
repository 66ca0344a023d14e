# Levels of one virtual NVH sensor over its last whole order-tracking window (an
# integer number of pinion revolutions, params sensors.<name>.orders.window_revolutions),
# published on the tick in which a window completes. SI.
# header.stamp is the time of the window's last sample.
std_msgs/Header header
# The sensor's name (params: sensors.names).
string name
# Unit of the RMS values: "m/s^2" (accelerometer) or "Pa" (microphone).
string unit
# RMS of the reading over the window, unit.
float64 rms
# RMS of the A-weighted reading (IEC 61672-1), unit; NaN for a sensor without
# A-weighting (params sensors.<name>.a_weighting: by default microphones only).
float64 a_weighted_rms
# Level of the A-weighted reading if the sensor is A-weighted (by default microphones:
# dB(A)), else of the reading; dB re 20 uPa (microphones) or 1 um/s^2 (accelerometers,
# ISO 1683).
float64 level_db
# Window length, s, and samples in it.
float64 window_duration
uint64 window_samples
# Samples of the window at which the ADC clipped.
uint64 clipped_samples
# The tracked orders, equal-length: order in pinion shaft orders and in mesh orders
# (shaft order / pinion teeth), the order's frequency at the window's mean speed (Hz),
# the RMS of its sinusoid (amplitude / sqrt 2, unit) and its phase against the pinion
# shaft angle at the window's start (rad, cosine convention).
float64[] shaft_order
float64[] mesh_order
float64[] order_frequency
float64[] order_rms
float64[] order_phase
