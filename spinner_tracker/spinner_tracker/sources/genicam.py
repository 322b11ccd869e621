"""Live GenICam cameras (USB3 Vision, GigE Vision) through harvesters and a GenTL producer.

The producer is a ``.cti`` file: the camera vendor's (Allied Vision Vimba X ships
``VimbaUSBTL.cti`` for the Mako U-130B, which makes vmbpy unnecessary here), any
other GenTL producer, or the simulated one the ``genicam`` package ships
(:func:`find_simulated_producer`). harvesters is imported only when a source is
opened: without it this source alone is unavailable, with a clear message.

Frames carry the buffer's frame id (gaps counted) and device time stamp when the
producer provides one (None otherwise); the host time is taken at arrival.
"""

from __future__ import annotations

import importlib.util
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from spinner_common.params import ParamSpec

from spinner_tracker.sources.base import Frame, SourceUnavailable, ThreadedSource


def find_simulated_producer() -> Path | None:
    """The simulated GenTL producer shipped inside the ``genicam`` package, if installed."""
    spec = importlib.util.find_spec("genicam")
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        found = sorted(Path(folder).glob("*.cti"))
        if found:
            return found[0]
    return None


def producers_from_environment() -> list[Path]:
    """``.cti`` files named by GENICAM_GENTL64_PATH (the GenTL standard's search path)."""
    paths = []
    for folder in os.environ.get("GENICAM_GENTL64_PATH", "").split(os.pathsep):
        if folder and Path(folder).is_dir():
            paths.extend(sorted(Path(folder).glob("*.cti")))
    return paths


class GenICamSource(ThreadedSource):
    """Streams mono8 frames from device ``device`` (index, serial number or id) of a GenTL producer."""

    name = "genicam"
    PARAMS = (
        ParamSpec("pixel_format", "Mono8", "GenICam PixelFormat the camera is set to"),
        ParamSpec("fetch_timeout_s", 1.0, "longest wait for one buffer, s", 0.01, 60.0),
    )

    @classmethod
    def from_spec(cls, target: str, fps: float | None = None, **params) -> GenICamSource:
        """``PRODUCER.cti[#DEVICE]`` (DEVICE: index, serial number or id); ``sim`` for the genicam
        package's simulated producer; empty for the producers on GENICAM_GENTL64_PATH."""
        producer, _, device = target.partition("#")
        if producer == "sim":
            found = find_simulated_producer()
            if found is None:
                raise SourceUnavailable("genicam:sim: the genicam package with its simulated producer is not installed")
            producer = str(found)
        dev: int | str = int(device) if device.isdigit() else (device or 0)
        return cls(producer or None, dev, **params)

    def __init__(self, producer: str | Path | None = None, device: int | str = 0,
                 pixel_format: str = "Mono8", fetch_timeout_s: float = 1.0):
        super().__init__()
        candidates = [Path(producer)] if producer else producers_from_environment()
        if not candidates:
            raise SourceUnavailable("genicam: no GenTL producer (.cti): give its path or set GENICAM_GENTL64_PATH")
        for path in candidates:
            if not path.is_file():
                raise SourceUnavailable(f"genicam: GenTL producer {str(path)!r} not found")
        self.producers = candidates
        self.device = device
        self.pixel_format = pixel_format
        self.fetch_timeout_s = fetch_timeout_s
        self._harvester = None
        self._acquirer = None
        self.device_info: dict[str, Any] = {}
        """id, model, vendor, serial_number; simulated: the producer is the genicam package's simulator."""

    def open(self) -> None:
        try:
            from harvesters.core import Harvester
        except ImportError as exc:
            raise SourceUnavailable(f"genicam: the harvesters package is not installed ({exc}); "
                                    "pip install harvesters") from exc
        harvester = Harvester()
        for path in self.producers:
            harvester.add_file(str(path))
        harvester.update()
        infos = harvester.device_info_list
        if not infos:
            harvester.reset()
            raise SourceUnavailable(f"genicam: no device found by {[str(p) for p in self.producers]}")
        index = self._device_index(infos)
        acquirer = harvester.create(index)
        node_map = acquirer.remote_device.node_map
        try:
            node_map.PixelFormat.value = self.pixel_format
        except Exception as exc:
            acquirer.destroy()
            harvester.reset()
            raise SourceUnavailable(
                f"genicam: device does not accept PixelFormat {self.pixel_format!r}: {exc}") from exc
        info = infos[index]
        simulator = find_simulated_producer()
        self.device_info = {"id": str(info.id_), "model": str(info.model), "vendor": str(info.vendor),
                            "serial_number": str(info.serial_number),
                            "simulated": simulator is not None and simulator in self.producers}
        acquirer.start()
        self._harvester, self._acquirer = harvester, acquirer
        self._start_thread()

    def _device_index(self, infos: list) -> int:
        if isinstance(self.device, int):
            if not 0 <= self.device < len(infos):
                raise SourceUnavailable(f"genicam: device index {self.device} out of range (found {len(infos)})")
            return self.device
        for i, info in enumerate(infos):
            if self.device in (str(info.serial_number), str(info.id_)):
                return i
        raise SourceUnavailable(f"genicam: no device with serial number or id {self.device!r}")

    def _grab(self) -> Frame | None:
        from genicam.gentl import TimeoutException

        assert self._acquirer is not None
        try:
            buffer = self._acquirer.fetch(timeout=self.fetch_timeout_s)
        except TimeoutException:
            return None
        if buffer is None:  # an incomplete buffer
            return None
        with buffer:
            t_host = time.time()
            component = buffer.payload.components[0]
            image = np.array(component.data, dtype=np.uint8).reshape(component.height, component.width)
            try:
                t_device = buffer.timestamp_ns * 1e-9
            except Exception:  # producers without time stamps raise NotAvailableException
                t_device = None
            return Frame(image, int(buffer.frame_id), t_device, t_host)

    def close(self) -> None:
        self._stop_thread()
        if self._acquirer is not None:
            self._acquirer.stop()
            self._acquirer.destroy()
            self._acquirer = None
        if self._harvester is not None:
            self._harvester.reset()
            self._harvester = None
        self._queue.close()
