"""Acquisition settings a live camera source applies before streaming: exposure, gain, frame rate, ROI.

Every field is optional (None: leave the camera's own value). The source reads
back what the camera actually applied (cameras round to their increments) and
reports it, so that a check can compare it with what was asked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CameraSettings:
    exposure_us: float | None = None
    """Exposure time, microseconds (auto exposure is switched off when given)."""
    gain: float | None = None
    """Analog gain in the camera's own Gain unit (dB on SFNC cameras; raw steps where only GainRaw exists);
    auto gain is switched off when given."""
    frame_rate_hz: float | None = None
    """Acquisition frame rate, frames per second."""
    roi_px: tuple[int, int, int, int] | None = None
    """Region of interest on the sensor: (x offset, y offset, width, height), pixels."""

    def __post_init__(self) -> None:
        for name in ("exposure_us", "frame_rate_hz"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"camera {name} must be a positive number, got {value!r}")
        if self.gain is not None and not (isinstance(self.gain, int | float) and math.isfinite(self.gain)
                                          and self.gain >= 0):
            raise ValueError(f"camera gain must be a number >= 0, got {self.gain!r}")
        if self.roi_px is not None:
            roi = tuple(self.roi_px)
            if len(roi) != 4 or not all(isinstance(v, int) and not isinstance(v, bool) for v in roi):
                raise ValueError(f"camera roi_px must be four integers [x, y, width, height], got {self.roi_px!r}")
            if roi[0] < 0 or roi[1] < 0 or roi[2] < 1 or roi[3] < 1:
                raise ValueError(f"camera roi_px needs x, y >= 0 and width, height >= 1, got {list(roi)}")
            object.__setattr__(self, "roi_px", roi)

    @classmethod
    def from_dict(cls, data: dict | None) -> CameraSettings:
        """From a mapping with the field names above (e.g. the rig description's camera section)."""
        data = dict(data or {})
        known = {"exposure_us", "gain", "frame_rate_hz", "roi_px"}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"camera settings: unknown key(s) {sorted(unknown)}; known: {sorted(known)}")
        if data.get("roi_px") is not None:
            data["roi_px"] = tuple(data["roi_px"])
        return cls(**data)
