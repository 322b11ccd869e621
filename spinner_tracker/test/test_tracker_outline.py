"""Start-up check against a configured outline file (written here from spinner_sim's CAD outline)."""

import math

import numpy as np
import pytest
from spinner_sim.outlines import load_outline
from spinner_sim.render import SpinnerPose
from spinner_tracker.config import TrackerConfig
from spinner_tracker.outline import load_outline_csv
from spinner_tracker.tracker import Tracker
from tracker_scenes import make_renderer


@pytest.fixture
def outline_csv(tmp_path):
    path = tmp_path / "main.csv"
    np.savetxt(path, load_outline("main", 1), delimiter=",", header="x_mm,y_mm", comments="")
    return str(path)


def first_frame(tracker, chirality, theta_rad, mirror=False):
    renderer = make_renderer(width_px=320, height_px=320, mirror=mirror, seed=4)
    return tracker.process(renderer.render([SpinnerPose("main", chirality, (0.0, 0.0), theta_rad)], 0), 0.0, 0)


@pytest.mark.parametrize("chirality", [1, -1])
def test_the_outline_gives_chirality_and_the_absolute_angle(outline_csv, chirality):
    cal = {"centre_px": [159.5, 159.5]}
    tracker = Tracker(TrackerConfig.from_dict({"outline_path": outline_csv, "theta_reference": "outline",
                                               "calibration": cal}))
    (m,) = first_frame(tracker, chirality, 0.5)
    check = tracker.spinners[0].outline_check
    assert check.chirality == chirality and max(check.match, check.match_mirrored) > 0.99
    assert m.theta_rad == pytest.approx(0.5, abs=math.radians(0.1))


def test_an_uncalibrated_mirrored_camera_matches_the_mirrored_outline(outline_csv):
    tracker = Tracker(TrackerConfig(outline_path=outline_csv, expected_chirality=(1,)))
    first_frame(tracker, 1, 0.2, mirror=True)
    assert tracker.chirality() == {1: -1} and "mirrored" in tracker.warnings[0]


def test_a_bad_outline_file_is_a_clear_error(tmp_path):
    (tmp_path / "bad.csv").write_text("x_mm,y_mm\n1,2\n")
    with pytest.raises(ValueError, match="outline_path"):
        load_outline_csv(tmp_path / "bad.csv")
    with pytest.raises(ValueError, match="theta_reference"):
        TrackerConfig(theta_reference="outline")
