"""Per-step logic (ROS-free): when a pair has settled, and the step's result over its hold."""

import math

import numpy as np
import pytest
from spinner_lab.plans.step_analysis import PairSamples, settled, step_result

SPEED = 0.2  # rad/s


def _pair(phi_of_t, t_end_s=400.0, rate_hz=3.0, speed=SPEED, speed_2=None):
    t = np.arange(0.0, t_end_s, 1.0 / rate_hz)
    theta1 = speed * t
    theta2 = theta1 + phi_of_t(t)
    w2 = np.full_like(t, speed if speed_2 is None else speed_2)
    return PairSamples(t, np.column_stack([theta1, theta2]), np.column_stack([np.full_like(t, speed), w2]))


def test_a_locked_pair_settles_and_its_result_is_its_phase():
    ripple = lambda t: 0.5 + 0.01 * np.sin(SPEED * t)  # noqa: E731 - one-revolution ripple averages out
    s = _pair(ripple)
    assert settled(s, 0.02, SPEED)
    r = step_result(s, SPEED)
    assert r.mode == "intermediate"
    assert r.mean_phase_rad == pytest.approx(0.5, abs=1e-3) and r.final_phase_rad == pytest.approx(0.5, abs=2e-3)
    assert r.std_phase_rad == pytest.approx(0.01 / math.sqrt(2), rel=0.05)
    assert r.revolutions == pytest.approx(s.t_s[-1] * SPEED / (2 * math.pi), rel=1e-6)
    assert (r.t_start_s, r.t_end_s) == (s.t_s[0], s.t_s[-1])
    two = s.first_revolutions(2.0)
    assert two.revolutions() == pytest.approx(2.0, abs=SPEED / 3.0 / (2 * math.pi) + 1e-9)


def test_a_relaxing_pair_has_not_settled_until_its_mean_stops_moving():
    relax = lambda t: 1.0 * np.exp(-t / 300.0)  # noqa: E731
    assert not settled(_pair(relax, 200.0), 0.02, SPEED)
    assert settled(_pair(relax, 3000.0), 0.02, SPEED)
    assert not settled(_pair(lambda t: 0 * t, 40.0), 0.02, SPEED)  # under two revolutions: too early


def test_drift_and_death_are_recognised():
    drift = step_result(_pair(lambda t: 0.01 * t, 2000.0), SPEED)
    assert drift.mode == "drift" and math.isnan(drift.mean_phase_rad)
    assert drift.drift_rate_rad_s == pytest.approx(0.01, rel=1e-3)
    dead = _pair(lambda t: 0 * t, 200.0, speed=0.001, speed_2=0.001)
    assert settled(dead, 0.02, SPEED)
    assert step_result(dead, SPEED).mode == "amplitude-death"
