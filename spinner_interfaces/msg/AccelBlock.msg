# One block of raw accelerometer samples (and the drive that produced them), all
# on one DAQ sample clock, published by shaker_bridge (blocks of about 0.1 s).

# Time of the FIRST sample of the block.
std_msgs/Header header
# Sample rate of every channel, Hz.
float64 sample_rate_hz
# Index of the first sample since the acquisition started (detects gaps).
uint64 first_sample_index
# Number of channels in `samples_g`.
uint32 channel_count
# Channel names, e.g. ["accel_0", "accel_1"].
string[] channel_names
# Calibrated accelerations, g, interleaved by sample: [s0c0, s0c1, s1c0, s1c1, ...].
float32[] samples_g
# Drive output samples in the backend's unit, one per sample (same clock); empty when the backend does not report them.
float32[] drive
# Drive frequency while this block was generated, Hz.
float64 frequency_hz
# True if any ADC sample of the block reached the converter's limits.
bool clipped
