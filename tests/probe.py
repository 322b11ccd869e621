"""An in-test rclpy subscriber that collects messages from nodes running in other processes."""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.node import Node


class Probe:
    """Subscribe to several topics in the test process; ``spin_until`` collects what arrives.

    Messages are kept per topic in arrival order with their receive time (monotonic s).
    """

    def __init__(self, name: str = "test_probe") -> None:
        if not rclpy.ok():
            rclpy.init()
        self.node = Node(name)
        self.msgs: dict[str, list[Any]] = defaultdict(list)
        self.recv_s: dict[str, list[float]] = defaultdict(list)

    def listen(self, msg_type: type, topic: str, qos: Any = 10) -> None:
        """Collect every message on ``topic``."""

        def cb(msg: Any) -> None:
            self.msgs[topic].append(msg)
            self.recv_s[topic].append(time.monotonic())

        self.node.create_subscription(msg_type, topic, cb, qos)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def spin_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        """Process callbacks until ``done()`` or the timeout; return whether it became true."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if done():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return done()

    def call(self, srv_type: type, name: str, request: Any, timeout_s: float = 20.0) -> Any:
        """Call a service of another process and wait for its response (AssertionError on timeout)."""
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout_s), f"service {name} not available"
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout_s), f"service {name} did not answer"
        return future.result()

    def close(self) -> None:
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        rclpy.try_shutdown()
