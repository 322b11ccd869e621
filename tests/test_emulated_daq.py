"""The project's real NI-DAQmx backend against the emulated nidaqmx (tests/emulation) closing the loop through
the simulated plant: the emulator's driver behaviour, then ramps, holding, faults and commissioning on physics.

In-process (the emulated package replaces ``nidaqmx`` for each test); the on-demand clock
unless a test needs wall-clock behaviour (underflow, timeouts).
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import time

import numpy as np
import pytest
from emulated_daq import EMULATION_DIR, emulated_nidaqmx
from shaker_bridge.backends.base import BackendError, BackendStallError
from shaker_bridge.commissioning import CommissioningAborted, CommissionSettings, commission
from shaker_bridge.config import build_config
from shaker_bridge.controller import ShakerController
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from shaker_bridge.faults import FaultCode
from shaker_bridge.safety import FaradayTable, SafetyCeiling
from shaker_bridge.states import ShakerState

ON_DEMAND = {"clock": "on_demand"}


def _backend(**kw):
    from shaker_bridge.backends.nidaqmx_backend import NidaqmxBackend

    return NidaqmxBackend(**kw)


def _controller(emu, **backend_kw):
    b = _backend(**backend_kw)
    plant_sens = emu.devices()["Dev1"].spec.seed  # the plant is built at start; its seed fixes the sensitivities
    from shaker_bridge.backends.sim import SimBackend

    cert = SimBackend(seed=plant_sens).true_sensitivity_v_per_g  # the sensors' calibration certificates
    ctl = ShakerController(b, build_config(b, calibration_v_per_g=cert, drive_map_path=DEFAULT_SIM_MAP,
                                           ramp_g_s=2.0))
    ctl.start()
    return ctl, b


def _steps(ctl, duration_s):
    return [ctl.step() for _ in range(round(duration_s / ctl.dt_s))]


def test_emulated_names_exist_in_the_real_nidaqmx_api():
    """Every class, method and property the emulator offers has the same name in nidaqmx 1.7 (read without it)."""
    emulated = {
        "nidaqmx.task.channels": ("AIChannel", ["ai_excit_src", "ai_excit_voltage_or_current", "ai_excit_val",
                                                "ai_coupling", "ai_open_chan_detect_enable", "ai_min", "ai_max"]),
        "nidaqmx.task.channels._ao_channel": ("AOChannel", ["ao_idle_output_behavior", "ao_min", "ao_max"]),
        "nidaqmx.task._timing": ("Timing", ["cfg_samp_clk_timing", "samp_clk_rate", "samp_clk_underflow_behavior"]),
        "nidaqmx.task._in_stream": ("InStream", ["num_chans", "open_chans_exist", "open_chans"]),
        "nidaqmx.task._out_stream": ("OutStream", ["num_chans", "regen_mode", "output_buf_size"]),
        "nidaqmx.task": ("Task", ["start", "stop", "close", "is_task_done", "name", "channel_names"]),
        "nidaqmx.task.collections": ("AIChannelCollection", ["add_ai_voltage_chan"]),
        "nidaqmx.task.collections._ao_channel_collection": ("AOChannelCollection", ["add_ao_voltage_chan"]),
        "nidaqmx.stream_writers": ("AnalogSingleChannelWriter", ["write_many_sample", "auto_start"]),
        "nidaqmx.stream_readers": ("AnalogMultiChannelReader", ["read_many_sample"]),
        "nidaqmx.system": ("Device", ["product_type", "serial_num", "is_simulated", "ai_physical_chans",
                                      "ao_physical_chans"]),
    }
    code = ("import importlib, json, sys\nmissing = []\n"
            f"for mod, (cls, names) in {emulated!r}.items():\n"
            "    c = getattr(importlib.import_module(mod), cls)\n"
            "    missing += [f'{mod}.{cls}.{n}' for n in names if not hasattr(c, n)]\n"
            "print(json.dumps(missing))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd="/")
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
    with emulated_nidaqmx(ON_DEMAND):
        import nidaqmx

        assert nidaqmx.__file__.startswith(str(EMULATION_DIR))
        import nidaqmx.constants as c

        assert c.__file__ != "" and not c.__file__.startswith(str(EMULATION_DIR))  # NI's own enums and errors


def test_backend_reads_the_device_identity_flagged_simulated():
    with emulated_nidaqmx({**ON_DEMAND, "product_type": "EMU-4431", "serial_num": 0x01ABCDEF}):
        info = _backend().device_info()
    assert info == {"backend": "nidaqmx", "device": "Dev1", "product_type": "EMU-4431", "serial_num": "0x01ABCDEF",
                    "simulated": True}


def test_unknown_device_or_channel_fails_at_construction_with_the_ni_error():
    with emulated_nidaqmx(ON_DEMAND):
        with pytest.raises(BackendError, match=r"(?s)Device identifier is invalid.*-200220"):
            _backend(device="Dev9")
        with pytest.raises(BackendError, match=r"(?s)does not exist.*-200170"):
            _backend(ai_channels=("ai0", "ai7"))


def test_without_iepe_excitation_or_with_dc_coupling_the_sensors_read_nothing_useful():
    """The backend's IEPE settings matter: unpowered sensors are silent, DC coupling reads the 11 V bias."""
    with emulated_nidaqmx(ON_DEMAND):
        import nidaqmx
        from nidaqmx.constants import AcquisitionType, Coupling, ExcitationSource, ExcitationVoltageOrCurrent

        def read(excite: bool, coupling) -> np.ndarray:
            with nidaqmx.Task() as t:
                ch = t.ai_channels.add_ai_voltage_chan("Dev1/ai0", min_val=-10.0, max_val=10.0)
                if excite:
                    ch.ai_excit_src = ExcitationSource.INTERNAL
                    ch.ai_excit_voltage_or_current = ExcitationVoltageOrCurrent.USE_CURRENT
                    ch.ai_excit_val = 0.004
                ch.ai_coupling = coupling
                t.timing.cfg_samp_clk_timing(10_000.0, sample_mode=AcquisitionType.CONTINUOUS, samps_per_chan=5000)
                t.start()
                data = np.zeros((1, 1000))
                nidaqmx.stream_readers.AnalogMultiChannelReader(t.in_stream).read_many_sample(data, 1000)
                return data[0]

        live = read(True, Coupling.AC)
        assert 0.0002 < live.std() < 0.001  # sensor noise (3 mg at 0.1 V/g)
        assert read(False, Coupling.AC).std() < 1e-5
        assert np.all(read(True, Coupling.DC) == 10.0)  # the 11 V IEPE bias clips the +/-10 V input
        with nidaqmx.Task() as t:
            ch = t.ai_channels.add_ai_voltage_chan("Dev1/ai0")
            with pytest.raises(AttributeError):
                ch.ai_exict_src = ExcitationSource.INTERNAL  # a typo fails as on the real __slots__ classes
            with pytest.raises(TypeError):
                ch.ai_coupling = "AC"
            reader = nidaqmx.stream_readers.AnalogMultiChannelReader(t.in_stream)
            with pytest.raises(ctypes.ArgumentError):
                reader.read_many_sample(np.zeros((1, 10), np.float32), 10)


