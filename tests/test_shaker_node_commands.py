"""The shaker node on the real NI-DAQmx backend over the emulated DAQ (wall-clock sample clock), in-process:
its drive loop owns the controller, and the node's ROS callbacks never wait for the loop's lock.

The loop holds that lock while the DAQ delivers a block and takes it again at once; a callback that
needed it lost the race on a loaded machine (a heartbeat starved for 1.05 s faulted a healthy CI run).
Here the test holds the lock as a block read does and the callbacks must still get through.
"""

from __future__ import annotations

import threading
import time

import pytest
import rclpy
from emulated_daq import emulated_nidaqmx
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from shaker_bridge.states import ShakerState
from std_msgs.msg import Empty

from spinner_interfaces.srv import SetDrive

pytestmark = [pytest.mark.integration, pytest.mark.alone]  # a wall-clock DAQ and a bound of a few blocks

HEARTBEAT_TIMEOUT_S = 0.5


@pytest.fixture
def node():
    with emulated_nidaqmx({"clock": "realtime"}) as emu:
        from shaker_bridge.backends.sim import SimBackend
        from shaker_bridge.shaker_node import ShakerNode

        cert = SimBackend(seed=emu.devices()["Dev1"].spec.seed).true_sensitivity_v_per_g
        context_args = ["--ros-args", "-p", "backend:=nidaqmx", "-p", f"drive_map_file:={DEFAULT_SIM_MAP}",
                        "-p", f"calibration_v_per_g:=[{cert[0]!r}, {cert[1]!r}]", "-p", "nice:=0",
                        "-p", f"heartbeat_timeout_s:={HEARTBEAT_TIMEOUT_S}", "-p", "frequency_hz:=60.0"]
        rclpy.init(args=context_args)
        shaker = ShakerNode()
        try:
            yield shaker
        finally:
            shaker.close()
            shaker.destroy_node()
            rclpy.try_shutdown()


def _in_thread(fn, *args) -> threading.Thread:
    t = threading.Thread(target=fn, args=args, daemon=True)
    t.start()
    return t


def test_a_heartbeat_gets_through_while_the_drive_loop_holds_the_controller(node):
    before = node.controller._last_heartbeat_s
    time.sleep(0.2)  # the sample clock moves on
    with node._lock:  # as the loop does while the DAQ delivers a block
        beat = _in_thread(node.on_heartbeat, Empty())
        beat.join(timeout=0.1)
        assert not beat.is_alive(), "the heartbeat waited for the drive loop's lock"
    assert node.controller._last_heartbeat_s > before


def test_a_set_point_is_taken_by_the_drive_loop_within_a_few_blocks_and_heartbeats_keep_it_alive(node):
    resp = SetDrive.Response()
    req = SetDrive.Request(frequency_hz=60.0, gamma_g=0.5, ramp_time_s=0.0)
    t0 = time.monotonic()
    node.on_set_drive(req, resp)
    answered_s = time.monotonic() - t0
    assert resp.accepted, resp.reason
    assert answered_s < 6 * node.v["block_s"], answered_s  # the loop takes it between two blocks
    end = time.monotonic() + 3 * HEARTBEAT_TIMEOUT_S
    while time.monotonic() < end:  # the supervisor's beat, at 20 Hz
        node.on_heartbeat(Empty())
        time.sleep(0.05)
    assert node.last is not None and node.last.state in (ShakerState.RAMPING, ShakerState.HOLDING), node.last
    time.sleep(2 * HEARTBEAT_TIMEOUT_S)  # silence: the watchdog cuts the drive
    assert node.last.state is ShakerState.FAULT and "heartbeat" in node.last.fault_reason, node.last
    refused = SetDrive.Response()
    node.on_set_drive(req, refused)
    assert not refused.accepted and "fault latched" in refused.reason
