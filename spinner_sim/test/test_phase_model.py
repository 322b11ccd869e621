"""The phase model dphi/dt = Delta Omega + H(phi): H against the model's own torques, states and band against the
full model, the paper's bistability at 90 Hz, 1.6 g, 28 mm, and the verbs."""

import csv
import math

import numpy as np
import pytest
from spinner_common.verbs import run_verb
from spinner_sim.analysis import pair_params, wavelength_mm
from spinner_sim.cli import SweepVerb
from spinner_sim.dynamics import SpinnerModel
from spinner_sim.pair_map import PERIOD_RAD
from spinner_sim.params import Drive, SimParams
from spinner_sim.phase_model import pair_phase_model
from spinner_sim.phase_model_cli import PhaseModelVerb

from spinner_sim import atlas

BASE = SimParams()
LAMBDA_MM = wavelength_mm(BASE)


@pytest.fixture(scope="module")
def models():
    """Phase models (order 1 and 2) at 28 mm and 35.6 mm (d/lambda 7.86 and 10), 90 Hz, 1.6 g."""
    return {(d, order): pair_phase_model(BASE, d, order) for d in (28.0, 35.6) for order in (1, 2)}


@pytest.mark.parametrize(("d_mm", "gamma_g"), [(28.0, 1.6), (20.0, 1.2)])
def test_first_order_h_is_the_direct_average_of_the_models_torques(d_mm, gamma_g):
    """H(phi) = (tau_nu / I) <tau_b - tau_a> and S_n = (tau_nu / I) <tau_n> over the common rotation psi.

    The reference averages the direct point-pair torques (default force table) over 48 angles psi
    (the periodic trapezoid rule, exact for the torques' harmonics below 48 in 3 psi); the bound
    1e-6 of max|H| covers the map's 1e-9 and the force table's 1e-7 of max|F| (measured 4e-8).
    """
    base = BASE.replace(drive=Drive(90.0, gamma_g))
    pm = pair_phase_model(base, d_mm, order=1)
    direct = SpinnerModel(pair_params(base, d_mm))
    psi = PERIOD_RAD * np.arange(48) / 48
    phi = np.linspace(0.0, PERIOD_RAD, 37)
    coef = base.tau_nu_s / base.inertia_g_mm2
    mean = np.array([direct.torques(np.column_stack([psi, psi + p])).mean(axis=0) for p in phi]) * coef
    h_direct = mean[:, 1] - mean[:, 0]
    scale = np.max(np.abs(h_direct))
    assert scale > 1e-3  # a real coupling, not two zeros agreeing
    assert np.max(np.abs(pm.h_rad_s(phi) - h_direct)) <= 1e-6 * scale
    assert np.max(np.abs(pm.speed_shift_rad_s(phi).T - mean)) <= 1e-6 * scale


@pytest.mark.parametrize("order", [1, 2])
def test_bistable_in_phase_and_anti_phase_at_90hz_1p6g_28mm(models, order):
    """The paper's bistability: both phi = 0 and pi/3 are stable zeros of H, an unstable one between each pair."""
    states = models[(28.0, order)].states()
    assert [s.mode for s in states if s.stable] == ["in-phase", "anti-phase"]
    stable = [s.phi_rad for s in states if s.stable]
    assert abs(stable[0]) < 1e-12 and abs(stable[1] - math.pi / 3.0) < 1e-12
    assert [s.stable for s in states] == [True, False, True, False]


def test_basins_of_the_states_match_the_full_model(models):
    """Started 0.1 rad either side of an unstable state, the full model ends in-phase / anti-phase as H says."""
    for order in (1, 2):
        unstable = next(s.phi_rad for s in models[(28.0, order)].states() if not s.stable)
        rows = atlas.mean_phase_sweep(BASE, [28.0 / LAMBDA_MM], phi0_rad=[unstable - 0.1, unstable + 0.1],
                                      revolutions=12.0, workers=1, progress=False)
        assert [r["mode"] for r in rows] == ["in-phase", "anti-phase"], order


@pytest.mark.parametrize("d_mm", [28.0, 35.6])
def test_second_order_band_edges_within_10_percent_of_the_full_model(models, d_mm):
    """The full model (map, 20 revolutions from phi(0) = 0) locks at 0.9 x the edges and drifts at 1.1 x."""
    lo, hi = models[(d_mm, 2)].band
    rows = atlas.locking_band(BASE, [d_mm / LAMBDA_MM], [0.9 * lo, 0.9 * hi, 1.1 * lo, 1.1 * hi], workers=1,
                              progress=False)
    assert [r["locked"] for r in rows] == [True, True, False, False]


