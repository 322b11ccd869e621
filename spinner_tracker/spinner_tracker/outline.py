"""Optional start-up check against a known outline: chirality (vs the mirrored outline) and absolute angle.

The outline is a polygon in millimetres in the spinner's body frame at theta = 0
(CSV with columns x_mm, y_mm, one vertex a row, as the CAD sections are stored),
configured by path: the tracker never imports the simulator. The outline and its
mirror image (x -> -x) are drawn into the spinner's first ROI through the
calibration (scale, rotation, mirror), 4x supersampled and blurred by 1 px, and
their three-fold spectra compared with the observed one over all rotations. The
better of the two gives the chirality seen; the rotation of the best match gives
the body angle in the lab frame, modulo 120 degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from spinner_tracker.angle import RoiGeometry, RoiObservation, best_rotation, polar_spectrum
from spinner_tracker.calibration import Calibration

SUPERSAMPLE = 4


def load_outline_csv(path: str | Path) -> np.ndarray:
    """Vertices (K, 2) in mm from a CSV file with an ``x_mm,y_mm`` header."""
    try:
        poly = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ValueError(f"outline_path {str(path)!r}: cannot read an x_mm,y_mm CSV ({exc})") from exc
    if poly.shape[1] != 2 or poly.shape[0] < 3 or not np.all(np.isfinite(poly)):
        raise ValueError(f"outline_path {str(path)!r}: need at least 3 finite (x_mm, y_mm) vertices")
    return poly


def draw_outline(outline_mm: np.ndarray, calibration: Calibration, geometry: RoiGeometry,
                 centre_in_roi: tuple[float, float]) -> np.ndarray:
    """Coverage image (float32, ROI size) of the outline at theta = 0 centred at ``centre_in_roi``."""
    origin = np.asarray(calibration.mm_to_px(0.0, 0.0))
    offsets = np.array([calibration.mm_to_px(float(x), float(y)) for x, y in outline_mm]) - origin
    side = 2 * geometry.half_size_px + 1
    big = np.zeros((side * SUPERSAMPLE, side * SUPERSAMPLE), np.uint8)
    # Pixel centres at integers: pixel i covers [i - 0.5, i + 0.5), i.e. supersampled [S i, S i + S).
    pts = (offsets + np.asarray(centre_in_roi) + 0.5) * SUPERSAMPLE - 0.5
    cv2.fillPoly(big, [np.round(pts * 16).astype(np.int32)], 255, cv2.LINE_8, shift=4)
    coverage = cv2.resize(big, (side, side), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    return cv2.GaussianBlur(coverage, (0, 0), 1.0)


@dataclass(frozen=True)
class OutlineCheck:
    chirality: int
    """+1 if the outline matches better than its mirror image, else -1 (times the outline's own chirality)."""
    theta_lab_rad: float
    """Body angle of the best match, lab frame, in [-60, 60) degrees."""
    match: float
    match_mirrored: float


def check_against_outline(obs: RoiObservation, geometry: RoiGeometry, outline_mm: np.ndarray,
                          calibration: Calibration, outline_chirality: int = 1) -> OutlineCheck:
    """Compare a first observation with the outline and its mirror image."""
    mirrored = outline_mm * np.array([-1.0, 1.0])
    fits = []
    for poly in (outline_mm, mirrored):
        drawn = draw_outline(poly, calibration, geometry, obs.centre_in_roi)
        m = cv2.moments(drawn)
        spectrum = polar_spectrum(drawn, geometry, m["m10"] / m["m00"], m["m01"] / m["m00"])
        fits.append(best_rotation(spectrum, obs.spectrum))
    (delta, match), (delta_m, match_m) = fits
    same = match >= match_m
    theta_image = delta if same else delta_m
    theta_lab = calibration.image_to_lab_angle(theta_image)
    theta_lab = (theta_lab + math.pi / 3) % (2 * math.pi / 3) - math.pi / 3
    return OutlineCheck(outline_chirality if same else -outline_chirality, theta_lab, match, match_m)
