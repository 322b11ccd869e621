"""The emulated devices behind the emulated nidaqmx API: clock, buffers, plant, events, output log.

A device is described by a :class:`DeviceSpec` (in a YAML file named by the
environment variable :data:`CONFIG_ENV`, or given to :func:`configure` in-process).
Its AO channel ``drive_channel`` feeds the power amplifier of the simulated shaker
plant (``shaker_bridge.backends.sim``), whose two accelerometers are wired to
``sensor_channels``. Times of events are plant time: seconds of sample clock since
the device first acquired (cumulative over task restarts; the plant rests between).

Clocks: ``realtime`` runs the sample clock on the wall clock (reads wait for their
samples, a late write underflows, a slow reader overflows, as on hardware);
``on_demand`` acquires the samples a read asks for at once (no waiting, no overflow;
a read beyond the written output still underflows) -- for fast tests.

Every API call first advances the device to the current sample (realtime) so that
underflow, halting and overflow happen at the exact sample where hardware would
see them; the generated output is kept per acquisition (``segments``) and, with
``output_log``, appended to a file another process can read (:func:`read_output_log`).
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from nidaqmx.constants import (
    AOIdleOutputBehavior,
    Coupling,
    ExcitationSource,
    ExcitationVoltageOrCurrent,
    RegenerationMode,
    UnderflowBehavior,
)
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.errors import DaqError, DaqReadError, DaqWriteError

CONFIG_ENV = "SPINNER_LAB_NIDAQMX_EMULATOR"
"""Environment variable: path of a YAML file ``devices: [DeviceSpec fields, ...]``."""

CLOCKS = ("realtime", "on_demand")
IEPE_BIAS_V = 11.0
"""DC bias of an IEPE sensor's output (what a DC-coupled input sees on top of the signal)."""
IEPE_COMPLIANCE_V = 24.0
"""What a DC-coupled IEPE input reads with the sensor unplugged (the excitation's compliance)."""
ADC_BITS = 24
INPUT_NOISE_V = 2e-6
PLANT_RANGE_V = 100.0
"""The plant's own clip level: wide, the emulated ADC clips at the task's range."""

EMULATOR_EVENTS = {
    "disconnect": "sensor `channel` (0 or 1) unplugged: AC-coupled input reads ~0 V, flagged if detection is on",
    "reconnect": "sensor `channel` plugged back in",
    "device_removed": "the device vanishes (USB unplugged): output 0 V, every later call fails",
}


@dataclass(frozen=True)
class DeviceSpec:
    """One emulated device (units in the names). ``plant``: SimPlant field overrides; ``events``: dicts
    ``{name, at_s, **params}`` with names from :data:`EMULATOR_EVENTS` or the sim plant's hooks."""

    name: str = "Dev1"
    product_type: str = "EMULATED-DSA"
    serial_num: int = 0x1D2C3B4A
    ai_channels: tuple[str, ...] = ("ai0", "ai1", "ai2", "ai3")
    ao_channels: tuple[str, ...] = ("ao0",)
    ai_max_v: float = 10.0
    ao_max_v: float = 10.0
    max_rate_hz: float = 102_400.0
    drive_channel: str = "ao0"
    sensor_channels: tuple[str, str] = ("ai0", "ai1")
    clock: str = "realtime"
    seed: int = 0
    plant: dict[str, Any] = field(default_factory=dict)
    events: tuple[dict[str, Any], ...] = ()
    output_log: str | None = None

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> DeviceSpec:
        """Validate one device mapping (ValueError naming the key)."""
        known = {f.name for f in fields(cls)}
        unknown = set(raw) - known
        if unknown:
            raise ValueError(f"emulated device: unknown keys {sorted(unknown)} (known: {sorted(known)})")
        kw = dict(raw)
        for key in ("ai_channels", "ao_channels", "sensor_channels", "events"):
            if key in kw:
                kw[key] = tuple(kw[key])
        spec = cls(**kw)
        if spec.clock not in CLOCKS:
            raise ValueError(f"emulated device {spec.name}: clock must be one of {CLOCKS}, got {spec.clock!r}")
        for ev in spec.events:
            if not isinstance(ev, dict) or "name" not in ev or "at_s" not in ev:
                raise ValueError(f"emulated device {spec.name}: an event needs name and at_s, got {ev!r}")
        return spec


