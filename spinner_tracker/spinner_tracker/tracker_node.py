"""spinner_tracker node: camera frames in, every spinner's angle and speed out, per frame.

Input, one of: the ``camera/image_raw`` topic (sensor_msgs/Image mono8; or its
``compressed`` PNG twin with ``image_transport: png``), or a frame source of this
package (image folder, video file, GenICam / Aravis camera) named by ``source``,
in which case the node also acts as the camera driver and publishes
``camera/image_raw`` and ``camera/camera_info`` itself, so that the graph looks
the same either way. Output: ``spinners/state`` (SpinnerStateArray) stamped with
the stamp of the frame measured, and ``diagnostics`` at 1 Hz.

All measuring is :class:`spinner_tracker.tracker.Tracker`; this module translates.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from spinner_common.image_msgs import compressed_to_mono8, image_to_mono8, mono8_to_image
from spinner_common.node_utils import (
    DATA_QOS_DEPTH,
    DIAG_ERROR,
    DIAG_OK,
    DIAG_WARN,
    declare_parameters,
    diagnostic_status,
    end_process,
    given_parameters,
    ns_to_stamp,
    run_node,
    stamp_to_ns,
)
from std_msgs.msg import Header

from spinner_interfaces.msg import SpinnerState, SpinnerStateArray

from .node_params import PARAMS, node_param_specs, tracker_config
from .quality import Status
from .tracker import SpinnerMeasurement, Tracker

STATUS_CODES = {
    Status.OK: SpinnerState.STATUS_OK,
    Status.DEGRADED: SpinnerState.STATUS_DEGRADED,
    Status.COASTING: SpinnerState.STATUS_COASTING,
    Status.LOST: SpinnerState.STATUS_LOST,
    Status.REACQUIRED: SpinnerState.STATUS_REACQUIRED,
}

def to_message(header: Header, frame_index: int, meas: list[SpinnerMeasurement],
               chirality: dict[int, int | None]) -> SpinnerStateArray:
    """SpinnerStateArray of one frame's measurements."""
    msg = SpinnerStateArray(header=header, frame_index=frame_index, source="tracker")
    for m in meas:
        s = SpinnerState(id=m.id, theta_rad=m.theta_rad, omega_rad_s=m.omega_rad_s, quality=float(m.quality),
                         status=STATUS_CODES[m.status], unwrap_reset=bool(m.unwrap_reset),
                         chirality=int(chirality.get(m.id) or 0))
        s.position_mm.x, s.position_mm.y = float(m.position_mm[0]), float(m.position_mm[1])
        msg.spinners.append(s)
    return msg


