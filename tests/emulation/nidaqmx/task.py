"""Emulated ``nidaqmx.task``: Task, AI/AO voltage channels, sample-clock timing, in/out streams.

Names, signatures, defaults and the attribute strictness (``__slots__``: setting an
unknown attribute raises AttributeError) follow nidaqmx 1.7; values are checked by
type as the real setters do (an enum where the real API takes one).
"""

from __future__ import annotations

import itertools
from typing import Any, ClassVar

from nidaqmx import emulation
from nidaqmx.constants import (
    AcquisitionType,
    AOIdleOutputBehavior,
    Coupling,
    Edge,
    ExcitationSource,
    ExcitationVoltageOrCurrent,
    RegenerationMode,
    TerminalConfiguration,
    UnderflowBehavior,
    VoltageUnits,
)
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.errors import DaqError

_names = itertools.count()


def _err(text: str, code: DAQmxErrors, task: str) -> DaqError:
    return DaqError(f"{text}\n(emulated NI-DAQmx device)", code, task)


def _continuous_buffer(rate: float, samps_per_chan: int) -> int:
    """NI's rule for a continuous task's buffer: the larger of samps_per_chan and a rate-based minimum."""
    floor = 1_000 if rate <= 100 else 10_000 if rate <= 10_000 else 100_000 if rate <= 1_000_000 else 1_000_000
    return max(int(samps_per_chan), floor)


class _Channel:
    """A virtual channel bound to one physical channel of an emulated device."""

    __slots__ = ("_props", "_task", "name", "physical_channel", "sensor")
    _TYPES: ClassVar[dict[str, type]] = {}

    def __init__(self, task: Task, name: str, physical: str, sensor: int | None, props: dict[str, Any]) -> None:
        object.__setattr__(self, "_task", task)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "physical_channel", physical)
        object.__setattr__(self, "sensor", sensor)
        object.__setattr__(self, "_props", props)

    def __getattr__(self, key: str) -> Any:
        props = object.__getattribute__(self, "_props")
        if key in props:
            return props[key]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {key!r}")

    def __setattr__(self, key: str, value: Any) -> None:
        if key not in self._TYPES:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {key!r}")
        want = self._TYPES[key]
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, want):
            raise TypeError(f"{key} takes a {want.__name__}, got {value!r}")
        if self._task._running:
            raise _err(f"Property {key} cannot be set while the task is running.",
                       DAQmxErrors.ATTRIBUTE_NOT_SETTABLE_WHEN_TASK_IS_RUNNING, self._task.name)
        self._props[key] = value


class AIChannel(_Channel):
    """AI voltage channel with the IEPE-related properties the rig uses."""

    __slots__ = ()
    _TYPES: ClassVar[dict[str, type]] = {
        "ai_excit_src": ExcitationSource, "ai_excit_voltage_or_current": ExcitationVoltageOrCurrent,
        "ai_excit_val": float, "ai_coupling": Coupling, "ai_open_chan_detect_enable": bool,
        "ai_min": float, "ai_max": float}


class AOChannel(_Channel):
    """AO voltage channel."""

    __slots__ = ()
    _TYPES: ClassVar[dict[str, type]] = {
        "ao_idle_output_behavior": AOIdleOutputBehavior, "ao_min": float, "ao_max": float}


def _split_physical(physical_channel: str, task: str) -> list[tuple[emulation.EmulatedDevice, str]]:
    out = []
    for item in (p.strip() for p in physical_channel.split(",")):
        dev_name, sep, chan = item.lstrip("/").partition("/")
        if not sep:
            raise _err(f"Physical channel name {item!r} must be <device>/<channel>.",
                       DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST, task)
        out.append((emulation.device(dev_name, task), chan))
    return out


class AIChannelCollection:
    """``task.ai_channels``."""

    def __init__(self, task: Task) -> None:
        self._task = task

    def add_ai_voltage_chan(self, physical_channel: str, name_to_assign_to_channel: str = "",
                            terminal_config: TerminalConfiguration = TerminalConfiguration.DEFAULT,
                            min_val: float = -5.0, max_val: float = 5.0, units: VoltageUnits = VoltageUnits.VOLTS,
                            custom_scale_name: str = "") -> AIChannel:
        """Add AI voltage channel(s); returns the (last) channel object."""
        t = self._task
        t._set_kind("ai")
        chan = None
        for dev, phys in _split_physical(physical_channel, t.name):
            dev.check_present(t.name)
            if phys not in dev.spec.ai_channels:
                raise _err(f"Physical channel specified does not exist on this device: {dev.spec.name}/{phys} "
                           f"(AI: {', '.join(dev.spec.ai_channels)}).", DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST,
                           t.name)
            if not (-dev.spec.ai_max_v <= min_val < max_val <= dev.spec.ai_max_v):
                raise _err(f"Requested value is not a supported value for this property: AI range "
                           f"[{min_val}, {max_val}] V on a +/-{dev.spec.ai_max_v} V input.",
                           DAQmxErrors.INVALID_ATTRIBUTE_VALUE, t.name)
            dev.reserve(phys, t.name)
            sensor = dev.spec.sensor_channels.index(phys) if phys in dev.spec.sensor_channels else None
            name = name_to_assign_to_channel or f"{dev.spec.name}/{phys}"
            chan = AIChannel(t, name, f"{dev.spec.name}/{phys}", sensor, {
                "ai_excit_src": ExcitationSource.NONE, "ai_excit_voltage_or_current": ExcitationVoltageOrCurrent.
                USE_CURRENT, "ai_excit_val": 0.0, "ai_coupling": Coupling.DC, "ai_open_chan_detect_enable": False,
                "ai_min": float(min_val), "ai_max": float(max_val)})
            t._add(dev, chan)
        return chan


