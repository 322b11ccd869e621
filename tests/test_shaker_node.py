"""shaker_bridge node over real DDS on the simulated plant: ramp and hold, refusals, fault reaction, stop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from probe import Probe
from rosproc import start_node, stop
from std_srvs.srv import Trigger

from spinner_interfaces.msg import AccelBlock, ShakerState
from spinner_interfaces.srv import SetDrive

pytestmark = [pytest.mark.integration, pytest.mark.alone]


@pytest.fixture
def probe():
    p = Probe()
    p.listen(ShakerState, "shaker/state", 100)
    p.listen(AccelBlock, "shaker/accel", 100)
    yield p
    p.close()


def _states(probe: Probe) -> list[ShakerState]:
    return probe.msgs["shaker/state"]


def test_ramps_holds_refuses_above_ceiling_and_stops(probe):
    node = start_node("shaker_bridge", "shaker_node", "-p", "autostart:=true", "-p", "gamma_g:=0.6",
                      "-p", "ramp_g_s:=0.6", "-p", "frequency_hz:=90.0")
    try:
        assert probe.spin_until(lambda: any(m.state == ShakerState.STATE_HOLDING for m in _states(probe)), 60.0), \
            node.stderr
        probe.spin_for(1.0)
        holding = [m for m in _states(probe) if m.state == ShakerState.STATE_HOLDING]
        assert np.mean([m.gamma_meas_g for m in holding]) == pytest.approx(0.6, rel=0.005)
        assert all(m.measurement_valid and m.fault == "" and m.backend == "sim" for m in holding)
        # raw samples, two channels, 0.1 s batches at 10 kHz, about 0.6 g peak
        blocks = probe.msgs["shaker/accel"]
        assert blocks and blocks[-1].channel_count == 2 and len(blocks[-1].samples_g) == 2 * 1000
        assert np.max(np.abs(blocks[-1].samples_g)) == pytest.approx(0.6, rel=0.15)  # peak incl. harmonics, noise
        too_high = probe.call(SetDrive, "shaker/set_drive", SetDrive.Request(frequency_hz=90.0, gamma_g=4.0))
        assert not too_high.accepted and "ceiling" in too_high.reason.lower()
        assert 0 < too_high.gamma_ceiling_g < 4.0
        nan = probe.call(SetDrive, "shaker/set_drive", SetDrive.Request(frequency_hz=math.nan, gamma_g=1.0))
        assert not nan.accepted
        stopped = probe.call(Trigger, "shaker/stop", Trigger.Request())
        assert stopped.success
        assert probe.spin_until(lambda: _states(probe)[-1].state == ShakerState.STATE_IDLE, 20.0)
        assert _states(probe)[-1].drive_amplitude == pytest.approx(0.0, abs=1e-9)
    finally:
        stop(node)


def test_accelerometer_loss_cuts_the_drive_and_never_claims_holding_during_the_fault(probe):
    node = start_node("shaker_bridge", "shaker_node", "-p", "autostart:=true", "-p", "gamma_g:=0.6",
                      "-p", "ramp_g_s:=0.6", "-p", "inject:=[accel_loss@3.0]")
    try:
        assert probe.spin_until(lambda: any(m.state == ShakerState.STATE_FAULT for m in _states(probe)), 60.0), \
            node.stderr
        probe.spin_for(1.0)
    finally:
        stop(node)
    states = _states(probe)
    first_fault = next(i for i, m in enumerate(states) if m.state == ShakerState.STATE_FAULT)
    after = states[first_fault:]
    assert all(m.state == ShakerState.STATE_FAULT for m in after)  # latched
    assert after[0].fault == "accel_loss" and after[0].fault_reason
    drive_before = max(m.drive_amplitude for m in states[:first_fault])
    assert drive_before > 0
    # drive below 1 % of its value within 0.2 s (4 updates of 0.05 s)
    assert all(m.drive_amplitude < 0.01 * drive_before for m in after[4:])


def test_lost_command_heartbeat_cuts_the_drive(probe):
    """With heartbeat_timeout_s set and no heartbeat or command arriving, the ROS side counts as lost."""
    node = start_node("shaker_bridge", "shaker_node", "-p", "autostart:=true", "-p", "gamma_g:=0.6",
                      "-p", "ramp_g_s:=0.6", "-p", "heartbeat_timeout_s:=1.5")
    try:
        assert probe.spin_until(lambda: any(m.state == ShakerState.STATE_FAULT for m in _states(probe)), 60.0), \
            node.stderr
        probe.spin_for(0.5)
    finally:
        stop(node)
    fault = next(m for m in _states(probe) if m.state == ShakerState.STATE_FAULT)
    assert fault.fault == "heartbeat_lost"
    assert _states(probe)[-1].drive_amplitude == pytest.approx(0.0, abs=1e-9)
