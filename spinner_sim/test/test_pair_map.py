"""Torque maps of fixed spinner pairs and the compiled RK45 ensemble integrator, against the direct sums."""

import dataclasses
import math

import numpy as np
import pytest
from spinner_sim.analysis import pair_params, wavelength_mm
from spinner_sim.dynamics import SpinnerModel
from spinner_sim.geometry import lattice_centres_mm
from spinner_sim.pair_map import PERIOD_RAD, build_pair_map
from spinner_sim.params import Drive, SimParams, Spinner

BASE = SimParams()
LAM = wavelength_mm(BASE)
MIXED = (
    Spinner((0.0, 0.0), chirality=1),
    Spinner((20.0, 3.0), chirality=-1, design="phase_lock"),
    Spinner((-5.0, 22.0), chirality=1),
)


def tight(p, method="RK45", rtol=1e-8, atol=1e-10):
    return p.replace(integrator=dataclasses.replace(p.integrator, method=method, rtol=rtol, atol=atol))


def test_pair_torques_have_the_three_fold_period_the_maps_assume():
    model = SpinnerModel(SimParams(spinners=MIXED))
    theta = np.random.default_rng(3).uniform(-4, 4, size=(6, 3))
    tau = model.torques(theta)
    for k in range(3):
        shifted = theta.copy()
        shifted[:, k] += PERIOD_RAD
        assert np.allclose(model.torques(shifted), tau, rtol=0, atol=1e-12 * np.abs(tau).max())


@pytest.mark.parametrize("d_over_lambda", [4.0, 7.86, 12.0])
def test_mapped_torques_match_the_direct_sum_within_its_own_table_error(d_over_lambda):
    p = pair_params(BASE, d_over_lambda * LAM)
    direct, mapped, exact = SpinnerModel(p), SpinnerModel(p, torques="map"), SpinnerModel(p, force="exact")
    (m,) = mapped.maps.maps
    assert m.rel_error <= 1e-9 and m.max_abs_error > 0.0  # measured, to the default target
    theta = np.random.default_rng(int(d_over_lambda)).uniform(-10, 10, size=(40, 2))
    ref = exact.torques(theta)
    scale = np.abs(ref).max()
    # the direct sum carries its force table's error (1e-7 of max|F|, ~3e-8 of max|tau| here); the map far less
    assert np.abs(direct.torques(theta) - ref).max() < 1e-7 * scale
    assert np.abs(mapped.torques(theta) - ref).max() < 5e-9 * scale


def test_maps_of_identical_bodies_keep_the_exchange_symmetry_to_rounding():
    """At phi = pi/3 a half turn swaps the two spinners: tau_1 = tau_2 exactly, as the direct sums keep it."""
    p = pair_params(BASE, 7.4 * LAM)
    theta = np.array([[t, t + math.pi / 3] for t in np.linspace(-40.0, 40.0, 9)])
    for model in (SpinnerModel(p), SpinnerModel(p, torques="map")):
        tau = model.torques(theta)
        assert np.abs(tau[:, 0] - tau[:, 1]).max() < 1e-13 * np.abs(tau).max()  # theta + pi/3 rounds at ~1e-14
    mixed = SpinnerModel(SimParams(spinners=MIXED[:2]), torques="map")  # opposite chiralities: no such symmetry
    assert mixed.maps.maps[0].rel_error <= 1e-9


def test_a_tighter_target_takes_more_harmonics_and_an_unreachable_one_is_refused():
    model = SpinnerModel(pair_params(BASE, 6.0 * LAM))
    sample = model._pair_sampler(0)
    coarse, fine = build_pair_map(sample, 1e-5), build_pair_map(sample, 1e-10)
    assert coarse.harmonics < fine.harmonics and coarse.n_grid == 2 * coarse.harmonics + 1
    assert coarse.rel_error <= 1e-5 and fine.rel_error <= 1e-10 < coarse.rel_error
    with pytest.raises(ValueError, match="rel_tol"):
        build_pair_map(sample, 1e-17)
    with pytest.raises(ValueError, match="rel_tol"):
        build_pair_map(sample, 0.0)


