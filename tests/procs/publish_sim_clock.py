"""Publish /clock (sim time = 1000 s + 10 x wall elapsed) at 100 Hz and /chatter at 20 Hz.

Usage: publish_sim_clock.py DURATION_S
"""

import sys
import time

import rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String


def main() -> None:
    duration_s = float(sys.argv[1])
    rclpy.init()
    node = Node("sim_clock")
    clock = node.create_publisher(Clock, "/clock", 10)
    chatter = node.create_publisher(String, "chatter", 10)
    start = time.monotonic()
    i = 0
    while (elapsed := time.monotonic() - start) < duration_s:
        sim_ns = 1000 * 10**9 + int(elapsed * 10 * 1e9)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(sim_ns, 10**9)
        clock.publish(msg)
        if i % 5 == 0:
            chatter.publish(String(data=f"m{i // 5}"))
        i += 1
        time.sleep(0.01)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
