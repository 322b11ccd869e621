"""Publish std/sensor topics for recorder tests, once the expected subscribers match.

Usage: publish_std_topics.py N_SUBSCRIBERS RATE_HZ DURATION_S [WAIT_ON]
(WAIT_ON = "all" (default): wait for N subscribers on every topic; "chatter": on /chatter only.)
/chatter (String "m<i>"), /camera/image_raw (64x48 mono8), /accel (Float64MultiArray,
200 samples), each at RATE_HZ; /latched (String, transient_local) once at start.
Prints one JSON line at the end: {"sent": i, "t_first_ns": ..., "t_last_ns": ...}.
"""

import json
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_msgs.msg import Float64MultiArray, String


def main() -> None:
    n_subs, rate_hz, duration_s = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    wait_on_all = (sys.argv[4] if len(sys.argv) > 4 else "all") == "all"
    rclpy.init()
    node = Node("std_publisher")
    chatter = node.create_publisher(String, "chatter", 100)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    image = node.create_publisher(Image, "camera/image_raw", best_effort)
    accel = node.create_publisher(Float64MultiArray, "accel", 100)
    latched = node.create_publisher(String, "latched", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(String(data="run description"))
    deadline = time.monotonic() + 20.0
    waited = (chatter, image, accel) if wait_on_all else (chatter,)
    while time.monotonic() < deadline and min(p.get_subscription_count() for p in waited) < n_subs:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # let the subscribers' side of the match settle
    i, t_first, t_last = 0, 0, 0
    end = time.monotonic() + duration_s
    period = 1.0 / rate_hz
    next_t = time.monotonic()
    while time.monotonic() < end:
        now_ns = time.time_ns()
        t_first = t_first or now_ns
        t_last = now_ns
        chatter.publish(String(data=f"m{i}"))
        img = Image(height=48, width=64, encoding="mono8", step=64)
        img.header.stamp.sec, img.header.frame_id = i, "camera"
        img.data = ((np.arange(64 * 48) + i) % 256).astype(np.uint8).tobytes()
        image.publish(img)
        accel.publish(Float64MultiArray(data=list(np.sin(np.arange(200) * 0.01 + i))))
        i += 1
        next_t += period
        rclpy.spin_once(node, timeout_sec=max(0.0, next_t - time.monotonic()))
    time.sleep(0.5)
    print(json.dumps({"sent": i, "t_first_ns": t_first, "t_last_ns": t_last}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
