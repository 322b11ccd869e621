"""The phase model of a spinner pair: dphi/dt = Delta Omega + H(phi), averaged from the torque map (rad, s).

Derivation (from the model's own equations, :mod:`.dynamics`). For spinner n,

    theta_n'' = (Omega_n - theta_n') / tau_nu + tau_n(theta_a, theta_b) / I.

The speeds relax on tau_nu (0.53 s), the torques change on a third of a revolution
(2 pi / (3 Omega) = 11 s at 0.19 rad/s): theta_n' is Omega_n + (tau_nu / I) tau_n passed
through a first-order low-pass of time constant tau_nu, and a low-pass keeps the mean.
Write theta_a = psi, theta_b = psi + phi. When the coupling is weak (|tau| tau_nu / I << Omega),
psi turns at nearly the common speed while phi barely moves over one period of psi, and
averaging over psi (first-order averaging) leaves

    dphi/dt = Delta Omega + H(phi),      H(phi) = (tau_nu / I) <tau_b - tau_a>_psi(phi),
    dpsi/dt = Omega_a + S_a(phi),         S_n(phi) = (tau_nu / I) <tau_n>_psi(phi),

with Delta Omega = Omega_b - Omega_a and <.>_psi the mean over one period 2 pi/3 of psi at
fixed phi. The pair map (:mod:`.pair_map`) holds tau = Re sum_{m >= 0} w_m sum_n c_mn z_a^m z_b^n
(z = exp(3 i theta), w_0 = 1, w_m = 2); with z_a = exp(3 i psi), z_b = exp(3 i (psi + phi)) the
term (m, n) carries exp(3 i (m + n) psi), so only n = -m survives the mean:

    <tau>_psi(phi) = Re sum_{m = 0..K} w_m c_{m,-m} exp(-3 i m phi),

a trigonometric polynomial of period 2 pi/3, exact for the map (no quadrature). H scales
with gamma^2 like the torques.

Second order (``order=2``, the default). Within a revolution the torques oscillate about
their means, so each angle oscillates about its mean path: the harmonic exp(3 i j psi) of
tau_n (frequency nu = 3 j Omega, Omega = Omega_a) moves theta_n by
delta_n = eps tau_n,j / ((1 + i nu tau_nu) i nu), eps = tau_nu / I (the speed's first-order
low-pass, then the integral). Expanding the torque about the mean path to first order in
delta and averaging again adds

    S_n^(2)(phi) = eps < d tau_n/d theta_a delta_a + d tau_n/d theta_b delta_b >_psi,

the products of the harmonics -j of the torque's gradient and +j of the excursions, also
straight from the map's coefficients. It is of order (eps max|tau| / Omega) against S^(1)
and scales with gamma^4. The slow drift of the mean phi within a revolution and Omega_b's
difference from Omega_a in the oscillation frequencies are left out (higher order in eps and
in Delta Omega / Omega).

From H: the phase-locked states at Delta Omega are the zeros of Delta Omega + H (stable where
H' < 0); the locking band is [-max H, -min H]; outside it phi drifts, and its mean rate is
P / integral_0^P dphi / (Delta Omega + H(phi)), P = 2 pi / 3. For identical bodies H is odd
(the exchange symmetry of :func:`.pair_map._fourier`), so phi = 0 and pi/3 are always states.

Where the averaging fails (docs/phase-model.md, with the measured agreement): at strong
coupling (small d/lambda, large gamma) eps max|tau| is no longer small against Omega; the
series in it converges slowly, and no order of it stops the rotation (amplitude death, which
the full model shows there, is outside the phase model: it reports ``amplitude_death`` False).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar
from spinner_common.phase import fold_phase, locked_mode

from .analysis import pair_params, wavelength_mm
from .atlas import _axis, sweep_r_range_mm
from .dynamics import SpinnerModel
from .pair_map import PERIOD_RAD, PairMap
from .params import DEFAULT_MAP_REL_TOL, Drive, SimParams

ROOT_GRID = 720
"""Samples per period searched for sign changes of Delta Omega + H (even: 0 and pi/3 fall between samples)."""
_ROOT_POINTS = PERIOD_RAD * (np.arange(ROOT_GRID) + 0.5) / ROOT_GRID
BISECTIONS = 12
"""Halvings of a grid step (P / ROOT_GRID) before the closing Newton steps (7e-7 rad, then ~1e-13, rounding)."""
NEWTON_STEPS = 2
DEFAULT_ORDER = 2
"""Order of the averaging used by default (1: the torques' means; 2: with the oscillation correction)."""
DRIFT_GRID = 1024
"""Samples per period of the periodic trapezoid rule for the drift period."""


def _wrap(phi_rad: float) -> float:
    """``phi_rad`` modulo the period, in [0, 2 pi/3) (a phase within 1e-12 rad below the period is 0)."""
    x = float(np.mod(phi_rad, PERIOD_RAD))
    return 0.0 if PERIOD_RAD - x < 1e-12 else x


@dataclass(frozen=True)
class LockedState:
    """A zero of Delta Omega + H: ``phi_rad`` in [0, 2 pi/3), ``slope_per_s`` = H'(phi) (stable if < 0)."""

    phi_rad: float
    slope_per_s: float

    @property
    def stable(self) -> bool:
        return self.slope_per_s < 0.0

    @property
    def mean_phase_rad(self) -> float:
        """The state's phase folded into [0, pi/3] (``spinner_common.phase.fold_phase``)."""
        return float(fold_phase(self.phi_rad))

    @property
    def mode(self) -> str:
        """in-phase / anti-phase / intermediate (``spinner_common.phase.locked_mode``)."""
        return locked_mode(self.mean_phase_rad)


def _trig(cos: np.ndarray, sin: np.ndarray, phi_rad: np.ndarray | float, derivative: bool = False) -> np.ndarray:
    """sum_m cos[..., m] cos(3 m phi) + sin[..., m] sin(3 m phi) (or its phi-derivative); phi axes last."""
    phi = np.asarray(phi_rad, dtype=float)
    powers = np.cumprod(np.broadcast_to(np.exp(3j * phi)[..., None], (*phi.shape, cos.shape[-1])), axis=-1)
    powers = np.concatenate([np.ones((*phi.shape, 1)), powers[..., :-1]], axis=-1)  # exp(3 i m phi), m = 0..L-1
    coef = cos - 1j * sin  # Re(coef z^m) = cos cos(3 m phi) + sin sin(3 m phi)
    if derivative:
        coef = coef * (3j * np.arange(cos.shape[-1]))
    return np.moveaxis(np.tensordot(powers, coef, axes=(-1, -1)).real, -1, 0)


def _full_series(pair_map: PairMap) -> np.ndarray:
    """(2, 2K + 1, 2K + 1) complex C[k, K + m, K + n] with tau_k = sum_{m, n} C z_a^m z_b^n (real sum)."""
    k = pair_map.harmonics
    c = pair_map.coef_re + 1j * pair_map.coef_im  # rows m = 0..K, weighted 2 for m > 0 in the real part
    full = np.zeros((2, 2 * k + 1, 2 * k + 1), dtype=complex)
    full[:, k + 1 :, :] = c[:, 1:, :]
    full[:, : k, :] = np.conj(c[:, :0:-1, ::-1])  # C_{-m,-n} = conj(C_{m,n})
    full[:, k, :] = 0.5 * (c[:, 0, :] + np.conj(c[:, 0, ::-1]))
    return full


def _speed_shifts(pair_map: PairMap, eps: float, omega_rad_s: float, tau_nu_s: float,
                  phi_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First- and second-order speed shifts (2, M) of spinners a and b at ``phi_rad`` (module docstring), rad/s."""
    k = pair_map.harmonics
    full = _full_series(pair_map)
    n = np.arange(-k, k + 1)
    j = np.arange(-2 * k, 2 * k + 1)
    m = j[:, None] - n[None, :]  # (J, N): the row m with m + n = j
    inside = np.abs(m) <= k
    a = np.where(inside, full[:, np.clip(m + k, 0, 2 * k), n + k], 0.0)  # (2, J, N)
    e = np.exp(3j * np.multiply.outer(n, phi_rad))  # (N, M)
    t = a @ e  # (2, J, M): harmonic exp(3 i j psi) of tau_k at fixed phi
    first = eps * t[:, 2 * k].real
    if omega_rad_s == 0.0:
        return first, np.zeros_like(first)
    t_a = (a * (3j * m)) @ e  # of d tau_k / d theta_a
    t_b = (a * (3j * n)) @ e  # of d tau_k / d theta_b
    freq = 3.0 * j * omega_rad_s
    with np.errstate(divide="ignore", invalid="ignore"):
        response = np.where(j == 0, 0.0, eps / ((1.0 + 1j * freq * tau_nu_s) * (1j * freq)))
    delta = t * response[None, :, None]  # (2, J, M): the angle excursions of a and b
    second = eps * (t_a[:, ::-1] * delta[0][None] + t_b[:, ::-1] * delta[1][None]).sum(axis=1).real
    return first, second


def _coefficients(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) coefficients of 3 m phi of real periodic samples (..., M) on phi = P k / M."""
    size = values.shape[-1]
    f = np.fft.rfft(values, axis=-1) / size
    f = f[..., : (size - 1) // 2 + 1]
    cos = 2.0 * f.real
    cos[..., 0] *= 0.5
    return cos, -2.0 * f.imag


@dataclass(frozen=True)
class PhaseModel:
    """The averaged speed shifts S_a(phi), S_b(phi) of a pair, and H = S_b - S_a (rad/s).

    Each is a series sum_m cos[m] cos(3 m phi) + sin[m] sin(3 m phi): ``first_cos``/``first_sin``
    (2, L) the first-order terms (the torques' means), ``second_cos``/``second_sin`` (2, L) the
    second-order ones (zero for ``order`` 1). ``free_speed_rad_s``: Omega_a of spinner a (the
    first); Delta Omega = Omega_b - Omega_a.
    """

    first_cos: np.ndarray
    first_sin: np.ndarray
    second_cos: np.ndarray
    second_sin: np.ndarray
    free_speed_rad_s: float
    order: int

    @classmethod
    def from_pair_map(cls, pair_map: PairMap, tau_nu_s: float, inertia_g_mm2: float, free_speed_rad_s: float,
                      order: int = 1) -> PhaseModel:
        """Average ``pair_map``'s torques over the common rotation to ``order`` 1 or 2 (module docstring)."""
        if order not in (1, 2):
            raise ValueError(f"order must be 1 or 2, got {order!r}")
        if order == 2 and free_speed_rad_s == 0.0:
            raise ValueError("the second-order phase model needs a rotating pair (free speed != 0)")
        degree = order * pair_map.harmonics  # the second-order terms are products of two degree-K series
        size = 4 * degree + 2
        phi = PERIOD_RAD * np.arange(size) / size
        first, second = _speed_shifts(pair_map, tau_nu_s / inertia_g_mm2, free_speed_rad_s if order == 2 else 0.0,
                                      tau_nu_s, phi)
        (c1, s1), (c2, s2) = (tuple(c[..., : degree + 1] for c in _coefficients(v)) for v in (first, second))
        return cls(c1, s1, c2, s2, float(free_speed_rad_s), order)

    def scaled(self, factor: float) -> PhaseModel:
        """The phase model with every torque times ``factor`` (e.g. (gamma / gamma_0)^2)."""
        f2 = factor * factor
        return PhaseModel(self.first_cos * factor, self.first_sin * factor, self.second_cos * f2,
                          self.second_sin * f2, self.free_speed_rad_s, self.order)

    @property
    def _cos(self) -> np.ndarray:
        return self.first_cos + self.second_cos

    @property
    def _sin(self) -> np.ndarray:
        return self.first_sin + self.second_sin

    def h_rad_s(self, phi_rad: np.ndarray | float) -> np.ndarray:
        """H(phi) = S_b(phi) - S_a(phi), rad/s."""
        s = self.speed_shift_rad_s(phi_rad)
        return s[1] - s[0]

    def slope_per_s(self, phi_rad: np.ndarray | float) -> np.ndarray:
        """H'(phi), 1/s."""
        s = _trig(self._cos, self._sin, phi_rad, derivative=True)
        return s[1] - s[0]

    def speed_shift_rad_s(self, phi_rad: np.ndarray | float) -> np.ndarray:
        """(S_a(phi), S_b(phi)) on the first axis: each spinner's averaged speed change, rad/s."""
        return _trig(self._cos, self._sin, phi_rad)

    @cached_property
    def _grid_h(self) -> np.ndarray:
        """H at the root grid's points (k + 1/2) P / ROOT_GRID, k = 0..ROOT_GRID - 1."""
        return self.h_rad_s(_ROOT_POINTS)

    def _bisect(self, lo: np.ndarray, hi: np.ndarray, delta_omega: np.ndarray) -> np.ndarray:
        """Zeros of Delta Omega + H bracketed by [lo, hi] (elementwise, any order of signs), to rounding.

        BISECTIONS halvings, then NEWTON_STEPS Newton steps kept inside the bracket (each squares the error).
        """
        f_lo = delta_omega + self.h_rad_s(lo)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            f_mid = delta_omega + self.h_rad_s(mid)
            left = np.sign(f_mid) == np.sign(f_lo)
            lo, f_lo = np.where(left, mid, lo), np.where(left, f_mid, f_lo)
            hi = np.where(left, hi, mid)
        x = 0.5 * (lo + hi)
        low, high = np.minimum(lo, hi), np.maximum(lo, hi)
        for _ in range(NEWTON_STEPS):
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = x - (delta_omega + self.h_rad_s(x)) / self.slope_per_s(x)
            x = np.where(np.isfinite(newton) & (newton >= low) & (newton <= high), newton, x)
        return x

    def states(self, delta_omega_rad_s: float = 0.0) -> tuple[LockedState, ...]:
        """The phase-locked states at ``delta_omega_rad_s`` (zeros of Delta Omega + H), by phase in [0, 2 pi/3)."""
        g = delta_omega_rad_s + np.append(self._grid_h, self._grid_h[0])
        i = np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:]))
        step = PERIOD_RAD / ROOT_GRID
        lo = _ROOT_POINTS[i]
        phi = self._bisect(lo, lo + step, np.full(i.size, float(delta_omega_rad_s)))
        return tuple(sorted((LockedState(_wrap(x), float(self.slope_per_s(x))) for x in phi),
                            key=lambda state: state.phi_rad))

    @cached_property
    def band(self) -> tuple[float, float]:
        """The locking band [-max H, -min H]: the Delta Omega for which a locked state exists, rad/s."""
        h = self._grid_h

        def refined(sign: float) -> float:  # max of sign * H near the grid's best sample
            x = _ROOT_POINTS[int(np.argmax(sign * h))]
            step = PERIOD_RAD / ROOT_GRID
            res = minimize_scalar(lambda y: -sign * float(self.h_rad_s(y)), bounds=(x - step, x + step),
                                  method="bounded", options={"xatol": 1e-12})
            return max(float(np.max(sign * h)), -float(res.fun))

        return (-refined(1.0), refined(-1.0))

    def drift_rates_rad_s(self, delta_omega_rad_s: np.ndarray) -> np.ndarray:
        """Mean dphi/dt at each Delta Omega: 0 inside the band, else P / integral dphi / (Delta Omega + H)."""
        dw = np.atleast_1d(np.asarray(delta_omega_rad_s, dtype=float))
        lo, hi = self.band
        out = np.zeros(dw.shape)
        drift = (dw < lo) | (dw > hi)
        if drift.any():
            h = self.h_rad_s(PERIOD_RAD * np.arange(DRIFT_GRID) / DRIFT_GRID)
            out[drift] = 1.0 / np.mean(1.0 / (dw[drift, None] + h[None, :]), axis=1)
        return out

    def attractors(self, phi0_rad: np.ndarray, delta_omega_rad_s: np.ndarray) -> np.ndarray:
        """The state the flow reaches from each phi(0) at each Delta Omega (broadcast): phases, NaN if it drifts.

        From phi(0) the flow moves in the sign of Delta Omega + H(phi(0)) to the first zero on its way;
        a phi(0) on a state (|Delta Omega + H| <= 1e-12 max|H|) stays there. Phases are unwrapped
        (within one period of phi(0)).
        """
        x0, dw = np.broadcast_arrays(np.asarray(phi0_rad, dtype=float), np.asarray(delta_omega_rad_s, dtype=float))
        x0, dw = x0.ravel(), dw.ravel()
        v0 = dw + self.h_rad_s(x0)
        up = v0 > 0.0
        step = PERIOD_RAD / ROOT_GRID
        base = np.floor(x0 / PERIOD_RAD) * PERIOD_RAD
        first = np.floor((x0 - base) / step - 0.5).astype(int) + 1  # first grid point above x0 (may be ROOT_GRID)
        k = np.arange(ROOT_GRID)
        idx = np.where(up[:, None], first[:, None] + k, first[:, None] - 1 - k)  # walk in the flow's direction
        g = dw[:, None] + self._grid_h[np.mod(idx, ROOT_GRID)]
        crossed = np.where(up[:, None], g <= 0.0, g >= 0.0)
        found = crossed.any(axis=1)
        j = np.argmax(crossed, axis=1)
        point = base + (idx[np.arange(idx.shape[0]), j] + 0.5) * step
        before = np.where(j == 0, x0, point - np.where(up, step, -step))
        out = np.full(x0.shape, np.nan)
        sel = found
        out[sel] = self._bisect(before[sel], point[sel], dw[sel])
        stay = np.abs(v0) <= 1e-12 * max(float(np.max(np.abs(self._grid_h))), 1e-300)
        out[stay] = x0[stay]
        return out

    def attractor(self, phi0_rad: float, delta_omega_rad_s: float = 0.0) -> LockedState | None:
        """:meth:`attractors` of one phi(0), as a state (phase in [0, 2 pi/3)), or None if it drifts."""
        (phi,) = self.attractors(np.array([phi0_rad]), np.array([delta_omega_rad_s]))
        if math.isnan(phi):
            return None
        return LockedState(_wrap(phi), float(self.slope_per_s(phi)))


