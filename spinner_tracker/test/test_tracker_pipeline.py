"""The per-frame pipeline on rendered frames, including the robustness cases of the issue."""

import math

import numpy as np
import pytest
from spinner_sim.render import Occluder
from spinner_tracker.config import TrackerConfig
from spinner_tracker.quality import Status
from spinner_tracker.tracker import Tracker
from tracker_scenes import CENTRES_MM, make_renderer, two_spinners

TRUSTED = (Status.OK, Status.REACQUIRED)


def run(tracker, renderer, times_s, omega=(0.25, -0.4), start=0):
    rows = []
    for i, t in enumerate(times_s):
        frame = renderer.render(two_spinners(omega[0] * t, omega[1] * t), start + i)
        rows.append(tracker.process(frame, float(t), start + i))
    return rows


def test_angles_speeds_positions_and_ids_on_a_rendered_run(renderer):
    cal = {"px_per_mm": 12.0, "centre_px": [359.5, 239.5]}  # the 720 x 480 test camera's centre
    tracker = Tracker(TrackerConfig.from_dict({"calibration": cal}))
    times = np.arange(12) / 3.0
    rows = run(tracker, renderer, times)
    assert all(m.status in TRUSTED for r in rows for m in r)
    last = rows[-1]
    assert [m.id for m in last] == [1, 2]
    assert last[0].theta_rad == pytest.approx(0.25 * times[-1], abs=math.radians(0.05))
    assert last[1].theta_rad == pytest.approx(-0.4 * times[-1], abs=math.radians(0.05))
    assert last[0].omega_rad_s == pytest.approx(0.25, abs=2e-3)
    assert last[0].position_mm == pytest.approx(CENTRES_MM[0], abs=0.02)
    assert rows[0][0].unwrap_reset and not last[0].unwrap_reset


@pytest.mark.parametrize("bad", ["black", "saturated", "no_spinner", "none"])
def test_bad_frames_are_never_reported_as_ok_and_raise_nothing(bad, renderer):
    tracker = Tracker(TrackerConfig())
    run(tracker, renderer, [0.0, 1 / 3])
    frames = {
        "black": make_renderer(gain=0.0, noise_dn=0.0).render(two_spinners(0, 0), 0),
        "saturated": make_renderer(gain=12.0).render(two_spinners(0, 0), 0),
        "no_spinner": renderer.render([], 5),
        "none": None,
    }
    coasting = tracker.process(frames[bad], 1.0, 3)
    assert [m.status for m in coasting] == [Status.COASTING] * 2
    assert all(m.quality == 0.0 for m in coasting)
    lost = tracker.process(frames[bad], 10.0, 4)
    assert [m.status for m in lost] == [Status.LOST] * 2 and math.isnan(lost[0].theta_rad)
    assert tracker.diagnostics()["frame"] == {"black": "black", "saturated": "saturated",
                                              "no_spinner": "no_blobs", "none": "no_frame"}[bad]


def test_coasting_predicts_and_a_returning_spinner_is_reacquired(renderer):
    tracker = Tracker(TrackerConfig())
    run(tracker, renderer, np.arange(6) / 3.0)
    coast = tracker.process(None, 2.5, 6)[0]
    assert coast.status == Status.COASTING
    assert coast.theta_rad == pytest.approx(0.25 * 2.5, abs=1e-3)
    back = run(tracker, renderer, [9.0, 9 + 1 / 3], start=7)
    assert back[0][0].status == Status.REACQUIRED and back[1][0].status == Status.OK
    assert back[0][0].theta_rad == pytest.approx(0.25 * 9.0, abs=math.radians(0.05))


@pytest.mark.parametrize("scene", ["occluder", "glare"])
def test_occlusion_and_glare_are_flagged_not_trusted(scene, renderer):
    tracker = Tracker(TrackerConfig())
    run(tracker, renderer, [0.0, 1 / 3])
    x, y = CENTRES_MM[0]
    if scene == "occluder":
        square = np.array([[x, y], [x + 6, y], [x + 6, y + 6], [x, y + 6]])
        frame = renderer.render(two_spinners(0.2, -0.3), 3, [Occluder(square)])
    else:
        frame = make_renderer(seed=7, glare=True, glare_centre_mm=(x + 2.0, y + 1.0)).render(two_spinners(0.2, -0.3), 3)
    left, right = tracker.process(frame, 2 / 3, 2)
    assert left.status not in TRUSTED and left.quality < 0.5 and left.flags
    assert right.status == Status.OK


def test_configured_anchors_fix_ids_and_wrong_frames_raise_clear_errors(renderer):
    cal = {"px_per_mm": 12.0, "centre_px": [359.5, 239.5]}
    tracker = Tracker(TrackerConfig.from_dict({"calibration": cal, "anchors_mm": [CENTRES_MM[1], CENTRES_MM[0]]}))
    first = run(tracker, renderer, [0.0])[0]
    assert first[0].position_mm == pytest.approx(CENTRES_MM[1], abs=0.02)
    with pytest.raises(ValueError, match="frame"):
        tracker.process(np.zeros((10, 10), np.float32), 1.0, 1)
    with pytest.raises(ValueError, match="16 x 16"):
        tracker.process(np.zeros((0, 0), np.uint8), 1.0, 1)
    with pytest.raises(ValueError, match="backwards"):
        tracker.process(None, 0.5, 2)


def test_the_template_waits_for_a_clean_first_view(renderer):
    x, y = CENTRES_MM[0]
    square = np.array([[x, y], [x + 6, y], [x + 6, y + 6], [x, y + 6]])
    tracker = Tracker(TrackerConfig())
    occluded = tracker.process(renderer.render(two_spinners(0.0, 0.0), 0, [Occluder(square)]), 0.0, 0)
    assert occluded[0].status == Status.LOST and "no_template" in occluded[0].flags
    assert occluded[1].status == Status.OK
    clean = tracker.process(renderer.render(two_spinners(0.1, 0.0), 1), 1 / 3, 1)
    assert clean[0].status == Status.OK and abs(clean[0].theta_rad) < 1e-6 and clean[0].unwrap_reset
