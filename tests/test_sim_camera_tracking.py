"""Camera mode end to end: spinner_sim renders, spinner_tracker measures, and they agree.

Over a 10-minute simulated run (faster than real time) the tracker's
spinners/state, paired with sim/ground_truth by identical header stamps, matches
the truth to the tracker's accuracy target (RMS <= 0.02 deg, max <= 0.1 deg) with
every frame measured OK and no 120-degree slip.
"""

from __future__ import annotations

import numpy as np
import pytest
from probe import Probe
from rosproc import start_node, stop
from spinner_common.node_utils import stamp_to_ns

from spinner_interfaces.msg import SpinnerState, SpinnerStateArray

pytestmark = [pytest.mark.integration, pytest.mark.slow]

SIM_S = 600.0
FPS = 2.0


def test_tracker_matches_ground_truth_over_ten_simulated_minutes():
    probe = Probe()
    probe.listen(SpinnerStateArray, "spinners/state", 100)
    probe.listen(SpinnerStateArray, "sim/ground_truth", 100)
    tracker = start_node("spinner_tracker", "tracker_node", "-p", "anchors_x_mm:=[-14.0, 14.0]",
                         "-p", "anchors_y_mm:=[0.0, 0.0]", "-p", "initial_theta_rad:=[0.0, 0.8]")
    sim = None
    try:
        # the tracker subscribes before the first frame is rendered
        assert probe.spin_until(lambda: probe.node.count_publishers("spinners/state") > 0, 30.0)
        sim = start_node("spinner_sim", "sim_node", "-p", "real_time_factor:=30.0", "-p", "start_delay_s:=1.0",
                             "-p", "max_frames_ahead:=4",  # the tracker's queue is 5 frames deep
                         "-p", "wait_for_subscribers:=[camera/image_raw]",
                         "-p", "width_px:=576",
                         "-p", "height_px:=240", "-p", f"frame_rate_hz:={FPS}", "-p", "noise_dn:=5.0",
                         "-p", "blur_px:=1.0")
        n_frames = int(SIM_S * FPS)
        done = probe.spin_until(lambda: len(probe.msgs["spinners/state"]) >= n_frames, 600.0)
        probe.spin_for(0.5)
    finally:
        if sim is not None:
            stop(sim)
        stop(tracker)
        probe.close()
    assert done, f"only {len(probe.msgs['spinners/state'])} of {n_frames} frames were measured"
    truth = {stamp_to_ns(m.header.stamp): m for m in probe.msgs["sim/ground_truth"]}
    pairs = [(m, truth[k]) for m in probe.msgs["spinners/state"] if (k := stamp_to_ns(m.header.stamp)) in truth]
    # every measurement pairs with the truth of its frame (the probe itself, starved on a loaded machine, may miss
    # a message of either topic: at most 1 %)
    assert len(pairs) >= 0.99 * n_frames, (len(pairs), n_frames)
    err = np.array([[a.theta_rad - b.theta_rad for a, b in zip(m.spinners, t.spinners, strict=True)]
                    for m, t in pairs])
    status = np.array([[a.status for a in m.spinners] for m, _ in pairs])
    theta = np.array([[b.theta_rad for b in t.spinners] for _, t in pairs])
    assert np.all(status == SpinnerState.STATUS_OK)
    assert np.all(theta[-1] - theta[0] > 10 * 2 * np.pi)  # many revolutions, unwrapped through every one
    err_deg = np.degrees(err)
    rms = np.sqrt(np.mean(err_deg**2, axis=0))
    assert np.all(rms <= 0.02), rms
    assert np.max(np.abs(err_deg)) <= 0.1