def pair_phase_model(base: SimParams, d_mm: float, order: int = DEFAULT_ORDER,
                     map_rel_tol: float = DEFAULT_MAP_REL_TOL,
                     r_range_mm: tuple[float, float] | None = None) -> PhaseModel:
    """The phase model of ``base``'s first spinner paired with itself at ``d_mm`` (``base``'s drive).

    The torque map is built at gamma = 1 g and scaled by gamma^2 (one map serves every gamma);
    ``r_range_mm``: the force table's range (shared by the spacings of a sweep).
    """
    drive = base.drive
    unit = pair_params(base.replace(drive=Drive(drive.frequency_hz, 1.0)), d_mm)
    model = SpinnerModel(unit, torques="map", map_rel_tol=map_rel_tol, r_range_mm=r_range_mm)
    (pair_map,) = model.maps.maps
    pm = PhaseModel.from_pair_map(pair_map, base.tau_nu_s, base.inertia_g_mm2, base.spinners[0].free_speed_rad_s,
                                  order)
    return pm.scaled(drive.gamma_g**2)


# ----------------------------------------------------------------------------- atlases
def _atlas(kind: str, base: SimParams, d_over_lambda: Sequence[float], x_values: Sequence[float],
           frequency_hz: Sequence[float] | None, gamma_g: Sequence[float] | None, order: int,
           map_rel_tol: float) -> list[dict[str, Any]]:
    freqs = _axis(frequency_hz, base.drive.frequency_hz, "frequency_hz")
    gammas = _axis(gamma_g, base.drive.gamma_g, "gamma_g")
    dls = _axis(d_over_lambda, 1.0, "d_over_lambda")
    xs = _axis(x_values, 0.0, "the second axis")
    rows: list[dict[str, Any]] = []
    for f in freqs:
        unit = base.replace(drive=Drive(f, 1.0))
        lam = wavelength_mm(unit)
        r_range = sweep_r_range_mm([dl * lam for dl in dls])
        units = {dl: pair_phase_model(unit, dl * lam, order, map_rel_tol, r_range) for dl in dls}
        for g in gammas:
            Drive(f, g)
            for dl in dls:
                head = {"d_over_lambda": dl, "d_mm": dl * lam}
                drive = {"frequency_hz": f, "gamma_g": g}
                rows += [{**head, **row, **drive} for row in _column(kind, units[dl].scaled(g * g), xs)]
    return rows