def test_drift_rate_outside_the_band_within_20_percent_of_the_full_model(models):
    """At Delta Omega = -0.04 rad/s (paper: drift at about -0.037 rad/s), both orders, 28 mm and 35.6 mm."""
    for d_mm in (28.0, 35.6):
        (row,) = atlas.locking_band(BASE, [d_mm / LAMBDA_MM], [-0.04], workers=1, progress=False)
        assert row["mode"] == "drift"
        for order in (1, 2):
            rate = float(models[(d_mm, order)].drift_rates_rad_s(-0.04)[0])
            assert abs(rate - row["drift_rate_rad_s"]) <= 0.2 * abs(row["drift_rate_rad_s"]), (d_mm, order, rate)


def test_locked_state_follows_delta_omega_and_the_drift_rate_vanishes_inside(models):
    pm = models[(28.0, 2)]
    hi = pm.band[1]
    state = pm.attractor(0.0, 0.5 * hi)
    assert state is not None and state.stable
    assert abs(0.5 * hi + float(pm.h_rad_s(state.phi_rad))) < 1e-12
    assert pm.attractor(0.0, 1.01 * hi) is None
    rates = pm.drift_rates_rad_s([0.5 * hi, 1.01 * hi, -0.1])
    assert rates[0] == 0.0 and rates[1] > 0.0 and -0.1 < rates[2] < 0.0


def test_phase_model_verb_writes_h_and_prints_the_states_and_band(tmp_path, capsys):
    out = tmp_path / "H.csv"
    assert run_verb(PhaseModelVerb, ["--f-hz", "90", "--gamma-g", "1.6", "--d-mm", "28", "--out", str(out),
                                     "--plot", str(tmp_path / "H.png")]) == 0
    text = capsys.readouterr().out
    rows = list(csv.reader(open(out)))
    assert rows[0] == ["phi_rad", "h_rad_s"] and len(rows) == 242
    data = np.array(rows[1:], dtype=float)
    pm = pair_phase_model(BASE, 28.0)
    assert np.allclose(data[:, 1], pm.h_rad_s(data[:, 0]), rtol=0.0, atol=1e-15)
    assert text.count("stable") == 4 and text.count("unstable") == 2
    assert "in-phase), H'(phi) = -" in text and "anti-phase), H'(phi) = -" in text
    lo, hi = pm.band
    assert f"[{lo:+.6g}, {hi:+.6g}]" in text
    assert (tmp_path / "H.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(("argv", "message"), [
    (["--d-mm", "-3"], "--d-mm"), (["--d-mm", "5"], "overlap"), (["--n-phi", "1"], "--n-phi"),
    (["--gamma-g", "-1"], "drive.gamma_g"), (["--delta-omega", "nan"], "--delta-omega"),
])
def test_phase_model_verb_refuses_bad_input(tmp_path, capsys, argv, message):
    assert run_verb(PhaseModelVerb, [*argv, "--out", str(tmp_path / "H.csv")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "H.csv").exists()


@pytest.mark.parametrize(("kind", "extra"), [("locking-band", ["--n-delta-omega", "3"]),
                                             ("mean-phase", ["--n-initial", "3"])])
def test_sweep_method_phase_model_has_the_columns_of_the_full_sweep(tmp_path, kind, extra):
    common = ["--kind", kind, "--n-d", "2", "--d-over-lambda-min", "7", "--d-over-lambda-max", "8", *extra]
    full, phase = tmp_path / "full.csv", tmp_path / "phase.csv"
    assert run_verb(SweepVerb, [*common, "--workers", "1", "--revolutions", "2", "--out", str(full)]) == 0
    assert run_verb(SweepVerb, [*common, "--method", "phase-model", "--out", str(phase),
                                "--plot", str(tmp_path / "p.png")]) == 0
    rows_full, rows_phase = list(csv.DictReader(open(full))), list(csv.DictReader(open(phase)))
    assert list(rows_full[0]) == list(rows_phase[0]) and len(rows_full) == len(rows_phase) == 6
    key = "delta_omega_rad_s" if kind == "locking-band" else "phi0_rad"
    assert [(r["d_over_lambda"], r[key]) for r in rows_full] == [(r["d_over_lambda"], r[key]) for r in rows_phase]
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert run_verb(SweepVerb, [*common, "--method", "phase-model", "--method-torques", "direct",
                                "--out", str(phase)]) == 2
