"""Controller against the simulated plant: holding, calibration bias, commands, every fault of issue 5."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from shaker_bridge.estimator import SensorCalibration
from shaker_bridge.faults import FaultCode, FaultLimits, Warn
from shaker_bridge.states import ShakerState
from shaker_test_helpers import make_controller, run_for

F_HZ = 90.0


def _hold(ctl, gamma_g=1.6, t_max=4.0):
    ok, reason = ctl.set_drive(F_HZ, gamma_g)
    assert ok, reason
    recs = []
    for _ in range(round(t_max / ctl.dt_s)):
        recs += run_for(ctl, ctl.dt_s)
        if recs[-1][0].state is ShakerState.HOLDING:
            return recs
    raise AssertionError(f"never reached HOLDING; last {recs[-1][0]}")


def test_ramps_from_rest_and_holds_true_acceleration_at_set_point():
    ctl, _ = make_controller(seed=1)
    recs = _hold(ctl) + run_for(ctl, 1.5)
    holding = [st for st, _ in recs if st.state is ShakerState.HOLDING]
    err = np.array([st.gamma_true_g / st.gamma_set_g - 1.0 for st in holding])
    assert len(holding) > 20 and np.max(np.abs(err)) < 1e-3
    assert recs[0][0].state is ShakerState.RAMPING and recs[0][0].gamma_set_g < 0.1


def test_wrong_calibration_biases_true_gamma_by_the_calibration_error():
    _, sim = make_controller(seed=2)
    s1, s2 = sim.true_sensitivity_v_per_g
    wrong = SensorCalibration((0.97 * s1, 0.97 * s2))  # both believed 3 % less sensitive than they are
    ctl, _ = make_controller(seed=2, calibration=wrong)
    recs = _hold(ctl) + run_for(ctl, 1.0)
    true = np.mean([st.gamma_true_g for st, _ in recs[-10:]])
    meas = np.mean([st.gamma_meas_g for st, _ in recs[-10:]])
    assert meas == pytest.approx(1.6, rel=5e-4)
    assert true == pytest.approx(0.97 * 1.6, rel=5e-4)  # measured = true / 0.97, held at the set point


def test_set_point_above_ceiling_or_outside_map_is_refused_with_reason():
    ctl, _ = make_controller()
    ok, reason = ctl.set_drive(70.0, 1.3)
    assert not ok and "ceiling" in reason
    ok, reason = ctl.set_drive(500.0, 0.5)
    assert not ok and "outside" in reason
    assert ctl.state is ShakerState.IDLE


def test_stop_ramps_to_zero_in_about_two_seconds_then_idle():
    ctl, _ = make_controller()
    _hold(ctl, 1.0)
    ctl.stop()
    recs = run_for(ctl, 2.5)
    states = [st.state for st, _ in recs]
    t_idle = next(st.t_s for st, _ in recs if st.state is ShakerState.IDLE) - recs[0][0].t_s
    assert 1.8 <= t_idle <= 2.3 and states[-1] is ShakerState.IDLE
    amps = [st.drive_v for st, _ in recs]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(amps)) and amps[-1] == 0.0


def test_frequency_change_drops_to_half_switches_and_reconverges():
    ctl, _ = make_controller()
    _hold(ctl, 1.0)
    assert ctl.set_drive(110.0, 1.2)[0]
    recs = run_for(ctl, 4.0)
    first_new = next(i for i, (st, _) in enumerate(recs) if st.frequency_hz == 110.0)
    assert recs[first_new][0].gamma_set_g == pytest.approx(0.5, abs=0.03)
    assert all(st.state is not ShakerState.HOLDING for st, _ in recs[:first_new])
    assert recs[-1][0].state is ShakerState.HOLDING
    assert recs[-1][0].gamma_true_g == pytest.approx(1.2, rel=2e-3)


def test_gain_step_is_a_disturbance_corrected_without_fault():
    ctl, sim = make_controller(seed=3)
    _hold(ctl)
    sim.inject("gain_step", ctl.t_s + 0.1)
    recs = run_for(ctl, 1.2)
    assert all(st.fault is FaultCode.NONE for st, _ in recs)
    assert max(st.gamma_true_g for st, _ in recs) > 1.6 * 1.01
    assert abs(recs[-1][0].gamma_true_g / 1.6 - 1) < 2e-3


def test_drive_saturation_warns_and_never_claims_holding():
    ctl, _ = make_controller(drive_limit_v=1.0)
    assert ctl.set_drive(F_HZ, 1.6)[0]
    recs = run_for(ctl, 3.0)
    assert any(Warn.DRIVE_SATURATION in st.warnings for st, _ in recs)
    assert all(st.state is not ShakerState.HOLDING for st, _ in recs)
    assert max(st.drive_v for st, _ in recs) <= 1.0 and recs[-1][0].fault is FaultCode.NONE


def _assert_fault_reaction(ctl, recs, t_fault, a0, code):
    """Fault `code` detected, FAULT latched, never HOLDING, played drive < 1 % of a0 from t_fault + 0.2 s."""
    fault_recs = [st for st, _ in recs if st.fault is not FaultCode.NONE]
    assert fault_recs, "no fault detected"
    assert recs[-1][0].fault is code, recs[-1][0]
    assert fault_recs[0].fault_reason
    t_det = fault_recs[0].t_s
    assert t_det - t_fault <= 0.2
    assert all(st.state is ShakerState.FAULT for st, _ in recs if st.t_s >= t_det)
    assert all(st.state is not ShakerState.HOLDING for st, _ in recs if st.fault is not FaultCode.NONE)
    late = [d[max(0, round((t_fault + 0.2 - (st.t_s - ctl.dt_s)) * ctl.fs)):] for st, d in recs
            if d is not None and st.t_s > t_fault + 0.2]
    assert late and max(np.max(np.abs(x), initial=0.0) for x in late) < 0.01 * a0


@pytest.mark.parametrize(
    ("hook", "params", "code"),
    [
        ("accel_loss", {}, FaultCode.ACCEL_LOSS),
        ("accel_open", {}, FaultCode.ACCEL_OPEN),
        ("adc_clip", {}, FaultCode.ADC_CLIP),
        ("open_loop", {}, FaultCode.OPEN_LOOP),
        ("accel_disagree", {}, FaultCode.SENSOR_DISAGREE),
        ("accel_polarity", {}, FaultCode.SENSOR_POLARITY),
        ("gain_surge", {}, FaultCode.CEILING),
        ("daq_error", {}, FaultCode.DAQ_ERROR),
    ],
)
def test_injected_fault_cuts_drive_within_0p2_s_and_latches(hook, params, code):
    ctl, sim = make_controller(seed=4)
    a0 = _hold(ctl, 1.6 if hook == "gain_surge" else 1.0)[-1][0].drive_v
    t_fault = ctl.t_s + 0.0237
    sim.inject(hook, t_fault, **params)
    recs = run_for(ctl, 0.6)
    _assert_fault_reaction(ctl, recs, t_fault, a0, code)
    ok, reason = ctl.set_drive(F_HZ, 1.0)
    assert not ok and "reset" in reason


def test_daq_stall_faults_and_output_is_halted():
    ctl, sim = make_controller(seed=4)
    a0 = _hold(ctl, 1.0)[-1][0].drive_v
    t_fault = ctl.t_s + 0.01
    sim.inject("daq_stall", t_fault, duration_s=0.2)
    recs = run_for(ctl, 0.8)
    _assert_fault_reaction(ctl, recs, t_fault, a0, FaultCode.DAQ_STALL)
    assert "stall" in recs[-1][0].fault_reason
    assert ctl.reset_fault()[0] and ctl.state is ShakerState.IDLE
    assert ctl.set_drive(F_HZ, 0.5)[0]


def test_lost_heartbeat_faults():
    ctl, _ = make_controller(limits=FaultLimits(heartbeat_timeout_s=0.3))
    a0 = _hold(ctl, 1.0)[-1][0].drive_v
    t_last = ctl.t_s
    recs = run_for(ctl, 0.8, heartbeat=False)
    _assert_fault_reaction(ctl, recs, t_last + 0.3, a0, FaultCode.HEARTBEAT_LOST)


def test_abort_cuts_drive_within_0p2_s_and_reset_returns_to_idle():
    ctl, _ = make_controller()
    a0 = _hold(ctl, 1.0)[-1][0].drive_v
    t_abort = ctl.t_s
    ctl.abort("operator")
    recs = run_for(ctl, 0.5)
    _assert_fault_reaction(ctl, recs, t_abort, a0, FaultCode.ABORT)
    assert recs[-1][0].fault_reason == "operator"
    assert ctl.reset_fault() == (True, "fault reset") and ctl.state is ShakerState.IDLE


def test_faraday_onset_is_indicated_and_can_fault():
    ctl, sim = make_controller(seed=5)
    _hold(ctl)
    sim.inject("faraday", ctl.t_s, factor=0.6)
    recs = run_for(ctl, 1.0)
    assert any(Warn.FARADAY_ONSET in st.warnings for st, _ in recs)
    assert max(st.faraday_ratio for st, _ in recs) > 0.01
    ctl2, sim2 = make_controller(seed=5, limits=FaultLimits(faraday_fault_ratio=0.02))
    _hold(ctl2)
    sim2.inject("faraday", ctl2.t_s, factor=0.6)
    assert run_for(ctl2, 1.5)[-1][0].fault is FaultCode.FARADAY


def test_set_drive_during_stop_resumes_from_the_current_amplitude():
    ctl, _ = make_controller()
    _hold(ctl, 1.0)
    ctl.stop()
    run_for(ctl, 1.0)
    mid = ctl._synth.amplitude_v
    assert ctl.set_drive(F_HZ, 1.0)[0] and ctl.state is ShakerState.RAMPING
    recs = run_for(ctl, 0.2)
    assert recs[0][0].drive_v == pytest.approx(mid, rel=0.1)
    assert all(st.gamma_set_g <= 1.0 for st, _ in recs)
