"""The one interface every frame source implements, and the newest-frame-only queue.

A source yields :class:`Frame` objects: the mono8 image (None if the frame
arrived but could not be decoded), the frame id (consecutive unless frames were
lost: gaps are counted), the device time stamp (None if the device gives none)
and the host time stamp at arrival (``time.time()``), both in seconds.

``read(timeout_s)`` returns the next frame, or None if none arrived within the
timeout (a live camera that stopped delivering) or the source is finished
(``finished`` tells which). Iterating a source reads until it is finished.
Live sources put frames from their driver thread into a :class:`LatestFrameQueue`:
a slow consumer always gets the newest frame, and every frame overwritten before
it was read counts as dropped.
"""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from spinner_common.params import ParamSpec


class SourceUnavailable(RuntimeError):
    """The source cannot be used here (driver or SDK missing, device not found); the message says why."""


@dataclass(frozen=True)
class Frame:
    image: np.ndarray | None
    frame_id: int
    t_device_s: float | None
    t_host_s: float
    error: str | None = None
    """Why ``image`` is None (a corrupt file, a failed transfer), else None."""


@dataclass
class SourceStats:
    delivered: int = 0
    """Frames handed to the consumer."""
    dropped: int = 0
    """Frames overwritten in the newest-frame-only queue before they were read."""
    missing: int = 0
    """Frames the frame ids show never arrived from the device (sum of the gaps; not the dropped)."""
    gaps: int = 0
    """Number of places where the frame id jumped."""
    bad: int = 0
    """Frames that arrived but could not be decoded."""


class FrameSource(ABC):
    """Base class: open/close (also as a context manager), read, iterate, stats.

    A source is found by name in the entry-point group ``spinner_lab.frame_sources``
    (:mod:`spinner_tracker.sources`) and built from the text after ``NAME:`` in a source
    spec by :meth:`from_spec`; its own settings are :attr:`PARAMS` (ParamSpecs, names =
    keywords of ``from_spec``), which the tracker node declares as its parameters.
    """

    name = "source"
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = ()
    """This source's own settings, declared with their defaults and ranges."""
    live: ClassVar[bool] = False
    """True for a camera (frames arrive in real time; the node's job), False for files."""
    _ids_noted_on_arrival = False
    """True for live sources, which check frame ids as frames arrive (before the queue drops any)."""

    @classmethod
    def from_spec(cls, target: str, fps: float | None = None, **params: Any) -> FrameSource:
        """The source for ``target`` (the spec after ``NAME:``), ``fps`` for sources without time stamps
        and the source's own ``params``. Default: ``cls(target, fps, **params)``."""
        return cls(target, fps, **params)

    def __init__(self) -> None:
        self.stats = SourceStats()
        self._last_id: int | None = None
        self.finished = False

    def open(self) -> None:
        """Acquire the device or file (called by ``__enter__``); nothing to do by default."""
        return None

    def close(self) -> None:
        """Release the device or file (called by ``__exit__``); nothing to do by default."""
        return None

    def __enter__(self) -> FrameSource:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @abstractmethod
    def _next(self, timeout_s: float | None) -> Frame | None:
        """The next frame, or None (timeout, or finished: then set ``self.finished``)."""

    def read(self, timeout_s: float | None = None) -> Frame | None:
        """The next frame, or None on timeout or at the end (see ``finished``)."""
        frame = self._next(timeout_s)
        if frame is None:
            return None
        if not self._ids_noted_on_arrival:
            self._note_id(frame.frame_id)
        self.stats.delivered += 1
        if frame.image is None:
            self.stats.bad += 1
        return frame

    def _note_id(self, frame_id: int) -> None:
        """Count a gap if ``frame_id`` skips ids."""
        if self._last_id is not None and frame_id > self._last_id + 1:
            self.stats.gaps += 1
            self.stats.missing += frame_id - self._last_id - 1
        self._last_id = frame_id

    def __iter__(self) -> Iterator[Frame]:
        while True:
            frame = self.read()
            if frame is None:
                if self.finished:
                    return
                continue
            yield frame


class LatestFrameQueue:
    """A one-slot queue: ``put`` replaces an unread frame (counted as dropped); ``get`` waits."""

    def __init__(self) -> None:
        self._frame: Frame | None = None
        self._cond = threading.Condition()
        self.dropped = 0
        self.closed = False

    def put(self, frame: Frame) -> None:
        with self._cond:
            if self._frame is not None:
                self.dropped += 1
            self._frame = frame
            self._cond.notify()

    def close(self) -> None:
        """Wake a waiting ``get``: no more frames will come."""
        with self._cond:
            self.closed = True
            self._cond.notify_all()

    def get(self, timeout_s: float | None) -> Frame | None:
        """The newest unread frame, waiting up to ``timeout_s`` (None: forever); None on timeout."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        with self._cond:
            while self._frame is None and not self.closed:
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return None
                self._cond.wait(remaining)
            frame, self._frame = self._frame, None
            return frame


class ThreadedSource(FrameSource):
    """A live source whose driver thread calls :meth:`_grab` in a loop into a LatestFrameQueue."""

    live = True
    _ids_noted_on_arrival = True

    def __init__(self) -> None:
        super().__init__()
        self._queue = LatestFrameQueue()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.error: str | None = None
        """The driver thread's failure, if it stopped on one."""

    @abstractmethod
    def _grab(self) -> Frame | None:
        """Block for the next frame from the driver (None on a driver timeout)."""

    def _start_thread(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"{self.name}-grab", daemon=True)
        self._thread.start()

    def _stop_thread(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                frame = self._grab()
                if frame is not None:
                    self._note_id(frame.frame_id)
                    self._queue.put(frame)
        except Exception as exc:  # the driver failed: report it to the consumer instead of dying silently
            self.error = f"{self.name}: acquisition stopped: {type(exc).__name__}: {exc}"
            self._queue.close()

    def _next(self, timeout_s: float | None) -> Frame | None:
        frame = self._queue.get(timeout_s)
        self.stats.dropped = self._queue.dropped
        if frame is None and self._queue.closed:
            self.finished = True
        return frame