def test_allowed_regeneration_replays_old_samples_and_a_held_idle_keeps_dc_on_the_amplifier():
    """What the backend's AO settings prevent: with NI's defaults an underflow replays the buffer and a stopped
    task holds its last value; with the backend's settings the output halts at zero and the next write fails."""
    with emulated_nidaqmx(ON_DEMAND) as emu:
        import nidaqmx
        from nidaqmx.constants import AcquisitionType, AOIdleOutputBehavior, RegenerationMode, UnderflowBehavior

        def run(backend_settings: bool) -> tuple[np.ndarray, int | None]:
            code = None
            with nidaqmx.Task() as ai, nidaqmx.Task() as ao:
                ai.ai_channels.add_ai_voltage_chan("Dev1/ai0")
                ai.timing.cfg_samp_clk_timing(1000.0, sample_mode=AcquisitionType.CONTINUOUS, samps_per_chan=100)
                ch = ao.ao_channels.add_ao_voltage_chan("Dev1/ao0")
                ao.timing.cfg_samp_clk_timing(1000.0, source="/Dev1/ai/SampleClock",
                                              sample_mode=AcquisitionType.CONTINUOUS, samps_per_chan=100)
                if backend_settings:
                    ch.ao_idle_output_behavior = AOIdleOutputBehavior.ZERO_VOLTS
                    ao.out_stream.regen_mode = RegenerationMode.DONT_ALLOW_REGENERATION
                    ao.timing.samp_clk_underflow_behavior = UnderflowBehavior.HALT_OUTPUT_AND_ERROR
                w = nidaqmx.stream_writers.AnalogSingleChannelWriter(ao.out_stream, auto_start=False)
                w.write_many_sample(np.linspace(0.1, 1.0, 100))
                ao.start()
                ai.start()
                r = nidaqmx.stream_readers.AnalogMultiChannelReader(ai.in_stream)
                r.read_many_sample(np.zeros((1, 250)), 250)  # 150 samples beyond what was written
                try:
                    w.write_many_sample(np.zeros(100))
                except nidaqmx.DaqError as exc:
                    code = exc.error_code
                ao.stop()
                r.read_many_sample(np.zeros((1, 50)), 50)
            return emu.devices()["Dev1"].segments[-1].samples_v, code

        default, code = run(False)
        assert code is None and np.array_equal(default[100:200], default[:100])  # old samples played again
        assert default[-1] == default[249] != 0.0  # stopped: the last value stays on the amplifier
        safe, code = run(True)
        assert code == -200290 and np.all(safe[100:] == 0.0)


