"""NI-DAQmx backend for the real rig: one AO drive channel, two IEPE AI channels, one sample clock.

Task layout: the AI task owns the sample clock (continuous, ``sample_rate_hz``); the
AO task is clocked by ``/<device>/ai/SampleClock`` so every drive sample is
generated on the same clock edge as an input sample. Safety settings:

- AO: regeneration not allowed (``DONT_ALLOW_REGENERATION``), sample-clock
  underflow halts the output and raises (``HALT_OUTPUT_AND_ERROR``), idle output
  zero volts (``AOIdleOutputBehavior.ZERO_VOLTS``): if this process dies or stops
  feeding blocks, the buffer runs dry and the shaker drive stops by itself.
- AI: IEPE current excitation (internal, 4 mA by default), AC coupling,
  open-channel detection enabled; open channels are reported per block.

What is tested here and what is not: the tests run this class unchanged against an
emulated ``nidaqmx`` (``tests/emulation/nidaqmx``: NI's own constants and error codes,
tasks, sample clock, buffers with NI's regeneration, underflow and idle behaviour, IEPE
excitation and coupling, open-channel detection, device identity and removal) whose
inputs answer the drive through the simulated plant's physics: commissioning, ramps,
holding, underflow and fault reactions, the operator's stop. NOT tested: anything on
real hardware -- that a real device accepts these settings, its real timing, latency and
buffer sizes, the error codes of its real failures, its analog front end (the
emulator's AC coupling is ideal), real accelerometers. Commission on the rig before
trusting it.
"""

from __future__ import annotations

import types

import numpy as np
from spinner_common.params import ParamSpec

from shaker_bridge.backends.base import (
    AcquiredBlock,
    BackendError,
    BackendStallError,
    DaqUnavailableError,
    ShakerBackend,
)


def _import_nidaqmx() -> types.SimpleNamespace:
    """Import nidaqmx and the submodules used here (lazily: only this backend needs it)."""
    try:
        import nidaqmx
        import nidaqmx.constants
        import nidaqmx.errors
        import nidaqmx.stream_readers
        import nidaqmx.stream_writers
        import nidaqmx.system
    except ImportError as exc:
        raise DaqUnavailableError(f"the nidaqmx Python package is not installed ({exc}); pip install nidaqmx") from exc
    return types.SimpleNamespace(
        Task=nidaqmx.Task, constants=nidaqmx.constants, errors=nidaqmx.errors,
        stream_readers=nidaqmx.stream_readers, stream_writers=nidaqmx.stream_writers, system=nidaqmx.system,
    )


