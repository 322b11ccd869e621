"""The point-source wave force: dispersion, exact evaluation against mpmath, table."""

import math
from dataclasses import dataclass

import mpmath
import numpy as np
import pytest
from spinner_sim.special import h1_minus_y1, h_minus1_plus_y1
from spinner_sim.wave_force import (
    ALPHA,
    DriveFluid,
    PointSourceForce,
    dispersion_roots,
    wave_force_scale_g_mm_s2,
    wave_scales,
)

POINT_MASS_G = 0.64 / 190.0  # I / sum |r_i|^2 of the reference skeleton is of this order
FREQUENCIES_HZ = (40.0, 90.0, 150.0)
# r = 0.5 mm is where |F| peaks on [0.5, 100] mm at every drive frequency.
DISTANCES_MM = (0.5, 3.0, 28.0, 100.0)


def make_force(f_hz: float = 90.0, gamma_g: float = 1.6) -> PointSourceForce:
    return PointSourceForce(f_hz=f_hz, gamma_g=gamma_g, point_mass_g=POINT_MASS_G)


@dataclass(frozen=True)
class MpReference:
    """mpmath evaluation of F / F_wave at DISTANCES_MM for one drive frequency."""

    z: np.ndarray  # (n_r, 4) arguments -k_p k_c r
    h1_minus_y1: np.ndarray  # (n_r, 4) H_1(z) - Y_1(z)
    h_minus1_plus_y1: np.ndarray  # (n_r, 4) 2/pi - (H_1(z) - Y_1(z)), rounded once
    dimensionless: np.ndarray  # (n_r,) F / F_wave


def mp_reference(eps: float, beta: float, k_c: float) -> MpReference:
    """Roots by mpmath.polyroots, H_1 - Y_1 by mpmath.struveh - mpmath.bessely at
    >= 100 digits plus the digits the subtraction cancels (|Im z| / ln 10)."""
    with mpmath.workdps(40):
        roots = mpmath.polyroots([-1, beta, 2j * eps, 1, eps**2], maxsteps=200, extraprec=200, asc=True)
    zs, k1s, gs, totals = [], [], [], []
    for r_mm in DISTANCES_MM:
        total = mpmath.mpf(0)
        for k in roots:
            z = -k * k_c * r_mm
            digits = max(100, 30 + int(abs(float(mpmath.im(z))) / math.log(10)) + 1)
            with mpmath.workdps(digits):
                k1 = mpmath.struveh(1, z) - mpmath.bessely(1, z)
                d = 1 + beta / (3 * k**2) + mpmath.mpf(4) / 3 * 1j * eps / k + mpmath.mpf(4) / 3 * eps**2 * k
                g = 2 / mpmath.pi - k1
                total += mpmath.re(k * g / d)
            zs.append(complex(z))
            k1s.append(complex(k1))
            gs.append(complex(g))
        totals.append(float(total))
    shape = (len(DISTANCES_MM), 4)
    return MpReference(np.reshape(zs, shape), np.reshape(k1s, shape), np.reshape(gs, shape), np.array(totals))


@pytest.fixture(scope="module")
def mp_refs() -> dict[float, MpReference]:
    out = {}
    for f_hz in FREQUENCIES_HZ:
        s = make_force(f_hz).scales
        out[f_hz] = mp_reference(s.eps, s.beta, s.k_c_per_mm)
    return out


@pytest.mark.parametrize("f_hz", FREQUENCIES_HZ)
def test_exact_force_matches_mpmath_to_1e_9_of_max(f_hz, mp_refs):
    psf = make_force(f_hz)
    want = mp_refs[f_hz].dimensionless * psf.f_wave_g_mm_s2
    got = psf.exact(np.array(DISTANCES_MM))
    assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))
    # tighter, per value: relative to the size of the four terms of the sum
    k = psf.roots
    d = 1 + psf.beta / (3 * k**2) + 4j * psf.eps / (3 * k) + 4 * psf.eps**2 * k / 3
    terms = k * h_minus1_plus_y1(np.multiply.outer(DISTANCES_MM, -k * psf.k_c_per_mm)) / d
    term_scale = np.sum(np.abs(terms), axis=1) * psf.f_wave_g_mm_s2
    assert np.all(np.abs(got - want) <= 1e-13 * term_scale)


