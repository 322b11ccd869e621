"""Camera calibration on rendered frames: scale, anchors, lab frame, chirality, focus and exposure verdicts."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest
from spinner_sim.outlines import load_outline
from spinner_sim.realism import CameraRealism
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose
from spinner_tracker.camera_calibration import SpinnerSpec, calibrate
from spinner_tracker.camera_calibration_file import (
    calibration_document,
    read_calibration_file,
    write_calibration_file,
)
from spinner_tracker.sources.settings import CameraSettings

POSITIONS_MM = ((-14.0, 0.0), (14.0, 0.0))


def frames_of(camera: CameraModel, designs=(("main", 1), ("main", 1)), count: int = 3, **style) -> list[np.ndarray]:
    renderer = FrameRenderer(camera, SceneStyle(seed=4, **style))
    return [renderer.render([SpinnerPose(d, c, p, 0.4 * i + k) for k, ((d, c), p) in
                             enumerate(zip(designs, POSITIONS_MM, strict=True))], i) for i in range(count)]


def specs(designs=(("main", 1), ("main", 1))) -> list[SpinnerSpec]:
    return [SpinnerSpec(d, c, p, load_outline(d, 1)) for (d, c), p in zip(designs, POSITIONS_MM, strict=True)]


@pytest.mark.parametrize("mirror", [False, True])
def test_scale_anchors_and_lab_frame_are_recovered(mirror):
    camera = CameraModel(576, 240, 11.3, centre_mm=(1.5, -0.8), rotation_rad=0.04, mirror=mirror)
    designs = (("main", 1), ("phase_drift", -1))
    result = calibrate(frames_of(camera, designs), specs(designs))
    cal = result.calibration
    assert cal.px_per_mm == pytest.approx(11.3, rel=0.005)
    truth = camera.lab_to_px(np.array(POSITIONS_MM))
    assert np.abs(np.array([s.anchor_px for s in result.spinners]) - truth).max() < 0.5
    assert cal.mirror == mirror and cal.rotation_rad == pytest.approx(0.04, abs=0.005)
    assert np.allclose(cal.centre_px, camera.lab_to_px((0.0, 0.0)), atol=0.5)
    assert [s.chirality_observed for s in result.spinners] == [1, -1]
    assert all(abs(s.edge_blur_px - 1.0) < 0.2 for s in result.spinners)  # the renderer's blur_px
    assert result.ok, [c for c in result.checks if not c.ok]


def test_blur_glare_darkness_and_a_wrong_spinner_fail_their_checks():
    camera = CameraModel(576, 240, 12.0)
    failed = {}
    for name, frames, rig in (
            ("defocused", frames_of(camera, blur_px=4.0, count=1), specs()),
            ("over-exposed", frames_of(camera, gain=1.6, count=1), specs()),
            ("dark", frames_of(camera, gain=0.25, count=1), specs()),
            ("upside down", frames_of(camera, (("main", 1), ("main", -1)), count=1), specs())):
        failed[name] = [c.item for c in calibrate(frames, rig).checks if not c.ok]
    assert failed == {"defocused": ["spinner 1 focus", "spinner 2 focus"],
                      "over-exposed": ["spinner 1 exposure", "spinner 2 exposure"],
                      "dark": ["spinner 1 exposure", "spinner 2 exposure"],
                      "upside down": ["spinner 2 chirality"]}


def test_the_calibration_file_reads_back(tmp_path):
    camera = CameraModel(576, 240, 12.0)
    result = calibrate(frames_of(camera, count=1), specs())
    created = dt.datetime(2026, 1, 2, 3, 4, 5, tzinfo=dt.UTC)
    doc = calibration_document(result, "aravis:cam", {"serial_number": "S1"}, CameraSettings(exposure_us=5000.0),
                               1, "c.png", created)
    write_calibration_file(tmp_path / "c.yaml", doc)
    back = read_calibration_file(tmp_path / "c.yaml")
    assert back.calibration == result.calibration and back.ok and back.failed == ()
    assert back.anchors_px == tuple(s.anchor_px for s in result.spinners) and back.anchors_mm == POSITIONS_MM
    assert back.camera["serial_number"] == "S1" and back.camera["settings"] == {"exposure_us": 5000.0}
    assert back.age_s(created + dt.timedelta(days=2)) == 2 * 86400
    (tmp_path / "bad.yaml").write_text("kind: something else\n")
    with pytest.raises(ValueError, match="not a 'spinner-lab camera calibration' file"):
        read_calibration_file(tmp_path / "bad.yaml")


@pytest.mark.parametrize("mirror", [False, True])
def test_the_lamps_direction_is_read_from_the_glints_in_the_lab_frame(mirror):
    camera = CameraModel(576, 400, 12.0, rotation_rad=0.3, mirror=mirror)
    renderer = FrameRenderer(camera, SceneStyle(seed=4), CameraRealism(glint_dn=60.0, lamp_azimuth_deg=-50.0))
    frames = [renderer.render([SpinnerPose("main", 1, p, 0.4 * i + k) for k, p in enumerate(POSITIONS_MM)], i)
              for i in range(3)]
    lamp = calibrate(frames, specs()).calibration.lamp_azimuth_rad
    assert lamp is not None and math.degrees(lamp) == pytest.approx(-50.0, abs=4.0)
    assert calibrate(frames_of(camera, count=1), specs()).calibration.lamp_azimuth_rad is None  # no glints
