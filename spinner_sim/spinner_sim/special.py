"""Struve-minus-Neumann function K_1(z) = H_1(z) - Y_1(z) of complex argument.

The point-source wave force needs K_1 at arguments z = -k_p k_c r that reach
|Im z| ~ 250 (and |z| ~ 2e4); H_1 and Y_1 each grow like e^{|Im z|} there
while their difference stays O(1), so subtracting separately computed values
loses every digit. Here K_1 is evaluated directly, on the principal branch
(cut along the negative real axis, as for Y_1 in scipy, MATLAB and mpmath),
with a relative error below ~4e-14 (typically a few 1e-15; the largest where
K_1(-z) and the Hankel term below partly cancel), measured against mpmath in
test/test_special.py and test/test_wave_force.py:

* |z| <= 5: the power series of H_1 (DLMF 11.2.1; A&S 12.1.3) minus that of
  Y_1 (DLMF 10.8.1, n = 1), principal logarithm. The terms reach at most a few
  tens of times the result (near the imaginary axis): under two digits lost.
* Re z < 0, |z| > 5: the connection formula, from H_1(-z) = H_1(z) (DLMF
  §11.4; A&S 12.1.18: H_nu(z e^{m pi i}) = e^{m(nu+1) pi i} H_nu(z)) and the continuation
  of Y_1 (DLMF 10.11.2 with integer order) with H^(1,2) = J +- i Y (DLMF 10.4.3):
      K_1(z) = K_1(-z) + 2i H^(2)_1(-z)   for Im z >= 0,
      K_1(z) = K_1(-z) - 2i H^(1)_1(-z)   for Im z < 0.
  The Hankel term (scipy.special.hankel1/2, AMOS) is the outgoing capillary
  wave; it is exponentially small when |Im z| is large.
* Re z >= 0, 5 < |z| < 40: the Laplace-type integral (DLMF 11.5.2, nu = 1)
      K_1(z) - 2/pi = (2z/pi) int_0^inf e^{-zt} (sqrt(1 + t^2) - 1) dt,
  with the path t = s e^{-i ph(z)/2} (half-way between the direction in which
  z t is real and the branch points t = +-i), by Gauss-Laguerre quadrature
  (32 nodes for |z| >= 10, 48 below, 80 where |ph z| > 70 degrees).
* Re z >= 0, |z| >= 40: the asymptotic expansion (DLMF 11.6.1; A&S 12.1.29; nu = 1)
      K_1(z) - 2/pi ~ (2/pi) sum_{k>=1} binom(1/2, k) (2k)! z^{-2k},
  truncated after 20 terms (the smallest term is ~e^{-|z|} < 1e-17).

Because the force needs H_{-1}(z) + Y_1(z) = 2/pi - K_1(z) (the recurrence
H_{nu-1} + H_{nu+1} = (2 nu/z) H_nu + (z/2)^nu / (sqrt(pi) Gamma(nu + 3/2)),
DLMF §11.4, at nu = 0 gives H_{-1} = 2/pi - H_1), which tends to zero like 2/(pi z^2), that
difference is also offered directly, computed without cancellation.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special as sp

__all__ = ["h0_minus_y0", "h1_minus_y1", "h_minus1_plus_y1"]

_TWO_OVER_PI = 2.0 / math.pi

_SERIES_MAX_ABS = 5.0
_ASYMPTOTIC_MIN_ABS = 40.0
_SERIES_TERMS = 30
_ASYMPTOTIC_TERMS = 20
# Gauss-Laguerre nodes for an error < ~1e-14: 32 for |z| >= 10 and |ph z| <= 70 degrees,
# 48 for smaller |z| at those phases, 80 beyond 70 degrees.
_LAGUERRE_NODES_FEW = 32
_LAGUERRE_NODES_NEAR = 48
_LAGUERRE_NODES_FAR = 80
_NEAR_PHASE_MAX = math.radians(70.0)
_FEW_NODES_MIN_ABS = 10.0

# Power-series coefficients in u = -z^2/4 (k = 0 .. _SERIES_TERMS-1):
#   H_1(z) = (z/2)^2 sum_k u^k / (Gamma(k+3/2) Gamma(k+5/2))          (DLMF 11.2.1)
#   J_1(z) = (z/2)   sum_k u^k / (k! (k+1)!)                            (DLMF 10.2.2)
#   Y_1(z) = -2/(pi z) + (2/pi) ln(z/2) J_1(z)
#            - (z/(2 pi)) sum_k (psi(k+1) + psi(k+2)) u^k / (k! (k+1)!) (DLMF 10.8.1)
_k = np.arange(_SERIES_TERMS, dtype=float)
_H1_COEF = np.exp(-sp.gammaln(_k + 1.5) - sp.gammaln(_k + 2.5))
_J1_COEF = np.exp(-sp.gammaln(_k + 1.0) - sp.gammaln(_k + 2.0))
_Y1_PSI_COEF = (sp.digamma(_k + 1.0) + sp.digamma(_k + 2.0)) * _J1_COEF
del _k

# Asymptotic coefficients binom(1/2, k) (2k)! for k = 1 .. _ASYMPTOTIC_TERMS (DLMF 11.6.1).
_ASYMPTOTIC_COEF = np.array([sp.binom(0.5, k) * math.factorial(2 * k) for k in range(1, _ASYMPTOTIC_TERMS + 1)])

# Order 0 (for the wave height, K_0 = H_0 - Y_0), in u = -z^2/4 (DLMF 11.2.1, 10.2.2, 10.8.2):
#   H_0(z) = (z/2) sum_k u^k / Gamma(k+3/2)^2,   J_0(z) = sum_k u^k / (k!)^2,
#   Y_0(z) = (2/pi) ln(z/2) J_0(z) - (2/pi) sum_k psi(k+1) u^k / (k!)^2;
# asymptotically K_0(z) ~ (2/pi) sum_{k>=0} binom(-1/2, k) (2k)! z^{-2k-1} (DLMF 11.6.1, nu = 0).
_k = np.arange(_SERIES_TERMS, dtype=float)
_H0_COEF = np.exp(-2.0 * sp.gammaln(_k + 1.5))
_J0_COEF = np.exp(-2.0 * sp.gammaln(_k + 1.0))
_Y0_PSI_COEF = sp.digamma(_k + 1.0) * _J0_COEF
del _k
_ASYMPTOTIC_COEF_0 = np.array([sp.binom(-0.5, k) * math.factorial(2 * k) for k in range(_ASYMPTOTIC_TERMS + 1)])

_LAGUERRE_FEW = np.polynomial.laguerre.laggauss(_LAGUERRE_NODES_FEW)
_LAGUERRE_NEAR = np.polynomial.laguerre.laggauss(_LAGUERRE_NODES_NEAR)
_LAGUERRE_FAR = np.polynomial.laguerre.laggauss(_LAGUERRE_NODES_FAR)
_THETA_STEP = math.radians(2.0)  # quantum of the path angle (shared weights per angle)


def _horner(coef: np.ndarray, u: np.ndarray) -> np.ndarray:
    """sum_k coef[k] u^k."""
    acc = np.full_like(u, coef[-1])
    for c in coef[-2::-1]:
        acc = acc * u + c
    return acc


def _remainder_series(z: np.ndarray) -> np.ndarray:
    """K_1(z) - 2/pi from the power series (any phase; meant for |z| <= 5)."""
    half = 0.5 * z
    u = -half * half
    h1 = half * half * _horner(_H1_COEF, u)
    j1 = half * _horner(_J1_COEF, u)
    y1 = -_TWO_OVER_PI / z + _TWO_OVER_PI * np.log(half) * j1 - (half / math.pi) * _horner(_Y1_PSI_COEF, u)
    return h1 - y1 - _TWO_OVER_PI


def _laplace_rotated(z: np.ndarray, integrand) -> np.ndarray:
    """(2/pi) int_0^inf e^{-tau} integrand((tau/z)^2) dtau (Re z >= 0, |z| > ~3) by Gauss-Laguerre.

    The path is the ray tau = x e^{i theta}/cos(theta) with theta ~ ph(z)/2
    (rounded to a multiple of _THETA_STEP; any theta in (ph z - pi/2, pi/2) gives
    the same integral), so that the weight becomes e^{-x} e^{-i x tan(theta)} and
    the branch points tau = +-i z stay about 45 degrees away from the path. The
    factor e^{-i x tan(theta)} is folded into the quadrature weights once per theta.
    """
    out = np.empty_like(z)
    index = np.rint(0.5 * np.angle(z) / _THETA_STEP).astype(np.intp)
    large = np.abs(z) >= _FEW_NODES_MIN_ABS
    for key in np.unique(2 * index + large):
        j, is_large = divmod(int(key), 2)
        sel = (index == j) & (large == bool(is_large))
        theta = j * _THETA_STEP
        if abs(2.0 * theta) > _NEAR_PHASE_MAX:
            nodes, weights = _LAGUERRE_FAR
        else:
            nodes, weights = _LAGUERRE_FEW if is_large else _LAGUERRE_NEAR
        ray = np.exp(1j * theta) / math.cos(theta)
        weights = weights * np.exp(-1j * nodes * math.tan(theta))
        q = np.multiply.outer(1.0 / z[sel], nodes * ray)
        q *= q
        # einsum rather than a BLAS product: no thread start-up for these small matrices
        out[sel] = (_TWO_OVER_PI * ray) * np.einsum("ij,j->i", integrand(q), weights)
    return out


def _remainder_laplace(z: np.ndarray) -> np.ndarray:
    """K_1(z) - 2/pi = (2z/pi) int_0^inf e^{-zt} (sqrt(1 + t^2) - 1) dt (Re z >= 0, |z| > ~3).

    In tau = z t the integrand is e^{-tau} (sqrt(1 + (tau/z)^2) - 1), written
    q / (sqrt(1 + q) + 1) with q = (tau/z)^2 to avoid cancellation.
    """
    return _laplace_rotated(z, lambda q: q / (np.sqrt(1.0 + q) + 1.0))


def _remainder_asymptotic(z: np.ndarray) -> np.ndarray:
    """K_1(z) - 2/pi from the asymptotic expansion (|ph z| < pi, |z| >= 40)."""
    inv2 = 1.0 / (z * z)
    return _TWO_OVER_PI * inv2 * _horner(_ASYMPTOTIC_COEF, inv2)


def _remainder_right_half(z: np.ndarray) -> np.ndarray:
    """K_1(z) - 2/pi for Re z >= 0 and |z| > _SERIES_MAX_ABS."""
    out = np.empty_like(z)
    big = np.abs(z) >= _ASYMPTOTIC_MIN_ABS
    if np.any(big):
        out[big] = _remainder_asymptotic(z[big])
    mid = ~big
    if np.any(mid):
        out[mid] = _remainder_laplace(z[mid])
    return out


def _remainder(z: np.ndarray) -> np.ndarray:
    """K_1(z) - 2/pi, elementwise on a 1-D complex array."""
    out = np.empty_like(z)
    small = np.abs(z) <= _SERIES_MAX_ABS
    if np.any(small):
        out[small] = _remainder_series(z[small])
    right = ~small & (z.real >= 0.0)
    if np.any(right):
        out[right] = _remainder_right_half(z[right])
    left = ~small & (z.real < 0.0)
    if np.any(left):
        zl = z[left]
        w = -zl
        wave = np.empty_like(w)
        upper = zl.imag >= 0.0
        if np.any(upper):
            wave[upper] = 2j * sp.hankel2(1, w[upper])
        lower = ~upper
        if np.any(lower):
            wave[lower] = -2j * sp.hankel1(1, w[lower])
        out[left] = _remainder_right_half(w) + wave
    return out


def _as_complex_array(z: np.ndarray) -> np.ndarray:
    arr = np.asarray(z, dtype=complex) + 0.0  # + 0.0 turns Im z = -0.0 into +0.0 (upper side of the cut)
    if not np.all(np.isfinite(arr)):
        raise ValueError("z must be finite (no NaN or inf)")
    if np.any(arr == 0):
        raise ValueError("z = 0 is a pole of H_1 - Y_1 (Y_1(z) ~ -2/(pi z))")
    return arr


def h1_minus_y1(z: np.ndarray) -> np.ndarray:
    """Struve H_1(z) minus Bessel Y_1(z) (the function K_1 of DLMF §11.2) for complex z.

    Principal branch (cut along the negative real axis; on the cut the value for
    Im z = +0 is returned, as for scipy.special.yv). Vectorised; returns a
    complex array of the same shape as z. Raises ValueError for non-finite z
    or z = 0.
    """
    arr = _as_complex_array(z)
    flat = arr.ravel()
    return (_remainder(flat) + _TWO_OVER_PI).reshape(arr.shape)


def h_minus1_plus_y1(z: np.ndarray) -> np.ndarray:
    """H_{-1}(z) + Y_1(z) = 2/pi - (H_1(z) - Y_1(z)), without cancellation.

    This is the numerator of the paper's point-source force; it decays like
    -2/(pi z^2) for large |z| in |ph z| < pi and is returned to full relative
    accuracy there. Same branch, shape and errors as h1_minus_y1.
    """
    arr = _as_complex_array(z)
    flat = arr.ravel()
    return (-_remainder(flat)).reshape(arr.shape)


def _k0_series(z: np.ndarray) -> np.ndarray:
    """K_0(z) = H_0(z) - Y_0(z) from the power series (any phase; meant for |z| <= 5)."""
    half = 0.5 * z
    u = -half * half
    h0 = half * _horner(_H0_COEF, u)
    y0 = _TWO_OVER_PI * (np.log(half) * _horner(_J0_COEF, u) - _horner(_Y0_PSI_COEF, u))
    return h0 - y0


def _k0_right_half(z: np.ndarray) -> np.ndarray:
    """K_0(z) for Re z >= 0 and |z| > _SERIES_MAX_ABS: asymptotic series or Laplace integral.

    K_0(z) = (2/pi) int_0^inf e^{-zt} / sqrt(1 + t^2) dt (DLMF 11.5.2, nu = 0), i.e.
    (1/z) (2/pi) int_0^inf e^{-tau} (1 + (tau/z)^2)^{-1/2} dtau.
    """
    out = np.empty_like(z)
    big = np.abs(z) >= _ASYMPTOTIC_MIN_ABS
    if np.any(big):
        zb = z[big]
        out[big] = _TWO_OVER_PI / zb * _horner(_ASYMPTOTIC_COEF_0, 1.0 / (zb * zb))
    mid = ~big
    if np.any(mid):
        out[mid] = _laplace_rotated(z[mid], lambda q: 1.0 / np.sqrt(1.0 + q)) / z[mid]
    return out


def h0_minus_y0(z: np.ndarray) -> np.ndarray:
    """Struve H_0(z) minus Bessel Y_0(z) (K_0 of DLMF §11.2) for complex z: the point-source wave height.

    Same methods and branch as h1_minus_y1: series for |z| <= 5, for Re z >= 0 the
    Laplace integral (|z| < 40) or the asymptotic series, and for Re z < 0 the
    connection formula from H_0(-z) = -H_0(z) and Y_0(z e^{+-i pi}) = Y_0(z) +- 2i J_0(z)
    (DLMF 11.4, 10.11.2), with w = -z:
        K_0(z) = -K_0(w) - 2i H^(2)_0(w)   for Im z >= 0,
        K_0(z) = -K_0(w) + 2i H^(1)_0(w)   for Im z < 0.
    K_0 has a logarithmic singularity at 0 (ValueError there, and for non-finite z);
    d K_0 / dz = H_{-1}(z) + Y_1(z) (h_minus1_plus_y1).
    """
    arr = np.asarray(z, dtype=complex) + 0.0  # + 0.0 turns Im z = -0.0 into +0.0 (upper side of the cut)
    if not np.all(np.isfinite(arr)):
        raise ValueError("z must be finite (no NaN or inf)")
    if np.any(arr == 0):
        raise ValueError("z = 0 is the logarithmic singularity of H_0 - Y_0")
    flat = arr.ravel()
    out = np.empty_like(flat)
    small = np.abs(flat) <= _SERIES_MAX_ABS
    if np.any(small):
        out[small] = _k0_series(flat[small])
    right = ~small & (flat.real >= 0.0)
    if np.any(right):
        out[right] = _k0_right_half(flat[right])
    left = ~small & (flat.real < 0.0)
    if np.any(left):
        zl = flat[left]
        w = -zl
        wave = np.where(zl.imag >= 0.0, -2j * sp.hankel2(0, w), 2j * sp.hankel1(0, w))
        out[left] = wave - _k0_right_half(w)
    return out.reshape(arr.shape)
