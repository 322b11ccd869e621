"""Frame sources behind one interface (:class:`FrameSource`); see base.py for the contract.

Sources are found by name in the entry-point group :data:`SOURCE_GROUP`. A spec string
``NAME:TARGET`` (or a bare ``NAME``) picks the source registered as NAME and hands it
TARGET; any other spec is a path: an image folder (``folder``) or a video file (``video``).
This package registers ``folder``, ``video``, ``genicam`` (``genicam:PRODUCER.cti[#DEVICE]``,
``genicam:sim``: the simulated producer of the ``genicam`` package) and ``aravis``
(``aravis[:DEVICE]``); a new camera is one module with a FrameSource subclass and one
entry point. Camera drivers are imported lazily, so a missing SDK only disables its own
source (SourceUnavailable). The ROS image topic is the node's source, not this package's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from spinner_common.registry import load_plugin, plugin_names

from spinner_tracker.sources.base import Frame, FrameSource, LatestFrameQueue, SourceStats, SourceUnavailable
from spinner_tracker.sources.files import VIDEO_SUFFIXES, ImageFolderSource, VideoFileSource

SOURCE_GROUP = "spinner_lab.frame_sources"

__all__ = ["SOURCE_GROUP", "Frame", "FrameSource", "ImageFolderSource", "LatestFrameQueue", "SourceStats",
           "SourceUnavailable", "VideoFileSource", "open_source", "source_class", "source_names"]


def source_names() -> tuple[str, ...]:
    """Names of the registered frame sources."""
    return plugin_names(SOURCE_GROUP)


def _load(name: str) -> type[FrameSource]:
    cls = load_plugin(SOURCE_GROUP, name, "frame source")
    if not (isinstance(cls, type) and issubclass(cls, FrameSource)):
        raise ValueError(f"frame source {name!r} is registered as {cls!r}, which is not a FrameSource")
    return cls


def source_class(spec: str) -> tuple[type[FrameSource], str]:
    """(the source class ``spec`` names, the target to hand it); ValueError if it names none."""
    name, _, target = spec.partition(":")
    if name in source_names():
        return _load(name), target
    path = Path(spec)
    if path.is_dir():
        return _load("folder"), spec
    if path.is_file():
        if path.suffix.lower() not in VIDEO_SUFFIXES:
            raise ValueError(f"source {spec!r}: not a folder and not a video file ({', '.join(VIDEO_SUFFIXES)})")
        return _load("video"), spec
    raise ValueError(f"source {spec!r}: no such folder or file, and no registered source "
                     f"({', '.join(f'{n}:...' for n in source_names())})")


def open_source(spec: str, fps: float | None = None, **params: Any) -> FrameSource:
    """The source named by ``spec`` with its own ``params`` (not yet opened: use it as a context manager)."""
    cls, target = source_class(spec)
    return cls.from_spec(target, fps, **params)
