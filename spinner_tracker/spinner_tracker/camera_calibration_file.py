"""The camera calibration file (YAML) that ``calibrate-camera`` writes and the tracker and ``check`` read.

Layout (``format_version`` 1)::

    kind: spinner-lab camera calibration
    format_version: 1
    created_utc: '2026-12-16T13:40:00Z'
    ok: true                         # every check passed
    camera: {source, vendor, model, serial_number, id, settings: {exposure_us, gain, frame_rate_hz, roi_px}}
    calibration: {px_per_mm, centre_px, centre_mm, rotation_rad, mirror, lamp_azimuth_rad}   # Calibration's fields
    anchors_px: [[u, v], ...]        # spinner ids 1, 2, ... in the rig description's order
    anchors_mm: [[x, y], ...]        # the rig description's positions they were matched to
    spinners: [{id, design, px_per_mm, chirality_expected, chirality_observed, edge_blur_px, ...}]
    cross_checks: {px_per_mm_from_spacing, fit_residual_px}
    checks: [{item, value, ok, why}]
    frames: 10
    picture: camera_calibration.png  # the annotated frame, next to this file
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from spinner_tracker.calibration import Calibration
from spinner_tracker.camera_calibration import CalibrationResult
from spinner_tracker.sources.settings import CameraSettings

KIND = "spinner-lab camera calibration"
FORMAT_VERSION = 1


def _plain(value: Any) -> Any:
    """YAML-safe copy: tuples to lists, numpy scalars and NaN to plain floats."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, bool | int | str) or value is None:
        return value
    return float(value)


def calibration_document(result: CalibrationResult, source: str, device_info: dict[str, Any],
                         settings: CameraSettings, frames: int, picture: str | None,
                         created: dt.datetime | None = None) -> dict[str, Any]:
    """The file's content as a mapping."""
    created = created or dt.datetime.now(dt.UTC)
    cal = result.calibration
    return _plain({
        "kind": KIND,
        "format_version": FORMAT_VERSION,
        "created_utc": created.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "ok": result.ok,
        "camera": {"source": source, **{k: v if isinstance(v, bool) else str(v) for k, v in device_info.items()},
                   "settings": {k: v for k, v in dataclasses.asdict(settings).items() if v is not None}},
        "calibration": {"px_per_mm": cal.px_per_mm, "centre_px": cal.centre_px, "centre_mm": cal.centre_mm,
                        "rotation_rad": cal.rotation_rad, "mirror": cal.mirror,
                        "lamp_azimuth_rad": cal.lamp_azimuth_rad},
        "anchors_px": [s.anchor_px for s in result.spinners],
        "anchors_mm": [s.anchor_mm for s in result.spinners],
        "spinners": [dataclasses.asdict(s) for s in result.spinners],
        "cross_checks": {"px_per_mm_from_spacing": result.px_per_mm_spacing,
                         "fit_residual_px": result.fit_residual_px},
        "checks": [dataclasses.asdict(c) for c in result.checks],
        "frames": frames,
        "picture": picture,
    })


def write_calibration_file(path: Path, document: dict[str, Any]) -> None:
    """Write ``document`` (see :func:`calibration_document`) atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(f"# {KIND} (spinner-lab calibrate-camera)\n" + yaml.safe_dump(document, sort_keys=False))
    tmp.replace(path)


@dataclass(frozen=True)
class CameraCalibrationFile:
    """What the tracker and the checks need from a calibration file."""

    path: Path
    calibration: Calibration
    anchors_px: tuple[tuple[float, float], ...]
    anchors_mm: tuple[tuple[float, float], ...]
    camera: dict[str, Any]
    created_utc: dt.datetime
    ok: bool
    failed: tuple[str, ...]
    """Items of the checks that failed when it was made."""

    def age_s(self, now: dt.datetime | None = None) -> float:
        return ((now or dt.datetime.now(dt.UTC)) - self.created_utc).total_seconds()


def read_calibration_file(path: str | Path) -> CameraCalibrationFile:
    """Read and validate a calibration file; ValueError naming the file and the problem."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"camera calibration {path}: cannot read it ({exc})") from exc
    if not isinstance(data, dict) or data.get("kind") != KIND:
        raise ValueError(f"camera calibration {path}: not a '{KIND}' file")
    if data.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"camera calibration {path}: format_version {data.get('format_version')!r}, "
                         f"this software reads {FORMAT_VERSION}")
    try:
        calibration = Calibration.from_dict(data["calibration"])
        anchors_px = tuple((float(u), float(v)) for u, v in data["anchors_px"])
        anchors_mm = tuple((float(x), float(y)) for x, y in data["anchors_mm"])
        created = dt.datetime.strptime(data["created_utc"], "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=dt.UTC)
        camera = dict(data["camera"])
        failed = tuple(str(c["item"]) for c in data.get("checks") or [] if not c["ok"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"camera calibration {path}: malformed ({type(exc).__name__}: {exc})") from exc
    if len(anchors_px) != len(anchors_mm) or not all(math.isfinite(c) for p in anchors_px for c in p):
        raise ValueError(f"camera calibration {path}: anchors_px and anchors_mm must be finite pairs, one per spinner")
    return CameraCalibrationFile(path, calibration, anchors_px, anchors_mm, camera, created, bool(data.get("ok")),
                                 failed)
