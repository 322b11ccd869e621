"""``spinner-lab calibrate-camera``: the camera calibration file from live frames of the spinners on the bath.

Opens the camera (``--source``, any frame source: ``aravis[:DEVICE]``,
``genicam:PRODUCER.cti[#DEVICE]``, or an image folder / video of the bath),
applies the acquisition settings, grabs ``--frames`` frames and measures each
spinner the rig description lists (``--spinner DESIGN,CHIRALITY,X_MM,Y_MM``, in
id order): px/mm from its CAD outline's area, its anchor, the chirality it shows,
focus and exposure (spinner_tracker.camera_calibration). Writes the calibration
file (YAML, spinner_tracker.camera_calibration_file) and the annotated picture
beside it, prints the checks as a table, and as the last line the file's path.
Exit status 0 if every check passed, 1 if one failed (the file is still written,
with ``ok: false``, so that the picture shows what is wrong), 2 on bad input.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import cv2
from spinner_common.session_hooks import session_written
from spinner_common.verbs import CliError, Verb
from spinner_sim.outlines import DESIGNS, load_outline
from spinner_tracker.camera_calibration import CalibrationLimits, SpinnerSpec, calibrate
from spinner_tracker.camera_calibration_file import calibration_document, write_calibration_file
from spinner_tracker.camera_calibration_picture import draw_calibration
from spinner_tracker.sources import SourceUnavailable, open_source, source_class
from spinner_tracker.sources.settings import CameraSettings


def parse_spinner(text: str) -> SpinnerSpec:
    """``DESIGN,CHIRALITY,X_MM,Y_MM`` -> SpinnerSpec with the design's CAD outline."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 4:
        raise CliError(f"--spinner {text!r}: expected DESIGN,CHIRALITY,X_MM,Y_MM (e.g. main,+1,-14,0)")
    design, chirality, x, y = parts
    if design not in DESIGNS:
        raise CliError(f"--spinner {text!r}: unknown design {design!r}; known: {', '.join(DESIGNS)}")
    try:
        sign, xy = int(chirality), (float(x), float(y))
    except ValueError as exc:
        raise CliError(f"--spinner {text!r}: {exc}") from exc
    if sign not in (1, -1) or not all(math.isfinite(c) for c in xy):
        raise CliError(f"--spinner {text!r}: chirality must be +1 or -1 and the position finite")
    return SpinnerSpec(design, sign, xy, load_outline(design, 1))


def parse_roi(text: str) -> tuple[int, int, int, int]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError as exc:
        raise CliError(f"--roi {text!r}: expected X,Y,WIDTH,HEIGHT in pixels") from exc
    if len(values) != 4:
        raise CliError(f"--roi {text!r}: expected X,Y,WIDTH,HEIGHT in pixels")
    x, y, width, height = values
    return x, y, width, height


def camera_params(spec: str, settings: CameraSettings) -> dict[str, object]:
    """The source parameters that carry ``settings`` (for a source that declares them; files take none)."""
    cls, _ = source_class(spec)
    declared = {p.name for p in cls.PARAMS}
    given = {"exposure_us": settings.exposure_us, "gain": settings.gain, "roi_px": settings.roi_px}
    unknown = [k for k, v in given.items() if v is not None and k not in declared]
    if unknown:
        raise ValueError(f"source {spec!r} does not take {', '.join(unknown)}")
    return {k: v for k, v in given.items() if v is not None}


class CalibrateCameraVerb(Verb):
    help = "measure px/mm, the anchors, focus and exposure from live frames; write the camera calibration file"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--source", required=True,
                            help="camera: aravis[:DEVICE], genicam:PRODUCER.cti[#DEVICE]; or a folder/video of frames")
        parser.add_argument("--spinner", action="append", default=[], metavar="DESIGN,CHIRALITY,X_MM,Y_MM",
                            help="a spinner on the bath as the rig description lists it (repeat, in id order)")
        parser.add_argument("--exposure-us", type=float, default=None, help="exposure time, us")
        parser.add_argument("--gain", type=float, default=None, help="gain (the camera's Gain unit)")
        parser.add_argument("--frame-rate-hz", type=float, default=None, help="acquisition frame rate, Hz")
        parser.add_argument("--roi", type=parse_roi, default=None, metavar="X,Y,WIDTH,HEIGHT", help="sensor ROI, px")
        parser.add_argument("--frames", type=int, default=10, help="frames to average (default 10)")
        parser.add_argument("--timeout-s", type=float, default=10.0, help="longest wait for one frame, s")
        parser.add_argument("--max-edge-blur-px", type=float, default=CalibrationLimits.max_edge_blur_px,
                            help="focus limit: edge blur (Gaussian sigma) in px")
        parser.add_argument("--out", type=Path, default=Path("camera_calibration.yaml"),
                            help="calibration file (the picture goes beside it, same name, .png)")

    def main(self, args: argparse.Namespace) -> int:
        spinners = [parse_spinner(s) for s in args.spinner]
        if not spinners:
            raise CliError("give each spinner on the bath with --spinner DESIGN,CHIRALITY,X_MM,Y_MM")
        if args.frames < 1:
            raise CliError(f"--frames must be >= 1, got {args.frames}")
        if not (math.isfinite(args.timeout_s) and args.timeout_s > 0):
            raise CliError(f"--timeout-s must be a positive number, got {args.timeout_s!r}")
        if not args.out.parent.is_dir():
            raise CliError(f"--out {args.out}: folder {str(args.out.parent)!r} does not exist")
        try:
            settings = CameraSettings(args.exposure_us, args.gain, args.frame_rate_hz, args.roi)
            limits = CalibrationLimits(max_edge_blur_px=args.max_edge_blur_px)
            source = open_source(args.source, args.frame_rate_hz, **camera_params(args.source, settings))
        except (ValueError, SourceUnavailable) as exc:
            raise CliError(str(exc)) from exc
        frames = []
        try:
            with source:
                deadline = time.monotonic() + args.timeout_s * args.frames
                while len(frames) < args.frames and time.monotonic() < deadline and not source.finished:
                    frame = source.read(args.timeout_s)
                    if frame is not None and frame.image is not None:
                        frames.append(frame.image)
        except (ValueError, SourceUnavailable) as exc:
            raise CliError(f"{args.source}: {exc}") from exc
        if not frames:
            raise CliError(f"{args.source}: no frame arrived within {args.timeout_s} s "
                           f"{getattr(source, 'error', None) or ''}".rstrip())
        try:
            result = calibrate(frames, spinners, limits)
        except ValueError as exc:
            raise CliError(str(exc)) from exc
        picture = args.out.with_suffix(".png")
        if not cv2.imwrite(str(picture), draw_calibration(result, spinners)):
            raise CliError(f"cannot write the picture {picture}")
        device = getattr(source, "device_info", None) or {}
        applied = getattr(source, "applied", None) or settings
        write_calibration_file(args.out, calibration_document(result, args.source, device, applied, len(frames),
                                                              picture.name))
        session_written(args.out)  # the lab notebook's row
        width = max(len(c.item) for c in result.checks)
        for c in result.checks:
            print(f"{c.item:<{width}}  {'OK  ' if c.ok else 'FAIL'}  {c.value}{'  ' + c.why if c.why else ''}")
        print(args.out)
        return 0 if result.ok else 1
