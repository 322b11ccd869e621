"""Camera calibration from frames of the spinners on the bath: scale, anchors, lab frame, focus, exposure.

Per spinner and frame (:func:`measure_view`), in a region around its blob:

1. Local normalisation: a plane fitted to the background around the spinner
   (``b``) and one to the body's interior (``p``) give the coverage
   ``c = (I - b) / (p - b)``, 0 on the bath and 1 on the body whatever the
   illumination gradient.
2. Area and centre: the region inside the ``c = 1/2`` contour (``c`` resampled
   8x, bilinear), plus ``pi s^2``: a Gaussian blur of width ``s`` moves the
   half-level contour of any smooth closed outline inwards by ``s^2 kappa / 2``
   (kappa its curvature), which over the whole outline is an area of
   ``pi s^2`` (the total curvature of a closed curve is 2 pi). The contour is
   insensitive to errors of ``b`` and ``p`` (they only shift a steep edge), which
   an intensity integral is not (a 1 % error of ``p`` is 1 % of the area).
3. Focus: the edge blur ``s``, the Gaussian sigma that turns the sharp shape
   inside the contour (averaged over each pixel) into the observed coverage,
   by least squares (noise adds a constant to the cost, so it does not bias s).
4. Exposure: background and body levels, clipped share of the body, noise.

Over all frames (:func:`calibrate`): ``px_per_mm = sqrt(area_px / area_mm2)``
per spinner (``area_mm2`` of its CAD outline), averaged; the anchors are the
mean centres; the chirality each spinner shows is read against its outline and
its mirror image (outline.py), so a mirrored camera is recognised; the lab
frame (centre, rotation) follows from the anchors and the rig's spinner
positions (a rigid fit with the measured scale). Which blob is which spinner:
of all assignments, the one where every chirality fits, then the designs'
scales agree, then the positions fit, then without a mirror, then with the
smallest rotation (an image cannot tell a mirrored camera from swapped
enantiomers, nor two identical spinners turned by 180 degrees).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from spinner_common.checks import CheckResult

from spinner_tracker.angle import RoiGeometry, observe
from spinner_tracker.calibration import Calibration
from spinner_tracker.detection import Blob, find_blobs
from spinner_tracker.outline import check_against_outline

UPSAMPLE = 8
"""Resampling factor of the coverage for the half-level contour."""
MAX_FIT_RESIDUAL_PX = 3.0
"""Anchors farther than this (RMS) from the rig's positions do not fit that assignment."""
MAX_BLUR_FIT_PX = 8.0
"""Largest edge blur the focus fit looks for."""
CLIPPED_DN = 255
"""An 8-bit pixel at this value is clipped: the sensor or the digitiser saturated."""
PIXEL_VARIANCE_PX2 = 1.0 / 12.0
"""Variance of the pixel's own box (its coverage is averaged over its area)."""


@dataclass(frozen=True)
class SpinnerSpec:
    """A spinner the rig description expects: its design's outline (chirality +1, body frame, mm)."""

    design: str
    chirality: int
    position_mm: tuple[float, float]
    outline_mm: np.ndarray

    @property
    def area_mm2(self) -> float:
        x, y = self.outline_mm[:, 0], self.outline_mm[:, 1]
        return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


@dataclass(frozen=True)
class CalibrationLimits:
    """What the focus and exposure checks accept."""

    max_edge_blur_px: float = 2.5
    """Edge blur (Gaussian sigma) above which the camera counts as out of focus."""
    max_saturated_fraction: float = 0.05
    """Share of a spinner's body clipped at 255 DN: more is over-exposure."""
    min_contrast_dn: float = 60.0
    """Least body-over-bath contrast."""
    min_contrast_to_noise: float = 15.0
    """Least contrast over the background noise (sigma)."""
    min_background_dn: float = 3.0
    """Background below this is clipped at black (under-exposure)."""
    max_px_per_mm_spread: float = 0.01
    """Largest relative difference between the spinners' scale estimates."""

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"calibration limit {name} must be a number >= 0, got {value!r}")


@dataclass(frozen=True)
class SpinnerView:
    """One spinner in one frame (image pixels, DN)."""

    u_px: float
    v_px: float
    area_px: float
    """Area inside the half-level contour, blur-corrected (px^2)."""
    edge_blur_px: float
    background_dn: float
    body_dn: float
    noise_dn: float
    saturated_fraction: float


