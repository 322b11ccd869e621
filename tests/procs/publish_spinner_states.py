"""Publish spinner_interfaces/SpinnerStateArray on ``spinners/state`` at 20 Hz until interrupted.

Each message carries frame_index = n and two spinners with theta_rad = 0.1 n and -0.1 n.
"""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from spinner_interfaces.msg import SpinnerState, SpinnerStateArray


class Publisher(Node):
    def __init__(self) -> None:
        super().__init__("test_publisher")
        self.pub = self.create_publisher(SpinnerStateArray, "spinners/state", 10)
        self.n = 0
        self.create_timer(0.05, self.tick)

    def tick(self) -> None:
        msg = SpinnerStateArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.frame_index = self.n
        msg.source = "test"
        for i, sign in ((1, 1.0), (2, -1.0)):
            s = SpinnerState(id=i, theta_rad=sign * 0.1 * self.n, omega_rad_s=sign * 2.0, quality=1.0)
            s.position_mm.x = 14.0 * sign
            msg.spinners.append(s)
        self.pub.publish(msg)
        self.n += 1


def main() -> None:
    rclpy.init()
    node = Publisher()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
