"""The authors' experimental data (their DataCollection, shipped with spinner_lab) analysed."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from spinner_common.phase import ANTI_PHASE_RAD, trailing_mean
from spinner_lab.analysis.analyze import analyze_authors_csv, analyze_authors_data
from spinner_lab.analysis.authors_data import (
    bundled_data_dir,
    fit_trailing_window,
    load_non_identical,
    read_authors_csv,
    read_sweep,
)

DATA = bundled_data_dir()
FPS = 3.0
OMEGA = 0.19


@pytest.fixture(scope="module")
def authors(tmp_path_factory):
    return analyze_authors_data(DATA, tmp_path_factory.mktemp("authors"), plots=False)


@pytest.mark.parametrize("raw_name, smooth_name", [
    ("Bistability/bistability_timetraj_raw.csv", "Bistability/bistability_timetraj_smooth.csv"),
    ("NonIdenticalTrials/phaselock_phase_raw.csv", "NonIdenticalTrials/phaselock_phase_smooth.csv"),
    ("NonIdenticalTrials/phaselock_ang1_raw.csv", "NonIdenticalTrials/phaselock_ang1_smooth.csv"),
    ("NonIdenticalTrials/phaselock_ang2_raw.csv", "NonIdenticalTrials/phaselock_ang2_smooth.csv"),
    # the file named ang1_smooth holds the smoothed speed of spinner 2 (see data README)
    ("NonIdenticalTrials/phasedrift_ang2_raw.csv", "NonIdenticalTrials/phasedrift_ang1_smooth.csv"),
])
def test_trailing_mean_reproduces_the_authors_smooth_series(raw_name, smooth_name):
    raw, smooth = read_authors_csv(DATA / raw_name), read_authors_csv(DATA / smooth_name)
    assert raw.shape == smooth.shape
    for r, s in zip(raw, smooth, strict=True):
        window, err = fit_trailing_window(r, s)
        assert err < 1e-12
        assert np.max(np.abs(trailing_mean(r, window) - s)) == err
        # one revolution at the speeds of these spinners (0.11 to 0.22 rad/s, paper)
        assert 0.10 <= 2 * math.pi * FPS / window <= 0.24
        # and no other short window does as well (the fit is not degenerate)
        assert np.max(np.abs(trailing_mean(r, window + 2) - s)) > 1e3 * max(err, 1e-15)


def test_non_identical_windows_are_one_revolution_at_the_measured_speed():
    for name in ("phaselock", "phasedrift"):
        pair, window = load_non_identical(DATA, name)
        if window is None:  # phasedrift: no smoothed phase; check its speed file instead
            raw = read_authors_csv(DATA / "NonIdenticalTrials/phasedrift_ang2_raw.csv")[0]
            smooth = read_authors_csv(DATA / "NonIdenticalTrials/phasedrift_ang1_smooth.csv")[0]
            window = fit_trailing_window(raw, smooth)[0]
        speed = float(np.mean(np.abs(pair.omega_rad_s)))
        assert window == pytest.approx(2 * math.pi * FPS / speed, rel=0.03)


def test_speed_files_integrate_to_the_phase_difference():
    for name in ("phaselock", "phasedrift"):
        pair, _ = load_non_identical(DATA, name)
        assert not pair.warnings
        np.testing.assert_allclose(pair.theta_rad[:, 1] - pair.theta_rad[:, 0], pair.phi_rad, atol=1e-12)


def test_bistability_trials_split_into_in_phase_and_anti_phase(authors):
    result = authors["bistability"]
    assert len(result.pairs) == 16
    modes = [p.mode for p in result.pairs]
    assert set(modes) == {"in-phase", "anti-phase"}
    assert 5 <= modes.count("in-phase") <= 11  # "roughly equal probabilities"
    assert result.bistable is not None and result.bistable.bistable
    assert result.mode == "bistable"
    groups = {tuple(sorted(i for i, m in enumerate(modes) if m == name)) for name in ("in-phase", "anti-phase")}
    assert groups == {result.bistable.low_members, result.bistable.high_members}


def test_bistability_group_means_are_the_distance_sweep_rows_at_28_mm(authors):
    sweep = np.loadtxt(DATA / "DistanceSweep/distancesweep.csv", delimiter=",", skiprows=1)
    rows = sweep[sweep[:, 2] == 28]
    assert len(rows) == 2  # two rows: classified bistable by the authors
    b = authors["bistability"].bistable
    mean_phases = np.array([p.mean_phase_rad for p in authors["bistability"].pairs])
    for mean, members in ((b.low_mean_rad, b.low_members), (b.high_mean_rad, b.high_members)):
        row = rows[np.argmin(np.abs(rows[:, 0] - mean))]
        assert mean == pytest.approx(row[0], abs=1e-12)
        assert np.std(mean_phases[list(members)]) == pytest.approx(row[1], abs=1e-12)


def test_phase_lock_pair_locks_near_anti_phase(authors):
    (p,) = authors["phaselock"].pairs
    assert p.mode == "anti-phase"
    assert 0.8 < p.mean_phase_rad < ANTI_PHASE_RAD  # "not exactly pi/3"
    assert abs(p.drift_rate_rad_s) < 0.01


def test_phase_drift_pair_drifts_at_about_0_05_rad_s(authors):
    (p,) = authors["phasedrift"].pairs
    assert p.mode == "drift"
    assert math.isnan(p.mean_phase_rad)
    assert 0.04 < p.drift_rate_rad_s < 0.07


def test_every_amplitude_death_trial_stops_near_anti_phase(authors):
    result = authors["amplitude_death"]
    assert len(result.pairs) == 7
    assert result.mode == "amplitude-death"
    for p in result.pairs:
        assert p.mode == "amplitude-death"
        assert abs(p.mean_phase_rad - ANTI_PHASE_RAD) < math.pi / 12


def test_authors_outputs_are_written(authors):
    for name, result in authors.items():
        summary = yaml.safe_load((result.files[-1]).read_text())
        assert summary["mode"] == result.mode
        assert all(f.exists() and f.stat().st_size > 0 for f in result.files), name


def test_bistability_classification_does_not_need_the_fitted_windows(tmp_path, authors):
    raw = DATA / "Bistability" / "bistability_timetraj_raw.csv"
    (tmp_path / raw.name).write_bytes(raw.read_bytes())  # no *_smooth.csv beside it: nominal 0.19 rad/s window
    alone = analyze_authors_csv(tmp_path / raw.name, tmp_path / "out", plots=False)
    assert {p.window_samples for p in alone.pairs} == {round(2 * math.pi / OMEGA * FPS)}
    assert [p.mode for p in alone.pairs] == [p.mode for p in authors["bistability"].pairs]
    assert alone.bistable.bistable


@pytest.mark.parametrize("rel, bistable", [
    ("DistanceSweep/distancesweep.csv", {28.0, 31.0, 32.0}),
    ("FrequencySweep/frequencysweep.csv", {74.0, 90.0}),
])
def test_sweep_points_with_two_groups_are_bistable_the_rest_intermediate(rel, bistable):
    _, points = read_sweep(DATA / rel)
    assert {p.value for p in points if p.regime == "bistable"} == bistable
    assert {p.regime for p in points if p.value not in bistable} == {"intermediate"}


def test_authors_summary_lists_every_data_set(authors, tmp_path):
    summary_path = authors["bistability"].files[-1].parent.parent / "summary.yaml"
    doc = yaml.safe_load(summary_path.read_text())
    assert {k: v["mode"] for k, v in doc["data_sets"].items()} == {
        "bistability": "bistable", "phaselock": "anti-phase", "phasedrift": "drift",
        "amplitude_death": "amplitude-death"}
    regimes = {p["value"]: p["regime"] for p in doc["distance_sweep"]["points"]}
    assert regimes[28.0] == "bistable"