def _plane_fit(u: np.ndarray, v: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Least-squares plane coefficients (a, b, c) of values ~ a + b u + c v."""
    design = np.column_stack([np.ones_like(u), u, v])
    return np.linalg.lstsq(design, values, rcond=None)[0]


def _disc(radius_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1, 2 * radius_px + 1))


def measure_view(image: np.ndarray, blob: Blob, margin_px: int = 6) -> SpinnerView | None:
    """Measure the spinner of ``blob`` in ``image`` (see the module docstring); None if the image cuts it."""
    pad = 3 * margin_px + 4  # the blob's box comes from a 2x subsampled frame
    bu, bv, bw, bh = blob.bbox_px
    u0, v0 = max(bu - pad, 0), max(bv - pad, 0)
    u1, v1 = min(bu + bw + pad, image.shape[1]), min(bv + bh + pad, image.shape[0])
    crop = image[v0:v1, u0:u1].astype(np.float64)
    edges = np.concatenate([crop[:3].ravel(), crop[-3:].ravel(), crop[:, :3].ravel(), crop[:, -3:].ravel()])
    rough_b = float(np.median(edges))
    rough_p = float(np.percentile(crop, 99.0))
    bright = (crop > 0.5 * (rough_b + rough_p)).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(bright, connectivity=8)
    if count < 2:
        return None
    own = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    body = (labels == own).astype(np.uint8)
    if body[0].any() or body[-1].any() or body[:, 0].any() or body[:, -1].any():
        return None  # the spinner reaches the image's edge
    others = ((labels > 0) & (labels != own)).astype(np.uint8)
    near = cv2.dilate(body, _disc(margin_px))
    excluded = cv2.dilate(others, _disc(margin_px + 2)).astype(bool)
    background = ~cv2.dilate(body, _disc(margin_px + 2)).astype(bool) & ~excluded
    interior = cv2.erode(body, _disc(3)).astype(bool)
    if background.sum() < 50 or interior.sum() < 50:
        return None
    vv, uu = np.mgrid[0 : crop.shape[0], 0 : crop.shape[1]].astype(np.float64)
    uu, vv = uu / crop.shape[1] - 0.5, vv / crop.shape[0] - 0.5
    b_coef = _plane_fit(uu[background], vv[background], crop[background])
    p_coef = _plane_fit(uu[interior], vv[interior], crop[interior])
    b_field = b_coef[0] + b_coef[1] * uu + b_coef[2] * vv
    p_field = p_coef[0] + p_coef[1] * uu + p_coef[2] * vv
    residual = crop[background] - b_field[background]
    noise = 1.4826 * float(np.median(np.abs(residual - np.median(residual))))
    cov = (crop - b_field) / np.maximum(p_field - b_field, 1e-6)
    cov[~near.astype(bool)] = 0.0
    cov[excluded] = 0.0

    # area and centre inside the half-level contour of the resampled coverage
    big = cv2.resize(cov.astype(np.float32), None, fx=UPSAMPLE, fy=UPSAMPLE, interpolation=cv2.INTER_LINEAR)
    inside = (big > 0.5).astype(np.uint8)
    n, labels_big, st, cen = cv2.connectedComponentsWithStats(inside, connectivity=8)
    if n < 2:
        return None
    k = 1 + int(np.argmax(st[1:, cv2.CC_STAT_AREA]))
    step = 1.0 / UPSAMPLE
    # resized pixel i covers [i/8 - 1/2, (i+1)/8 - 1/2) of the crop: its centre is at (i + 1/2)/8 - 1/2
    cu = u0 + (float(cen[k, 0]) + 0.5) * step - 0.5
    cv_ = v0 + (float(cen[k, 1]) + 0.5) * step - 0.5
    # focus: the Gaussian blur that turns the sharp shape (pixel-averaged) into the observed coverage
    sharp = cv2.resize((labels_big == k).astype(np.float32), cov.shape[::-1], interpolation=cv2.INTER_AREA)
    region = near.astype(bool) & ~excluded
    blur = _fit_blur(sharp, cov, region)
    area = float(st[k, cv2.CC_STAT_AREA]) * step * step + math.pi * (blur * blur + PIXEL_VARIANCE_PX2)
    saturated = float(np.count_nonzero(crop[interior] >= CLIPPED_DN)) / int(interior.sum())
    return SpinnerView(cu, cv_, area, blur, float(b_coef[0]), float(p_coef[0]), noise, saturated)


def _fit_blur(sharp: np.ndarray, observed: np.ndarray, region: np.ndarray, lo: float = 0.05,
              hi: float = MAX_BLUR_FIT_PX) -> float:
    """Gaussian sigma (px) minimising the squared difference of blur(sharp) and observed over region."""
    def cost(sigma: float) -> float:
        model = cv2.GaussianBlur(sharp, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
        return float(np.sum((model[region] - observed[region]) ** 2))

    golden = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - golden * (b - a), a + golden * (b - a)
    fc, fd = cost(c), cost(d)
    while b - a > 0.005:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - golden * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + golden * (b - a)
            fd = cost(d)
    return 0.5 * (a + b)


@dataclass(frozen=True)
class SpinnerResult:
    """One spinner over all frames."""

    id: int
    design: str
    anchor_px: tuple[float, float]
    anchor_mm: tuple[float, float]
    """The rig's position of this spinner (what the anchor is assigned to)."""
    area_px: float
    px_per_mm: float
    chirality_expected: int
    chirality_observed: int
    """After undoing a mirrored camera: what the spinner is."""
    outline_angle_rad: float
    """On-screen angle (CCW, mod 120 deg) of the outline (mirrored if it showed -1) that matched best."""
    edge_blur_px: float
    background_dn: float
    body_dn: float
    noise_dn: float
    saturated_fraction: float
    frames: int


@dataclass
class CalibrationResult:
    calibration: Calibration
    spinners: list[SpinnerResult]
    px_per_mm_spacing: float | None
    """Scale from the anchors' spacing against the rig's positions (a cross-check; None for one spinner)."""
    fit_residual_px: float
    """RMS distance of the anchors from the rig's positions mapped through the calibration."""
    checks: list[CheckResult] = field(default_factory=list)
    image: np.ndarray | None = None
    """The frame the picture is drawn on."""

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)


