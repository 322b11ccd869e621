"""Real spinner outlines (sections through the CAD moulds), in the body frame.

Polygons in millimetres, counter-clockwise seen from above, centred on the
spinner's rotation centre and oriented so that the MODEL_NOTES 24-point skeleton
(chirality +1, theta = 0) lies along the arms. See data/outlines/README.md.
"""

from __future__ import annotations

import functools
import io
from importlib import resources
from pathlib import Path

import numpy as np

DESIGNS: tuple[str, ...] = ("main", "phase_lock", "phase_drift")
"""Spinner designs (CAD moulds MainSpinnerDesign, KuramotoPhaseLock, KuramotoPhaseDrift): the one list."""


def outline_file(design: str) -> Path:
    """The CSV file (x_mm, y_mm, chirality +1) of ``design``'s outline, for readers outside this package."""
    if design not in DESIGNS:
        raise ValueError(f"design: unknown spinner design {design!r}; expected one of {DESIGNS}")
    return Path(str(resources.files("spinner_sim").joinpath("data").joinpath("outlines").joinpath(f"{design}.csv")))


@functools.cache
def _read_outline(design: str) -> np.ndarray:
    text = outline_file(design).read_text()
    poly = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, dtype=np.float64)
    poly.setflags(write=False)
    return poly


def load_outline(design: str, chirality: int = 1) -> np.ndarray:
    """Outline polygon of ``design`` in the body frame at theta = 0, (K, 2) mm.

    ``chirality`` +1 is the stored outline; -1 mirrors x -> -x (the vertex order
    is reversed so the polygon stays counter-clockwise).
    """
    if design not in DESIGNS:
        raise ValueError(f"design: unknown spinner design {design!r}; expected one of {DESIGNS}")
    if chirality not in (1, -1):
        raise ValueError(f"chirality: must be +1 or -1, got {chirality!r}")
    poly = np.array(_read_outline(design))
    if chirality == -1:
        poly = (poly * np.array([-1.0, 1.0]))[::-1].copy()
    return poly


@functools.cache
def outline_radius_mm(design: str) -> float:
    """Largest distance of the outline of ``design`` from its rotation centre, mm (either chirality)."""
    return float(np.max(np.hypot(*load_outline(design).T)))


def polygon_area_mm2(poly: np.ndarray) -> float:
    """Signed shoelace area of a polygon (mm^2), positive for counter-clockwise."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
