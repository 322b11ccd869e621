"""Realistic mono8 camera frames of spinners on a dark bath, from the CAD outlines.

Conventions (shared by all packages): lab frame in mm seen from above, x right,
y up, angles counter-clockwise. Image: column u right, row v DOWN, pixel centres
at integer (u, v), so pixel (0, 0) covers [-0.5, 0.5]^2 and the image centre is
((W - 1) / 2, (H - 1) / 2). An unmirrored, unrotated camera maps
u = cu + s (x - x0), v = cv - s (y - y0) with s = px/mm: CCW from above is CCW on
screen.

Fast path: the static scene (background times illumination field, glare) is
precomputed once; per frame only each spinner's bounding ROI is rasterised
(supersampled rows, exact horizontal coverage), blurred, and blended in; then one
full-frame Gaussian noise draw and the conversion to uint8.

Realism (:mod:`spinner_sim.realism`, optional): the bath's caustics from the
model's own waves at each exposure's bath phase (each spinner's wave Laplacian is
precomputed once on a body-frame grid and warped to its pose per frame), camera
shake, lamp flicker, rim glints and the meniscus highlight. A frame's bath is
given by a :class:`~spinner_sim.realism.BathState` (drive and time).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from spinner_sim.geometry import max_radius_mm
from spinner_sim.outlines import DESIGNS, load_outline
from spinner_sim.params import Drive, SimParams
from spinner_sim.realism import RIM_SPACING_MM, BathState, CameraRealism, Exposure, exposure, specular_spots

WAVE_GRID_PER_WAVELENGTH = 24
"""Body-frame wave grid points per wavelength (bilinear warping then errs by < 1 %)."""
WAVE_PICTURE_SUBSAMPLE = 2
"""The caustic factor is computed on a picture this many times coarser than the frame, then scaled up
(bilinear: within 0.004 of the full-resolution factor on the bath, whose waves swing it by 0.36, at
12 px/mm and 90 Hz)."""
WAVE_GRIDS_KEPT = 8
"""Wave grids (one per frequency and design, ~0.7 s to build) a renderer keeps."""
WAVE_REACH_DECAY_LENGTHS = 6.0
"""Waves farther than this many viscous decay lengths (plus the spinner's radius) from a centre
are dropped: there they are below 1e-3 of their height at the rim (55 mm at 90 Hz)."""


@dataclass
class CameraModel:
    """Overhead camera: lab mm <-> image px.

    ``centre_mm`` is the lab point imaged at the image centre; ``rotation_rad``
    rotates the scene on screen (a body at lab angle theta appears at
    theta + rotation_rad, CCW on screen); ``mirror`` flips image columns
    (u -> -u about the centre), which turns CCW from above into CW on screen.
    """

    width_px: int = 1280
    height_px: int = 1024
    px_per_mm: float = 12.0
    centre_mm: tuple[float, float] = (0.0, 0.0)
    rotation_rad: float = 0.0
    mirror: bool = False

    def __post_init__(self) -> None:
        if int(self.width_px) != self.width_px or self.width_px < 1:
            raise ValueError(f"width_px: must be a positive integer, got {self.width_px!r}")
        if int(self.height_px) != self.height_px or self.height_px < 1:
            raise ValueError(f"height_px: must be a positive integer, got {self.height_px!r}")
        if not (math.isfinite(self.px_per_mm) and self.px_per_mm > 0):
            raise ValueError(f"px_per_mm: must be finite and > 0, got {self.px_per_mm!r}")
        if not all(math.isfinite(c) for c in self.centre_mm) or len(self.centre_mm) != 2:
            raise ValueError(f"centre_mm: must be two finite numbers, got {self.centre_mm!r}")
        if not math.isfinite(self.rotation_rad):
            raise ValueError(f"rotation_rad: must be finite, got {self.rotation_rad!r}")

    @property
    def image_centre_px(self) -> tuple[float, float]:
        return ((self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0)

    def _matrix(self) -> np.ndarray:
        """2x2 linear map from lab offsets (mm) to pixel offsets (du, dv)."""
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        flip_u = -1.0 if self.mirror else 1.0
        return self.px_per_mm * np.array([[flip_u, 0.0], [0.0, -1.0]]) @ np.array([[c, -s], [s, c]])

    def lab_to_px(self, xy_mm: np.ndarray | Sequence[float]) -> np.ndarray:
        """Lab points (..., 2) mm -> image points (..., 2) as (u, v) px."""
        xy = np.asarray(xy_mm, dtype=np.float64)
        d = xy - np.asarray(self.centre_mm, dtype=np.float64)
        return d @ self._matrix().T + np.asarray(self.image_centre_px)

    def px_to_lab(self, uv_px: np.ndarray | Sequence[float]) -> np.ndarray:
        """Image points (..., 2) as (u, v) px -> lab points (..., 2) mm."""
        uv = np.asarray(uv_px, dtype=np.float64)
        d = uv - np.asarray(self.image_centre_px)
        return d @ np.linalg.inv(self._matrix()).T + np.asarray(self.centre_mm, dtype=np.float64)


@dataclass
class SceneStyle:
    """Look of the scene. DN = digital number of the 8-bit image (before noise).

    ``illumination_gradient``: fractional brightness change across the frame
    diagonal (0.25: from 0.875 to 1.125). ``ring_light``: uneven LED-ring light
    (brighter annulus, 12-fold azimuthal ripple, darker corners). ``blur_px``:
    Gaussian sigma in px (0 = none). ``noise_dn``: additive Gaussian sensor noise
    sigma. ``supersample``: rows per pixel for anti-aliasing (coverage along a
    row is exact). ``jitter_mm``: per-frame Gaussian jitter sigma of each centre.
    ``glare``: a bright specular blob (``glare_centre_mm``, ``glare_sigma_mm``,
    ``glare_peak_dn``) added on top. ``gain``: multiplies the whole noiseless
    signal (0 with noise 0 gives an all-black frame, 20 a saturated one).
    """

    background_dn: float = 25.0
    spinner_dn: float = 220.0
    illumination_gradient: float = 0.25
    ring_light: bool = True
    blur_px: float = 1.0
    noise_dn: float = 5.0
    supersample: int = 4
    jitter_mm: float = 0.0
    glare: bool = False
    glare_centre_mm: tuple[float, float] = (0.0, 0.0)
    glare_sigma_mm: float = 1.5
    glare_peak_dn: float = 300.0
    gain: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("background_dn", "spinner_dn", "blur_px", "noise_dn", "jitter_mm",
                     "glare_peak_dn", "gain"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be finite and >= 0, got {value!r}")
        if not (math.isfinite(self.illumination_gradient) and 0 <= self.illumination_gradient < 2):
            raise ValueError(f"illumination_gradient: must be in [0, 2), got {self.illumination_gradient!r}")
        if int(self.supersample) != self.supersample or not 1 <= self.supersample <= 64:
            raise ValueError(f"supersample: must be an integer in [1, 64], got {self.supersample!r}")
        if not (math.isfinite(self.glare_sigma_mm) and self.glare_sigma_mm > 0):
            raise ValueError(f"glare_sigma_mm: must be finite and > 0, got {self.glare_sigma_mm!r}")


@dataclass
class SpinnerPose:
    """One spinner: design name, chirality +1/-1, centre (mm, lab), angle (rad, CCW)."""

    design: str
    chirality: int
    centre_mm: tuple[float, float]
    theta_rad: float

    def __post_init__(self) -> None:
        if self.design not in DESIGNS:
            raise ValueError(f"design: unknown spinner design {self.design!r}; expected one of {DESIGNS}")
        if self.chirality not in (1, -1):
            raise ValueError(f"chirality: must be +1 or -1, got {self.chirality!r}")
        if not math.isfinite(self.theta_rad):
            raise ValueError(f"theta_rad: must be finite, got {self.theta_rad!r}")
        if len(self.centre_mm) != 2 or not all(math.isfinite(c) for c in self.centre_mm):
            raise ValueError(f"centre_mm: must be two finite numbers, got {self.centre_mm!r}")


@dataclass
class Occluder:
    """An opaque object above the bath (e.g. tweezers): polygon (K, 2) in lab mm, drawn at ``dn``."""

    polygon_mm: np.ndarray
    dn: float = 25.0

    def __post_init__(self) -> None:
        poly = np.asarray(self.polygon_mm, dtype=np.float64)
        if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3 or not np.isfinite(poly).all():
            raise ValueError(f"polygon_mm: must be a finite (K >= 3, 2) array, got shape {poly.shape}")
        if not (math.isfinite(self.dn) and self.dn >= 0):
            raise ValueError(f"dn: must be finite and >= 0, got {self.dn!r}")
        self.polygon_mm = poly


@dataclass
class Shadow:
    """A soft dark disc cast on the scene (e.g. a magnet below the bath): centre and radius in lab mm.

    The picture under it is multiplied by 1 - ``depth`` (0 .. 1) inside the disc, with
    an edge blurred by ``edge_mm`` (Gaussian sigma).
    """

    centre_mm: tuple[float, float]
    radius_mm: float
    depth: float = 0.6
    edge_mm: float = 0.1

    def __post_init__(self) -> None:
        if len(self.centre_mm) != 2 or not all(math.isfinite(c) for c in self.centre_mm):
            raise ValueError(f"centre_mm: must be two finite numbers, got {self.centre_mm!r}")
        if not (math.isfinite(self.radius_mm) and self.radius_mm > 0):
            raise ValueError(f"radius_mm: must be finite and > 0, got {self.radius_mm!r}")
        if not (math.isfinite(self.depth) and 0 <= self.depth <= 1):
            raise ValueError(f"depth: must be in [0, 1], got {self.depth!r}")
        if not (math.isfinite(self.edge_mm) and self.edge_mm > 0):
            raise ValueError(f"edge_mm: must be finite and > 0, got {self.edge_mm!r}")


def body_to_lab(outline_mm: np.ndarray, centre_mm: Sequence[float], theta_rad: float) -> np.ndarray:
    """Rotate a body-frame polygon by theta (CCW) and translate it to the centre (mm)."""
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    return outline_mm @ np.array([[c, s], [-s, c]]) + np.asarray(centre_mm, dtype=np.float64)


def coverage(poly_px: np.ndarray, u0: int, v0: int, w: int, h: int, supersample: int) -> np.ndarray:
    """Fraction of each pixel of the ROI [u0, u0+w) x [v0, v0+h) covered by a polygon.

    ``poly_px``: (K, 2) vertices as (u, v) in image px (pixel centres at
    integers). Rows are sampled at ``supersample`` sub-row centres per pixel;
    along each sub-row the covered length inside each pixel is exact.
    Returns (h, w) float32 in [0, 1].
    """
    ss = int(supersample)
    n_rows = h * ss
    a, b = poly_px, np.roll(poly_px, -1, axis=0)
    lo, hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    # sub-row j has centre y_j = v0 - 0.5 + (j + 0.5) / ss; an edge crosses it if lo <= y_j < hi
    j_lo = np.clip(np.ceil((lo - v0 + 0.5) * ss - 0.5), 0, n_rows).astype(np.intp)
    j_hi = np.clip(np.ceil((hi - v0 + 0.5) * ss - 0.5), 0, n_rows).astype(np.intp)
    counts = j_hi - j_lo
    if counts.sum() == 0:
        return np.zeros((h, w), np.float32)
    e_idx = np.repeat(np.arange(len(a)), counts)
    r_idx = j_lo[e_idx] + (np.arange(e_idx.size) - np.repeat(np.cumsum(counts) - counts, counts))
    y = v0 - 0.5 + (r_idx + 0.5) / ss
    ax, ay, bx, by = a[e_idx, 0], a[e_idx, 1], b[e_idx, 0], b[e_idx, 1]
    x = ax + (y - ay) * (bx - ax) / (by - ay)
    # sort the crossings row by row; consecutive pairs are the inside spans
    order = np.lexsort((x, r_idx))
    r_idx, x = r_idx[order], x[order]
    r_in, x_in, x_out = r_idx[0::2], x[0::2], x[1::2]
    # G(x): 0 left of x, 1 right of it; coverage of [x_in, x_out] = G(x_in) - G(x_out)
    stride = w + 2
    idx, weights = [], []
    for xs, sign in ((x_in, 1.0), (x_out, -1.0)):
        p = np.clip(xs - u0 + 0.5, 0.0, w)  # position in ROI pixel units from the ROI's left edge
        k = np.floor(p).astype(np.intp)
        frac = p - k
        idx += [r_in * stride + k, r_in * stride + k + 1]
        weights += [sign * (1.0 - frac), sign * frac]
    acc = np.bincount(np.concatenate(idx), np.concatenate(weights), minlength=n_rows * stride)
    cov = np.cumsum(acc.reshape(n_rows, stride), axis=1)[:, :w]
    return cov.reshape(h, ss, w).mean(axis=1).astype(np.float32)


def _seed_for(seed: int, frame_index: int, stream: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(frame_index) & 0xFFFFFFFFFFFF, stream])


class FrameRenderer:
    """Renders frames of posed spinners; deterministic for (style.seed, frame_index, bath).

    ``realism`` (default: none) adds the camera effects of :mod:`spinner_sim.realism`;
    the waves need a frame's :class:`~spinner_sim.realism.BathState`. ``model``
    gives the fluid, alpha and inertia of the waves (default: the reference
    :class:`~spinner_sim.params.SimParams`). One instance is not thread-safe (it
    reuses a noise buffer and seeds OpenCV's per-thread RNG); use one renderer per thread.
    """

    def __init__(self, camera: CameraModel | None = None, style: SceneStyle | None = None,
                 realism: CameraRealism | None = None, model: SimParams | None = None) -> None:
        self.camera = camera if camera is not None else CameraModel()
        self.style = style if style is not None else SceneStyle()
        self.realism = realism if realism is not None else CameraRealism()
        self.model = model if model is not None else SimParams()
        h, w = self.camera.height_px, self.camera.width_px
        self.illumination = self._illumination_field()
        st = self.style
        self._bath = (st.gain * st.background_dn * self.illumination).astype(np.float32)
        self._glare = (st.gain * self._glare_field()).astype(np.float32) if st.glare else None
        self._spinner = (st.gain * st.spinner_dn * self.illumination).astype(np.float32)
        self._noise = np.empty((h, w), np.float32)
        self._outline_cache: dict[tuple[str, int], np.ndarray] = {}
        self._pad_px = math.ceil(4.0 * st.blur_px) + 2
        self._wave_grids: dict[tuple[float, str, int], tuple[np.ndarray, float]] = {}

    def _illumination_field(self) -> np.ndarray:
        """Relative illumination (mean about 1) over the image, (H, W) float64."""
        h, w = self.camera.height_px, self.camera.width_px
        v, u = np.mgrid[0:h, 0:w].astype(np.float64)
        un = (u - (w - 1) / 2) / (w / 2)  # -1..1
        vn = (v - (h - 1) / 2) / (w / 2)
        # linear ramp along a fixed oblique direction, from 1 - g/2 to 1 + g/2 over the frame
        proj = 0.6 * un - 0.8 * vn
        span = float(proj.max() - proj.min()) or 1.0
        field_ = 1.0 + self.style.illumination_gradient * (proj - proj.mean()) / span
        if self.style.ring_light:
            r = np.hypot(un, vn)
            phi = np.arctan2(vn, un)
            ring = 1.0 + 0.08 * np.exp(-((r - 0.55) / 0.25) ** 2) - 0.12 * r**2
            ripple = 1.0 + 0.03 * np.cos(12 * phi + 0.4) * np.clip(r / 0.5, 0.0, 1.0)
            field_ = field_ * ring * ripple
        return field_

    def _glare_field(self) -> np.ndarray:
        h, w = self.camera.height_px, self.camera.width_px
        v, u = np.mgrid[0:h, 0:w].astype(np.float64)
        cu, cv = self.camera.lab_to_px(self.style.glare_centre_mm)
        sig = self.style.glare_sigma_mm * self.camera.px_per_mm
        return self.style.glare_peak_dn * np.exp(-((u - cu) ** 2 + (v - cv) ** 2) / (2 * sig**2))

    def _outline(self, design: str, chirality: int) -> np.ndarray:
        key = (design, chirality)
        if key not in self._outline_cache:
            self._outline_cache[key] = load_outline(design, chirality)
        return self._outline_cache[key]

    def centres_mm(self, poses: Sequence[SpinnerPose], frame_index: int) -> np.ndarray:
        """Centres actually drawn in this frame (pose centre + seeded jitter), (N, 2) mm."""
        centres = np.array([p.centre_mm for p in poses], dtype=np.float64).reshape(-1, 2)
        if self.style.jitter_mm > 0 and len(poses):
            rng = np.random.default_rng(_seed_for(self.style.seed, frame_index, 1))
            centres = centres + rng.normal(0.0, self.style.jitter_mm, centres.shape)
        return centres

    def exposure(self, frame_index: int, bath: BathState | None) -> Exposure:
        """The frame's exposure: bath phase, wave factor, lamp brightness, image shift (seeded per frame)."""
        return exposure(self.realism, bath, np.random.default_rng(_seed_for(self.style.seed, frame_index, 2)))

    def centres_px(self, poses: Sequence[SpinnerPose], frame_index: int, bath: BathState | None = None) -> np.ndarray:
        """Where the drawn centres appear in this frame's image (incl. jitter and camera shake), (N, 2) px."""
        shift = np.asarray(self.exposure(frame_index, bath).shift_px)
        return self.camera.lab_to_px(self.centres_mm(poses, frame_index)) + shift

    def _add_polygon(self, img: np.ndarray, poly_px: np.ndarray, target: np.ndarray | None,
                     dn: float | None = None) -> None:
        """Blend one polygon into img inside its (padded, clipped) bounding ROI: img -> img + cov (target - img)."""
        h, w = img.shape
        pad = self._pad_px
        u0 = max(math.floor(poly_px[:, 0].min()) - pad, 0)
        v0 = max(math.floor(poly_px[:, 1].min()) - pad, 0)
        u1 = min(math.ceil(poly_px[:, 0].max()) + pad + 1, w)
        v1 = min(math.ceil(poly_px[:, 1].max()) + pad + 1, h)
        if u1 <= u0 or v1 <= v0:
            return
        cov = coverage(poly_px, u0, v0, u1 - u0, v1 - v0, self.style.supersample)
        if self.style.blur_px > 0:
            cov = cv2.GaussianBlur(cov, (0, 0), self.style.blur_px, borderType=cv2.BORDER_REPLICATE)
        roi = img[v0:v1, u0:u1]
        if target is not None:
            roi += cov * (target[v0:v1, u0:u1] - roi)
        else:  # opaque object: replace by dn * illumination
            roi += cov * ((self.style.gain * dn * self.illumination[v0:v1, u0:u1]).astype(np.float32) - roi)

    def _wave_grid(self, frequency_hz: float, design: str, chirality: int) -> tuple[np.ndarray, float]:
        """One spinner's body-frame grid of nabla^2 H at 1 g (1/mm) and its step (mm), cached per frequency."""
        from spinner_sim.wavefield import SourceKernel, body_laplacian_grid

        key = (round(frequency_hz, 2), design, chirality)
        if key not in self._wave_grids:
            if len(self._wave_grids) >= WAVE_GRIDS_KEPT:  # a frequency sweep: forget the oldest (~4 MB each)
                del self._wave_grids[next(iter(self._wave_grids))]
            model = self.model.replace(drive=Drive(key[0], 1.0))
            kernel = SourceKernel(model)
            step = kernel.wavelength_mm / WAVE_GRID_PER_WAVELENGTH
            diagonal = math.hypot(self.camera.width_px, self.camera.height_px) / self.camera.px_per_mm
            radius = min(diagonal, WAVE_REACH_DECAY_LENGTHS * kernel.decay_length_mm + max_radius_mm(design))
            self._wave_grids[key] = (body_laplacian_grid(model, design, chirality, step, radius), step)
        return self._wave_grids[key]

    def _bath_picture(self, poses: Sequence[SpinnerPose], centres: np.ndarray, bath: BathState | None,
                      exp: Exposure) -> np.ndarray:
        """The lit bath bottom seen through the surface: reflectance x illumination x caustic factor."""
        if bath is None or exp.wave_factor == 0 or not poses:
            return self._bath.copy()
        h, w = self.camera.height_px, self.camera.width_px
        # the waves are smooth on the pixel scale (~40 px per wavelength at 12 px/mm): sum them on a coarser
        # picture and scale its caustic factor up; coarse pixel (u', v') sits at (u' + 1/2) s - 1/2 of the frame
        hc, wc = -(-h // WAVE_PICTURE_SUBSAMPLE), -(-w // WAVE_PICTURE_SUBSAMPLE)
        scale = np.diag([w / wc, h / hc])
        coarse_origin = 0.5 * np.array([w / wc, h / hc]) - 0.5
        total = np.zeros((hc, wc, 2), np.float32)
        # pixel (u, v) of this frame shows the lab point px_to_lab((u, v) - shift)
        to_lab = np.linalg.inv(self.camera._matrix())
        origin = np.asarray(self.camera.image_centre_px) + np.asarray(exp.shift_px)
        for pose, centre in zip(poses, centres, strict=True):
            grid, step = self._wave_grid(bath.frequency_hz, pose.design, pose.chirality)
            n = (grid.shape[0] - 1) // 2
            c, s = math.cos(pose.theta_rad), math.sin(pose.theta_rad)
            to_body = np.array([[c, s], [-s, c]]) @ to_lab  # px offsets -> body mm
            to_grid = np.array([[1.0, 0.0], [0.0, -1.0]]) @ to_body / step  # body mm -> (col, row) offsets
            offset = to_grid @ (coarse_origin - origin) + np.array([n, n]) + to_grid @ (
                self.camera._matrix() @ (np.asarray(self.camera.centre_mm) - centre))
            warp = np.hstack([to_grid @ scale, offset[:, None]]).astype(np.float64)
            total += cv2.warpAffine(grid, warp, (wc, hc), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        rotor = exp.wave_factor * complex(math.cos(exp.phase_rad), math.sin(exp.phase_rad))
        kappa = self.realism.caustic_mm
        factor = 1.0 - np.float32(kappa * rotor.real) * total[..., 0] + np.float32(kappa * rotor.imag) * total[..., 1]
        np.maximum(factor, 0.0, out=factor)
        if (hc, wc) != (h, w):
            factor = cv2.resize(factor, (w, h), interpolation=cv2.INTER_LINEAR)
        return self._bath * factor

    def _add_specular(self, img: np.ndarray, poses: Sequence[SpinnerPose], centres: np.ndarray,
                      exp: Exposure) -> None:
        """Rim glints and meniscus highlights: samples splatted per spinner and blurred to a spot width."""
        cam = self.camera
        sigma = max(self.style.blur_px, 0.7)
        spacing_px = RIM_SPACING_MM * cam.px_per_mm
        scale = math.sqrt(2.0 * math.pi) * sigma * spacing_px  # a line of samples peaks at their value
        pad = math.ceil(4 * sigma) + 2
        h, w = img.shape
        for pose, centre in zip(poses, centres, strict=True):
            pts, values = specular_spots(self.realism, pose.design, pose.chirality, centre, pose.theta_rad,
                                         exp.phase_rad)
            if not len(values):
                continue
            uv = cam.lab_to_px(pts) + np.asarray(exp.shift_px)
            u0, v0 = max(math.floor(uv[:, 0].min()) - pad, 0), max(math.floor(uv[:, 1].min()) - pad, 0)
            u1, v1 = min(math.ceil(uv[:, 0].max()) + pad + 1, w), min(math.ceil(uv[:, 1].max()) + pad + 1, h)
            if u1 <= u0 + 1 or v1 <= v0 + 1:
                continue
            shape = (v1 - v0, u1 - u0)
            x, y = uv[:, 0] - u0, uv[:, 1] - v0
            i, j = np.floor(x).astype(np.intp), np.floor(y).astype(np.intp)
            fx, fy = x - i, y - j
            ok = (i >= 0) & (j >= 0) & (i + 1 < shape[1]) & (j + 1 < shape[0])
            a = (values * scale * self.style.gain)[ok]
            i, j, fx, fy = i[ok], j[ok], fx[ok], fy[ok]
            stride = shape[1]
            flat = j * stride + i
            acc = np.bincount(np.concatenate([flat, flat + 1, flat + stride, flat + stride + 1]),
                              np.concatenate([a * (1 - fx) * (1 - fy), a * fx * (1 - fy), a * (1 - fx) * fy,
                                              a * fx * fy]), minlength=shape[0] * shape[1])
            patch = acc.reshape(shape).astype(np.float32)
            img[v0:v1, u0:u1] += cv2.GaussianBlur(patch, (0, 0), sigma)

    def _apply_shadow(self, img: np.ndarray, shadow: Shadow, shift_px: tuple[float, float]) -> None:
        cu, cv = self.camera.lab_to_px(shadow.centre_mm) + np.asarray(shift_px)
        r_px, e_px = shadow.radius_mm * self.camera.px_per_mm, shadow.edge_mm * self.camera.px_per_mm
        h, w = img.shape
        reach = r_px + 4 * e_px + 1
        u0, v0 = max(math.floor(cu - reach), 0), max(math.floor(cv - reach), 0)
        u1, v1 = min(math.ceil(cu + reach) + 1, w), min(math.ceil(cv + reach) + 1, h)
        if u1 <= u0 or v1 <= v0:
            return
        v, u = np.mgrid[v0:v1, u0:u1].astype(np.float32)
        d = np.hypot(u - cu, v - cv) - r_px
        inside = 0.5 * (1.0 - np.tanh(d / (1.2 * e_px)))  # ~ erf edge of sigma e_px
        img[v0:v1, u0:u1] *= 1.0 - shadow.depth * inside

    def render(self, poses: Sequence[SpinnerPose], frame_index: int = 0, occluders: Sequence[Occluder] = (),
               bath: BathState | None = None, shadows: Sequence[Shadow] = ()) -> np.ndarray:
        """One mono8 frame (H, W) uint8 of the posed spinners (plus optional occluders and shadows).

        ``bath`` (drive and nominal time of the frame) drives the realism's waves,
        strobe, shake and flicker; without it the bath is flat and still.
        """
        exp = self.exposure(frame_index, bath)
        centres = self.centres_mm(poses, frame_index)
        img = self._bath_picture(poses, centres, bath, exp)
        shift = np.asarray(exp.shift_px)
        for pose, centre in zip(poses, centres, strict=True):
            body = self._outline(pose.design, pose.chirality)
            poly_px = self.camera.lab_to_px(body_to_lab(body, centre, pose.theta_rad)) + shift
            self._add_polygon(img, poly_px, self._spinner)
        if self._glare is not None:
            img += self._glare
        if self.realism.has_glints:
            self._add_specular(img, poses, centres, exp)
        for occ in occluders:
            self._add_polygon(img, self.camera.lab_to_px(occ.polygon_mm) + shift, None, occ.dn)
        for shadow in shadows:
            self._apply_shadow(img, shadow, exp.shift_px)
        if exp.brightness != 1.0:
            img *= np.float32(exp.brightness)
        img += np.float32(0.5)  # round on the uint8 cast
        if self.style.noise_dn > 0:
            cv2.setRNGSeed(int(_seed_for(self.style.seed, frame_index, 0).generate_state(1)[0] & 0x7FFFFFFF))
            cv2.randn(self._noise, 0.0, float(self.style.noise_dn))
            img += self._noise
        np.clip(img, 0.0, 255.0, out=img)
        return img.astype(np.uint8)


@dataclass
class GroundTruthRow:
    frame: int
    t_s: float
    spinner: int
    design: str
    chirality: int
    x_mm: float
    y_mm: float
    theta_rad: float
    u_px: float
    v_px: float


def write_frames(folder: str | Path, renderer: FrameRenderer, times_s: Sequence[float],
                 poses_at: Callable[[float], Sequence[SpinnerPose]],
                 name_pattern: str = "frame_{:06d}.png",
                 ground_truth_csv: str | Path | None = None) -> list[GroundTruthRow]:
    """Render poses_at(t) for each t into PNG files in ``folder`` plus a ground-truth CSV.

    The CSV goes to ``ground_truth_csv`` (default ``folder/ground_truth.csv``).
    Columns: frame (0-based, = the frame_index used for noise), t_s, spinner
    (1-based, in pose order), design, chirality, x_mm, y_mm (drawn centre incl.
    jitter), theta_rad, u_px, v_px (centre in the image), file. Returns the rows.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = Path(ground_truth_csv) if ground_truth_csv is not None else out / "ground_truth.csv"
    rows: list[GroundTruthRow] = []
    with open(csv_path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["frame", "t_s", "spinner", "design", "chirality", "x_mm", "y_mm",
                         "theta_rad", "u_px", "v_px", "file"])
        for i, t in enumerate(times_s):
            poses = list(poses_at(float(t)))
            name = name_pattern.format(i)
            if not cv2.imwrite(str(out / name), renderer.render(poses, i)):
                raise OSError(f"could not write {out / name}")
            centres = renderer.centres_mm(poses, i)
            uv = renderer.camera.lab_to_px(centres)
            for k, (pose, c, p) in enumerate(zip(poses, centres, uv, strict=True)):
                row = GroundTruthRow(i, float(t), k + 1, pose.design, pose.chirality, float(c[0]),
                                     float(c[1]), float(pose.theta_rad), float(p[0]), float(p[1]))
                rows.append(row)
                writer.writerow([row.frame, repr(row.t_s), row.spinner, row.design, row.chirality,
                                 repr(row.x_mm), repr(row.y_mm), repr(row.theta_rad), repr(row.u_px),
                                 repr(row.v_px), name])
    return rows


__all__ = [
    "CameraModel", "FrameRenderer", "GroundTruthRow", "Occluder", "SceneStyle", "SpinnerPose",
    "body_to_lab", "coverage", "write_frames",
]
