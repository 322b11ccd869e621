"""Live GenICam cameras (GigE Vision, USB3 Vision) through Aravis 0.8 (GObject introspection).

Needs Debian's ``libaravis-0.8-0``, ``gir1.2-aravis-0.8`` and ``python3-gi`` (``make
camera-setup`` installs them and links ``gi`` into the venv); they are imported only
when the source is opened, so without them this source alone is unavailable, with
the command that installs them.

``device`` is what Aravis matches: a device id (``Vendor-Model-Serial``, as
``arv-tool-0.8`` lists them), a serial number, a user id, a MAC or an IP address;
None opens the first camera found. :class:`CameraSettings` (exposure, gain, frame
rate, ROI) are applied before streaming; out-of-range values are refused before
acquisition starts, and what the camera actually applied is in ``applied``.
GigE Vision 1.x frame ids are 16 bits and wrap (65535 -> 1): they are unwrapped
into a count that only grows, so gaps stay countable across the wrap.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from spinner_common.params import ParamSpec

from spinner_tracker.sources.base import Frame, SourceUnavailable, ThreadedSource
from spinner_tracker.sources.settings import CameraSettings

APT_PACKAGES = "libaravis-0.8-0 gir1.2-aravis-0.8 python3-gi"
INSTALL_HINT = f"install with `make camera-setup` (as root: apt-get install -y {APT_PACKAGES})"
FAKE_CAMERA = ("Aravis", "Fake")
"""Vendor and model Aravis's own fake camera reports (arv-fake-gv-camera-0.8, ArvGvFakeCamera)."""
GV_FRAME_ID_WRAP = 65535
"""GigE Vision 1.x block ids run 1..65535 (0 is invalid), then start again at 1."""


def unwrap_frame_id(raw_id: int, last_raw_id: int | None, offset: int) -> tuple[int, int]:
    """(unwrapped id, new offset) of a 16-bit id after ``last_raw_id``: a drop by more than half the range wraps."""
    if last_raw_id is not None and raw_id < last_raw_id and last_raw_id - raw_id > GV_FRAME_ID_WRAP // 2:
        offset += GV_FRAME_ID_WRAP
    return raw_id + offset, offset


def import_aravis() -> Any:
    """The ``Aravis`` 0.8 GI module, or SourceUnavailable saying what to install."""
    try:
        import gi

        gi.require_version("Aravis", "0.8")
        from gi.repository import Aravis
    except (ImportError, ValueError) as exc:
        raise SourceUnavailable(f"aravis: Aravis is not available ({exc}); {INSTALL_HINT}") from exc
    return Aravis


def list_devices() -> list[str]:
    """Ids of the cameras Aravis finds now (all transports)."""
    aravis = import_aravis()
    aravis.update_device_list()
    return [aravis.get_device_id(i) for i in range(aravis.get_n_devices())]


