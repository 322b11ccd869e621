"""Point-source skeleton of a spinner and placement of spinners (units: mm, rad).

The skeleton is the 24-point model of MODEL_NOTES.md ("Geometry: 24 point sources"):
per arm 8 points evenly spaced in x from 0 to L cos 20 deg on the line
y = tan(20 deg) |x| (L = 5.7 mm), rotated by -2.5 deg, translated by
(-1.622, +0.876) mm, mirrored x -> -s x for chirality s; the other two arms are
this arm rotated by s 4 pi/3 and s 2 pi/3. The body frame is the lab frame at
theta = 0 and the body turns rigidly by theta (CCW seen from above) about (0, 0).

Designs: the point skeleton is known for "main" (q = 0.6). ASSUMPTION for
"phase_lock" (q = 0.25) and "phase_drift" (q = 0.76): the same skeleton. Those
designs keep the overall size, the long arm and the wedge opening of "main" and
change only the short-to-long arm ratio q (paper, "Non-Identical Spinners"); the
paper's own simulations of non-identical pairs keep every model parameter and vary
only the free speed Omega_n. So here a design enters the wave model only through
its free speed (a per-spinner parameter); its real outline is used for rendering.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .outlines import DESIGNS

ARM_LENGTH_MM = 5.7  # long-arm length L
POINTS_PER_ARM = 8
ARM_LINE_DEG = 20.0
ARM_ROTATION_DEG = -2.5
ARM_OFFSET_MM = (-1.622, 0.876)
N_ARMS = 3
N_POINTS = N_ARMS * POINTS_PER_ARM


def _rotation(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


@lru_cache(maxsize=4)
def _skeleton_cached(design: str, chirality: int) -> np.ndarray:
    if design not in DESIGNS:
        raise ValueError(f"design must be one of {DESIGNS}, got {design!r}")
    if isinstance(chirality, bool) or chirality not in (1, -1):
        raise ValueError(f"chirality must be +1 or -1, got {chirality!r}")
    line = math.radians(ARM_LINE_DEG)
    x = np.linspace(0.0, ARM_LENGTH_MM * math.cos(line), POINTS_PER_ARM)
    arm = np.column_stack([x, math.tan(line) * np.abs(x)])
    arm = arm @ _rotation(math.radians(ARM_ROTATION_DEG)).T + np.asarray(ARM_OFFSET_MM)
    arm[:, 0] *= -chirality
    arms = [arm] + [arm @ _rotation(chirality * a).T for a in (4.0 * math.pi / 3.0, 2.0 * math.pi / 3.0)]
    pts = np.vstack(arms)
    pts.setflags(write=False)
    return pts


def skeleton_mm(design: str = "main", chirality: int = 1) -> np.ndarray:
    """The (24, 2) point sources of one spinner in its body frame, mm (read-only array).

    Rows 0-7, 8-15, 16-23 are the three arms (the second and third rotated by
    s 4 pi/3 and s 2 pi/3). See the module docstring for the design assumption.
    """
    return _skeleton_cached(design, int(chirality) if not isinstance(chirality, bool) else chirality)


def max_radius_mm(design: str = "main") -> float:
    """Largest distance of a skeleton point from the centre, mm (same for both chiralities)."""
    return float(np.max(np.hypot(*skeleton_mm(design, 1).T)))


def point_mass_g(inertia_g_mm2: float, design: str = "main") -> float:
    """Mass of each point source, m = I / sum_i |r_i|^2 (so that sum m r^2 = I), g."""
    pts = skeleton_mm(design, 1)
    return float(inertia_g_mm2 / np.sum(pts**2))


def rotate(points_mm: np.ndarray, theta_rad: float) -> np.ndarray:
    """Rotate body-frame points (K, 2) CCW by ``theta_rad`` about the centre."""
    return np.asarray(points_mm) @ _rotation(float(theta_rad)).T


def pair_centres_mm(spacing_mm: float, axis_angle_rad: float = 0.0) -> np.ndarray:
    """Two centres ``spacing_mm`` apart, symmetric about the origin, along ``axis_angle_rad``."""
    if not math.isfinite(spacing_mm) or spacing_mm <= 0.0:
        raise ValueError(f"spacing_mm must be > 0, got {spacing_mm!r}")
    u = np.array([math.cos(axis_angle_rad), math.sin(axis_angle_rad)])
    return np.vstack([-0.5 * spacing_mm * u, 0.5 * spacing_mm * u])


def lattice_centres_mm(n: int, spacing_mm: float, kind: str = "square") -> np.ndarray:
    """``n`` centres (n, 2) on a square or hexagonal (triangular) lattice of ``spacing_mm``.

    Sites fill rows of ceil(sqrt(n)) sites (hex: alternate rows shifted by half a
    spacing, rows sqrt(3)/2 spacing apart), row by row, centred on the origin.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if not math.isfinite(spacing_mm) or spacing_mm <= 0.0:
        raise ValueError(f"spacing_mm must be > 0, got {spacing_mm!r}")
    if kind not in ("square", "hex"):
        raise ValueError(f"kind must be 'square' or 'hex', got {kind!r}")
    cols = math.ceil(math.sqrt(n))
    k = np.arange(n)
    row, col = k // cols, k % cols
    if kind == "square":
        xy = np.column_stack([col, row]).astype(float)
    else:
        xy = np.column_stack([col + 0.5 * (row % 2), row * math.sqrt(3.0) / 2.0])
    xy *= spacing_mm
    return xy - xy.mean(axis=0)
