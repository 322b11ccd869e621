"""The shadow node over real DDS: fed a pair whose spinner 2 turns 10 % faster than it believes (fit off), it
publishes its predictions and their errors and turns its diagnostics WARN once the error is sustained."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from probe import Probe
from rosproc import start_node, stop
from spinner_common.node_utils import DATA_QOS_DEPTH, ns_to_stamp
from spinner_sim.params import SimParams
from spinner_sim.rig import SimRig
from std_msgs.msg import Header

from spinner_interfaces.msg import ShadowError, ShadowPrediction, ShakerState, SpinnerState, SpinnerStateArray

pytestmark = pytest.mark.integration

FPS = 3.0
RUN_S = 60.0
T0_NS = 1_800_000_000_000_000_000


def _frames() -> tuple[np.ndarray, np.ndarray]:
    """(theta, omega) at 3 fps of the simulated rig with spinner 2 at 0.209 rad/s (the shadow believes 0.19)."""
    belief = SimParams()
    spinners = (belief.spinners[0], dataclasses.replace(belief.spinners[1], free_speed_rad_s=0.209))
    plant = SimRig(belief.replace(spinners=spinners))
    plant.reset()
    theta, omega = [], []
    for k in range(round(RUN_S * FPS) + 1):
        plant.advance_to(k / FPS)
        theta.append(plant.theta_rad)
        omega.append(plant.omega_rad_s)
    return np.array(theta), np.array(omega)


def test_a_sustained_prediction_error_is_a_warn_on_diagnostics():
    theta, omega = _frames()
    probe = Probe("shadow_probe")
    for msg_type, topic in ((ShadowPrediction, "shadow/prediction"), (ShadowError, "shadow/error"),
                            (DiagnosticArray, "diagnostics")):
        probe.listen(msg_type, topic, DATA_QOS_DEPTH)
    shaker = probe.node.create_publisher(ShakerState, "shaker/state", 10)
    states = probe.node.create_publisher(SpinnerStateArray, "spinners/state", DATA_QOS_DEPTH)
    node = start_node("spinner_sim", "shadow_node", "-p", "fit:=false")
    try:
        assert probe.spin_until(lambda: states.get_subscription_count() and shaker.get_subscription_count(), 30.0)
        for k in range(theta.shape[0]):
            header = Header(stamp=ns_to_stamp(T0_NS + round(k / FPS * 1e9)), frame_id="camera")
            if k % 3 == 0:
                shaker.publish(ShakerState(header=header, state=ShakerState.STATE_HOLDING, measurement_valid=True,
                                           frequency_hz=90.0, gamma_meas_g=1.6))
            msg = SpinnerStateArray(header=header, frame_index=k, source="test")
            msg.spinners = [SpinnerState(id=i + 1, theta_rad=float(theta[k, i]), omega_rad_s=float(omega[k, i]),
                                         quality=1.0, status=SpinnerState.STATUS_OK) for i in range(2)]
            states.publish(msg)
            probe.spin_for(1.0 / 60.0)  # twenty times real time

        def warned() -> bool:
            return any(s.level == DiagnosticStatus.WARN and "left the model" in s.message
                       for d in probe.msgs["diagnostics"] for s in d.status if s.hardware_id == "shadow")

        assert probe.spin_until(warned, 10.0), [s.message for d in probe.msgs["diagnostics"] for s in d.status]
        predictions = probe.msgs["shadow/prediction"]
        assert len(predictions) >= 2 and not any(p.fitted for p in predictions)  # once per revolution (33 s)
        assert all(list(p.free_speeds_rad_s) == pytest.approx([0.19, 0.19]) for p in predictions)
        errors = probe.msgs["shadow/error"]
        assert errors[-1].diverged and errors[-1].recent_rms_rad > 0.1
        assert not errors[0].diverged  # flagged once sustained, not at the first error
    finally:
        time.sleep(0.1)
        _, err = stop(node)
        probe.close()
    assert "Traceback" not in err, err
