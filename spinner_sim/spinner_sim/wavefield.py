"""The bath's surface height from the spinners' point sources (the paper's Fig. 4a); units mm, s, rad.

Every point of every spinner's 24-point skeleton (``geometry.skeleton_mm``, the
same sources as the wave force's) emits the wave of a vibrating point source
(paper, model section):

    h(x, t) = Re[H(x) e^{i phi}],   phi = omega t, the bath's phase (bath position
                                      z = gamma/omega^2 cos phi, Fig. 1a),
    H(x)    = sum_j G(|x - x_j|),
    G(r)    = A sum_p K_0(z_p) / (3 D_p),   z_p = -k_p k_c r,   A = F_0 / (4 sigma),
    F_0     = alpha m gamma,

with K_0 = H_0 - Y_0 (``special.h0_minus_y0``), k_p the four roots of the
dispersion polynomial and D_p their denominators (``wave_force.dispersion_roots``,
``wave_force.mode_denominators``), m = I / sum r^2 the point mass
(``geometry.point_mass_g``) and alpha, the fluid and the drive from
:class:`~spinner_sim.params.SimParams`. The wave force of ``wave_force`` is
<m zddot grad h> of this field (dK_0/dz = H_{-1} + Y_1), so the torques and this
picture cannot disagree. H is in mm; typical heights are 1-50 um.

Laplacian (for the camera's caustics), from Struve's equation
H_0'' + H_0'/z + H_0 = 2/(pi z) and Bessel's for Y_0:

    nabla^2 G(r) = A sum_p (k_p k_c)^2 (2/(pi z_p) - K_0(z_p)) / (3 D_p)   (1/mm).

Far field: only the root with Re k_p > 0 (the propagating capillary wave) gives a
Hankel term in K_0's connection formula; beyond a few mm G(r) is
A (-2i) H^(2)_0(k_p k_c r) / (3 D_p), an outgoing wave of wavelength
2 pi / (k_c Re k_p) that decays as e^{Im(k_p) k_c r} / sqrt(r) (the other terms
cancel to O(beta / (k_c r)^3): sum_p k_p^j / P'(k_p) = 0 for j = 0, 1, 2).

Fields on grids are evaluated from radial tables of G (linear interpolation,
step 5 um by default, relative error < 1e-5 beyond 0.1 mm of a source); closer
than ``R_FLOOR_MM`` to a source (inside the spinner's body) the value at that
distance is used.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy import special as sp

from .geometry import point_mass_g, rotate, skeleton_mm
from .params import SimParams
from .special import h0_minus_y0
from .wave_force import DriveFluid, dispersion_roots, mode_denominators, wave_scales

R_FLOOR_MM = 0.01
"""Distances below this (inside a spinner's body) are evaluated at this distance, mm."""
TABLE_STEP_MM = 0.005
"""Default step of the radial tables, mm (about lambda / 700 at 90 Hz)."""

__all__ = [
    "R_FLOOR_MM",
    "RadialTable",
    "SourceKernel",
    "Wavefield",
    "body_laplacian_grid",
    "compute_wavefield",
    "source_positions_mm",
]


class SourceKernel:
    """The wave of one point source for a drive: G(r) (mm) and its Laplacian (1/mm).

    Built from a SimParams (fluid, drive, alpha, inertia). Attributes: ``drive``
    (DriveFluid), ``k_c_per_mm``, ``eps``, ``beta``, ``roots``, ``k_wave`` (the
    propagating root, Re k > 0), ``amplitude_mm`` (A = alpha m gamma / (4 sigma)),
    ``wavelength_mm`` (2 pi / (k_c Re k_wave)) and ``decay_length_mm``
    (1 / (k_c |Im k_wave|)).
    """

    def __init__(self, params: SimParams) -> None:
        fluid = params.fluid
        self.drive = DriveFluid(f_hz=params.drive.frequency_hz, gamma_g=params.drive.gamma_g, rho_g_mm3=fluid.rho_g_mm3,
                                sigma_g_s2=fluid.sigma_g_s2, mu_g_mm_s=fluid.mu_g_mm_s, g_mm_s2=fluid.g_mm_s2)
        scales = wave_scales(self.drive)
        self.k_c_per_mm = scales.k_c_per_mm
        self.eps, self.beta = scales.eps, scales.beta
        self.roots = dispersion_roots(self.eps, self.beta)
        self._three_d = 3.0 * mode_denominators(self.roots, self.eps, self.beta)
        propagating = np.nonzero(self.roots.real > 0.0)[0]
        if propagating.size != 1:
            raise ValueError(f"expected one propagating root (Re k > 0), got roots {self.roots}")
        self._wave_index = int(propagating[0])
        self.k_wave = complex(self.roots[self._wave_index])
        force_amplitude = params.alpha * point_mass_g(params.inertia_g_mm2) * self.drive.gamma_mm_s2
        self.amplitude_mm = force_amplitude / (4.0 * fluid.sigma_g_s2)
        self.wavelength_mm = 2.0 * math.pi / (self.k_c_per_mm * self.k_wave.real)
        self.decay_length_mm = 1.0 / (self.k_c_per_mm * abs(self.k_wave.imag))

    def _z(self, r_mm: np.ndarray) -> np.ndarray:
        r = np.maximum(np.asarray(r_mm, dtype=float), R_FLOOR_MM)
        return np.multiply.outer(r, -self.roots * self.k_c_per_mm)

    def height_mm(self, r_mm: np.ndarray) -> np.ndarray:
        """Complex amplitude G(r) of the height at distance r (mm) from a source, mm."""
        return self.amplitude_mm * (h0_minus_y0(self._z(r_mm)) / self._three_d).sum(axis=-1)

    def laplacian_per_mm(self, r_mm: np.ndarray) -> np.ndarray:
        """Complex amplitude of nabla^2 G at distance r (mm), 1/mm."""
        z = self._z(r_mm)
        k2 = (self.roots * self.k_c_per_mm) ** 2
        terms = k2 * (2.0 / (math.pi * z) - h0_minus_y0(z)) / self._three_d
        return self.amplitude_mm * terms.sum(axis=-1)

    def far_field_mm(self, r_mm: np.ndarray) -> np.ndarray:
        """The propagating root's Hankel term A (-2i) H^(2)_0(k k_c r) / (3 D) alone, mm."""
        w = self.k_wave * self.k_c_per_mm * np.asarray(r_mm, dtype=float)
        return self.amplitude_mm * (-2j) * sp.hankel2(0, w) / self._three_d[self._wave_index]

    def table(self, r_max_mm: float, quantity: str = "height", step_mm: float = TABLE_STEP_MM) -> RadialTable:
        """A :class:`RadialTable` of ``quantity`` ("height" or "laplacian") on [0, r_max_mm]."""
        fn = {"height": self.height_mm, "laplacian": self.laplacian_per_mm}.get(quantity)
        if fn is None:
            raise ValueError(f"quantity must be 'height' or 'laplacian', got {quantity!r}")
        n = math.ceil(r_max_mm / step_mm) + 2
        return RadialTable(fn(np.arange(n) * step_mm), step_mm)


class RadialTable:
    """Values of a radial function on r = 0, step, 2 step, ...; linear interpolation, clamped at the end."""

    def __init__(self, values: np.ndarray, step_mm: float) -> None:
        self.values = np.ascontiguousarray(values)
        self.step_mm = float(step_mm)
        self.r_max_mm = (len(self.values) - 2) * self.step_mm

    def __call__(self, r_mm: np.ndarray) -> np.ndarray:
        s = np.minimum(np.asarray(r_mm, dtype=np.float64) / self.step_mm, len(self.values) - 1.000001)
        i = s.astype(np.intp)
        t = s - i
        lo = self.values[i]
        return lo + t * (self.values[i + 1] - lo)


def source_positions_mm(params: SimParams, theta_rad: np.ndarray | None = None) -> np.ndarray:
    """Lab positions (N * 24, 2) of every spinner's point sources at angles theta (default theta0), mm."""
    theta = [s.theta0_rad for s in params.spinners] if theta_rad is None else list(np.asarray(theta_rad, float))
    if len(theta) != params.n:
        raise ValueError(f"theta_rad needs {params.n} values (one per spinner), got {len(theta)}")
    return np.vstack([rotate(skeleton_mm(s.design, s.chirality), th) + np.asarray(s.position_mm)
                      for s, th in zip(params.spinners, theta, strict=True)])


def _field_from_table(table: RadialTable, sources_mm: np.ndarray, x_mm: np.ndarray, y_mm: np.ndarray) -> np.ndarray:
    """sum over sources of table(|(x, y) - source|) on the grid of x (columns) and y (rows)."""
    xx, yy = np.meshgrid(np.asarray(x_mm, float), np.asarray(y_mm, float))
    out = np.zeros(xx.shape, dtype=table.values.dtype)
    for sx, sy in sources_mm:
        out += table(np.hypot(xx - sx, yy - sy))
    return out


@dataclass(frozen=True)
class Wavefield:
    """The bath's surface on a grid: ``height_mm`` (complex amplitude H, rows = y, columns = x).

    ``x_mm`` and ``y_mm`` are the grid's coordinates (1-D, lab mm, y up);
    :meth:`at_phase` gives the real height Re[H e^{i phi}] at a bath phase.
    ``inside_spinner`` marks grid points covered by a spinner's outline (the bath
    is not visible there). ``wavelength_mm`` and ``decay_length_mm`` are the
    propagating wave's.
    """

    x_mm: np.ndarray
    y_mm: np.ndarray
    height_mm: np.ndarray
    inside_spinner: np.ndarray
    frequency_hz: float
    gamma_g: float
    wavelength_mm: float
    decay_length_mm: float
    capillary_wavelength_mm: float
    """2 pi / k_c, the paper's lambda for d / lambda (3.56 mm at 90 Hz)."""

    def at_phase(self, phase_rad: float) -> np.ndarray:
        """Real surface height h = Re[H e^{i phase}] in mm."""
        return (self.height_mm * complex(math.cos(phase_rad), math.sin(phase_rad))).real

    def plot(self, path: str | Path, phase_rad: float) -> None:
        """PNG of the height at ``phase_rad`` in um (diverging colour map, symmetric limits at the 99.5th
        percentile of |h| on the bath), axes in mm, spinners drawn grey."""
        from .analysis import pyplot

        plt = pyplot()
        height_um = 1e3 * self.at_phase(phase_rad)
        bath = height_um[~self.inside_spinner]
        limit = float(np.percentile(np.abs(bath), 99.5)) if bath.size else 1.0
        shown = np.ma.masked_where(self.inside_spinner, height_um)
        aspect = (self.y_mm[-1] - self.y_mm[0]) / max(self.x_mm[-1] - self.x_mm[0], 1e-9)
        fig, ax = plt.subplots(figsize=(8.0, max(2.5, 8.0 * aspect + 0.8)))
        ax.set_facecolor("0.6")
        image = ax.pcolormesh(self.x_mm, self.y_mm, shown, cmap="RdBu_r", vmin=-limit, vmax=limit, shading="auto")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(f"surface height, f = {self.frequency_hz:g} Hz, γ = {self.gamma_g:g} g, bath phase "
                     f"{phase_rad:.3g} rad; wavelength {self.wavelength_mm:.3f} mm "
                     f"(2π/k_c = {self.capillary_wavelength_mm:.3f} mm)", fontsize=9)
        fig.colorbar(image, ax=ax, label="h (µm)", shrink=0.9)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)

    def save_npz(self, path: str | Path, phase_rad: float) -> None:
        """Arrays with their units: x_mm, y_mm, height_um (at phase_rad), amplitude_um (|H|), phase_rad,
        inside_spinner, frequency_hz, gamma_g, wavelength_mm, decay_length_mm, capillary_wavelength_mm."""
        np.savez_compressed(
            path, x_mm=self.x_mm, y_mm=self.y_mm, height_um=1e3 * self.at_phase(phase_rad),
            amplitude_um=1e3 * np.abs(self.height_mm), phase_rad=phase_rad, inside_spinner=self.inside_spinner,
            frequency_hz=self.frequency_hz, gamma_g=self.gamma_g, wavelength_mm=self.wavelength_mm,
            decay_length_mm=self.decay_length_mm, capillary_wavelength_mm=self.capillary_wavelength_mm)


