"""Finite sources: a folder of images (sorted by file name) and a video file (OpenCV).

Time stamps: with ``fps`` given, ``t_device_s = frame_id / fps``; otherwise a
video's own position (CAP_PROP_POS_MSEC) and, for an image folder, None.
A file that cannot be decoded yields a Frame with ``image`` None and ``error`` set.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import cv2

from spinner_tracker.sources.base import Frame, FrameSource

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg", ".pgm", ".pnm")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".mjpg", ".mjpeg", ".webm")


def _check_fps(fps: float | None) -> float | None:
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    return fps


class ImageFolderSource(FrameSource):
    """Every image file of ``folder`` (suffixes IMAGE_SUFFIXES), in sorted name order, as mono8."""

    name = "folder"

    def __init__(self, folder: str | Path, fps: float | None = None):
        super().__init__()
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise ValueError(f"image folder {str(self.folder)!r} does not exist or is not a folder")
        self.fps = _check_fps(fps)
        self.files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise ValueError(f"image folder {str(self.folder)!r} holds no image ({', '.join(IMAGE_SUFFIXES)})")
        self._index = 0

    def _next(self, timeout_s: float | None) -> Frame | None:
        if self._index >= len(self.files):
            self.finished = True
            return None
        i, path = self._index, self.files[self._index]
        self._index += 1
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        t_device = i / self.fps if self.fps else None
        if image is None:
            return Frame(None, i, t_device, time.time(), f"could not decode {path.name}")
        return Frame(image, i, t_device, time.time())


class VideoFileSource(FrameSource):
    """The frames of a video file read with OpenCV, converted to mono8."""

    name = "video"

    def __init__(self, path: str | Path, fps: float | None = None):
        super().__init__()
        self.path = Path(path)
        if not self.path.is_file():
            raise ValueError(f"video file {str(self.path)!r} does not exist")
        self.fps = _check_fps(fps)
        self._capture: cv2.VideoCapture | None = None
        self._index = 0

    def open(self) -> None:
        self._capture = cv2.VideoCapture(str(self.path))
        if not self._capture.isOpened():
            self._capture = None
            raise ValueError(f"video file {str(self.path)!r}: OpenCV cannot open it")

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None

    def _next(self, timeout_s: float | None) -> Frame | None:
        if self._capture is None:
            self.open()
        assert self._capture is not None
        ok, image = self._capture.read()
        if not ok:
            self.finished = True
            return None
        i = self._index
        self._index += 1
        t_device = i / self.fps if self.fps else self._capture.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        return Frame(image, i, t_device, time.time())