def test_one_map_per_distinct_pair_geometry():
    lattice = tuple(Spinner(tuple(c)) for c in lattice_centres_mm(9, 20.0, "square"))
    square = SpinnerModel(SimParams(spinners=lattice, cutoff_mm=30.0), torques="map")
    assert len(square.pairs) == 20 and len(square.maps.maps) == 4  # offsets (20, 0), (0, 20), (20, 20), (-20, 20)
    mixed = SpinnerModel(SimParams(spinners=MIXED), torques="map")
    assert len(mixed.maps.maps) == 3
    for model, n in ((square, 9), (mixed, 3)):
        theta = np.random.default_rng(n).uniform(-3, 3, size=(5, n))
        direct = SpinnerModel(model.params).torques(theta)
        assert model.torques(theta).shape == (5, n)
        assert np.abs(model.torques(theta) - direct).max() < 1e-7 * np.abs(direct).max()


@pytest.mark.parametrize(("theta0", "speeds", "revolutions"), [((0.0, 0.2), None, 6), ((0.0, 0.8), None, 6),
                                                              ((0.0, 0.0), (0.19, 0.15), 20)])
def test_full_trajectories_with_maps_follow_the_direct_sums_within_1e_6_rad(theta0, speeds, revolutions):
    """In-phase, anti-phase and drifting runs at d = 28 mm, integrated tightly (the difference is the map's).

    At the paper's loose RK45 tolerance the comparison would measure the integrator instead: changing the
    right-hand side by as little as 1e-15 relative changes its accepted steps after a while, and the two
    runs then differ by the integration error (~1e-3 rad).
    """
    p = tight(pair_params(BASE, 28.0, theta0, speeds, revolutions=revolutions))
    direct = SpinnerModel(p).simulate()
    mapped = SpinnerModel(p, torques="map").simulate()
    assert direct.success and mapped.success and np.array_equal(direct.t_s, mapped.t_s)
    assert np.max(np.abs(mapped.phi_rad - direct.phi_rad)) < 1e-6


def _rounding_spread(model, p, t_eval):
    """How far the reference moves when its initial angles move by a rounding-sized amount (rad, rad/s).

    The largest change of theta and omega over the samples when either initial angle moves by 1e-13 or
    1e-12 rad (~10-100 ulp of the ~100 rad the angles reach): what the flow and the step-size controller
    make of a rounding difference, on this CPU, in this run.
    """
    y0 = model.initial_state()
    base = model._solve_ivp(p, model.rhs, y0, p.integrator.t_end_s, t_eval)
    spread_theta = spread_omega = 0.0
    for k in range(2):
        for delta in (1e-13, 1e-12):
            y = y0.copy()
            y[k] += delta
            moved = model._solve_ivp(p, model.rhs, y, p.integrator.t_end_s, t_eval)
            spread_theta = max(spread_theta, np.abs(moved.theta_rad - base.theta_rad).max())
            spread_omega = max(spread_omega, np.abs(moved.omega_rad_s - base.omega_rad_s).max())
    return base, spread_theta, spread_omega


@pytest.mark.parametrize(("theta0", "speeds"), [((0.0, 0.2), None), ((0.0, 0.0), (0.19, 0.15))])
def test_compiled_rk45_takes_the_steps_of_solve_ivp_on_the_same_right_hand_side(theta0, speeds):
    """The compiled integrator is scipy's RK45 transcribed: the same steps, the same numbers up to rounding.

    Only the order of floating-point sums differs (numba's loops against numpy's and OpenBLAS's kernels,
    which differ between CPUs), so the claim on the numbers is: (1) over the first 10 s, before the flow
    amplifies anything, they agree to rounding (measured 1e-14 rad); (2) over the whole run they differ
    by no more than 10x what the reference itself makes of a rounding-sized change of its initial angles
    (:func:`_rounding_spread`). In the drifting case the flow amplifies a 1e-14 rad change to ~1e-5 rad
    over 660 s (measured here: the two paths differ by 1e-6 to 1e-5 rad depending on the CPU target), so
    a fixed bound such as 1e-6 rad holds on one CPU's rounding only. A transcription error would change
    the evaluation count and the samples by the integrator's own error (rtol 1e-3: ~0.1 rad here).
    """
    p = pair_params(BASE, 28.0, theta0, speeds, revolutions=20)
    model = SpinnerModel(p, torques="map")
    compiled = model.simulate()
    reference, spread_theta, spread_omega = _rounding_spread(model, p, compiled.t_s)
    assert compiled.nfev == reference.nfev  # the same accepted and rejected steps
    early = compiled.t_s <= 10.0
    assert np.abs(compiled.theta_rad[early] - reference.theta_rad[early]).max() < 1e-12
    assert np.abs(compiled.theta_rad - reference.theta_rad).max() <= 10 * spread_theta + 1e-12
    assert np.abs(compiled.omega_rad_s - reference.omega_rad_s).max() <= 10 * spread_omega + 1e-12


