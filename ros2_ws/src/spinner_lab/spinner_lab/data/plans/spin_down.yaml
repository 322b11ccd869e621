# Appendix B: the viscous time scale tau_nu from spin-downs. Each trial drives the pair at 90 Hz, at a
# different gamma_g each (0.9-1.6 g, clear of the shaker's ceiling of 1.71 g at 90 Hz), so from a different
# initial speed Omega0; waits until the speeds are steady, cuts the drive (the shaker's quick stop, 0.02 s:
# much faster than tau_nu ~ 0.5 s, unlike a set-point ramp), tracks the decay at 30 fps for decay_s and fits
# Omega(t) = Omega0 exp(-t/tau_nu) per spinner. The plan directory's calibration.yaml pools tau_nu over the
# trials and spinners (mean +/- standard deviation); a plan whose run names a rig (run.rig) writes it into
# that rig's sim section, which simulated runs of the rig then use.
name: spin_down
run:
  mode: sim
  real_time_factor: 5.0
  drive: {frequency_hz: 90.0, gamma_g: 1.6, ramp_g_s: 1.0}
  spinners:                    # far apart: no wave coupling to speak of (free_speed.yaml shares this run)
    - {design: main, chirality: 1, position_mm: [-45.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
    - {design: main, chirality: 1, position_mm: [45.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
  sim: {output: model, follow_shaker: true, seed: 1}
  camera: {frame_rate_hz: 30.0}  # >= 30 fps: 3 fps sees one frame of the decay
  record: {topics: all, exclude: ['^/camera/image_raw$']}
defaults:
  measure: spin_down
  frequency_hz: 90.0
  ramp_time_s: 1.0
  speed_window_s: 1.0
  speed_tolerance: 0.002
  settle_timeout_s: 60
  decay_s: 3.0
steps:
  - {label: trial1, gamma_g: 0.9}
  - {label: trial2, gamma_g: 1.0}
  - {label: trial3, gamma_g: 1.1}
  - {label: trial4, gamma_g: 1.2}
  - {label: trial5, gamma_g: 1.3}
  - {label: trial6, gamma_g: 1.4}
  - {label: trial7, gamma_g: 1.5}
  - {label: trial8, gamma_g: 1.6}
