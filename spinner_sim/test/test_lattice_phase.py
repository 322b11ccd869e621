"""The lattice phase model: pairwise averaged coupling, independent of the pair axis, against the full model."""

import math

import numpy as np
import pytest
from spinner_common.phase import fold_phase, locked_mode
from spinner_sim.dynamics import SpinnerModel
from spinner_sim.lattice_phase import integrate, lattice_atlas, lattice_phase_model
from spinner_sim.pair_map import PERIOD_RAD
from spinner_sim.params import Integrator, SimParams, Spinner
from spinner_sim.phase_model import pair_phase_model

BASE = SimParams()


def test_a_two_spinner_lattice_is_the_pair_phase_model():
    pm = pair_phase_model(BASE, 28.0, order=1)
    lm = lattice_phase_model(BASE, np.array([[0.0, 0.0], [28.0, 0.0]]), np.array([0.19, 0.2]), order=1)
    for phi in np.linspace(0.0, PERIOD_RAD, 9):
        rates = lm.rates(np.array([0.4, 0.4 + phi]))
        assert rates[1] - rates[0] == pytest.approx(0.01 + float(pm.h_rad_s(phi)), abs=1e-15)


def test_the_averaged_coupling_does_not_depend_on_the_pair_axis():
    """The direct torques of a pair on a 60-degree axis, averaged over the common rotation, are the x-axis pair's S.

    Bound 1e-6 of max|S|: the map's and the force table's errors (as for H in test_phase_model).
    """
    pm = pair_phase_model(BASE, 28.0, order=1)
    axis = math.radians(60.0)
    centres = 14.0 * np.array([[-math.cos(axis), -math.sin(axis)], [math.cos(axis), math.sin(axis)]])
    model = SpinnerModel(BASE.replace(spinners=tuple(Spinner(position_mm=tuple(c)) for c in centres)))
    psi = PERIOD_RAD * np.arange(48) / 48
    phi = np.linspace(0.0, PERIOD_RAD, 13)
    coef = BASE.tau_nu_s / BASE.inertia_g_mm2
    mean = np.array([model.torques(np.column_stack([psi, psi + p])).mean(axis=0) for p in phi]) * coef
    expected = pm.speed_shift_rad_s(phi).T
    assert np.max(np.abs(expected)) > 1e-3
    assert np.max(np.abs(mean - expected)) <= 1e-6 * np.max(np.abs(expected))


def test_three_spinners_on_a_line_end_in_the_full_models_bond_modes():
    """From theta = (0, 0.8, 0.3), 28 mm apart: the second-order lattice model and the full model (map, 8
    revolutions) end with the same mode for every pair (the full model: 1-2 and 1-3 anti-phase, 2-3 in-phase)."""
    theta0 = (0.0, 0.8, 0.3)
    t_end = 8 * 2 * math.pi / 0.19
    spinners = tuple(Spinner(position_mm=(28.0 * k, 0.0), theta0_rad=t) for k, t in enumerate(theta0))
    full = SpinnerModel(BASE.replace(spinners=spinners, integrator=Integrator(t_end_s=t_end, sample_hz=3.0)),
                        torques="map").simulate()
    lm = lattice_phase_model(BASE, np.array([s.position_mm for s in spinners]), np.full(3, 0.19), order=2)
    _t, theta = integrate(lm, np.array(theta0), t_end)
    window = round(2 * math.pi / 0.19 * 3.0)
    for a, b in ((0, 1), (0, 2), (1, 2)):
        modes = [locked_mode(float(fold_phase(np.mean(th[-window:, b] - th[-window:, a]))))
                 for th in (full.theta_rad, theta)]
        assert modes[0] == modes[1], (a, b, modes)


def test_lattice_atlas_rows():
    rows = lattice_atlas(BASE, "hexagonal", [7], [7.0, 8.0], revolutions=4.0, seeds=(0, 1), workers=1,
                         progress=False)
    assert [(r["d_over_lambda"], r["seed"]) for r in rows] == [(7.0, 0), (7.0, 1), (8.0, 0), (8.0, 1)]
    for r in rows:
        assert r["bonds"] == 12 == sum(r[k] for k in ("bonds_in_phase", "bonds_anti_phase", "bonds_intermediate",
                                                       "bonds_drift"))
        assert 0.0 <= r["order_parameter"] <= 1.0 + 1e-12
    with pytest.raises(ValueError, match="n = 2 is outside"):
        lattice_atlas(BASE, "ring", [2], [7.0], workers=1, progress=False)
