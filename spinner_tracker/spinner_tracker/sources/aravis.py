"""Live GenICam cameras through Aravis (GObject introspection, Debian's gir1.2-aravis-0.8).

Optional: ``gi`` and the Aravis typelib are imported only when the source is
opened; without them this source alone is unavailable, with a clear message.
Aravis's fake camera (``arv-fake-gv-camera-0.8``) can stand in for a device.
"""

from __future__ import annotations

import time

import numpy as np
from spinner_common.params import ParamSpec

from spinner_tracker.sources.base import Frame, SourceUnavailable, ThreadedSource


class AravisSource(ThreadedSource):
    """Streams mono8 frames from the Aravis camera ``device`` (None: the first one)."""

    name = "aravis"
    PARAMS = (
        ParamSpec("buffers", 8, "stream buffers queued to the camera", 1, 1000),
        ParamSpec("pop_timeout_s", 1.0, "longest wait for one buffer, s", 0.01, 60.0),
    )

    @classmethod
    def from_spec(cls, target: str, fps: float | None = None, **params) -> AravisSource:
        """``DEVICE`` (an Aravis camera id), or empty for the first camera."""
        return cls(target or None, **params)

    def __init__(self, device: str | None = None, buffers: int = 8, pop_timeout_s: float = 1.0):
        super().__init__()
        self.device = device
        self.buffers = buffers
        self.pop_timeout_s = pop_timeout_s
        self._camera = None
        self._stream = None
        self._aravis = None

    def open(self) -> None:
        try:
            import gi

            gi.require_version("Aravis", "0.8")
            from gi.repository import Aravis
        except (ImportError, ValueError) as exc:
            raise SourceUnavailable(f"aravis: Aravis is not available ({exc}); install python3-gi and "
                                    "gir1.2-aravis-0.8, or use the genicam source") from exc
        try:
            camera = Aravis.Camera.new(self.device)
            camera.set_pixel_format(Aravis.PIXEL_FORMAT_MONO_8)
            stream = camera.create_stream(None, None)
            payload = camera.get_payload()
            for _ in range(self.buffers):
                stream.push_buffer(Aravis.Buffer.new_allocate(payload))
            camera.start_acquisition()
        except Exception as exc:
            raise SourceUnavailable(f"aravis: cannot open camera {self.device!r}: {exc}") from exc
        self._aravis, self._camera, self._stream = Aravis, camera, stream
        self._start_thread()

    def _grab(self) -> Frame | None:
        assert self._stream is not None and self._aravis is not None
        buffer = self._stream.timeout_pop_buffer(int(self.pop_timeout_s * 1e6))
        if buffer is None:
            return None
        try:
            if buffer.get_status() != self._aravis.BufferStatus.SUCCESS:
                return None
            t_host = time.time()
            width, height = buffer.get_image_width(), buffer.get_image_height()
            image = np.frombuffer(buffer.get_image_data(), dtype=np.uint8)[: width * height]
            image = image.reshape(height, width).copy()
            t_device = buffer.get_timestamp() * 1e-9 or None
            return Frame(image, int(buffer.get_frame_id()), t_device, t_host)
        finally:
            self._stream.push_buffer(buffer)

    def close(self) -> None:
        self._stop_thread()
        if self._camera is not None:
            self._camera.stop_acquisition()
            self._camera = None
            self._stream = None
        self._queue.close()
