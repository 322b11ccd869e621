"""Tracker vs truth of the phase difference: its bias and RMS with no per-spinner offset removed, and the
report's degrees."""

from __future__ import annotations

import math

import numpy as np
import yaml
from spinner_lab.analysis.pair import tracking_error
from spinner_lab.report import write_report

N = 400
T_S = np.arange(N) / 3.0
TRUTH = np.column_stack([0.2 + 0.19 * T_S, 0.8 - 0.17 * T_S])


def _tracked(offsets_rad: tuple[float, float], noise_rad: float) -> np.ndarray:
    return TRUTH + np.asarray(offsets_rad) + np.random.default_rng(3).normal(0.0, noise_rad, TRUTH.shape)


def test_the_phase_bias_is_the_difference_of_the_offsets_with_its_sign():
    err = tracking_error(T_S, _tracked((3e-4, -1e-4), 2e-4), TRUTH)
    # phi = theta_2 - theta_1: -1e-4 - 3e-4; the mean of 400 samples' noise: 2e-4 sqrt(2 / 400) = 1.4e-5
    assert abs(err.phase_bias_rad - (-4e-4)) <= 5e-5
    assert max(err.rms_rad) < 2.3e-4  # the per-spinner figures still remove each offset
    # phi's RMS error holds the bias: sqrt(bias^2 + 2 sigma^2) = 4.9e-4
    assert math.isclose(err.phase_rms_rad, math.hypot(4e-4, math.sqrt(2) * 2e-4), rel_tol=0.05)


def test_the_phase_bias_is_taken_modulo_the_symmetry():
    err = tracking_error(T_S, _tracked((0.0, 2 * math.pi / 3 + 1e-4), 0.0), TRUTH)
    assert math.isclose(err.phase_bias_rad, 1e-4, abs_tol=1e-9)
    assert math.isclose(err.phase_rms_rad, 1e-4, abs_tol=1e-9)


def test_summary_and_report_carry_the_phase_errors_in_degrees(tmp_path):
    tracked = _tracked((2.1e-4, 0.0), 0.0)
    tracked[:, 0] += np.where(np.arange(N) % 2, 1e-4, -1e-4)  # spinner 1: +-1e-4 rad about its offset
    tracking = tracking_error(T_S, tracked, TRUTH).summary()
    assert math.isclose(tracking["phase_bias_rad"], -2.1e-4, rel_tol=1e-6)
    summary = {"source": "test", "kind": "session", "mode": "locked", "pairs": [], "tracking_error": tracking}
    (tmp_path / "summary.yaml").write_text(yaml.safe_dump(summary))
    html = write_report(tmp_path).read_text()
    # three significant figures of degrees: 1e-4 rad = 0.00573 deg; phi: bias -2.1e-4 rad = -0.0120 deg,
    # rms sqrt(2.1^2 + 1) 1e-4 rad = 0.0133 deg
    assert "Tracker vs ground truth: rms 0.00573, 0.00 deg; max 0.00573, 0.00 deg" in html
    assert "phase difference bias -0.0120 deg, rms 0.0133 deg" in html
