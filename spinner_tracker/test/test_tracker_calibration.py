import math

import numpy as np
import pytest
from spinner_tracker.calibration import Calibration


def test_unmirrored_camera_follows_the_shared_image_convention():
    cal = Calibration(px_per_mm=10.0, centre_px=(100.0, 50.0), centre_mm=(1.0, 2.0))
    assert cal.mm_to_px(2.0, 2.0) == pytest.approx((110.0, 50.0))  # x right
    assert cal.mm_to_px(1.0, 3.0) == pytest.approx((100.0, 40.0))  # y up = v down
    assert cal.image_to_lab_angle(0.3) == 0.3


@pytest.mark.parametrize("mirror", [False, True])
def test_px_and_mm_round_trip_with_rotation(mirror):
    cal = Calibration(px_per_mm=11.0, centre_px=(640.0, 512.0), centre_mm=(-3.0, 4.0),
                      rotation_rad=0.7, mirror=mirror)
    u, v = cal.mm_to_px(5.0, -2.0)
    assert cal.px_to_mm(u, v) == pytest.approx((5.0, -2.0))


def test_mirror_reverses_the_sense_of_rotation():
    assert Calibration(mirror=True).image_to_lab_angle(0.25) == -0.25


def test_rotation_turns_lab_directions_counter_clockwise_on_screen():
    cal = Calibration(px_per_mm=1.0, centre_px=(0.0, 0.0), rotation_rad=math.pi / 2)
    assert cal.mm_to_px(1.0, 0.0) == pytest.approx((0.0, -1.0), abs=1e-12)  # lab +x shows as screen up


def test_calibration_agrees_with_the_simulated_camera():
    from spinner_sim.render import CameraModel

    camera = CameraModel(px_per_mm=11.0, centre_mm=(2.0, -1.0), rotation_rad=0.4, mirror=True)
    cal = Calibration(px_per_mm=11.0, centre_px=camera.image_centre_px, centre_mm=(2.0, -1.0),
                      rotation_rad=0.4, mirror=True)
    assert cal.mm_to_px(7.0, 3.0) == pytest.approx(tuple(camera.lab_to_px((7.0, 3.0))))


def test_bad_scale_and_unknown_keys_are_rejected_by_name():
    with pytest.raises(ValueError, match="px_per_mm"):
        Calibration(px_per_mm=0.0)
    with pytest.raises(ValueError, match="unknown"):
        Calibration.from_dict({"px_per_m": 3})


@pytest.mark.parametrize("mirror", [False, True])
def test_a_lab_direction_points_on_screen_where_the_pixels_say(mirror):
    cal = Calibration(px_per_mm=1.0, centre_px=(0.0, 0.0), rotation_rad=0.7, mirror=mirror)
    azimuth = 2.5
    u, v = cal.mm_to_px(math.cos(azimuth), math.sin(azimuth))
    on_screen = cal.lab_to_image_direction(azimuth)
    assert (math.cos(on_screen), math.sin(on_screen)) == pytest.approx((u, -v))  # CCW on screen: (u, -v)
    assert cal.image_to_lab_direction(on_screen) == pytest.approx(azimuth)


def test_a_calibrated_lamp_is_known_from_the_first_frame_and_takes_no_votes():
    from spinner_tracker.config import TrackerConfig
    from spinner_tracker.tracker import Tracker

    cal = Calibration(rotation_rad=0.2, mirror=True, lamp_azimuth_rad=0.6)
    assert Calibration.from_dict({"lamp_azimuth_rad": 0.6, "rotation_rad": 0.2, "mirror": True}) == cal
    lamp = Tracker(TrackerConfig(calibration=cal)).lamp
    assert lamp.azimuth_rad == pytest.approx(math.pi - 0.8) and not lamp.wants_votes
    lamp.update(np.full(50, 2.0), np.full(50, 100.0))  # glints elsewhere do not move a calibrated lamp
    assert lamp.azimuth_rad == pytest.approx(math.pi - 0.8)
    assert Tracker().lamp.azimuth_rad is None and Tracker().lamp.wants_votes  # not calibrated: learnt
