# All spinners of one camera frame (or one model sample), published per frame on
# `spinners/state` (tracker, or spinner_sim in model mode) and `sim/ground_truth`.

# Stamp = exposure time of the frame measured (the rendered frame's stamp in simulation),
# frame_id = the camera frame id.
std_msgs/Header header
# Camera frame sequence number (from the source; gaps mean dropped frames).
uint64 frame_index
# Where this came from: "tracker", "sim_model", "sim_ground_truth", "replay".
string source
# One entry per spinner, ordered by id.
SpinnerState[] spinners
