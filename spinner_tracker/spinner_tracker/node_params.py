"""The tracker node's parameters and their merge with a tracker YAML, ROS-free.

Declared by the node, checked by the run before it starts. A frame source adds its own
parameters (``FrameSource.PARAMS``; :func:`node_param_specs`). Precedence, per setting:
a parameter given at start-up, else the tracker YAML (``config_file``), else the
parameter's default (:func:`tracker_config`). A camera calibration file
(``calibration_file``) stands in for the YAML's calibration section.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Set
from pathlib import Path
from typing import Any

import yaml
from spinner_common.params import ParamSpec
from spinner_common.shared_params import PX_PER_MM

from spinner_tracker.angle import METHODS
from spinner_tracker.camera_calibration_file import read_calibration_file
from spinner_tracker.config import TrackerConfig
from spinner_tracker.sources import source_class

PARAMS = [
    ParamSpec("source", "", "frame source instead of the image topic: an image folder, a video file, "
              "genicam:PRODUCER.cti[#DEVICE], genicam:sim, aravis[:DEVICE] or NAME[:TARGET] of any source "
              "registered in the entry-point group spinner_lab.frame_sources ('' = subscribe camera/image_raw)"),
    ParamSpec("image_transport", "raw", "topic input: raw (camera/image_raw) or png (camera/image_raw/compressed)",
              choices=("raw", "png")),
    ParamSpec("frame_rate_hz", 3.0, "frame rate assumed for file sources without timestamps, Hz", 0.01, 1000.0),
    ParamSpec("config_file", "", "tracker YAML (see spinner_tracker.config); parameters given override it"),
    dataclasses.replace(PX_PER_MM, description="camera scale, px/mm (calibration)"),
    ParamSpec("centre_u_px", -1.0, "image column seeing the lab origin (< 0: the image centre)", -1.0, 1e5),
    ParamSpec("centre_v_px", -1.0, "image row seeing the lab origin (< 0: the image centre)", -1.0, 1e5),
    ParamSpec("rotation_rad", 0.0, "on-screen rotation of the lab axes, rad (CCW)", -7.0, 7.0),
    ParamSpec("mirror", False, "the camera image is mirrored left-right"),
    ParamSpec("lamp_known", False, "the lamp's direction is known (lamp_azimuth_deg; calibrate-camera measures it); "
              "false: learnt from the spinners' glints as the run goes"),
    ParamSpec("lamp_azimuth_deg", 0.0, "the lamp's direction seen from the bath, degrees CCW from the lab's x axis "
              "(used with lamp_known)", -360.0, 360.0),
    ParamSpec("anchors_x_mm", [0.0], "lab x of each spinner anchor (magnet), mm; ids follow this order"),
    ParamSpec("anchors_y_mm", [0.0], "lab y of each spinner anchor, mm"),
    ParamSpec("auto_anchors", False, "ignore anchors_*: number the blobs of the first frame left to right"),
    ParamSpec("initial_theta_rad", [0.0], "theta reported at the first frame per id, rad (reference angles)"),
    ParamSpec("method", "profile", f"angle refinement: {', '.join(METHODS)}", choices=tuple(METHODS)),
    ParamSpec("frame_id", "camera", "frame_id of published frames (source input)"),
    ParamSpec("calibration_file", "", "camera calibration file (spinner-lab calibrate-camera): px/mm, the lab "
              "frame's centre, rotation and mirror; replaces the tracker YAML's calibration, parameters given "
              "override it"),
    ParamSpec("theta_reference", "first_frame", "first_frame: theta = initial_theta_rad at the first frame; outline: "
              "the body angle against the design's CAD outline, modulo 120 deg (needs outline_paths; the rig)",
              choices=("first_frame", "outline")),
    ParamSpec("outline_paths", [""], "per spinner id, the outline CSV (x_mm, y_mm) of its design: the chirality "
              "check and the outline reference"),
    ParamSpec("expected_chirality", [0], "per spinner id, its design's chirality (+1, -1; 0: not checked)", -1, 1),
    ParamSpec("queue_depth", 5, "image subscription depth: small on a live rig (newest frames), large for "
              "simulation and replay (every frame measured)", 1, 10000),
]

CALIBRATION_PARAMS = ("px_per_mm", "centre_u_px", "centre_v_px", "rotation_rad", "mirror")


def node_param_specs(source: str) -> list[ParamSpec]:
    """The node's parameters with frame source ``source`` ('' = the image topic): PARAMS, then the source's own."""
    own = list(source_class(source)[0].PARAMS) if source else []
    clash = {s.name for s in own} & {s.name for s in PARAMS}
    if clash:
        raise ValueError(f"frame source {source!r} declares parameter(s) the node has: {sorted(clash)}")
    return [*PARAMS, *own]


def read_tracker_yaml(path: str | Path) -> dict[str, Any]:
    """The mapping of a tracker YAML (not yet validated); ValueError if unreadable."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"config_file {path}: {exc}") from None
    if data is not None and not isinstance(data, dict):
        raise ValueError(f"config_file {path}: the top level must be a mapping")
    return data or {}


