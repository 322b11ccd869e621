"""A spinner's angle in its region of interest (ROI), relative to its first frame.

All angles here are image angles, counter-clockwise ON SCREEN (frame u, -v),
in radians, known modulo 2 pi / 3 (the spinners are three-fold symmetric);
:mod:`spinner_tracker.unwrap` picks the branch.

Pipeline per spinner and frame:

1. Soft foreground ``w`` in [0, 1]: the ROI's intensity ramped between 30 % and
   70 % of the spinner's contrast above the local background (the ROI border
   median). Inside the body ``w`` = 1 whatever the lighting, so glare on the body
   and the ring light's gradient barely matter; edges keep sub-pixel weights.
   Only the body's own region (the largest with w > 0.5, grown by
   ``BODY_MARGIN_PX``) is kept: a neighbour's arm or a detached highlight drops out.
2. Centre: centroid of ``w`` (the centroid of a three-fold symmetric body is its
   symmetry centre).
3. Polar resampling of ``w`` about the centre (radii 1 px apart, ``N_PHI``
   angles) and, per radius, the Fourier coefficients along the angle
   ``F[r, k] = sum_phi w(r, phi) exp(-i k phi)``.
4. Coarse angle, template free: the third-order complex moment
   ``mu3 = sum w (z - c)^3 = sum_r r^4 conj(F[r, 3]) dr dphi`` (z = u - i v);
   a rotation by ``delta`` multiplies it by ``exp(3 i delta)``, so
   ``arg(mu3) / 3`` is the angle modulo 120 degrees. Second-order moments are
   degenerate (isotropic) for three-fold shapes.
5. Refinement, seeded by the coarse angle (within +/- 60 degrees of the answer):
   ``"profile"``: angular-profile phase fit, Newton's method on
   ``J(d) = Re sum_{k in 3..K step 3} C_k exp(i k d)`` with the cross-spectrum
   ``C_k = sum_r r conj(T[r, k]) F[r, k]`` against the template spectrum T, then
   the robust registration of the polar samples against the template's
   (:mod:`spinner_tracker.polar_registration`: rotation and centre by reweighted
   least squares; glints, highlights, shadows and other intruders get no weight);
   ``"ecc"``: OpenCV rigid (Euclidean) ECC registration of ``w`` against the
   template ROI, started from the coarse rotation (findTransformECC updates its
   angle through asin, so the seed matters); ``"moment"``: no refinement.

The template is the spinner's own first ROI (its spectrum averaged over the
first ``template_frames`` trusted frames after de-rotation, which halves the
template's noise and keeps theta = 0 at the first frame). Chirality is read
template-free from the sign of the arms' sweep: the phase of ``F[r, 3]``
against radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from spinner_tracker.detection import SATURATED_DN
from spinner_tracker.glints import glint_votes
from spinner_tracker.polar_registration import PolarTemplate, Registration, on_screen_rotation

PERIOD_RAD = 2.0 * math.pi / 3.0
"""The angle is known modulo this (three-fold symmetry)."""
N_PHI = 512
"""Angular samples of the polar resampling."""
K_MAX = 18
"""Highest angular harmonic used (multiples of 3 from 3 to K_MAX)."""
METHODS = ("profile", "ecc", "moment")
BODY_MARGIN_PX = 3
"""Pixels around the body's region (w > 0.5) kept in the soft foreground."""


def wrap_period(angle_rad: float, period_rad: float = PERIOD_RAD) -> float:
    """``angle_rad`` wrapped into [-period/2, period/2)."""
    return (angle_rad + 0.5 * period_rad) % period_rad - 0.5 * period_rad


@dataclass(frozen=True)
class RoiObservation:
    """One spinner's ROI in one frame (image pixels, image angles)."""

    u_px: float
    v_px: float
    area_px: float
    spectrum: np.ndarray
    """F[r, k] for k = 0..K_MAX, complex, radius-weighted (r F)."""
    mu3_angle_rad: float
    """arg(mu3) / 3: the absolute coarse angle modulo 120 degrees."""
    symmetry: float
    """Share of the angular power (k = 1..K_MAX) in multiples of 3: ~1 for a clean spinner."""
    saturated_fraction: float
    weights: np.ndarray
    """The soft foreground ``w`` of the ROI (float32)."""
    centre_in_roi: tuple[float, float]
    polar: np.ndarray | None = None
    """``w`` on the polar grid about ``centre_in_roi`` (radii, N_PHI) float32."""
    glints: tuple[np.ndarray, np.ndarray] = (np.empty(0), np.empty(0))
    """Glint pixels' outward edge-normal azimuths (rad) and excess brightness (DN): votes for the lamp."""
    noise_dn: float = 0.0
    """The sensor's noise in the ROI's border, DN (``border_noise_dn``)."""


