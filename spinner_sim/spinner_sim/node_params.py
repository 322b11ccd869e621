"""The simulator node's parameters, ROS-free: declared by the node, checked by the run before it starts."""

from __future__ import annotations

import dataclasses
from typing import Any

from spinner_common.params import ParamSpec
from spinner_common.shared_params import FREQUENCY_HZ, GAMMA_G, PX_PER_MM

from .outlines import DESIGNS
from .params import REF_TAU_NU_S, TORQUE_METHODS, Drive, SimParams, Spinner
from .realism import EFFECT_PARAMS, PRESETS, CameraRealism, realism_preset

PARAMS = [
    ParamSpec("output_mode", "camera", "camera: render frames for the tracker; model: publish spinners/state",
              choices=("camera", "model")),
    ParamSpec("designs", ["main", "main"], f"design of each spinner ({', '.join(DESIGNS)})", choices=DESIGNS),
    ParamSpec("chiralities", [1, 1], "chirality of each spinner, +1 or -1", choices=(1, -1)),
    ParamSpec("positions_x_mm", [-14.0, 14.0], "lab x of each centre, mm (right)"),
    ParamSpec("positions_y_mm", [0.0, 0.0], "lab y of each centre, mm (up)"),
    ParamSpec("free_speeds_rad_s", [0.19, 0.19], "free speed of each spinner at gamma_ref_g, rad/s (CCW > 0)",
              -10.0, 10.0),
    ParamSpec("theta0_rad", [0.0, 0.8], "initial angle of each spinner, rad"),
    dataclasses.replace(FREQUENCY_HZ, description="own drive frequency (used until a shaker/state arrives), Hz"),
    dataclasses.replace(GAMMA_G, description="own drive peak acceleration (until a shaker/state arrives), g"),
    ParamSpec("follow_shaker", True, "take frequency and acceleration from shaker/state"),
    ParamSpec("gamma_ref_g", 1.6, "acceleration at which free_speeds_rad_s hold, g", 0.01, 10.0),
    ParamSpec("free_speed_exponent", 2.0, "free speed ~ (gamma/gamma_ref)^exponent (assumption; a rig's measured "
              "law: spinner-lab plan free_speed.yaml)", 0.0, 6.0),
    ParamSpec("tau_nu_s", REF_TAU_NU_S, "viscous time scale, s (Appendix B; a rig's measured one: spinner-lab plan "
              "spin_down.yaml)", 0.01, 100.0),
    ParamSpec("real_time_factor", 1.0, "simulated seconds per wall second", 0.01, 1000.0),
    ParamSpec("publish_clock", False, "publish the simulated time on /clock (for use_sim_time graphs)"),
    ParamSpec("start_delay_s", 0.0, "wall seconds to wait before the simulated clock starts", 0.0, 600.0),
    ParamSpec("wait_for_subscribers", [""], "topics that must each have a subscriber (e.g. the recorder's, the "
              "tracker's) before the simulated clock starts, so that nothing of the run is missed; TOPIC@NODE: a "
              "subscriber of that node name"),
    ParamSpec("wait_timeout_s", 60.0, "start anyway after this long waiting for subscribers, s", 0.0, 3600.0),
    ParamSpec("max_frames_ahead", 0, "camera mode: frames published and not yet measured on spinners/state that "
              "hold the simulated clock (no frame is lost to a slow tracker; 0: never hold)", 0, 1000),
    ParamSpec("pace_timeout_s", 5.0, "wall seconds a held clock waits for a measurement before going on", 0.1, 600.0),
    ParamSpec("recorder_window_s", 0.0, "simulated seconds the clock may run ahead of the last /clock the recorder "
              "has written (recorder/progress): back-pressure, so that a run records every message at any "
              "real-time factor and load; 0: no back-pressure", 0.0, 3600.0),
    ParamSpec("recorder_followers", [""], "FOLLOWER<LEADER topic pairs of one message each (e.g. "
              "/sync/state</spinners/state): the clock also holds while the recorder has written more than "
              "recorder_follower_lag messages of a leader than of its follower (a starved follower loses nothing)"),
    ParamSpec("recorder_follower_lag", 20, "messages a follower may lag its leader in the recording before the "
              "clock holds", 1, 100000),
    ParamSpec("recorder_timeout_s", 10.0, "wall seconds a clock held for the recorder waits for its progress before "
              "going on (counted in diagnostics)", 0.1, 600.0),
    ParamSpec("hold_at_s", 0.0, "simulated time at which the clock stops (a run's end: the run stops its nodes once "
              "everything is recorded); 0: never", 0.0, 1e9),
    ParamSpec("clock_step_s", 0.05, "simulated time between clock messages and model steps, s", 0.001, 1.0),
    ParamSpec("frame_rate_hz", 3.0, "camera frame rate (model mode: state rate), Hz", 0.01, 200.0),
    ParamSpec("width_px", 1280, "rendered frame width, px", 16, 8192),
    ParamSpec("height_px", 1024, "rendered frame height, px", 16, 8192),
    dataclasses.replace(PX_PER_MM, description="rendered camera scale, px/mm"),
    ParamSpec("noise_dn", 5.0, "sensor noise sigma, DN", 0.0, 100.0),
    ParamSpec("blur_px", 1.0, "optical blur sigma, px", 0.0, 20.0),
    ParamSpec("illumination_gradient", 0.25, "fractional brightness change across the frame", 0.0, 1.9),
    ParamSpec("jitter_mm", 0.0, "per-frame centre jitter sigma, mm", 0.0, 1.0),
    ParamSpec("realism", "clean", "camera realism preset: clean (flat, still, evenly lit bath) or lab (the rig as "
              "estimated: the model's strobed waves, shake, flicker, glints); each of its parameters given overrides "
              "the preset's value", choices=tuple(PRESETS)),
    *EFFECT_PARAMS,
    ParamSpec("publish_compressed", False, "also publish camera/image_raw/compressed (lossless PNG)"),
    ParamSpec("publish_raw", True, "publish camera/image_raw"),
    ParamSpec("seed", 1, "seed of the rendered noise and jitter", 0, 2**31 - 1),
    ParamSpec("frame_id", "camera", "frame_id of images, camera_info and states"),
    ParamSpec("method_torques", "direct", "wave torques: direct (point-pair sums) or map (periodic map per pair)",
              choices=TORQUE_METHODS),
]

