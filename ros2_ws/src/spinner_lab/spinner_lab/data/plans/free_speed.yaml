# Appendix B: each spinner's free speed at several accelerations (90 Hz), and the law the simulated rig uses,
# Omega(gamma) = Omega_ref (gamma / gamma_ref)^p (gamma_ref: the run's sim.gamma_ref_g, 1.6 g). Each step waits
# until the speeds are steady and holds one revolution; the plan directory's calibration.yaml has the fit per
# spinner and the exponent p; a run naming a rig (run.rig) gets p and gamma_ref written into that rig's sim
# section. The spinners are far apart, so that each turns at its free speed.
name: free_speed
run:
  mode: sim
  real_time_factor: 5.0
  drive: {frequency_hz: 90.0, gamma_g: 1.6, ramp_g_s: 1.0}
  spinners:
    - {design: main, chirality: 1, position_mm: [-45.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
    - {design: main, chirality: 1, position_mm: [45.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
  sim: {output: model, follow_shaker: true, seed: 1}
  camera: {frame_rate_hz: 30.0}
  record: {topics: all, exclude: ['^/camera/image_raw$']}
defaults:
  measure: free_speed
  frequency_hz: 90.0
  ramp_time_s: 1.0
  hold_revolutions: 1
  speed_window_s: 2.0
  speed_tolerance: 0.002
  settle_timeout_s: 120
steps:                         # clear of the shaker's ceiling at 90 Hz, 1.71 g
  - {label: g1.00, gamma_g: 1.0}
  - {label: g1.15, gamma_g: 1.15}
  - {label: g1.30, gamma_g: 1.3}
  - {label: g1.45, gamma_g: 1.45}
  - {label: g1.60, gamma_g: 1.6}
