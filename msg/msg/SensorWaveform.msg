# A block of consecutive samples of one virtual NVH sensor's signal (an accelerometer
# or a microphone on the housing, params `sensors.*`) at sample_rate, SI.
# header.stamp is the time of the first sample: the time of the bearing forces it comes
# from (the filter's fixed delay is taken out of the stamps); sample k is at
# stamp + k / sample_rate, on the same sample grid as DynamicsWaveform.
std_msgs/Header header
# The sensor's name (params: sensors.names).
string name
# Unit of samples: "m/s^2" (accelerometer) or "Pa" (microphone).
string unit
# Samples per second, Hz.
float64 sample_rate
# Index of the first sample on DynamicsWaveform's sample grid (blocks are contiguous:
# the next block's first_index is this one's plus the number of samples).
uint64 first_index
# The sensor's reading (after its sensitivity, noise floor and ADC), in unit.
float64[] samples