def find_spinner_blobs(image: np.ndarray, n: int) -> list[Blob]:
    """The ``n`` largest bright blobs of ``image`` (fewer if it shows fewer): the spinners, before any scale."""
    blobs, _ = find_blobs(image, 2, None, 30.0, 100.0)
    return sorted(blobs, key=lambda b: -b.area_px)[:n]


def _rigid_fit(lab_mm: np.ndarray, image_px: np.ndarray, scale: float, mirror: bool) -> tuple[float, np.ndarray, float]:
    """Rotation, centre pixel of the lab origin and RMS residual of image = calibration(lab) with fixed scale."""
    flip = np.array([-1.0 if mirror else 1.0, -1.0])
    w = image_px * flip  # (u, v) -> (+-u, -v): the lab-like frame of the screen
    if len(lab_mm) == 1:
        rotation = 0.0
    else:
        p, q = lab_mm - lab_mm.mean(axis=0), w - w.mean(axis=0)
        cross = float(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]))
        dot = float(np.sum(p[:, 0] * q[:, 0] + p[:, 1] * q[:, 1]))
        rotation = math.atan2(cross, dot)
    c, s = math.cos(rotation), math.sin(rotation)
    rotated = lab_mm @ np.array([[c, s], [-s, c]]) * scale
    centre_w = (w - rotated).mean(axis=0)
    residual = float(np.sqrt(np.mean(np.sum((w - rotated - centre_w) ** 2, axis=1))))
    return rotation, centre_w * flip, residual


def _spacing_scale(lab_mm: np.ndarray, image_px: np.ndarray) -> float | None:
    if len(lab_mm) < 2:
        return None
    d_lab = np.linalg.norm(lab_mm[:, None] - lab_mm[None], axis=2)
    d_img = np.linalg.norm(image_px[:, None] - image_px[None], axis=2)
    upper = np.triu_indices(len(lab_mm), 1)
    return float(np.sum(d_img[upper]) / np.sum(d_lab[upper]))


