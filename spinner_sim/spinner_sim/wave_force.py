"""Time-averaged wave force between two vibrating point sources (units: mm, g, s).

The model is the paper's point-source force as the authors' code computes it
(MODEL_NOTES.md, "The wave force between two point sources"):

    F(r) = F_wave * sum_p Re[ k_p (H_{-1} + Y_1)(-k_p k_c r) / D_p ],
    D_p  = 1 + beta/(3 k_p^2) + (4/3) i eps / k_p + (4/3) eps^2 k_p,
    F_wave = alpha^2 m^2 gamma^2 k_c / (24 sigma),

with k_p (p = 1..4) the roots of eps^2 k^4 + k^3 + 2 i eps k^2 + beta k - 1 = 0,
k_c = (rho omega^2/sigma)^(1/3), l_c = sqrt(sigma/(rho g)), eps = 2 nu k_c^2/omega,
beta = 1/(k_c l_c)^2 and H_{-1}(z) + Y_1(z) = 2/pi - (H_1 - Y_1)(z) (special.py).
F is in g mm/s^2 (1 g mm/s^2 = 1e-6 N); F > 0 is attraction: the force on
source i from source j points along (x_j - x_i)/|x_j - x_i|.

``PointSourceForce.exact`` evaluates this directly (within 5e-16 of max|F| of an
mpmath evaluation at >= 100 digits, r in 0.5..100 mm, f in 40..150 Hz);
``PointSourceForce.table`` builds a cubic-spline ``ForceTable`` over an r range
whose error against ``exact`` is measured at build time (default <= 1e-7 of max|F|).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from spinner_common.validate import finite, non_negative, positive

from .constants import ALPHA, G_MM_S2, MU_G_MM_S, RHO_G_MM3, SIGMA_G_S2
from .special import h_minus1_plus_y1

__all__ = [
    "ALPHA",
    "G_MM_S2",
    "MU_G_MM_S",
    "NEWTON_PER_G_MM_S2",
    "RHO_G_MM3",
    "SIGMA_G_S2",
    "DriveFluid",
    "ForceTable",
    "PointSourceForce",
    "WaveScales",
    "dispersion_roots",
    "mode_denominators",
    "wave_force_scale_g_mm_s2",
    "wave_scales",
]

# Paper constants (reference run of Fig. 2 / 5a; MODEL_NOTES.md "Units and parameters").

NEWTON_PER_G_MM_S2 = 1e-6  # 1 g mm/s^2 = 1e-3 kg * 1e-3 m/s^2

DEFAULT_TABLE_REL_TOL = 1e-7  # target: table error <= 1e-7 of max|F| on its range
_TABLE_PAD = 4  # grid steps beyond each end of the range (spline end effects)
_TABLE_MAX_PASSES = 4


@dataclass(frozen=True)
class DriveFluid:
    """Drive and bath: f_hz (Hz), gamma_g (peak bath acceleration / g), rho_g_mm3
    (g/mm^3), sigma_g_s2 (g/s^2 = mN/m), mu_g_mm_s (g/(mm s) = Pa s), g_mm_s2 (mm/s^2).

    Validated on construction: every field finite, f and the fluid properties > 0,
    gamma_g >= 0; a bad value raises ValueError naming the field.
    """

    f_hz: float
    gamma_g: float
    rho_g_mm3: float = RHO_G_MM3
    sigma_g_s2: float = SIGMA_G_S2
    mu_g_mm_s: float = MU_G_MM_S
    g_mm_s2: float = G_MM_S2

    def __post_init__(self) -> None:
        for name in ("f_hz", "rho_g_mm3", "sigma_g_s2", "mu_g_mm_s", "g_mm_s2"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "gamma_g", non_negative("gamma_g", self.gamma_g))

    @property
    def omega_rad_s(self) -> float:
        """Angular drive frequency 2 pi f in rad/s."""
        return 2.0 * math.pi * self.f_hz

    @property
    def gamma_mm_s2(self) -> float:
        """Peak bath acceleration in mm/s^2."""
        return self.gamma_g * self.g_mm_s2


@dataclass(frozen=True)
class WaveScales:
    """Capillary-wave scales of a drive: k_c (1/mm), l_c (mm), eps and beta (dimensionless)."""

    k_c_per_mm: float
    l_c_mm: float
    eps: float
    beta: float

    @property
    def wavelength_mm(self) -> float:
        """lambda = 2 pi / k_c in mm, the wavelength used for d/lambda (MODEL_NOTES)."""
        return 2.0 * math.pi / self.k_c_per_mm


def wave_scales(drive: DriveFluid) -> WaveScales:
    """k_c = (rho omega^2/sigma)^(1/3), l_c = sqrt(sigma/(rho g)), eps = 2 nu k_c^2/omega,
    beta = 1/(k_c l_c)^2 (paper, model section), with nu = mu/rho."""
    omega = drive.omega_rad_s
    k_c = (drive.rho_g_mm3 * omega**2 / drive.sigma_g_s2) ** (1.0 / 3.0)
    l_c = math.sqrt(drive.sigma_g_s2 / (drive.rho_g_mm3 * drive.g_mm_s2))
    nu = drive.mu_g_mm_s / drive.rho_g_mm3
    return WaveScales(k_c_per_mm=k_c, l_c_mm=l_c, eps=2.0 * nu * k_c**2 / omega, beta=1.0 / (k_c * l_c) ** 2)


def _dispersion_poly(eps: float, beta: float) -> np.ndarray:
    return np.array([eps**2, 1.0, 2j * eps, beta, -1.0], dtype=complex)


def dispersion_roots(eps: float, beta: float) -> np.ndarray:
    """The 4 complex roots of eps^2 k^4 + k^3 + 2 i eps k^2 + beta k - 1 = 0.

    This is the authors' polynomial (2 i eps k^2; the paper prints 2 i k^2).
    Eigenvalues of the companion matrix, polished by two Newton steps, sorted by
    (real, imaginary) part. eps must be > 0 (else the degree drops), beta >= 0.
    """
    eps = positive("eps", eps)
    beta = non_negative("beta", beta)
    poly = _dispersion_poly(eps, beta)
    deriv = np.polyder(poly)
    roots = np.roots(poly)
    for _ in range(2):
        roots = roots - np.polyval(poly, roots) / np.polyval(deriv, roots)
    return roots[np.lexsort((roots.imag, roots.real))]


def mode_denominators(roots: np.ndarray, eps: float, beta: float) -> np.ndarray:
    """D_p = 1 + beta/(3 k_p^2) + (4/3) i eps / k_p + (4/3) eps^2 k_p, the denominator of each root's term.

    The same for the wave height (the paper writes 3 D_p) and the force; 3 k_p D_p = P'(k_p), the
    derivative of the dispersion polynomial at the root.
    """
    k = np.asarray(roots, dtype=complex)
    return 1.0 + beta / (3.0 * k**2) + (4.0 / 3.0) * 1j * eps / k + (4.0 / 3.0) * eps**2 * k


def wave_force_scale_g_mm_s2(
    *, alpha: float, point_mass_g: float, gamma_mm_s2: float, k_c_per_mm: float, sigma_g_s2: float
) -> float:
    """F_wave = alpha^2 m^2 gamma^2 k_c / (24 sigma) in g mm/s^2 (= m^2 zeta^2 omega^4 k_c/(24 sigma)
    with zeta = alpha gamma/omega^2): the force scale, quadratic in the bath acceleration gamma."""
    return alpha**2 * point_mass_g**2 * gamma_mm_s2**2 * k_c_per_mm / (24.0 * sigma_g_s2)


def _check_r(r_mm: np.ndarray) -> np.ndarray:
    r = np.asarray(r_mm, dtype=float)
    if r.size and not (np.all(np.isfinite(r)) and np.min(r) > 0.0):
        bad = r[~(np.isfinite(r) & (r > 0.0))].ravel()[0]
        raise ValueError(f"r_mm must be finite and > 0, got {bad!r}")
    return r


class ForceTable:
    """Cubic-spline interpolant of F(r) on a uniform grid over [r_min_mm, r_max_mm].

    Call it on an array of r (mm) to get F (g mm/s^2, positive = attraction);
    r outside the range raises ValueError. Measured at build against the exact
    force at every interval midpoint (off-grid):
      ``max_abs_error`` (g mm/s^2), ``max_abs_force`` (max|F| over nodes and
      midpoints) and ``max_rel_error_of_max`` = max_abs_error / max_abs_force.
    ``grid_start_mm``, ``step_mm``, ``n_nodes`` (the grid, a few steps wider than
    the range) and ``build_time_s`` describe the grid and its cost.
    """

    def __init__(
        self,
        r_min_mm: float,
        r_max_mm: float,
        grid_start_mm: float,
        step_mm: float,
        coef: np.ndarray,
        *,
        max_abs_error: float,
        max_abs_force: float,
        build_time_s: float,
    ) -> None:
        self.r_min_mm = float(r_min_mm)
        self.r_max_mm = float(r_max_mm)
        self.grid_start_mm = float(grid_start_mm)
        self.step_mm = float(step_mm)
        # per interval the local cubic a3 t^3 + a2 t^2 + a1 t + a0, t in [0, 1]: rows (a3, a2, a1, a0)
        self._rows = np.ascontiguousarray(np.asarray(coef, dtype=float).T)
        self._rows.setflags(write=False)
        self.n_nodes = self._rows.shape[0] + 1
        self._inv_step = 1.0 / self.step_mm
        self.max_abs_error = float(max_abs_error)
        self.max_abs_force = float(max_abs_force)
        self.max_rel_error_of_max = self.max_abs_error / self.max_abs_force if self.max_abs_force else 0.0
        self.build_time_s = float(build_time_s)

    @property
    def coefficients(self) -> np.ndarray:
        """(n_nodes - 1, 4) read-only rows (a3, a2, a1, a0) of the cubic on each grid step.

        On step k, r = grid_start_mm + (k + t) step_mm with t in [0, 1], F = a3 t^3 + a2 t^2 + a1 t + a0
        (g mm/s^2); for compiled evaluators of the table.
        """
        return self._rows

    def __call__(self, r_mm: np.ndarray) -> np.ndarray:
        r = np.asarray(r_mm, dtype=float)
        if r.size and not (r.min() >= self.r_min_mm and r.max() <= self.r_max_mm):
            raise ValueError(
                f"r_mm outside the table range [{self.r_min_mm!r}, {self.r_max_mm!r}] mm "
                f"(got {r.min()!r} .. {r.max()!r}); build a table over a wider range"
            )
        s = (r - self.grid_start_mm) * self._inv_step
        i = s.astype(np.intp)  # in range: the grid extends _TABLE_PAD steps past r_max
        t = s - i
        c = np.take(self._rows, i, axis=0)
        out = c[..., 0] * t
        out += c[..., 1]
        out *= t
        out += c[..., 2]
        out *= t
        out += c[..., 3]
        return out

    def scaled(self, factor: float) -> ForceTable:
        """The same table times ``factor`` (e.g. (gamma_new/gamma_old)^2, since F ~ gamma^2)."""
        factor = finite("factor", factor)
        return ForceTable(
            self.r_min_mm,
            self.r_max_mm,
            self.grid_start_mm,
            self.step_mm,
            self._rows.T * factor,
            max_abs_error=self.max_abs_error * abs(factor),
            max_abs_force=self.max_abs_force * abs(factor),
            build_time_s=0.0,
        )


class PointSourceForce:
    """The wave force F(r) between two point sources of equal mass for one drive.

    Keyword arguments: f_hz (Hz, > 0), gamma_g (peak acceleration / g, >= 0),
    point_mass_g (mass m of each source in g, e.g. I / sum |r_i|^2), rho_g_mm3,
    sigma_g_s2, mu_g_mm_s, g_mm_s2 (defaults: the paper's values) and alpha.
    Attributes: inputs (DriveFluid), scales (WaveScales), k_c_per_mm, wavelength_mm,
    l_c_mm, eps, beta, roots (the 4 dispersion roots), f_wave_g_mm_s2 (F_wave).
    """

    def __init__(
        self,
        *,
        f_hz: float,
        gamma_g: float,
        point_mass_g: float,
        rho_g_mm3: float = RHO_G_MM3,
        sigma_g_s2: float = SIGMA_G_S2,
        mu_g_mm_s: float = MU_G_MM_S,
        alpha: float = ALPHA,
        g_mm_s2: float = G_MM_S2,
    ) -> None:
        self.inputs = DriveFluid(
            f_hz=f_hz,
            gamma_g=gamma_g,
            rho_g_mm3=rho_g_mm3,
            sigma_g_s2=sigma_g_s2,
            mu_g_mm_s=mu_g_mm_s,
            g_mm_s2=g_mm_s2,
        )
        self.alpha = non_negative("alpha", alpha)
        self.point_mass_g = positive("point_mass_g", point_mass_g)
        self.scales = wave_scales(self.inputs)
        self.k_c_per_mm = self.scales.k_c_per_mm
        self.wavelength_mm = self.scales.wavelength_mm
        self.l_c_mm = self.scales.l_c_mm
        self.eps = self.scales.eps
        self.beta = self.scales.beta
        self.roots = dispersion_roots(self.eps, self.beta)
        k = self.roots
        self._weights = k / mode_denominators(k, self.eps, self.beta)
        self._arg_scale = -k * self.k_c_per_mm  # z_p = -k_p k_c r
        self.f_wave_g_mm_s2 = wave_force_scale_g_mm_s2(
            alpha=self.alpha,
            point_mass_g=self.point_mass_g,
            gamma_mm_s2=self.inputs.gamma_mm_s2,
            k_c_per_mm=self.k_c_per_mm,
            sigma_g_s2=self.inputs.sigma_g_s2,
        )

    def dimensionless(self, r_mm: np.ndarray) -> np.ndarray:
        """F(r) / F_wave = sum_p Re[k_p (H_{-1} + Y_1)(-k_p k_c r) / D_p]; same shape as r_mm."""
        r = _check_r(r_mm)
        z = np.multiply.outer(r.ravel(), self._arg_scale)
        # einsum rather than a BLAS product: no thread start-up for this (n, 4) x (4,) product
        return np.einsum("ij,j->i", h_minus1_plus_y1(z), self._weights).real.reshape(r.shape)

    def exact(self, r_mm: np.ndarray) -> np.ndarray:
        """F(r) in g mm/s^2 (positive = attraction) by direct evaluation; same shape as r_mm.

        r_mm must be finite and > 0 (ValueError otherwise).
        """
        return self.f_wave_g_mm_s2 * self.dimensionless(r_mm)

    def table(self, r_min_mm: float, r_max_mm: float, rel_tol: float = DEFAULT_TABLE_REL_TOL) -> ForceTable:
        """A ``ForceTable`` over [r_min_mm, r_max_mm] with measured error <= rel_tol * max|F|.

        Not-a-knot cubic spline on a uniform grid that extends _TABLE_PAD steps
        beyond the range (where r > 0 allows), so that the larger end-interval
        error of the spline falls outside it. The first step comes from the
        shortest length scale (the propagating wave 1/(k_c Re k) and the near
        field ~ r_min/2); it is then refined from the error measured at every
        interval midpoint in the range until the bound holds (ValueError if not).
        """
        start = time.perf_counter()
        r_min = positive("r_min_mm", r_min_mm)
        r_max = positive("r_max_mm", r_max_mm)
        if not r_max > r_min:
            raise ValueError(f"r_max_mm must be > r_min_mm, got {r_min_mm!r} .. {r_max_mm!r}")
        rel_tol = positive("rel_tol", rel_tol)
        # the propagating root has the largest |Re k| after the strongly damped k ~ -1/eps^2
        wave_length = 1.0 / (self.k_c_per_mm * float(np.sort(np.abs(self.roots.real))[-2]))
        # interior spline error ~ h^4 |F''''| / 384, |F''''| ~ max|F| / length^4, where the
        # length is the wave's 1/(k_c Re k) or, in the near field, about r/2
        step = min(wave_length, 0.5 * r_min) * (384.0 * 0.5 * rel_tol) ** 0.25
        for _ in range(_TABLE_MAX_PASSES):
            n_int = max(4, math.ceil((r_max - r_min) / step))
            h = (r_max - r_min) / n_int
            pad_lo = min(_TABLE_PAD, int(0.5 * r_min / h))
            nodes = r_min + h * np.arange(-pad_lo, n_int + _TABLE_PAD + 1)
            mids = r_min + h * (np.arange(n_int) + 0.5)
            values = self.dimensionless(np.concatenate([nodes, mids]))
            f_nodes, f_mids = values[: nodes.size], values[nodes.size :]
            from scipy.interpolate import CubicSpline  # here: slow to import; the run's checks load the model

            c = CubicSpline(nodes, f_nodes).c * np.array([h**3, h**2, h, 1.0])[:, None]
            in_range = c[:, pad_lo : pad_lo + n_int]
            err = float(
                np.max(np.abs(((in_range[0] * 0.5 + in_range[1]) * 0.5 + in_range[2]) * 0.5 + in_range[3] - f_mids))
            )
            fmax = float(np.max(np.abs(np.concatenate([f_nodes[pad_lo : pad_lo + n_int + 1], f_mids]))))
            if err <= rel_tol * fmax:
                return ForceTable(
                    r_min,
                    r_max,
                    r_min - pad_lo * h,
                    h,
                    c * self.f_wave_g_mm_s2,
                    max_abs_error=err * self.f_wave_g_mm_s2,
                    max_abs_force=fmax * self.f_wave_g_mm_s2,
                    build_time_s=time.perf_counter() - start,
                )
            step = h * min(0.8, 0.95 * (rel_tol * fmax / err) ** 0.25)
        raise ValueError(
            f"could not tabulate F on [{r_min!r}, {r_max!r}] mm to rel_tol={rel_tol!r} "
            f"(measured {err / fmax!r} with step {h!r} mm)"
        )
