# The state of one spinner at one instant: measured by spinner_tracker, or the
# model's value from spinner_sim (ground truth or model-only output).

# Status values (field `status`).
uint8 STATUS_OK=0
# Measured, but with reduced confidence (glare, partial occlusion, low contrast).
uint8 STATUS_DEGRADED=1
# Not measured in this frame; theta/omega are a prediction from the last good state.
uint8 STATUS_COASTING=2
# Not found; theta/omega are the last known values and must not be trusted.
uint8 STATUS_LOST=3
# Found again after COASTING or LOST; see unwrap_reset for the angle's continuity.
uint8 STATUS_REACQUIRED=4

# Stable spinner id for the whole run (numbered left to right, then top to bottom, from 1).
uint32 id
# Centre of the spinner in the lab frame seen from above (x right, y up), mm; z unused (0).
geometry_msgs/Point position_mm
# Unwrapped rotation angle, counter-clockwise seen from above, rad (0 at the first frame by default).
float64 theta_rad
# Angular speed d(theta)/dt, counter-clockwise positive, rad/s.
float64 omega_rad_s
# Confidence of this measurement in [0, 1] (1 for the model's ground truth).
float32 quality
# One of STATUS_* above.
uint8 status
# True when the unwrapping could not be continued (gap too long): theta restarts a new branch here.
bool unwrap_reset
# Spinner design name, e.g. "main", "phase_lock", "phase_drift" ("" if unknown).
string design
# Chirality: +1 or -1 (0 if unknown).
int8 chirality
