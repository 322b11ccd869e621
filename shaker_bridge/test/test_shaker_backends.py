"""Backend contract: the same conformance checks on the sim and on the NI-DAQmx backend.

The NI-DAQmx backend runs against a fake ``nidaqmx`` namespace that only records
calls (real nidaqmx constants and errors); nothing here touches real hardware.
"""

from __future__ import annotations

import types

import nidaqmx.constants as ni_const
import nidaqmx.errors as ni_errors
import numpy as np
import pytest
from shaker_bridge.backends import BackendError, DaqUnavailableError, make_backend
from shaker_bridge.backends import nidaqmx_backend as nib
from shaker_bridge.backends.sim import SIM_HOOKS, SimBackend


class Recorder:
    """Records attribute sets and calls under a dotted path."""

    def __init__(self, log: list, path: str) -> None:
        object.__setattr__(self, "_log", log)
        object.__setattr__(self, "_path", path)

    def __getattr__(self, name: str) -> Recorder:
        return Recorder(self._log, f"{self._path}.{name}")

    def __setattr__(self, name: str, value) -> None:
        self._log.append(("set", f"{self._path}.{name}", value))

    def __call__(self, *args, **kwargs) -> Recorder:
        self._log.append(("call", self._path, args, kwargs))
        return Recorder(self._log, f"{self._path}()")


def fake_nidaqmx(log: list) -> types.SimpleNamespace:
    count = [0]

    class FakeTask:
        def __init__(self) -> None:
            name = f"task{count[0]}"
            count[0] += 1
            self.name = name
            for attr in ("ai_channels", "ao_channels", "timing", "out_stream"):
                setattr(self, attr, Recorder(log, f"{name}.{attr}"))
            self.in_stream = types.SimpleNamespace(open_chans_exist=False, open_chans=[])

        def start(self) -> None:
            log.append(("call", f"{self.name}.start", (), {}))

        def stop(self) -> None:
            log.append(("call", f"{self.name}.stop", (), {}))

        def close(self) -> None:
            log.append(("call", f"{self.name}.close", (), {}))

    class Writer:
        def __init__(self, stream, auto_start=True) -> None:
            log.append(("call", "writer", (auto_start,), {}))

        def write_many_sample(self, data, timeout=10.0) -> None:
            log.append(("write", np.asarray(data).copy()))

    class Reader:
        def __init__(self, stream) -> None:
            pass

        def read_many_sample(self, data, number_of_samples_per_channel, timeout=10.0) -> None:
            data[:] = 0.0

    return types.SimpleNamespace(
        Task=FakeTask, constants=ni_const, errors=ni_errors,
        stream_readers=types.SimpleNamespace(AnalogMultiChannelReader=Reader),
        stream_writers=types.SimpleNamespace(AnalogSingleChannelWriter=Writer),
    )


@pytest.fixture
def fake_log(monkeypatch) -> list:
    log: list = []
    monkeypatch.setattr(nib, "_import_nidaqmx", lambda: fake_nidaqmx(log))
    return log


def check_conformance(backend) -> None:
    n = backend.block_size
    backend.start()
    assert backend.time_s == 0.0 and backend.next_write_sample == backend.latency_blocks * n
    b0 = backend.exchange(np.zeros(n))
    b1 = backend.exchange(0.5 * np.sin(np.arange(n) * 0.05))
    assert b0.samples_v.shape == (2, n) and b1.samples_v.shape == (2, n)
    assert (b0.start_sample, b1.start_sample) == (0, n)
    assert backend.time_s == pytest.approx(2 * backend.block_s)
    assert backend.next_write_sample == (2 + backend.latency_blocks) * n
    assert len(b1.ai_range_v) == 2 and min(b1.ai_range_v) > 0
    with pytest.raises(ValueError, match="shape"):
        backend.exchange(np.zeros(n + 1))
    with pytest.raises(ValueError, match="drive_limit_v"):
        backend.exchange(np.full(n, 2 * backend.drive_limit_v))
    backend.stop()
    with pytest.raises(BackendError, match="not running"):
        backend.exchange(np.zeros(n))


