"""The tracker's part of a run description -> the tracker node's parameters (ROS-free).

Section owned here: ``tracker`` (optional): ``source`` (a frame source spec, hardware runs
only; the source's own parameters may follow), ``config_file``, ``method``, the image
calibration (``centre_u_px``, ``centre_v_px``, ``rotation_rad``, ``mirror``),
``auto_anchors``, ``queue_depth`` and ``image_transport``. Read from sections of others:
``camera.px_per_mm`` and ``camera.frame_rate_hz`` (the camera), and each spinner's
``position_mm`` (the anchors) and, in simulation, ``theta0_rad`` (the angles at the first
frame). Every value is checked against the ParamSpecs the node declares
(:mod:`spinner_tracker.node_params`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from spinner_common.params import ConfigError, section_values

from spinner_tracker.node_params import PARAMS, node_param_specs, read_tracker_yaml
from spinner_tracker.sources import SourceUnavailable

SECTIONS = ("tracker",)
"""Top-level keys of a run description this package owns."""

RUN_SET = ("px_per_mm", "frame_rate_hz", "anchors_x_mm", "anchors_y_mm", "initial_theta_rad", "frame_id")
"""Node parameters a run sets from other sections (or never changes)."""


def tracker_parameters(run: Mapping[str, Any]) -> dict[str, Any]:
    """The tracker node's parameters for run description ``run``, whose spinners are normalised.

    ``run["spinners"]`` holds every key of each spinner (as ``spinner_lab.run_config`` passes
    it). In simulation every frame is measured (a deep queue); on the rig the newest frames
    are (a short one). Raises ConfigError with every problem found, one line each.
    """
    problems: list[str] = []
    sim = run.get("mode", "sim") == "sim"
    section = run.get("tracker")
    source = section.get("source", "") if isinstance(section, Mapping) else ""
    specs = PARAMS
    if not isinstance(source, str):
        problems.append(f"tracker.source must be a string, got {source!r}")
    elif source and sim:
        problems.append(f"tracker.source = {source!r}: a simulated run's frames come from spinner_sim; "
                        "a frame source is for hardware runs")
    else:
        try:
            specs = node_param_specs(source)
        except (ValueError, SourceUnavailable) as exc:
            problems.append(f"tracker.source: {exc}")
    params: dict[str, Any] = {"image_transport": "raw", "queue_depth": 1000 if sim else 5}
    keys = {s.name: s.name for s in specs if s.name not in RUN_SET}
    own, found = section_values("tracker", section, specs, keys)
    params.update(own)
    problems += found
    if params.get("config_file"):
        try:
            read_tracker_yaml(params["config_file"])
        except ValueError as exc:
            problems.append(f"tracker.{exc}")
    camera = run.get("camera") if isinstance(run.get("camera"), Mapping) else {}
    wanted = ("px_per_mm", "frame_rate_hz") if params.get("source") else ("px_per_mm",)
    shared, found = section_values("camera", {k: camera[k] for k in wanted if k in camera}, specs)
    params.update(shared)
    problems += found
    spinners = run.get("spinners") or []
    if not params.get("auto_anchors"):
        params["anchors_x_mm"] = [float(s["position_mm"][0]) for s in spinners]
        params["anchors_y_mm"] = [float(s["position_mm"][1]) for s in spinners]
    # in simulation the first frame shows theta(0): report absolute angles from it
    params["initial_theta_rad"] = [float(s["theta0_rad"]) for s in spinners] if sim else [0.0]
    if problems:
        raise ConfigError(problems)
    return params
