"""The per-frame tracking pipeline that the node and the ``track`` command call.

``Tracker(config).process(frame, t_s, frame_id)`` returns one
:class:`SpinnerMeasurement` per known spinner, in id order (ids 1, 2, ...).
Detection, identity, angle, unwrapping, speed and quality are in their own
modules; this one holds each spinner's state and decides the status.

Angles: ``theta_rad`` is counter-clockwise seen from above (the calibration's
mirror flag is applied), unwrapped, equal to ``initial_theta_rad`` (default 0)
at the spinner's first frame, or to the body angle of the outline match with
``theta_reference: outline``. ``unwrap_reset`` is True where the 120-degree
branch could not be predicted: the spinner's first frame, and the first trusted
frame after a gap too long to bridge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from spinner_tracker.angle import (
    RoiGeometry,
    RoiObservation,
    SpinnerTemplate,
    border_median,
    observe,
    soft_foreground,
)
from spinner_tracker.config import TrackerConfig
from spinner_tracker.detection import AnchorSet, Blob, FrameCheck, find_blobs
from spinner_tracker.glints import LampDirection
from spinner_tracker.outline import OutlineCheck, check_against_outline, load_outline_csv
from spinner_tracker.quality import TRUSTED, Status, assess
from spinner_tracker.speed import SpeedEstimator
from spinner_tracker.unwrap import AngleFollower, BranchUnwrapper

NAN = float("nan")
INIT_PATIENCE_FRAMES = 6
"""First views refused for symmetry before a merely fair one (symmetry_zero) makes the template."""


@dataclass(frozen=True)
class SpinnerMeasurement:
    """One spinner in one frame. NaN where there is nothing to report (LOST, no centre)."""

    id: int
    x_px: float
    y_px: float
    position_mm: tuple[float, float]
    theta_rad: float
    omega_rad_s: float
    quality: float
    status: Status
    unwrap_reset: bool
    flags: tuple[str, ...] = ()
    """Why a frame is not trusted: "glare", "occluded", "no_fit", "no_blob", "edge",
    "no_template" (no clean first view yet: off-image, too faint, glare or occlusion), "no_frame"."""


def as_mono8(frame: np.ndarray) -> np.ndarray:
    """The frame as a 2-D uint8 array (colour frames are converted to grey)."""
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
        raise ValueError(f"frame must be a uint8 numpy array, got {type(frame).__name__} "
                         f"{getattr(frame, 'dtype', '')}")
    if frame.size == 0 or min(frame.shape[:2]) < 16:
        raise ValueError(f"frame must be at least 16 x 16 pixels, got shape {frame.shape}")
    if frame.ndim == 2:
        return frame
    if frame.ndim == 3 and frame.shape[2] in (3, 4):
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY if frame.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if frame.ndim == 3 and frame.shape[2] == 1:
        return frame[:, :, 0]
    raise ValueError(f"frame must be (H, W) or (H, W, 3|4), got shape {frame.shape}")


class _Spinner:
    """State of one spinner id."""

    def __init__(self, spinner_id: int, config: TrackerConfig):
        self.id = spinner_id
        self.template: SpinnerTemplate | None = None
        self.angle = AngleFollower(
            BranchUnwrapper(config.max_gap_s, config.max_angular_accel_rad_s2,
                            math.radians(config.max_unwrap_uncertainty_deg)),
            SpeedEstimator(config.speed_window_frames, config.speed_window_s))
        self.status = Status.LOST
        self.last_trusted_t_s: float | None = None
        self.chirality_observed: int | None = None
        self.outline_check: OutlineCheck | None = None
        self.views_refused = 0
        initial = config.initial_theta_rad
        self.theta0_rad = float(initial[spinner_id - 1]) if initial and spinner_id <= len(initial) else 0.0


class Tracker:
    """Per-frame pipeline; see the module docstring."""

    def __init__(self, config: TrackerConfig | None = None):
        self.config = config if config is not None else TrackerConfig()
        cal = self.config.calibration
        self._px_per_mm = cal.px_per_mm
        self.anchors = AnchorSet(self.config.anchors_in_px(), self.config.gate_mm * cal.px_per_mm,
                                 self.config.column_tol_mm * cal.px_per_mm)
        self.spinners: list[_Spinner] = []
        if self.anchors.initialised:
            self._create_spinners()
        self.outline_mm = load_outline_csv(self.config.outline_path) if self.config.outline_path else None
        self.outlines_mm = [load_outline_csv(p) for p in self.config.outline_paths or ()]
        """Per id (outline_paths), else empty: every spinner has outline_mm."""
        self.last_check: FrameCheck | None = None
        self.last_t_s: float | None = None
        self.warnings: list[str] = []
        self.lamp = LampDirection()

    def _create_spinners(self) -> None:
        assert self.anchors.anchors_px is not None
        self.spinners = [_Spinner(i + 1, self.config) for i in range(len(self.anchors.anchors_px))]

    # -- the pipeline -------------------------------------------------------------------------

    def process(self, frame: np.ndarray | None, t_s: float, frame_id: int) -> list[SpinnerMeasurement]:
        """Measure every spinner in ``frame`` taken at ``t_s`` (seconds).

        ``frame`` None means the frame did not arrive or could not be decoded:
        every spinner coasts. ``frame_id`` is only carried for the caller's records.
        """
        if not math.isfinite(t_s):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        if self.last_t_s is not None and t_s < self.last_t_s:
            raise ValueError(f"t_s went backwards: {t_s!r} after {self.last_t_s!r} (frame {frame_id})")
        self.last_t_s = t_s
        if frame is None:
            self.last_check = None
            return [self._coast(s, t_s, ("no_frame",)) for s in self.spinners]
        image = as_mono8(frame)
        cfg = self.config
        area_px = self._px_per_mm**2
        blobs, self.last_check = find_blobs(image, cfg.downsample, cfg.threshold_dn, cfg.min_contrast_dn,
                                            cfg.min_area_mm2 * area_px)
        blobs = [b for b in blobs if b.area_px <= cfg.max_area_mm2 * area_px]
        if not self.anchors.initialised:
            if not blobs or (cfg.expected_count is not None and len(blobs) != cfg.expected_count):
                return []
            self.anchors.initialise_from(blobs)
            self._create_spinners()
        assigned = self.anchors.assign(blobs)
        return [self._measure(s, image, blob, t_s) for s, blob in zip(self.spinners, assigned, strict=True)]

    def _measure(self, spinner: _Spinner, image: np.ndarray, blob: Blob | None, t_s: float) -> SpinnerMeasurement:
        if blob is None:
            return self._coast(spinner, t_s, ("no_blob",))
        if spinner.template is None:
            if not self._initialise(spinner, image, blob):
                return self._coast(spinner, t_s, ("no_template",))
        template = spinner.template
        assert template is not None
        votes = self.lamp.wants_votes
        obs = observe(image, template.geometry, blob.u_px, blob.v_px, template.contrast_dn, votes)
        if obs is not None and math.hypot(obs.u_px - blob.u_px, obs.v_px - blob.v_px) > 2.0:
            obs = observe(image, template.geometry, obs.u_px, obs.v_px, template.contrast_dn, votes)
        if obs is None:
            return self._coast(spinner, t_s, ("edge",))
        self.lamp.update(*obs.glints)
        result = template.measure(obs, self.config.method, self.lamp.azimuth_rad)
        fit = result.registration
        # the fit's residual against what the sensor's noise alone would leave (the soft foreground
        # ramps over 40 % of the contrast)
        expected = max(obs.noise_dn / (0.4 * template.contrast_dn), 0.01)
        verdict = assess(result.match, obs.symmetry, obs.area_px / template.area_px,
                         obs.saturated_fraction - template.saturated_fraction, result.converged,
                         self.config.quality, fit.inlier_share if fit else 1.0,
                         fit.residual_sigma / expected if fit else 1.0)
        limits = self.config.quality
        if verdict.quality < limits.quality_min:
            return self._coast(spinner, t_s, verdict.flags, obs)
        first = spinner.last_trusted_t_s is None
        unwrapped = spinner.angle.resolve(result.delta_rad, t_s)
        trusted = verdict.quality >= limits.quality_ok and not verdict.flags
        if trusted:
            spinner.angle.accept(unwrapped, t_s)
            template.accumulate(obs, result)
            if spinner.status in (Status.COASTING, Status.LOST) and not first:
                spinner.status = Status.REACQUIRED
            else:
                spinner.status = Status.OK
            spinner.last_trusted_t_s = t_s
            self.anchors.follow(spinner.id - 1, obs.u_px, obs.v_px, self.config.anchor_follow_rate)
        else:
            if spinner.status in TRUSTED:
                spinner.status = Status.DEGRADED
            if first:
                return self._coast(spinner, t_s, verdict.flags, obs)
        status = spinner.status if trusted else Status.DEGRADED
        return self._report(spinner, obs, unwrapped.theta_rad, spinner.angle.omega_rad_s, verdict.quality, status,
                            unwrapped.reset and trusted, verdict.flags)

    def _initialise(self, spinner: _Spinner, image: np.ndarray, blob: Blob) -> bool:
        """Build the spinner's template from its first clean ROI; False if there is none yet."""
        first = RoiGeometry(blob.radius_px * 1.1 + 4.0)
        cropped = first.crop(image, blob.u_px, blob.v_px)
        if cropped is None:
            return False
        crop = cropped[0]
        background = border_median(crop)
        peak = float(np.percentile(crop, 99.5))
        body = crop[crop > 0.5 * (background + peak)]
        contrast = float(np.median(body)) - background if body.size else 0.0
        if contrast < self.config.min_contrast_dn:
            return False
        # The spinner is the largest bright region of its first ROI (neighbours may reach into it).
        body_mask = (soft_foreground(crop, background, contrast) > 0.5).astype(np.uint8)
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(body_mask, connectivity=8)
        if count < 2:
            return False
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        v, u = np.nonzero(labels == largest)
        cu, cv = centroids[largest]
        outer = float(np.hypot(u - cu, v - cv).max()) + 4.0
        geometry = RoiGeometry(outer)
        obs = observe(image, geometry, cropped[1] + cu, cropped[2] + cv, contrast)
        if obs is None:
            return False
        spinner.views_refused += 1
        # not a clean three-fold view (glare, occlusion): wait for a better one, but not for ever (a shadow
        # or a highlight fixed in the lab stays; the robust registration and the median template cope)
        limits = self.config.quality
        needed = limits.symmetry_one if spinner.views_refused <= INIT_PATIENCE_FRAMES else limits.symmetry_zero
        if obs.symmetry < needed:
            return False
        spinner.template = SpinnerTemplate(obs, geometry, contrast, self.config.template_frames)
        outline = self.outlines_mm[spinner.id - 1] if spinner.id <= len(self.outlines_mm) else self.outline_mm
        if outline is not None:
            spinner.outline_check = check_against_outline(obs, geometry, outline, self.config.calibration,
                                                          self.config.outline_chirality)
            if self.config.theta_reference == "outline":
                spinner.theta0_rad = spinner.outline_check.theta_lab_rad
        self._check_chirality(spinner)
        return True

    def _check_chirality(self, spinner: _Spinner) -> None:
        """Compare the observed handedness with the expected chirality (a mirrored camera flips it)."""
        assert spinner.template is not None
        if spinner.outline_check is not None:
            observed: int | None = spinner.outline_check.chirality
        else:
            # Template-free: on the three CAD outlines the arms of chirality +1 sweep counter-clockwise
            # outwards on an unmirrored screen (handedness +1), those of chirality -1 clockwise.
            handedness = spinner.template.handedness
            observed = handedness * int(self.config.calibration.angle_sign) if handedness else None
        spinner.chirality_observed = observed
        expected = self.config.expected_chirality
        if expected is None or spinner.id > len(expected) or expected[spinner.id - 1] is None:
            return
        if observed != expected[spinner.id - 1]:
            self.warnings.append(
                f"spinner {spinner.id}: observed chirality {observed}, expected {expected[spinner.id - 1]}: "
                "is the camera mirrored (calibration.mirror)?")

    # -- reporting ----------------------------------------------------------------------------

    def _theta_out(self, spinner: _Spinner, theta_image_rad: float) -> float:
        return spinner.theta0_rad + self.config.calibration.image_to_lab_angle(theta_image_rad)

    def _report(self, spinner: _Spinner, obs: RoiObservation | None, theta_image_rad: float,
                omega_image_rad_s: float, quality: float, status: Status, reset: bool,
                flags: tuple[str, ...]) -> SpinnerMeasurement:
        if obs is not None:
            u, v = obs.u_px, obs.v_px
            position = self.config.calibration.px_to_mm(u, v)
        else:
            u = v = NAN
            position = (NAN, NAN)
        theta = self._theta_out(spinner, theta_image_rad) if math.isfinite(theta_image_rad) else NAN
        omega = self.config.calibration.image_to_lab_angle(omega_image_rad_s)
        return SpinnerMeasurement(spinner.id, u, v, position, theta, omega, quality, status, reset, flags)

    def _coast(self, spinner: _Spinner, t_s: float, flags: tuple[str, ...],
               obs: RoiObservation | None = None) -> SpinnerMeasurement:
        """No usable measurement: predict (COASTING) or give up (LOST)."""
        last = spinner.last_trusted_t_s
        if last is None or t_s - last > self.config.coast_s:
            spinner.status = Status.LOST
            return self._report(spinner, obs, NAN, NAN, 0.0, Status.LOST, False, flags)
        spinner.status = Status.COASTING
        predicted = spinner.angle.predict(t_s)
        assert predicted is not None
        return self._report(spinner, obs, predicted, spinner.angle.omega_rad_s, 0.0, Status.COASTING, False, flags)

    def diagnostics(self) -> dict[str, str]:
        """Key-value summary of the last frame and the start-up checks (for a diagnostics message)."""
        check = self.last_check
        values = {
            "frame": check.verdict if check else "no_frame",
            "threshold_dn": f"{check.threshold_dn:.1f}" if check else "",
            "background_dn": f"{check.background_dn:.1f}" if check else "",
            "spinners": str(len(self.spinners)),
            "status": " ".join(f"{s.id}:{s.status}" for s in self.spinners),
            "chirality": " ".join(f"{k}:{v:+d}" if v else f"{k}:?" for k, v in self.chirality().items()),
        }
        if self.warnings:
            values["warnings"] = "; ".join(self.warnings)
        return values

    def chirality(self) -> dict[int, int | None]:
        """Observed chirality (+1 / -1, None if unknown) of each initialised spinner, by id."""
        return {s.id: s.chirality_observed for s in self.spinners if s.template is not None}