def test_a_late_write_underflows_halts_the_drive_at_zero_and_the_controller_faults():
    """Realtime clock: a control loop that stops feeding blocks for longer than its queue underflows the DAQ."""
    with emulated_nidaqmx({"clock": "realtime"}) as emu:
        ctl, b = _controller(emu, latency_blocks=4)  # 0.2 s of margin: this machine is shared
        assert ctl.set_drive(90.0, 0.5)[0]
        recs = _steps(ctl, 0.6)
        assert recs[-1].fault is FaultCode.NONE and recs[-1].drive_v > 0.1
        time.sleep(0.5)
        rec = ctl.step()
        assert rec.fault is FaultCode.DAQ_ERROR and "-200290" in rec.fault_reason
        seg = emu.devices()["Dev1"].segments[-1]
        v = seg.samples_v
        halt = len(v) - np.flatnonzero(np.abs(v[::-1]) > 0)[0]
        assert np.all(v[halt:] == 0.0) and len(v) - halt > 0.1 * b.sample_rate_hz  # zero since the underflow
        recs = _steps(ctl, 0.3)  # the controller restarts the DAQ with zeros queued and stays latched
        assert all(r.state is ShakerState.FAULT for r in recs)
        b.close()


def test_a_read_timeout_is_a_daq_stall():
    with emulated_nidaqmx({"clock": "realtime"}):
        b = _backend(timeout_s=0.01)
        b.start()
        with pytest.raises(BackendStallError, match=r"(?s)-200284"):
            b.exchange(np.zeros(b.block_size))  # a 0.05 s block cannot arrive within 0.01 s
        b.close()


