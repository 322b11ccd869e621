# Fig. 3b: a frequency sweep 70-100 Hz at fixed peak bath displacement a = gamma / omega^2 = 0.049 mm
# (gamma follows f^2: 0.97 g at 70 Hz, 1.97 g at 100 Hz), one pair of co-chiral "main" spinners
# d = 28 mm apart. On the simulated rig every step starts from phi = pi/6 (sim/reset); on the rig
# (mode: hardware) the pair simply carries on from the step before.
name: fig3b
run:                           # the run description the plan starts once (spinner-lab run's layout)
  mode: sim
  real_time_factor: 40.0       # simulated seconds per wall second
  drive: {frequency_hz: 70.0, gamma_g: 0.97, ramp_g_s: 1.0}
  spinners:
    - {design: main, chirality: 1, position_mm: [-14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
    - {design: main, chirality: 1, position_mm: [14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.5236}
  sim: {output: model, follow_shaker: true, seed: 1}
  record: {topics: all, exclude: ['^/camera/image_raw$']}
defaults:
  displacement_mm: 0.049
  initial_phase_rad: 0.5235987755982988   # pi/6
  hold_revolutions: 6
  settle_tolerance_rad: 0.02
  settle_timeout_s: 1200
suspenders: {shaker_fault: true, spinner_lost: true, resume_after_s: 2.0, abort_after_s: 300.0}
steps:
  - {frequency_hz: 70.0}
  - {frequency_hz: 75.0}
  - {frequency_hz: 80.0}
  - {frequency_hz: 85.0}
  - {frequency_hz: 90.0}
  - {frequency_hz: 95.0}
  - {frequency_hz: 100.0}
