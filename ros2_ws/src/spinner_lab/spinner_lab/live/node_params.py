"""Declared parameters of the live-view nodes (ROS-free), one range per parameter."""

from __future__ import annotations

import math

from spinner_common.params import ParamSpec

from spinner_lab.live.sync_monitor import SyncThresholds
from spinner_lab.live.view_spec import HOST, PORT

_DEFAULT = SyncThresholds()

SYNC_MONITOR_PARAMS = [
    ParamSpec("spinner_ids", [0], "the pair's spinner ids [id_1, id_2], phi = theta_2 - theta_1 "
              "([0]: the two lowest ids of the first frame)"),
    ParamSpec("mode_tolerance_rad", _DEFAULT.mode_tolerance_rad,
              "a locked pair within this of 0 (pi/3) is in-phase (anti-phase), rad", 1e-6, math.pi / 6.0),
    ParamSpec("death_fraction", _DEFAULT.death_fraction,
              "amplitude death below this fraction of the pair's highest mean speed", 1e-6, 1.0),
    ParamSpec("death_window_s", _DEFAULT.death_window_s, "window of the mean speed of the death test, s",
              1e-3, 3600.0),
    ParamSpec("tail_fraction", _DEFAULT.tail_fraction, "part of the record the drift test and slope use",
              1e-3, 1.0),
    ParamSpec("window_samples", 0, "fixed trailing-mean window, samples (0: one revolution, as analyze)",
              0, 1_000_000),
    ParamSpec("free_speed_rad_s", 0.0, "the spinners' free speed, rad/s (sets the window of a stopped pair; "
              "0: the analysis' nominal 0.19)", 0.0, 100.0),
]

BRIDGE_PARAMS = [
    HOST,
    PORT,
    ParamSpec("exclude", ["^/camera/image_raw$", "^/camera/image_raw/compressed$"],
              "topics (regular expressions on the absolute name) not offered as such; the camera is offered "
              "as JPEG on camera/view/compressed instead"),
    ParamSpec("camera_topic", "camera/image_raw", "mono8 image topic to offer as JPEG with the tracker's overlay"),
    ParamSpec("jpeg_quality", 80, "JPEG quality of the camera view", 10, 100),
    ParamSpec("px_per_mm", 12.0, "camera scale, px/mm (to draw the detections)", 0.01, 1000.0),
    ParamSpec("spinner_radius_mm", 10.0, "radius of the outline drawn around each spinner, mm", 0.1, 100.0),
    ParamSpec("nice", 10, "scheduling niceness added to this process, so that under load the recorder and "
              "the measuring nodes come first", 0, 19, read_only=True),
    ParamSpec("max_rate_hz", 30.0, "most messages per wall second forwarded per topic (faster topics such as "
              "clock and shaker/state are thinned for the view, never for the recording)", 1.0, 10000.0),
    ParamSpec("discovery_period_s", 1.0, "how often new topics are looked for, s", 0.1, 60.0),
]