def test_controller_ramps_and_holds_on_the_real_backend_then_a_removed_device_faults():
    with emulated_nidaqmx({**ON_DEMAND, "seed": 4, "events": [{"name": "device_removed", "at_s": 4.0}]}) as emu:
        ctl, b = _controller(emu)
        assert ctl.set_drive(90.0, 0.8)[0]
        recs = _steps(ctl, 3.5)
        holding = [r for r in recs if r.state is ShakerState.HOLDING]
        assert len(holding) > 20
        assert np.mean([r.gamma_meas_g for r in holding[-10:]]) == pytest.approx(0.8, rel=0.002)
        true_vpg = emu.devices()["Dev1"].plant.true_drive_per_g(90.0, ctl.t_s, holding[-1].drive_v)
        assert holding[-1].drive_v / true_vpg == pytest.approx(0.8, rel=0.01)  # the platform really moves 0.8 g
        recs = _steps(ctl, 1.0)
        assert recs[-1].state is ShakerState.FAULT and recs[-1].fault is FaultCode.DAQ_ERROR
        assert "-201003" in recs[-1].fault_reason
        b.close()


@pytest.mark.parametrize(("event", "code"), [
    ({"name": "disconnect", "at_s": 2.5, "channel": 1}, FaultCode.ACCEL_OPEN),
    ({"name": "gain_surge", "at_s": 2.5, "fraction": 0.5}, FaultCode.CEILING),
])
def test_a_fault_of_the_rig_cuts_the_drive_within_0p2_s(event, code):
    with emulated_nidaqmx({**ON_DEMAND, "events": [event]}) as emu:
        ctl, b = _controller(emu)
        assert ctl.set_drive(90.0, 1.5)[0]
        recs = _steps(ctl, 4.0)
        b.close()
    fault = next(r for r in recs if r.state is ShakerState.FAULT)
    assert fault.fault is code
    v = emu.devices()["Dev1"].segments[-1].samples_v
    fs = b.sample_rate_hz
    after = v[round((event["at_s"] + 0.2) * fs):]
    assert np.max(np.abs(v[round(2.0 * fs):round(2.4 * fs)])) > 1.0 and np.max(np.abs(after)) < 1e-6


def test_commissioning_recovers_the_plants_drive_per_g_to_0p5_percent_and_refuses_a_disconnected_sensor():
    f_hz = tuple(float(f) for f in np.arange(20.0, 201.0, 30.0))
    with emulated_nidaqmx({**ON_DEMAND, "seed": 7}) as emu:
        b = _backend()
        b.start()
        dev = emu.devices()["Dev1"]
        ceiling = SafetyCeiling(FaradayTable.load())
        result = commission(b, CommissionSettings(f_hz=f_hz), dev.plant.true_calibration(), ceiling)
        b.close()
        assert [p.f_hz for p in result.points] == [f for f in f_hz if f != 50.0]  # the mains line is skipped
        err = [p.drive_per_g_v_per_g / dev.plant.true_drive_per_g(p.f_hz, p.t_s, p.drive_v) - 1 for p in result.points]
        assert np.max(np.abs(err)) < 0.005, err
        assert result.summary()["max_amplitude_disagreement"] < 0.01 and result.noise_floor_g[0] > 1e-3
        assert np.max(np.abs(dev.segments[-1].samples_v[-b.block_size:])) == 0.0
    for at_s in (0.0, 3.0):  # unplugged from the start, or during the sweep
        with emulated_nidaqmx({**ON_DEMAND, "events": [{"name": "disconnect", "at_s": at_s, "channel": 0}]}) as emu:
            b = _backend()
            b.start()
            with pytest.raises(CommissioningAborted, match="ACCEL_OPEN") as info:
                commission(b, CommissionSettings(f_hz=f_hz), emu.devices()["Dev1"].plant.true_calibration(),
                           SafetyCeiling(FaradayTable.load()))
            b.close()
            v = emu.devices()["Dev1"].segments[-1].samples_v
            taper = round(0.02 * b.sample_rate_hz)  # abort_s: the drive is at zero this soon after the fault
            assert np.max(np.abs(v[-2 * b.block_size + taper:])) == 0.0 and len(info.value.points) < len(f_hz)
