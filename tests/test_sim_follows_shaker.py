"""spinner_sim's forcing follows shaker/state: drive on, spinners turn; shaker fault, they stop."""

from __future__ import annotations

import numpy as np
import pytest
from probe import Probe
from rosproc import start_node, stop
from spinner_common.node_utils import stamp_to_ns

from spinner_interfaces.msg import ShakerState, SpinnerStateArray

pytestmark = pytest.mark.integration


def test_spinners_speed_up_with_the_shaker_and_stop_when_it_faults():
    probe = Probe()
    probe.listen(ShakerState, "shaker/state", 100)
    probe.listen(SpinnerStateArray, "sim/ground_truth", 100)
    sim = start_node("spinner_sim", "sim_node", "-p", "output_mode:=model", "-p", "frame_rate_hz:=10.0",
                     "-p", "theta0_rad:=[0.0, 0.8]", "-p", "free_speeds_rad_s:=[0.19, 0.19]")
    shaker = start_node("shaker_bridge", "shaker_node", "-p", "autostart:=true", "-p", "gamma_g:=1.6",
                        "-p", "ramp_g_s:=1.0", "-p", "inject:=[accel_loss@6.0]")
    try:
        assert probe.spin_until(lambda: any(m.state == ShakerState.STATE_FAULT for m in probe.msgs["shaker/state"]),
                                60.0)
        probe.spin_for(4.0)
    finally:
        stop(shaker)
        stop(sim)
        probe.close()
    shaker_states = probe.msgs["shaker/state"]
    t_fault = next(stamp_to_ns(m.header.stamp) for m in shaker_states if m.state == ShakerState.STATE_FAULT) / 1e9
    t_hold = [stamp_to_ns(m.header.stamp) / 1e9 for m in shaker_states if m.state == ShakerState.STATE_HOLDING]
    truth = probe.msgs["sim/ground_truth"]
    t = np.array([stamp_to_ns(m.header.stamp) for m in truth]) / 1e9
    omega = np.array([[s.omega_rad_s for s in m.spinners] for m in truth])
    holding = (t > t_hold[0] + 1.0) & (t < t_fault)
    assert holding.any()
    # at 1.6 g the free speed is reached within a couple of tau_nu = 0.53 s (coupling shifts it a little)
    assert np.all(omega[holding].mean(axis=0) > 0.12)
    after = t > t_fault + 3.0  # > 5 tau_nu after the drive was cut
    assert after.any()
    assert np.all(np.abs(omega[after]) < 0.01)
