"""spinner_tracker node: sustained frame rate and processing latency inside the node.

Run (in the sourced workspace): python bench/bench_tracker_node.py [--fps 30] [--seconds 20]
A publisher process-side loop sends rendered 1280x1024 mono8 frames of two spinners on
camera/image_raw at the requested rate to the real tracker node process; this script measures
the rate of spinners/state it receives, the end-to-end latency (frame publish -> state
receive) and reads the node's own processing-latency figures from `diagnostics`.
Baseline measured in the same run: the ROS-free Tracker.process on the same frames in this
process (the algorithm alone), so node overhead shows as a ratio.
Targets: >= 30 fps sustained in the node, p95 processing latency <= 30 ms.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from spinner_interfaces.msg import SpinnerStateArray

ROOT = Path(__file__).resolve().parents[1]
for sub in ("spinner_sim", "spinner_tracker", "ros2_ws/src/spinner_lab"):
    sys.path.insert(0, str(ROOT / sub))

from spinner_common.image_msgs import mono8_to_image  # noqa: E402
from spinner_common.node_utils import ns_to_stamp, stamp_to_ns  # noqa: E402
from spinner_lab.run_nodes import find_executable  # noqa: E402
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose  # noqa: E402
from spinner_tracker.calibration import Calibration  # noqa: E402
from spinner_tracker.config import TrackerConfig  # noqa: E402
from spinner_tracker.tracker import Tracker  # noqa: E402

N_FRAMES = 60


def frames() -> list[np.ndarray]:
    """Two main spinners at +-14 mm turning at 0.2 rad/s, 30 fps, 1280x1024."""
    renderer = FrameRenderer(CameraModel(), SceneStyle(seed=5))
    return [renderer.render([SpinnerPose("main", 1, (-14.0, 0.0), 0.2 * k / 30),
                             SpinnerPose("main", 1, (14.0, 0.0), 0.8 + 0.2 * k / 30)], k) for k in range(N_FRAMES)]


def core_fps(images: list[np.ndarray]) -> float:
    tracker = Tracker(TrackerConfig(calibration=Calibration(px_per_mm=12.0, centre_px=(639.5, 511.5)),
                                    anchors_mm=((-14.0, 0.0), (14.0, 0.0))))
    start = time.perf_counter()
    for k in range(3 * N_FRAMES):
        tracker.process(images[k % N_FRAMES], k / 30.0, k)
    return 3 * N_FRAMES / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    images = frames()
    base = core_fps(images)
    proc = subprocess.Popen([str(find_executable("spinner_tracker", "tracker_node")), "--ros-args",
                             "-p", "anchors_x_mm:=[-14.0, 14.0]", "-p", "anchors_y_mm:=[0.0, 0.0]"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node("bench_tracker_node")
    pub = node.create_publisher(Image, "camera/image_raw", 10)
    sent: dict[int, float] = {}
    got: list[tuple[float, float]] = []
    diag: list[str] = []
    node.create_subscription(SpinnerStateArray, "spinners/state", lambda m: got.append(
        (time.monotonic(), sent.get(stamp_to_ns(m.header.stamp), float("nan")))), 100)
    node.create_subscription(DiagnosticArray, "diagnostics", lambda m: diag.extend(
        f"{kv.key}={kv.value}" for s in m.status if "tracking" in s.name for kv in s.values
        if kv.key.startswith("latency")), 10)
    try:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        msgs = [mono8_to_image(img, Header()) for img in images]
        period, k, start = 1.0 / args.fps, 0, time.monotonic()
        while time.monotonic() - start < args.seconds:
            target = start + k * period
            while time.monotonic() < target:
                rclpy.spin_once(node, timeout_sec=max(0.0, target - time.monotonic()))
            msg = msgs[k % N_FRAMES]
            t_ns = time.time_ns()
            msg.header.stamp = ns_to_stamp(t_ns)
            sent[t_ns] = time.monotonic()
            pub.publish(msg)
            k += 1
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        node.destroy_node()
        rclpy.shutdown()
    if len(got) < 10:
        raise SystemExit("bench_tracker_node: the node measured fewer than 10 frames")
    recv = np.array([g[0] for g in got])
    lat = np.array([g[0] - g[1] for g in got])
    lat = lat[np.isfinite(lat)]
    rate = (len(got) - 1) / (recv[-1] - recv[0])
    print(f"tracker_node, 1280x1024, 2 spinners: {rate:.1f} states/s for {k} frames sent at {args.fps:g} fps "
          f"({len(got)} measured; target >= 30 fps)")
    print(f"end-to-end latency publish->state: median {1e3 * np.median(lat):.1f} ms, p95 "
          f"{1e3 * np.percentile(lat, 95):.1f} ms (includes transport of 1.3 MB frames)")
    print(f"node-reported processing latency (last diagnostics): {', '.join(diag[-2:])} (target p95 <= 30 ms)")
    print(f"baseline: Tracker.process alone in this process {base:.0f} frames/s; node/core = {rate / base:.2f}")


if __name__ == "__main__":
    main()