def calibrate(frames: list[np.ndarray], spinners: list[SpinnerSpec],
              limits: CalibrationLimits | None = None) -> CalibrationResult:
    """Calibrate from ``frames`` (mono8) showing ``spinners``; ValueError if they cannot be found."""
    limits = limits or CalibrationLimits()
    if not spinners:
        raise ValueError("calibrate-camera needs at least one spinner in the rig description")
    if not frames:
        raise ValueError("calibrate-camera needs at least one frame")
    n = len(spinners)
    tracks: list[list[SpinnerView]] = [[] for _ in range(n)]
    reference: list[tuple[float, float]] | None = None
    last_blobs: list[Blob] = []
    for image in frames:
        blobs = find_spinner_blobs(image, n)
        if len(blobs) < n:
            continue
        if reference is None:
            reference = [(b.u_px, b.v_px) for b in blobs]
        # follow each spinner of the first frame to its nearest blob
        order = [min(range(n), key=lambda j, r=r: math.dist(r, (blobs[j].u_px, blobs[j].v_px))) for r in reference]
        if len(set(order)) != n:
            continue
        for i, j in enumerate(order):
            view = measure_view(image, blobs[j])
            if view is not None:
                tracks[i].append(view)
        last_blobs = [blobs[j] for j in order]
    if reference is None or any(not t for t in tracks):
        raise ValueError(f"calibrate-camera: could not find {n} spinner(s) in any of the {len(frames)} frame(s) "
                         "(lighting, exposure, or the camera does not see the bath?)")
    mean = [{name: float(np.mean([getattr(v, name) for v in t])) for name in vars(t[0])} for t in tracks]
    anchors = np.array([(m["u_px"], m["v_px"]) for m in mean])
    image = frames[-1]

    # identities, chirality and lab frame: try each assignment of measured spinners to the rig's positions
    best = None
    seen: dict[tuple[int, str], tuple[int, float]] = {}  # (chirality shown, angle) of spinner i if of this design
    for perm in itertools.permutations(range(n)):
        specs = [spinners[k] for k in perm]
        scales = [math.sqrt(m["area_px"] / s.area_mm2) for m, s in zip(mean, specs, strict=True)]
        scale = float(np.mean(scales))
        for i, spec in enumerate(specs):
            if (i, spec.design) not in seen:
                seen[i, spec.design] = _observed_chirality(image, last_blobs[i], spec, scales[i], mean[i])
        observed = [seen[i, spec.design][0] for i, spec in enumerate(specs)]
        mirrored_votes = sum(o == -s.chirality for o, s in zip(observed, specs, strict=True))
        mirror = mirrored_votes * 2 > n
        lab = np.array([s.position_mm for s in specs], dtype=np.float64)
        rotation, centre_px, residual = _rigid_fit(lab, anchors, scale, mirror)
        chirality_misfits = sum(o != s.chirality * (-1 if mirror else 1)
                                for o, s in zip(observed, specs, strict=True))
        disagree = (max(scales) - min(scales)) / scale > limits.max_px_per_mm_spread
        key = (chirality_misfits, disagree, residual > MAX_FIT_RESIDUAL_PX, mirror, abs(rotation))
        if best is None or key < best[0]:
            best = (key, perm, scales, scale, observed, mirror, rotation, centre_px, residual)
    assert best is not None
    _, perm, scales, scale, observed, mirror, rotation, centre_px, residual = best
    calibration = Calibration(px_per_mm=scale, centre_px=(float(centre_px[0]), float(centre_px[1])),
                              centre_mm=(0.0, 0.0), rotation_rad=rotation, mirror=mirror)
    results = []
    for i, k in enumerate(perm):
        spec, m = spinners[k], mean[i]
        results.append(SpinnerResult(
            id=k + 1, design=spec.design, anchor_px=(m["u_px"], m["v_px"]),
            anchor_mm=(float(spec.position_mm[0]), float(spec.position_mm[1])), area_px=m["area_px"],
            px_per_mm=scales[i], chirality_expected=spec.chirality,
            chirality_observed=observed[i] * (-1 if mirror else 1),
            outline_angle_rad=seen[i, spec.design][1], edge_blur_px=m["edge_blur_px"],
            background_dn=m["background_dn"], body_dn=m["body_dn"], noise_dn=m["noise_dn"],
            saturated_fraction=m["saturated_fraction"], frames=len(tracks[i])))
    results.sort(key=lambda r: r.id)
    lab = np.array([spinners[k].position_mm for k in perm], dtype=np.float64)
    result = CalibrationResult(calibration, results, _spacing_scale(lab, anchors), residual, image=image)
    result.checks = checks_of(result, limits)
    return result


