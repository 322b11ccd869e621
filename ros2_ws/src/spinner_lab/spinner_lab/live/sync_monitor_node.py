"""sync_monitor node: the pair's synchronisation state, per frame, on ROS.

Subscribes ``spinners/state`` (SpinnerStateArray); publishes ``sync/state``
(SyncState, one per usable frame, stamped with the frame's stamp) and
``diagnostics`` (1 Hz wall, the mode and since when, stamped with the last frame's
stamp). It runs on wall time even in a simulated run: it needs no clock but the
frames' stamps, so it does not follow the fast ``/clock``. All computing is
:class:`spinner_lab.live.sync_monitor.SyncMonitor`; this module translates.
"""

from __future__ import annotations

import math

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
)
from std_msgs.msg import Header

from spinner_interfaces.msg import SpinnerStateArray, SyncState
from spinner_lab.analysis.session import state_sample
from spinner_lab.live.node_params import SYNC_MONITOR_PARAMS
from spinner_lab.live.sync_monitor import SyncEstimate, SyncMonitor, SyncThresholds


def to_message(est: SyncEstimate, frame_id: str) -> SyncState:
    """SyncState of one estimate."""
    return SyncState(
        header=Header(stamp=ns_to_stamp(est.stamp_ns), frame_id=frame_id),
        spinner_id_1=est.spinner_ids[0], spinner_id_2=est.spinner_ids[1],
        phi_rad=est.phi_rad, phi_mean_rad=est.phi_mean_rad, phi_std_rad=est.phi_std_rad,
        phi_mean_folded_rad=est.phi_mean_folded_rad, mean_phase_rad=est.mean_phase_rad,
        mean_speed_rad_s=est.mean_speed_rad_s, drift_rate_rad_s=est.drift_rate_rad_s,
        window_samples=est.window_samples, revolution_speed_rad_s=est.revolution_speed_rad_s,
        sample_count=est.sample_count, duration_s=est.duration_s, mode=est.mode_code, mode_name=est.mode,
        mode_since=ns_to_stamp(est.mode_since_ns), order_parameter=est.order_parameter,
        order_parameter_mean=est.order_parameter_mean, order_parameter_spinners=est.order_parameter_spinners,
    )


class SyncMonitorNode(Node):
    """Thin ROS wrapper around SyncMonitor."""

    def __init__(self) -> None:
        super().__init__("sync_monitor")
        v = declare_parameters(self, SYNC_MONITOR_PARAMS)
        if self.get_parameter("use_sim_time").value:  # the frames' stamps are the run's time: no /clock needed
            self.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, False)])
        ids = [int(i) for i in v["spinner_ids"]]
        if ids != [0] and (len(ids) != 2 or ids[0] == ids[1]):
            raise ValueError(f"spinner_ids must be two different ids or [0], got {ids}")
        self.monitor = SyncMonitor(
            SyncThresholds(v["mode_tolerance_rad"], v["death_fraction"], v["death_window_s"], v["tail_fraction"]),
            spinner_ids=None if ids == [0] else (ids[0], ids[1]),
            free_speed_rad_s=v["free_speed_rad_s"] or None, window_samples=v["window_samples"] or None)
        # subscribe before advertising sync/state: a run's simulator starts its clock once the recorder
        # records sync/state, so by then this node already listens to spinners/state
        self.create_subscription(SpinnerStateArray, "spinners/state", self.on_state, DATA_QOS_DEPTH)
        self.pub = self.create_publisher(SyncState, "sync/state", DATA_QOS_DEPTH)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_timer(1.0, self.publish_diagnostics)
        self.last: SyncEstimate | None = None

    def on_state(self, msg: SpinnerStateArray) -> None:
        est = self.monitor.add(state_sample(msg))
        if est is not None:
            self.last = est
            self.pub.publish(to_message(est, msg.header.frame_id))

    def publish_diagnostics(self) -> None:
        est = self.last
        stamp = ns_to_stamp(self.last.stamp_ns) if self.last is not None else self.get_clock().now().to_msg()
        arr = DiagnosticArray(header=Header(stamp=stamp))
        if est is None:
            level, text, values = DIAG_WARN, "no usable frame yet", {}
        else:
            level = DIAG_WARN if est.mode == "unknown" else DIAG_OK
            since_s = (est.stamp_ns - est.mode_since_ns) / 1e9
            text = f"{est.mode} for {since_s:.1f} s"
            mean = "nan" if math.isnan(est.phi_mean_folded_rad) else f"{est.phi_mean_folded_rad:.4f}"
            values = {"mode": est.mode, "mode_since_s": f"{since_s:.3f}", "phi_mean_folded_rad": mean,
                      "samples": est.sample_count, "skipped_frames": self.monitor.record.skipped}
        arr.status.append(diagnostic_status(f"{self.get_name()}: sync", "sync_monitor", level, text, values))
        self.pub_diag.publish(arr)


def main(args: list[str] | None = None) -> None:
    """Console script ``sync_monitor`` (``ros2 run spinner_lab sync_monitor``)."""
    end_process(run_node(SyncMonitorNode, "sync_monitor", args))


if __name__ == "__main__":
    main()
