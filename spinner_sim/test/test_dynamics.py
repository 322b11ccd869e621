"""The N-spinner model: vectorised torques, integration, and the paper's behaviours (MODEL_NOTES.md)."""

import dataclasses
import math

import numpy as np
import pytest
from spinner_common.phase import fold_phase, revolution_window
from spinner_sim.analysis import classify_result, pair_params, wavelength_mm
from spinner_sim.dynamics import SpinnerModel, centre_pairs, cutoff_error_bound
from spinner_sim.geometry import lattice_centres_mm, rotate, skeleton_mm
from spinner_sim.params import Drive, SimParams, Spinner

BASE = SimParams()
MIXED = (
    Spinner((0.0, 0.0), chirality=1),
    Spinner((20.0, 3.0), chirality=-1, design="phase_lock"),
    Spinner((-5.0, 22.0), chirality=1),
)


def naive_torques(model, theta):
    """One point pair at a time, straight from the equations of motion (force values batched)."""
    p = model.params
    points = [
        (np.asarray(s.position_mm), rotate(skeleton_mm(s.design, s.chirality), theta[k]))
        for k, s in enumerate(p.spinners)
    ]
    terms = []  # (spinner a, lever arm u_i, vector from point i to point j)
    for a, (ca, ua) in enumerate(points):
        for b, (cb, ub) in enumerate(points):
            if a != b:
                for i in range(24):
                    for j in range(24):
                        terms.append((a, ua[i], (cb + ub[j]) - (ca + ua[i])))
    force = model.kernel.exact(np.array([math.hypot(*rel) for _, _, rel in terms]))
    tau = np.zeros(p.n)
    for (a, u, rel), f in zip(terms, force, strict=True):
        fx, fy = f * rel / math.hypot(*rel)
        tau[a] += u[0] * fy - u[1] * fx
    return tau


def test_vectorised_torques_equal_a_naive_per_pair_loop():
    theta = np.array([0.3, 1.1, -2.0])
    exact = SpinnerModel(SimParams(spinners=MIXED), force="exact")
    ref = naive_torques(exact, theta)
    assert np.allclose(exact.torques(theta), ref, rtol=1e-12, atol=0)
    table = SpinnerModel(SimParams(spinners=MIXED))
    scale = np.max(np.abs(ref))
    assert np.allclose(table.torques(theta), ref, rtol=0, atol=1e-6 * scale)


def test_compiled_and_numpy_backends_agree():
    rng = np.random.default_rng(1)
    a = SpinnerModel(SimParams(spinners=MIXED), backend="compiled")
    b = SpinnerModel(SimParams(spinners=MIXED), backend="numpy")
    for theta in rng.uniform(-4, 4, size=(5, 3)):
        assert np.allclose(a.torques(theta), b.torques(theta), rtol=1e-12, atol=1e-15)


def test_a_lone_spinner_feels_no_wave_torque_and_relaxes_to_its_free_speed():
    p = SimParams(spinners=(Spinner(omega0_rad_s=0.0),))
    res = SpinnerModel(p).simulate(t_end_s=10.0)
    assert res.omega_rad_s[-1, 0] == pytest.approx(0.19 * (1 - math.exp(-10.0 / 0.53)), rel=1e-3)


def test_reference_run_matches_a_tight_tolerance_run():
    p = BASE.replace(integrator=dataclasses.replace(BASE.integrator, sample_hz=3.0))
    loose = SpinnerModel(p).simulate()
    tight_opts = dataclasses.replace(p.integrator, method="DOP853", rtol=1e-10, atol=1e-12)
    tight = SpinnerModel(p.replace(integrator=tight_opts)).simulate()
    assert loose.success and tight.success
    assert np.max(np.abs(loose.phi_rad - tight.phi_rad)) < 0.01


@pytest.mark.parametrize(("phi0", "target"), [(0.2, 0.0), (0.8, math.pi / 3)])
def test_bistability_at_90_hz_28_mm(phi0, target):
    res = SpinnerModel(pair_params(BASE, 28.0, (0.0, phi0), revolutions=6)).simulate()
    window = revolution_window(res.t_s, 0.19)
    assert abs(fold_phase(np.mean(res.phi_rad[-window:])) - target) < 0.05


