"""The ``track`` verb: ``spinner-lab track SOURCE [--fps F] [--config cfg.yaml] --out angles.csv``.

SOURCE is an image folder (sorted file names) or a video file. The CSV is long
format, one row per spinner per frame, columns exactly
``frame, t_s, spinner, x_px, y_px, theta_rad, omega_rad_s, quality, status``
(floats in full precision, NaN as ``nan``). ``t_s`` is ``frame / F`` with
``--fps``, else the video's own time stamps, else (image folder) the frame index.
``--overlay out.mp4`` or ``--overlay folder`` draws each detected outline, id and
angle on the frames for a person to check.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import cv2
import numpy as np
from spinner_common.verbs import CliError, Verb

from spinner_tracker.config import TrackerConfig
from spinner_tracker.sources import FrameSource, SourceUnavailable, source_class
from spinner_tracker.sources.files import VIDEO_SUFFIXES
from spinner_tracker.tracker import SpinnerMeasurement, Tracker

CSV_COLUMNS = ("frame", "t_s", "spinner", "x_px", "y_px", "theta_rad", "omega_rad_s", "quality", "status")


def format_float(value: float) -> str:
    """Full double precision; NaN as ``nan``."""
    return "nan" if math.isnan(value) else repr(float(value))


def csv_row(frame_id: int, t_s: float, m: SpinnerMeasurement) -> list[str]:
    return [str(frame_id), format_float(t_s), str(m.id), format_float(m.x_px), format_float(m.y_px),
            format_float(m.theta_rad), format_float(m.omega_rad_s), format_float(m.quality), str(m.status)]


class OverlayWriter:
    """Draws outlines, ids and angles on frames; writes a video (by suffix) or PNGs into a folder."""

    def __init__(self, target: Path, fps: float):
        self.target = target
        self.fps = fps
        self.video = target.suffix.lower() in VIDEO_SUFFIXES
        self._writer: cv2.VideoWriter | None = None
        if not self.video:
            target.mkdir(parents=True, exist_ok=True)

    def write(self, image: np.ndarray | None, frame_id: int, measurements: list[SpinnerMeasurement],
              threshold_dn: float | None) -> None:
        if image is None:
            return
        canvas = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        if threshold_dn is not None:
            _, mask = cv2.threshold(image, threshold_dn, 255, cv2.THRESH_BINARY)
            contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(canvas, [c for c in contours if len(c) > 20], -1, (0, 255, 0), 1)
        for m in measurements:
            if math.isnan(m.x_px):
                continue
            centre = (round(m.x_px), round(m.y_px))
            colour = (0, 255, 0) if str(m.status) in ("OK", "REACQUIRED") else (0, 0, 255)
            if not math.isnan(m.theta_rad):  # a hand at theta (lab angle drawn on screen axes)
                tip = (round(m.x_px + 90 * math.cos(m.theta_rad)), round(m.y_px - 90 * math.sin(m.theta_rad)))
                cv2.line(canvas, centre, tip, (255, 0, 255), 2, cv2.LINE_AA)
            label = f"{m.id}: {math.degrees(m.theta_rad):.2f} deg {m.status}"
            cv2.putText(canvas, label, (centre[0] - 60, centre[1] - 80), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                        colour, 1, cv2.LINE_AA)
        if self.video:
            if self._writer is None:
                fourcc = cv2.VideoWriter.fourcc(*"mp4v")
                self._writer = cv2.VideoWriter(str(self.target), fourcc, self.fps, canvas.shape[1::-1])
                if not self._writer.isOpened():
                    raise CliError(f"--overlay {self.target}: OpenCV cannot write this video")
            self._writer.write(canvas)
        elif not cv2.imwrite(str(self.target / f"overlay_{frame_id:06d}.png"), canvas):
            raise CliError(f"--overlay {self.target}: cannot write PNG files there")

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()


def track_source(source: FrameSource, tracker: Tracker, out_csv: Path, fps: float | None,
                 overlay: OverlayWriter | None = None, progress: bool = True) -> dict[str, int]:
    """Track every frame of ``source`` into ``out_csv``; counts of frames and rows by status."""
    from tqdm import tqdm

    counts: dict[str, int] = {"frames": 0}
    total = len(getattr(source, "files", ())) or None
    with open(out_csv, "w", newline="") as fh, source:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for frame in tqdm(source, total=total, unit="frame", file=sys.stderr, disable=not progress):
            if fps is not None:
                t_s = frame.frame_id / fps
            elif frame.t_device_s is not None:
                t_s = frame.t_device_s
            else:
                t_s = float(frame.frame_id)
            measurements = tracker.process(frame.image, t_s, frame.frame_id)
            for m in measurements:
                writer.writerow(csv_row(frame.frame_id, t_s, m))
                counts[str(m.status)] = counts.get(str(m.status), 0) + 1
            counts["frames"] += 1
            if overlay is not None:
                check = tracker.last_check
                overlay.write(frame.image, frame.frame_id, measurements, check.threshold_dn if check else None)
    counts["bad_frames"] = source.stats.bad
    return counts


class TrackVerb(Verb):
    help = "track spinner angles in an image folder or a video file into a CSV"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("source", metavar="SOURCE", help="image folder (sorted file names) or video file")
        parser.add_argument("--fps", type=float, default=None,
                            help="frame rate: t_s = frame / fps (default: the video's time stamps; "
                                 "for an image folder, the frame index)")
        parser.add_argument("--config", type=Path, default=None, help="tracker configuration YAML")
        parser.add_argument("--out", type=Path, required=True, help="output CSV (long format)")
        parser.add_argument("--overlay", type=Path, default=None,
                            help="draw outlines, ids and angles into a video (.mp4, .avi) or a folder of PNGs")

    def main(self, args: argparse.Namespace) -> int:
        try:
            config = TrackerConfig.from_yaml(args.config) if args.config else TrackerConfig()
        except (OSError, ValueError) as exc:
            raise CliError(f"--config {args.config}: {exc}") from exc
        if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
            raise CliError(f"--fps must be a positive number, got {args.fps!r}")
        try:
            cls, target = source_class(args.source)
            if cls.live:
                raise CliError("track reads an image folder or a video file; live cameras are the node's job")
            source = cls.from_spec(target, args.fps)
        except (ValueError, SourceUnavailable) as exc:
            raise CliError(str(exc)) from exc
        if args.fps is None and not str(args.source).lower().endswith(VIDEO_SUFFIXES):
            print("spinner-lab track: no --fps given: t_s is the frame index", file=sys.stderr)
        if not args.out.parent.is_dir():
            raise CliError(f"--out {args.out}: folder {str(args.out.parent)!r} does not exist")
        overlay = OverlayWriter(args.overlay, args.fps or 10.0) if args.overlay else None
        tracker = Tracker(config)
        try:
            counts = track_source(source, tracker, args.out, args.fps, overlay)
        except ValueError as exc:
            raise CliError(f"{args.source}: {exc}") from exc
        finally:
            if overlay is not None:
                overlay.close()
        for warning in tracker.warnings:
            print(f"spinner-lab track: warning: {warning}", file=sys.stderr)
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()) if k not in ("frames", "bad_frames"))
        print(f"tracked {len(tracker.spinners)} spinner(s) in {counts['frames']} frame(s) "
              f"({counts['bad_frames']} unreadable): {statuses or 'no rows'} -> {args.out}")
        return 0