class TrackerNode(Node):
    """Thin ROS wrapper around Tracker and the frame sources."""

    def __init__(self) -> None:
        super().__init__("spinner_tracker")
        self.v = declare_parameters(self, PARAMS, complete=False)
        own = node_param_specs(self.v["source"])[len(PARAMS):]
        self.v.update(declare_parameters(self, own))
        self.given = given_parameters(self)
        tracker_config(self.v, self.given, 1280, 1024)  # validate the configuration before anything starts
        self.tracker: Tracker | None = None
        self.pub_state = self.create_publisher(SpinnerStateArray, "spinners/state", DATA_QOS_DEPTH)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.frames = 0
        self.bad_frames = 0
        self.latency_s: list[float] = []
        self.last_error = ""
        self.last_meas: list[SpinnerMeasurement] = []
        self.source = None
        self._stop = threading.Event()
        if self.v["source"]:
            from .sources import open_source

            own_values = {spec.name: self.v[spec.name] for spec in own}
            self.source = open_source(self.v["source"], self.v["frame_rate_hz"], **own_values)
            self.source.open()
            self.pub_image = self.create_publisher(Image, "camera/image_raw", DATA_QOS_DEPTH)
            self.pub_info = self.create_publisher(CameraInfo, "camera/camera_info", DATA_QOS_DEPTH)
            self._thread = threading.Thread(target=self._source_loop, daemon=True)
            self._thread.start()
        elif self.v["image_transport"] == "png":
            self.create_subscription(CompressedImage, "camera/image_raw/compressed", self.on_compressed,
                                     self.v["queue_depth"])
        else:
            self.create_subscription(Image, "camera/image_raw", self.on_image, self.v["queue_depth"])
        self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(f"tracking from {self.v['source'] or 'the camera/image_raw topic'}")

    # --- inputs --------------------------------------------------------------------------
    def on_image(self, msg: Image) -> None:
        try:
            frame = image_to_mono8(msg)
        except ValueError as exc:
            frame, self.last_error = None, str(exc)
        self.measure(frame, msg.header, self.frames)

    def on_compressed(self, msg: CompressedImage) -> None:
        try:
            frame = compressed_to_mono8(msg)
        except ValueError as exc:
            frame, self.last_error = None, str(exc)
        self.measure(frame, msg.header, self.frames)

    def _source_loop(self) -> None:
        """Read the frame source (newest frame only), publish it as a camera driver would, and measure it.

        File sources are paced at their frame rate and stamped start + frame index / rate;
        live cameras are stamped with the host's arrival time.
        """
        paced = hasattr(self.source, "fps")
        t0_ns = self.get_clock().now().nanoseconds
        while not self._stop.is_set():
            frame = self.source.read(timeout_s=1.0)
            if frame is None:
                if self.source.finished:
                    self.get_logger().info(f"frame source finished after {self.frames} frames")
                    break
                self.last_error = "the camera delivered no frame for 1 s"
                self.measure(None, Header(stamp=self.get_clock().now().to_msg(), frame_id=self.v["frame_id"]),
                             self.frames)
                continue
            if paced:
                t_ns = t0_ns + round(frame.frame_id / self.v["frame_rate_hz"] * 1e9)
                delay = (t_ns - self.get_clock().now().nanoseconds) / 1e9
                if delay > 0 and self._stop.wait(delay):
                    break
            else:
                t_ns = round(frame.t_host_s * 1e9)
            header = Header(stamp=ns_to_stamp(t_ns), frame_id=self.v["frame_id"])
            if frame.image is not None:
                self.pub_image.publish(mono8_to_image(frame.image, header))
                self.pub_info.publish(CameraInfo(header=header, width=frame.image.shape[1],
                                                 height=frame.image.shape[0]))
            else:
                self.last_error = frame.error or "frame could not be read"
            self.measure(frame.image, header, frame.frame_id)

    # --- measuring -----------------------------------------------------------------------
    def measure(self, frame: np.ndarray | None, header: Header, frame_index: int) -> None:
        start = time.perf_counter()
        if frame is None:
            self.bad_frames += 1
        if self.tracker is None:
            if frame is None:
                return
            self.tracker = Tracker(tracker_config(self.v, self.given, frame.shape[1], frame.shape[0]))
        t_s = stamp_to_ns(header.stamp) / 1e9
        if self.tracker.last_t_s is not None and t_s <= self.tracker.last_t_s:
            self.last_error = f"frame stamp {t_s:.6f} s is not after the previous one; frame skipped"
            self.bad_frames += 1
            return
        try:
            meas = self.tracker.process(frame, t_s, frame_index)
        except ValueError as exc:
            self.last_error = f"frame {frame_index}: {exc}"
            self.bad_frames += 1
            return
        self.pub_state.publish(to_message(header, frame_index, meas, self.tracker.chirality()))
        self.frames += 1
        self.last_meas = meas
        self.latency_s.append(time.perf_counter() - start)
        del self.latency_s[:-300]

    def publish_diagnostics(self) -> None:
        statuses = [m.status for m in self.last_meas]
        if not self.frames:
            level, text = DIAG_WARN, "no frame measured yet"
        elif any(s in (Status.LOST,) for s in statuses):
            level, text = DIAG_ERROR, "a spinner is lost"
        elif any(s != Status.OK for s in statuses):
            level, text = DIAG_WARN, "degraded measurement"
        else:
            level, text = DIAG_OK, "tracking"
        lat = np.array(self.latency_s) if self.latency_s else np.array([math.nan])
        values: dict[str, Any] = {
            "frames": self.frames, "bad_frames": self.bad_frames,
            "latency_ms_mean": f"{1e3 * float(np.mean(lat)):.2f}",
            "latency_ms_p95": f"{1e3 * float(np.percentile(lat, 95)):.2f}",
            "last_error": self.last_error,
        }
        if self.source is not None:
            st = self.source.stats
            values.update(dropped=st.dropped, missing=st.missing, gaps=st.gaps)
        for m in self.last_meas:
            values[f"spinner_{m.id}"] = f"{m.status.value} q={m.quality:.2f} {','.join(m.flags)}"
        arr = DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()))
        arr.status.append(diagnostic_status(f"{self.get_name()}: tracking", "spinner_tracker", level, text, values))
        self.pub_diag.publish(arr)

    def close(self) -> None:
        """Stop the source thread and release the camera."""
        self._stop.set()
        if self.source is not None:
            self.source.close()


def main(args: list[str] | None = None) -> None:
    """Console script ``tracker_node`` (``ros2 run spinner_tracker tracker_node``)."""
    end_process(run_node(TrackerNode, "spinner_tracker", args))


if __name__ == "__main__":
    main()