class NidaqmxBackend(ShakerBackend):
    """The rig's DAQ. Constructor as :class:`ShakerBackend` plus the NI channel names.

    Parameters
    ----------
    sample_rate_hz, block_s, drive_limit_v, ai_range_v, latency_blocks
        As for every backend (see :class:`ShakerBackend`); the AO range is +/- drive_limit_v.
    device : str, default "Dev1"
        NI device name.
    ao_channel : str, default "ao0"
        Drive output to the power amplifier.
    ai_channels : tuple of str, default ("ai0", "ai1")
        The two accelerometers.
    iepe_current_a : float, default 0.004
        IEPE excitation current (A).
    timeout_s : float, default 1.0
        Read/write timeout; a timeout raises BackendStallError.
    buffer_blocks : int, default 8
        Size of the DAQ buffers in blocks.

    Raises
    ------
    DaqUnavailableError
        When the nidaqmx package or NI's driver is absent (wraps nidaqmx's DaqNotFoundError).
    """

    PARAMS = (
        ParamSpec("device", "Dev1", "NI-DAQmx device name"),
        ParamSpec("ao_channel", "ao0", "NI-DAQmx AO channel driving the power amplifier"),
        ParamSpec("ai_channels", ["ai0", "ai1"], "NI-DAQmx AI channels of the two accelerometers"),
        ParamSpec("iepe_current_a", 0.004, "IEPE excitation current, A", 0.0, 0.02),
        ParamSpec("timeout_s", 1.0, "DAQ read/write timeout, s (a timeout is a DAQ stall)", 0.01, 60.0),
        ParamSpec("buffer_blocks", 8, "DAQ buffer size in blocks", 2, 1000),
    )

    def __init__(
        self,
        sample_rate_hz: float = 10_000.0,
        block_s: float = 0.05,
        drive_limit_v: float = 10.0,
        ai_range_v: float = 5.0,
        latency_blocks: int = 1,
        *,
        device: str = "Dev1",
        ao_channel: str = "ao0",
        ai_channels: tuple[str, str] = ("ai0", "ai1"),
        iepe_current_a: float = 0.004,
        timeout_s: float = 1.0,
        buffer_blocks: int = 8,
    ) -> None:
        super().__init__(sample_rate_hz, block_s, drive_limit_v, ai_range_v, max(1, latency_blocks))
        if len(ai_channels) != 2:
            raise ValueError(f"ai_channels must name 2 channels, got {ai_channels!r}")
        self.device, self.ao_channel, self.ai_channels = device, ao_channel, tuple(ai_channels)
        self.iepe_current_a, self.timeout_s, self.buffer_blocks = iepe_current_a, timeout_s, buffer_blocks
        self._ni = _import_nidaqmx()
        self._running = False
        try:
            self._ai_task, self._ao_task = self._ni.Task(), self._ni.Task()
        except self._ni.errors.DaqNotFoundError as exc:
            raise DaqUnavailableError(
                f"NI-DAQmx driver not found: {exc} Install NI-DAQmx (python -m nidaqmx installdriver) "
                f"or use --backend sim."
            ) from exc
        try:
            self.configure_tasks()
        except self._ni.errors.Error as exc:
            self.close()
            raise BackendError(f"configuring the DAQ tasks on {device!r} failed: {exc}") from exc

    def configure_tasks(self) -> None:
        """Channels, clock and safety settings of both tasks (see the module docstring)."""
        c = self._ni.constants
        buf = self.buffer_blocks * self.block_size
        for name in self.ai_channels:
            ch = self._ai_task.ai_channels.add_ai_voltage_chan(
                f"{self.device}/{name}", min_val=-self.ai_range_v, max_val=self.ai_range_v
            )
            ch.ai_excit_src = c.ExcitationSource.INTERNAL
            ch.ai_excit_voltage_or_current = c.ExcitationVoltageOrCurrent.USE_CURRENT
            ch.ai_excit_val = self.iepe_current_a
            ch.ai_coupling = c.Coupling.AC
            ch.ai_open_chan_detect_enable = True
        self._ai_task.timing.cfg_samp_clk_timing(
            self.sample_rate_hz, sample_mode=c.AcquisitionType.CONTINUOUS, samps_per_chan=buf
        )
        ao = self._ao_task.ao_channels.add_ao_voltage_chan(
            f"{self.device}/{self.ao_channel}", min_val=-self.drive_limit_v, max_val=self.drive_limit_v
        )
        ao.ao_idle_output_behavior = c.AOIdleOutputBehavior.ZERO_VOLTS
        self._ao_task.out_stream.regen_mode = c.RegenerationMode.DONT_ALLOW_REGENERATION
        self._ao_task.timing.cfg_samp_clk_timing(
            self.sample_rate_hz, source=f"/{self.device}/ai/SampleClock",
            sample_mode=c.AcquisitionType.CONTINUOUS, samps_per_chan=buf,
        )
        self._ao_task.timing.samp_clk_underflow_behavior = c.UnderflowBehavior.HALT_OUTPUT_AND_ERROR
        self._writer = self._ni.stream_writers.AnalogSingleChannelWriter(self._ao_task.out_stream, auto_start=False)
        self._reader = self._ni.stream_readers.AnalogMultiChannelReader(self._ai_task.in_stream)

    def start(self) -> None:
        """Queue latency_blocks of zeros, start AO (waits for the AI clock), then AI."""
        self._blocks_read = 0
        try:
            for _ in range(self.latency_blocks):
                self._writer.write_many_sample(np.zeros(self.block_size), timeout=self.timeout_s)
            self._ao_task.start()
            self._ai_task.start()
        except self._ni.errors.Error as exc:
            raise BackendError(f"starting the DAQ failed: {exc}") from exc
        self._running = True

    def exchange(self, drive_v: np.ndarray) -> AcquiredBlock:
        """Write one drive block ahead, read one block of both inputs."""
        if not self._running:
            raise BackendError("nidaqmx backend is not running; call start()")
        d = self.check_drive(drive_v)
        data = np.empty((2, self.block_size))
        try:
            self._writer.write_many_sample(d, timeout=self.timeout_s)
            self._reader.read_many_sample(data, self.block_size, timeout=self.timeout_s)
            open_names = self._ai_task.in_stream.open_chans if self._ai_task.in_stream.open_chans_exist else []
        except self._ni.errors.DaqError as exc:
            self._running = False
            if getattr(exc, "error_code", None) in self._timeout_codes():
                raise BackendStallError(f"DAQ timed out: {exc}") from exc
            raise BackendError(f"DAQ error: {exc}") from exc
        start = self._blocks_read * self.block_size
        self._blocks_read += 1
        flags = tuple(any(str(nm).endswith(ch) for nm in open_names) for ch in self.ai_channels)
        return AcquiredBlock(start, data, (self.ai_range_v, self.ai_range_v), flags, None)

    def _timeout_codes(self) -> set[int]:
        e = self._ni.errors.DAQmxErrors
        return {int(e.SAMPLES_NOT_YET_AVAILABLE), int(e.TIMEOUT_EXCEEDED)}

    def recover(self) -> None:
        """Stop both tasks and start again with zeros queued."""
        self.stop()
        self.start()

    def stop(self) -> None:
        """Stop both tasks; the AO idles at zero volts."""
        for task in (self._ao_task, self._ai_task):
            try:
                task.stop()
            except self._ni.errors.Error:
                pass
        self._running = False

    def device_info(self) -> dict[str, object]:
        """Backend ``nidaqmx``, device name, NI product type, serial number (hex) and NI's is_simulated flag."""
        dev = self._ni.system.Device(self.device)
        try:
            return {"backend": "nidaqmx", "device": self.device, "product_type": dev.product_type,
                    "serial_num": f"0x{dev.serial_num:08X}", "simulated": bool(dev.is_simulated)}
        except self._ni.errors.Error as exc:
            raise BackendError(f"reading the identity of DAQ device {self.device!r} failed: {exc}") from exc

    def close(self) -> None:
        """Stop and release both tasks."""
        for task in (getattr(self, "_ao_task", None), getattr(self, "_ai_task", None)):
            if task is None:
                continue
            try:
                task.stop()
                task.close()
            except self._ni.errors.Error:
                pass
        self._running = False