def _inside_outlines(params: SimParams, theta: list[float], x_mm: np.ndarray, y_mm: np.ndarray) -> np.ndarray:
    from matplotlib.path import Path as PolyPath

    from .outlines import load_outline

    xx, yy = np.meshgrid(x_mm, y_mm)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    inside = np.zeros(len(pts), bool)
    for s, th in zip(params.spinners, theta, strict=True):
        poly = rotate(load_outline(s.design, s.chirality), th) + np.asarray(s.position_mm)
        inside |= PolyPath(poly).contains_points(pts)
    return inside.reshape(xx.shape)


def compute_wavefield(params: SimParams, x_mm: np.ndarray, y_mm: np.ndarray,
                      theta_rad: np.ndarray | None = None, step_mm: float = TABLE_STEP_MM) -> Wavefield:
    """The complex surface height of all spinners at angles theta (default theta0) on the x-y grid."""
    x, y = np.asarray(x_mm, float), np.asarray(y_mm, float)
    if x.ndim != 1 or y.ndim != 1 or not (x.size and y.size) or not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise ValueError("x_mm and y_mm must be non-empty 1-D arrays of finite numbers")
    kernel = SourceKernel(params)
    sources = source_positions_mm(params, theta_rad)
    corners = np.array([[x.min(), y.min()], [x.max(), y.max()]])
    reach = float(np.max(np.abs(sources[:, None, :] - corners[None, :, :]).sum(axis=-1)))  # >= any distance
    field = _field_from_table(kernel.table(reach, "height", step_mm), sources, x, y)
    theta = [s.theta0_rad for s in params.spinners] if theta_rad is None else list(np.asarray(theta_rad, float))
    return Wavefield(x, y, field, _inside_outlines(params, theta, x, y), kernel.drive.f_hz, kernel.drive.gamma_g,
                     kernel.wavelength_mm, kernel.decay_length_mm, 2.0 * math.pi / kernel.k_c_per_mm)


