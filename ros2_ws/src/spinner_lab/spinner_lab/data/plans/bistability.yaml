# Fig. 2d: 16 trials of the reference case (90 Hz, 1.6 g, d = 28 mm) from spread initial phases.
# Simulation: each trial starts from phi(0) = initial_phase_rad (sim/reset). Rig (mode: hardware):
# each trial stops the drive, waits until the spinners have stopped and restarts (from_rest), so the
# initial phase is whatever the bath leaves. The results' mean phases show the two branches.
name: bistability
run:
  mode: sim
  real_time_factor: 40.0
  drive: {frequency_hz: 90.0, gamma_g: 1.6, ramp_g_s: 1.0}
  spinners:
    - {design: main, chirality: 1, position_mm: [-14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
    - {design: main, chirality: 1, position_mm: [14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
  sim: {output: model, follow_shaker: true, seed: 1}
defaults:
  frequency_hz: 90.0
  gamma_g: 1.6
  from_rest: true
  hold_revolutions: 6
  settle_tolerance_rad: 0.02
  settle_timeout_s: 600
steps:
  - {label: trial01, initial_phase_rad: 0.0}
  - {label: trial02, initial_phase_rad: 0.13962634}
  - {label: trial03, initial_phase_rad: 0.27925268}
  - {label: trial04, initial_phase_rad: 0.41887902}
  - {label: trial05, initial_phase_rad: 0.55850536}
  - {label: trial06, initial_phase_rad: 0.6981317}
  - {label: trial07, initial_phase_rad: 0.83775804}
  - {label: trial08, initial_phase_rad: 0.97738438}
  - {label: trial09, initial_phase_rad: 1.11701072}
  - {label: trial10, initial_phase_rad: 1.25663706}
  - {label: trial11, initial_phase_rad: 1.3962634}
  - {label: trial12, initial_phase_rad: 1.53588974}
  - {label: trial13, initial_phase_rad: 1.67551608}
  - {label: trial14, initial_phase_rad: 1.81514242}
  - {label: trial15, initial_phase_rad: 1.95476876}
  - {label: trial16, initial_phase_rad: 2.0943951}
