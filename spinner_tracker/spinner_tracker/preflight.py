"""The camera's preflight items, without moving anything (ROS-free).

The camera opens (and says what it is, real or emulated), frames arrive at the set rate,
focus and exposure are fit to track (the limits of ``calibrate-camera``), the spinners
sit where the calibration saw them, and the camera calibration file exists, was made on
this camera (serial number, id, ROI) with every check passed, and is recent enough.
:func:`camera_preflight` gives the rows; :func:`checks` is the entry point that
``spinner-lab check`` and a hardware run call (group ``spinner_lab.checks``).
"""

from __future__ import annotations

import datetime as dt
import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from spinner_common.checks import CheckOptions, CheckResult
from spinner_common.params import ConfigError

from spinner_tracker.camera_calibration import (
    CalibrationLimits,
    SpinnerView,
    describe_exposure,
    exposure_problems,
    find_spinner_blobs,
    focus_problem,
    measure_view,
)
from spinner_tracker.camera_calibration_file import CameraCalibrationFile, read_calibration_file
from spinner_tracker.node_params import PARAMS
from spinner_tracker.sources import FrameSource, SourceUnavailable, open_source, source_class
from spinner_tracker.sources.base import Frame

CAMERA_ITEMS = ("camera opens", "camera frame rate", "camera focus and exposure", "spinners at their anchors",
                "camera calibration file", "camera calibration fits this camera", "camera calibration age")
FRAME_RATE_TOLERANCE = 0.02
"""Relative difference between the measured and the set frame rate that still passes."""
MAX_ANCHOR_SHIFT_MM = 0.5
"""A spinner farther than this from its calibrated anchor means the camera (or the rig) moved."""


def measured_frame_rate_hz(frames: list[Frame]) -> float:
    """The camera's frame rate from frame ids and time stamps (device clock if any), the first frame (the
    stream's start) left out: immune to frames the consumer dropped (the ids count them) and to arrival
    jitter (a median)."""
    frames = frames[1:]
    if len(frames) < 3:
        return math.nan
    t = np.array([f.t_device_s if f.t_device_s is not None else f.t_host_s for f in frames])
    ids = np.array([f.frame_id for f in frames], dtype=np.float64)
    steps = np.diff(ids)
    keep = steps > 0
    if not keep.any():
        return math.nan
    return float(1.0 / np.median(np.diff(t)[keep] / steps[keep]))


def _grab(source: FrameSource, sample_s: float, frame_rate_hz: float | None) -> list[Frame]:
    timeout = 2.0 / frame_rate_hz + 1.0 if frame_rate_hz else 5.0
    frames: list[Frame] = []
    deadline = time.monotonic() + sample_s
    while (time.monotonic() < deadline or len(frames) < 8) and len(frames) < 600:
        frame = source.read(timeout)
        if frame is None:
            break
        if frame.image is not None:
            frames.append(frame)
    return frames


def _views(frames: list[Frame], n: int) -> list[list[SpinnerView]]:
    """Each spinner's views in the frames that show all ``n``, ordered by the first such frame's blobs."""
    tracks: list[list[SpinnerView]] = [[] for _ in range(n)]
    reference: list[tuple[float, float]] | None = None
    for frame in frames[-3:]:
        blobs = find_spinner_blobs(frame.image, n)
        if len(blobs) < n:
            continue
        reference = reference or [(b.u_px, b.v_px) for b in blobs]
        for i, r in enumerate(reference):
            blob = min(blobs, key=lambda b, r=r: math.dist(r, (b.u_px, b.v_px)))
            view = measure_view(frame.image, blob)
            if view is not None:
                tracks[i].append(view)
    return tracks


def _mean_view(views: list[SpinnerView]) -> SpinnerView:
    return SpinnerView(*(float(np.mean([getattr(v, name) for v in views])) for name in vars(views[0])))