def test_h1_minus_y1_matches_mpmath_at_every_force_argument(mp_refs):
    z = np.concatenate([ref.z.ravel() for ref in mp_refs.values()])
    want = np.concatenate([ref.h1_minus_y1.ravel() for ref in mp_refs.values()])
    # the sample reaches the hard regions named in MODEL_NOTES
    assert np.max(np.abs(z.imag)) > 200.0
    assert np.min(z.real) < -200.0
    assert np.max(np.abs(z)) > 1e4
    assert np.min(np.abs(z)) < 1.0
    rel = np.abs(h1_minus_y1(z) - want) / np.abs(want)
    assert np.max(rel) <= 2e-14, z[np.argmax(rel)]
    # and the small difference the force uses keeps its relative accuracy
    g_want = np.concatenate([ref.h_minus1_plus_y1.ravel() for ref in mp_refs.values()])
    g_rel = np.abs(h_minus1_plus_y1(z) - g_want) / np.abs(g_want)
    assert np.max(g_rel) <= 1e-12, z[np.argmax(g_rel)]


@pytest.mark.parametrize("f_hz", [40.0, 70.0, 90.0, 150.0])
def test_dispersion_roots_solve_the_authors_polynomial(f_hz):
    s = wave_scales(DriveFluid(f_hz=f_hz, gamma_g=1.0))
    roots = dispersion_roots(s.eps, s.beta)
    assert roots.shape == (4,)
    terms = np.stack([s.eps**2 * roots**4, roots**3, 2j * s.eps * roots**2, s.beta * roots, -np.ones(4)])
    residual = np.abs(terms.sum(axis=0)) / np.abs(terms).sum(axis=0)
    assert np.all(residual < 1e-14)
    # the four roots are distinct: one strongly damped ~ -1/eps^2, one propagating with Re k > 0
    assert np.min(np.abs(roots[:, None] - roots[None, :]) + np.eye(4)) > 0.1
    assert roots.real.min() == pytest.approx(-1 / s.eps**2, rel=0.05)
    assert np.sum(roots.real > 0) == 1


@pytest.mark.parametrize(("f_hz", "wavelength_mm"), [(90.0, 3.5625), (70.0, 4.212)])
def test_wavelength_matches_model_notes(f_hz, wavelength_mm):
    assert make_force(f_hz).wavelength_mm == pytest.approx(wavelength_mm, abs=5e-4)


def test_scales_follow_the_paper_definitions():
    psf = make_force(90.0)
    omega = 2 * math.pi * 90.0
    k_c = (0.0011495 * omega**2 / 67.0) ** (1 / 3)
    assert psf.k_c_per_mm == pytest.approx(k_c, rel=1e-15)
    assert psf.l_c_mm == pytest.approx(math.sqrt(67.0 / (0.0011495 * 9810.0)), rel=1e-15)
    assert psf.eps == pytest.approx(2 * (0.01 / 0.0011495) * k_c**2 / omega, rel=1e-15)
    assert psf.beta == pytest.approx(1 / (k_c * psf.l_c_mm) ** 2, rel=1e-15)


def test_force_scales_with_gamma_squared():
    r = np.linspace(0.5, 100.0, 301)
    strong, weak = make_force(gamma_g=1.6), make_force(gamma_g=0.8)
    np.testing.assert_allclose(strong.exact(r), 4.0 * weak.exact(r), rtol=1e-14, atol=0)
    f_wave = wave_force_scale_g_mm_s2(
        alpha=ALPHA,
        point_mass_g=POINT_MASS_G,
        gamma_mm_s2=1.6 * 9810.0,
        k_c_per_mm=strong.k_c_per_mm,
        sigma_g_s2=67.0,
    )
    assert strong.f_wave_g_mm_s2 == pytest.approx(f_wave, rel=1e-15)
    assert f_wave == pytest.approx(ALPHA**2 * POINT_MASS_G**2 * (1.6 * 9810.0) ** 2 * strong.k_c_per_mm / (24 * 67.0))
    table = strong.table(20.0, 36.0)
    inside = r[(r >= 20.0) & (r <= 36.0)]
    np.testing.assert_allclose(
        table.scaled(0.25)(inside), weak.table(20.0, 36.0)(inside), rtol=0, atol=1e-12 * table.max_abs_force
    )