@lru_cache(maxsize=8)
def _laplacian_grid_cached(params: SimParams, skeleton: tuple[tuple[float, float], ...], step_mm: float,
                           half_size: int) -> np.ndarray:
    kernel = SourceKernel(params)
    axis = (np.arange(2 * half_size + 1) - half_size) * step_mm
    reach = math.sqrt(2.0) * half_size * step_mm + max(math.hypot(*p) for p in skeleton)
    table = kernel.table(reach, "laplacian", 0.01)
    grid = _field_from_table(table, np.asarray(skeleton), axis, -axis)  # rows from +y down, like an image
    out = np.empty((*grid.shape, 2), np.float32)
    out[..., 0], out[..., 1] = grid.real, grid.imag
    out.setflags(write=False)
    return out


def body_laplacian_grid(params: SimParams, design: str, chirality: int, step_mm: float,
                        radius_mm: float) -> np.ndarray:
    """nabla^2 H of one spinner at theta = 0 on a square grid about its centre, (2n+1, 2n+1, 2) float32.

    Channels: real and imaginary part, 1/mm, for the drive of ``params`` (only the
    fluid, drive, alpha and inertia are used). Row i, column j is the body point
    ((j - n) step, (n - i) step) mm (rows from +y down, like an image), n =
    ceil(radius / step). Cached (a few tenths of a second to build). The field is
    linear in gamma: build it at gamma_g = 1 and scale.
    """
    half = math.ceil(radius_mm / step_mm)
    skeleton = tuple(map(tuple, skeleton_mm(design, chirality).tolist()))
    key = dataclasses.replace(params, spinners=params.spinners[:1])
    return _laplacian_grid_cached(key, skeleton, float(step_mm), half)