class AravisSource(ThreadedSource):
    """Streams mono8 frames from the Aravis camera ``device`` (None: the first one) with ``settings``."""

    name = "aravis"
    PARAMS = (
        ParamSpec("exposure_us", 0.0, "camera exposure time, us (auto exposure off); 0: the camera's own", 0.0, 1e7),
        ParamSpec("gain", -1.0, "camera gain in its Gain unit (dB on SFNC cameras; auto gain off); < 0: the "
                  "camera's own", -1.0, 1000.0),
        ParamSpec("roi_px", [0, 0, 0, 0], "camera sensor ROI [x, y, width, height], px; width 0: the camera's own",
                  0, 100000),
        ParamSpec("buffers", 8, "stream buffers queued to the camera", 1, 1000),
        ParamSpec("pop_timeout_s", 1.0, "longest wait for one buffer, s", 0.01, 60.0),
    )

    @classmethod
    def from_spec(cls, target: str, fps: float | None = None, exposure_us: float = 0.0, gain: float = -1.0,
                  roi_px: tuple[int, ...] | list[int] = (0, 0, 0, 0), **params: Any) -> AravisSource:
        """``DEVICE`` (an Aravis camera id, serial number or IP address), or empty for the first camera;
        ``fps`` becomes the camera's acquisition frame rate."""
        roi = tuple(int(v) for v in roi_px)
        if len(roi) != 4:
            raise ValueError(f"roi_px must be [x, y, width, height], got {list(roi_px)}")
        settings = CameraSettings(exposure_us=exposure_us or None, gain=gain if gain >= 0 else None,
                                  frame_rate_hz=fps, roi_px=roi if roi[2] else None)
        return cls(target or None, settings, **params)

    def __init__(self, device: str | None = None, settings: CameraSettings | None = None, buffers: int = 8,
                 pop_timeout_s: float = 1.0):
        super().__init__()
        self.device = device or None
        self.settings = settings or CameraSettings()
        self.buffers = buffers
        self.pop_timeout_s = pop_timeout_s
        self.device_info: dict[str, Any] = {}
        """vendor, model, serial_number and id of the opened camera; simulated: it is Aravis's fake camera."""
        self.applied = CameraSettings()
        """The settings the camera reports after they were applied (all four fields)."""
        self._camera = None
        self._stream = None
        self._aravis = None
        self._last_raw_id: int | None = None
        self._id_offset = 0

    def open(self) -> None:
        aravis = import_aravis()
        try:
            camera = aravis.Camera.new(self.device)
        except Exception as exc:  # GLib.Error: no such device, or it does not answer
            found = ", ".join(list_devices()) or "none"
            raise SourceUnavailable(f"aravis: cannot open camera {self.device or '(first found)'!r}: "
                                    f"{getattr(exc, 'message', exc)} (cameras found: {found})") from exc
        try:
            camera.set_pixel_format(aravis.PIXEL_FORMAT_MONO_8)
            self._apply(aravis, camera)
            vendor, model = camera.get_vendor_name(), camera.get_model_name()
            self.device_info = {"vendor": vendor, "model": model, "serial_number": camera.get_device_serial_number(),
                                "id": camera.get_device_id(), "simulated": (vendor, model) == FAKE_CAMERA}
            stream = camera.create_stream(None, None)
            payload = camera.get_payload()
            for _ in range(self.buffers):
                stream.push_buffer(aravis.Buffer.new_allocate(payload))
            camera.start_acquisition()
        except ValueError:
            raise
        except Exception as exc:
            raise SourceUnavailable(f"aravis: camera {self.device!r}: {getattr(exc, 'message', exc)}") from exc
        self._aravis, self._camera, self._stream = aravis, camera, stream
        self._last_raw_id, self._id_offset = None, 0
        self._start_thread()

    def _apply(self, aravis: Any, camera: Any) -> None:
        """Check each requested setting against the camera's bounds, apply it and read back what it took."""
        s = self.settings
        if s.roi_px is not None:
            x, y, w, h = s.roi_px
            sensor_w, sensor_h = camera.get_sensor_size()
            if x + w > sensor_w or y + h > sensor_h:
                raise ValueError(f"camera roi_px {list(s.roi_px)} leaves the {sensor_w}x{sensor_h} sensor")
            camera.set_region(x, y, w, h)
            got = tuple(camera.get_region())
            if got != s.roi_px:
                raise ValueError(f"camera roi_px {list(s.roi_px)}: the camera took {list(got)} "
                                 "(offsets and sizes must be multiples of its increments)")
        if s.exposure_us is not None:
            _check_bounds("exposure_us", s.exposure_us, camera.get_exposure_time_bounds())
            if camera.is_exposure_auto_available():
                camera.set_exposure_time_auto(aravis.Auto.OFF)
            camera.set_exposure_time(s.exposure_us)
        if s.gain is not None:
            _check_bounds("gain", s.gain, camera.get_gain_bounds())
            if camera.is_gain_auto_available():
                camera.set_gain_auto(aravis.Auto.OFF)
            camera.set_gain(s.gain)
        if s.frame_rate_hz is not None:
            _check_bounds("frame_rate_hz", s.frame_rate_hz, camera.get_frame_rate_bounds())
            camera.set_frame_rate(s.frame_rate_hz)
        region = camera.get_region()
        self.applied = CameraSettings(exposure_us=camera.get_exposure_time(), gain=camera.get_gain(),
                                      frame_rate_hz=camera.get_frame_rate(),
                                      roi_px=(region.x, region.y, region.width, region.height))

    def _grab(self) -> Frame | None:
        assert self._stream is not None and self._aravis is not None
        buffer = self._stream.timeout_pop_buffer(int(self.pop_timeout_s * 1e6))
        if buffer is None:
            return None
        try:
            if buffer.get_status() != self._aravis.BufferStatus.SUCCESS:
                return None  # an incomplete frame: its id never reaches the consumer, so it counts as missing
            t_host = time.time()
            width, height = buffer.get_image_width(), buffer.get_image_height()
            image = np.frombuffer(buffer.get_image_data(), dtype=np.uint8)[: width * height]
            image = image.reshape(height, width).copy()
            t_device = buffer.get_timestamp() * 1e-9 or None
            frame_id, self._id_offset = unwrap_frame_id(int(buffer.get_frame_id()), self._last_raw_id,
                                                        self._id_offset)
            self._last_raw_id = int(buffer.get_frame_id())
            return Frame(image, frame_id, t_device, t_host)
        finally:
            self._stream.push_buffer(buffer)

    def close(self) -> None:
        self._stop_thread()
        if self._camera is not None:
            try:
                self._camera.stop_acquisition()
            except Exception as exc:  # a camera unplugged mid-run: nothing left to stop
                self.error = self.error or f"aravis: stop_acquisition failed: {getattr(exc, 'message', exc)}"
            self._camera = None
            self._stream = None
        self._queue.close()


def _check_bounds(name: str, value: float, bounds: tuple[float, float]) -> None:
    low, high = bounds
    if not low <= value <= high:
        raise ValueError(f"camera {name} {value!r} is outside this camera's range [{low}, {high}]")
