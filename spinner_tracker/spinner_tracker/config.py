"""Tracker configuration: one validated object, from a mapping or a YAML file.

Example YAML (every key optional)::

    calibration: {px_per_mm: 12.0, centre_px: [639.5, 511.5], centre_mm: [0, 0],
                  rotation_rad: 0.0, mirror: false}
    anchors_mm: [[-14, 0], [14, 0]]     # or anchors_px: [[471.5, 511.5], ...]
    method: profile                      # profile | ecc | moment
    expected_chirality: [1, 1]           # per id; checked at start-up
    initial_theta_rad: [0.0, 0.0]        # theta at the first frame (default 0)
    quality: {quality_ok: 0.5}
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from spinner_tracker.angle import METHODS
from spinner_tracker.calibration import Calibration
from spinner_tracker.quality import QualityThresholds


@dataclass(frozen=True)
class TrackerConfig:
    """Everything the tracker needs; lengths in mm are converted with the calibration.

    anchors_px / anchors_mm: spinner anchor (magnet) positions; ids follow their
    order (1, 2, ...). None: taken from the first frame with blobs, numbered left
    to right then top to bottom.
    expected_count: with automatic anchors, wait for a frame with this many blobs.
    gate_mm: a blob farther than this from its anchor is not that spinner.
    column_tol_mm: automatic numbering treats centres closer than this in x as one column.
    downsample: subsampling factor of the detection pass.
    threshold_dn: detection threshold (None: automatic); min_contrast_dn: the
    least spinner-over-background contrast that counts as a blob.
    min_area_mm2 / max_area_mm2: blob areas accepted as a spinner.
    method: angle refinement, "profile" (angular-profile phase fit), "ecc" or "moment".
    template_frames: trusted frames averaged into each spinner's template.
    expected_chirality: per id, +1 / -1 (or None): checked against the first frame.
    initial_theta_rad: per id, theta reported at the first frame (default 0).
    outline_path: optional CSV (x_mm, y_mm) of the spinners' outline in the body
    frame; outline_chirality: the chirality it is drawn with. Enables the
    start-up check against the outline and its mirror image (outline.py).
    outline_paths: per id, the outline CSV of that spinner's design (spinners of
    several designs); replaces outline_path.
    theta_reference: "first_frame" (theta = initial_theta_rad at the first frame)
    or "outline" (theta at the first frame = the body angle of the best outline
    match, modulo 120 degrees; needs outline_path or outline_paths).
    max_gap_s, max_angular_accel_rad_s2, max_unwrap_uncertainty_deg: see unwrap.py.
    speed_window_frames, speed_window_s: see speed.py.
    coast_s: how long COASTING lasts before LOST.
    anchor_follow_rate: fraction by which an anchor follows each trusted centre.
    """

    calibration: Calibration = field(default_factory=Calibration)
    anchors_px: tuple[tuple[float, float], ...] | None = None
    anchors_mm: tuple[tuple[float, float], ...] | None = None
    expected_count: int | None = None
    gate_mm: float = 6.0
    column_tol_mm: float = 5.0
    downsample: int = 4
    threshold_dn: float | None = None
    min_contrast_dn: float = 30.0
    min_area_mm2: float = 10.0
    max_area_mm2: float = 80.0
    method: str = "profile"
    template_frames: int = 10
    expected_chirality: tuple[int | None, ...] | None = None
    initial_theta_rad: tuple[float, ...] | None = None
    outline_path: str | None = None
    outline_paths: tuple[str, ...] | None = None
    outline_chirality: int = 1
    theta_reference: str = "first_frame"
    max_gap_s: float = 60.0
    max_angular_accel_rad_s2: float = 0.02
    max_unwrap_uncertainty_deg: float = 50.0
    speed_window_frames: int = 7
    speed_window_s: float = 10.0
    coast_s: float = 5.0
    anchor_follow_rate: float = 0.05
    quality: QualityThresholds = field(default_factory=QualityThresholds)

    def __post_init__(self) -> None:
        if self.anchors_px is not None and self.anchors_mm is not None:
            raise ValueError("give anchors_px or anchors_mm, not both")
        if self.theta_reference not in ("first_frame", "outline"):
            raise ValueError(f"theta_reference must be 'first_frame' or 'outline', got {self.theta_reference!r}")
        if self.outline_path is not None and self.outline_paths is not None:
            raise ValueError("give outline_path or outline_paths, not both")
        if self.theta_reference == "outline" and ((self.outline_path is None and not self.outline_paths)
                                                  or self.initial_theta_rad):
            raise ValueError("theta_reference 'outline' needs outline_path or outline_paths and excludes "
                             "initial_theta_rad")
        if self.outline_chirality not in (1, -1):
            raise ValueError(f"outline_chirality must be +1 or -1, got {self.outline_chirality!r}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if int(self.downsample) != self.downsample or not 1 <= self.downsample <= 16:
            raise ValueError(f"downsample must be an integer in [1, 16], got {self.downsample!r}")
        positive = ("gate_mm", "column_tol_mm", "min_area_mm2", "max_area_mm2", "max_gap_s",
                    "max_angular_accel_rad_s2", "max_unwrap_uncertainty_deg", "speed_window_s", "coast_s")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if not self.min_area_mm2 < self.max_area_mm2:
            raise ValueError("min_area_mm2 must be below max_area_mm2")
        if not 0 < self.max_unwrap_uncertainty_deg < 60:
            raise ValueError(f"max_unwrap_uncertainty_deg must be in (0, 60), got {self.max_unwrap_uncertainty_deg!r}")
        if not 0.0 <= self.anchor_follow_rate <= 1.0:
            raise ValueError(f"anchor_follow_rate must be in [0, 1], got {self.anchor_follow_rate!r}")
        if self.template_frames < 1 or self.speed_window_frames < 2:
            raise ValueError("template_frames must be >= 1 and speed_window_frames >= 2")
        if self.expected_count is not None and self.expected_count < 1:
            raise ValueError(f"expected_count must be >= 1, got {self.expected_count!r}")
        if self.threshold_dn is not None and not 0 <= self.threshold_dn < 255:
            raise ValueError(f"threshold_dn must be in [0, 255), got {self.threshold_dn!r}")
        for chirality in self.expected_chirality or ():
            if chirality not in (1, -1, None):
                raise ValueError(f"expected_chirality entries must be +1, -1 or null, got {chirality!r}")

    def anchors_in_px(self) -> list[tuple[float, float]] | None:
        """The configured anchors in image pixels, or None for automatic anchors."""
        if self.anchors_px is not None:
            return [(float(u), float(v)) for u, v in self.anchors_px]
        if self.anchors_mm is not None:
            return [self.calibration.mm_to_px(float(x), float(y)) for x, y in self.anchors_mm]
        return None

    @classmethod
    def from_dict(cls, data: dict | None) -> TrackerConfig:
        """Build from a mapping (e.g. parsed YAML); unknown keys are an error."""
        data = dict(data or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"tracker config: unknown key(s) {sorted(unknown)}; known: {sorted(names)}")
        if "calibration" in data:
            data["calibration"] = Calibration.from_dict(dict(data["calibration"] or {}))
        if "quality" in data:
            quality_names = {f.name for f in dataclasses.fields(QualityThresholds)}
            bad = set(data["quality"] or {}) - quality_names
            if bad:
                raise ValueError(f"tracker config: unknown quality key(s) {sorted(bad)}")
            data["quality"] = QualityThresholds(**{k: float(v) for k, v in (data["quality"] or {}).items()})
        for key in ("anchors_px", "anchors_mm"):
            if data.get(key) is not None:
                try:
                    data[key] = tuple((float(p[0]), float(p[1])) for p in data[key])
                except (TypeError, IndexError, ValueError) as exc:
                    raise ValueError(f"{key} must be a list of [a, b] pairs, got {data[key]!r}") from exc
        for key in ("expected_chirality", "initial_theta_rad", "outline_paths"):
            if data.get(key) is not None:
                data[key] = tuple(data[key])
        return cls(**data)

    @classmethod
    def from_yaml(cls, path: str | Path) -> TrackerConfig:
        """Read a YAML file (a mapping at the top level)."""
        import yaml

        text = Path(path).read_text()
        data = yaml.safe_load(text)
        if data is not None and not isinstance(data, dict):
            raise ValueError(f"tracker config {path}: the top level must be a mapping")
        return cls.from_dict(data)
