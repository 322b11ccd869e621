"""Test-session set-up shared by every test directory: DDS isolation.

Every pytest session gets its own ROS_DOMAIN_ID (unless the caller fixed one) and
DDS discovery stays on this machine, so that two test runs on one host, or a test
run beside a live rig, never see each other's topics. Set before any test module
imports rclpy; child processes inherit it. Under pytest-xdist (tools/run_tests.sh runs the
unit tests on every core, most integration tests two at a time) each worker takes a domain of its own,
next to the session's. The tests' own domains (1-70) stay clear of those the runs they start take
(SPINNER_LAB_DOMAINS, 80-100) and of the fixed ones of the foreign-graph test (77-79).
"""

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 70))  # 1-70: the tests' own nodes
os.environ.setdefault("SPINNER_LAB_DOMAINS", "80-100")  # where the runs that tests start take their own domain

_worker = os.environ.get("PYTEST_XDIST_WORKER", "")  # gw0, gw1, ...
if _worker.startswith("gw"):
    os.environ["ROS_DOMAIN_ID"] = str(1 + (int(os.environ["ROS_DOMAIN_ID"]) + 7 * (int(_worker[2:]) + 1)) % 70)
