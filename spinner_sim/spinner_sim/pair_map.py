"""Periodic torque maps of spinner pairs on fixed centres, summed as Fourier series (mm, g, s, rad).

With both centres fixed, the wave torques (tau_a, tau_b) of a spinner pair depend on the two
angles alone and are periodic in each with the spinners' three-fold symmetry (period 2 pi/3).
A :class:`PairMap` samples them on a uniform M x M grid over one period of each angle
(M = 2K + 1) and keeps their trigonometric interpolant (``scipy.fft.fft2`` of the samples);
in z = exp(3 i theta)::

    tau(theta_a, theta_b) = sum_{|m|, |n| <= K} c_mn z_a^m z_b^n.

The torques are band-limited (past the fourth harmonic the coefficients fall about 30-fold
per harmonic), so the interpolant converges exponentially in K. K is raised until the error
measured against the sampled evaluation on the half-step-shifted grid (between all samples,
where it is largest) is at most ``rel_tol`` x max|tau|. Measured choice: along one angle a
periodic cubic spline needs 257 samples per period for 2e-8 of max|tau|, the Fourier series 13;
one evaluation costs (K + 1)(2K + 1) complex products per torque (about 0.4 us for both at K = 8,
against about 6 us for the direct sum over 24 x 24 point pairs).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import fft

from .fast_map import pair_many
from .params import DEFAULT_MAP_REL_TOL

PERIOD_RAD = 2.0 * math.pi / 3.0  # the spinners' three-fold symmetry
FIRST_HARMONIC = 6  # first K tried
HARMONIC_STEP = 2
MAX_HARMONIC = 30


@dataclass(frozen=True)
class PairMap:
    """Fourier map of one pair geometry's torques (tau_a, tau_b), g mm^2/s^2.

    ``coef_re``/``coef_im`` (2, K + 1, 2K + 1): c_mn for m = 0..K, n = -K..K (index K + n)
    of tau_a (row 0) and tau_b (row 1); ``max_abs_error`` measured on the half-step-shifted
    grid against the sampled evaluation, ``max_abs_torque`` the largest sampled |tau|.
    """

    coef_re: np.ndarray
    coef_im: np.ndarray
    max_abs_error: float
    max_abs_torque: float
    build_time_s: float

    @property
    def harmonics(self) -> int:
        """K, the highest harmonic of z = exp(3 i theta) kept in each angle."""
        return self.coef_re.shape[1] - 1

    @property
    def n_grid(self) -> int:
        """M = 2K + 1, samples per period of each angle."""
        return 2 * self.harmonics + 1

    @property
    def rel_error(self) -> float:
        """max_abs_error / max_abs_torque (0 for a pair that exerts no torque)."""
        return self.max_abs_error / self.max_abs_torque if self.max_abs_torque else 0.0

    def __call__(self, theta_a_rad: np.ndarray, theta_b_rad: np.ndarray) -> np.ndarray:
        """(Q, 2) torques (tau_a, tau_b) at the angle pairs (theta_a[q], theta_b[q]), g mm^2/s^2."""
        a, b = np.broadcast_arrays(np.asarray(theta_a_rad, dtype=float).ravel(),
                                   np.asarray(theta_b_rad, dtype=float).ravel())
        out = np.empty((a.size, 2))
        pair_many(self.coef_re[None], self.coef_im[None], np.ascontiguousarray(a), np.ascontiguousarray(b), out)
        return out


def _fourier(samples: np.ndarray, exchange_symmetric: bool) -> tuple[np.ndarray, np.ndarray]:
    """(re, im) of c_mn, m = 0..K, n = -K..K, from (M, M, 2) samples on the periodic grid (M = 2K + 1).

    ``exchange_symmetric`` (identical bodies): a half turn of the pair about its midpoint swaps
    the spinners and turns both by pi (= pi/3 modulo the period), so
    tau_b(theta_a, theta_b) = tau_a(theta_b + pi/3, theta_a + pi/3), i.e. c^b_nm = (-1)^(m+n) c^a_mn.
    Both sampled maps are averaged into one that holds this exactly, so that a symmetric state
    (e.g. the anti-phase phi = pi/3 of equal speeds) stays symmetric to rounding, as with the direct sums.
    """
    m_grid = samples.shape[0]
    k = (m_grid - 1) // 2
    c = fft.fft2(samples, axes=(0, 1)) / (m_grid * m_grid)  # c[m, n, torque] at m, n mod M
    if exchange_symmetric:
        freq = np.fft.fftfreq(m_grid, 1.0 / m_grid).astype(int)
        sign = np.where((freq[:, None] + freq[None, :]) % 2 == 0, 1.0, -1.0)
        ca = 0.5 * (c[:, :, 0] + sign * c[:, :, 1].T)
        c = np.stack([ca, sign * ca.T], axis=-1)
    rows = c[: k + 1]
    coef = np.concatenate([rows[:, m_grid - k :], rows[:, : k + 1]], axis=1)  # n = -K..K
    coef = np.moveaxis(coef, 2, 0)  # (2, K + 1, 2K + 1)
    return np.ascontiguousarray(coef.real), np.ascontiguousarray(coef.imag)


def build_pair_map(
    sample: Callable[[np.ndarray, np.ndarray], np.ndarray],
    rel_tol: float = DEFAULT_MAP_REL_TOL,
    exchange_symmetric: bool = False,
) -> PairMap:
    """The smallest map (K = 6, 8, ..., 30) whose measured error is <= ``rel_tol`` x max|tau|.

    ``sample(theta_a, theta_b)`` returns the (Q, 2) direct torques at Q angle pairs;
    ``exchange_symmetric``: the two bodies are identical (see :func:`_fourier`).
    ValueError if even K = 30 misses the target (e.g. a target below the sampled
    evaluation's own noise).
    """
    if not (math.isfinite(rel_tol) and rel_tol > 0.0):
        raise ValueError(f"map rel_tol must be > 0, got {rel_tol!r}")
    start = time.perf_counter()
    err = scale = math.nan
    for k in range(FIRST_HARMONIC, MAX_HARMONIC + 1, HARMONIC_STEP):
        m_grid = 2 * k + 1
        h = PERIOD_RAD / m_grid
        g = h * np.arange(m_grid)
        a, b = np.meshgrid(g, g, indexing="ij")
        samples = np.asarray(sample(a.ravel(), b.ravel()), dtype=float).reshape(m_grid, m_grid, 2)
        re, im = _fourier(samples, exchange_symmetric)
        trial = PairMap(re, im, 0.0, 0.0, 0.0)
        check = np.asarray(sample(a.ravel() + 0.5 * h, b.ravel() + 0.5 * h), dtype=float)
        err = float(np.max(np.abs(trial(a.ravel() + 0.5 * h, b.ravel() + 0.5 * h) - check)))
        scale = float(max(np.max(np.abs(samples)), np.max(np.abs(check))))
        if err <= rel_tol * scale:
            return PairMap(re, im, err, scale, time.perf_counter() - start)
    raise ValueError(f"no torque map up to K = {MAX_HARMONIC} reaches rel_tol = {rel_tol!r} "
                     f"(measured {err / scale if scale else err!r} of max|tau|)")


@dataclass(frozen=True)
class PairMapSet:
    """The maps of a model's spinner pairs: pair k = (pa[k], pb[k]) uses ``maps[geometry[k]]``.

    ``coef_re``/``coef_im`` (G, 2, K + 1, 2K + 1) stack the G distinct maps, zero-padded
    to the largest K (for the compiled evaluators).
    """

    maps: tuple[PairMap, ...]
    geometry: np.ndarray
    coef_re: np.ndarray
    coef_im: np.ndarray

    @classmethod
    def stack(cls, maps: tuple[PairMap, ...], geometry: np.ndarray) -> PairMapSet:
        k = max((m.harmonics for m in maps), default=0)
        re = np.zeros((len(maps), 2, k + 1, 2 * k + 1))
        im = np.zeros_like(re)
        for g, m in enumerate(maps):
            km = m.harmonics
            re[g, :, : km + 1, k - km : k + km + 1] = m.coef_re
            im[g, :, : km + 1, k - km : k + km + 1] = m.coef_im
        return cls(maps, np.ascontiguousarray(geometry, dtype=np.intp), re, im)

    @property
    def scratch_size(self) -> int:
        """Length of the scratch arrays the compiled evaluators need (2K + 1)."""
        return self.coef_re.shape[3]
