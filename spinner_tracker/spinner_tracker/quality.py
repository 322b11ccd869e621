"""Per-spinner, per-frame quality in [0, 1] and status.

Statuses (strings, as written to CSV and messages):

- ``OK``: measured, quality >= ``quality_ok``, nothing flagged; trusted (it
  updates the unwrapping and the speed).
- ``DEGRADED``: measured but not trusted: quality below ``quality_ok``, or glare
  (more saturated pixels than in the template) or occlusion/asymmetry flagged.
  Theta is the measurement on the predicted branch; it does not update the state.
- ``COASTING``: no usable measurement this frame (no blob, off-image, quality
  below ``quality_min``, no frame); theta and omega are the prediction from the
  last trusted frame; quality 0.
- ``LOST``: no usable measurement for longer than ``coast_s``; theta and omega NaN.
- ``REACQUIRED``: the first trusted measurement after COASTING or LOST (theta is
  trusted; ``unwrap_reset`` tells whether the branch was known across the gap).

Quality is the smallest of five scores, each 1 for a clean spinner and 0 far
from it: the normalised cross-correlation of the three-fold spectra with the
template (``match``, 1 = identical shape), the share of angular power in
multiples of three (``symmetry``: occlusion and glare break the three-fold
symmetry), the area relative to the template, and two of the robust pose fit
(:mod:`spinner_tracker.polar_registration`): the share of the edge it kept
(``kept``: what it rejected was not the spinner) and its residual sigma over
what the sensor's noise (the ROI border's) alone would leave (``misfit``: the
image is altered where the fit could not reject it). A frame that is too poor thus says so before its angle goes wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class Status(StrEnum):
    OK = "OK"
    DEGRADED = "DEGRADED"
    COASTING = "COASTING"
    LOST = "LOST"
    REACQUIRED = "REACQUIRED"


TRUSTED = (Status.OK, Status.REACQUIRED)


def ramp(value: float, zero_at: float, one_at: float) -> float:
    """Linear score: 0 at ``zero_at``, 1 at ``one_at``, clipped to [0, 1]."""
    return min(1.0, max(0.0, (value - zero_at) / (one_at - zero_at)))


@dataclass(frozen=True)
class QualityThresholds:
    """Where each score reaches 0 and 1, and the status thresholds."""

    match_zero: float = 0.95
    match_one: float = 0.995
    symmetry_zero: float = 0.95
    symmetry_one: float = 0.99
    area_tolerance: float = 0.04
    """Relative area change that still scores 1 (blur and noise change the area a little)."""
    area_zero: float = 0.15
    """Relative area change that scores 0."""
    glare_saturated_fraction: float = 0.05
    """Saturated share of the ROI above the template's that flags glare."""
    kept_zero: float = 0.85
    """Kept share of the pose fit's edge samples that scores 0 ..."""
    kept_one: float = 0.97
    """... and 1."""
    misfit_one: float = 1.2
    """Residual sigma of the pose fit over the sensor noise's share of it that still scores 1 (clean: ~0.85) ..."""
    misfit_zero: float = 1.8
    """... and 0."""
    quality_ok: float = 0.5
    quality_min: float = 0.1

    def __post_init__(self) -> None:
        for name in ("match_zero", "match_one", "symmetry_zero", "symmetry_one", "quality_ok", "quality_min"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"quality.{name} must be in [0, 1], got {value!r}")
        if not self.match_zero < self.match_one:
            raise ValueError("quality.match_zero must be below quality.match_one")
        if not self.symmetry_zero < self.symmetry_one:
            raise ValueError("quality.symmetry_zero must be below quality.symmetry_one")
        if not 0.0 <= self.area_tolerance < self.area_zero:
            raise ValueError("quality.area_tolerance must be in [0, quality.area_zero)")
        if not self.quality_min <= self.quality_ok:
            raise ValueError("quality.quality_min must not exceed quality.quality_ok")
        if not 0.0 <= self.kept_zero < self.kept_one <= 1.0:
            raise ValueError("quality.kept_zero must be below quality.kept_one, both in [0, 1]")
        if not 0.0 < self.misfit_one < self.misfit_zero:
            raise ValueError("quality.misfit_one must be > 0 and below quality.misfit_zero")


@dataclass(frozen=True)
class QualityVerdict:
    quality: float
    flags: tuple[str, ...]
    """Any of "glare", "occluded" (symmetry or area score below 0.5), "no_fit"."""


def assess(
    match: float,
    symmetry: float,
    area_ratio: float,
    saturated_excess: float,
    converged: bool,
    limits: QualityThresholds,
    kept_share: float = 1.0,
    misfit_ratio: float = 1.0,
) -> QualityVerdict:
    """Quality score and flags of one measurement (``kept_share`` and ``misfit_ratio``: the pose fit's)."""
    q_match = ramp(match, limits.match_zero, limits.match_one)
    q_sym = ramp(symmetry, limits.symmetry_zero, limits.symmetry_one)
    area_change = abs(area_ratio - 1.0)
    q_area = 1.0 - ramp(area_change, limits.area_tolerance, limits.area_zero)
    q_fit = min(ramp(kept_share, limits.kept_zero, limits.kept_one),
                1.0 - ramp(misfit_ratio, limits.misfit_one, limits.misfit_zero))
    flags = []
    if saturated_excess > limits.glare_saturated_fraction:
        flags.append("glare")
    if min(q_sym, q_area) < 0.5:
        flags.append("occluded")
    if not converged:
        flags.append("no_fit")
    return QualityVerdict(min(q_match, q_sym, q_area, q_fit), tuple(flags))
