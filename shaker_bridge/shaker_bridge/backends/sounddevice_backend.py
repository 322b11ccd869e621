"""Sound-card backend (PortAudio through ``sounddevice``): the drive on a line output, the two
accelerometers (through their IEPE conditioner) on a stereo line input, one sample clock.

A full-duplex PortAudio stream in callback mode (PortAudio's blocking mode corrupted memory
over JACK here): its callback plays the queued drive blocks and queues the input blocks, and
:meth:`SounddeviceBackend.exchange` queues one drive block and takes one input block. Digital
full scale (1.0) stands for ``output_full_scale_v`` at the output and ``ai_range_v`` at the
input; the drive limit is the output's full scale. A sound card's output is AC coupled and
idles at zero when the stream stops or starves; an output underflow or input overflow is a
BackendError (the controller then stops at zero). Nothing tells the open channels of a line
input (``open_channel`` None), nor the drive-to-input latency (the controller's estimates of
the amplitude do not need it; the sensors' phases are only compared with each other).

What is tested here and what is not: this class, unchanged, against JACK's dummy driver
(jackd2, no sound hardware) through PortAudio's JACK host API, with the simulated plant as
another JACK client wired between its ports (``tests/emulated_sound_card.py``): ramps and
holding. NOT tested: a real sound card (its clock, latency, coupling, levels, drop-outs),
ALSA or other host APIs, real accelerometer conditioners.
"""

from __future__ import annotations

import queue
from typing import Any

import numpy as np
from spinner_common.params import ParamSpec

from shaker_bridge.backends.base import (
    AcquiredBlock,
    BackendError,
    BackendStallError,
    DaqUnavailableError,
    ShakerBackend,
)


def _import_sounddevice() -> Any:
    try:
        import sounddevice
    except (ImportError, OSError) as exc:  # OSError: the PortAudio library (libportaudio2) is missing
        raise DaqUnavailableError(f"sounddevice/PortAudio is not available ({exc}); pip install sounddevice and "
                                  "apt-get install libportaudio2") from exc
    return sounddevice


class SounddeviceBackend(ShakerBackend):
    """A sound card as the DAQ. Constructor as :class:`ShakerBackend` plus the PortAudio device.

    Parameters
    ----------
    device : str, default ""
        PortAudio device (name or a unique part of it, or an index), "" for the default device.
    output_full_scale_v : float, default 1.0
        Volts at the line output for digital full scale (the drive limit is the smaller of it and
        ``drive_limit_v``).
    """

    PARAMS = (
        ParamSpec("device", "", "PortAudio device name or index ('' = the default device)"),
        ParamSpec("output_full_scale_v", 1.0, "line output volts at digital full scale", 0.001, 100.0),
        ParamSpec("timeout_s", 1.0, "wait for an input block, s (longer is a stall)", 0.01, 60.0),
        ParamSpec("device_latency_blocks", 1, "blocks the device and its host API add between a drive block "
                  "played and heard, beyond latency_blocks (1 over JACK; measure it on a real card)", 0, 100),
    )

    def __init__(
        self,
        sample_rate_hz: float = 10_000.0,
        block_s: float = 0.05,
        drive_limit_v: float = 10.0,
        ai_range_v: float = 5.0,
        latency_blocks: int = 1,
        *,
        device: str = "",
        output_full_scale_v: float = 1.0,
        timeout_s: float = 1.0,
        device_latency_blocks: int = 1,
    ) -> None:
        super().__init__(sample_rate_hz, block_s, min(drive_limit_v, output_full_scale_v), ai_range_v,
                         max(1, latency_blocks) + int(device_latency_blocks))
        self.queued_blocks = max(1, latency_blocks)
        """Zero blocks queued at start; ``latency_blocks`` (the controller's) adds the device's own delay."""
        self.output_full_scale_v = float(output_full_scale_v)
        self.timeout_s = float(timeout_s)
        self._sd = _import_sounddevice()
        self._drive: queue.Queue[np.ndarray] = queue.Queue()
        self._inputs: queue.Queue[np.ndarray] = queue.Queue()
        self._status: list[str] = []
        self.device: int | str | None = int(device) if str(device).isdigit() else (device or None)
        try:
            self._info = self._sd.query_devices(self.device)
            self._stream = self._sd.Stream(samplerate=self.sample_rate_hz, blocksize=self.block_size,
                                           device=self.device, channels=(2, 1), dtype="float32",
                                           callback=self._callback)
        except (ValueError, self._sd.PortAudioError) as exc:
            raise BackendError(f"opening sound device {device!r} failed: {exc}") from exc
        self._running = False

    def _callback(self, indata: np.ndarray, outdata: np.ndarray, frames: int, _time: Any, status: Any) -> None:
        """PortAudio's thread: play the next drive block (silence and a flag if none is queued), keep the input."""
        if status.output_underflow or status.input_overflow:
            self._status.append(str(status))
        try:
            outdata[:, 0] = self._drive.get_nowait()
        except queue.Empty:
            outdata.fill(0.0)
            self._status.append("output underflow: no drive block queued in time")
        self._inputs.put(indata.T.astype(np.float64))

    def start(self) -> None:
        """Queue latency_blocks of zeros and start the stream."""
        self._blocks_read = 0
        for q in (self._drive, self._inputs):
            while not q.empty():
                q.get_nowait()
        self._status.clear()
        for _ in range(self.queued_blocks):
            self._drive.put(np.zeros(self.block_size, np.float32))
        try:
            self._stream.start()
        except self._sd.PortAudioError as exc:
            raise BackendError(f"starting the sound device failed: {exc}") from exc
        self._running = True

    def exchange(self, drive_v: np.ndarray) -> AcquiredBlock:
        """Queue one drive block ahead, take one block of both inputs."""
        if not self._running:
            raise BackendError("sounddevice backend is not running; call start()")
        if self._blocks_read == 0:
            self._status.clear()  # PortAudio flags the stream's priming on JACK: only what follows counts
        self._drive.put((self.check_drive(drive_v) / self.output_full_scale_v).astype(np.float32))
        try:
            data = self._inputs.get(timeout=self.timeout_s)
        except queue.Empty:
            self.stop()
            raise BackendStallError(f"no input block from the sound device within {self.timeout_s:g} s") from None
        if self._status:
            self.stop()
            raise BackendError(f"sound device: {self._status[0]} (the stream was not fed in time)")
        start = self._blocks_read * self.block_size
        self._blocks_read += 1
        return AcquiredBlock(start, data * self.ai_range_v, (self.ai_range_v, self.ai_range_v), None, None)

    def recover(self) -> None:
        """Stop the stream and start again with zeros queued."""
        self.stop()
        self.start()

    def stop(self) -> None:
        """Stop the stream (the output goes silent: zero volts)."""
        try:
            self._stream.abort()
        except self._sd.PortAudioError:
            pass
        self._running = False

    def close(self) -> None:
        self.stop()
        self._stream.close()

    def device_info(self) -> dict[str, object]:
        """Backend ``sounddevice``, the device's name and host API; ``simulated``: True for a JACK client
        other than the sound card JACK drives (``system``), which is what an emulator is."""
        host = self._sd.query_hostapis(self._info["hostapi"])["name"]
        name = str(self._info["name"])
        return {"backend": "sounddevice", "device": name, "host_api": host,
                "simulated": "JACK" in host and name != "system"}
