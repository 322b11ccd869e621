"""H_1 - Y_1 of complex argument against an independent mpmath evaluation.

Here: the points where the evaluation changes method, and general properties.
The arguments the force needs (all four roots, r in 0.5..100 mm, f in
40..150 Hz) are checked value by value in test_wave_force.py.

mpmath evaluates struveh and bessely separately at >= 100 digits, raised by the
number of digits the subtraction cancels (|Im z| / ln 10), so at least 30
correct digits survive: a trustworthy, slow reference.
"""

import math

import mpmath
import numpy as np
import pytest
from spinner_sim.special import h1_minus_y1, h_minus1_plus_y1


def mp_h1_minus_y1(z: complex) -> mpmath.mpc:
    """H_1(z) - Y_1(z) by mpmath, principal branch, >= 100 digits."""
    digits = max(100, 30 + int(abs(z.imag) / math.log(10)) + 1)
    with mpmath.workdps(digits):
        zz = mpmath.mpc(z)
        return mpmath.struveh(1, zz) - mpmath.bessely(1, zz)


# Points where the evaluation switches method (|z| = 5, 40), the imaginary axis,
# both sides of the cut on the negative real axis, and a large |Im z|.
EDGE_ARGUMENTS = np.array(
    [
        4.999 * np.exp(0.3j),
        5.001 * np.exp(0.3j),
        5.001j,
        -5.001j,
        39.99 * np.exp(-1.2j),
        40.01 * np.exp(-1.2j),
        -7.0 + 1e-9j,
        -7.0 - 1e-9j,
        -30.0 + 20.0j,
        0.3 - 0.2j,
        12.0 + 0.0j,
        60.0 - 200.0j,
    ]
)


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    return np.array([mp_h1_minus_y1(complex(z)) for z in EDGE_ARGUMENTS], dtype=object)


def test_h1_minus_y1_matches_mpmath_across_method_boundaries(reference):
    got = h1_minus_y1(EDGE_ARGUMENTS)
    want = np.array([complex(v) for v in reference])
    err = np.abs(got - want)
    # -7 +- 0i: K_1(7) and the Hankel term cancel to 1/15 of their size
    assert np.all(err <= 2e-14 * np.maximum(np.abs(want), 2 / np.pi)), EDGE_ARGUMENTS[np.argmax(err)]


def test_h_minus1_plus_y1_keeps_relative_accuracy_where_it_is_small(reference):
    got = h_minus1_plus_y1(EDGE_ARGUMENTS)
    with mpmath.workdps(60):
        want = np.array([complex(2 / mpmath.pi - v) for v in reference])
    rel = np.abs(got - want) / np.abs(want)
    assert np.max(rel) < 1e-12, EDGE_ARGUMENTS[np.argmax(rel)]


def test_shape_is_kept_and_conjugate_symmetry_holds():
    z = np.array([[0.5 + 0.7j, 8.0 - 3.0j], [-20.0 + 1.0j, 100.0 + 150.0j]])
    got = h1_minus_y1(z)
    assert got.shape == z.shape
    np.testing.assert_allclose(h1_minus_y1(np.conj(z)), np.conj(got), rtol=1e-15, atol=0)
    np.testing.assert_allclose(h_minus1_plus_y1(z), 2 / np.pi - got, rtol=0, atol=1e-15)


def test_large_argument_tends_to_two_over_pi():
    z = np.array([1e3, 1e4 * np.exp(1.0j)])
    np.testing.assert_allclose(h_minus1_plus_y1(z), -2 / (np.pi * z**2), rtol=1e-5)


@pytest.mark.parametrize("bad", [0.0, np.nan, complex(np.inf, 0.0)])
def test_pole_and_non_finite_arguments_raise(bad):
    with pytest.raises(ValueError, match="z"):
        h1_minus_y1(np.array([1.0, bad]))


@pytest.mark.parametrize("x", [-3.0, -12.0])
def test_negative_real_axis_takes_the_upper_side_of_the_cut(x):
    upper, signed_zero = h1_minus_y1(np.array([complex(x, 0.0), complex(x, -0.0)]))
    assert upper == signed_zero
    assert abs(upper - complex(mp_h1_minus_y1(complex(x, 0.0)))) < 1e-14
    assert abs(upper - h1_minus_y1(np.array([complex(x, 1e-12)]))[0]) < 1e-11


def mp_h0_minus_y0(z: complex) -> complex:
    """H_0(z) - Y_0(z) by mpmath, principal branch, enough digits for the cancellation."""
    digits = max(60, 30 + int(abs(z.imag) / math.log(10)) + 1)
    with mpmath.workdps(digits):
        zz = mpmath.mpc(z)
        return complex(mpmath.struveh(0, zz) - mpmath.bessely(0, zz))


def test_h0_minus_y0_matches_mpmath_across_method_boundaries():
    from spinner_sim.special import h0_minus_y0

    rng = np.random.default_rng(3)
    random = np.exp(rng.uniform(-2.0, 5.0, 40)) * np.exp(1j * rng.uniform(-np.pi, np.pi, 40))
    z = np.concatenate([EDGE_ARGUMENTS, random])
    want = np.array([mp_h0_minus_y0(complex(v)) for v in z])
    err = np.abs(h0_minus_y0(z) - want)
    assert np.all(err <= 1e-12 * np.maximum(np.abs(want), 1e-2)), z[np.argmax(err)]


def test_h0_minus_y0_has_the_derivative_of_the_force_kernel():
    from spinner_sim.special import h0_minus_y0

    z = np.array([2.0 + 1.0j, 10.0 - 2.0j, -8.0 + 3.0j, -30.0 - 5.0j, 50.0 + 5.0j])
    h = 1e-5
    numeric = (h0_minus_y0(z + h) - h0_minus_y0(z - h)) / (2 * h)
    np.testing.assert_allclose(numeric, h_minus1_plus_y1(z), rtol=1e-8)
    with pytest.raises(ValueError, match="logarithmic"):
        h0_minus_y0(np.array([0.0]))
