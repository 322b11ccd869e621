"""shadow_node: the shadow simulation on ROS, the model predicting the experiment while it runs.

Subscribes ``spinners/state`` (SpinnerStateArray: the spinners' measured angles and speeds, by id 1..N in the
order of its ``designs``) and ``shaker/state`` (ShakerState: the measured drive); publishes
``shadow/prediction`` (ShadowPrediction, once per revolution), ``shadow/error`` (ShadowError, at every frame a
prediction covers) and ``diagnostics`` (1 Hz wall: WARN while the prediction error is beyond the tolerance over
``divergence_s``). Its time is the frames' stamps (so it needs no ``/clock``, like the sync monitor). All
computing is :class:`spinner_sim.shadow.Shadow`; this module translates.
"""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from spinner_common.node_utils import (
    DATA_QOS_DEPTH,
    DIAG_OK,
    DIAG_WARN,
    declare_parameters,
    diagnostic_status,
    end_process,
    ns_to_stamp,
    run_node,
    stamp_to_ns,
)
from std_msgs.msg import Header

from spinner_interfaces.msg import ShadowError, ShadowPrediction, ShakerState, SpinnerState, SpinnerStateArray

from .rig import measured_drive
from .shadow import Prediction, ShadowStep
from .shadow_params import PARAMS, shadow_of


def prediction_message(p: Prediction, header: Header) -> ShadowPrediction:
    """ShadowPrediction of one prediction (``header``: the frame it starts from)."""
    return ShadowPrediction(
        header=header, horizon_s=p.horizon_s, t_offset_s=(p.t_s - p.t0_s).tolist(), phi_rad=p.phi_rad.tolist(),
        free_speeds_rad_s=[float(w) for w in p.free_speeds_rad_s], fitted=p.fitted, frequency_hz=p.frequency_hz,
        gamma_g=p.gamma_g, mode_name=p.mode, mean_phase_rad=p.mean_phase_rad, time_to_lock_s=p.time_to_lock_s,
        cpu_s=p.cpu_s)


class ShadowNode(Node):
    """Thin ROS wrapper around Shadow."""

    def __init__(self) -> None:
        super().__init__("shadow")
        v = declare_parameters(self, PARAMS)
        if self.get_parameter("use_sim_time").value:  # the frames' stamps are the run's time: no /clock needed
            self.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, False)])
        self.shadow = shadow_of(v)
        self.n = self.shadow.params.n
        self.t0_ns: int | None = None
        self.last_step: ShadowStep | None = None
        self.predictions = 0
        self.create_subscription(ShakerState, "shaker/state", self.on_shaker, 10)
        self.create_subscription(SpinnerStateArray, "spinners/state", self.on_state, DATA_QOS_DEPTH)
        self.pub_prediction = self.create_publisher(ShadowPrediction, "shadow/prediction", DATA_QOS_DEPTH)
        self.pub_error = self.create_publisher(ShadowError, "shadow/error", DATA_QOS_DEPTH)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(f"{self.n} spinners, horizon {v['horizon_s']} s, fit {'on' if v['fit'] else 'off'}")

    def on_shaker(self, msg: ShakerState) -> None:
        f, gamma = measured_drive(msg.state, msg.measurement_valid, msg.frequency_hz, msg.gamma_meas_g,
                                  self.shadow.frequency_hz)
        self.shadow.drive(f, gamma, steady=msg.state == ShakerState.STATE_HOLDING)

    def on_state(self, msg: SpinnerStateArray) -> None:
        by_id = {int(s.id): s for s in msg.spinners if s.status != SpinnerState.STATUS_LOST}
        if not all(i in by_id for i in range(1, self.n + 1)):
            return  # a spinner missing or lost: no state to compare or start from
        stamp_ns = stamp_to_ns(msg.header.stamp)
        self.t0_ns = stamp_ns if self.t0_ns is None else self.t0_ns
        theta = np.array([by_id[i].theta_rad for i in range(1, self.n + 1)])
        omega = np.array([by_id[i].omega_rad_s for i in range(1, self.n + 1)])
        try:
            step = self.shadow.measure((stamp_ns - self.t0_ns) / 1e9, theta, omega, unwrap_reset=any(
                by_id[i].unwrap_reset for i in range(1, self.n + 1)))
        except ValueError as exc:  # out of order, or a state the model cannot start from
            self.get_logger().warn(f"frame skipped: {exc}")
            return
        self.last_step = step
        if step.comparisons:
            c = step.comparisons
            self.pub_error.publish(ShadowError(
                header=msg.header, phi_measured_rad=c[0].phi_measured_rad, lead_s=[x.lead_s for x in c],
                phi_predicted_rad=[x.phi_predicted_rad for x in c], error_rad=[x.error_rad for x in c],
                recent_rms_rad=step.recent_rms_rad, diverged=step.diverged))
        if step.prediction is not None:
            self.predictions += 1
            self.pub_prediction.publish(prediction_message(step.prediction, msg.header))

    def publish_diagnostics(self) -> None:
        step = self.last_step
        stamp = ns_to_stamp(self.t0_ns + round(self.shadow.last[0] * 1e9)) if self.shadow.last else \
            self.get_clock().now().to_msg()
        arr = DiagnosticArray(header=Header(stamp=stamp))
        rms = step.recent_rms_rad if step else math.nan
        if step is not None and step.diverged:
            level = DIAG_WARN
            text = (f"the experiment has left the model: prediction error {rms:.3f} rad RMS over "
                    f"{self.shadow.settings.divergence_s:.0f} s (tolerance {self.shadow.settings.tolerance_rad} rad)")
        else:
            level, text = DIAG_OK, "following the model" if step else "no frame yet"
        speeds, fitted = self.shadow.free_speeds_rad_s()
        values = {"predictions": self.predictions, "recent_rms_rad": f"{rms:.4f}",
                  "free_speeds_rad_s": ", ".join(f"{w:.5f}" for w in speeds), "fitted": fitted,
                  "drive_gamma_g": f"{self.shadow.gamma_g:.4f}"}
        arr.status.append(diagnostic_status(f"{self.get_name()}: shadow", "shadow", level, text, values))
        self.pub_diag.publish(arr)


def main(args: list[str] | None = None) -> None:
    """Console script ``shadow_node`` (``ros2 run spinner_sim shadow_node``)."""
    end_process(run_node(ShadowNode, "shadow", args))


if __name__ == "__main__":
    main()