class AOChannelCollection:
    """``task.ao_channels``."""

    def __init__(self, task: Task) -> None:
        self._task = task

    def add_ao_voltage_chan(self, physical_channel: str, name_to_assign_to_channel: str = "",
                            min_val: float = -10.0, max_val: float = 10.0, units: VoltageUnits = VoltageUnits.VOLTS,
                            custom_scale_name: str = "") -> AOChannel:
        """Add the AO voltage channel (the emulator drives one AO channel per task)."""
        t = self._task
        t._set_kind("ao")
        (dev, phys), *more = _split_physical(physical_channel, t.name)
        dev.check_present(t.name)
        if more or t.ao_chans:
            raise _err("The emulator supports one AO channel per task.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE, t.name)
        if phys not in dev.spec.ao_channels:
            raise _err(f"Physical channel specified does not exist on this device: {dev.spec.name}/{phys}.",
                       DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST, t.name)
        if not (-dev.spec.ao_max_v <= min_val < max_val <= dev.spec.ao_max_v):
            raise _err(f"Requested value is not a supported value for this property: AO range [{min_val}, "
                       f"{max_val}] V on a +/-{dev.spec.ao_max_v} V output.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                       t.name)
        dev.reserve(phys, t.name)
        chan = AOChannel(t, name_to_assign_to_channel or f"{dev.spec.name}/{phys}", f"{dev.spec.name}/{phys}",
                         None, {"ao_idle_output_behavior": AOIdleOutputBehavior.MAINTAIN_EXISTING_VALUE,
                                "ao_min": float(min_val), "ao_max": float(max_val)})
        t._add(dev, chan)
        return chan


class Timing:
    """``task.timing``: sample clock only (continuous)."""

    def __init__(self, task: Task) -> None:
        self._task = task

    def cfg_samp_clk_timing(self, rate: float, source: str = "", active_edge: Edge = Edge.RISING,
                            sample_mode: AcquisitionType = AcquisitionType.FINITE, samps_per_chan: int = 1000) -> None:
        """Sample-clock timing; the emulator supports continuous mode and, for AO, the AI task's clock."""
        t = self._task
        dev = t._need_device()
        if not 0 < rate <= dev.spec.max_rate_hz:
            raise _err(f"Sample rate {rate} is not supported (0 < rate <= {dev.spec.max_rate_hz}).",
                       DAQmxErrors.SAMP_RATE_TOO_HIGH, t.name)
        if sample_mode is not AcquisitionType.CONTINUOUS:
            raise _err(f"The emulator supports continuous sample mode only, got {sample_mode}.",
                       DAQmxErrors.INVALID_ATTRIBUTE_VALUE, t.name)
        if t._kind == "ao" and source != f"/{dev.spec.name}/ai/SampleClock":
            raise _err(f"The emulator clocks AO from the AI sample clock only (source '/{dev.spec.name}/ai/"
                       f"SampleClock'), got {source!r}.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE, t.name)
        t.clock_rate_hz = float(rate)
        t._samps_per_chan = int(samps_per_chan)
        t.clock_source = source
        if t._kind == "ai":
            with dev.lock:
                dev.prepare_plant(t.clock_rate_hz)

    @property
    def samp_clk_rate(self) -> float:
        """The configured sample rate (Hz)."""
        return self._task.clock_rate_hz

    @property
    def samp_clk_underflow_behavior(self) -> UnderflowBehavior:
        """What an AO underflow does (default HALT_OUTPUT_AND_ERROR)."""
        return self._task.underflow_behavior

    @samp_clk_underflow_behavior.setter
    def samp_clk_underflow_behavior(self, val: UnderflowBehavior) -> None:
        if not isinstance(val, UnderflowBehavior):
            raise TypeError(f"samp_clk_underflow_behavior takes an UnderflowBehavior, got {val!r}")
        self._task.underflow_behavior = val


class InStream:
    """``task.in_stream``: open-channel detection results."""

    def __init__(self, task: Task) -> None:
        self._task = task
        self._latched: list[str] | None = None

    @property
    def num_chans(self) -> int:
        """Number of channels in the task."""
        return len(self._task.ai_chans)

    @property
    def open_chans_exist(self) -> bool:
        """Whether any channel is open (read this before open_chans)."""
        dev = self._task._need_device()
        dev.check_present(self._task.name)
        self._latched = list(dev.open_channels()) if self._task._running else []
        return bool(self._latched)

    @property
    def open_chans(self) -> list[str]:
        """Names of the open channels, as of the last open_chans_exist."""
        if self._latched is None:
            raise _err("You must read open_chans_exist before open_chans.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                       self._task.name)
        return list(self._latched)


class OutStream:
    """``task.out_stream``: regeneration mode."""

    def __init__(self, task: Task) -> None:
        self._task = task

    @property
    def num_chans(self) -> int:
        """Number of channels in the task."""
        return len(self._task.ao_chans)

    @property
    def regen_mode(self) -> RegenerationMode:
        """Whether old samples may be generated again (default ALLOW_REGENERATION)."""
        return self._task.regen_mode

    @regen_mode.setter
    def regen_mode(self, val: RegenerationMode) -> None:
        if not isinstance(val, RegenerationMode):
            raise TypeError(f"regen_mode takes a RegenerationMode, got {val!r}")
        self._task.regen_mode = val

    @property
    def output_buf_size(self) -> int:
        """Output buffer size (samples per channel)."""
        return self._task.output_buffer_size


class Task:
    """An emulated NI-DAQmx task on one emulated device."""

    def __init__(self, new_task_name: str = "", *, grpc_options: Any = None) -> None:
        if grpc_options is not None:
            raise _err("The emulator has no gRPC sessions.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE, new_task_name)
        emulation.devices()
        self._name = new_task_name or f"_unnamedTask<{next(_names)}>"
        self._kind: str | None = None
        self._device: emulation.EmulatedDevice | None = None
        self._running = False
        self._closed = False
        self.ai_chans: list[AIChannel] = []
        self.ao_chans: list[AOChannel] = []
        self.clock_rate_hz = 0.0
        self.clock_source = ""
        self._samps_per_chan = 0
        self.regen_mode = RegenerationMode.ALLOW_REGENERATION
        self.underflow_behavior = UnderflowBehavior.HALT_OUTPUT_AND_ERROR
        self.ai_channels = AIChannelCollection(self)
        self.ao_channels = AOChannelCollection(self)
        self.timing = Timing(self)
        self.in_stream = InStream(self)
        self.out_stream = OutStream(self)

    @property
    def name(self) -> str:
        """The task's name."""
        return self._name

    @property
    def channel_names(self) -> list[str]:
        """Names of the task's virtual channels."""
        return [c.name for c in (*self.ai_chans, *self.ao_chans)]

    @property
    def idle_behavior(self) -> AOIdleOutputBehavior:
        """The AO channel's idle output behaviour."""
        return self.ao_chans[0].ao_idle_output_behavior

    @property
    def input_buffer_size(self) -> int:
        """AI buffer size per channel (NI's continuous-mode rule)."""
        return _continuous_buffer(self.clock_rate_hz, self._samps_per_chan)

    @property
    def output_buffer_size(self) -> int:
        """AO buffer size per channel."""
        return max(1, self._samps_per_chan)

    def _set_kind(self, kind: str) -> None:
        self._check_open()
        if self._kind not in (None, kind):
            raise _err("The emulator keeps AI and AO channels in separate tasks.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                       self._name)
        self._kind = kind

    def _add(self, dev: emulation.EmulatedDevice, chan: _Channel) -> None:
        if self._device not in (None, dev):
            raise _err("The emulator keeps one device per task.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE, self._name)
        self._device = dev
        (self.ai_chans if isinstance(chan, AIChannel) else self.ao_chans).append(chan)

    def _need_device(self) -> emulation.EmulatedDevice:
        self._check_open()
        if self._device is None:
            raise _err("Task contains no channels.", DAQmxErrors.LAB_VIEW_EMPTY_TASK_OR_CHANS, self._name)
        return self._device

    def _check_open(self) -> None:
        if self._closed:
            raise _err("Task specified is invalid or does not exist (closed).", DAQmxErrors.INVALID_TASK, self._name)

    def start(self) -> None:
        """Start the task (AO: armed on the AI clock; AI: the clock runs)."""
        dev = self._need_device()
        if self._running:
            return
        if not self.clock_rate_hz:
            raise _err("The emulator needs sample-clock timing (cfg_samp_clk_timing) before start.",
                       DAQmxErrors.INVALID_ATTRIBUTE_VALUE, self._name)
        with dev.lock:
            dev.check_present(self._name)
            if self._kind == "ao":
                dev.start_ao(self)
            else:
                dev.start_ai(self)
        self._running = True

    def stop(self) -> None:
        """Stop the task (AO: the output idles per ao_idle_output_behavior)."""
        if self._closed or not self._running or self._device is None:
            return
        with self._device.lock:
            self._device.stop_task(self)
        self._running = False

    def close(self) -> None:
        """Stop and release the task's channels."""
        if self._closed:
            return
        self.stop()
        if self._device is not None:
            self._device.release(self._name)
        self._closed = True

    def is_task_done(self) -> bool:
        """True when not running (continuous tasks run until stopped)."""
        return not self._running

    def __enter__(self) -> Task:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