def _error(cls: type, text: str, code: DAQmxErrors, task: str = "", **extra: int) -> DaqError:
    message = f"{text}\n(emulated NI-DAQmx device)"
    if cls is DaqError:
        return DaqError(message, code, task)
    return cls(message, code, extra.get("samps", 0), task)


class OutputSegment:
    """The output generated during one acquisition: sample rate, wall time of sample 0, samples (V)."""

    def __init__(self, sample_rate_hz: float, start_unix_s: float, start_plant_s: float) -> None:
        self.sample_rate_hz = sample_rate_hz
        self.start_unix_s = start_unix_s
        self.start_plant_s = start_plant_s
        self.chunks: list[np.ndarray] = []

    @property
    def samples_v(self) -> np.ndarray:
        """Every generated sample of the segment (V)."""
        return np.concatenate(self.chunks) if self.chunks else np.zeros(0)


class _OutputLog:
    """Append-only file pair in a directory: ``drive_v.f32`` (samples) and ``segments.jsonl`` (time base)."""

    def __init__(self, directory: str) -> None:
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.samples = self.dir / "drive_v.f32"
        self.index = self.dir / "segments.jsonl"
        self.count = self.samples.stat().st_size // 4 if self.samples.exists() else 0

    def _line(self, record: dict[str, Any]) -> None:
        with open(self.index, "a") as fh:
            fh.write(json.dumps(record) + "\n")

    def begin(self, seg: OutputSegment) -> None:
        self._line({"start_unix_s": seg.start_unix_s, "sample_rate_hz": seg.sample_rate_hz,
                    "first_sample": self.count})

    def append(self, v: np.ndarray) -> None:
        with open(self.samples, "ab") as fh:
            fh.write(v.astype("<f4").tobytes())
        self.count += len(v)

    def end(self, idle_v: float) -> None:
        self._line({"stop_unix_s": time.time(), "idle_v": idle_v, "last_sample": self.count})


def read_output_log(directory: str | Path) -> list[dict[str, Any]]:
    """The segments of an output log: dicts with start_unix_s, sample_rate_hz, samples_v and, once the
    acquisition stopped, stop_unix_s and idle_v (the output after it)."""
    d = Path(directory)
    data = np.fromfile(d / "drive_v.f32", dtype="<f4").astype(float) if (d / "drive_v.f32").exists() else np.zeros(0)
    segs: list[dict[str, Any]] = []
    for line in (d / "segments.jsonl").read_text().splitlines() if (d / "segments.jsonl").exists() else []:
        rec = json.loads(line)
        if "start_unix_s" in rec:
            segs.append({**rec})
        elif segs:
            segs[-1].update(rec)
    for i, seg in enumerate(segs):
        end = segs[i + 1]["first_sample"] if i + 1 < len(segs) else len(data)
        seg["samples_v"] = data[seg["first_sample"]:end]
    return segs


class _Output:
    """State of the AO side of an acquisition."""

    def __init__(self, task: Any, buffer: np.ndarray) -> None:
        self.task = task
        self.queue: list[np.ndarray] = [buffer] if buffer.size else []
        self.written = buffer.copy()  # for regeneration: the newest buffer-full written
        self.regen_pos = 0
        self.running = False
        self.halted = False
        self.error: DaqError | None = None
        self.last_v = 0.0

    def queued(self) -> int:
        return sum(len(q) for q in self.queue)


