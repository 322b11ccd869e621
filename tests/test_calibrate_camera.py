"""``spinner-lab calibrate-camera`` on live frames streamed through the real camera path.

Aravis's fake GigE Vision camera streams the renderer's spinners (tests/emulated_camera.py);
the verb opens it with the product's Aravis source, and must recover the renderer's
px/mm to 0.5 % and the anchors to 0.5 px, and record the camera it calibrated.
"""

from __future__ import annotations

import numpy as np
import pytest
from emulated_camera import FakeSpinnerCamera, Scene, SpinnerMotion, require_aravis
from spinner_common.verbs import run_verb
from spinner_lab.calibrate_camera_cli import CalibrateCameraVerb
from spinner_sim.render import CameraModel, SceneStyle
from spinner_tracker.camera_calibration_file import read_calibration_file

pytestmark = [pytest.mark.integration, pytest.mark.alone]

POSITIONS_MM = ((-14.0, 0.0), (14.0, 0.0))


def test_calibration_from_the_camera_recovers_the_renderers_scale_and_anchors(tmp_path, capsys):
    require_aravis()
    camera = CameraModel(576, 240, 11.3, centre_mm=(1.5, -0.8), rotation_rad=0.04)
    scene = Scene(camera, SceneStyle(seed=2), [SpinnerMotion("main", 1, POSITIONS_MM[0], 0.0, 0.05),
                                               SpinnerMotion("phase_drift", -1, POSITIONS_MM[1], 0.9, -0.05)])
    out = tmp_path / "camera_calibration.yaml"
    with FakeSpinnerCamera(scene, serial="CAL0001") as fake:
        code = run_verb(CalibrateCameraVerb, [
            "--source", f"aravis:{fake.device}", "--exposure-us", "10000", "--gain", "0", "--frame-rate-hz", "5",
            "--spinner", "main,+1,-14,0", "--spinner", "phase_drift,-1,14,0", "--frames", "5", "--out", str(out)])
        assert not fake.errors, fake.errors
    printed = capsys.readouterr().out.splitlines()
    assert code == 0 and printed[-1] == str(out), printed
    calibration = read_calibration_file(out)
    assert calibration.ok and calibration.camera["serial_number"] == "CAL0001"
    assert calibration.camera["settings"]["frame_rate_hz"] == pytest.approx(5.0)
    assert calibration.calibration.px_per_mm == pytest.approx(11.3, rel=0.005)
    truth = camera.lab_to_px(np.array(POSITIONS_MM))
    assert np.abs(np.array(calibration.anchors_px) - truth).max() < 0.5
    assert calibration.calibration.rotation_rad == pytest.approx(0.04, abs=0.005) and not calibration.calibration.mirror
    assert (tmp_path / "camera_calibration.png").stat().st_size > 10_000
