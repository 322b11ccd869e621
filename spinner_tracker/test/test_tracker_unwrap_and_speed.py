import math

import numpy as np
import pytest
from spinner_tracker.angle import PERIOD_RAD
from spinner_tracker.speed import SpeedEstimator
from spinner_tracker.unwrap import AngleFollower, BranchUnwrapper


def run_stream(t_s: np.ndarray, theta_true: np.ndarray, noise_rad: float, seed: int = 0):
    """Feed angles modulo 120 degrees through unwrapper + speed fit, as the tracker does."""
    rng = np.random.default_rng(seed)
    follower = AngleFollower(BranchUnwrapper(), SpeedEstimator())
    out, resets = [], []
    for t, th in zip(t_s, theta_true, strict=True):
        result = follower.update((th + rng.normal(0, noise_rad)) % PERIOD_RAD, t)
        out.append(result.theta_rad)
        resets.append(result.reset)
    return np.asarray(out), np.asarray(resets)


def test_an_8_s_gap_at_spinner_speed_does_not_slip_where_np_unwrap_does():
    t = np.concatenate([np.arange(0, 10, 1 / 3), np.arange(18, 28, 1 / 3)])
    theta = 0.2 * t
    out, resets = run_stream(t, theta, math.radians(0.01))
    offset = out[0] - theta[0]
    assert np.max(np.abs(out - theta - offset)) < math.radians(0.1)
    assert resets.sum() == 1  # only the first sample
    plain = np.unwrap(3 * (theta % PERIOD_RAD)) / 3
    assert np.max(np.abs(plain - theta)) > math.radians(100)


def test_a_gap_too_long_to_predict_is_flagged():
    t = np.concatenate([np.arange(0, 5, 1 / 3), [5 + 200.0]])
    _, resets = run_stream(t, 0.2 * t, 0.0)
    assert resets[-1] and not resets[1:-1].any()


def test_reversing_spinner_is_followed_through_gaps(rng):
    t = np.sort(rng.choice(np.arange(0, 600, 1 / 3), 1500, replace=False))
    theta = 20 * np.sin(2 * np.pi * t / 300)  # up to 0.42 rad/s, reverses twice
    out, _ = run_stream(t, theta, math.radians(0.02))
    assert np.max(np.abs(out - theta - (out[0] - theta[0]))) < math.radians(1)


def test_speed_is_the_slope_of_a_straight_line_and_resets():
    speed = SpeedEstimator(window_frames=5)
    for t in np.arange(0, 3, 0.5):
        speed.add(t, 0.3 - 0.25 * t)
    assert speed.omega_rad_s == pytest.approx(-0.25)
    assert speed.omega_sigma_rad_s < 0.01
    speed.reset()
    assert speed.count == 0 and speed.omega_sigma_rad_s == 1.0


def test_bad_unwrap_settings_are_rejected_by_name():
    with pytest.raises(ValueError, match="max_uncertainty_rad"):
        BranchUnwrapper(max_uncertainty_rad=math.radians(70))