class EmulatedDevice:
    """One device: channel reservations, the running acquisition, the plant, events and the output record."""

    def __init__(self, spec: DeviceSpec) -> None:
        self.spec = spec
        self.lock = threading.RLock()
        self.reserved: dict[str, str] = {}
        self.plant = None
        self.plant_samples = 0
        self.segments: list[OutputSegment] = []
        self.removed = False
        self._log = _OutputLog(spec.output_log) if spec.output_log else None
        self._ai_task = None
        self._out: _Output | None = None
        self._pending_ao: Any = None  # AO task written before the clock runs
        self._pending_buffer: list[np.ndarray] = []
        self._rate = 0.0
        self._t0 = 0.0
        self._clocked = 0
        self._ai_data: list[np.ndarray] = []
        self._ai_unread = 0
        self._ai_error: DaqError | None = None
        self._open_now: tuple[str, ...] = ()
        self._open_latched: tuple[str, ...] | None = None
        self._idle_v = 0.0
        self._rng = np.random.default_rng(spec.seed + 1)
        for ev in spec.events:
            if ev["name"] not in EMULATOR_EVENTS:
                from shaker_bridge.backends.sim import SIM_HOOKS

                if ev["name"] not in SIM_HOOKS or ev["name"] in ("daq_stall", "daq_error"):
                    raise ValueError(f"emulated device {spec.name}: unknown event {ev['name']!r}; events: "
                                     f"{sorted(EMULATOR_EVENTS)} or plant hooks (not daq_stall/daq_error: "
                                     "the emulated DAQ fails by itself)")

    # -- identity and channels --------------------------------------------------------------
    def check_present(self, task: str = "") -> None:
        """DaqError if the device has been removed."""
        if self.removed:
            raise _error(DaqError, f"Device cannot be accessed: {self.spec.name} is no longer present in the "
                         "system.", DAQmxErrors.DEV_CANNOT_BE_ACCESSED, task)

    def reserve(self, physical: str, task: str) -> None:
        """Claim a physical channel for a task (a channel belongs to one task at a time)."""
        owner = self.reserved.get(physical)
        if owner is not None and owner != task:
            raise _error(DaqError, f"The specified resource is reserved: {self.spec.name}/{physical} is used by "
                         f"task {owner!r}.", DAQmxErrors.PAL_RESOURCE_RESERVED, task)
        self.reserved[physical] = task

    def release(self, task: str) -> None:
        """Release every channel of a task."""
        self.reserved = {k: v for k, v in self.reserved.items() if v != task}

    # -- plant ----------------------------------------------------------------------------
    @property
    def plant_time_s(self) -> float:
        """Sample-clock time the plant has lived (s)."""
        return self.plant_samples / self._rate if self._rate else 0.0

    def prepare_plant(self, rate: float) -> None:
        """Build the plant for sample rate ``rate`` (Hz) if it has none at that rate: when the AI clock is
        configured, so that starting a task stays as quick as a driver's (the plant imports scipy.signal,
        seconds on a loaded machine, which would eat the queued output's margin)."""
        if self.plant is not None and self.plant.sample_rate_hz == rate:
            return
        from shaker_bridge.backends.sim import SIM_HOOKS, SimBackend, SimPlant

        t_now = self.plant_time_s
        self.plant = SimBackend(sample_rate_hz=rate, block_s=32.0 / rate, drive_limit_v=self.spec.ao_max_v,
                                ai_range_v=PLANT_RANGE_V, latency_blocks=0, seed=self.spec.seed,
                                plant=SimPlant(**{"adc_bits": ADC_BITS, **self.spec.plant}))
        self.plant_samples = round(t_now * rate)
        for ev in self.spec.events:
            if ev["name"] in SIM_HOOKS:
                params = {k: v for k, v in ev.items() if k not in ("name", "at_s")}
                self.plant.inject(ev["name"], float(ev["at_s"]), **params)

    def _connected(self, sensor: int, t_s: np.ndarray) -> np.ndarray:
        ok = np.ones(t_s.shape, bool)
        for ev in sorted(self.spec.events, key=lambda e: e["at_s"]):
            if ev["name"] in ("disconnect", "reconnect") and int(ev.get("channel", 1)) == sensor:
                ok = np.where(t_s >= ev["at_s"], ev["name"] == "reconnect", ok)
        return ok

    def _removal_s(self) -> float:
        return min((float(e["at_s"]) for e in self.spec.events if e["name"] == "device_removed"), default=math.inf)

    # -- task life cycle --------------------------------------------------------------------
    def ao_prewrite(self, task: Any, data: np.ndarray) -> None:
        """Samples written to an AO task that is not generating yet (they queue in its buffer)."""
        if self._pending_ao is not None and self._pending_ao is not task:
            self._pending_buffer = []
        self._pending_ao = task
        total = sum(len(b) for b in self._pending_buffer) + len(data)
        if total > task.output_buffer_size:
            raise _error(DaqWriteError, f"Write cannot be performed: {total} samples exceed the output buffer of "
                         f"{task.output_buffer_size}.", DAQmxErrors.SAMPLES_CAN_NOT_YET_BE_WRITTEN, task.name)
        self._pending_buffer.append(data.copy())

    def start_ao(self, task: Any) -> None:
        """Start (arm) an AO task: it generates on the AI sample clock once that runs."""
        buf = np.concatenate(self._pending_buffer) if self._pending_ao is task and self._pending_buffer \
            else np.zeros(0)
        if buf.size == 0 and task.regen_mode is RegenerationMode.DONT_ALLOW_REGENERATION:
            raise _error(DaqError, "Generation cannot be started because the output buffer is empty. Write data "
                         "before starting.", DAQmxErrors.OUTPUT_BUFFER_EMPTY, task.name)
        self._pending_ao, self._pending_buffer = None, []
        self._out = _Output(task, buf)
        self._out.running = True
        self._idle_v = 0.0

    def start_ai(self, task: Any) -> None:
        """Start the AI task: the sample clock runs from now."""
        if self._out is not None and self._out.task.clock_rate_hz != task.clock_rate_hz:
            raise _error(DaqError, "AO and AI rates differ on one sample clock.", DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                         task.name)
        self.prepare_plant(task.clock_rate_hz)
        self._ai_task = task
        self._rate = task.clock_rate_hz
        self._clocked = 0
        self._ai_data, self._ai_unread, self._ai_error = [], 0, None
        self._open_latched = None
        self._t0 = time.monotonic()
        seg = OutputSegment(self._rate, time.time(), self.plant_time_s)
        self.segments.append(seg)
        if self._log is not None:
            self._log.begin(seg)

    def stop_task(self, task: Any) -> None:
        """Stop a task: AO idles; stopping the AI task stops the clock."""
        if self._ai_task is not None:
            self._advance_to_now()
        if self._out is not None and self._out.task is task:
            self._idle_v = self._idle_value(self._out)
            self._out = None
        if self._ai_task is task:
            self._ai_task = None
            if self._log is not None:
                self._log.end(self._idle_v)

    @staticmethod
    def _idle_value(out: _Output) -> float:
        idle = out.task.idle_behavior
        return out.last_v if idle is AOIdleOutputBehavior.MAINTAIN_EXISTING_VALUE else 0.0

    # -- the clock --------------------------------------------------------------------------
    def _now_sample(self) -> int:
        if self.spec.clock == "on_demand":
            return self._clocked
        return int((time.monotonic() - self._t0) * self._rate)

    def _advance_to_now(self) -> None:
        self._advance(self._now_sample())

    def _advance_if_dry(self) -> None:
        """Advance to now only if the output may have run dry (or a removal is due) since the last advance:
        otherwise nothing observable has happened yet (saves computing the plant in small pieces)."""
        now = self._now_sample()
        due = bool(self._rate) and self._removal_s() <= self.plant_time_s + (now - self._clocked) / self._rate
        if self._out is None or self._out.queued() < now - self._clocked or self._out.error is not None or due:
            self._advance(now)

    def _advance(self, to: int) -> None:
        """Clock samples self._clocked .. to - 1: generate the output, run the plant, acquire the inputs."""
        n = to - self._clocked
        if n <= 0 or self._ai_task is None:
            return
        t = (self.plant_samples + np.arange(n)) / self._rate
        removal = self._removal_s()
        drive = self._generate(n)
        if t[-1] >= removal:
            drive[t >= removal] = 0.0
        wired = self._out is not None and self._out.task.ao_chans[0].physical_channel == \
            f"{self.spec.name}/{self.spec.drive_channel}"
        sensors, _truth = self.plant.plant_response(t, drive if wired else np.zeros(n))
        self.segments[-1].chunks.append(drive)
        if self._log is not None:
            self._log.append(drive)
        block = np.vstack([self._channel(ch, sensors, t) for ch in self._ai_task.ai_chans])
        self._ai_data.append(block)
        self._ai_unread += n
        self._clocked = to
        self.plant_samples += n
        self._open_now = tuple(ch.name for ch in self._ai_task.ai_chans
                               if ch.ai_open_chan_detect_enable and ch.sensor is not None
                               and not self._connected(ch.sensor, t[-1:])[0])
        if self._ai_unread > self._ai_task.input_buffer_size and self._ai_error is None:
            self._ai_error = _error(DaqReadError, "The application is not able to keep up with the hardware "
                                    "acquisition: attempted to read samples that are no longer available.",
                                    DAQmxErrors.SAMPLES_NO_LONGER_AVAILABLE, self._ai_task.name)
        if t[-1] >= removal:
            self.removed = True

    def _generate(self, n: int) -> np.ndarray:
        out = self._out
        if out is None or not out.running:
            return np.full(n, self._idle_v)
        res = np.empty(n)
        i = 0
        while i < n:
            if out.halted:
                res[i:] = self._idle_value(out)
                break
            if out.queue:
                q = out.queue[0]
                k = min(len(q), n - i)
                res[i:i + k] = q[:k]
                out.queue[0] = q[k:]
                if not len(out.queue[0]):
                    out.queue.pop(0)
                i += k
                out.last_v = float(res[i - 1])
                continue
            if out.task.regen_mode is RegenerationMode.ALLOW_REGENERATION and out.written.size:
                k = min(len(out.written) - out.regen_pos, n - i)
                res[i:i + k] = out.written[out.regen_pos:out.regen_pos + k]
                out.regen_pos = (out.regen_pos + k) % len(out.written)
                i += k
                out.last_v = float(res[i - 1])
                continue
            if out.task.underflow_behavior is UnderflowBehavior.PAUSE_UNTIL_DATA_AVAILABLE:
                res[i:] = self._idle_value(out)
                break
            out.halted = True
            out.error = _error(DaqWriteError, "The generation has stopped to prevent the regeneration of old "
                               "samples. Your application was unable to write samples to the background buffer "
                               "fast enough to prevent old samples from being regenerated.",
                               DAQmxErrors.GEN_STOPPED_TO_PREVENT_REGEN_OF_OLD_SAMPLES, out.task.name)
        return res

    def _channel(self, ch: Any, sensors: np.ndarray, t: np.ndarray) -> np.ndarray:
        """One AI channel's volts: the wired sensor through excitation, coupling, range and the 24-bit ADC."""
        n = len(t)
        v = np.zeros(n)
        if ch.sensor is not None:
            excited = (ch.ai_excit_src is ExcitationSource.INTERNAL and ch.ai_excit_val > 0
                       and ch.ai_excit_voltage_or_current is ExcitationVoltageOrCurrent.USE_CURRENT)
            plugged = self._connected(ch.sensor, t)
            if excited:
                v = sensors[ch.sensor].copy()
                if ch.ai_coupling is Coupling.AC:
                    v -= self.plant.plant.dc_offset_v[ch.sensor]
                elif ch.ai_coupling is Coupling.DC:
                    v += IEPE_BIAS_V
            dc_open = IEPE_COMPLIANCE_V if excited and ch.ai_coupling is Coupling.DC else 0.0
            v = np.where(plugged, v, dc_open)
            if ch.ai_coupling is Coupling.GND:
                v = np.zeros(n)
        v = v + INPUT_NOISE_V * self._rng.standard_normal(n)
        lsb = (ch.ai_max - ch.ai_min) / 2**ADC_BITS
        return np.clip(np.round(v / lsb) * lsb, ch.ai_min, ch.ai_max)

    # -- streams ----------------------------------------------------------------------------
    def write(self, task: Any, data: np.ndarray, timeout_s: float) -> int:
        """Queue samples for an AO task (blocking while its buffer is full, up to the timeout)."""
        with self.lock:
            self.check_present(task.name)
            if self._out is None or self._out.task is not task:
                self.ao_prewrite(task, data)
                return len(data)
        deadline = time.monotonic() + (math.inf if timeout_s < 0 else timeout_s)
        while True:
            with self.lock:
                out = self._out
                if out is not None and out.task is task and out.queued() + len(data) > task.output_buffer_size:
                    self._advance_to_now()  # the device generates (frees room) while the writer waits
                else:
                    self._advance_if_dry()
                self.check_present(task.name)
                out = self._out
                if out is None or out.task is not task:
                    raise _error(DaqWriteError, "The task stopped while writing.", DAQmxErrors.INVALID_TASK,
                                 task.name)
                if out.error is not None:
                    raise out.error
                if out.queued() + len(data) <= task.output_buffer_size:
                    out.queue.append(data.copy())
                    out.written = np.concatenate([out.written, data])[-task.output_buffer_size:]
                    out.regen_pos = 0
                    return len(data)
                if self.spec.clock == "on_demand" or time.monotonic() >= deadline:
                    raise _error(DaqWriteError, "Some or all of the samples to write could not be written to the "
                                 "buffer yet: the buffer is full.", DAQmxErrors.SAMPLES_CAN_NOT_YET_BE_WRITTEN,
                                 task.name)
            time.sleep(0.001)

    def read(self, task: Any, n: int, timeout_s: float) -> np.ndarray:
        """Read n samples per channel of the AI task (waiting for them on the realtime clock)."""
        deadline = time.monotonic() + (math.inf if timeout_s < 0 else timeout_s)
        while True:
            with self.lock:
                self.check_present(task.name)
                if self._ai_task is not task:
                    raise _error(DaqReadError, "The AI task is not running.",
                                 DAQmxErrors.CANNOT_READ_WHEN_AUTO_START_FALSE_AND_TASK_NOT_RUNNING_OR_COMMITTED,
                                 task.name)
                if self.spec.clock == "on_demand":
                    self._advance(self._clocked + max(0, n - self._ai_unread))
                else:
                    self._advance_to_now()
                self.check_present(task.name)
                if self._ai_error is not None:
                    raise self._ai_error
                if self._ai_unread >= n:
                    return self._take(n)
                if time.monotonic() >= deadline:
                    raise _error(DaqReadError, "Some or all of the samples requested have not yet been acquired.",
                                 DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE, task.name)
                wait = (n - self._ai_unread) / self._rate
            time.sleep(min(max(wait, 0.0005), 0.05, max(0.0, deadline - time.monotonic()) + 0.0005))

    def _take(self, n: int) -> np.ndarray:
        data = np.concatenate(self._ai_data, axis=1)
        head, rest = data[:, :n], data[:, n:]
        self._ai_data = [rest] if rest.shape[1] else []
        self._ai_unread -= n
        return head

    def open_channels(self) -> tuple[str, ...]:
        """Names of the AI channels whose open-channel detection fires now."""
        with self.lock:
            return self._open_now  # as of the newest samples clocked (a read has just advanced the clock)


