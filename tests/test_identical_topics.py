"""Simulation swaps in for the rig unnoticed: the same topics, types and QoS either way.

Run 1, simulated rig: shaker_bridge (sim plant) + spinner_sim (camera mode) + spinner_tracker
on the image topic. Run 2, rig-like: shaker_bridge (sim plant) + spinner_tracker reading frames
from files, acting as the camera driver. A subscriber records, for every topic of the contract,
its types and each publisher's QoS; the two graphs must agree. Only spinner_sim's own extras
(``sim/*``, and ``clock`` when it runs faster than real time) may differ.
"""

from __future__ import annotations

import pytest
from probe import Probe
from rosproc import start_node, stop
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose, write_frames

from spinner_interfaces.msg import SpinnerStateArray

pytestmark = pytest.mark.integration

CONTRACT = {"/shaker/state", "/shaker/accel", "/camera/image_raw", "/camera/camera_info", "/spinners/state",
            "/diagnostics"}
ANCHORS = ["-p", "anchors_x_mm:=[-14.0, 14.0]", "-p", "anchors_y_mm:=[0.0, 0.0]"]
SHAKER = ["-p", "autostart:=true", "-p", "gamma_g:=0.5", "-p", "ramp_g_s:=0.5"]


def _graph(probe: Probe) -> dict[str, tuple]:
    """{topic: (types, the distinct QoS its publishers offer)} for the topics of the contract.

    (DDS discovery carries reliability, durability and liveliness, not the writer's history depth;
    ``diagnostics`` has one publisher per node, so the simulator adds one more of the same QoS.)
    """
    out = {}
    for topic, types in probe.node.get_topic_names_and_types():
        if topic not in CONTRACT and not topic.startswith("/sim/") and topic != "/clock":
            continue
        qos = sorted({
            (p.qos_profile.reliability.name, p.qos_profile.durability.name, p.qos_profile.liveliness.name,
             p.qos_profile.deadline.nanoseconds, p.qos_profile.lifespan.nanoseconds)
            for p in probe.node.get_publishers_info_by_topic(topic)
        })
        out[topic] = (tuple(types), tuple(qos))
    return out


def _observe(nodes: list, probe: Probe) -> dict[str, tuple]:
    try:
        assert probe.spin_until(lambda: len(probe.msgs["spinners/state"]) >= 3, 90.0), [
            n.stderr.read() if n.poll() is not None else "running" for n in nodes]
        # every node is up once each contract topic has appeared (a slow start, e.g. under load, is waited
        # for; a topic that never appears leaves it missing and fails the comparison below)
        probe.spin_until(lambda: CONTRACT <= set(_graph(probe)), 60.0)
        probe.spin_for(1.0)
        return _graph(probe)
    finally:
        for n in nodes:
            stop(n)


def test_simulated_and_rig_like_graphs_offer_the_same_topics_types_and_qos(tmp_path):
    frames = tmp_path / "frames"
    renderer = FrameRenderer(CameraModel(width_px=576, height_px=240), SceneStyle(seed=3))
    write_frames(frames, renderer, [k / 3.0 for k in range(30)],
                 lambda t: [SpinnerPose("main", 1, (-14.0, 0.0), 0.19 * t),
                            SpinnerPose("main", 1, (14.0, 0.0), 0.8 + 0.19 * t)],
                 ground_truth_csv=tmp_path / "truth.csv")

    probe = Probe("graph_probe_sim")
    probe.listen(SpinnerStateArray, "spinners/state")
    sim_graph = _observe([
        start_node("shaker_bridge", "shaker_node", *SHAKER),
        start_node("spinner_tracker", "tracker_node", *ANCHORS),
        start_node("spinner_sim", "sim_node", "-p", "width_px:=576", "-p", "height_px:=240",
                   "-p", "real_time_factor:=2.0", "-p", "publish_clock:=true", "-p", "start_delay_s:=2.0"),
    ], probe)
    probe.close()

    probe = Probe("graph_probe_rig")
    probe.listen(SpinnerStateArray, "spinners/state")
    rig_graph = _observe([
        start_node("shaker_bridge", "shaker_node", *SHAKER),
        start_node("spinner_tracker", "tracker_node", *ANCHORS, "-p", f"source:={frames}",
                   "-p", "frame_rate_hz:=3.0"),
    ], probe)
    states = probe.msgs["spinners/state"]
    probe.close()

    sim_only = {t for t in sim_graph if t.startswith("/sim/") or t == "/clock"}
    assert sim_only == {"/sim/ground_truth", "/sim/clock_start", "/clock"}
    assert set(rig_graph) == CONTRACT
    assert {t: sim_graph[t] for t in CONTRACT} == rig_graph
    # and the rig-like run measured the files' spinners: 0.19 rad/s each, theta = 0 at the first frame
    assert all(s.status == s.STATUS_OK for m in states for s in m.spinners)
    last = states[-1]
    expected = 0.19 * last.frame_index / 3.0  # the tracker started at file frame 0
    assert [s.theta_rad for s in last.spinners] == pytest.approx([expected, expected], abs=0.002)
