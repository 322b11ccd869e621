"""The Aravis camera source against Aravis's own fake GigE Vision camera streaming rendered spinners.

Real: libaravis 0.8 on both sides (GVCP control and GVSP stream over UDP on the
loopback interface, the fake camera's GenICam features), the product's AravisSource.
Emulated: the sensor (spinner_sim's renderer behind the fake camera's fill hook;
see tests/emulated_camera.py). A missing Debian package fails these tests with the
command that installs it.
"""

from __future__ import annotations

import numpy as np
import pytest
from emulated_camera import FakeSpinnerCamera, Scene, SpinnerMotion, require_aravis
from spinner_sim.render import CameraModel, SceneStyle
from spinner_tracker.sources.aravis import AravisSource
from spinner_tracker.sources.settings import CameraSettings

pytestmark = [pytest.mark.integration, pytest.mark.alone]


@pytest.fixture(scope="module", autouse=True)
def aravis_installed() -> None:
    require_aravis()


def two_spinners() -> Scene:
    return Scene(CameraModel(576, 240, 12.0), SceneStyle(seed=3),
                 [SpinnerMotion(position_mm=(-12.0, 0.0), omega_rad_s=0.4),
                  SpinnerMotion(position_mm=(12.0, 0.0), theta0_rad=0.8, omega_rad_s=-0.3)])


def test_settings_are_applied_and_every_frame_arrives_as_rendered_at_the_set_rate():
    asked = CameraSettings(exposure_us=20000.0, gain=2.0, frame_rate_hz=10.0, roi_px=(32, 16, 512, 208))
    with FakeSpinnerCamera(two_spinners(), serial="ARVTEST1") as cam:
        with AravisSource(cam.device, asked) as source:
            frames = [source.read(5.0) for _ in range(20)]
        records = {r.raw_frame_id: r for r in cam.records}
        assert not cam.errors, cam.errors
    applied = source.applied  # the fake holds the frame period in whole microseconds
    assert applied == asked
    assert source.device_info["serial_number"] == "ARVTEST1" and source.device_info["vendor"] == "Aravis"
    assert all(f is not None and f.image.shape == (208, 512) for f in frames), source.error
    for f in frames:  # the camera held what the source set over GVCP, and the pixels crossed GVSP unchanged
        r = records[(f.frame_id - 1) % 65535 + 1]
        assert (r.exposure_us, r.gain, r.roi_px) == (20000, 2, (32, 16, 512, 208))
        expected = cam.frame(r.t_s, r.exposure_us, r.gain, r.frame_index)[16:224, 32:544]
        assert np.array_equal(f.image, expected), f"frame {f.frame_id} differs from the rendered one"
    # device clock, frames after the first (which waits for the stream to start); the median is immune to
    # the fake camera thread's wake-up jitter on a loaded host
    periods = np.diff([f.t_device_s for f in frames[1:]]) / np.diff([f.frame_id for f in frames[1:]])
    assert 1.0 / np.median(periods) == pytest.approx(10.0, rel=0.01)


def test_settings_outside_the_cameras_range_are_refused_before_streaming():
    with FakeSpinnerCamera(two_spinners()) as cam:
        for bad, message in ((CameraSettings(exposure_us=1.0), "exposure_us 1.0 is outside"),
                             (CameraSettings(gain=50.0), "gain 50.0 is outside"),
                             (CameraSettings(roi_px=(100, 0, 512, 240)), "leaves the 576x240 sensor")):
            with pytest.raises(ValueError, match=message):
                AravisSource(cam.device, bad).open()
        assert cam.records == []  # nothing was ever acquired
