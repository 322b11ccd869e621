"""The camera's preflight items against Aravis's fake GigE Vision camera (tests/emulated_camera.py).

Calibrated on one camera, every item passes; the same calibration on another camera that
is out of focus and overexposed, looks at a shifted bath through another ROI and is checked later than the
age limit fails exactly the items that say so.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import replace

import pytest
from emulated_camera import FakeSpinnerCamera, Scene, SpinnerMotion, require_aravis
from spinner_common.verbs import run_verb
from spinner_lab.calibrate_camera_cli import CalibrateCameraVerb
from spinner_sim.render import CameraModel, SceneStyle
from spinner_tracker.camera_calibration_file import read_calibration_file
from spinner_tracker.preflight import CAMERA_ITEMS, camera_preflight

pytestmark = [pytest.mark.integration, pytest.mark.alone]

CAMERA = CameraModel(576, 240, 11.7, centre_mm=(0.4, -0.3), rotation_rad=0.02)
SPINNERS = [SpinnerMotion("main", 1, (-14.0, 0.0), 0.2, 0.1), SpinnerMotion("main", 1, (14.0, 0.0), 0.9, -0.1)]


def test_the_camera_items_pass_on_the_calibrated_camera_and_fail_for_what_changed(tmp_path):
    require_aravis()
    calibration = tmp_path / "camera_calibration.yaml"
    with FakeSpinnerCamera(Scene(CAMERA, SceneStyle(seed=1), SPINNERS), serial="CHK0001") as fake:
        assert run_verb(CalibrateCameraVerb, [
            "--source", f"aravis:{fake.device}", "--frame-rate-hz", "5", "--frames", "3", "--spinner", "main,+1,-14,0",
            "--spinner", "main,+1,14,0", "--out", str(calibration)]) == 0
        rows = camera_preflight(f"aravis:{fake.device}", {}, 5.0, 2, str(calibration), 30.0)
    assert [r.item for r in rows] == list(CAMERA_ITEMS)
    assert all(r.ok for r in rows), [r for r in rows if not r.ok]
    assert rows[0].device["serial_number"] == "CHK0001" and rows[0].device["simulated"] is True
    assert "emulated" in rows[0].value

    moved = replace(CAMERA, centre_mm=(CAMERA.centre_mm[0] + 1.0, CAMERA.centre_mm[1]))
    later = read_calibration_file(calibration).created_utc + dt.timedelta(days=3)
    with FakeSpinnerCamera(Scene(moved, SceneStyle(seed=1, blur_px=4.0), SPINNERS), serial="CHK0002") as fake:
        rows = camera_preflight(f"aravis:{fake.device}", {"roi_px": [0, 0, 560, 240], "exposure_us": 11500.0}, 5.0,
                                2, str(calibration), 2.0, now=later)
    failed = {r.item: r.why for r in rows if not r.ok}
    assert list(failed) == ["camera focus and exposure", "spinners at their anchors",
                            "camera calibration fits this camera", "camera calibration age"], failed
    assert "refocus" in failed["camera focus and exposure"]
    assert "clipped: lower exposure or gain" in failed["camera focus and exposure"]  # 1.15 times the exposure
    assert "'CHK0001' there, 'CHK0002' here" in failed["camera calibration fits this camera"]
    assert "ROI [0, 0, 576, 240] there, [0, 0, 560, 240] here" in failed["camera calibration fits this camera"]
