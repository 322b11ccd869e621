"""The sync monitor's core against the offline analysis, on the authors' data and on synthetic frames.

At every frame the monitor must report what `analyze` reports of the record so far: checked
frame by frame against analyze_pair on prefixes (an independent loop), at the end to 1e-9, and its
mode changes on the authors' phase-drift, phase-lock, bistability and amplitude-death data.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from spinner_common.status import SpinnerStatus
from spinner_lab.analysis.authors_data import (
    bundled_data_dir,
    load_amplitude_death,
    load_bistability,
    load_non_identical,
)
from spinner_lab.analysis.pair import PairSeries, analyze_pair
from spinner_lab.analysis.states import StateSample, pair_from_states
from spinner_lab.live.sync_monitor import PairRecord, SyncMonitor, SyncThresholds, estimate

DATA = bundled_data_dir()
FIELDS = ("mean_phase_rad", "drift_rate_rad_s", "mean_speed_rad_s")


def _prefix(s: PairSeries, k: int) -> PairSeries:
    def cut(a):
        return None if a is None else a[:k]

    return PairSeries(s.label, s.t_s[:k], s.phi_rad[:k], theta_rad=cut(s.theta_rad), omega_rad_s=cut(s.omega_rad_s),
                      free_speed_rad_s=s.free_speed_rad_s)


def _samples(s: PairSeries) -> list[StateSample]:
    """The series as spinners/state frames (ids 1 and 2, status OK)."""
    stamps = np.round(s.t_s * 1e9).astype(np.int64)
    return [StateSample(int(t), {1: (float(th[0]), float(om[0]), 0, False), 2: (float(th[1]), float(om[1]), 0, False)},
                        {1: "", 2: ""}) for t, th, om in zip(stamps, s.theta_rad, s.omega_rad_s, strict=True)]


def _assert_agrees(values: dict, result, tol: float = 1e-9) -> None:
    assert values["mode"] == result.mode
    assert values["window_samples"] == result.window_samples
    for key in FIELDS:
        a, b = values[key], getattr(result, key)
        assert (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol, (key, a, b)


def test_last_estimate_of_every_authors_record_is_its_analysis():
    bistable, windows = load_bistability(DATA)
    records = list(zip(bistable, windows, strict=True))
    records += [load_non_identical(DATA, n) for n in ("phaselock", "phasedrift")]
    records += [(s, None) for s in load_amplitude_death(DATA)]
    for series, window in records:
        _assert_agrees(estimate(series, window_samples=window), analyze_pair(series, window))


def test_monitor_follows_the_phase_drift_frame_by_frame_into_drift():
    series, window = load_non_identical(DATA, "phasedrift")
    monitor = SyncMonitor(window_samples=window)
    estimates = [monitor.add(s) for s in _samples(series)]
    modes = [e.mode for e in estimates]
    assert modes[:3] == ["unknown"] * 3
    expected = [analyze_pair(_prefix(series, k), window).mode for k in range(4, series.t_s.size + 1)]
    assert modes[3:] == expected  # the analysis of the record so far, at every frame
    assert "anti-phase" in modes and "in-phase" in modes and modes[-1] == "drift"  # it locks, slips, then drifts
    last = estimates[-1]
    _assert_agrees(vars(last) | {"mode": last.mode}, analyze_pair(series, window))
    first_drift = next(k for k in range(len(modes)) if modes[k:] == ["drift"] * (len(modes) - k))
    assert last.mode_since_ns == estimates[first_drift].stamp_ns  # the mode has held since it began


def test_monitor_reports_the_phase_lock_as_anti_phase_from_the_first_revolution():
    series, window = load_non_identical(DATA, "phaselock")
    monitor = SyncMonitor(window_samples=window)
    estimates = [monitor.add(s) for s in _samples(series)]
    last = estimates[-1]
    assert last.mode == "anti-phase" and last.mode_since_ns == estimates[3].stamp_ns
    _assert_agrees(vars(last) | {"mode": last.mode}, analyze_pair(series, window))
    assert abs(last.phi_mean_folded_rad - math.pi / 3) < math.pi / 12
    assert last.phi_std_rad == pytest.approx(float(np.std(series.phi_rad[-window:])), abs=1e-12)


def test_bistable_trials_end_in_their_own_group():
    bistable, windows = load_bistability(DATA)
    for k, expected in ((0, "anti-phase"), (2, "in-phase")):
        s, w = bistable[k], windows[k]
        modes = [estimate(_prefix(s, n), window_samples=w)["mode"] for n in range(4, s.t_s.size + 1, 5)]
        assert modes[-1] == expected == analyze_pair(s, w).mode


def test_amplitude_death_is_entered_when_the_pair_stops():
    series = load_amplitude_death(DATA)[0]
    modes = [estimate(_prefix(series, n))["mode"] for n in range(4, series.t_s.size + 1)]
    assert modes[0] == "anti-phase" and modes[-1] == "amplitude-death"
    onset_s = series.t_s[3 + modes.index("amplitude-death")]
    assert 30.0 < onset_s < 50.0  # the pair stops about 42 s into this trial


def test_thresholds_reach_the_classification():
    series, window = load_non_identical(DATA, "phasedrift")
    default = estimate(series, window_samples=window)
    loose = estimate(series, SyncThresholds(tail_fraction=0.05), window_samples=window)
    assert default["mode"] == "drift" and loose["mode"] != "drift"  # a short tail sees no pi/3 change
    death = load_amplitude_death(DATA)[0]
    assert estimate(death, SyncThresholds(death_fraction=1e-6))["mode"] != "amplitude-death"
    with pytest.raises(ValueError, match="tail_fraction"):
        SyncThresholds(tail_fraction=2.0)


def test_pair_record_selects_frames_as_the_session_analysis_does():
    rng = np.random.default_rng(3)
    samples = []
    theta = np.zeros(2)
    for k in range(60):
        theta = theta + np.array([0.05, 0.06]) + rng.normal(0, 0.01, 2)
        status = [0, 0]
        reset = [False, False]
        if k == 20:
            status[1] = int(SpinnerStatus.LOST)
        if k == 30:
            theta[0] -= 2 * math.pi / 3 * 2 + 0.01  # an unwrap reset: a new branch
            reset[0] = True
        spinners = {1: (float(theta[0]), 0.15, status[0], reset[0]), 2: (float(theta[1]), 0.18, status[1], reset[1])}
        if k == 40:
            spinners[2] = (math.nan, 0.18, 0, False)
        if k == 45:
            del spinners[1]
        samples.append(StateSample(1_000_000_000 + k * 333_333_333, spinners, {1: "", 2: ""}))
    samples.append(samples[-1])  # a repeated frame
    record = PairRecord((1, 2), 0.19)
    for s in samples:
        record.add(s)
    offline, _, _ = pair_from_states(samples, 0.19, "x", [], (1, 2))
    online = record.series()
    assert record.skipped == 3
    for name in ("t_s", "phi_rad", "theta_rad", "omega_rad_s"):
        assert np.array_equal(getattr(online, name), getattr(offline, name)), name