def test_amplitude_death_at_five_wavelengths_from_near_anti_phase():
    d = 5.0 * wavelength_mm(BASE)
    dead = SpinnerModel(pair_params(BASE, d, (0.0, 0.9), revolutions=6)).simulate()
    assert classify_result(dead).mode == "amplitude-death"
    assert np.all(np.abs(dead.omega_rad_s[-1]) < 1e-3)
    alive = SpinnerModel(pair_params(BASE, d, (0.0, 0.5), revolutions=6)).simulate()
    assert classify_result(alive).mode != "amplitude-death"
    assert np.all(alive.omega_rad_s[-1] > 0.05)


def test_large_frequency_mismatch_drifts_at_about_the_mismatch():
    res = SpinnerModel(pair_params(BASE, 28.0, (0.0, 0.0), (0.19, 0.15), revolutions=20)).simulate()
    cls = classify_result(res)
    assert cls.mode == "drift"
    assert cls.drift_rate_rad_s == pytest.approx(-0.037, abs=0.004)


@pytest.mark.parametrize("delta_omega", [-0.01, 0.005])
def test_small_frequency_mismatch_locks_over_20_revolutions(delta_omega):
    res = SpinnerModel(pair_params(BASE, 28.0, (0.0, 0.0), (0.19, 0.19 + delta_omega), revolutions=20)).simulate()
    assert classify_result(res).mode != "drift"
    assert np.ptp(res.phi_rad) < 0.5


def test_cutoff_skips_far_pairs_within_the_stated_bound():
    centres = lattice_centres_mm(9, 20.0, "square")
    spinners = tuple(Spinner(tuple(c)) for c in centres)
    full = SpinnerModel(SimParams(spinners=spinners))
    theta = np.random.default_rng(2).uniform(-3, 3, size=(4, 9))
    bounds = []
    for cutoff, n_pairs in ((30.0, 20), (45.0, 34)):  # 12 edges + 8 diagonals; + 6 straight + 8 knight
        cut = SpinnerModel(SimParams(spinners=spinners, cutoff_mm=cutoff), r_range_mm=full.r_range_mm)
        assert len(cut.pairs) == n_pairs
        assert np.array_equal(cut.pairs, centre_pairs(centres, cutoff))
        bound = cutoff_error_bound(cut).torque_g_mm2_s2
        err = np.abs(full.torques(theta) - cut.torques(theta)).max(axis=0)
        assert np.all(err <= bound + 1e-12)
        assert np.all(err[bound > 0] > 1e-9)  # skipped partners did contribute
        bounds.append(bound.max())
    assert bounds[1] < 0.2 * bounds[0]  # the envelope decays with distance


def test_table_range_must_cover_the_pairs():
    with pytest.raises(ValueError, match="r_range_mm"):
        SpinnerModel(BASE, r_range_mm=(20.0, 30.0))


def test_at_70_hz_and_28_mm_with_the_same_displacement_the_model_locks_anti_phase_and_keeps_rotating():
    displacement_mm = 1.6 * 9810.0 / (2 * math.pi * 90.0) ** 2  # a = gamma / omega^2 of the reference
    gamma_g = displacement_mm * (2 * math.pi * 70.0) ** 2 / 9810.0
    base = BASE.replace(drive=Drive(70.0, gamma_g))
    cls = classify_result(SpinnerModel(pair_params(base, 28.0, (0.0, 0.5), revolutions=8)).simulate())
    assert cls.mode == "anti-phase"
    assert cls.mean_speed_rad_s > 0.1


def test_in_phase_wobbles_by_about_0_13_rad_and_anti_phase_is_steady():
    wobble = {}
    for phi0 in (0.2, 0.8):
        res = SpinnerModel(pair_params(BASE, 28.0, (0.0, phi0), revolutions=6)).simulate()
        last = res.phi_rad[-revolution_window(res.t_s, 0.19) :]
        wobble[phi0] = np.ptp(last) / 2
    assert wobble[0.2] == pytest.approx(0.13, abs=0.02)
    assert wobble[0.8] < 1e-6


def test_compiled_kernel_flags_distances_outside_the_table():
    from spinner_sim import fast_torques

    model = SpinnerModel(BASE)
    args = list(model._kernel_args)
    theta = np.array([0.0, 0.8])
    assert fast_torques.wave_torques(theta, *args, np.empty(2)) == -1.0
    args[5] = 30.0  # pretend the table ends at r = 30 mm: the pair reaches ~37 mm
    assert fast_torques.wave_torques(theta, *args, np.empty(2)) > 30.0