@pytest.mark.parametrize("name", ["sim", "nidaqmx"])
def test_backends_pass_the_same_conformance_checks(name, fake_log):
    check_conformance(make_backend(name, sample_rate_hz=10_000.0, block_s=0.05, drive_limit_v=10.0))


def test_nidaqmx_without_driver_fails_at_construction_with_clear_error():
    with pytest.raises(DaqUnavailableError, match="NI-DAQmx") as info:
        make_backend("nidaqmx")
    assert isinstance(info.value.__cause__, ni_errors.DaqNotFoundError)
    assert "--backend sim" in str(info.value)


def test_nidaqmx_tasks_use_no_regeneration_halt_on_underflow_zero_idle_one_clock(fake_log):
    backend = make_backend("nidaqmx", device="DevX")
    sets = {(path.split(".", 1)[0], path.rsplit(".", 1)[1]): value for kind, path, *rest in fake_log
            if kind == "set" for value in rest[:1]}
    ao = next(p.split(".")[0] for k, p, *_ in fake_log if k == "call" and "add_ao_voltage_chan" in p)
    ai = next(p.split(".")[0] for k, p, *_ in fake_log if k == "call" and "add_ai_voltage_chan" in p)
    assert sets[(ao, "regen_mode")] == ni_const.RegenerationMode.DONT_ALLOW_REGENERATION
    assert sets[(ao, "samp_clk_underflow_behavior")] == ni_const.UnderflowBehavior.HALT_OUTPUT_AND_ERROR
    assert sets[(ao, "ao_idle_output_behavior")] == ni_const.AOIdleOutputBehavior.ZERO_VOLTS
    assert sets[(ai, "ai_open_chan_detect_enable")] is True
    assert sets[(ai, "ai_excit_src")] == ni_const.ExcitationSource.INTERNAL
    clocks = [kw for k, p, *rest in fake_log if k == "call" and p.endswith("cfg_samp_clk_timing") for kw in rest[1:2]]
    assert {"source": "/DevX/ai/SampleClock"}.items() <= clocks[1].items()
    assert sum(1 for k, p, *_ in fake_log if k == "call" and "add_ai_voltage_chan" in p) == 2
    backend.start()
    order = [p for k, p, *_ in fake_log if k == "call" and p.endswith(".start")]
    assert order == [f"{ao}.start", f"{ai}.start"]  # AO armed first, waits for the AI clock
    writes = [e for e in fake_log if e[0] == "write"]
    assert len(writes) == backend.latency_blocks and not np.any(writes[0][1])


def test_sim_plays_drive_after_latency_and_is_seeded():
    runs = []
    for _ in range(2):
        sim = SimBackend(seed=5, latency_blocks=2)
        sim.start()
        n = sim.block_size
        blocks = [sim.exchange(np.full(n, 0.1) * (k == 0)) for k in range(3)]
        runs.append(blocks)
    played = [b.truth["drive_v"] for b in runs[0]]
    assert not np.any(played[0]) and not np.any(played[1]) and np.all(played[2] == 0.1)
    assert np.array_equal(runs[0][2].samples_v, runs[1][2].samples_v)
    assert SimBackend(seed=6).true_sensitivity_v_per_g != SimBackend(seed=5).true_sensitivity_v_per_g


def test_sim_hooks_are_named_and_validated():
    sim = SimBackend()
    assert {"accel_loss", "accel_disagree", "adc_clip", "daq_stall", "gain_step"} <= set(SIM_HOOKS)
    with pytest.raises(ValueError, match="unknown sim hook"):
        sim.inject("meteor", 1.0)
    with pytest.raises(ValueError, match="no parameter"):
        sim.inject("gain_step", 1.0, size=2.0)
