"""Test-session set-up shared by every test directory: DDS isolation.

Every pytest session gets its own ROS_DOMAIN_ID (unless the caller fixed one) and
DDS discovery stays on this machine, so that two test runs on one host, or a test
run beside a live rig, never see each other's topics. Set before any test module
imports rclpy; child processes inherit it.
"""

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("SPINNER_LAB_DOMAINS", "80-100")  # where the runs that tests start take their own domain
