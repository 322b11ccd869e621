"""Publish camera-like frames and a numbered counter for recorder loss tests.

Usage: publish_frames.py WIDTH HEIGHT FPS DURATION_S [CHATTER_HZ [NOISE]]
/camera/image_raw (sensor_msgs/Image mono8, WIDTH x HEIGHT, smooth illumination plus
sensor noise of NOISE grey levels (default 6, so it compresses like a camera's), reliable,
depth 10) at FPS and /chatter (String "m<i>", reliable) at CHATTER_HZ (default 100),
after one subscriber matched each. Prints "publishing" when it
starts, and one JSON line at the end:
{"sent": {topic: n}, "t_first_ns": ..., "t_last_ns": ...}.
"""

import json
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image
from std_msgs.msg import String


def frames(width: int, height: int, noise: float, n: int = 8) -> list[Image]:
    rng = np.random.default_rng(3)
    v, u = np.mgrid[0:height, 0:width]
    out = []
    for k in range(n):
        img = 128 + 40 * np.cos(u / 50.0 + k) * np.cos(v / 70.0) + rng.normal(0, noise, u.shape)
        msg = Image(height=height, width=width, encoding="mono8", step=width)
        msg.header.frame_id = "camera"
        msg.data = np.clip(img, 0, 255).astype(np.uint8).tobytes()
        out.append(msg)
    return out


def main() -> None:
    width, height, fps, duration_s = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    chatter_hz = float(sys.argv[5]) if len(sys.argv) > 5 else 100.0
    images = frames(width, height, float(sys.argv[6]) if len(sys.argv) > 6 else 6.0)
    rclpy.init()
    node = Node("frame_publisher")
    pubs = {"/camera/image_raw": node.create_publisher(Image, "/camera/image_raw", QoSProfile(depth=10)),
            "/chatter": node.create_publisher(String, "/chatter", QoSProfile(depth=100))}
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and min(p.get_subscription_count() for p in pubs.values()) < 1:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    print("publishing", flush=True)
    sent = dict.fromkeys(pubs, 0)
    periods = {"/camera/image_raw": 1.0 / fps, "/chatter": 1.0 / chatter_hz}
    start = time.monotonic()
    due = dict.fromkeys(pubs, start)
    t_first = t_last = 0
    while time.monotonic() - start < duration_s:
        for name, pub in pubs.items():
            if time.monotonic() >= due[name]:
                t_last = time.time_ns()
                t_first = t_first or t_last
                if name == "/chatter":
                    pub.publish(String(data=f"m{sent[name]}"))
                else:
                    msg = images[sent[name] % len(images)]
                    msg.header.stamp.sec = sent[name]
                    pub.publish(msg)
                sent[name] += 1
                due[name] += periods[name]
        time.sleep(max(0.0, min(due.values()) - time.monotonic()))
    print(json.dumps({"sent": sent, "t_first_ns": t_first, "t_last_ns": t_last}), flush=True)
    time.sleep(0.5)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
