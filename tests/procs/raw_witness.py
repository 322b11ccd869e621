"""Subscribe raw to the test topics and dump what arrived, as hex, after DURATION_S.

Usage: raw_witness.py DURATION_S   (prints one JSON line: {topic: [hex, ...]})
"""

import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_msgs.msg import Float64MultiArray, String


def main() -> None:
    duration_s = float(sys.argv[1])
    rclpy.init()
    node = Node("raw_witness")
    got: dict[str, list[str]] = {}
    for name, msg_type, qos in (
        ("/chatter", String, QoSProfile(depth=1000)),
        ("/camera/image_raw", Image, QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)),
        ("/accel", Float64MultiArray, QoSProfile(depth=1000)),
        ("/latched", String, QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)),
    ):
        got[name] = []
        node.create_subscription(msg_type, name, lambda data, n=name: got[n].append(data.hex()), qos, raw=True)
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(got), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
