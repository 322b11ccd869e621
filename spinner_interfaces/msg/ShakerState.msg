# State of the bath shaker and its acceleration controller, published >= 10 Hz
# by shaker_bridge (hardware DAQ or simulated plant backend alike).

# Controller states (field `state`).
uint8 STATE_IDLE=0
uint8 STATE_RAMPING=1
uint8 STATE_HOLDING=2
uint8 STATE_STOPPING=3
uint8 STATE_FAULT=4

# Measurement time: the end of the accelerometer block this state was estimated from.
std_msgs/Header header
# Controller state, one of STATE_* above.
uint8 state
# Drive frequency now being generated, Hz.
float64 frequency_hz
# Peak acceleration set point being tracked now (follows the ramp), in units of g = 9.81 m/s^2.
float64 gamma_set_g
# Final set point requested by the user (the ramp's target), g.
float64 gamma_target_g
# Measured peak bath acceleration: fundamental of the phasor mean of both calibrated sensors, g.
float64 gamma_meas_g
# Safety ceiling in force at this frequency (min of user ceiling and Faraday margin table), g.
float64 gamma_ceiling_g
# Per-sensor fundamental amplitude, g (one entry per accelerometer channel).
float64[] sensor_gamma_g
# Per-sensor fundamental phase relative to the drive, rad.
float64[] sensor_phase_rad
# Per-sensor total harmonic distortion (harmonics 2..5 over the fundamental), dimensionless.
float64[] sensor_thd
# Sensor disagreement (rocking) |p1 - p2| / |p1 + p2|, dimensionless (0 with one sensor).
float64 rocking
# Amplitude of the f/2 component (Faraday-onset indicator) in the sensor mean, g.
float64 faraday_subharmonic_g
# Drive amplitude sent to the amplifier, in the backend's unit (see drive_unit).
float64 drive_amplitude
# Unit of drive_amplitude, e.g. "V" for a DAQ, "fs" for full scale.
string drive_unit
# True when the estimate of this block is trusted (enough cycles, no clipping, sensors alive).
bool measurement_valid
# Active fault code ("" when none), e.g. "accel_loss", "adc_clip", "ceiling_exceeded".
string fault
# Human-readable reason of the fault or of the last refused command.
string fault_reason
# Active warnings (non-latching), e.g. "drive_saturation", "sensor_disagreement".
string[] warnings
# Backend in use: "sim", "nidaqmx", ...
string backend
