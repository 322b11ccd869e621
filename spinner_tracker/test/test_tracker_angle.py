"""Angle measurement on frames rendered from the real CAD outlines (spinner_sim's renderer)."""

import math

import numpy as np
import pytest
from spinner_sim.render import SpinnerPose
from spinner_tracker.angle import PERIOD_RAD, wrap_period
from spinner_tracker.config import TrackerConfig
from spinner_tracker.tracker import Tracker
from tracker_scenes import make_renderer, two_spinners


def angle_errors_deg(method: str, renderer, rng, n: int = 6) -> np.ndarray:
    tracker = Tracker(TrackerConfig(method=method))
    tracker.process(renderer.render(two_spinners(0.2, -1.0), 0), 0.0, 0)
    errors = []
    for i in range(1, n + 1):
        d = rng.uniform(-3.0, 3.0)
        frame = renderer.render(two_spinners(0.2 + d, -1.0 - 0.5 * d), i)
        # Huge steps between frames: compare modulo 120 degrees (the tracker's raw resolution).
        result = [s.template.measure(obs, method).delta_rad for s, obs in zip(
            tracker.spinners, observations(tracker, frame), strict=True)]
        errors += [wrap_period(result[0] - d), wrap_period(result[1] + 0.5 * d)]
    return np.degrees(errors)


def observations(tracker, frame):
    from spinner_tracker.angle import observe
    from spinner_tracker.detection import find_blobs

    blobs, _ = find_blobs(frame, 4, None, 30.0, 1000.0)
    return [observe(frame, s.template.geometry, b.u_px, b.v_px, s.template.contrast_dn)
            for s, b in zip(tracker.spinners, tracker.anchors.assign(blobs), strict=True)]


@pytest.mark.parametrize("method, limit_deg", [("profile", 0.06), ("ecc", 0.06), ("moment", 0.1)])
def test_rotations_are_measured_to_hundredths_of_a_degree(method, limit_deg, renderer, rng):
    errors = angle_errors_deg(method, renderer, rng)
    assert np.max(np.abs(errors)) < limit_deg


@pytest.mark.parametrize("design", ["main", "phase_lock", "phase_drift"])
@pytest.mark.parametrize("chirality", [1, -1])
def test_chirality_is_read_from_the_first_frame(design, chirality):
    renderer = make_renderer(width_px=320, height_px=320, noise_dn=8.0, seed=1)
    tracker = Tracker(TrackerConfig())
    tracker.process(renderer.render([SpinnerPose(design, chirality, (0.0, 0.0), 0.4)], 0), 0.0, 0)
    assert tracker.chirality() == {1: chirality}


def test_a_mirrored_camera_is_caught_at_start_up():
    renderer = make_renderer(mirror=True, seed=2)
    tracker = Tracker(TrackerConfig(expected_chirality=(1, 1)))
    tracker.process(renderer.render(two_spinners(0.0, 0.0, chiralities=(1, 1)), 0), 0.0, 0)
    assert len(tracker.warnings) == 2 and "mirrored" in tracker.warnings[0]


def test_the_angle_is_only_known_modulo_120_degrees(renderer):
    tracker = Tracker(TrackerConfig())
    tracker.process(renderer.render(two_spinners(0.0, 0.0), 0), 0.0, 0)
    turned = observations(tracker, renderer.render(two_spinners(PERIOD_RAD + 0.01, 0.0), 1))
    delta = tracker.spinners[0].template.measure(turned[0], "profile").delta_rad
    assert math.isclose(delta, 0.01, abs_tol=1e-3)
