# The shadow's prediction error at one measured frame, published on `shadow/error` for every spinners/state
# frame that a prediction (shadow/prediction) covers (spinner_sim.shadow).

# Stamp = the measured frame's stamp; frame_id as there.
std_msgs/Header header
# The measured phi = theta_2 - theta_1 at this frame, rad.
float64 phi_measured_rad
# One entry per prediction covering this frame, oldest first: how long before it was made (lead, s), what it
# predicted (rad) and measured minus predicted, wrapped into [-pi/3, pi/3) (rad).
float64[] lead_s
float64[] phi_predicted_rad
float64[] error_rad
# RMS of the errors over the last `divergence_s` of measured time (rad), and whether it exceeds the tolerance
# over a sustained stretch (the experiment has left the model; diagnostics WARN).
float64 recent_rms_rad
bool diverged
