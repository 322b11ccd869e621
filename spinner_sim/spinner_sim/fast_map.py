"""Compiled (numba) mapped torques, and the RK45 ensemble integrator built on them (s, rad, rad/s).

The torques of :mod:`.pair_map`'s Fourier maps are summed here (``map_torques``,
``map_rhs`` for solve_ivp). ``integrate_rk45`` integrates an ensemble of trajectories
sharing the maps in one compiled call, each on its own, by the algorithm of
``scipy.integrate.solve_ivp(method="RK45", t_eval=...)`` transcribed step for step: the
same Butcher tableau, initial-step selection, RMS error norm, step-size controller
(safety 0.9, factors 0.2..10, no growth right after a rejection), quartic dense output
and t_eval sampling; only the order of floating-point sums differs. The tests check
the steps (evaluation counts) and samples against solve_ivp on the same right-hand
side. Why our own: solve_ivp spends about 40 us of interpreter time per evaluation,
80 times the cost of a mapped evaluation here, and no kept library compiles scipy's
controller (which the paper's runs, and so the direct reference, use).

Everything compiled lives in this one module because numba's cache does not notice
edits to a compiled function in another module. The hot path is inlined into the
integrator (``inline="always"``) and makes no array views: a call between compiled
functions, or a view, costs more than the sums here (measured: 0.89 us per evaluation
as separate functions, 0.50 us inlined). It is all IEEE arithmetic (no fastmath), so
that the integrator's arithmetic stays that of scipy's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def _pair(cre, cim, g, theta_a, theta_b, zr, zi):
    """(tau_a, tau_b) of map ``g`` at (theta_a, theta_b); zr, zi: scratch of length >= 2K + 1."""
    k = cre.shape[2] - 1
    c, s = math.cos(3.0 * theta_b), math.sin(3.0 * theta_b)
    zr[k] = 1.0
    zi[k] = 0.0
    pr, pi = 1.0, 0.0
    for n in range(1, k + 1):  # z_b^n for n = -K..K at index K + n (|z_b| = 1: z^-n = conj z^n)
        pr, pi = pr * c - pi * s, pr * s + pi * c
        zr[k + n] = pr
        zi[k + n] = pi
        zr[k - n] = pr
        zi[k - n] = -pi
    ca, sa = math.cos(3.0 * theta_a), math.sin(3.0 * theta_a)
    ar, ai = 1.0, 0.0
    ta = 0.0
    tb = 0.0
    for m in range(k + 1):  # real series: row m and row -m are conjugates, so weight 2 for m > 0
        r0 = 0.0
        i0 = 0.0
        r1 = 0.0
        i1 = 0.0
        for n in range(2 * k + 1):
            r0 += cre[g, 0, m, n] * zr[n] - cim[g, 0, m, n] * zi[n]
            i0 += cre[g, 0, m, n] * zi[n] + cim[g, 0, m, n] * zr[n]
            r1 += cre[g, 1, m, n] * zr[n] - cim[g, 1, m, n] * zi[n]
            i1 += cre[g, 1, m, n] * zi[n] + cim[g, 1, m, n] * zr[n]
        w = 1.0 if m == 0 else 2.0
        ta += w * (ar * r0 - ai * i0)
        tb += w * (ar * r1 - ai * i1)
        ar, ai = ar * ca - ai * sa, ar * sa + ai * ca
    return ta, tb


@njit(cache=True, nogil=True)
def pair_many(cre, cim, theta_a, theta_b, out):
    """out[q] = (tau_a, tau_b) of map 0 at (theta_a[q], theta_b[q])."""
    zr = np.empty(cre.shape[3])
    zi = np.empty(cre.shape[3])
    for q in range(theta_a.shape[0]):
        out[q, 0], out[q, 1] = _pair(cre, cim, 0, theta_a[q], theta_b[q], zr, zi)


@njit(cache=True, nogil=True, inline="always")
def map_torques(theta, pa, pb, geom, cre, cim, scale, tau, zr, zi):
    """Fill ``tau`` (N,) with each spinner's wave torque (g mm^2/s^2) times ``scale``.

    ``theta`` holds the N angles first (it may be a whole state (theta, omega)). Spinner
    pair k = (pa[k], pb[k]) uses map ``geom[k]`` of the stacked coefficients
    ``cre``/``cim`` (G, 2, K + 1, 2K + 1); zr, zi: scratch of length >= 2K + 1. No
    array views here: in numba they cost more than the sums.
    """
    for i in range(tau.shape[0]):
        tau[i] = 0.0
    for k in range(pa.shape[0]):
        a = pa[k]
        b = pb[k]
        ta, tb = _pair(cre, cim, geom[k], theta[a], theta[b], zr, zi)
        tau[a] += scale * ta
        tau[b] += scale * tb


@njit(cache=True, nogil=True, inline="always")
def map_rhs_into(y, free_speed, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, scale, tau, zr, zi, out, row):
    """out[row] = d/dt (theta, omega) = (omega, (Omega - omega) / tau_nu + tau / I), mapped torques."""
    n = free_speed.shape[0]
    map_torques(y, pa, pb, geom, cre, cim, scale, tau, zr, zi)
    for i in range(n):
        out[row, i] = y[n + i]
        out[row, n + i] = (free_speed[i] - y[n + i]) * inv_tau_nu + tau[i] * inv_inertia


@njit(cache=True, nogil=True)
def map_rhs(y, free_speed, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, scale, tau, zr, zi):
    """:func:`map_rhs_into` into a new array (for solve_ivp)."""
    out = np.empty((1, y.shape[0]))
    map_rhs_into(y, free_speed, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, scale, tau, zr, zi, out, 0)
    return out[0]


# Dormand-Prince 5(4), as scipy.integrate RK45 (A, B, E, P; the right-hand side is autonomous: no nodes C)
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERROR_EXPONENT = -1.0 / 5.0  # -1 / (error estimator order + 1)

STATUS_FINISHED = 0
STATUS_FAILED = -1  # step size fell below 10 ulp of t, as solve_ivp's "Required step size is less than spacing"


@njit(cache=True, nogil=True)
def _rms(x):
    s = 0.0
    for v in x:
        s += v * v
    return math.sqrt(s) / math.sqrt(x.shape[0])


@njit(cache=True, nogil=True)
def _one(y0, free_speed, scale_tau, t_bound, t_eval, rtol, atol, max_step, inv_tau_nu, inv_inertia,
         pa, pb, geom, cre, cim, out, A, B, E, P):
    """Integrate one trajectory from t = 0 to t_bound; fill out[:k] with y at t_eval[:k]; return (nfev, status, k)."""
    n = y0.shape[0]
    nsp = n // 2
    tau = np.empty(nsp)
    zr = np.empty(cre.shape[3])
    zi = np.empty(cre.shape[3])
    K = np.empty((9, n))  # rows 0..6: the stages of a step; 7: f = f(t, y); 8: scratch
    y = y0.copy()
    map_rhs_into(y, free_speed, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, scale_tau, tau, zr, zi, K, 7)
    f = K[7]
    nfev = 1
    # select_initial_step (scipy.integrate._ivp.common), order 4
    interval = abs(t_bound)
    sc = atol + np.abs(y) * rtol
    d0 = _rms(y / sc)
    d1 = _rms(f / sc)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    map_rhs_into(y + h0 * f, free_speed, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, scale_tau, tau, zr, zi,
                 K, 8)
    nfev += 1
    d2 = _rms((K[8] - f) / sc) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    h_abs = min(100.0 * h0, h1, interval, max_step)

    t = 0.0
    i_eval = 0
    n_eval = t_eval.shape[0]
    ys = np.empty(n)
    y_new = np.empty(n)
    y_old = np.empty(n)
    while True:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return nfev, STATUS_FAILED, i_eval
            h = h_abs
            t_new = t + h
            if t_new - t_bound > 0.0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            # rk_step
            for i in range(n):
                K[0, i] = K[7, i]
            for s in range(1, 6):
                for i in range(n):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * A[s, j]
                    ys[i] = y[i] + acc * h
                map_rhs_into(ys, free_speed, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, scale_tau, tau, zr,
                             zi, K, s)
            for i in range(n):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * B[j]
                y_new[i] = y[i] + h * acc
            map_rhs_into(y_new, free_speed, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, scale_tau, tau, zr,
                         zi, K, 6)
            nfev += 6
            s2 = 0.0
            for i in range(n):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * E[j]
                e = acc * h / (atol + max(abs(y[i]), abs(y_new[i])) * rtol)
                s2 += e * e
            error_norm = math.sqrt(s2) / math.sqrt(n)
            if error_norm < 1.0:
                if error_norm == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * error_norm ** _ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * error_norm ** _ERROR_EXPONENT)
            rejected = True
        t_old = t
        t = t_new
        for i in range(n):  # no array views in the loop: in numba they cost more than the sums
            y_old[i] = y[i]
            y[i] = y_new[i]
            K[7, i] = K[6, i]
        # t_eval in (t_old, t] (and t_eval[0] = 0 at the first step), from the step's quartic interpolant
        if i_eval < n_eval and t_eval[i_eval] <= t:
            hd = t - t_old
            for i_out in range(i_eval, n_eval):
                te = t_eval[i_out]
                if te > t:
                    break
                x = (te - t_old) / hd
                p0 = x
                p1 = p0 * x
                p2 = p1 * x
                p3 = p2 * x
                for i in range(n):
                    q0 = 0.0
                    q1 = 0.0
                    q2 = 0.0
                    q3 = 0.0
                    for j in range(7):
                        q0 += K[j, i] * P[j, 0]
                        q1 += K[j, i] * P[j, 1]
                        q2 += K[j, i] * P[j, 2]
                        q3 += K[j, i] * P[j, 3]
                    out[i_out, i] = hd * (q0 * p0 + q1 * p1 + q2 * p2 + q3 * p3) + y_old[i]
                i_eval = i_out + 1
        if t - t_bound >= 0.0:
            return nfev, STATUS_FINISHED, i_eval


@njit(cache=True, nogil=True)
def _ensemble(y0, free_speed, scale_tau, t_bound, t_eval, rtol, atol, max_step, inv_tau_nu, inv_inertia,
              pa, pb, geom, cre, cim, out, nfev, status, n_out, A, B, E, P):
    for e in range(y0.shape[0]):
        nfev[e], status[e], n_out[e] = _one(y0[e], free_speed[e], scale_tau[e], t_bound, t_eval, rtol, atol,
                                            max_step, inv_tau_nu, inv_inertia, pa, pb, geom, cre, cim, out[e],
                                            A, B, E, P)


def integrate_rk45(
    y0: np.ndarray,
    free_speed_rad_s: np.ndarray,
    torque_scale: np.ndarray,
    t_end_s: float,
    t_eval_s: np.ndarray,
    *,
    rtol: float,
    atol: float,
    max_step_s: float | None,
    tau_nu_s: float,
    inertia_g_mm2: float,
    pairs: np.ndarray,
    geometry: np.ndarray,
    coef_re: np.ndarray,
    coef_im: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Integrate E trajectories of N spinners from t = 0 to ``t_end_s`` and sample them at ``t_eval_s``.

    ``y0`` (E, 2N) initial (theta, omega); ``free_speed_rad_s`` (E, N); ``torque_scale``
    (E,) multiplies the mapped torques (e.g. (gamma / gamma_map)^2); ``t_eval_s`` (T,)
    sorted within [0, t_end_s]; ``pairs`` (P, 2), ``geometry`` (P,) and the stacked
    coefficients as in :class:`.pair_map.PairMapSet`. Returns (y (E, T, 2N), nfev (E,),
    status (E,), samples filled (E,)); a failed trajectory (status -1) has fewer samples.
    """
    y0 = np.ascontiguousarray(y0, dtype=float)
    e, n = y0.shape
    t_eval = np.ascontiguousarray(t_eval_s, dtype=float)
    out = np.full((e, t_eval.size, n), np.nan)
    nfev = np.zeros(e, dtype=np.int64)
    status = np.zeros(e, dtype=np.int64)
    n_out = np.zeros(e, dtype=np.int64)
    pairs = np.asarray(pairs, dtype=np.intp).reshape(-1, 2)
    _ensemble(y0, np.ascontiguousarray(free_speed_rad_s, dtype=float), np.ascontiguousarray(torque_scale, dtype=float),
              float(t_end_s), t_eval, float(rtol), float(atol), math.inf if max_step_s is None else float(max_step_s),
              1.0 / tau_nu_s, 1.0 / inertia_g_mm2, np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1]),
              np.ascontiguousarray(geometry, dtype=np.intp), coef_re, coef_im, out, nfev, status, n_out,
              _A, _B, _E, _P)
    return out, nfev, status, n_out