@dataclass(frozen=True)
class AngleResult:
    """The angle of a frame relative to the template, modulo 120 degrees."""

    delta_rad: float
    coarse_delta_rad: float
    match: float
    """Normalised cross-correlation of the 3-fold spectra, in [-1, 1] (1 = identical shape)."""
    converged: bool
    registration: Registration | None = None
    """The robust polar registration ("profile"): centre offset, kept share of the edge, standard error."""


class RoiGeometry:
    """Fixed ROI size and polar sampling grid of one spinner."""

    def __init__(self, outer_radius_px: float):
        self.outer_radius_px = float(outer_radius_px)
        self.half_size_px = math.ceil(self.outer_radius_px + 4.0)
        self.radii_px = np.arange(1.0, self.outer_radius_px, 1.0, dtype=np.float32)
        phi = np.arange(N_PHI, dtype=np.float32) * np.float32(2.0 * math.pi / N_PHI)
        self.dx = (self.radii_px[:, None] * np.cos(phi)[None, :]).astype(np.float32)
        self.dy = (-self.radii_px[:, None] * np.sin(phi)[None, :]).astype(np.float32)

    def crop(self, image: np.ndarray, u_px: float, v_px: float) -> tuple[np.ndarray, int, int] | None:
        """The square ROI centred on the nearest pixel, and its corner; None if it leaves the image."""
        h = self.half_size_px
        uc, vc = round(u_px), round(v_px)
        u0, v0 = uc - h, vc - h
        if u0 < 0 or v0 < 0 or uc + h >= image.shape[1] or vc + h >= image.shape[0]:
            return None
        return image[v0 : vc + h + 1, u0 : uc + h + 1], u0, v0


def border_pixels(crop: np.ndarray) -> np.ndarray:
    """The ROI's outermost two-pixel frame."""
    return np.concatenate([crop[:2].ravel(), crop[-2:].ravel(), crop[:, :2].ravel(), crop[:, -2:].ravel()])


def border_median(crop: np.ndarray) -> float:
    """Median of the ROI's outermost two-pixel frame: the local background level."""
    return float(np.median(border_pixels(crop)))


def border_noise_dn(crop: np.ndarray) -> float:
    """The sensor's noise, DN: robust sigma of neighbouring pixels' differences along the ROI's border rows and
    columns, over sqrt 2 (a smooth texture of the bath, such as its waves' bands, hardly counts)."""
    c = crop.astype(np.float32)
    steps = np.concatenate([np.diff(c[:2], axis=1).ravel(), np.diff(c[-2:], axis=1).ravel(),
                            np.diff(c[:, :2], axis=0).ravel(), np.diff(c[:, -2:], axis=0).ravel()])
    return 1.4826 * float(np.median(np.abs(steps))) / math.sqrt(2.0)


def soft_foreground(crop: np.ndarray, background_dn: float, contrast_dn: float) -> np.ndarray:
    """``w`` = clip((I - b - 0.3 c) / (0.4 c), 0, 1) as float32."""
    lo = background_dn + 0.3 * contrast_dn
    scale = 1.0 / (0.4 * contrast_dn)
    w = (crop.astype(np.float32) - np.float32(lo)) * np.float32(scale)
    return np.clip(w, 0.0, 1.0, out=w)