def camera_preflight(source_spec: str, source_params: Mapping[str, Any], frame_rate_hz: float | None,
                     n_spinners: int, calibration_file: str | None, max_age_days: float | None,
                     sample_s: float = 2.0, limits: CalibrationLimits | None = None,
                     now: dt.datetime | None = None) -> list[CheckResult]:
    """Every camera item (:data:`CAMERA_ITEMS`) as a row; an item that cannot be checked FAILs saying why."""
    limits = limits or CalibrationLimits()
    rows: list[CheckResult] = []
    calibration, calibration_row = _calibration(calibration_file)
    try:
        source = open_source(source_spec, frame_rate_hz, **source_params)
        with source:
            info = dict(getattr(source, "device_info", {}) or {})
            frames = _grab(source, sample_s, frame_rate_hz)
            applied = getattr(source, "applied", None)
    except (ValueError, SourceUnavailable, OSError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return [CheckResult(CAMERA_ITEMS[0], source_spec, False, why),
                *[CheckResult(i, "-", False, "not checked: the camera did not open") for i in CAMERA_ITEMS[1:4]],
                calibration_row, *_calibration_rows(calibration, None, None, max_age_days, now)]
    simulated = bool(info.get("simulated", not source.live))
    what = " ".join(str(info[k]) for k in ("vendor", "model") if info.get(k)) or source_spec
    serial = f" s/n {info['serial_number']}" if info.get("serial_number") else ""
    device = {"role": "camera", "source": source_spec, **info, "simulated": simulated}
    rows.append(CheckResult(CAMERA_ITEMS[0], f"{what}{serial} ({'emulated' if simulated else 'hardware'})", True,
                         device=device))
    if not frames:
        why = f"no frame arrived{': ' + source.error if getattr(source, 'error', None) else ''}"
        rows += [CheckResult(i, "-", False, why) for i in CAMERA_ITEMS[1:4]]
        return [*rows, calibration_row, *_calibration_rows(calibration, info, applied, max_age_days, now)]
    rows.append(_rate_row(frames, frame_rate_hz, source))
    tracks = _views(frames, n_spinners)
    found = sum(bool(t) for t in tracks)
    if found < n_spinners:
        why = f"found {found} of the {n_spinners} spinner(s) of the run description"
        rows += [CheckResult(CAMERA_ITEMS[2], "-", False, why), CheckResult(CAMERA_ITEMS[3], "-", False, why)]
    else:
        views = [_mean_view(t) for t in tracks]
        rows.append(_focus_exposure_row(views, limits))
        rows.append(_anchor_row(views, calibration))
    return [*rows, calibration_row, *_calibration_rows(calibration, info, applied, max_age_days, now)]


def _rate_row(frames: list[Frame], frame_rate_hz: float | None, source: FrameSource) -> CheckResult:
    rate = measured_frame_rate_hz(frames)
    lost = f", {source.stats.missing} missing" if source.stats.missing else ""
    if frame_rate_hz is None:
        return CheckResult(CAMERA_ITEMS[1], f"{rate:.3f} Hz{lost}", math.isfinite(rate), "no frame rate set")
    ok = math.isfinite(rate) and abs(rate / frame_rate_hz - 1.0) <= FRAME_RATE_TOLERANCE
    return CheckResult(CAMERA_ITEMS[1], f"{rate:.3f} Hz (set {frame_rate_hz:g} Hz){lost}", ok,
                    "" if ok else f"more than {100 * FRAME_RATE_TOLERANCE:g} % off: exposure longer than the frame "
                    "period, bandwidth, or a trigger setting?")


def _focus_exposure_row(views: list[SpinnerView], limits: CalibrationLimits) -> CheckResult:
    why = []
    for i, view in enumerate(views, start=1):
        problem = focus_problem(view.edge_blur_px, limits)
        why += [f"spinner {i}: {p}" for p in ([problem] if problem else []) + exposure_problems(view, limits)]
    value = "; ".join(f"{i}: blur {v.edge_blur_px:.2f} px, {describe_exposure(v)}" for i, v in enumerate(views, 1))
    return CheckResult(CAMERA_ITEMS[2], value, not why, "; ".join(why))


def _anchor_row(views: list[SpinnerView], calibration: CameraCalibrationFile | None) -> CheckResult:
    if calibration is None:
        return CheckResult(CAMERA_ITEMS[3], "-", False, "not checked: no usable camera calibration file")
    if len(calibration.anchors_px) != len(views):
        return CheckResult(CAMERA_ITEMS[3], "-", False, f"the calibration holds {len(calibration.anchors_px)} "
                        f"spinner(s), the run {len(views)}")
    scale = calibration.calibration.px_per_mm
    shifts = [min(math.dist((v.u_px, v.v_px), a) for v in views) / scale for a in calibration.anchors_px]
    ok = max(shifts) <= MAX_ANCHOR_SHIFT_MM
    return CheckResult(CAMERA_ITEMS[3], "largest shift " + f"{max(shifts):.2f} mm", ok,
                    "" if ok else f"above {MAX_ANCHOR_SHIFT_MM} mm: the camera or the spinners moved since the "
                    "calibration: recalibrate (spinner-lab calibrate-camera)")


def _calibration(path: str | None) -> tuple[CameraCalibrationFile | None, CheckResult]:
    if not path:
        return None, CheckResult(CAMERA_ITEMS[4], "-", False, "none given (tracker.calibration_file): run "
                              "spinner-lab calibrate-camera")
    try:
        calibration = read_calibration_file(path)
    except ValueError as exc:
        return None, CheckResult(CAMERA_ITEMS[4], str(path), False, str(exc))
    if not calibration.ok:
        return None, CheckResult(CAMERA_ITEMS[4], str(path), False,
                              f"made with failed checks ({', '.join(calibration.failed)}): recalibrate")
    return calibration, CheckResult(CAMERA_ITEMS[4], str(path), True)


def _calibration_rows(calibration: CameraCalibrationFile | None, info: Mapping[str, Any] | None, applied: Any,
                      max_age_days: float | None, now: dt.datetime | None) -> list[CheckResult]:
    items = CAMERA_ITEMS[5:]
    if calibration is None:
        return [CheckResult(i, "-", False, "not checked: no usable camera calibration file") for i in items]
    made_on = calibration.camera
    label = " ".join(str(made_on.get(k, "")) for k in ("vendor", "model", "serial_number") if made_on.get(k))
    if info is None:
        fits = CheckResult(items[0], label or "-", False, "not checked: the camera did not open")
    else:
        why = [f"{key} {made_on.get(key)!r} there, {info.get(key)!r} here" for key in ("serial_number", "id")
               if key in info and str(made_on.get(key)) != str(info[key])]
        roi_then = (made_on.get("settings") or {}).get("roi_px")
        roi_now = getattr(applied, "roi_px", None)
        if roi_then is not None and roi_now is not None and tuple(roi_then) != tuple(roi_now):
            why.append(f"ROI {list(roi_then)} there, {list(roi_now)} here (the image geometry changed)")
        fits = CheckResult(items[0], label or "-", not why, "; ".join(why) + ("; recalibrate" if why else ""))
    age_days = calibration.age_s(now) / 86400.0
    limit = f" (limit {max_age_days:g})" if max_age_days is not None else ""
    young = max_age_days is None or age_days <= max_age_days
    age = CheckResult(items[1], f"{age_days:.1f} days{limit}", young, "" if young else "too old: recalibrate")
    return [fits, age]


def checks(run: Mapping[str, Any], options: CheckOptions) -> list[CheckResult]:
    """The camera's items for run description ``run`` (entry point of ``spinner_lab.checks``).

    ``options``: spinner_common.checks.CheckOptions (``max_age_days``). In simulation the
    renderer is the camera (one row); a hardware run's tracker section names the camera
    (``source`` and its own parameters) and the calibration file.
    """
    from spinner_tracker.run_section import tracker_parameters

    if run.get("mode", "sim") == "sim":
        return [CheckResult("camera", "spinner_sim renders the frames (simulation)", True)]
    try:
        params = tracker_parameters(run)
    except ConfigError as exc:
        return [CheckResult("camera settings", "-", False, "; ".join(exc.problems))]
    spec = params.get("source", "")
    if not spec:
        return [CheckResult(CAMERA_ITEMS[0], "camera/image_raw topic", True,
                            "not checked here: an external ROS camera driver publishes the frames")]
    own = {p.name: params[p.name] for p in source_class(spec)[0].PARAMS if p.name in params}
    frame_rate_hz = params.get("frame_rate_hz", next(p.default for p in PARAMS if p.name == "frame_rate_hz"))
    return camera_preflight(spec, own, frame_rate_hz, len(run.get("spinners") or []),
                            params.get("calibration_file") or None, options.max_age_days)
