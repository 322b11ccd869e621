"""The tracker on the camera's realism: lab frames tracked, hard frames measured or flagged, quality that falls."""

import itertools
import math

import numpy as np
import pytest
from spinner_sim.hard_frames import CAMERA, SCENES, poses_at, render_scene
from spinner_sim.realism import BathState
from spinner_sim.render import FrameRenderer, SceneStyle, Shadow
from spinner_tracker.calibration import Calibration
from spinner_tracker.config import TrackerConfig
from spinner_tracker.quality import Status
from spinner_tracker.tracker import Tracker


def make_tracker() -> Tracker:
    return Tracker(TrackerConfig(calibration=Calibration(px_per_mm=12.0, centre_px=CAMERA.image_centre_px)))


def track(scene: str, frames: int) -> tuple[np.ndarray, list[list[Status]]]:
    """Errors (frames, 2) in degrees against the truth, counted from each spinner's first OK frame, and statuses."""
    tracker, ref = make_tracker(), [None, None]
    errors, statuses = [], []
    for k, (t, frame, truth) in enumerate(render_scene(scene, frames)):
        row = []
        measured = tracker.process(frame, t, k)
        for i, (m, theta) in enumerate(zip(measured, truth, strict=True)):
            if ref[i] is None and m.status == Status.OK:
                ref[i] = theta - m.theta_rad
            row.append(math.degrees(m.theta_rad + ref[i] - theta) if ref[i] is not None else math.nan)
        errors.append(row)
        statuses.append([m.status for m in measured])
    return np.array(errors), statuses


def test_lab_frames_are_tracked_to_hundredths_of_a_degree_and_stay_ok():
    errors, statuses = track("lab", 45)
    assert all(s == Status.OK for row in statuses for s in row)
    assert np.sqrt(np.mean(errors**2, axis=0)).max() <= 0.03
    assert np.abs(errors).max() <= 0.1


@pytest.mark.parametrize("scene, bound_deg", [("waves", 0.1), ("glints", 0.1), ("magnet_shadow", 0.1),
                                              ("meniscus", 0.25), ("all", 0.25)])
def test_hard_frames_are_measured_or_flagged_never_wrong_and_ok(scene, bound_deg):
    errors, statuses = track(scene, 30)
    ok = np.array([[s == Status.OK for s in row] for row in statuses])
    assert ok.any()
    assert np.abs(errors[ok]).max() <= bound_deg  # an OK angle is a good angle
    assert np.nanmax(np.abs(errors)) < 30.0  # and no 120-degree slip, whatever the status


def test_quality_falls_and_the_status_degrades_as_a_shadow_grows():
    renderer = FrameRenderer(CAMERA, SceneStyle(seed=3), SCENES["clean"].realism)
    tracker, ref, qualities, rows = make_tracker(), None, [], []
    radii_mm = [0.0] * 8 + [0.2, 0.4, 0.7, 1.0, 1.4, 1.8, 2.4, 3.0]
    for k, radius in enumerate(radii_mm):
        t = k / 3.0
        poses = poses_at(t)
        # the shadow sits on the left spinner's rim (a tip 5 mm out along the body's arm)
        tip = np.array(poses[0].centre_mm) + 4.0 * np.array([math.cos(poses[0].theta_rad + 1.9),
                                                            math.sin(poses[0].theta_rad + 1.9)])
        shadows = (Shadow(tuple(tip), radius, 0.8),) if radius else ()
        m = tracker.process(renderer.render(poses, k, bath=BathState(90.0, 1.6, t), shadows=shadows), t, k)[0]
        if ref is None:
            ref = poses[0].theta_rad - m.theta_rad
        error = math.degrees(m.theta_rad + ref - poses[0].theta_rad)
        rows.append((radius, m.status, m.quality, error))
        if radius:
            qualities.append(m.quality)
    assert all(abs(e) <= 0.1 for _, s, _, e in rows if s == Status.OK)
    assert rows[7][1] == Status.OK and rows[-1][1] != Status.OK
    assert qualities[0] > 0.9 > qualities[-1]
    assert all(b <= a + 0.05 for a, b in itertools.pairwise(qualities))  # falls, give or take
