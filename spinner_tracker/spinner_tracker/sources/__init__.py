"""Frame sources behind one interface (:class:`FrameSource`); see base.py for the contract.

``open_source(spec, fps)`` picks one from a string: an image folder, a video
file, ``genicam:PRODUCER.cti[#DEVICE]``, ``genicam:sim`` (the simulated producer
of the ``genicam`` package) or ``aravis[:DEVICE]``. Camera drivers are imported
lazily, so a missing SDK only disables its own source (SourceUnavailable).
The ROS image topic is the node's source, not this package's.
"""

from __future__ import annotations

from pathlib import Path

from spinner_tracker.sources.base import Frame, FrameSource, LatestFrameQueue, SourceStats, SourceUnavailable
from spinner_tracker.sources.files import VIDEO_SUFFIXES, ImageFolderSource, VideoFileSource
from spinner_tracker.sources.settings import CameraSettings

__all__ = ["CameraSettings", "Frame", "FrameSource", "ImageFolderSource", "LatestFrameQueue", "SourceStats",
           "SourceUnavailable", "VideoFileSource", "open_source"]


def open_source(spec: str, fps: float | None = None, settings: CameraSettings | None = None) -> FrameSource:
    """The source named by ``spec`` (not yet opened: use it as a context manager); ``settings`` for cameras."""
    if spec.startswith("genicam:"):
        from spinner_tracker.sources.genicam import GenICamSource, find_simulated_producer

        target = spec[len("genicam:"):]
        producer, _, device = target.partition("#")
        if producer == "sim":
            found = find_simulated_producer()
            if found is None:
                raise SourceUnavailable("genicam:sim: the genicam package with its simulated producer is not installed")
            producer = str(found)
        dev: int | str = int(device) if device.isdigit() else (device or 0)
        return GenICamSource(producer or None, dev)
    if spec == "aravis" or spec.startswith("aravis:"):
        from spinner_tracker.sources.aravis import AravisSource

        return AravisSource(spec.partition(":")[2] or None, settings)
    path = Path(spec)
    if path.is_dir():
        return ImageFolderSource(path, fps)
    if path.is_file():
        if path.suffix.lower() not in VIDEO_SUFFIXES:
            raise ValueError(f"source {spec!r}: not a folder and not a video file ({', '.join(VIDEO_SUFFIXES)})")
        return VideoFileSource(path, fps)
    raise ValueError(f"source {spec!r}: no such folder or file (or genicam:..., aravis:...)")
