"""Chaos: the run's supervisor hangs (SIGSTOP), then dies (SIGKILL).

Hung: its heartbeat stops, and the shaker faults (heartbeat lost) and has its drive
at zero within the simulation's heartbeat timeout (+ 0.2 s) of the last heartbeat it
got, on its own clock (simulated seconds / real-time factor: wall-equivalent; the
rig's: test_chaos_shaker_heartbeat.py). Dead: every node is gone within 2 s,
and `recover` leaves a session that holds the data up to at most 1 s
(wall-equivalent) before the kill.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess

import pytest
from chaos import (
    DomainNode,
    alive,
    clock_ns,
    kill_leftovers,
    read_topic,
    run_children,
    run_description,
    start_run,
    wait_for_clock,
    wait_until,
)
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from spinner_lab.run_nodes import SIM_HEARTBEAT_TIMEOUT_S

from spinner_interfaces.msg import ShakerState

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.alone]

RTF = 5.0  # chaos.run_description's real-time factor


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_a_hung_then_killed_supervisor_leaves_no_node_and_no_drive(tmp_path):
    session = tmp_path / "session"
    run = start_run(run_description(tmp_path / "run.yaml"), session)
    procs, probe = [], None
    try:
        graph = wait_for_clock(run, session)
        procs = run_children(run, 4)
        probe = DomainNode(graph["domain_id"], "chaos_observer")
        probe.listen(Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))  # the latest
        probe.listen(ShakerState, "shaker/state")

        def states() -> list[ShakerState]:
            return [m for _, m in probe.msgs["shaker/state"]]

        assert probe.spin_until(lambda: any(m.drive_amplitude > 0 for m in states()) and probe.msgs["/clock"], 60.0), \
            "the drive never started"
        probe.spin_for(1.0)
        assert not [m.fault_reason for m in states() if m.state == ShakerState.STATE_FAULT]

        os.kill(run.pid, signal.SIGSTOP)  # hung: no heartbeat any more
        assert probe.spin_until(lambda: any(m.fault == "heartbeat_lost" and m.drive_amplitude == 0.0
                                            for m in states()), 30.0), "the shaker kept driving"
        fault = next(m for m in states() if m.state == ShakerState.STATE_FAULT)
        zero = next(m for m in states() if m.fault == "heartbeat_lost" and m.drive_amplitude == 0.0)
        assert fault.fault == "heartbeat_lost"
        silent_s = float(re.search(r"no command heartbeat for ([0-9.]+) s", fault.fault_reason).group(1))
        to_zero_s = (silent_s + (_ns(zero.header.stamp) - _ns(fault.header.stamp)) / 1e9) / RTF
        assert to_zero_s <= SIM_HEARTBEAT_TIMEOUT_S + 0.2

        probe.spin_for(0.5)
        kill_clock_ns = clock_ns(probe.msgs["/clock"][-1][1])
        os.kill(run.pid, signal.SIGKILL)
        gone = wait_until(lambda: not alive(procs), 2.0, period_s=0.02)
        assert gone, f"alive 2 s after the kill: {[p.pid for p in alive(procs)]} of {[p.pid for p in procs]}"
    finally:
        if probe is not None:
            probe.close()
        kill_leftovers(procs)
        run.kill()
        run.communicate()
    recover = subprocess.run(["spinner-lab", "recover", str(session / "bag")], capture_output=True, text=True,
                             timeout=120)
    assert recover.returncode == 0, recover.stderr
    recorded = [clock_ns(m) for _, m in read_topic(session / "bag", "/clock")]
    assert (kill_clock_ns - max(recorded)) / 1e9 / RTF <= 1.0
