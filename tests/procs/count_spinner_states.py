"""Subscribe to ``spinners/state`` for a given time; print one JSON line with what arrived.

Usage: count_spinner_states.py SECONDS
"""

import json
import sys
import time

import rclpy
from rclpy.node import Node

from spinner_interfaces.msg import SpinnerStateArray


def main() -> None:
    duration_s = float(sys.argv[1])
    rclpy.init()
    node = Node("test_subscriber")
    got: list[SpinnerStateArray] = []
    node.create_subscription(SpinnerStateArray, "spinners/state", got.append, 10)
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({
        "count": len(got),
        "frames": [m.frame_index for m in got],
        "thetas": [[s.theta_rad for s in m.spinners] for m in got],
        "ids": [[s.id for s in m.spinners] for m in got],
    }))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
