"""Chaos: the shaker loses its run's heartbeat (a hung or dead supervisor), on the wall clock.

Started with the parameters a hardware run gives it, the shaker does not drive
before the first heartbeat, ramps up with them, and has its drive at zero (fault
``heartbeat_lost``) within the run's heartbeat timeout (1.0 s on the rig) plus 0.2 s
(the abort taper and a DAQ block) of the last one.
"""

from __future__ import annotations

import time

import pytest
from probe import Probe
from rosproc import start_node, stop
from spinner_common.node_utils import stamp_to_ns
from spinner_lab.graph_watch import HEARTBEAT_PERIOD_S
from spinner_lab.run_config import RunConfig
from spinner_lab.run_nodes import HEARTBEAT_TIMEOUT_S, supervised_parameters
from std_msgs.msg import Empty

from spinner_interfaces.msg import ShakerState

pytestmark = [pytest.mark.integration, pytest.mark.alone]


def test_a_shaker_without_its_heartbeat_is_at_zero_drive_within_the_timeout_and_0p2_s():
    supervised = supervised_parameters("shaker", RunConfig(mode="hardware"))
    params = [f"{k}:={str(v).lower() if isinstance(v, bool) else v}" for k, v in supervised.items()]
    probe = Probe("chaos_supervisor")
    probe.listen(ShakerState, "shaker/state", 1000)
    beat = probe.node.create_publisher(Empty, "shaker/heartbeat", 10)
    node = start_node("shaker_bridge", "shaker_node", "-p", "gamma_g:=0.6", "-p", "ramp_g_s:=0.6",
                      *[a for p in params for a in ("-p", p)])
    try:
        states = probe.msgs["shaker/state"]
        assert probe.spin_until(lambda: len(states) >= 20, 60.0), node.stderr
        assert probe.spin_until(lambda: probe.node.count_subscribers("shaker/heartbeat") > 0, 20.0)
        assert all(m.state == ShakerState.STATE_IDLE and m.drive_amplitude == 0.0 for m in states)
        end = time.monotonic() + 2.0
        while time.monotonic() < end:  # the supervisor's heartbeat
            beat.publish(Empty())
            probe.spin_for(HEARTBEAT_PERIOD_S)
        last_beat_ns = time.time_ns()
        assert states[-1].state in (ShakerState.STATE_RAMPING, ShakerState.STATE_HOLDING)
        assert states[-1].drive_amplitude > 0
        assert probe.spin_until(lambda: states[-1].state == ShakerState.STATE_FAULT, 10.0)
        probe.spin_for(0.5)
    finally:
        stop(node)
        probe.close()
    after = [m for m in states if stamp_to_ns(m.header.stamp) > last_beat_ns]
    fault = next(m for m in after if m.state == ShakerState.STATE_FAULT)
    zero = next(m for m in after if m.state == ShakerState.STATE_FAULT and m.drive_amplitude == 0.0)
    assert fault.fault == "heartbeat_lost"
    assert supervised["heartbeat_timeout_s"] == HEARTBEAT_TIMEOUT_S
    assert (stamp_to_ns(zero.header.stamp) - last_beat_ns) / 1e9 <= HEARTBEAT_TIMEOUT_S + 0.2
    assert all(m.drive_amplitude == 0.0 for m in after[after.index(zero):])