def body_only(w: np.ndarray) -> np.ndarray:
    """``w`` with everything outside the largest region of w > 0.5 (grown by BODY_MARGIN_PX) set to 0."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats((w > 0.5).astype(np.uint8), connectivity=8)
    if count <= 2:
        return w
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    keep = cv2.dilate((labels == largest).astype(np.uint8), _BODY_KERNEL)
    return w * keep


_BODY_KERNEL = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * BODY_MARGIN_PX + 1, 2 * BODY_MARGIN_PX + 1))


def polar_samples(w: np.ndarray, geometry: RoiGeometry, cx: float, cy: float) -> np.ndarray:
    """``w`` resampled on the polar grid about (cx, cy): (radii, N_PHI) float32."""
    return cv2.remap(w, geometry.dx + np.float32(cx), geometry.dy + np.float32(cy), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def spectrum_of(polar: np.ndarray, geometry: RoiGeometry) -> np.ndarray:
    """Radius-weighted angular Fourier coefficients r F[r, k], k = 0..K_MAX, of polar samples."""
    # pocketfft rather than a product with a Fourier basis: exact in float64, and no BLAS thread pool (whose
    # threads spin against each other on a loaded machine, 10x slower)
    return np.fft.rfft(polar.astype(np.float64), axis=1)[:, : K_MAX + 1] * geometry.radii_px[:, None]


def polar_spectrum(w: np.ndarray, geometry: RoiGeometry, cx: float, cy: float) -> np.ndarray:
    """Radius-weighted angular Fourier coefficients r F[r, k], k = 0..K_MAX, of ``w`` about (cx, cy)."""
    return spectrum_of(polar_samples(w, geometry, cx, cy), geometry)


def observe(
    image: np.ndarray, geometry: RoiGeometry, u_px: float, v_px: float, contrast_dn: float, glints: bool = True
) -> RoiObservation | None:
    """Soft foreground, centre, polar spectrum and coarse angle of the ROI at (u, v); None off-image.

    ``glints``: also collect the glint votes for the lamp's direction (glints.py)."""
    cropped = geometry.crop(image, u_px, v_px)
    if cropped is None:
        return None
    crop, u0, v0 = cropped
    background = border_median(crop)
    w = body_only(soft_foreground(crop, background, contrast_dn))
    moments = cv2.moments(w)
    area = moments["m00"]
    if area <= 0.0:
        return None
    cx, cy = moments["m10"] / area, moments["m01"] / area
    polar = polar_samples(w, geometry, cx, cy)
    spectrum = spectrum_of(polar, geometry)
    mu3 = np.sum(geometry.radii_px**3 * np.conj(spectrum[:, 3]))
    power = np.sum(np.abs(spectrum[:, 1:]) ** 2, axis=0)
    symmetry = float(power[2::3].sum() / max(power.sum(), 1e-30))
    saturated = float(np.count_nonzero(crop >= SATURATED_DN)) / crop.size
    return RoiObservation(
        u_px=u0 + cx, v_px=v0 + cy, area_px=area, spectrum=spectrum,
        mu3_angle_rad=float(np.angle(mu3)) / 3.0, symmetry=symmetry,
        saturated_fraction=saturated, weights=w, centre_in_roi=(cx, cy), polar=polar,
        glints=glint_votes(crop, w, background, contrast_dn) if glints else (np.empty(0), np.empty(0)),
        noise_dn=border_noise_dn(crop),
    )


def fit_profile_phase(template: np.ndarray, spectrum: np.ndarray, seed_rad: float) -> tuple[float, float, bool]:
    """Newton fit of the rotation between two radius-weighted spectra; (delta, match, converged)."""
    ks = np.arange(3, K_MAX + 1, 3, dtype=np.float64)
    t, f = template[:, 3::3], spectrum[:, 3::3]
    cross = np.sum(np.conj(t) * f, axis=0)
    d = seed_rad
    converged = False
    for _ in range(8):
        e = cross * np.exp(1j * ks * d)
        grad = -float(np.sum(ks * e.imag))
        curv = -float(np.sum(ks * ks * e.real))
        if curv >= 0.0:
            break
        step = -grad / curv
        step = max(-0.1, min(0.1, step))
        d += step
        if abs(step) < 1e-9:
            converged = True
            break
    value = float(np.sum(cross * np.exp(1j * ks * d)).real)
    norm = math.sqrt(float(np.sum(np.abs(t) ** 2)) * float(np.sum(np.abs(f) ** 2)))
    return d, value / norm if norm > 0 else 0.0, converged


def best_rotation(template: np.ndarray, spectrum: np.ndarray, steps: int = 120) -> tuple[float, float]:
    """Global rotation fit over the whole 120-degree period (no seed): (delta, match)."""
    ks = np.arange(3, K_MAX + 1, 3, dtype=np.float64)
    cross = np.sum(np.conj(template[:, 3::3]) * spectrum[:, 3::3], axis=0)
    grid = np.arange(steps) * (PERIOD_RAD / steps)
    values = (cross[None, :] * np.exp(1j * np.outer(grid, ks))).real.sum(axis=1)
    delta, match, _ = fit_profile_phase(template, spectrum, float(grid[int(np.argmax(values))]))
    return wrap_period(delta), match


def sweep_sign(spectrum: np.ndarray) -> int:
    """Handedness read from the arms' sweep: +1 if the arms turn counter-clockwise (on screen) outwards.

    The phase of F[r, 3] against radius has slope -3 d(arm angle)/dr; fitted over
    the radii where the third harmonic carries at least 20 % of its peak.
    """
    f3 = spectrum[:, 3]
    mag = np.abs(f3)
    keep = mag >= 0.2 * mag.max()
    phase = np.unwrap(np.angle(f3[keep]))
    r = np.nonzero(keep)[0].astype(np.float64)
    if r.size < 3:
        return 0
    slope = np.polyfit(r, phase, 1, w=mag[keep])[0]
    return 1 if slope < 0 else -1