def _observed_chirality(image: np.ndarray, blob: Blob, spec: SpinnerSpec, scale: float,
                        mean: dict[str, float]) -> tuple[int, float]:
    """Chirality the spinner shows on an unmirrored screen (from its outline and the outline's mirror image)
    and the on-screen angle of the best match (0: not found)."""
    radius = float(np.max(np.hypot(spec.outline_mm[:, 0], spec.outline_mm[:, 1]))) * scale + 3.0
    geometry = RoiGeometry(radius)
    obs = observe(image, geometry, blob.u_px, blob.v_px, mean["body_dn"] - mean["background_dn"])
    if obs is None:
        return 0, 0.0
    check = check_against_outline(obs, geometry, spec.outline_mm, Calibration(px_per_mm=scale), 1)
    return check.chirality, check.theta_lab_rad


def checks_of(result: CalibrationResult, limits: CalibrationLimits) -> list[CheckResult]:
    """The verdict table: chirality, scale agreement, focus and exposure of every spinner."""
    rows = []
    scales = [s.px_per_mm for s in result.spinners]
    spread = (max(scales) - min(scales)) / float(np.mean(scales))
    rows.append(CheckResult("scale", f"{result.calibration.px_per_mm:.4f} px/mm", True,
                         f"from the CAD outline area of {len(scales)} spinner(s)"))
    rows.append(CheckResult("scale agreement", f"{100 * spread:.2f} %", spread <= limits.max_px_per_mm_spread,
                         "" if spread <= limits.max_px_per_mm_spread else
                         "the spinners disagree on px/mm: tilted camera, wrong designs in the rig description?"))
    for s in result.spinners:
        tag = f"spinner {s.id}"
        ok = s.chirality_observed == s.chirality_expected
        rows.append(CheckResult(f"{tag} chirality", f"{s.chirality_observed:+d}", ok,
                             "" if ok else f"the rig description says {s.chirality_expected:+d}: "
                             "a spinner placed upside down, or the wrong one?"))
        focus = focus_problem(s.edge_blur_px, limits)
        rows.append(CheckResult(f"{tag} focus", f"edge blur {s.edge_blur_px:.2f} px", focus is None, focus or ""))
        exposure = exposure_problems(s, limits)
        rows.append(CheckResult(f"{tag} exposure", describe_exposure(s), not exposure, "; ".join(exposure)))
    return rows


def focus_problem(edge_blur_px: float, limits: CalibrationLimits) -> str | None:
    """Why the edge blur is too large (None if it is fine)."""
    if edge_blur_px <= limits.max_edge_blur_px:
        return None
    return f"edge blur above {limits.max_edge_blur_px} px: refocus the lens"


def exposure_problems(view: SpinnerView | SpinnerResult, limits: CalibrationLimits) -> list[str]:
    """What is wrong with the exposure of one spinner's view ([] if nothing)."""
    contrast = view.body_dn - view.background_dn
    problems = []
    if view.saturated_fraction > limits.max_saturated_fraction:
        problems.append(f"{100 * view.saturated_fraction:.1f} % of the body clipped: lower exposure or gain")
    if contrast < limits.min_contrast_dn:
        problems.append(f"contrast below {limits.min_contrast_dn:.0f} DN: raise exposure or light")
    if view.noise_dn > 0 and contrast / view.noise_dn < limits.min_contrast_to_noise:
        problems.append(f"contrast/noise below {limits.min_contrast_to_noise:.0f}")
    if view.background_dn < limits.min_background_dn:
        problems.append("background clipped at black: raise exposure or black level")
    return problems


def describe_exposure(view: SpinnerView | SpinnerResult) -> str:
    return (f"bath {view.background_dn:.0f} DN, body {view.body_dn:.0f} DN, noise {view.noise_dn:.1f} DN, "
            f"clipped {100 * view.saturated_fraction:.2f} %")