def _column(kind: str, pm: PhaseModel, xs: list[float]) -> list[dict[str, Any]]:
    """The columns of :func:`.atlas._run_row` between the spacing and the drive, from the phase model."""
    x = np.asarray(xs, dtype=float)
    if kind == "mean-phase":
        phi = pm.attractors(x, 0.0)
        speeds = np.abs(pm.free_speed_rad_s + pm.speed_shift_rad_s(phi)).mean(axis=0)
        folded = fold_phase(phi)
        return [{"phi0_rad": float(x0), "mean_phase_rad": float(p), "mode": locked_mode(float(p)),
                 "mean_speed_rad_s": float(v), "amplitude_death": False}
                for x0, p, v in zip(x, folded, speeds, strict=True)]
    phi = pm.attractors(0.0, x)
    rates = pm.drift_rates_rad_s(x)
    out = []
    for dw, p, rate in zip(x, phi, rates, strict=True):
        locked = not math.isnan(p)
        out.append({"delta_omega_rad_s": float(dw), "mode": locked_mode(float(fold_phase(p))) if locked else "drift",
                    "locked": locked, "drift_rate_rad_s": 0.0 if locked else float(rate)})
    return out


def mean_phase_atlas(base: SimParams, d_over_lambda: Sequence[float], phi0_rad: Sequence[float], *,
                     frequency_hz: Sequence[float] | None = None, gamma_g: Sequence[float] | None = None,
                     order: int = DEFAULT_ORDER, map_rel_tol: float = DEFAULT_MAP_REL_TOL) -> list[dict[str, Any]]:
    """Fig. 5b from the phase model: the state reached from each phi(0) at Delta Omega = 0.

    Rows have the columns and order of :func:`.atlas.mean_phase_sweep`; the mean phase is the
    reached state's (the long-time limit, not a finite run's smoothed end), ``amplitude_death``
    is always False (first-order averaging cannot stop the rotation).
    """
    return _atlas("mean-phase", base, d_over_lambda, phi0_rad, frequency_hz, gamma_g, order, map_rel_tol)