def test_far_field_oscillates_with_the_propagating_wave_number():
    psf = make_force(90.0)
    r = np.linspace(40.0, 80.0, 40001)
    f = psf.exact(r)
    crossings = np.count_nonzero(np.signbit(f[1:]) != np.signbit(f[:-1]))
    k_wave = psf.k_c_per_mm * psf.roots.real.max()
    assert abs(crossings - 40.0 * k_wave / math.pi) <= 1.5


@pytest.mark.parametrize(("r_min", "r_max", "f_hz"), [(16.0, 40.0, 90.0), (0.5, 100.0, 150.0), (5.0, 20.0, 40.0)])
def test_table_error_is_measured_and_within_1e_7_of_max(r_min, r_max, f_hz):
    psf = make_force(f_hz)
    table = psf.table(r_min, r_max)
    assert table.max_rel_error_of_max <= 1e-7
    assert table.max_rel_error_of_max == pytest.approx(table.max_abs_error / table.max_abs_force)
    r = np.random.default_rng(3).uniform(r_min, r_max, 4000)
    r = np.concatenate([r, [r_min, r_max]])
    exact = psf.exact(r)
    err = np.max(np.abs(table(r) - exact))
    assert err <= 1.05 * table.max_abs_error
    assert table.max_abs_force >= np.max(np.abs(exact)) * (1 - 1e-3)  # sampled on nodes and midpoints
    nodes = table.grid_start_mm + table.step_mm * np.arange(table.n_nodes)
    on_grid = nodes[(nodes >= r_min) & (nodes <= r_max)]
    np.testing.assert_allclose(table(on_grid), psf.exact(on_grid), rtol=0, atol=1e-14 * table.max_abs_force)


def test_table_refuses_distances_outside_its_range():
    table = make_force().table(16.0, 40.0)
    with pytest.raises(ValueError, match="outside the table range"):
        table(np.array([20.0, 40.5]))
    with pytest.raises(ValueError, match="outside the table range"):
        table(np.array([np.nan]))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"f_hz": float("nan")}, "f_hz"),
        ({"f_hz": -90.0}, "f_hz"),
        ({"f_hz": 0.0}, "f_hz"),
        ({"gamma_g": -1.0}, "gamma_g"),
        ({"gamma_g": float("inf")}, "gamma_g"),
        ({"point_mass_g": 0.0}, "point_mass_g"),
        ({"sigma_g_s2": -67.0}, "sigma_g_s2"),
        ({"mu_g_mm_s": float("nan")}, "mu_g_mm_s"),
    ],
)
def test_bad_drive_or_fluid_raises_a_clear_error(kwargs, field):
    args = {"f_hz": 90.0, "gamma_g": 1.6, "point_mass_g": POINT_MASS_G} | kwargs
    with pytest.raises(ValueError, match=field):
        PointSourceForce(**args)


@pytest.mark.parametrize("bad_r", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_distance_raises_a_clear_error(bad_r):
    with pytest.raises(ValueError, match="r_mm"):
        make_force().exact(np.array([1.0, bad_r]))


@pytest.mark.parametrize(("r_min", "r_max"), [(0.0, 10.0), (10.0, 10.0), (20.0, 10.0), (1.0, float("nan"))])
def test_bad_table_range_raises_a_clear_error(r_min, r_max):
    with pytest.raises(ValueError, match="r_m"):
        make_force().table(r_min, r_max)


def test_dispersion_roots_reject_zero_viscosity():
    with pytest.raises(ValueError, match="eps"):
        dispersion_roots(0.0, 0.05)
