"""The tracker's part of a run description -> the tracker node's parameters (ROS-free).

Section owned here: ``tracker`` (optional): ``source`` (a frame source spec, hardware runs
only; the source's own parameters may follow, e.g. a camera's ``exposure_us``, ``gain``,
``roi_px``), ``config_file``, ``calibration_file`` (``spinner-lab calibrate-camera``; its
px/mm replaces ``camera.px_per_mm``), ``method``, the image calibration (``centre_u_px``,
``centre_v_px``, ``rotation_rad``, ``mirror``), ``theta_reference``, ``auto_anchors``,
``queue_depth`` and ``image_transport``. Read from sections of others:
``camera.px_per_mm`` and ``camera.frame_rate_hz`` (the camera), and each spinner's
``position_mm`` (the anchors) and, in simulation, ``theta0_rad`` (the angles at the first
frame). On hardware nothing gives theta(0): angles are measured against the designs'
outlines (``theta_reference: outline``) and each spinner's chirality is checked against
its design (``expected_chirality``). The lamp's direction (``lamp_known``,
``lamp_azimuth_deg``) is the calibration's on the rig; in simulation
``spinner_lab.run_config`` gives the rendered lamp's. Every value is checked against the
ParamSpecs the node declares (:mod:`spinner_tracker.node_params`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from spinner_common.params import ConfigError, section_values

from spinner_tracker.camera_calibration_file import read_calibration_file
from spinner_tracker.node_params import PARAMS, node_param_specs, read_tracker_yaml
from spinner_tracker.sources import SourceUnavailable

SECTIONS = ("tracker",)
PX_PER_MM_AGREEMENT = 0.005
"""Relative difference above which a run's camera.px_per_mm contradicts its calibration file."""
"""Top-level keys of a run description this package owns."""

RUN_SET = ("px_per_mm", "frame_rate_hz", "anchors_x_mm", "anchors_y_mm", "initial_theta_rad", "frame_id",
           "outline_paths", "expected_chirality")
"""Node parameters a run sets from other sections (or never changes)."""


def _calibration_file_problems(path: str, px_per_mm: Any) -> list[str]:
    """Why the camera calibration file cannot be used ([] if it can); a camera.px_per_mm must agree with it."""
    try:
        scale = read_calibration_file(path).calibration.px_per_mm
    except ValueError as exc:
        return [f"tracker.calibration_file: {exc}"]
    if isinstance(px_per_mm, int | float) and abs(px_per_mm / scale - 1.0) > PX_PER_MM_AGREEMENT:
        return [f"camera.px_per_mm = {px_per_mm} disagrees with {scale:.4f} of tracker.calibration_file {path}: "
                "remove camera.px_per_mm (the file's holds) or recalibrate"]
    return []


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
    if params.get("calibration_file"):
        problems += _calibration_file_problems(params["calibration_file"], camera.get("px_per_mm"))
        wanted = tuple(k for k in wanted if k != "px_per_mm")  # the calibration file's scale
    shared, found = section_values("camera", {k: camera[k] for k in wanted if k in camera}, specs)
    params.update(shared)
    problems += found
    spinners = run.get("spinners") or []
    if not params.get("auto_anchors"):
        params["anchors_x_mm"] = [float(s["position_mm"][0]) for s in spinners]
        params["anchors_y_mm"] = [float(s["position_mm"][1]) for s in spinners]
    # in simulation the first frame shows theta(0): report absolute angles from it; on the rig nobody knows
    # theta(0): angles are measured against the designs' outlines (run_config adds their outline_paths)
    if sim:
        params["initial_theta_rad"] = [float(s["theta0_rad"]) for s in spinners]
    else:
        params.setdefault("theta_reference", "outline")
        params["expected_chirality"] = [int(s["chirality"]) for s in spinners]
    if problems:
        raise ConfigError(problems)
    return params
