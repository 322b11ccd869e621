"""spinner_sim node over real DDS: model and camera outputs, shared stamps, clock, reset, bad parameters."""

from __future__ import annotations

import numpy as np
import pytest
from probe import Probe
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock
from rosproc import start_node, stop
from sensor_msgs.msg import CameraInfo, Image
from spinner_common.image_msgs import image_to_mono8
from spinner_common.node_utils import stamp_to_ns

from spinner_interfaces.msg import SpinnerStateArray
from spinner_interfaces.srv import ResetSim

pytestmark = [pytest.mark.integration, pytest.mark.alone]


@pytest.fixture
def probe():
    p = Probe()
    yield p
    p.close()


def test_model_mode_publishes_states_and_truth_with_equal_stamps_faster_than_real_time(probe):
    probe.listen(SpinnerStateArray, "sim/spinners/state", 100)
    probe.listen(SpinnerStateArray, "sim/sim/ground_truth", 100)
    probe.listen(Clock, "/clock")  # absolute: a namespace moves the rig's topics, not its clock
    node = start_node("spinner_sim", "sim_node", "-r", "__ns:=/sim",
                      "-p", "output_mode:=model", "-p", "real_time_factor:=50.0", "-p", "publish_clock:=true",
                      "-p", "frame_rate_hz:=3.0")
    try:
        assert probe.spin_until(lambda: len(probe.msgs["sim/spinners/state"]) >= 60, 60.0), node.stderr
    finally:
        stop(node)
    states, truth = probe.msgs["sim/spinners/state"], probe.msgs["sim/sim/ground_truth"]
    truth_by_stamp = {stamp_to_ns(m.header.stamp): m for m in truth}
    paired = [(m, truth_by_stamp[stamp_to_ns(m.header.stamp)]) for m in states
              if stamp_to_ns(m.header.stamp) in truth_by_stamp]
    assert len(paired) >= len(states) - 2  # at most the first messages, before discovery completed, unpaired
    for m, t in paired:
        assert [s.theta_rad for s in m.spinners] == [s.theta_rad for s in t.spinners]
        assert [s.id for s in m.spinners] == [1, 2] and m.source == "sim_model"
    stamps_ns = np.array([stamp_to_ns(m.header.stamp) for m in states])
    index = np.array([m.frame_index for m in states])
    # exposure times on the 3 fps grid: stamp = start + frame_index / 3 s (to the rounding nanosecond)
    assert np.abs((stamps_ns - stamps_ns[0]) - np.round((index - index[0]) * 1e9 / 3.0)).max() <= 1
    assert np.all(np.diff(index) >= 1)
    stamps = stamps_ns / 1e9
    # simulated time ran ahead of the wall clock (the figure itself: bench/bench_sim_node.py)
    sim_span = stamps[-1] - stamps[0]
    wall_span = probe.recv_s["sim/spinners/state"][-1] - probe.recv_s["sim/spinners/state"][0]
    assert sim_span > 3 * wall_span
    assert len(probe.msgs["/clock"]) > len(states)
    theta = np.array([[s.theta_rad for s in m.spinners] for m in states])
    assert np.all(np.diff(theta, axis=0) > 0)  # both spinners rotate counter-clockwise


def test_camera_mode_frame_and_truth_share_the_exposure_stamp(probe):
    probe.listen(Image, "camera/image_raw")
    probe.listen(CameraInfo, "camera/camera_info")
    probe.listen(SpinnerStateArray, "sim/ground_truth")
    node = start_node("spinner_sim", "sim_node", "-p", "real_time_factor:=10.0", "-p", "width_px:=512",
                      "-p", "height_px:=192", "-p", "frame_rate_hz:=5.0")
    try:
        assert probe.spin_until(lambda: len(probe.msgs["camera/image_raw"]) >= 8, 60.0), node.stderr
        probe.spin_for(0.5)
    finally:
        stop(node)
    truth = {stamp_to_ns(m.header.stamp) for m in probe.msgs["sim/ground_truth"]}
    infos = {stamp_to_ns(m.header.stamp) for m in probe.msgs["camera/camera_info"]}
    images = probe.msgs["camera/image_raw"]
    paired = [img for img in images if stamp_to_ns(img.header.stamp) in truth & infos]
    assert len(paired) >= len(images) - 2  # only frames before discovery completed may lack a partner
    for img in images:
        frame = image_to_mono8(img)
        assert frame.shape == (192, 512)
        # two bright spinners on a dark bath: about 2 x 30.5 mm^2 x 144 px/mm^2 bright pixels
        assert 6000 < int((frame > 120).sum()) < 11000


def test_reset_service_and_refused_parameters_keep_the_node_running(probe):
    probe.listen(SpinnerStateArray, "sim/ground_truth")
    node = start_node("spinner_sim", "sim_node", "-p", "output_mode:=model", "-p", "real_time_factor:=5.0",
                      "-p", "method_torques:=map")
    try:
        assert probe.spin_until(lambda: len(probe.msgs["sim/ground_truth"]) >= 2, 60.0), node.stderr
        bad = probe.call(ResetSim, "sim/reset", ResetSim.Request(theta_rad=[1.0, 2.0, 3.0]))
        assert not bad.success and "2 values" in bad.message
        ok = probe.call(ResetSim, "sim/reset", ResetSim.Request(theta_rad=[5.0, 7.0], omega_rad_s=[0.0, 0.0]))
        assert ok.success, ok.message
        n0 = len(probe.msgs["sim/ground_truth"])
        assert probe.spin_until(lambda: len(probe.msgs["sim/ground_truth"]) >= n0 + 2, 30.0)
        first_after = probe.msgs["sim/ground_truth"][n0 + 1]
        assert [s.theta_rad for s in first_after.spinners] == pytest.approx([5.0, 7.0], abs=0.2)
        nan = Parameter(name="real_time_factor", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                                       double_value=-1.0))
        result = probe.call(SetParameters, "spinner_sim/set_parameters", SetParameters.Request(parameters=[nan]))
        assert not result.results[0].successful
        assert "real_time_factor" in result.results[0].reason
        n1 = len(probe.msgs["sim/ground_truth"])
        assert probe.spin_until(lambda: len(probe.msgs["sim/ground_truth"]) >= n1 + 2, 30.0)
        assert node.poll() is None
    finally:
        stop(node)


@pytest.mark.parametrize(("args", "reason"), [(("designs:=[main, star]", "chiralities:=[1, 1]"), "star"),
                                              (("method_torques:=fast",), "method_torques")])
def test_bad_start_up_configuration_exits_with_a_clear_reason(args, reason):
    node = start_node("spinner_sim", "sim_node", *[a for arg in args for a in ("-p", arg)])
    _, err = node.communicate(timeout=60)
    assert node.returncode == 2
    assert reason in err
