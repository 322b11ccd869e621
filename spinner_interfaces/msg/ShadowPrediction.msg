# A prediction of the shadow simulation (spinner_sim shadow_node), published on `shadow/prediction` once per
# revolution: the model started at the state measured in the spinners/state frame stamped `header.stamp`,
# with the free speeds fitted from the run so far, the drive held at its last measured value, integrated
# `horizon_s` ahead (spinner_sim.shadow).

# Stamp = the stamp of the measured frame the prediction starts from; frame_id as there.
std_msgs/Header header
# How far ahead it reaches, s.
float64 horizon_s
# The predicted instants, seconds after header.stamp: the tracker's frame times k / frame_rate_hz, k = 1..K.
float64[] t_offset_s
# Predicted phi = theta_2 - theta_1 at those instants, rad (unwrapped, continuing the measured phi).
float64[] phi_rad
# The free speeds the prediction used (per spinner, at the drive below), rad/s, and whether they were fitted
# from the run so far (false: the calibrated ones).
float64[] free_speeds_rad_s
bool fitted
# The drive it assumed: frequency (Hz) and peak acceleration (g).
float64 frequency_hz
float64 gamma_g
# The predicted record classified as `analyze` classifies a record: mode name ("in-phase", "anti-phase",
# "intermediate", "drift", "amplitude-death") and folded mean phase (rad, NaN for drift).
string mode_name
float64 mean_phase_rad
# Seconds from header.stamp until phi stays within pi/12 of the mode's phase (0: already; NaN: not within the
# horizon, or drift).
float64 time_to_lock_s
# CPU time the prediction took, s.
float64 cpu_s
