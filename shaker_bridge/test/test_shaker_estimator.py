import math

import numpy as np
import pytest
from shaker_bridge.estimator import (
    SensorCalibration,
    combine,
    fit_harmonics,
    mains_separable,
    window_cycles,
    window_samples,
)

FS = 10_000.0


def _signal(f_hz, n, amps, phase_rad=0.3, sub_g=0.0, dc=0.01, noise=0.0, seed=0):
    t = np.arange(n) / FS
    ph = (f_hz * t) % 2.0
    x = dc + sum(a * np.cos(2 * np.pi * (m + 1) * ph + (m + 1) * phase_rad) for m, a in enumerate(amps))
    x = x + sub_g * np.cos(np.pi * ph)
    return x + noise * np.random.default_rng(seed).standard_normal(n), ph, t


def test_window_is_even_number_of_cycles_at_least_min_window():
    for f in (20.0, 37.3, 90.0, 151.0):
        k = window_cycles(f, 0.1)
        assert k % 2 == 0 and k / f >= 0.1 - 1e-12 and (k - 2) / f < 0.1
    assert window_samples(FS, 90.0) == round(10 * FS / 90.0)
    with pytest.raises(ValueError, match="f_hz"):
        window_cycles(0.0)


def test_fit_recovers_amplitude_phase_harmonics_and_subharmonic():
    x, ph, _ = _signal(90.0, window_samples(FS, 90.0), [1.6, 0.032, 0.016], sub_g=0.02, noise=0.003)
    (fit,) = fit_harmonics(x[None, :], ph)
    assert fit.gamma_g == pytest.approx(1.6, rel=2e-4)
    assert fit.phase_rad == pytest.approx(0.3, abs=1e-3)
    assert fit.harmonics_g[1] == pytest.approx(0.032, abs=5e-4)
    assert fit.thd == pytest.approx(math.hypot(0.032, 0.016) / 1.6, rel=0.03)
    assert fit.subharmonic_ratio == pytest.approx(0.02 / 1.6, rel=0.05)
    assert fit.snr_db == pytest.approx(10 * math.log10(1.6**2 / 2 / 0.003**2), abs=0.5)
    assert fit.dc_g == pytest.approx(0.01, abs=3e-4)
    assert fit.peak_g == pytest.approx(1.6 + 0.032 + 0.016 + 0.02, abs=0.015)


def test_fit_with_mains_term_rejects_pickup_when_separable():
    n = window_samples(FS, 130.0)
    x, ph, t = _signal(130.0, n, [1.0])
    x = x + 0.05 * np.sin(2 * np.pi * 50.0 * t + 1.0)
    assert mains_separable(130.0, n / FS, 50.0)
    with_mains = fit_harmonics(x[None, :], ph, t, 50.0)[0].gamma_g
    without = fit_harmonics(x[None, :], ph)[0].gamma_g
    assert abs(with_mains - 1.0) < 1e-9 < abs(without - 1.0)


def test_combine_reports_mean_phasor_rocking_and_phase_difference():
    n = window_samples(FS, 90.0)
    x1, ph, _ = _signal(90.0, n, [1.0], phase_rad=0.0)
    x2, _, _ = _signal(90.0, n, [1.02], phase_rad=math.radians(2.0))
    est = combine(fit_harmonics(np.vstack([x1, x2]), ph))
    p1, p2 = 1.0, 1.02 * np.exp(1j * math.radians(2.0))
    assert est.gamma_g == pytest.approx(abs(p1 + p2) / 2, rel=1e-9)
    assert est.rocking == pytest.approx(abs(p1 - p2) / abs(p1 + p2), rel=1e-6)
    assert math.degrees(est.phase_diff_rad) == pytest.approx(-2.0, abs=1e-6)


def test_calibration_scales_and_signs_and_rejects_bad_values():
    cal = SensorCalibration((0.1, 0.2), (1, -1))
    assert np.allclose(cal.to_g(np.array([[0.1], [0.2]])), [[1.0], [-1.0]])
    with pytest.raises(ValueError, match="sensitivity_v_per_g"):
        SensorCalibration((0.0, 0.1))
    with pytest.raises(ValueError, match="sign"):
        SensorCalibration((0.1, 0.1), (1, 0))


def test_a_window_without_drive_is_fitted_not_refused():
    """Before the first set point the drive phase does not advance: the normal equations are singular,
    the fit still answers (zero harmonics, the DC level), so the drive loop never dies on it."""
    n = 500
    rng = np.random.default_rng(3)
    samples = 0.01 + 0.001 * rng.standard_normal((2, n))
    fits = fit_harmonics(samples, np.zeros(n))
    assert len(fits) == 2 and all(f.gamma_g < 1e-9 and f.dc_g == pytest.approx(0.01, abs=1e-3) for f in fits)