LIVE_PARAMS = ("real_time_factor", "follow_shaker", "frequency_hz", "gamma_g", "noise_dn", "positions_x_mm",
               "positions_y_mm", "free_speeds_rad_s")
"""Parameters that take effect while running; the others are fixed at start-up."""

SPINNER_LISTS = ("designs", "chiralities", "positions_x_mm", "positions_y_mm", "free_speeds_rad_s", "theta0_rad")
"""The per-spinner parameters: one entry per spinner each."""


def camera_realism(v: dict[str, Any], given: set[str]) -> CameraRealism:
    """The camera's realism: preset ``v["realism"]`` with each effect parameter named in ``given`` (set at start-up)
    taking the value in ``v``."""
    return realism_preset(v["realism"], **{s.name: v[s.name] for s in EFFECT_PARAMS if s.name in given})


def rig_params(v: dict[str, Any]) -> SimParams:
    """SimParams from the node's parameter values (ValueError naming the bad one)."""
    n = len(v["designs"])
    for name in SPINNER_LISTS:
        if len(v[name]) != n:
            raise ValueError(f"{name} has {len(v[name])} entries but designs has {n}")
    spinners = tuple(
        Spinner(position_mm=(v["positions_x_mm"][i], v["positions_y_mm"][i]), design=v["designs"][i],
                chirality=int(v["chiralities"][i]), free_speed_rad_s=v["free_speeds_rad_s"][i],
                theta0_rad=v["theta0_rad"][i])
        for i in range(n)
    )
    return SimParams(spinners=spinners, drive=Drive(frequency_hz=v["frequency_hz"], gamma_g=v["gamma_g"]),
                     tau_nu_s=v["tau_nu_s"])
