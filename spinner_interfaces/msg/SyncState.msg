# Synchronisation state of one spinner pair, published per frame on `sync/state` by the
# sync monitor (spinner_lab sync_monitor). At every frame it holds what the offline
# analysis (`spinner-lab analyze`) reports of the record received so far: the same
# one-revolution trailing mean, folding and classification (spinner_common.phase).

# Modes (field `mode`); `mode_name` holds the analysis' name of the mode.
# Too few samples yet (fewer than 4 usable frames holding both spinners).
uint8 MODE_UNKNOWN=0
# Locked, folded mean phase within the tolerance of 0 (mod 2 pi/3).
uint8 MODE_IN_PHASE=1
# Locked, folded mean phase within the tolerance of pi/3.
uint8 MODE_ANTI_PHASE=2
# Locked between in-phase and anti-phase.
uint8 MODE_INTERMEDIATE=3
# The mean phase changes by more than pi/3 over the analysed tail.
uint8 MODE_DRIFT=4
# Amplitude death: the pair's mean speed fell below the death fraction of its highest.
uint8 MODE_DEATH=5

# Stamp = the stamp of the spinners/state frame this was computed from; frame_id as there.
std_msgs/Header header
# Spinner ids of the pair; phi = theta(spinner_id_2) - theta(spinner_id_1).
uint32 spinner_id_1
uint32 spinner_id_2
# Phase difference at this frame, unwrapped (unwrap resets stitched modulo 2 pi/3), rad.
float64 phi_rad
# One-revolution trailing mean of phi (window `window_samples`), rad.
float64 phi_mean_rad
# Standard deviation of phi over the same window, rad.
float64 phi_std_rad
# phi_mean_rad folded into [0, pi/3] (three-fold symmetry and exchange): 0 in-phase, pi/3 anti-phase, rad.
float64 phi_mean_folded_rad
# The classification's mean phase, as `analyze` reports it: the folded mean, the folded phi in
# amplitude death, NaN in drift (rad).
float64 mean_phase_rad
# Mean |speed| of the pair over the last revolution (the analysed tail in amplitude death), rad/s.
float64 mean_speed_rad_s
# Least-squares d(phi)/dt over the analysed tail of the record, rad/s.
float64 drift_rate_rad_s
# Samples in the one-revolution window, and the speed whose revolution it spans (rad/s).
uint32 window_samples
float64 revolution_speed_rad_s
# Usable frames in the record so far, and its duration (s).
uint32 sample_count
float64 duration_s
# One of MODE_* above, and its name ("unknown", "in-phase", "anti-phase", "intermediate",
# "drift", "amplitude-death").
uint8 mode
string mode_name
# Stamp of the first frame of the current mode (the mode has held since then).
builtin_interfaces/Time mode_since

# The three-fold Kuramoto order parameter R = |mean_j exp(3 i theta_j)| over every spinner id seen
# so far (spinner_lab.analysis.network): at the last frame that held all of them usable (NaN before),
# its mean over all such frames (summary.yaml's `order_parameter` at the end), and how many
# spinners it spans.
float64 order_parameter
float64 order_parameter_mean
uint32 order_parameter_spinners