def tracker_config(v: dict[str, Any], given: Set[str], width_px: int, height_px: int) -> TrackerConfig:
    """The TrackerConfig from the node's parameter values ``v`` and the tracker YAML.

    ``given`` names the parameters set at start-up: those override the YAML; a setting the
    YAML holds keeps the YAML's value; any other takes the parameter's value (default).
    """
    raw = read_tracker_yaml(v["config_file"]) if v["config_file"] else {}
    if v["calibration_file"]:
        cal_file = read_calibration_file(v["calibration_file"]).calibration
        raw = {**raw, "calibration": {f.name: getattr(cal_file, f.name) for f in dataclasses.fields(cal_file)}}
    base = TrackerConfig.from_dict(raw)
    yaml_cal = raw.get("calibration") or {}

    def param_wins(param: str, yaml_key: str) -> bool:
        return param in given or yaml_key not in yaml_cal

    cal: dict[str, Any] = {}
    if param_wins("px_per_mm", "px_per_mm"):
        cal["px_per_mm"] = v["px_per_mm"]
    u, w = base.calibration.centre_px if "centre_px" in yaml_cal else ((width_px - 1) / 2.0, (height_px - 1) / 2.0)
    if "centre_u_px" in given or "centre_px" not in yaml_cal:
        u = v["centre_u_px"] if v["centre_u_px"] >= 0 else (width_px - 1) / 2.0
    if "centre_v_px" in given or "centre_px" not in yaml_cal:
        w = v["centre_v_px"] if v["centre_v_px"] >= 0 else (height_px - 1) / 2.0
    cal["centre_px"] = (u, w)
    if param_wins("rotation_rad", "rotation_rad"):
        cal["rotation_rad"] = v["rotation_rad"]
    if param_wins("mirror", "mirror"):
        cal["mirror"] = v["mirror"]
    if "lamp_known" in given or "lamp_azimuth_rad" not in yaml_cal:
        cal["lamp_azimuth_rad"] = math.radians(v["lamp_azimuth_deg"]) if v["lamp_known"] else None
    changes: dict[str, Any] = {"calibration": dataclasses.replace(base.calibration, **cal)}
    if "method" in given or "method" not in raw:
        changes["method"] = v["method"]
    yaml_anchors = raw.get("anchors_mm") is not None or raw.get("anchors_px") is not None
    anchors_given = bool({"anchors_x_mm", "anchors_y_mm"} & given)
    if not v["auto_anchors"] and (anchors_given or not yaml_anchors):
        xs, ys = v["anchors_x_mm"], v["anchors_y_mm"]
        if len(xs) != len(ys):
            raise ValueError(f"anchors_x_mm has {len(xs)} entries but anchors_y_mm has {len(ys)}")
        changes["anchors_mm"] = tuple(zip(xs, ys, strict=True))
        changes["anchors_px"] = None
    if "initial_theta_rad" in given or ("initial_theta_rad" not in raw and any(v["initial_theta_rad"])):
        changes["initial_theta_rad"] = tuple(v["initial_theta_rad"])
    if "theta_reference" in given or "theta_reference" not in raw:
        changes["theta_reference"] = v["theta_reference"]
    paths = tuple(p for p in v["outline_paths"] if p)
    if paths and ("outline_paths" in given or "outline_paths" not in raw):
        changes["outline_paths"] = paths
    if any(v["expected_chirality"]) and ("expected_chirality" in given or "expected_chirality" not in raw):
        changes["expected_chirality"] = tuple(c or None for c in v["expected_chirality"])
    return dataclasses.replace(base, **changes)
