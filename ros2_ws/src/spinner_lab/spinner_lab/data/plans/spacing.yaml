# Fig. 3a-c: a spacing sweep at f = 90 Hz, gamma = 1.6 g: d = 27-33 mm (the magnets' range, 1 mm steps),
# three trials per spacing. Simulation: the spinners are moved to each d automatically and each trial starts
# from phi(0) = initial_phase_rad (0, pi/6, pi/3: both branches where the pair is bistable). Rig (mode:
# hardware): at each new d the plan asks the operator to move the magnets and waits for Enter; each trial
# stops the drive and waits for the spinners to stop first (from_rest), so the bath sets the initial phase.
# The plan directory's phase_vs_d.png is Fig. 3c: each trial's mean phase +/- its standard deviation vs d/lambda.
name: spacing
run:
  mode: sim
  real_time_factor: 40.0
  drive: {frequency_hz: 90.0, gamma_g: 1.6, ramp_g_s: 1.0}
  spinners:
    - {design: main, chirality: 1, position_mm: [-14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
    - {design: main, chirality: 1, position_mm: [14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
  sim: {output: model, follow_shaker: true, seed: 1}
  record: {topics: all, exclude: ['^/camera/image_raw$']}
defaults:
  frequency_hz: 90.0
  gamma_g: 1.6
  from_rest: true
  hold_revolutions: 6
  settle_tolerance_rad: 0.02
  settle_timeout_s: 1200
steps:
  - {label: d27_1, d_mm: 27.0, initial_phase_rad: 0.0000000000}
  - {label: d27_2, d_mm: 27.0, initial_phase_rad: 0.5235987756}
  - {label: d27_3, d_mm: 27.0, initial_phase_rad: 1.0471975512}
  - {label: d28_1, d_mm: 28.0, initial_phase_rad: 0.0000000000}
  - {label: d28_2, d_mm: 28.0, initial_phase_rad: 0.5235987756}
  - {label: d28_3, d_mm: 28.0, initial_phase_rad: 1.0471975512}
  - {label: d29_1, d_mm: 29.0, initial_phase_rad: 0.0000000000}
  - {label: d29_2, d_mm: 29.0, initial_phase_rad: 0.5235987756}
  - {label: d29_3, d_mm: 29.0, initial_phase_rad: 1.0471975512}
  - {label: d30_1, d_mm: 30.0, initial_phase_rad: 0.0000000000}
  - {label: d30_2, d_mm: 30.0, initial_phase_rad: 0.5235987756}
  - {label: d30_3, d_mm: 30.0, initial_phase_rad: 1.0471975512}
  - {label: d31_1, d_mm: 31.0, initial_phase_rad: 0.0000000000}
  - {label: d31_2, d_mm: 31.0, initial_phase_rad: 0.5235987756}
  - {label: d31_3, d_mm: 31.0, initial_phase_rad: 1.0471975512}
  - {label: d32_1, d_mm: 32.0, initial_phase_rad: 0.0000000000}
  - {label: d32_2, d_mm: 32.0, initial_phase_rad: 0.5235987756}
  - {label: d32_3, d_mm: 32.0, initial_phase_rad: 1.0471975512}
  - {label: d33_1, d_mm: 33.0, initial_phase_rad: 0.0000000000}
  - {label: d33_2, d_mm: 33.0, initial_phase_rad: 0.5235987756}
  - {label: d33_3, d_mm: 33.0, initial_phase_rad: 1.0471975512}
