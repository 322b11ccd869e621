"""Shared phase helpers: trailing mean, folding, classification, bistable split."""

import math

import numpy as np
import pytest
from spinner_lab.analysis.authors_data import bundled_data_dir

from spinner_common import phase as PA

DATA = bundled_data_dir()  # the project's copy of the authors' DataCollection (MIT, see its README)


def test_trailing_mean_uses_a_shorter_window_at_the_start():
    v = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert PA.trailing_mean(v, 2).tolist() == [1.0, 1.5, 2.5, 3.5, 4.5]
    assert PA.trailing_mean(v, 10).tolist() == [1.0, 1.5, 2.0, 2.5, 3.0]
    assert PA.trailing_mean(np.column_stack([v, 2 * v]), 3)[-1].tolist() == [4.0, 8.0]
    with pytest.raises(ValueError, match="window"):
        PA.trailing_mean(v, 0)


def test_trailing_mean_reproduces_the_authors_smoothed_series():
    raw = np.loadtxt(DATA / "NonIdenticalTrials" / "phaselock_phase_raw.csv", delimiter=",", skiprows=1)
    smooth = np.loadtxt(DATA / "NonIdenticalTrials" / "phaselock_phase_smooth.csv", delimiter=",", skiprows=1)
    errors = {w: np.max(np.abs(PA.trailing_mean(raw, w) - smooth)) for w in range(60, 200)}
    best = min(errors, key=errors.get)
    assert errors[best] < 1e-12  # one window reproduces the series to rounding ...
    assert sorted(errors.values())[1] > 1e-6  # ... and only one


def test_revolution_window_counts_samples_per_revolution():
    t = np.arange(0, 600, 1 / 3)
    assert PA.revolution_window(t, 0.19) == round(2 * math.pi / 0.19 * 3)
    assert PA.revolution_window(t, -0.19) == PA.revolution_window(t, 0.19)
    assert PA.revolution_window(t, 0.0) == t.size


def test_fold_phase_maps_the_symmetry_into_zero_to_pi_over_three():
    third = 2 * math.pi / 3
    assert PA.fold_phase(0.1) == pytest.approx(0.1)
    assert PA.fold_phase(-0.1) == pytest.approx(0.1)
    assert PA.fold_phase(third + 0.1) == pytest.approx(0.1)
    assert PA.fold_phase(math.pi / 3 + 0.2) == pytest.approx(math.pi / 3 - 0.2)
    assert PA.fold_phase(5 * math.pi / 3) == pytest.approx(math.pi / 3)
    folded = PA.fold_phase(np.linspace(-10, 10, 101))
    assert np.all((folded >= 0) & (folded <= math.pi / 3 + 1e-15))


def _record(phi_of_t, speed_of_t, t_end=400.0):
    t = np.arange(0.0, t_end, 1 / 3)
    return t, phi_of_t(t), np.column_stack([speed_of_t(t), speed_of_t(t)])


@pytest.mark.parametrize(
    ("phi", "mode"),
    [
        (lambda t: 0.13 * np.sin(0.19 * 3 * t), "in-phase"),
        (lambda t: math.pi / 3 + 0 * t, "anti-phase"),
        (lambda t: 2 * math.pi / 3 + math.pi / 6 + 0.05 * np.sin(t), "intermediate"),
    ],
)
def test_classify_locked_modes(phi, mode):
    t, p, s = _record(phi, lambda t: 0.19 + 0 * t)
    assert PA.classify(t, p, s).mode == mode


def test_classify_drift_reports_its_rate():
    t, p, s = _record(lambda t: -0.037 * t + 0.1 * np.sin(0.2 * t), lambda t: 0.17 + 0 * t)
    c = PA.classify(t, p, s)
    assert c.mode == "drift" and math.isnan(c.mean_phase_rad)
    assert c.drift_rate_rad_s == pytest.approx(-0.037, abs=0.002)


def test_classify_amplitude_death():
    t, p, s = _record(lambda t: math.pi / 3 * (1 - np.exp(-t / 30)), lambda t: 0.19 * np.exp(-t / 20))
    c = PA.classify(t, p, s, reference_speed_rad_s=0.19)
    assert c.mode == "amplitude-death"
    assert c.mean_phase_rad == pytest.approx(math.pi / 3, abs=1e-3)


def test_split_bistable():
    two = PA.split_bistable([0.02, 1.0, 0.05, 1.03, 0.0])
    assert two.bistable and two.low_members == (0, 2, 4) and two.high_members == (1, 3)
    assert two.low_mean_rad == pytest.approx(0.07 / 3)
    assert not PA.split_bistable([0.5, 0.52, 0.55, 0.6]).bistable
    with pytest.raises(ValueError):
        PA.split_bistable([])


def test_death_window_recognises_a_pair_that_stops_late_in_its_record():
    t = np.arange(0, 120, 1 / 3)
    speed = np.where(t < 110, 0.19, 0.002)  # stops 10 s before the end
    phi = np.full(t.size, PA.ANTI_PHASE_RAD)
    assert PA.classify(t, phi, speed).mode != "amplitude-death"  # the default test looks at the last half
    late = PA.classify(t, phi, speed, death_window_s=5.0)
    assert late.mode == "amplitude-death"
    assert late.mean_speed_rad_s == pytest.approx(0.002)
    assert PA.classify(t, phi, np.full(t.size, 0.19), death_window_s=5.0).mode == "anti-phase"
    with pytest.raises(ValueError, match="death_window_s"):
        PA.classify(t, phi, speed, death_window_s=0.0)
