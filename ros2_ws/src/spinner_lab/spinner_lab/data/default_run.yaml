# The shipped default run of `spinner-lab run` (and `make run`): the whole simulated
# lab on the paper's reference case (Fig. 2 / 5a): two co-chiral "main" spinners
# 28 mm apart, 90 Hz, 1.6 g, theta(0) = (0, 0.8) rad, six revolutions at the free
# speed 0.19 rad/s (6 * 2 pi / 0.19 = 198.4 s of simulated time), faster than real time.
name: reference
mode: sim                      # sim | hardware
duration_s: 198.4              # simulated (or, on hardware, wall) seconds of the hold
settle_s: 0.0                  # extra seconds before duration_s starts counting (shaker ramp)
real_time_factor: 5.0          # simulated seconds per wall second (sim mode only)
drive:
  frequency_hz: 90.0
  gamma_g: 1.6
  ramp_g_s: 0.2                # set-point ramp rate, g/s
spinners:
  - {design: main, chirality: 1, position_mm: [-14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.0}
  - {design: main, chirality: 1, position_mm: [14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: 0.8}
sim:
  output: camera               # camera (render frames, tracker measures) | model (publish states)
  follow_shaker: true
  seed: 1
camera:
  width_px: 576
  height_px: 240
  px_per_mm: 12.0
  frame_rate_hz: 3.0
  noise_dn: 5.0
  blur_px: 1.0
  realism: lab                 # clean | lab: the model's strobed waves, shake, flicker, glints; any of its
                               # parameters (spinner_sim/realism.py EFFECT_PARAMS) may follow, e.g. glint_dn: 30.0
  compressed: png              # also publish camera/image_raw/compressed (lossless PNG)
# Optional: shaker: {backend: sim, ceiling_g: 3.0, ...} (shaker_bridge/node_params.py) and
# tracker: {method: profile, config_file: tracker.yaml, ...} (spinner_tracker/node_params.py).
record:
  topics: all                  # all | list of topic names
  exclude: ['^/camera/image_raw$']  # regular expressions; the lossless PNG copy is recorded instead
ros:
  domain_id: auto              # auto: a free private ROS domain (sim default) | 0..232
  discovery_range: localhost   # localhost | subnet | off | system_default
view:                          # live Foxglove view of the run (`spinner-lab run --view` turns it on)
  enabled: false
  host: 127.0.0.1              # loopback: the WebSocket server has no authentication
  port: 8765