class SpinnerTemplate:
    """A spinner's reference: its first trusted ROI (and the de-rotated mean spectrum)."""

    def __init__(self, first: RoiObservation, geometry: RoiGeometry, contrast_dn: float, template_frames: int):
        self.geometry = geometry
        self.contrast_dn = contrast_dn
        self.mu3_angle_rad = first.mu3_angle_rad
        self.area_px = first.area_px
        self.saturated_fraction = first.saturated_fraction
        self.weights = first.weights
        self.centre_in_roi = first.centre_in_roi
        self.handedness = sweep_sign(first.spectrum)
        self._sum = first.spectrum.copy()
        self._count = 1
        self._max_count = max(1, int(template_frames))
        self.spectrum = first.spectrum
        assert first.polar is not None
        self.polar = PolarTemplate(first.polar, geometry.radii_px, template_frames)
        self._first_pending = True

    def body_centre(self, obs: RoiObservation, result: AngleResult) -> tuple[float, float]:
        """The body's centre in the ROI: the sampling centre corrected by the registration's offset."""
        if result.registration is None:
            return obs.centre_in_roi
        fit = result.registration
        du, dv = on_screen_rotation(fit.delta_rad) @ np.asarray(fit.eps_px)
        return obs.centre_in_roi[0] - du, obs.centre_in_roi[1] - dv

    def accumulate(self, obs: RoiObservation, result: AngleResult) -> None:
        """Add a trusted observation, de-rotated by its fitted angle, to the mean spectrum and polar template.

        The first call (the very frame the template was made from) adds nothing.
        """
        if self._first_pending:
            self._first_pending = False
            return
        delta_rad = result.delta_rad
        if result.registration is not None:
            about_body = None
            if not self.polar.full:
                about_body = polar_samples(obs.weights, self.geometry, *self.body_centre(obs, result))
            self.polar.accumulate(about_body, result.registration)
        if self._count >= self._max_count:
            return
        k = np.arange(K_MAX + 1, dtype=np.float64)
        self._sum += obs.spectrum * np.exp(1j * k * delta_rad)[None, :]
        self._count += 1
        self.spectrum = self._sum / self._count

    def measure(self, obs: RoiObservation, method: str, lamp_azimuth_rad: float | None = None) -> AngleResult:
        """Angle of ``obs`` relative to this template, modulo 120 degrees (``lamp_azimuth_rad``: see glints.py)."""
        coarse = wrap_period(obs.mu3_angle_rad - self.mu3_angle_rad)
        if method == "moment":
            _, match, _ = fit_profile_phase(self.spectrum, obs.spectrum, coarse)
            return AngleResult(coarse, coarse, match, True)
        if method == "profile":
            delta, match, converged = fit_profile_phase(self.spectrum, obs.spectrum, coarse)
            if obs.polar is None:
                return AngleResult(wrap_period(delta), coarse, match, converged)
            self.polar.update_reference(lamp_azimuth_rad)
            fit = self.polar.register(obs.polar, wrap_period(delta + self.polar.reference_rad), lamp_azimuth_rad)
            return AngleResult(wrap_period(fit.delta_rad - self.polar.reference_rad), coarse, match,
                               converged and fit.converged, fit)
        if method == "ecc":
            delta, ok = ecc_rotation(self.weights, self.centre_in_roi, obs.weights, obs.centre_in_roi, coarse)
            _, match, _ = fit_profile_phase(self.spectrum, obs.spectrum, delta)
            return AngleResult(wrap_period(delta), coarse, match, ok)
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def rotation_warp(delta_rad: float, centre_t: tuple[float, float], centre_i: tuple[float, float]) -> np.ndarray:
    """2x3 warp taking template pixels to input pixels for a CCW-on-screen rotation ``delta``."""
    c, s = math.cos(delta_rad), math.sin(delta_rad)
    # In (u, v) with v down, CCW on screen is the matrix [[c, s], [-s, c]].
    rot = np.array([[c, s], [-s, c]])
    shift = np.asarray(centre_i) - rot @ np.asarray(centre_t)
    return np.hstack([rot, shift[:, None]]).astype(np.float32)


def ecc_rotation(
    template: np.ndarray,
    centre_t: tuple[float, float],
    image: np.ndarray,
    centre_i: tuple[float, float],
    seed_rad: float,
    iterations: int = 60,
) -> tuple[float, bool]:
    """Rigid ECC registration of ``image`` to ``template`` from a seed; (CCW angle, converged)."""
    warp = rotation_warp(seed_rad, centre_t, centre_i)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, iterations, 1e-7)
    try:
        _, warp = cv2.findTransformECC(template, image, warp, cv2.MOTION_EUCLIDEAN, criteria, None, 1)
    except cv2.error:
        return seed_rad, False
    return math.atan2(float(warp[0, 1]), float(warp[0, 0])), True
