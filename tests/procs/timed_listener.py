"""Listen to /chatter and /latched; report arrival times and the publishers' QoS.

Usage: timed_listener.py DURATION_S [PAUSE_AT_N]
Prints one JSON line: {"chatter": [[t_monotonic_s, data], ...], "latched": [...],
"latched_durability": "...", "paused": bool, "clock_ns": [...]}. With PAUSE_AT_N, calls /player/pause
after N messages and /player/resume 1 s later.
"""

import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import Trigger


def main() -> None:
    duration_s = float(sys.argv[1])
    pause_at = int(sys.argv[2]) if len(sys.argv) > 2 else -1
    rclpy.init()
    node = Node("timed_listener")
    chatter, latched = [], []
    node.create_subscription(String, "/chatter", lambda m: chatter.append([time.monotonic(), m.data]), 1000)
    node.create_subscription(String, "/latched", lambda m: latched.append(m.data),
                             QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    clock_ns = []
    node.create_subscription(Clock, "/clock", lambda m: clock_ns.append(m.clock.sec * 10**9 + m.clock.nanosec), 100)
    pause = node.create_client(Trigger, "/player/pause")
    resume = node.create_client(Trigger, "/player/resume")
    durability, paused, resume_at = "", False, None
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
        if not durability:
            infos = node.get_publishers_info_by_topic("/latched")
            durability = infos[0].qos_profile.durability.name if infos else ""
        if pause_at >= 0 and not paused and len(chatter) >= pause_at:
            future = pause.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, future, timeout_sec=2.0)
            paused, resume_at = True, time.monotonic() + 1.0
        if resume_at is not None and time.monotonic() >= resume_at:
            future = resume.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, future, timeout_sec=2.0)
            resume_at = None
    print(json.dumps({"chatter": chatter, "latched": latched, "latched_durability": durability,
                      "paused": paused, "clock_ns": clock_ns}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