def test_compiled_rk45_respects_max_step_and_custom_samples():
    p = pair_params(BASE, 28.0, (0.0, 0.5), revolutions=2)
    p = p.replace(integrator=dataclasses.replace(p.integrator, max_step_s=0.5))
    model = SpinnerModel(p, torques="map")
    t_eval = np.linspace(0.0, 30.0, 7)
    compiled = model.simulate(t_end_s=30.0, t_eval_s=t_eval)
    reference = model._solve_ivp(p, model.rhs, model.initial_state(), 30.0, t_eval)
    assert compiled.nfev == reference.nfev >= 6 * 60  # 30 s in steps of at most 0.5 s
    assert np.abs(compiled.theta_rad - reference.theta_rad).max() < 1e-12
    with pytest.raises(ValueError, match="t_eval_s"):
        model.simulate(t_end_s=30.0, t_eval_s=np.array([0.0, 31.0]))


def test_an_ensemble_is_its_runs_integrated_one_by_one_and_scales_with_gamma_squared():
    speeds = [(0.19, 0.19 + dw) for dw in (-0.02, 0.0, 0.01)]
    runs = [pair_params(BASE, 25.0, (0.0, 0.3 * k), sp, revolutions=3) for k, sp in enumerate(speeds)]
    runs.append(pair_params(BASE.replace(drive=Drive(90.0, 1.2)), 25.0, (0.0, 0.4), revolutions=3))
    model = SpinnerModel(runs[0], torques="map")
    together = model.simulate_ensemble(runs)
    for p, res in zip(runs[:3], together[:3], strict=True):
        alone = SpinnerModel(p, torques="map").simulate()
        assert res.params is p and res.nfev == alone.nfev and np.array_equal(res.theta_rad, alone.theta_rad)
    at_gamma = SpinnerModel(runs[3], torques="map").simulate()
    assert np.abs(together[3].phi_rad - at_gamma.phi_rad).max() < 1e-9
    direct = SpinnerModel(runs[0]).simulate_ensemble(runs[:2])  # the direct path: one solve_ivp per run
    assert [r.nfev for r in direct] == [SpinnerModel(p).simulate().nfev for p in runs[:2]]
    with pytest.raises(ValueError, match="differs from the model"):
        model.simulate_ensemble([pair_params(BASE, 26.0, revolutions=3)])


def test_maps_with_dop853_or_without_samples_go_through_solve_ivp():
    p = pair_params(BASE, 28.0, (0.0, 0.5), revolutions=1)
    steps = p.replace(integrator=dataclasses.replace(p.integrator, sample_hz=None))
    res = SpinnerModel(steps, torques="map").simulate()
    ref = SpinnerModel(steps).simulate()
    assert res.success and res.t_s.size == ref.t_s.size  # the solver's own steps
    dop = SpinnerModel(tight(p, "DOP853", 1e-9, 1e-11), torques="map")
    (out,) = dop.simulate_ensemble([dop.params])
    assert out.success and out.message.startswith("The solver successfully")
    assert np.abs(out.phi_rad - SpinnerModel(dop.params).simulate().phi_rad).max() < 1e-6
    assert math.isfinite(out.wall_s)
