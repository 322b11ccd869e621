"""Hardware tracking without ground truth, through the real camera path.

The fake GigE Vision camera streams two spinners of different designs and chirality,
moved by the paper's model from angles nobody tells the tracker (tests/emulated_camera.py). The camera is
calibrated with ``calibrate-camera``; the tracker is then configured exactly as a
hardware run configures its node (run description -> tracker parameters -> TrackerConfig,
with the calibration file) and measures the frames the product's Aravis source reads.
Its angles, measured against each design's CAD outline, must equal the rendered angles
modulo 120 degrees (the outline's symmetry) without a slip, with the identities of the
rig's positions and the chirality of their designs; the emulator's poses are read only
to judge the result.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from emulated_camera import FakeSpinnerCamera, Scene, SpinnerMotion, require_aravis
from spinner_common.verbs import run_verb
from spinner_lab.calibrate_camera_cli import CalibrateCameraVerb
from spinner_lab.run_config import from_dict, load
from spinner_sim.render import CameraModel, SceneStyle
from spinner_tracker.node_params import node_param_specs, tracker_config
from spinner_tracker.quality import Status
from spinner_tracker.sources import open_source
from spinner_tracker.tracker import Tracker

pytestmark = [pytest.mark.integration, pytest.mark.alone]

SPINNERS = [SpinnerMotion("main", 1, (-14.0, 0.0), theta0_rad=1.9, omega_rad_s=0.3),
            SpinnerMotion("phase_drift", -1, (14.0, 0.0), theta0_rad=-2.6, omega_rad_s=-0.25)]
FPS = 5.0


def hardware_tracker_params(calibration_file: str) -> dict:
    """The tracker node's parameters a hardware run with this rig would start it with."""
    from shaker_bridge.drive_map import DEFAULT_SIM_MAP

    raw = load().to_dict()
    raw.update(mode="hardware", shaker={"drive_map_file": str(DEFAULT_SIM_MAP), "calibration_v_per_g": [0.1, -0.1]},
               spinners=[{"design": s.design, "chirality": s.chirality, "position_mm": list(s.position_mm)}
                         for s in SPINNERS],
               tracker={"source": "aravis:127.0.0.1", "calibration_file": calibration_file})
    raw["camera"] = {"frame_rate_hz": FPS}
    return from_dict(raw).tracker_params


def test_the_rig_path_tracks_against_the_outline_with_no_theta0_and_no_slip(tmp_path):
    require_aravis()
    camera = CameraModel(576, 240, 11.7, centre_mm=(-0.7, 0.5), rotation_rad=-0.03)
    scene = Scene(camera, SceneStyle(seed=8), SPINNERS, model={"drive": {"frequency_hz": 90.0, "gamma_g": 1.6}})
    calibration_file = tmp_path / "camera_calibration.yaml"
    with FakeSpinnerCamera(scene, serial="RIG0001") as fake:
        assert run_verb(CalibrateCameraVerb, [
            "--source", f"aravis:{fake.device}", "--frame-rate-hz", str(FPS), "--frames", "3",
            "--spinner", "main,+1,-14,0", "--spinner", "phase_drift,-1,14,0", "--out", str(calibration_file)]) == 0
        params = hardware_tracker_params(str(calibration_file))
        assert params["theta_reference"] == "outline" and "initial_theta_rad" not in params
        specs = node_param_specs(params["source"])
        values = {s.name: params.get(s.name, s.default) for s in specs}
        own = {s.name: values[s.name] for s in specs[len(node_param_specs("")):]}
        rows = []
        with open_source(params["source"], values["frame_rate_hz"], **own) as source:
            tracker = None
            while len(rows) < 30:
                frame = source.read(5.0)
                assert frame is not None, source.error
                tracker = tracker or Tracker(tracker_config(values, set(params), *frame.image.shape[::-1]))
                rows.append((frame.frame_id, tracker.process(frame.image, frame.t_device_s, frame.frame_id)))
        records = {r.raw_frame_id: r for r in fake.records}
        assert not fake.errors, fake.errors
    assert tracker.config.initial_theta_rad is None and tracker.config.calibration.px_per_mm == pytest.approx(
        11.7, rel=0.005)
    assert tracker.chirality() == {1: 1, 2: -1} and tracker.warnings == []
    errors = []
    for frame_id, measurements in rows:
        t_s = records[(frame_id - 1) % 65535 + 1].t_s
        assert [m.status for m in measurements] == [Status.OK, Status.OK]
        errors.append([m.theta_rad - pose.theta_rad for m, pose in
                       zip(measurements, scene.poses_at(t_s), strict=True)])
    errors_deg = np.degrees(np.array(errors))
    wrapped = (errors_deg + 60.0) % 120.0 - 60.0  # the outline fixes the angle modulo its symmetry
    assert np.abs(wrapped).max() < 0.2, wrapped
    assert np.ptp(errors_deg, axis=0).max() < 0.2  # one branch throughout: no slip
    assert all(math.isfinite(m.omega_rad_s) for m in rows[-1][1])