def locking_band_atlas(base: SimParams, d_over_lambda: Sequence[float], delta_omega_rad_s: Sequence[float], *,
                       frequency_hz: Sequence[float] | None = None, gamma_g: Sequence[float] | None = None,
                       order: int = DEFAULT_ORDER, map_rel_tol: float = DEFAULT_MAP_REL_TOL) -> list[dict[str, Any]]:
    """Fig. 6h from the phase model: from phi(0) = 0, the state reached or the mean drift rate.

    Rows have the columns and order of :func:`.atlas.locking_band`; a locked row's drift rate is 0.
    """
    return _atlas("locking-band", base, d_over_lambda, delta_omega_rad_s, frequency_hz, gamma_g, order, map_rel_tol)


def write_h_csv(pm: PhaseModel, phi_rad: np.ndarray, path: Any) -> None:
    """Columns phi_rad, h_rad_s at full double precision."""
    table = np.column_stack([phi_rad, pm.h_rad_s(phi_rad)])
    np.savetxt(path, table, delimiter=",", header="phi_rad,h_rad_s", comments="", fmt="%.17g")


def plot_h(pm: PhaseModel, path: Any, title: str) -> None:
    """H(phi) over one period with its states (filled: stable) and the band edges."""
    from .analysis import pyplot

    plt = pyplot()
    phi = np.linspace(0.0, PERIOD_RAD, 721)
    fig, ax = plt.subplots(figsize=(7, 3.8), constrained_layout=True)
    ax.plot(phi, pm.h_rad_s(phi), color="tab:blue", label="H(φ)")
    ax.axhline(0.0, color="0.6", lw=0.8)
    lo, hi = pm.band
    for v in (-lo, -hi):
        ax.axhline(v, color="0.4", ls=":", lw=1.0)
    for s in pm.states():
        ax.plot([s.phi_rad], [0.0], "o", color="k", mfc="k" if s.stable else "w")
    ax.set_xlabel("φ = θ₂ − θ₁ (rad)")
    ax.set_ylabel("H(φ) (rad/s)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