_DEVICES: dict[str, EmulatedDevice] | None = None
_LOCK = threading.Lock()


def configure(specs: list[DeviceSpec] | tuple[DeviceSpec, ...]) -> dict[str, EmulatedDevice]:
    """Replace the emulated devices (in-process use); returns them by name."""
    global _DEVICES
    with _LOCK:
        _DEVICES = {s.name: EmulatedDevice(s) for s in specs}
        return _DEVICES


def load_config(path: str | Path) -> list[DeviceSpec]:
    """Device specs from a YAML file ``devices: [...]``."""
    raw = yaml.safe_load(Path(path).read_text()) or {}
    return [DeviceSpec.from_dict(d) for d in raw.get("devices", [])]


def devices() -> dict[str, EmulatedDevice]:
    """The emulated devices: as configured, else from the file in $SPINNER_LAB_NIDAQMX_EMULATOR, else one Dev1."""
    if _DEVICES is None:
        path = os.environ.get(CONFIG_ENV)
        configure(load_config(path) if path else [DeviceSpec()])
    return _DEVICES


def device(name: str, task: str = "") -> EmulatedDevice:
    """The emulated device called ``name`` (DaqError INVALID_DEVICE_ID if there is none)."""
    dev = devices().get(name.lstrip("/"))
    if dev is None:
        raise _error(DaqError, f"Device identifier is invalid: {name!r}. Devices: {sorted(devices())}.",
                     DAQmxErrors.INVALID_DEVICE_ID, task)
    return dev
