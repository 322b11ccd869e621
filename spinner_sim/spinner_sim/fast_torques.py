"""Compiled (numba) evaluation of the wave torques from a ForceTable: the fast path of dynamics.

It computes exactly what ``SpinnerModel._pair_torques`` computes with numpy
broadcasting (same pairs, same point-pair vectors, same cubic on the table's
uniform grid), fused into one loop per spinner pair so that nothing large is
allocated per call; the numpy path stays the reference (and serves the direct
``exact`` force). The test suite checks the two against each other. One thread:
parallel sweeps use processes (numba's threaded prange was slower here).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# reassociation and contraction only: no "no-inf/no-nan" assumptions (the range check uses +-inf)
_FAST = {"reassoc", "contract", "nsz", "arcp"}


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _one_pair(theta, a, b, dx, dy, bodies, grid_start, inv_step, coef, ux, uy, wx, wy, gx, gy):
    """Torques on a and on b of one spinner pair, and the min/max point-pair distance."""
    last = coef.shape[0] - 1
    npts = bodies.shape[1]
    ca, sa = math.cos(theta[a]), math.sin(theta[a])
    cb, sb = math.cos(theta[b]), math.sin(theta[b])
    for i in range(npts):
        ux[i] = ca * bodies[a, i, 0] - sa * bodies[a, i, 1]
        uy[i] = sa * bodies[a, i, 0] + ca * bodies[a, i, 1]
        wx[i] = dx + cb * bodies[b, i, 0] - sb * bodies[b, i, 1]  # w_j = D + v_j
        wy[i] = dy + sb * bodies[b, i, 0] + cb * bodies[b, i, 1]
        gx[i] = 0.0
        gy[i] = 0.0
    lo = math.inf
    hi = -math.inf
    ta = 0.0
    g = np.empty(npts)
    for i in range(npts):
        uxi = ux[i]
        uyi = uy[i]
        for j in range(npts):  # distances and forces: no loop-carried work
            rx = wx[j] - uxi
            ry = wy[j] - uyi
            r = math.sqrt(rx * rx + ry * ry)
            s = (r - grid_start) * inv_step
            idx = max(0, min(int(s), last))
            t = s - idx
            g[j] = (((coef[idx, 0] * t + coef[idx, 1]) * t + coef[idx, 2]) * t + coef[idx, 3]) / r
            lo = min(lo, r)
            hi = max(hi, r)
        sx = 0.0
        sy = 0.0
        px = uxi - dx  # u_i - D
        py = uyi - dy
        for j in range(npts):
            sx += g[j] * wx[j]
            sy += g[j] * wy[j]
            gx[j] += g[j] * px
            gy[j] += g[j] * py
        ta += uxi * sy - uyi * sx  # sum_j g_ij (u_i x w_j)
    tb = 0.0
    for j in range(npts):
        tb += (wx[j] - dx) * gy[j] - (wy[j] - dy) * gx[j]  # sum_i g_ij (v_j x (u_i - D))
    return ta, tb, lo, hi


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def pair_torques(theta, pa, pb, d, bodies, r_min, r_max, grid_start, inv_step, coef, tau_a, tau_b):
    """Fill tau_a[k], tau_b[k] (g mm^2/s^2) for spinner pairs k = (pa[k], pb[k]), one thread.

    ``theta`` (N,) rad; ``d`` (P, 2) centre offsets c_b - c_a, mm; ``bodies`` (N, 24, 2)
    body-frame skeletons, mm; ``coef`` (n, 4) rows a3..a0, the table's local cubics on
    the uniform grid grid_start + k / inv_step, valid for r in [r_min, r_max]. Returns
    the extreme point-pair distance outside [r_min, r_max] if there is one (the
    outputs are then not valid), else -1.0.
    """
    npts = bodies.shape[1]
    ux, uy, wx, wy = np.empty(npts), np.empty(npts), np.empty(npts), np.empty(npts)
    gx, gy = np.empty(npts), np.empty(npts)
    lo = math.inf
    hi = -math.inf
    for k in range(pa.shape[0]):
        ta, tb, lo_k, hi_k = _one_pair(theta, pa[k], pb[k], d[k, 0], d[k, 1], bodies, grid_start, inv_step, coef,
                                       ux, uy, wx, wy, gx, gy)
        tau_a[k] = ta
        tau_b[k] = tb
        lo = min(lo, lo_k)
        hi = max(hi, hi_k)
    if lo < r_min:
        return lo
    if hi > r_max:
        return hi
    return -1.0


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def wave_torques(theta, pa, pb, d, bodies, r_min, r_max, grid_start, inv_step, coef, tau_a, tau_b, tau):
    """Fill ``tau`` (N,) with each spinner's summed wave torque; returns as :func:`pair_torques`."""
    bad = pair_torques(theta, pa, pb, d, bodies, r_min, r_max, grid_start, inv_step, coef, tau_a, tau_b)
    tau[:] = 0.0
    for k in range(pa.shape[0]):
        tau[pa[k]] += tau_a[k]
        tau[pb[k]] += tau_b[k]
    return bad


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def rhs(y, free_speed, inv_tau_nu, inv_inertia, pa, pb, d, bodies, r_min, r_max, grid_start, inv_step, coef,
        tau_a, tau_b, tau):
    """d/dt (theta, omega) = (omega, (Omega - omega) / tau_nu + tau / I); returns (dy/dt, range flag)."""
    n = free_speed.shape[0]
    bad = wave_torques(y[:n], pa, pb, d, bodies, r_min, r_max, grid_start, inv_step, coef, tau_a, tau_b, tau)
    out = np.empty(2 * n)
    for i in range(n):
        out[i] = y[n + i]
        out[n + i] = (free_speed[i] - y[n + i]) * inv_tau_nu + tau[i] * inv_inertia
    return out, bad


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def pair_torques_at(theta_a, theta_b, dx, dy, bodies, grid_start, inv_step, coef, out):
    """Torques of ONE spinner pair at many angle pairs: out[q] = (tau_a, tau_b) at (theta_a[q], theta_b[q]).

    ``bodies`` (2, 24, 2): the skeletons of a and b; (dx, dy) = c_b - c_a, mm; the table
    as in :func:`pair_torques`. Returns (min, max) point-pair distance over all q, mm.
    """
    npts = bodies.shape[1]
    ux, uy, wx, wy = np.empty(npts), np.empty(npts), np.empty(npts), np.empty(npts)
    gx, gy = np.empty(npts), np.empty(npts)
    theta = np.empty(2)
    lo = math.inf
    hi = -math.inf
    for q in range(theta_a.shape[0]):
        theta[0] = theta_a[q]
        theta[1] = theta_b[q]
        ta, tb, lo_q, hi_q = _one_pair(theta, 0, 1, dx, dy, bodies, grid_start, inv_step, coef, ux, uy, wx, wy, gx, gy)
        out[q, 0] = ta
        out[q, 1] = tb
        lo = min(lo, lo_q)
        hi = max(hi, hi_q)
    return lo, hi
